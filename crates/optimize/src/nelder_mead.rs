//! Nelder–Mead's simplex method in a box, with every candidate of an iteration evaluated
//! in one batch, and restarts.
//!
//! # Shape (argmin's)
//! The **problem** ([`BatchProblem`]) evaluates points in batches and knows nothing of the
//! method; the **solver** ([`NelderMead`]) is its parameters; [`NelderMead::minimize`] is
//! the executor, returning an [`NmInfo`] or the problem's own error.
//!
//! # The method
//! A simplex of `n + 1` points in `R^n`. Each iteration evaluates, in **one batch**, the
//! reflection `r = c + (c − w)`, expansion `e = c + 2 (c − w)`, outside contraction
//! `c + (c − w)/2` and inside contraction `c − (c − w)/2` of the worst point `w` through the
//! centroid `c` of the others (for a problem whose cost is per batch rather than per point,
//! such as lanes of a SIMD kernel, four candidates cost what one does), then keeps what
//! Nelder and Mead's rules keep (Lagarias et al. 1998's order of tests); a failed
//! contraction shrinks the simplex halfway towards the best point (one batch of `n`).
//! Candidates are projected onto the box `[lo, hi]`, so that a minimum on its edge is
//! reached exactly; a projected candidate that lands on a vertex of the simplex (or on
//! another candidate) counts as infinitely bad, since keeping it would collapse the
//! simplex (in a corner, onto the corner itself). It stops when the simplex is within
//! `x_tol` of its best point in every coordinate and the values within `f_tol` (relative)
//! of the best, or at `max_evaluations`; then it restarts from the best point with a
//! fresh simplex of the initial size, up to `restarts` times, while a restart still
//! improves the value by more than `f_tol`. A restart recovers from the method's known
//! stalls (a collapsed simplex, a kink such as a minimax's ridge).
//!
//! No derivatives and no model of the noise: under common random numbers (the same roads
//! at every point) a simulated objective is a deterministic, piecewise-smooth function of
//! the point, which the method minimises as it stands.

/// A problem that evaluates points in batches.
pub trait BatchProblem<const N: usize> {
    /// The problem's error.
    type Error;

    /// The objective at every point of `points`, in order (`f64::INFINITY` for a point
    /// that is infeasible).
    ///
    /// # Errors
    /// The problem's own, which ends the search.
    fn evaluate(&mut self, points: &[[f64; N]]) -> Result<Vec<f64>, Self::Error>;
}

/// The solver's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct NelderMead {
    /// Edge of the initial simplex in each coordinate. By default, 0.1.
    pub step: f64,
    /// Converged when every vertex is within this of the best in every coordinate. By
    /// default, 1e-8.
    pub x_tol: f64,
    /// … and every value within this fraction of the best's magnitude (absolute below
    /// 1). By default, 1e-10.
    pub f_tol: f64,
    /// Most evaluated points (candidates included). By default, 2000.
    pub max_evaluations: usize,
    /// Most restarts after convergence. By default, 3.
    pub restarts: usize,
}

impl Default for NelderMead {
    fn default() -> Self {
        Self { step: 0.1, x_tol: 1e-8, f_tol: 1e-10, max_evaluations: 2000, restarts: 3 }
    }
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The simplex met both tolerances, and a restart no longer improved.
    Converged,
    /// The evaluation budget ran out first.
    MaxEvaluations,
}

/// What the search found and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct NmInfo<const N: usize> {
    /// The best point.
    pub x: [f64; N],
    /// Its value.
    pub value: f64,
    /// Points evaluated.
    pub evaluations: usize,
    /// Batches evaluated.
    pub batches: usize,
    /// Iterations over all restarts.
    pub iterations: usize,
    /// Restarts made.
    pub restarts: usize,
    /// Why it stopped.
    pub termination: Termination,
}

impl NelderMead {
    /// Minimises `problem` over the box `[lo, hi]` from `x0` (projected into it).
    ///
    /// # Errors
    /// The problem's own, as soon as it returns one.
    ///
    /// # Panics
    /// If `lo > hi` in a coordinate, or a tolerance or the step is not positive.
    pub fn minimize<const N: usize, P: BatchProblem<N>>(
        &self,
        problem: &mut P,
        x0: [f64; N],
        lo: [f64; N],
        hi: [f64; N],
    ) -> Result<NmInfo<N>, P::Error> {
        assert!((0..N).all(|i| lo[i] <= hi[i]), "an empty box");
        assert!(self.step > 0.0 && self.x_tol > 0.0 && self.f_tol > 0.0);
        let mut run = Run { problem, evaluations: 0, batches: 0, lo, hi };
        let mut best = (run.clip(x0), f64::INFINITY);
        let (mut iterations, mut restarts) = (0, 0);
        let termination = loop {
            let (found, its, out_of_budget) = self.descend(&mut run, best.0)?;
            iterations += its;
            let improved =
                best.1 == f64::INFINITY || found.1 < best.1 - self.f_tol * best.1.abs().max(1.0);
            if found.1 <= best.1 {
                best = found;
            }
            if out_of_budget {
                break Termination::MaxEvaluations;
            }
            if !improved || restarts == self.restarts {
                break Termination::Converged;
            }
            restarts += 1;
        };
        Ok(NmInfo {
            x: best.0,
            value: best.1,
            evaluations: run.evaluations,
            batches: run.batches,
            iterations,
            restarts,
            termination,
        })
    }

    /// One descent from `x0`: the best vertex, the iterations, and whether the budget
    /// ran out.
    #[allow(clippy::type_complexity)]
    fn descend<const N: usize, P: BatchProblem<N>>(
        &self,
        run: &mut Run<'_, P, N>,
        x0: [f64; N],
    ) -> Result<(([f64; N], f64), usize, bool), P::Error> {
        // The initial simplex: x0 and a step along each coordinate (backwards where the
        // box ends first that way; shorter where the box is narrower than the step).
        let mut pts: Vec<[f64; N]> = vec![x0];
        for i in 0..N {
            let mut p = x0;
            let (up, down) = (run.hi[i] - x0[i], x0[i] - run.lo[i]);
            let room = up.max(down);
            let step = if room > 0.0 { self.step.min(room) } else { self.step };
            p[i] += if up >= step || up >= down { step } else { -step };
            pts.push(p);
        }
        let vals = run.eval(&pts)?;
        let mut simplex: Vec<([f64; N], f64)> = pts.into_iter().zip(vals).collect();
        let mut iterations = 0;
        loop {
            simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
            let (xb, fb) = simplex[0];
            let spread_x =
                simplex.iter().all(|(x, _)| (0..N).all(|i| (x[i] - xb[i]).abs() <= self.x_tol));
            let spread_f =
                simplex.iter().all(|(_, f)| (f - fb).abs() <= self.f_tol * fb.abs().max(1.0));
            if spread_x && spread_f {
                return Ok(((xb, fb), iterations, false));
            }
            if run.evaluations + 4 > self.max_evaluations {
                return Ok(((xb, fb), iterations, true));
            }
            iterations += 1;
            let (xw, fw) = simplex[N];
            let f_second = simplex[N - 1].1;
            let mut c = [0.0; N];
            for (x, _) in &simplex[..N] {
                for i in 0..N {
                    c[i] += x[i] / N as f64;
                }
            }
            let along = |t: f64| {
                let mut p = [0.0; N];
                for i in 0..N {
                    p[i] = c[i] + t * (c[i] - xw[i]);
                }
                p
            };
            // Candidates projected onto the box; one that lands on a vertex of the simplex
            // (or on another candidate) would collapse it, and counts as infeasible.
            let cand = [along(1.0), along(2.0), along(0.5), along(-0.5)].map(|p| run.clip(p));
            let mut f = run.eval(&cand)?;
            for k in 0..4 {
                let dup =
                    simplex.iter().any(|(x, _)| *x == cand[k]) || cand[..k].contains(&cand[k]);
                if dup {
                    f[k] = f64::INFINITY;
                }
            }
            let (fr, fe, foc, fic) = (f[0], f[1], f[2], f[3]);
            let keep = if fr < fb {
                Some(if fe < fr { (cand[1], fe) } else { (cand[0], fr) })
            } else if fr < f_second {
                Some((cand[0], fr))
            } else if fr < fw {
                (foc <= fr).then_some((cand[2], foc))
            } else {
                (fic < fw).then_some((cand[3], fic))
            };
            match keep {
                Some(v) => simplex[N] = v,
                None => {
                    // Shrink towards the best vertex.
                    let moved: Vec<[f64; N]> = simplex[1..]
                        .iter()
                        .map(|(x, _)| {
                            let mut p = [0.0; N];
                            for i in 0..N {
                                p[i] = xb[i] + 0.5 * (x[i] - xb[i]);
                            }
                            p
                        })
                        .collect();
                    let f = run.eval(&moved)?;
                    for (k, (x, v)) in moved.into_iter().zip(f).enumerate() {
                        simplex[k + 1] = (x, v);
                    }
                }
            }
        }
    }
}

struct Run<'p, P, const N: usize> {
    problem: &'p mut P,
    evaluations: usize,
    batches: usize,
    lo: [f64; N],
    hi: [f64; N],
}

impl<P: BatchProblem<N>, const N: usize> Run<'_, P, N> {
    /// `p` projected onto the box.
    fn clip(&self, mut p: [f64; N]) -> [f64; N] {
        for i in 0..N {
            p[i] = p[i].clamp(self.lo[i], self.hi[i]);
        }
        p
    }

    /// The values of `pts`: those inside the box evaluated in one batch, the others
    /// infinite.
    fn eval(&mut self, pts: &[[f64; N]]) -> Result<Vec<f64>, P::Error> {
        let inside: Vec<bool> =
            pts.iter().map(|p| (0..N).all(|i| p[i] >= self.lo[i] && p[i] <= self.hi[i])).collect();
        let todo: Vec<[f64; N]> =
            pts.iter().zip(&inside).filter(|(_, ok)| **ok).map(|(p, _)| *p).collect();
        let mut got = if todo.is_empty() {
            Vec::new().into_iter()
        } else {
            self.evaluations += todo.len();
            self.batches += 1;
            let v = self.problem.evaluate(&todo)?;
            assert_eq!(v.len(), todo.len(), "one value per point");
            v.into_iter()
        };
        // NaN would break the ordering: it is no better than infeasible.
        Ok(inside
            .iter()
            .map(|&ok| {
                if ok {
                    got.next().map_or(f64::INFINITY, |f| if f.is_nan() { f64::INFINITY } else { f })
                } else {
                    f64::INFINITY
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct F<G: Fn([f64; 2]) -> f64>(G);
    impl<G: Fn([f64; 2]) -> f64> BatchProblem<2> for F<G> {
        type Error = ();
        fn evaluate(&mut self, p: &[[f64; 2]]) -> Result<Vec<f64>, ()> {
            Ok(p.iter().map(|&x| (self.0)(x)).collect())
        }
    }

    const BOX: ([f64; 2], [f64; 2]) = ([-10.0, -10.0], [10.0, 10.0]);

    /// Rosenbrock's valley: the minimum (1, 1), value 0, to the tolerances.
    #[test]
    fn finds_rosenbrocks_minimum() {
        let mut p = F(|x: [f64; 2]| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2));
        let nm = NelderMead { step: 0.5, ..NelderMead::default() };
        let info = nm.minimize(&mut p, [-1.2, 1.0], BOX.0, BOX.1).unwrap();
        assert_eq!(info.termination, Termination::Converged);
        assert!((info.x[0] - 1.0).abs() < 1e-6 && (info.x[1] - 1.0).abs() < 1e-6, "{info:?}");
        assert!(info.value < 1e-12, "{info:?}");
        // Batches of 3 (a descent's start), 4 (an iteration) or 2 (a shrink).
        assert!(info.evaluations <= 4 * info.batches && info.evaluations >= 2 * info.batches);
    }

    /// A minimax, not smooth at its minimum: `max(|x − 1|, |y + 2|) + |x − y − 3| / 2`,
    /// minimum 0 at (1, −2), found to 1e-6 in value.
    #[test]
    fn finds_a_minimax_on_a_ridge() {
        let f = |x: [f64; 2]| {
            (x[0] - 1.0).abs().max((x[1] + 2.0).abs()) + 0.5 * (x[0] - x[1] - 3.0).abs()
        };
        let mut p = F(f);
        let info = NelderMead::default().minimize(&mut p, [4.0, 3.0], BOX.0, BOX.1).unwrap();
        assert!(info.value < 1e-6, "{info:?}");
    }

    /// A minimum outside the box is found on its edge.
    #[test]
    fn stays_in_the_box() {
        let mut p = F(|x: [f64; 2]| (x[0] - 20.0).powi(2) + (x[1] - 1.0).powi(2));
        let info = NelderMead::default().minimize(&mut p, [0.0, 0.0], BOX.0, BOX.1).unwrap();
        assert!((info.x[0] - 10.0).abs() < 1e-6 && (info.x[1] - 1.0).abs() < 1e-6, "{info:?}");
    }

    /// Started in a corner, with the minimum on the edge beside it (the case that made
    /// projection collapse the simplex onto the corner): found from inside the box.
    #[test]
    fn from_a_corner_to_the_edge() {
        // Minimum over the box at x = −10 (its edge), y = −9.6.
        let mut p = F(|x: [f64; 2]| (x[0] + 12.0).powi(2) + (x[1] + 9.6).powi(2));
        let nm = NelderMead { step: 2.3, ..NelderMead::default() };
        let info = nm.minimize(&mut p, [-10.0, -10.0], BOX.0, BOX.1).unwrap();
        // The value to the tolerance; the point as well as a simplex flattened against the
        // edge allows (the value is quadratic in the distance along it).
        assert!(info.value - 4.0 < 1e-9 && info.value >= 4.0, "{info:?}");
        assert!((info.x[0] + 10.0).abs() < 1e-6 && (info.x[1] + 9.6).abs() < 1e-4, "{info:?}");
        assert!(info.x[0] >= -10.0 && info.restarts >= 1);
    }

    /// Infeasible points (infinite values, or NaN) are avoided; the problem's error ends
    /// the search.
    #[test]
    fn infeasible_points_and_errors() {
        let mut p = F(|x: [f64; 2]| if x[0] < 0.5 { f64::NAN } else { x[0] * x[0] + x[1] * x[1] });
        let info = NelderMead::default().minimize(&mut p, [2.0, 2.0], BOX.0, BOX.1).unwrap();
        assert!((info.x[0] - 0.5).abs() < 1e-6 && info.x[1].abs() < 1e-6, "{info:?}");
        struct Bad;
        impl BatchProblem<2> for Bad {
            type Error = &'static str;
            fn evaluate(&mut self, _: &[[f64; 2]]) -> Result<Vec<f64>, &'static str> {
                Err("blow-up")
            }
        }
        assert_eq!(
            NelderMead::default().minimize(&mut Bad, [0.0; 2], BOX.0, BOX.1),
            Err("blow-up")
        );
    }

    /// The budget stops it, and says so.
    #[test]
    fn the_budget_stops_it() {
        let mut p = F(|x: [f64; 2]| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2));
        let nm = NelderMead { max_evaluations: 40, ..NelderMead::default() };
        let info = nm.minimize(&mut p, [-1.2, 1.0], BOX.0, BOX.1).unwrap();
        assert_eq!(info.termination, Termination::MaxEvaluations);
        assert!(info.evaluations <= 40);
    }
}
