use ridemap_control::{Bounds, Coefficients, DamperLaw};

use crate::Scheme;

/// Lanes per chunk. Lanes are stored and advanced in chunks of this many, so that a
/// chunk's state lives in registers for a whole block of steps. Each step depends on the
/// last, so one vector of lanes would wait on latency; 16 lanes (two AVX-512 vectors per
/// variable) keep independent work in flight without spilling the recorder's sums.
/// Measured on 2 cores, passive Euler lane-steps/s, plain / recording: 8 lanes 2.3e9 / -,
/// 16 lanes 4.0e9 / 3.1e9, 32 lanes 4.6e9 / 2.7e9; RK4 plain 8.8e8 at 16, 7.3e8 at 32.
pub const LANES: usize = 16;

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

/// Triangular-window averages of `x_s` and `x_u` recorded on the fly, one every `D`
/// steps: output `m` weighs the states at the start of steps `mD … (m+2)D − 1` by
/// `1, 2, …, D, D, …, 2, 1` (over `D (D+1)`), i.e. a boxcar of `D` convolved with one of
/// `D + 1`, response `B_D(f) B_{D+1}(f)` with `B_N(f) = sin(π f N dt) / (N sin(π f dt))`,
/// centred on step `(m+1) D − ½`. Twice a boxcar's attenuation of what aliases into the
/// band, for two multiply-adds per step and lane: how records are decimated for spectral
/// estimation.
#[derive(Debug, Clone, Default)]
struct ChunkRecord {
    sums: BlockSums,
    blocks: usize,
    prev_rise_xs: V,
    prev_rise_xu: V,
    xs: Vec<V>,
    xu: Vec<V>,
}

/// The running sums of the current block, copied into the kernel's locals for a block of
/// steps so that they can live in registers.
#[derive(Debug, Clone, Copy, Default)]
struct BlockSums {
    count: usize,
    sum_xs: V,
    sum_xu: V,
    /// Sum of the running sums: `Σ (D − k) x_k`, the block's falling-weight sum, built
    /// with adds alone.
    fall_xs: V,
    fall_xu: V,
}

/// Which instruction set the kernel runs with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Isa {
    /// The best the CPU offers, detected at run time (AVX-512, AVX2 + FMA, or baseline).
    #[default]
    Detect,
    /// The baseline of the build target (SSE2 on x86-64).
    Baseline,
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
    records: Vec<ChunkRecord>,
    record_every: usize,
    isa: Isa,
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
        let records = vec![ChunkRecord::default(); nchunks];
        Self {
            plant,
            dt,
            chunks,
            records,
            record_every: 0,
            isa: Isa::Detect,
            len: points.len(),
            accumulated: 0,
        }
    }

    /// Chooses the instruction set. The kernel's arithmetic is the same IEEE operations in
    /// the same order on every path (no contraction into FMA), so the bits are the same.
    /// By default, [`Isa::Detect`].
    pub fn set_isa(&mut self, isa: Isa) {
        self.isa = isa;
    }

    /// Records triangular averages of `x_s` and `x_u` (see [`Self::take_records`]) once every
    /// `every` steps of later [`advance_recording`](Self::advance_recording) calls. By
    /// default, nothing is recorded.
    pub fn record_every(&mut self, every: usize) {
        self.record_every = every.max(1);
    }

    /// Takes every lane's recorded `(x_s, x_u)` so far, in time order, and empties the
    /// records. Output `m` weighs the states at the start of the `m`-th to `(m+2)`-th
    /// blocks of `D` recorded steps by `1, 2, …, D, D, …, 1` over `D (D+1)`: a boxcar of `D`
    /// convolved with one of `D + 1`, centred `(m+1) D − ½` steps after recording began.
    pub fn take_records(&mut self) -> Vec<(Vec<f64>, Vec<f64>)> {
        let out = (0..self.len)
            .map(|i| {
                let (r, l) = (&self.records[i / LANES], i % LANES);
                (r.xs.iter().map(|v| v[l]).collect(), r.xu.iter().map(|v| v[l]).collect())
            })
            .collect();
        for r in &mut self.records {
            r.xs.clear();
            r.xu.clear();
        }
        out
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
        self.advance_impl::<L, false>(scheme, road, accumulate);
    }

    /// As [`advance`](Self::advance), and also records block means (see
    /// [`record_every`](Self::record_every)).
    pub fn advance_recording<L: DamperLaw>(
        &mut self,
        scheme: Scheme,
        road: &[f64],
        accumulate: bool,
    ) {
        self.advance_impl::<L, true>(scheme, road, accumulate);
    }

    fn advance_impl<L: DamperLaw, const REC: bool>(
        &mut self,
        scheme: Scheme,
        road: &[f64],
        accumulate: bool,
    ) {
        let step = Step::<L, REC> {
            chunks: &mut self.chunks,
            records: &mut self.records,
            every: self.record_every.max(1),
            plant: self.plant,
            dt: self.dt,
            road,
            scheme,
            accumulate,
            law: std::marker::PhantomData,
        };
        match self.isa {
            Isa::Detect => pulp::Arch::new().dispatch(step),
            Isa::Baseline => step.run(),
        }
        if accumulate {
            self.accumulated += road.len() as u64;
        }
    }
}

/// One call of the kernel over every chunk, as a `pulp` operation so that it is compiled
/// once per instruction set and chosen at run time.
struct Step<'a, L, const REC: bool> {
    chunks: &'a mut [Chunk],
    records: &'a mut [ChunkRecord],
    every: usize,
    plant: Plant,
    dt: f64,
    road: &'a [f64],
    scheme: Scheme,
    accumulate: bool,
    law: std::marker::PhantomData<L>,
}

impl<L: DamperLaw, const REC: bool> Step<'_, L, REC> {
    #[inline(always)]
    fn run(self) {
        let (p, dt, every, road) = (self.plant, self.dt, self.every, self.road);
        for (ch, rec) in self.chunks.iter_mut().zip(self.records.iter_mut()) {
            match (self.scheme, self.accumulate) {
                (Scheme::Euler, true) => euler::<L, true, REC>(ch, rec, every, &p, dt, road),
                (Scheme::Euler, false) => euler::<L, false, REC>(ch, rec, every, &p, dt, road),
                (Scheme::Rk4, true) => rk4::<L, true, REC>(ch, rec, every, &p, dt, road),
                (Scheme::Rk4, false) => rk4::<L, false, REC>(ch, rec, every, &p, dt, road),
            }
        }
    }
}

impl<L: DamperLaw, const REC: bool> pulp::WithSimd for Step<'_, L, REC> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.run();
    }
}

/// Suspension force on the wheel (spring + damper), N.
#[inline(always)]
fn suspension<L: DamperLaw>(ch: &Chunk, l: usize, xs: f64, xu: f64, vs: f64, vu: f64) -> f64 {
    let co = Coefficients { nominal: ch.nominal[l], low: ch.low[l], high: ch.high[l] };
    L::force(&co, vs, vu) + ch.ks[l] * (xs - xu)
}

/// Adds the step's starting state to the block's plain and rising-weight sums; at a block's
/// end emits `(rise_prev + (D+1) sum − rise) / (D (D+1))`, the triangular average over this
/// block and the one before.
#[inline(always)]
fn record<const REC: bool>(
    sums: &mut BlockSums,
    rec: &mut ChunkRecord,
    every: usize,
    xs: &V,
    xu: &V,
) {
    if REC {
        for l in 0..LANES {
            sums.sum_xs[l] += xs[l];
            sums.sum_xu[l] += xu[l];
            sums.fall_xs[l] += sums.sum_xs[l];
            sums.fall_xu[l] += sums.sum_xu[l];
        }
        sums.count += 1;
        if sums.count == every {
            // By value, so that the sums' address never escapes the hot loop and they can
            // stay in registers between block ends.
            emit(*sums, rec, every);
            *sums = BlockSums::default();
        }
    }
}

/// Ends a block: pushes the triangular average over it and the block before. The
/// block's rising-weight sum `Σ (k+1) x_k` is `(D+1) S − F`; the output is
/// `rise_prev + F` over `D (D+1)`.
#[inline(never)]
fn emit(sums: BlockSums, rec: &mut ChunkRecord, every: usize) {
    let d = every as f64;
    let norm = 1.0 / (d * (d + 1.0));
    if rec.blocks > 0 {
        let tri = |prev: &V, fall: &V| -> V { std::array::from_fn(|l| (prev[l] + fall[l]) * norm) };
        rec.xs.push(tri(&rec.prev_rise_xs, &sums.fall_xs));
        rec.xu.push(tri(&rec.prev_rise_xu, &sums.fall_xu));
    }
    rec.prev_rise_xs = std::array::from_fn(|l| (d + 1.0) * sums.sum_xs[l] - sums.fall_xs[l]);
    rec.prev_rise_xu = std::array::from_fn(|l| (d + 1.0) * sums.sum_xu[l] - sums.fall_xu[l]);
    rec.blocks += 1;
}

/// The kernel loop both schemes share: the chunk's state and sums live in locals for the
/// block; each step records, then advances every lane with `step` (from the lane's state
/// `[x_s, x_u, v_s, v_u]` and the road sample to the next state and the body acceleration
/// at the start of the step) and accumulates.
#[inline(always)]
fn kernel<const ACC: bool, const REC: bool>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    every: usize,
    road: &[f64],
    step: impl Fn(&Chunk, usize, f64, [f64; 4]) -> ([f64; 4], f64),
) {
    let (mut xs, mut xu, mut vs, mut vu) = (ch.xs, ch.xu, ch.vs, ch.vu);
    let (mut s1, mut s2) = (ch.sum_xs2, ch.sum_as2);
    let mut sums = rec.sums;
    for &z in road {
        record::<REC>(&mut sums, rec, every, &xs, &xu);
        for l in 0..LANES {
            let ([x, u, v, w], a_s) = step(ch, l, z, [xs[l], xu[l], vs[l], vu[l]]);
            if ACC {
                s1[l] += xs[l] * xs[l];
                s2[l] += a_s * a_s;
            }
            (xs[l], xu[l], vs[l], vu[l]) = (x, u, v, w);
        }
    }
    (ch.xs, ch.xu, ch.vs, ch.vu) = (xs, xu, vs, vu);
    (ch.sum_xs2, ch.sum_as2) = (s1, s2);
    rec.sums = sums;
}

#[inline(always)]
fn euler<L: DamperLaw, const ACC: bool, const REC: bool>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    every: usize,
    p: &Plant,
    dt: f64,
    road: &[f64],
) {
    let (inv_ms, inv_mu, kt) = (1.0 / p.ms, 1.0 / p.mu, p.kt);
    kernel::<ACC, REC>(ch, rec, every, road, |ch, l, z, [x, u, v, w]| {
        let f = suspension::<L>(ch, l, x, u, v, w);
        let a_s = -f * inv_ms;
        let a_u = (f + kt * (z - u)) * inv_mu;
        ([x + dt * v, u + dt * w, v + dt * a_s, w + dt * a_u], a_s)
    });
}

#[inline(always)]
fn rk4<L: DamperLaw, const ACC: bool, const REC: bool>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    every: usize,
    p: &Plant,
    dt: f64,
    road: &[f64],
) {
    let (inv_ms, inv_mu, kt) = (1.0 / p.ms, 1.0 / p.mu, p.kt);
    let (h2, h6) = (0.5 * dt, dt / 6.0);
    kernel::<ACC, REC>(ch, rec, every, road, |ch, l, z, [x0, u0, v0, w0]| {
        let acc = |xs: f64, xu: f64, vs: f64, vu: f64| {
            let f = suspension::<L>(ch, l, xs, xu, vs, vu);
            (-f * inv_ms, (f + kt * (z - xu)) * inv_mu)
        };
        let (a1, b1) = acc(x0, u0, v0, w0);
        let (x1, u1, v1, w1) = (x0 + h2 * v0, u0 + h2 * w0, v0 + h2 * a1, w0 + h2 * b1);
        let (a2, b2) = acc(x1, u1, v1, w1);
        let (x2, u2, v2, w2) = (x0 + h2 * v1, u0 + h2 * w1, v0 + h2 * a2, w0 + h2 * b2);
        let (a3, b3) = acc(x2, u2, v2, w2);
        let (x3, u3, v3, w3) = (x0 + dt * v2, u0 + dt * w2, v0 + dt * a3, w0 + dt * b3);
        let (a4, b4) = acc(x3, u3, v3, w3);
        let next = [
            x0 + h6 * (v0 + 2.0 * (v1 + v2) + v3),
            u0 + h6 * (w0 + 2.0 * (w1 + w2) + w3),
            v0 + h6 * (a1 + 2.0 * (a2 + a3) + a4),
            w0 + h6 * (b1 + 2.0 * (b2 + b3) + b4),
        ];
        (next, a1)
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridemap_control::{Control, Groundhook, Passive, Skyhook};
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

    /// Recorded values are the triangular averages of the states at the start of each
    /// step, and recording does not change the trajectory.
    #[test]
    fn records_block_means() {
        let pts = [(1e4, 1e3), (2e3, 300.0)];
        let road: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
        let mut rec = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-3);
        rec.record_every(10);
        let mut step = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-3);
        let mut states = vec![Vec::new(); 2];
        for &z in &road {
            for (i, s) in states.iter_mut().enumerate() {
                s.push(step.state(i));
            }
            step.advance::<Skyhook>(Scheme::Euler, &[z], false);
        }
        rec.advance_recording::<Skyhook>(Scheme::Euler, &road[..337], false);
        rec.advance_recording::<Skyhook>(Scheme::Euler, &road[337..], false);
        assert_eq!(rec.state(1), step.state(1));
        let records = rec.take_records();
        assert!(rec.take_records().iter().all(|r| r.0.is_empty()));
        for (i, (xs, xu)) in records.iter().enumerate() {
            assert_eq!(xs.len(), 99);
            let weight = |j: usize| if j < 10 { j + 1 } else { 20 - j } as f64 / 110.0;
            for m in [0, 41, 98] {
                let want_s: f64 = (0..20).map(|j| weight(j) * states[i][10 * m + j][0]).sum();
                let want_u: f64 = (0..20).map(|j| weight(j) * states[i][10 * m + j][1]).sum();
                assert!((xs[m] - want_s).abs() <= 1e-13 * want_s.abs().max(1e-12), "{m}");
                assert!((xu[m] - want_u).abs() <= 1e-13 * want_u.abs().max(1e-12), "{m}");
            }
        }
    }

    /// Every instruction set gives the same bits, for every law and scheme.
    #[test]
    fn instruction_sets_agree_bit_for_bit() {
        let pts: Vec<(f64, f64)> =
            (0..11).map(|i| (1e2 * 2f64.powi(i), 1e5 / 2f64.powi(i))).collect();
        let road: Vec<f64> = (0..3000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
        fn run<L: DamperLaw>(
            pts: &[(f64, f64)],
            road: &[f64],
            scheme: Scheme,
            isa: Isa,
        ) -> LaneBatch {
            let mut b = LaneBatch::new(
                Plant { ms: 250.0, mu: 25.0, kt: 1e5 },
                pts,
                Bounds::default(),
                1e-4,
            );
            b.set_isa(isa);
            b.record_every(7);
            b.advance_recording::<L>(scheme, road, true);
            b
        }
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let (mut a, mut b) = (
                run::<Groundhook>(&pts, &road, scheme, Isa::Detect),
                run::<Groundhook>(&pts, &road, scheme, Isa::Baseline),
            );
            for i in 0..pts.len() {
                assert_eq!(a.state(i), b.state(i));
                assert_eq!(a.sums(i), b.sums(i));
            }
            assert_eq!(a.take_records(), b.take_records());
            let (a, b) = (
                run::<Passive>(&pts, &road, scheme, Isa::Detect),
                run::<Passive>(&pts, &road, scheme, Isa::Baseline),
            );
            assert_eq!(a.state(3), b.state(3));
        }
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
