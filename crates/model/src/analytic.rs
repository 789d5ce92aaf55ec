use std::f64::consts::PI;

use faer::Mat;
use num_complex::Complex64;

use crate::linalg::{self, expm};
use crate::{ModelError, QuarterCar};

/// The passive quarter car as `x' = A x + B z`, with outputs `x_s = c_disp · x` and
/// sprung acceleration `x_s'' = c_acc · x` (no feed-through from `z`).
///
/// State order `[x_s, x_u, v_s, v_u]`.
#[derive(Debug, Clone)]
pub struct StateSpace {
    /// System matrix (4×4), 1/s and 1/s² entries.
    pub a: Mat<f64>,
    /// Input vector (road displacement z to state derivative).
    pub b: [f64; 4],
    /// Output row for the body displacement x_s.
    pub c_disp: [f64; 4],
    /// Output row for the body acceleration x_s''.
    pub c_acc: [f64; 4],
}

impl StateSpace {
    /// `B Bᵀ` as a matrix.
    pub fn bbt(&self) -> Mat<f64> {
        Mat::from_fn(4, 4, |i, j| self.b[i] * self.b[j])
    }
}

/// One vibration mode from an eigenvalue λ of `A` (for a complex pair, the one with
/// Im λ > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// The eigenvalue, 1/s.
    pub eigenvalue: Complex64,
    /// Undamped natural frequency |λ| / 2π in Hz.
    pub natural_hz: f64,
    /// Damping ratio −Re λ / |λ| (1 for a real, non-oscillating pole).
    pub damping_ratio: f64,
}

impl QuarterCar {
    pub(crate) fn scaled(&self) -> (f64, f64, f64, f64) {
        let ms = self.ms();
        (self.ks() / ms, self.kt() / ms, self.cs() / ms, self.mu() / ms)
    }

    /// Denominator R(w) of MISSION §2.
    fn r(&self, w: f64) -> Complex64 {
        let (ks, ku, c, xi) = self.scaled();
        let w2 = w * w;
        Complex64::new(
            xi * w2 * w2 - (ku + ks * xi + ks) * w2 + ks * ku,
            ku * c * w - (1.0 + xi) * c * w2 * w,
        )
    }

    /// `H1(w) = x_s / z` at angular frequency `w` (rad/s), from the closed form of
    /// MISSION §2.
    pub fn h1(&self, w: f64) -> Complex64 {
        let (ks, ku, c, _) = self.scaled();
        Complex64::new(ks * ku, ku * c * w) / self.r(w)
    }

    /// `H2(w) = x_u / z` at angular frequency `w` (rad/s), from the closed form of
    /// MISSION §2.
    pub fn h2(&self, w: f64) -> Complex64 {
        let (ks, ku, c, _) = self.scaled();
        Complex64::new(ks * ku - ku * w * w, ku * c * w) / self.r(w)
    }

    /// The state-space form of the passive car (damping `cs`).
    pub fn state_space(&self) -> StateSpace {
        let (ms, mu, kt, ks, cs) = (self.ms(), self.mu(), self.kt(), self.ks(), self.cs());
        let rows: [[f64; 4]; 4] = [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [-ks / ms, ks / ms, -cs / ms, cs / ms],
            [ks / mu, -(ks + kt) / mu, cs / mu, -cs / mu],
        ];
        StateSpace {
            a: Mat::from_fn(4, 4, |i, j| rows[i][j]),
            b: [0.0, 0.0, 0.0, kt / mu],
            c_disp: [1.0, 0.0, 0.0, 0.0],
            c_acc: rows[2],
        }
    }

    /// Stationary covariance `P` of the state under unit-intensity white road input:
    /// `A P + P Aᵀ + B Bᵀ = 0`.
    pub fn stationary_covariance(&self) -> Result<Mat<f64>, ModelError> {
        let ss = self.state_space();
        linalg::continuous(&ss.a, &ss.bbt())
    }

    /// `rms_h1 = ∫₀^∞ |H1(w)|² dw` in rad/s, exact (Lyapunov). Despite the study's name
    /// it is a mean square: `E[x_s²] = S · rms_h1` for a road of one-sided PSD `S`.
    pub fn rms_h1(&self) -> Result<f64, ModelError> {
        Ok(self.mean_squares()?.0)
    }

    /// `ms_acc = ∫₀^∞ |w² H1(w)|² dw`, exact (Lyapunov): sprung acceleration mean
    /// square per unit one-sided road PSD, (m/s²)² per (m²/(rad/s)).
    pub fn ms_acc(&self) -> Result<f64, ModelError> {
        Ok(self.mean_squares()?.1)
    }

    /// `(rms_h1, ms_acc)` from one Lyapunov solve, each checked to carry at most
    /// [`linalg::ACCURACY`] of estimated relative error.
    ///
    /// # Errors
    /// [`ModelError::Inaccurate`] naming the parameters where it would carry more (a soft
    /// spring under a heavy damper, say, whose slow pole all but cancels a zero), or
    /// [`ModelError::SingularLyapunov`].
    pub fn mean_squares(&self) -> Result<(f64, f64), ModelError> {
        let ss = self.state_space();
        let sol = self.lyapunov(&ss.a, &ss.bbt(), &[("x_s", &ss.c_disp), ("a_s", &ss.c_acc)])?;
        Ok((
            PI * linalg::quadratic_form(&ss.c_disp, &sol.p),
            PI * linalg::quadratic_form(&ss.c_acc, &sol.p),
        ))
    }

    /// `A P + P Aᵀ + Q = 0` for a system of this car (its own, or augmented with a road
    /// filter), guarded for the named output rows `(name, c)`: every `c P cᵀ` carries at
    /// most [`linalg::ACCURACY`] of estimated relative error.
    ///
    /// # Errors
    /// [`ModelError::Inaccurate`] naming the first output that would carry more, with this
    /// car's parameters; [`ModelError::SingularLyapunov`].
    pub fn lyapunov(
        &self,
        a: &Mat<f64>,
        q: &Mat<f64>,
        outputs: &[(&'static str, &[f64])],
    ) -> Result<linalg::Solution, ModelError> {
        let rows: Vec<&[f64]> = outputs.iter().map(|(_, c)| *c).collect();
        let sol = match linalg::continuous_guarded(a, q, &rows) {
            Err(ModelError::SingularLyapunov) => {
                // Name the car: a singular system is as far from accurate as it gets.
                let output = outputs.first().map_or("x_s", |o| o.0);
                return Err(self.inaccurate(output, f64::INFINITY, f64::INFINITY));
            }
            other => other?,
        };
        for &(output, c) in outputs {
            self.check(&sol, output, c)?;
        }
        Ok(sol)
    }

    /// Checks that `c P cᵀ` of a solution for this car carries at most
    /// [`linalg::ACCURACY`] of estimated relative error.
    ///
    /// # Errors
    /// [`ModelError::Inaccurate`] naming `output` and this car's parameters.
    pub fn check(
        &self,
        sol: &linalg::Solution,
        output: &'static str,
        c: &[f64],
    ) -> Result<(), ModelError> {
        let bound = sol.error_bound(c);
        if bound <= linalg::ACCURACY {
            return Ok(());
        }
        Err(self.inaccurate(output, bound, sol.kappa))
    }

    /// The error for an exact `output` of this car that would carry `bound` of relative
    /// error (infinite where the system could not be solved).
    pub fn inaccurate(&self, output: &'static str, bound: f64, kappa: f64) -> ModelError {
        let p = self.params();
        ModelError::Inaccurate {
            output,
            ks: p.ks,
            cs: p.cs,
            ms: p.ms,
            mu: p.mu,
            kt: p.kt,
            bound,
            kappa,
        }
    }

    /// The eigenvalues of `A`, as modes sorted by natural frequency.
    ///
    /// # Errors
    /// [`ModelError::Eigen`] if the eigenvalue solver fails.
    pub fn modes(&self) -> Result<Vec<Mode>, ModelError> {
        let ev = self.state_space().a.eigenvalues().map_err(|_| ModelError::Eigen)?;
        let mut modes: Vec<Mode> = ev
            .into_iter()
            .filter(|l| l.im >= 0.0)
            .map(|l| {
                let mag = l.norm();
                let damping_ratio = if l.im == 0.0 { 1.0 } else { -l.re / mag };
                Mode { eigenvalue: l, natural_hz: mag / (2.0 * PI), damping_ratio }
            })
            .collect();
        modes.sort_by(|a, b| a.natural_hz.total_cmp(&b.natural_hz));
        Ok(modes)
    }

    /// The time (s) in which the slowest mode's share of the covariance decays to
    /// `rel_tol`, `ln(1/rel_tol) / (2 σ)` with `σ = min −Re λ` over the eigenvalues of `A`:
    /// an estimate of [`QuarterCar::settling_time`] that costs one eigenvalue solve
    /// whatever its size (for messages, not for the burn-in).
    ///
    /// # Errors
    /// [`ModelError::Eigen`] if the eigenvalue solver fails.
    pub fn slowest_settling(&self, rel_tol: f64) -> Result<f64, ModelError> {
        let ev = self.state_space().a.eigenvalues().map_err(|_| ModelError::Eigen)?;
        let sigma = ev.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
        Ok((1.0 / rel_tol).ln() / (2.0 * sigma.max(f64::MIN_POSITIVE)))
    }

    /// Time (s) after which a simulation started from rest has a state covariance within
    /// `rel_tol` of stationary, measured on both outputs (displacement, acceleration):
    /// `c (P − P(t)) cᵀ ≤ rel_tol · c P cᵀ`, with `P − P(t) = e^{At} P e^{Aᵀt}`.
    /// Searched on a grid of `step` seconds up to `max` seconds (returns `max` if not
    /// reached).
    pub fn settling_time(&self, rel_tol: f64, step: f64, max: f64) -> Result<f64, ModelError> {
        let ss = self.state_space();
        let p = linalg::continuous(&ss.a, &ss.bbt())?;
        let e = expm(&ss.a, step);
        let cs = [ss.c_disp, ss.c_acc];
        let target: Vec<f64> = cs.iter().map(|c| rel_tol * linalg::quadratic_form(c, &p)).collect();
        let mut d = p;
        let mut t = 0.0;
        while t < max {
            if cs.iter().zip(&target).all(|(c, &tgt)| linalg::quadratic_form(c, &d) <= tgt) {
                return Ok(t);
            }
            d = &e * &d * e.transpose();
            t += step;
        }
        Ok(max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::QuarterCarParams;

    fn car(ks: f64, cs: f64) -> QuarterCar {
        QuarterCar::new(ks, cs).unwrap()
    }

    #[test]
    fn static_gain_is_one() {
        for (ks, cs) in [(1e2, 1e2), (1e3, 1e4), (1e5, 1e5)] {
            let c = car(ks, cs);
            assert!((c.h1(1e-9) - 1.0).norm() < 1e-12);
            assert!((c.h2(1e-9) - 1.0).norm() < 1e-12);
        }
    }

    /// MISSION §2 reference value.
    #[test]
    fn reference_value_of_the_mission() {
        let v = car(1000.0, 1000.0).rms_h1().unwrap();
        assert!((v - 8.50131).abs() < 0.5e-5, "{v}");
    }

    /// The state-space transfer C (jwI − A)⁻¹ B equals the closed form H1 of §2, and
    /// c_acc gives −w² H1: two independent derivations agree.
    #[test]
    fn state_space_matches_closed_form() {
        use faer::linalg::solvers::Solve;
        let c = car(3e3, 700.0);
        let ss = c.state_space();
        for w in [0.1, 3.0, 30.0, 300.0] {
            let m = Mat::<Complex64>::from_fn(4, 4, |i, j| {
                let d = if i == j { Complex64::new(0.0, w) } else { Complex64::new(0.0, 0.0) };
                d - ss.a[(i, j)]
            });
            let b = Mat::<Complex64>::from_fn(4, 1, |i, _| ss.b[i].into());
            let x = m.partial_piv_lu().solve(&b);
            let h = x[(0, 0)];
            assert!((h - c.h1(w)).norm() < 1e-12 * c.h1(w).norm().max(1e-3), "w={w}");
            let acc: Complex64 = (0..4).map(|i| x[(i, 0)] * ss.c_acc[i]).sum();
            assert!((acc + c.h1(w) * w * w).norm() < 1e-9 * acc.norm().max(1e-3));
            assert!((x[(1, 0)] - c.h2(w)).norm() < 1e-12);
        }
    }

    /// Lyapunov against an independent fine quadrature of the closed forms: composite
    /// Simpson on u = ln w over [1e-6, 1e8] rad/s, plus the analytic tails: |H1|² = 1
    /// below 1e-6, and |w² H1|² → (K_u C / ξ)² / w² above 1e8.
    #[test]
    fn lyapunov_matches_quadrature() {
        for (ks, cs) in [(1e2, 1e2), (1e3, 1e3), (1e4, 1e3), (1e5, 1e5), (1e2, 1e5)] {
            let c = car(ks, cs);
            let (rms, acc) = c.mean_squares().unwrap();
            let n = 400_000;
            let (u0, u1) = ((1e-6f64).ln(), (1e8f64).ln());
            let h = (u1 - u0) / n as f64;
            let (mut q1, mut q2) = (0.0, 0.0);
            for i in 0..=n {
                let w = (u0 + i as f64 * h).exp();
                let wt = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let g = c.h1(w).norm_sqr() * w; // dw = w du
                q1 += wt * g;
                q2 += wt * g * w.powi(4);
            }
            q1 = q1 * h / 3.0 + 1e-6; // ∫₀^{1e-6} |H1|² dw with |H1| = 1 there
            let (_, ku, cc, xi) = c.scaled();
            q2 = q2 * h / 3.0 + (ku * cc / xi).powi(2) / 1e8;
            assert!((q1 - rms).abs() < 1e-8 * rms, "ks={ks} cs={cs}: {q1} vs {rms}");
            assert!((q2 - acc).abs() < 1e-8 * acc, "ks={ks} cs={cs}: {q2} vs {acc}");
        }
    }

    /// The guard's promise: over a passenger car's range (log-uniform M_s 100–1000 kg,
    /// M_u 10–100 kg, k_u 5e4–5e5 N/m, k_s and c_s 1e2–1e5), every exact mean square is
    /// accepted and agrees with an independent quadrature of the closed forms (composite
    /// Simpson in ln w over the poles' span and four decades beyond, analytic tails) to 1e-6
    /// relative; and the reproductions of issue 11 are refused, not answered.
    #[test]
    fn guarded_solve_matches_quadrature_over_the_documented_range() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut log = |lo: f64, hi: f64| 10f64.powf(lo + (hi - lo) * uniform());
        for _ in 0..150 {
            let p = QuarterCarParams {
                ms: log(2.0, 3.0),
                mu: log(1.0, 2.0),
                kt: log(4.7, 5.7),
                ks: log(2.0, 5.0),
                cs: log(2.0, 5.0),
            };
            let c = p.build().unwrap();
            let (rms, acc) = c.mean_squares().unwrap_or_else(|e| panic!("{p:?}: {e}"));
            let mags: Vec<f64> = c.modes().unwrap().iter().map(|m| m.eigenvalue.norm()).collect();
            let lo = mags.iter().copied().fold(f64::INFINITY, f64::min) * 1e-4;
            let hi = mags.iter().copied().fold(0.0, f64::max) * 1e4;
            let n = 200_000;
            let (u0, u1) = (lo.ln(), hi.ln());
            let h = (u1 - u0) / n as f64;
            let (mut q1, mut q2) = (0.0, 0.0);
            for i in 0..=n {
                let w = (u0 + i as f64 * h).exp();
                let wt = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let g = c.h1(w).norm_sqr() * w;
                q1 += wt * g;
                q2 += wt * g * w.powi(4);
            }
            let (_, ku, cc, xi) = c.scaled();
            // Below `lo` |H1| = 1 (and |w² H1|² ≤ w⁴, negligible); above `hi`
            // |H1|² → (K_u C / ξ)² / w⁶ and |w² H1|² → (K_u C / ξ)² / w².
            let tail = (ku * cc / xi).powi(2);
            q1 = q1 * h / 3.0 + lo + tail / (5.0 * hi.powi(5));
            q2 = q2 * h / 3.0 + lo.powi(5) / 5.0 + tail / hi;
            assert!((q1 / rms - 1.0).abs() < 1e-6, "{p:?}: rms_h1 {rms} vs {q1}");
            assert!((q2 / acc - 1.0).abs() < 1e-6, "{p:?}: ms_acc {acc} vs {q2}");
        }
        for (ks, cs, ms, kt) in [
            (1e-15, 1e3, 250.0, 1e5),
            (1e-12, 1e3, 250.0, 1e5),
            (1e3, 1e20, 250.0, 1e5),
            (1e3, 1e3, 250.0, 1e-10),
        ] {
            let c =
                QuarterCarParams { ks, cs, ms, kt, ..QuarterCarParams::default() }.build().unwrap();
            let e = c.mean_squares().unwrap_err();
            assert!(matches!(e, ModelError::Inaccurate { .. }), "{e}");
            assert!(e.to_string().contains(&format!("k_s = {ks} N/m")), "{e}");
        }
    }

    /// Modes: for the body on its spring alone (stiff tyre limit) the classical
    /// sqrt(ks/ms) applies; here we check λ satisfies R(λ/j) = 0, i.e. the eigenvalues
    /// are the poles of the closed form.
    #[test]
    fn modes_are_poles_of_h1() {
        let c = car(1e4, 1e3);
        let modes = c.modes().unwrap();
        assert_eq!(modes.len(), 2);
        for m in &modes {
            // R(w) at complex w = -jλ must vanish; evaluate the polynomial directly.
            let (ks, ku, cc, xi) = c.scaled();
            let s = m.eigenvalue;
            // In s = jw: R = ξ s⁴ + (1+ξ) C s³ + (K_u + K_s ξ + K_s) s² + K_u C s + K_s K_u.
            let r = s.powi(4) * xi
                + s.powi(3) * ((1.0 + xi) * cc)
                + s.powi(2) * (ku + ks * xi + ks)
                + s * (ku * cc)
                + ks * ku;
            assert!(r.norm() < 1e-9 * (ks * ku), "{r}");
            assert!(m.damping_ratio > 0.0 && m.damping_ratio < 1.0);
        }
        // Body near sqrt(ks/ms)/2π ≈ 1.0 Hz, wheel near sqrt((ks+kt)/mu)/2π ≈ 10.6 Hz.
        assert!((modes[0].natural_hz - 1.0).abs() < 0.1);
        assert!((modes[1].natural_hz - 10.55).abs() < 0.5);
    }

    #[test]
    fn settling_from_rest_follows_the_slowest_mode() {
        let c = car(1e3, 1e3);
        let t = c.settling_time(1e-3, 0.1, 1e4).unwrap();
        // Covariance deficit decays like e^{2 Re λ t} for the slowest pole.
        let slow = c.modes().unwrap().iter().map(|m| -m.eigenvalue.re).fold(f64::MAX, f64::min);
        let bound = (1e3f64).ln() / (2.0 * slow);
        assert!(t > 0.3 * bound && t < 2.0 * bound, "t={t} bound={bound}");
    }
}
