//! The one feed-and-advance driver: road rows in blocks, the law dispatched to its
//! kernel, for every simulation here (`simulate`, the map cells, `bench`, the convergence
//! study).
//!
//! A [`Feed`] hands out road rows a block at a time — one sample per step shared by every
//! lane ([`SharedRoad`], [`Replay`]), or one per lane column (the convergence study's
//! feed). [`drive`] advances batches over a number of steps in blocks of [`BLOCK`],
//! [`advance`] is the single place where a law value becomes the kernel's type. Block
//! boundaries change no bit: the kernel and the recorder are streaming.

use ridemap_control::{Bounds, Control, DamperLaw, WithLaw};
use ridemap_integrators::{LaneBatch, Mode, RoadRow, Scheme};
use ridemap_roads::{RoadModel, SampleStream};

use crate::spec::Vehicle;

/// A batch at rest for the points `(k_s, c_nom)`, with the feedback gains its law reads at
/// every point (`gains[i]` at `pts[i]`, designed once per law and point where the law is
/// prepared: [`crate::prepare::prepare_law`]): every simulation's batch is made here.
pub(crate) fn lane_batch(
    vehicle: Vehicle,
    pts: &[(f64, f64)],
    bounds: Bounds,
    dt: f64,
    gains: Option<&[[f64; 5]]>,
) -> LaneBatch {
    let mut batch = LaneBatch::new(vehicle.plant(), pts, bounds, dt);
    if let Some(gains) = gains {
        batch.set_gains(gains);
    }
    batch
}

/// Steps per block of road: a block (16 KB of shared samples, 256 KB of per-lane rows)
/// stays in a core's cache while the batches [`drive`] advances over it read it (the
/// convergence study's three laws measured 8000 about 3 % slower; the map and `bench`
/// measured the same speed as with their former 8192).
pub const BLOCK: usize = 2000;

/// A source of road rows.
pub trait Feed {
    /// One step's road for every lane.
    type Row: RoadRow;
    /// The next `n ≤ BLOCK` rows.
    fn next(&mut self, n: usize) -> &[Self::Row];
}

/// One road for every lane: a road model's stream through a buffer of one block.
pub struct SharedRoad {
    stream: Box<dyn SampleStream>,
    buf: Vec<f64>,
}

impl std::fmt::Debug for SharedRoad {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SharedRoad").finish_non_exhaustive()
    }
}

impl SharedRoad {
    /// Run `run`'s road of `road` for `seed`, sampled every `dt`.
    pub fn new(road: &dyn RoadModel, seed: u64, run: usize, dt: f64) -> Self {
        Self { stream: road.stream(seed, run as u64, dt), buf: vec![0.0; BLOCK] }
    }
}

impl Feed for SharedRoad {
    type Row = f64;
    fn next(&mut self, n: usize) -> &[f64] {
        self.stream.fill(&mut self.buf[..n]);
        &self.buf[..n]
    }
}

/// A fixed block of samples handed out again and again, for timing the kernel without
/// the road's generation. It must hold [`BLOCK`] samples at least.
#[derive(Debug, Clone, Copy)]
pub struct Replay<'a>(pub &'a [f64]);

impl Feed for Replay<'_> {
    type Row = f64;
    fn next(&mut self, n: usize) -> &[f64] {
        &self.0[..n]
    }
}

/// Calls `f` with the rows of `steps` steps of `feed`, a block at a time.
pub fn for_each_block<F: Feed>(feed: &mut F, steps: u64, mut f: impl FnMut(&[F::Row])) {
    let mut left = steps;
    while left > 0 {
        let n = left.min(BLOCK as u64) as usize;
        f(feed.next(n));
        left -= n as u64;
    }
}

/// Advances `batch` with `law` over the next `steps` steps of `feed`, in `mode`: [`drive`]
/// of one batch.
pub fn drive_one<F: Feed>(
    feed: &mut F,
    batch: &mut LaneBatch,
    law: Control,
    scheme: Scheme,
    steps: u64,
    mode: Mode,
) {
    for_each_block(feed, steps, |rows| advance(batch, law, scheme, rows, mode));
}

/// Advances each batch with its law over the next `steps` steps of `feed` (every batch
/// sees the same rows), in `mode`.
pub fn drive<F: Feed>(
    feed: &mut F,
    batches: &mut [LaneBatch],
    laws: &[Control],
    scheme: Scheme,
    steps: u64,
    mode: Mode,
) {
    assert_eq!(batches.len(), laws.len(), "one law per batch");
    for_each_block(feed, steps, |rows| {
        for (b, &law) in batches.iter_mut().zip(laws) {
            advance(b, law, scheme, rows, mode);
        }
    });
}

/// One advance of `batch` with `law`'s kernel: the one dispatch from a law value to its
/// monomorphised kernel.
pub fn advance<R: RoadRow>(
    batch: &mut LaneBatch,
    law: Control,
    scheme: Scheme,
    rows: &[R],
    mode: Mode,
) {
    struct Advance<'a, R> {
        batch: &'a mut LaneBatch,
        scheme: Scheme,
        rows: &'a [R],
        mode: Mode,
    }
    impl<R: RoadRow> WithLaw for Advance<'_, R> {
        type Output = ();
        fn run<L: DamperLaw>(self) {
            self.batch.advance::<L, R>(self.scheme, self.rows, self.mode);
        }
    }
    law.dispatch(Advance { batch, scheme, rows, mode });
}
