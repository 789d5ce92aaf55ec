use std::marker::PhantomData;

use ridemap_control::{Bounds, Coefficients, DamperLaw};

use crate::Scheme;

/// Lanes per chunk. Lanes are stored and advanced in chunks of this many, so that a
/// chunk's state lives in registers for a whole block of steps. Each step depends on the
/// last, so one vector of lanes would wait on latency; 16 lanes (two AVX-512 vectors per
/// variable) hold the recorder's sums without spilling, and plain Euler runs two chunks
/// at a time. Measured on 2 cores with the scaled, fused kernel, passive Euler
/// lane-steps/s, plain / recording: chunks of 16 (plain in pairs) 8.9e9 / 4.9e9; chunks
/// of 32 8.8e9 / 3.3e9 (the recorder spills).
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

/// A chunk's lanes in the kernel's scaled units: velocities carried as `w = dt · v` (the
/// step's displacement) and forces as `dt² F / M_s` (the step's change of `w_s`), so that
/// one passive Euler step, with its two time-domain sums, is six multiplies or
/// multiply-adds and six adds per lane. The scaling is exact
/// algebra, not an approximation; only the rounding differs from the textbook form.
#[derive(Debug, Clone, Copy, Default)]
struct Chunk {
    /// `dt² k_s / M_s`.
    ke: V,
    /// Damper coefficients as `dt c / M_s` (nominal, floor, ceiling): times a `w`
    /// difference they give `dt² F / M_s`.
    nominal: V,
    low: V,
    high: V,
    xs: V,
    xu: V,
    /// `dt · v_s`.
    ws: V,
    /// `dt · v_u`.
    wu: V,
    sum_xs2: V,
    /// `Σ (dt² a_s)²`.
    sum_g2: V,
}

/// Triangular-window averages of `x_s` and `x_u` recorded on the fly, one every `D`
/// steps: output `m` weighs the states at the start of steps `mD … (m+2)D − 1` by
/// `1, 2, …, D, D, …, 2, 1` (over `D (D+1)`), i.e. a boxcar of `D` convolved with one of
/// `D + 1`, response `B_D(f) B_{D+1}(f)` with `B_N(f) = sin(π f N dt) / (N sin(π f dt))`,
/// centred on step `(m+1) D − ½`. Twice a boxcar's attenuation of what aliases into the
/// band, for two multiply-adds and two adds per step and lane: how records are decimated for spectral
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
    /// The block's rising-weight sums `Σ (k+1) x_k`, one multiply-add per step: with the
    /// plain sums' adds that balances the FMA and add units.
    rise_xs: V,
    rise_xu: V,
}

/// Which instruction set the kernel runs with.
///
/// With FMA (AVX2 + FMA and AVX-512) each multiply-add is fused, one rounding; the
/// baseline rounds the product and the sum separately. The fused paths agree bit for bit
/// with each other, and differ from the baseline by rounding alone (bounded and tested).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Isa {
    /// The best the CPU offers, detected at run time (AVX-512, AVX2 + FMA, or baseline).
    #[default]
    Detect,
    /// AVX2 + FMA even where AVX-512 is available (the baseline where it is not): for
    /// tests and diagnostics of the dispatch.
    Avx2,
    /// The baseline of the build target (SSE2 on x86-64), unfused.
    Baseline,
}

/// A batch of grid points (lanes) advanced together over one shared road, or one road per
/// lane column.
///
/// Each lane's arithmetic is independent of the others, so a lane's result does not depend
/// on which batch it is in or on how batches are spread over threads.
#[derive(Debug, Clone)]
pub struct LaneBatch {
    scaled: Scaled,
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
        let (w, f) = (dt / plant.ms, dt * dt / plant.ms);
        for c in 0..nchunks {
            for l in 0..LANES {
                let (ks, cn) = points[(c * LANES + l).min(points.len() - 1)];
                let co = Coefficients::new(cn, bounds);
                let ch = &mut chunks[c];
                ch.ke[l] = f * ks;
                ch.nominal[l] = w * co.nominal;
                ch.low[l] = w * co.low;
                ch.high[l] = w * co.high;
            }
        }
        let records = vec![ChunkRecord::default(); nchunks];
        Self {
            scaled: Scaled { r: plant.ms / plant.mu, t2: dt * dt * plant.kt / plant.mu },
            dt,
            chunks,
            records,
            record_every: 0,
            isa: Isa::Detect,
            len: points.len(),
            accumulated: 0,
        }
    }

    /// Chooses the instruction set (see [`Isa`] for what it changes in the bits). By
    /// default, [`Isa::Detect`].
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
        let mut out = Vec::new();
        self.take_records_into(&mut out);
        out
    }

    /// As [`take_records`](Self::take_records), into `out` (resized to one pair per lane),
    /// reusing its vectors' memory: for callers that take records run after run.
    pub fn take_records_into(&mut self, out: &mut Vec<(Vec<f64>, Vec<f64>)>) {
        out.resize_with(self.len, Default::default);
        for (xs, xu) in out.iter_mut() {
            xs.clear();
            xu.clear();
        }
        // Row by row, so that each chunk's records are read once, not once per lane.
        for (r, lanes) in self.records.iter().zip(out.chunks_mut(LANES)) {
            for (vs, vu) in r.xs.iter().zip(&r.xu) {
                for (l, (xs, xu)) in lanes.iter_mut().enumerate() {
                    xs.push(vs[l]);
                    xu.push(vu[l]);
                }
            }
        }
        for r in &mut self.records {
            r.xs.clear();
            r.xu.clear();
        }
    }

    /// Makes room for `outputs` more records per lane, so that recording a long run does
    /// not grow (and copy) them step by step.
    pub fn reserve_records(&mut self, outputs: usize) {
        for r in &mut self.records {
            r.xs.reserve(outputs);
            r.xu.reserve(outputs);
        }
    }

    /// Returns every lane to rest and empties the sums and records, as a new batch of the
    /// same points, keeping the records' memory: for simulating run after run.
    pub fn reset(&mut self) {
        for ch in &mut self.chunks {
            store(ch, [[0.0; LANES]; 6]);
        }
        for r in &mut self.records {
            r.xs.clear();
            r.xu.clear();
            let (xs, xu) = (std::mem::take(&mut r.xs), std::mem::take(&mut r.xu));
            *r = ChunkRecord { xs, xu, ..ChunkRecord::default() };
        }
        self.accumulated = 0;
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
        [c.xs[l], c.xu[l], c.ws[l] / self.dt, c.wu[l] / self.dt]
    }

    /// Accumulated `(Σ x_s², Σ a_s²)` of lane `i`.
    pub fn sums(&self, i: usize) -> (f64, f64) {
        let (c, l) = (&self.chunks[i / LANES], i % LANES);
        (c.sum_xs2[l], c.sum_g2[l] / self.dt.powi(4))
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

    /// As [`advance`](Self::advance) with a road per lane column: at step `t`, lane `i`
    /// of every chunk sees `road[t][i % LANES]`. For lanes that are many points each
    /// over its own road (a chunk of one point over `LANES` independent roads).
    pub fn advance_per_lane<L: DamperLaw>(
        &mut self,
        scheme: Scheme,
        road: &[[f64; LANES]],
        accumulate: bool,
    ) {
        self.advance_impl::<L, false>(scheme, road, accumulate);
    }

    /// As [`advance_per_lane`](Self::advance_per_lane), and also records block means.
    pub fn advance_recording_per_lane<L: DamperLaw>(
        &mut self,
        scheme: Scheme,
        road: &[[f64; LANES]],
        accumulate: bool,
    ) {
        self.advance_impl::<L, true>(scheme, road, accumulate);
    }

    fn advance_impl<L: DamperLaw, const REC: bool>(
        &mut self,
        scheme: Scheme,
        road: impl RoadSamples,
        accumulate: bool,
    ) {
        let scaled = self.scaled;
        macro_rules! step {
            ($m:ty) => {
                Step::<L, REC, $m, _> {
                    chunks: &mut self.chunks,
                    records: &mut self.records,
                    every: self.record_every.max(1),
                    scaled,
                    road,
                    scheme,
                    accumulate,
                    law: PhantomData,
                }
            };
        }
        #[cfg(target_arch = "x86_64")]
        match (self.isa, pulp::x86::V3::try_new()) {
            (Isa::Detect, Some(_)) => pulp::Arch::new().dispatch(step!(Fused)),
            (Isa::Avx2, Some(v3)) => pulp::Simd::vectorize(v3, step!(Fused)),
            (Isa::Baseline, _) | (_, None) => step!(Separate).run(),
        }
        // Elsewhere the x86 paths do not exist; the unfused step is the portable one.
        #[cfg(not(target_arch = "x86_64"))]
        step!(Separate).run();
        if accumulate {
            self.accumulated += road.len() as u64;
        }
    }
}

/// The road samples of a block of steps: one per step shared by every lane, or one per
/// lane column.
trait RoadSamples: Copy {
    /// What one step gives.
    type Row: Copy;
    /// Steps in the block.
    fn len(self) -> usize;
    /// The rows in time order.
    fn rows(self) -> impl Iterator<Item = Self::Row>;
    /// Lane `l`'s sample from a row.
    fn lane(row: Self::Row, l: usize) -> f64;
}

impl RoadSamples for &[f64] {
    type Row = f64;
    fn len(self) -> usize {
        <[f64]>::len(self)
    }
    #[inline(always)]
    fn rows(self) -> impl Iterator<Item = f64> {
        self.iter().copied()
    }
    #[inline(always)]
    fn lane(row: f64, _: usize) -> f64 {
        row
    }
}

impl<'a> RoadSamples for &'a [V] {
    type Row = &'a V;
    fn len(self) -> usize {
        <[V]>::len(self)
    }
    #[inline(always)]
    fn rows(self) -> impl Iterator<Item = &'a V> {
        self.iter()
    }
    #[inline(always)]
    fn lane(row: &'a V, l: usize) -> f64 {
        row[l]
    }
}

/// Plant constants of the scaled step: `M_s / M_u` and `dt² k_t / M_u`.
#[derive(Debug, Clone, Copy)]
struct Scaled {
    r: f64,
    t2: f64,
}

/// A multiply-add, fused or not.
trait Madd {
    fn madd(a: f64, b: f64, c: f64) -> f64;
}

/// One rounding (FMA): only where the instruction exists, or it would be a library call.
struct Fused;
impl Madd for Fused {
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

/// Two roundings.
struct Separate;
impl Madd for Separate {
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
}

/// One call of the kernel over every chunk, as a `pulp` operation so that it is compiled
/// once per instruction set and chosen at run time.
struct Step<'a, L, const REC: bool, M, R> {
    chunks: &'a mut [Chunk],
    records: &'a mut [ChunkRecord],
    every: usize,
    scaled: Scaled,
    road: R,
    scheme: Scheme,
    accumulate: bool,
    law: PhantomData<(L, M)>,
}

impl<L: DamperLaw, const REC: bool, M: Madd, R: RoadSamples> Step<'_, L, REC, M, R> {
    #[inline(always)]
    fn run(self) {
        let (p, every, road) = (self.scaled, self.every, self.road);
        if self.scheme == Scheme::Euler && !REC {
            // Two chunks at a time: 32 lanes of independent work hide the step's latency
            // chain, and without a recorder's sums they still fit in the registers.
            let mut pairs = self.chunks.chunks_exact_mut(2);
            for pair in &mut pairs {
                let [a, b] = pair else { unreachable!("pairs") };
                match self.accumulate {
                    true => euler_pair::<L, M, R, true>(a, b, p, road),
                    false => euler_pair::<L, M, R, false>(a, b, p, road),
                }
            }
            if let ([ch], Some(rec)) = (pairs.into_remainder(), self.records.last_mut()) {
                match self.accumulate {
                    true => euler::<L, M, R, true, false>(ch, rec, every, p, road),
                    false => euler::<L, M, R, false, false>(ch, rec, every, p, road),
                }
            }
            return;
        }
        for (ch, rec) in self.chunks.iter_mut().zip(self.records.iter_mut()) {
            match (self.scheme, self.accumulate) {
                (Scheme::Euler, true) => euler::<L, M, R, true, REC>(ch, rec, every, p, road),
                (Scheme::Euler, false) => euler::<L, M, R, false, REC>(ch, rec, every, p, road),
                (Scheme::Rk4, true) => rk4::<L, M, R, true, REC>(ch, rec, every, p, road),
                (Scheme::Rk4, false) => rk4::<L, M, R, false, REC>(ch, rec, every, p, road),
            }
        }
    }
}

impl<L: DamperLaw, const REC: bool, M: Madd, R: RoadSamples> pulp::WithSimd
    for Step<'_, L, REC, M, R>
{
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.run();
    }
}

/// `dt² / M_s` times the suspension force on the wheel (damper + spring), i.e. the step's
/// change of `w_s` with its sign flipped, from the scaled state.
#[inline(always)]
fn suspension<L: DamperLaw, M: Madd>(
    ch: &Chunk,
    l: usize,
    xs: f64,
    xu: f64,
    ws: f64,
    wu: f64,
) -> f64 {
    let co = Coefficients { nominal: ch.nominal[l], low: ch.low[l], high: ch.high[l] };
    // The laws' forces are products of a coefficient and a velocity (clamped between
    // such products), so `dt / M_s` coefficients times `dt`-scaled velocities give
    // `dt² F / M_s`: both factors are positive.
    M::madd(ch.ke[l], xs - xu, L::force(&co, ws, wu))
}

/// Adds the step's starting state to the block's plain and rising-weight sums; at a block's
/// end emits `(rise_prev + (D+1) sum − rise) / (D (D+1))`, the triangular average over this
/// block and the one before.
#[inline(always)]
fn record<M: Madd, const REC: bool>(
    sums: &mut BlockSums,
    rec: &mut ChunkRecord,
    every: usize,
    xs: &V,
    xu: &V,
) {
    if REC {
        let k = (sums.count + 1) as f64;
        for l in 0..LANES {
            sums.sum_xs[l] += xs[l];
            sums.sum_xu[l] += xu[l];
            sums.rise_xs[l] = M::madd(k, xs[l], sums.rise_xs[l]);
            sums.rise_xu[l] = M::madd(k, xu[l], sums.rise_xu[l]);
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
/// block's falling-weight sum `Σ (D − k) x_k` is `(D+1) S − R`; the output is
/// `R_prev + (D+1) S − R` over `D (D+1)`.
#[inline(never)]
fn emit(sums: BlockSums, rec: &mut ChunkRecord, every: usize) {
    let d = every as f64;
    let norm = 1.0 / (d * (d + 1.0));
    if rec.blocks > 0 {
        let tri = |prev: &V, sum: &V, rise: &V| -> V {
            std::array::from_fn(|l| (prev[l] + ((d + 1.0) * sum[l] - rise[l])) * norm)
        };
        rec.xs.push(tri(&rec.prev_rise_xs, &sums.sum_xs, &sums.rise_xs));
        rec.xu.push(tri(&rec.prev_rise_xu, &sums.sum_xu, &sums.rise_xu));
    }
    rec.prev_rise_xs = sums.rise_xs;
    rec.prev_rise_xu = sums.rise_xu;
    rec.blocks += 1;
}

/// A chunk's state and sums as the kernel's locals: `[x_s, x_u, w_s, w_u, Σx_s², Σg²]`.
type Locals = [V; 6];

fn load(ch: &Chunk) -> Locals {
    [ch.xs, ch.xu, ch.ws, ch.wu, ch.sum_xs2, ch.sum_g2]
}

fn store(ch: &mut Chunk, [xs, xu, ws, wu, s1, s2]: Locals) {
    (ch.xs, ch.xu, ch.ws, ch.wu, ch.sum_xs2, ch.sum_g2) = (xs, xu, ws, wu, s1, s2);
}

/// One step of every lane of a chunk with `step` (from the lane's scaled state
/// `[x_s, x_u, w_s, w_u]` and the road sample to the next state and `g = dt² F / M_s`
/// (`−dt² a_s`) at the start of the step), accumulating the step's starting `x_s²` and `g²`.
#[inline(always)]
fn lanes<M: Madd, R: RoadSamples, S: LaneStep, const ACC: bool>(
    ch: &Chunk,
    z: R::Row,
    st: &mut Locals,
    step: S,
) {
    let [xs, xu, ws, wu, s1, s2] = st;
    for l in 0..LANES {
        let ([x, u, v, w], g) = step.step(ch, l, R::lane(z, l), [xs[l], xu[l], ws[l], wu[l]]);
        if ACC {
            s1[l] = M::madd(xs[l], xs[l], s1[l]);
            s2[l] = M::madd(g, g, s2[l]);
        }
        (xs[l], xu[l], ws[l], wu[l]) = (x, u, v, w);
    }
}

/// The kernel loop both schemes share: the chunk's state and sums live in locals for the
/// block; each step records, then advances every lane.
#[inline(always)]
fn kernel<M: Madd, R: RoadSamples, S: LaneStep, const ACC: bool, const REC: bool>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    every: usize,
    road: R,
    step: S,
) {
    let mut st = load(ch);
    let mut sums = rec.sums;
    for z in road.rows() {
        record::<M, REC>(&mut sums, rec, every, &st[0], &st[1]);
        lanes::<M, R, S, ACC>(ch, z, &mut st, step);
    }
    store(ch, st);
    rec.sums = sums;
}

/// [`kernel`] over two chunks at once, without recording.
#[inline(always)]
fn kernel_pair<M: Madd, R: RoadSamples, S: LaneStep, const ACC: bool>(
    a: &mut Chunk,
    b: &mut Chunk,
    road: R,
    step: S,
) {
    let (mut sa, mut sb) = (load(a), load(b));
    for z in road.rows() {
        lanes::<M, R, S, ACC>(a, z, &mut sa, step);
        lanes::<M, R, S, ACC>(b, z, &mut sb, step);
    }
    store(a, sa);
    store(b, sb);
}

/// One lane's step: from the lane's scaled state `[x_s, x_u, w_s, w_u]` and the road sample
/// to the next state and `g = dt² F / M_s` (`−dt² a_s`) at the start of the step. A trait with an
/// `#[inline(always)]` method rather than a closure: a closure the optimiser declines to
/// inline is compiled without the kernel's target features, and its fused multiply-adds
/// become library calls (measured: 30× slower).
trait LaneStep: Copy {
    fn step(self, ch: &Chunk, l: usize, z: f64, state: [f64; 4]) -> ([f64; 4], f64);
}

/// Forward Euler as a [`LaneStep`].
struct Euler<L, M>(Scaled, PhantomData<(L, M)>);

/// RK4 as a [`LaneStep`].
struct Rk4<L, M>(Scaled, PhantomData<(L, M)>);

// Manual impls: derives would require `L: Copy, M: Copy` of the markers.
impl<L, M> Clone for Euler<L, M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<L, M> Copy for Euler<L, M> {}
impl<L, M> Clone for Rk4<L, M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<L, M> Copy for Rk4<L, M> {}

impl<L: DamperLaw, M: Madd> LaneStep for Euler<L, M> {
    #[inline(always)]
    fn step(self, ch: &Chunk, l: usize, z: f64, state: [f64; 4]) -> ([f64; 4], f64) {
        euler_step::<L, M>(self.0, ch, l, z, state)
    }
}

impl<L: DamperLaw, M: Madd> LaneStep for Rk4<L, M> {
    #[inline(always)]
    fn step(self, ch: &Chunk, l: usize, z: f64, state: [f64; 4]) -> ([f64; 4], f64) {
        rk4_step::<L, M>(self.0, ch, l, z, state)
    }
}

/// The Euler step in scaled units (see [`euler`]).
#[inline(always)]
fn euler_step<L: DamperLaw, M: Madd>(
    p: Scaled,
    ch: &Chunk,
    l: usize,
    z: f64,
    [x, u, v, w]: [f64; 4],
) -> ([f64; 4], f64) {
    let g = suspension::<L, M>(ch, l, x, u, v, w);
    let wu = M::madd(p.r, g, M::madd(p.t2, z - u, w));
    ([x + v, u + w, v - g, wu], g)
}

/// Forward Euler over two chunks at once.
#[inline(always)]
fn euler_pair<L: DamperLaw, M: Madd, R: RoadSamples, const ACC: bool>(
    a: &mut Chunk,
    b: &mut Chunk,
    p: Scaled,
    road: R,
) {
    kernel_pair::<M, R, _, ACC>(a, b, road, Euler::<L, M>(p, PhantomData));
}

/// Forward Euler in scaled units: `x' = x + w`, `w_s' = w_s − g`,
/// `w_u' = w_u + (M_s/M_u) g + (dt² k_t/M_u)(z − x_u)` with `g = dt² F / M_s`.
#[inline(always)]
fn euler<L: DamperLaw, M: Madd, R: RoadSamples, const ACC: bool, const REC: bool>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    every: usize,
    p: Scaled,
    road: R,
) {
    kernel::<M, R, _, ACC, REC>(ch, rec, every, road, Euler::<L, M>(p, PhantomData));
}

/// Classical RK4 in the same scaled units (the road held over the step): with `w = dt v`
/// the stages' increments are `Δx = w` and `Δw = dt² a`, so the step is the textbook
/// one with unit step.
#[inline(always)]
fn rk4<L: DamperLaw, M: Madd, R: RoadSamples, const ACC: bool, const REC: bool>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    every: usize,
    p: Scaled,
    road: R,
) {
    kernel::<M, R, _, ACC, REC>(ch, rec, every, road, Rk4::<L, M>(p, PhantomData));
}

/// `(Δw_s, Δw_u, g)` over a unit step at a state (the road sample held).
#[inline(always)]
fn rk4_stage<L: DamperLaw, M: Madd>(
    p: Scaled,
    ch: &Chunk,
    l: usize,
    z: f64,
    [xs, xu, ws, wu]: [f64; 4],
) -> (f64, f64, f64) {
    let g = suspension::<L, M>(ch, l, xs, xu, ws, wu);
    (-g, M::madd(p.r, g, p.t2 * (z - xu)), g)
}

/// `y0 + ½ Δ`.
#[inline(always)]
fn rk4_half<M: Madd>(y0: [f64; 4], d: [f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| M::madd(0.5, d[i], y0[i]))
}

/// One RK4 step in scaled units. Named functions, not closures, throughout: a closure
/// that is not inlined is compiled without the kernel's target features, and its fused
/// multiply-adds become library calls.
#[inline(always)]
fn rk4_step<L: DamperLaw, M: Madd>(
    p: Scaled,
    ch: &Chunk,
    l: usize,
    z: f64,
    y0: [f64; 4],
) -> ([f64; 4], f64) {
    let [x0, u0, v0, w0] = y0;
    let (a1, b1, g1) = rk4_stage::<L, M>(p, ch, l, z, y0);
    let [x1, u1, v1, w1] = rk4_half::<M>(y0, [v0, w0, a1, b1]);
    let (a2, b2, _) = rk4_stage::<L, M>(p, ch, l, z, [x1, u1, v1, w1]);
    let [x2, u2, v2, w2] = rk4_half::<M>(y0, [v1, w1, a2, b2]);
    let (a3, b3, _) = rk4_stage::<L, M>(p, ch, l, z, [x2, u2, v2, w2]);
    let y3 = [x0 + v2, u0 + w2, v0 + a3, w0 + b3];
    let (a4, b4, _) = rk4_stage::<L, M>(p, ch, l, z, y3);
    let [_, _, v3, w3] = y3;
    let h6 = 1.0 / 6.0;
    let next = [
        M::madd(h6, v0 + 2.0 * (v1 + v2) + v3, x0),
        M::madd(h6, w0 + 2.0 * (w1 + w2) + w3, u0),
        M::madd(h6, a1 + 2.0 * (a2 + a3) + a4, v0),
        M::madd(h6, b1 + 2.0 * (b2 + b3) + b4, w0),
    ];
    (next, g1)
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

    /// A reset batch is a new one: a second run after `reset` (with reserved records,
    /// taken into reused vectors) gives the first run's bits.
    #[test]
    fn reset_batch_repeats_a_new_one() {
        let pts: Vec<(f64, f64)> =
            (0..LANES + 3).map(|i| (2e3 * (1 + i % 4) as f64, 400.0 + 80.0 * i as f64)).collect();
        let road: Vec<f64> = (0..3000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
        let mut b = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
        b.record_every(20);
        b.reserve_records(road.len() / 20);
        let mut first = Vec::new();
        let mut again = Vec::new();
        b.advance_recording::<Skyhook>(Scheme::Euler, &road, true);
        let state: Vec<_> = (0..pts.len()).map(|i| (b.state(i), b.sums(i))).collect();
        b.take_records_into(&mut first);
        b.reset();
        assert_eq!((b.accumulated_steps(), b.state(4), b.sums(4)), (0, [0.0; 4], (0.0, 0.0)));
        b.advance_recording::<Skyhook>(Scheme::Euler, &road, true);
        assert_eq!(state, (0..pts.len()).map(|i| (b.state(i), b.sums(i))).collect::<Vec<_>>());
        b.take_records_into(&mut again);
        assert_eq!(first, again);
        assert_eq!(first.len(), pts.len());
        assert_eq!(first[3].0.len(), road.len() / 20 - 1);
    }

    /// With a road per lane column, lane `i` is bit for bit the lane of a one-point batch
    /// over the shared road `road[·][i % LANES]`, recording or not, for both schemes.
    #[test]
    fn per_lane_roads_equal_shared_roads_column_by_column() {
        let pts: Vec<(f64, f64)> =
            (0..2 * LANES).map(|i| (1e3 * (1 + i % 5) as f64, 300.0 + 50.0 * i as f64)).collect();
        let rows: Vec<[f64; LANES]> = (0..2000)
            .map(|t| std::array::from_fn(|l| (((t + 37 * l) * 7919) % 1000) as f64 * 1e-5 - 5e-3))
            .collect();
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let mut all = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
            all.record_every(10);
            all.advance_per_lane::<Groundhook>(scheme, &rows[..700], true);
            all.advance_recording_per_lane::<Groundhook>(scheme, &rows[700..], true);
            let records = all.take_records();
            for (i, &p) in pts.iter().enumerate() {
                let column: Vec<f64> = rows.iter().map(|r| r[i % LANES]).collect();
                let mut one = LaneBatch::new(plant(), &[p], Bounds::default(), 1e-4);
                one.record_every(10);
                one.advance::<Groundhook>(scheme, &column[..700], true);
                one.advance_recording::<Groundhook>(scheme, &column[700..], true);
                assert_eq!(one.state(0), all.state(i), "{scheme} lane {i}");
                assert_eq!(one.sums(0), all.sums(i), "{scheme} lane {i}");
                assert_eq!(one.take_records()[0], records[i], "{scheme} lane {i}");
            }
        }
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

    fn run_isa<L: DamperLaw>(
        pts: &[(f64, f64)],
        road: &[f64],
        scheme: Scheme,
        isa: Isa,
        recording: bool,
    ) -> LaneBatch {
        let mut b = LaneBatch::new(plant(), pts, Bounds::default(), 1e-4);
        b.set_isa(isa);
        if recording {
            b.record_every(7);
            b.advance_recording::<L>(scheme, road, true);
        } else {
            b.advance::<L>(scheme, road, true);
        }
        b
    }

    fn test_points() -> Vec<(f64, f64)> {
        // Three chunks: a pair for the two-chunk Euler path and a single one.
        (0..40).map(|i| (1e2 * 1.2f64.powi(i), 1e5 / 1.2f64.powi(i))).collect()
    }

    fn test_road() -> Vec<f64> {
        (0..3000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect()
    }

    /// The fused paths (AVX-512 and AVX2 + FMA) give the same bits for every law and
    /// scheme, and so do the two-chunk and one-chunk Euler loops (plain and recording).
    #[test]
    fn fused_instruction_sets_agree_bit_for_bit() {
        let (pts, road) = (test_points(), test_road());
        fn check<L: DamperLaw>(pts: &[(f64, f64)], road: &[f64]) {
            for scheme in [Scheme::Euler, Scheme::Rk4] {
                let mut a = run_isa::<L>(pts, road, scheme, Isa::Detect, true);
                let mut b = run_isa::<L>(pts, road, scheme, Isa::Avx2, true);
                let c = run_isa::<L>(pts, road, scheme, Isa::Detect, false);
                for i in 0..pts.len() {
                    assert_eq!(a.state(i), b.state(i), "{scheme} lane {i}");
                    assert_eq!(a.sums(i), b.sums(i), "{scheme} lane {i}");
                    assert_eq!(a.state(i), c.state(i), "{scheme} lane {i}, recording or not");
                    assert_eq!(a.sums(i), c.sums(i), "{scheme} lane {i}, recording or not");
                }
                assert_eq!(a.take_records(), b.take_records());
            }
        }
        check::<Passive>(&pts, &road);
        check::<Skyhook>(&pts, &road);
        check::<Groundhook>(&pts, &road);
    }

    /// Without FMA every multiply-add rounds twice instead of once: at most one extra
    /// rounding of ½ ulp per operation and step. The scheme is stable (errors are not
    /// amplified), so after `N` steps the paths differ by at most about (operations per
    /// step) · ε · N relative to the state's scale; the bound below allows 64 ε N.
    #[test]
    fn baseline_differs_from_fused_by_rounding_alone() {
        let (pts, road) = (test_points(), test_road());
        let tol = 64.0 * f64::EPSILON * road.len() as f64;
        fn check<L: DamperLaw>(pts: &[(f64, f64)], road: &[f64], tol: f64) -> f64 {
            let mut worst = 0.0f64;
            for scheme in [Scheme::Euler, Scheme::Rk4] {
                let a = run_isa::<L>(pts, road, scheme, Isa::Detect, false);
                let b = run_isa::<L>(pts, road, scheme, Isa::Baseline, false);
                for i in 0..pts.len() {
                    let (sa, sb) = (a.state(i), b.state(i));
                    let scale = sa.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    for k in 0..4 {
                        let d = (sa[k] - sb[k]).abs() / scale;
                        assert!(d <= tol, "{scheme} lane {i} state {k}: {d:e} > {tol:e}");
                        worst = worst.max(d);
                    }
                    let ((a1, a2), (b1, b2)) = (a.sums(i), b.sums(i));
                    assert!((a1 - b1).abs() <= tol * a1, "{scheme} lane {i} Σx²");
                    assert!((a2 - b2).abs() <= tol * a2, "{scheme} lane {i} Σa²");
                }
            }
            worst
        }
        let worst = check::<Passive>(&pts, &road, tol)
            .max(check::<Skyhook>(&pts, &road, tol))
            .max(check::<Groundhook>(&pts, &road, tol));
        // The paths must really differ where FMA exists, or this test tests nothing.
        #[cfg(target_arch = "x86_64")]
        if pulp::x86::V3::try_new().is_some() {
            assert!(worst > 0.0);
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
