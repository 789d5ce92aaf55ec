use ridemap_control::{Bounds, Coefficients, DamperLaw};

use crate::Scheme;

/// Lanes per chunk. Lanes are stored and advanced in chunks of this many, so that a
/// chunk's state lives in registers for a whole block of steps.
pub const LANES: usize = 8;

type V = [f64; LANES];

/// The parts of the car every lane shares: masses and tyre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// Sprung mass, kg.
    pub ms: f64,
    /// Unsprung mass, kg.
    pub mu: f64,
    /// Tyre stiffness, N/m.
    pub kt: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Chunk {
    ks: V,
    nominal: V,
    low: V,
    high: V,
    xs: V,
    xu: V,
    vs: V,
    vu: V,
    sum_xs2: V,
    sum_as2: V,
}

/// A batch of grid points (lanes) advanced together over one shared road.
///
/// Each lane's arithmetic is independent of the others, so a lane's result does not depend
/// on which batch it is in or on how batches are spread over threads.
#[derive(Debug, Clone)]
pub struct LaneBatch {
    plant: Plant,
    dt: f64,
    chunks: Vec<Chunk>,
    len: usize,
    accumulated: u64,
}

impl LaneBatch {
    /// A batch at rest for the points `(k_s, c_nom)`, with the damper bounds for
    /// semi-active laws, stepping `dt` seconds. Padding lanes repeat the last point.
    pub fn new(plant: Plant, points: &[(f64, f64)], bounds: Bounds, dt: f64) -> Self {
        let nchunks = points.len().div_ceil(LANES);
        let mut chunks = vec![Chunk::default(); nchunks];
        for c in 0..nchunks {
            for l in 0..LANES {
                let (ks, cn) = points[(c * LANES + l).min(points.len() - 1)];
                let co = Coefficients::new(cn, bounds);
                let ch = &mut chunks[c];
                ch.ks[l] = ks;
                ch.nominal[l] = co.nominal;
                ch.low[l] = co.low;
                ch.high[l] = co.high;
            }
        }
        Self { plant, dt, chunks, len: points.len(), accumulated: 0 }
    }

    /// Number of lanes (points).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the batch has no lanes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Steps accumulated into the mean-square sums so far.
    pub fn accumulated_steps(&self) -> u64 {
        self.accumulated
    }

    /// State `[x_s, x_u, v_s, v_u]` of lane `i`.
    pub fn state(&self, i: usize) -> [f64; 4] {
        let (c, l) = (&self.chunks[i / LANES], i % LANES);
        [c.xs[l], c.xu[l], c.vs[l], c.vu[l]]
    }

    /// Accumulated `(Σ x_s², Σ a_s²)` of lane `i`.
    pub fn sums(&self, i: usize) -> (f64, f64) {
        let (c, l) = (&self.chunks[i / LANES], i % LANES);
        (c.sum_xs2[l], c.sum_as2[l])
    }

    /// The first lane whose state is not finite, if any.
    pub fn first_non_finite(&self) -> Option<usize> {
        (0..self.len).find(|&i| !self.state(i).iter().all(|v| v.is_finite()))
    }

    /// Advances every lane by `road.len()` steps, one road sample per step. With
    /// `accumulate`, adds each step's starting `x_s²` and `a_s²` to the sums.
    pub fn advance<L: DamperLaw>(&mut self, scheme: Scheme, road: &[f64], accumulate: bool) {
        let (p, dt) = (self.plant, self.dt);
        for ch in &mut self.chunks {
            match (scheme, accumulate) {
                (Scheme::Euler, true) => euler::<L, true>(ch, &p, dt, road),
                (Scheme::Euler, false) => euler::<L, false>(ch, &p, dt, road),
                (Scheme::Rk4, true) => rk4::<L, true>(ch, &p, dt, road),
                (Scheme::Rk4, false) => rk4::<L, false>(ch, &p, dt, road),
            }
        }
        if accumulate {
            self.accumulated += road.len() as u64;
        }
    }
}

/// Suspension force on the wheel (spring + damper), N.
#[inline(always)]
fn suspension<L: DamperLaw>(ch: &Chunk, l: usize, xs: f64, xu: f64, vs: f64, vu: f64) -> f64 {
    let co = Coefficients { nominal: ch.nominal[l], low: ch.low[l], high: ch.high[l] };
    L::force(&co, vs, vu) + ch.ks[l] * (xs - xu)
}

#[inline(never)]
fn euler<L: DamperLaw, const ACC: bool>(ch: &mut Chunk, p: &Plant, dt: f64, road: &[f64]) {
    let (inv_ms, inv_mu, kt) = (1.0 / p.ms, 1.0 / p.mu, p.kt);
    let (mut xs, mut xu, mut vs, mut vu) = (ch.xs, ch.xu, ch.vs, ch.vu);
    let (mut s1, mut s2) = (ch.sum_xs2, ch.sum_as2);
    for &z in road {
        for l in 0..LANES {
            let f = suspension::<L>(ch, l, xs[l], xu[l], vs[l], vu[l]);
            let a_s = -f * inv_ms;
            let a_u = (f + kt * (z - xu[l])) * inv_mu;
            if ACC {
                s1[l] += xs[l] * xs[l];
                s2[l] += a_s * a_s;
            }
            xs[l] += dt * vs[l];
            xu[l] += dt * vu[l];
            vs[l] += dt * a_s;
            vu[l] += dt * a_u;
        }
    }
    (ch.xs, ch.xu, ch.vs, ch.vu) = (xs, xu, vs, vu);
    (ch.sum_xs2, ch.sum_as2) = (s1, s2);
}

#[inline(never)]
fn rk4<L: DamperLaw, const ACC: bool>(ch: &mut Chunk, p: &Plant, dt: f64, road: &[f64]) {
    let (inv_ms, inv_mu, kt) = (1.0 / p.ms, 1.0 / p.mu, p.kt);
    let (h2, h6) = (0.5 * dt, dt / 6.0);
    let (mut xs, mut xu, mut vs, mut vu) = (ch.xs, ch.xu, ch.vs, ch.vu);
    let (mut s1, mut s2) = (ch.sum_xs2, ch.sum_as2);
    for &z in road {
        for l in 0..LANES {
            let acc = |xs: f64, xu: f64, vs: f64, vu: f64| {
                let f = suspension::<L>(ch, l, xs, xu, vs, vu);
                (-f * inv_ms, (f + kt * (z - xu)) * inv_mu)
            };
            let (x0, u0, v0, w0) = (xs[l], xu[l], vs[l], vu[l]);
            let (a1, b1) = acc(x0, u0, v0, w0);
            let (x1, u1, v1, w1) = (x0 + h2 * v0, u0 + h2 * w0, v0 + h2 * a1, w0 + h2 * b1);
            let (a2, b2) = acc(x1, u1, v1, w1);
            let (x2, u2, v2, w2) = (x0 + h2 * v1, u0 + h2 * w1, v0 + h2 * a2, w0 + h2 * b2);
            let (a3, b3) = acc(x2, u2, v2, w2);
            let (x3, u3, v3, w3) = (x0 + dt * v2, u0 + dt * w2, v0 + dt * a3, w0 + dt * b3);
            let (a4, b4) = acc(x3, u3, v3, w3);
            if ACC {
                s1[l] += x0 * x0;
                s2[l] += a1 * a1;
            }
            xs[l] = x0 + h6 * (v0 + 2.0 * (v1 + v2) + v3);
            xu[l] = u0 + h6 * (w0 + 2.0 * (w1 + w2) + w3);
            vs[l] = v0 + h6 * (a1 + 2.0 * (a2 + a3) + a4);
            vu[l] = w0 + h6 * (b1 + 2.0 * (b2 + b3) + b4);
        }
    }
    (ch.xs, ch.xu, ch.vs, ch.vu) = (xs, xu, vs, vu);
    (ch.sum_xs2, ch.sum_as2) = (s1, s2);
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridemap_control::{Control, Passive, Skyhook};
    use ridemap_model::{QuarterCar, linalg::expm};

    fn plant() -> Plant {
        Plant { ms: 250.0, mu: 25.0, kt: 1e5 }
    }

    /// Exact response to a road step of height h from rest: x(t) = x_eq + e^{At}(0 − x_eq),
    /// x_eq = [h, h, 0, 0]. The error at T shrinks with the scheme's order.
    #[test]
    fn convergence_order_on_a_road_step() {
        let (ks, cs, h, t_end) = (2e4, 1500.0, 0.01, 0.4);
        let car = QuarterCar::new(ks, cs).unwrap();
        let e = expm(&car.state_space().a, t_end);
        let exact: Vec<f64> =
            (0..4).map(|i| h * [1.0, 1.0, 0.0, 0.0][i] - h * (e[(i, 0)] + e[(i, 1)])).collect();
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let err = |n: usize| {
                let mut b =
                    LaneBatch::new(plant(), &[(ks, cs)], Bounds::default(), t_end / n as f64);
                b.advance::<Passive>(scheme, &vec![h; n], false);
                let s = b.state(0);
                // Error in x_s relative to the step height.
                (s[0] - exact[0]).abs() / h
            };
            // Step counts in each scheme's asymptotic range, above round-off.
            let n = if scheme == Scheme::Euler { 4000 } else { 100 };
            let (e1, e2) = (err(n), err(2 * n));
            let order = (e1 / e2).log2();
            let want = scheme.order() as f64;
            assert!((order - want).abs() < 0.15, "{scheme}: order {order} ({e1:e}, {e2:e})");
        }
    }

    /// Lanes are independent: a lane gives the same bits alone or among others, and padding
    /// does not leak.
    #[test]
    fn lanes_are_independent() {
        let pts: Vec<(f64, f64)> =
            (0..13).map(|i| (1e3 * (i + 1) as f64, 500.0 + 100.0 * i as f64)).collect();
        let road: Vec<f64> = (0..5000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
        let mut all = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
        all.advance::<Skyhook>(Scheme::Rk4, &road, true);
        for (i, &p) in pts.iter().enumerate() {
            let mut one = LaneBatch::new(plant(), &[p], Bounds::default(), 1e-4);
            one.advance::<Skyhook>(Scheme::Rk4, &road, true);
            assert_eq!(one.state(0), all.state(i));
            assert_eq!(one.sums(0), all.sums(i));
        }
        // Advancing in two blocks is the same as one.
        let mut split = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
        split.advance::<Skyhook>(Scheme::Rk4, &road[..1234], true);
        split.advance::<Skyhook>(Scheme::Rk4, &road[1234..], true);
        assert_eq!(split.state(5), all.state(5));
        assert_eq!(split.accumulated_steps(), 5000);
    }

    /// Passive Euler in the batch is the step map Φ, Γ of the scheme, to round-off.
    #[test]
    fn batch_matches_step_matrices() {
        let car = QuarterCar::new(5e3, 800.0).unwrap();
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let (phi, gamma) = scheme.step_matrices(&car, 1e-3);
            let road = [0.01, -0.02, 0.005, 0.0, 0.03];
            let mut b = LaneBatch::new(plant(), &[(5e3, 800.0)], Bounds::default(), 1e-3);
            let mut x = [0.0; 4];
            for &z in &road {
                b.advance::<Passive>(scheme, &[z], false);
                x = std::array::from_fn(|i| {
                    (0..4).map(|j| phi[(i, j)] * x[j]).sum::<f64>() + gamma[i] * z
                });
            }
            let s = b.state(0);
            for i in 0..4 {
                assert!((s[i] - x[i]).abs() < 1e-12 * x[i].abs().max(1e-6), "{scheme} {i}");
            }
        }
        assert!(!Control::Passive.is_semi_active());
    }
}
