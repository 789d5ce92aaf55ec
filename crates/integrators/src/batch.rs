//! [`LaneBatch`]: many grid points advanced together as lanes, structure of arrays.

use std::marker::PhantomData;

use ridemap_control::{Bounds, Coefficients, DamperLaw};

use crate::Scheme;
use crate::isa::{Isa, dispatch};
use crate::kernel::{Chunk, RoadRow, Scaled, Step, store};
use crate::outputs::{N_OUTPUTS, OUTPUTS, OutputSet};
use crate::record::ChunkRecord;

/// Lanes per chunk. Lanes are stored and advanced in chunks of this many, so that a
/// chunk's state lives in registers for a whole block of steps. Each step depends on the
/// last, so one vector of lanes would wait on latency; 16 lanes (two AVX-512 vectors per
/// variable) hold the recorder's sums without spilling, and plain Euler runs two chunks
/// at a time (measurements: `benches/README.md`).
pub const LANES: usize = 16;

pub(crate) type V = [f64; LANES];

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

/// What an [`LaneBatch::advance`] does besides stepping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Mode {
    /// Add each step's [`OUTPUTS`] squares to the sums.
    pub accumulate: bool,
    /// Record triangular averages of `x_s`, `x_u` (see [`LaneBatch::record_every`]).
    pub record: bool,
}

impl Mode {
    /// Step only (a burn-in).
    pub const STEP: Mode = Mode { accumulate: false, record: false };
    /// Step and accumulate the sums.
    pub const ACCUMULATE: Mode = Mode { accumulate: true, record: false };
    /// Step, accumulate and record.
    pub const RECORD: Mode = Mode { accumulate: true, record: true };
}

/// A batch of grid points (lanes) advanced together over one shared road, or one road per
/// lane column.
///
/// Each lane's arithmetic is independent of the others, so a lane's result does not depend
/// on which batch it is in or on how batches are spread over threads.
#[derive(Debug, Clone)]
pub struct LaneBatch {
    plant: Plant,
    bounds: Bounds,
    scaled: Scaled,
    dt: f64,
    chunks: Vec<Chunk>,
    records: Vec<ChunkRecord>,
    /// The recorder's rising weights `1, 2, …, D` for blocks of `D` steps.
    weights: Vec<f64>,
    isa: Isa,
    outputs: OutputSet,
    len: usize,
    accumulated: u64,
}

impl LaneBatch {
    /// A batch at rest for the points `(k_s, c_nom)`, with the damper bounds for
    /// semi-active laws, stepping `dt` seconds. Padding lanes repeat the last point.
    pub fn new(plant: Plant, points: &[(f64, f64)], bounds: Bounds, dt: f64) -> Self {
        let mut batch = Self {
            plant,
            bounds,
            scaled: Scaled { r: plant.ms / plant.mu, t2: dt * dt * plant.kt / plant.mu },
            dt,
            chunks: Vec::new(),
            records: Vec::new(),
            weights: vec![1.0],
            isa: Isa::Detect,
            outputs: OutputSet::Study,
            len: 0,
            accumulated: 0,
        };
        batch.repoint(points);
        batch
    }

    /// The same batch at rest for other points (of the same plant, bounds and step),
    /// keeping the records' memory of the chunks it still has: for running a shrinking set
    /// of points with full chunks. Feedback gains are zero again (see
    /// [`LaneBatch::set_gains`]).
    pub fn repoint(&mut self, points: &[(f64, f64)]) {
        let nchunks = points.len().div_ceil(LANES);
        self.chunks = vec![Chunk::default(); nchunks];
        self.records.truncate(nchunks);
        self.records.resize_with(nchunks, ChunkRecord::default);
        let (w, f) = (self.dt / self.plant.ms, self.dt * self.dt / self.plant.ms);
        for c in 0..nchunks {
            for l in 0..LANES {
                let (ks, cn) = points[(c * LANES + l).min(points.len() - 1)];
                let co = Coefficients::new(cn, self.bounds);
                let ch = &mut self.chunks[c];
                ch.ke[l] = f * ks;
                ch.nominal[l] = w * co.nominal;
                ch.low[l] = w * co.low;
                ch.high[l] = w * co.high;
                ch.alpha = co.alpha;
            }
        }
        self.len = points.len();
        self.reset();
    }

    /// Sets every lane's feedback gains (see [`Coefficients::gains`], physical units: N/m
    /// and N·s/m), one set per point, for the laws that read them. By default, zero.
    ///
    /// # Panics
    /// If `gains` does not have one set per point.
    pub fn set_gains(&mut self, gains: &[[f64; 5]]) {
        assert_eq!(gains.len(), self.len, "one set of gains per point");
        let (w, f) = (self.dt / self.plant.ms, self.dt * self.dt / self.plant.ms);
        let scale = [f, f, w, w, f];
        for (i, g) in (0..self.chunks.len() * LANES).map(|i| (i, &gains[i.min(self.len - 1)])) {
            let ch = &mut self.chunks[i / LANES];
            for k in 0..5 {
                ch.gains[k][i % LANES] = scale[k] * g[k];
            }
        }
    }

    /// Chooses the instruction set (see [`Isa`] for what it changes in the bits). By
    /// default, [`Isa::Detect`].
    pub fn set_isa(&mut self, isa: Isa) {
        self.isa = isa;
    }

    /// Chooses which [`OUTPUTS`] later advances accumulate. By default, [`OutputSet::Study`].
    pub fn set_outputs(&mut self, outputs: OutputSet) {
        self.outputs = outputs;
    }

    /// The outputs accumulated.
    pub fn outputs(&self) -> OutputSet {
        self.outputs
    }

    /// Records triangular averages of `x_s` and `x_u` (see [`Self::take_records`]) once every
    /// `every` steps of later advances with [`Mode::record`]. By default, nothing is
    /// recorded.
    pub fn record_every(&mut self, every: usize) {
        self.weights = (1..=every.max(1)).map(|k| k as f64).collect();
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
        // A tile of rows at a time, lane by lane: the tile stays in L1 while each lane's
        // column is copied out in one sized `extend`, with no per-value capacity check
        // (measurements: benches/README).
        const TILE: usize = 64;
        for (r, lanes) in self.records.iter().zip(out.chunks_mut(LANES)) {
            for (xs, xu) in lanes.iter_mut() {
                xs.reserve(r.xs.len());
                xu.reserve(r.xu.len());
            }
            for (ts, tu) in r.xs.chunks(TILE).zip(r.xu.chunks(TILE)) {
                for (l, (xs, xu)) in lanes.iter_mut().enumerate() {
                    xs.extend(ts.iter().map(|v| v[l]));
                    xu.extend(tu.iter().map(|v| v[l]));
                }
            }
        }
        for r in &mut self.records {
            r.xs.clear();
            r.xu.clear();
        }
    }

    /// Hands every `x_s` record taken so far to `f(chunk, row)`, chunk by chunk and in time
    /// order within a chunk — `row[l]` is lane `chunk · LANES + l` (lanes past the last
    /// point repeat it) — and empties the records: for streaming consumers that process
    /// the lanes of a chunk together.
    pub fn drain_body_records(&mut self, mut f: impl FnMut(usize, &[f64; LANES])) {
        for (c, r) in self.records.iter_mut().enumerate() {
            for row in &r.xs {
                f(c, row);
            }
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
            store(ch, ([[0.0; LANES]; 4], [[0.0; LANES]; N_OUTPUTS]));
        }
        for r in &mut self.records {
            r.reset();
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

    /// Steps accumulated into the sums so far.
    pub fn accumulated_steps(&self) -> u64 {
        self.accumulated
    }

    /// State `[x_s, x_u, v_s, v_u]` of lane `i`.
    pub fn state(&self, i: usize) -> [f64; 4] {
        let (c, l) = (&self.chunks[i / LANES], i % LANES);
        [c.xs[l], c.xu[l], c.ws[l] / self.dt, c.wu[l] / self.dt]
    }

    /// Accumulated `Σ y²` of lane `i` for every [`OUTPUTS`] form, in its physical unit
    /// squared (`Σ x_s²`, `Σ a_s²`, …); zero for the forms its [`OutputSet`] leaves out.
    pub fn sums(&self, i: usize) -> [f64; N_OUTPUTS] {
        let (c, l) = (&self.chunks[i / LANES], i % LANES);
        std::array::from_fn(|k| c.sums[k][l] / self.dt.powi(2 * OUTPUTS[k].order()))
    }

    /// The first lane whose state is not finite, if any.
    pub fn first_non_finite(&self) -> Option<usize> {
        (0..self.len).find(|&i| !self.state(i).iter().all(|v| v.is_finite()))
    }

    /// Advances every lane by `road.len()` steps of law `L` with `scheme`, one road row per
    /// step: a sample shared by every lane (`&[f64]`), or one per lane column
    /// (`&[[f64; LANES]]`: at step `t`, lane `i` of every chunk sees `road[t][i % LANES]`,
    /// for lanes that are many points each over its own road). `mode` says whether the
    /// steps are accumulated and recorded.
    pub fn advance<L: DamperLaw, R: RoadRow>(&mut self, scheme: Scheme, road: &[R], mode: Mode) {
        macro_rules! step {
            ($rec:literal, $mask:expr) => {
                Step::<L, R, $rec, { $mask }> {
                    chunks: &mut self.chunks,
                    records: &mut self.records,
                    weights: &self.weights,
                    scaled: self.scaled,
                    road,
                    scheme,
                    accumulate: mode.accumulate,
                    law: PhantomData,
                }
            };
        }
        const STUDY: u8 = OutputSet::Study.mask();
        const PHYSICAL: u8 = OutputSet::Physical.mask();
        match (mode.record, self.outputs) {
            (true, OutputSet::Study) => dispatch(self.isa, step!(true, STUDY)),
            (false, OutputSet::Study) => dispatch(self.isa, step!(false, STUDY)),
            (true, OutputSet::Physical) => dispatch(self.isa, step!(true, PHYSICAL)),
            (false, OutputSet::Physical) => dispatch(self.isa, step!(false, PHYSICAL)),
        }
        if mode.accumulate {
            self.accumulated += road.len() as u64;
        }
    }
}
