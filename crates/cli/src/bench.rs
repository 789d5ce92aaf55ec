//! `ridemap bench`: the kernel alone over one shared road, as lane-steps per second.

use std::time::Instant;

use rayon::prelude::*;
use ridemap_control::{Bounds, Control, DamperLaw, Groundhook, Passive, Skyhook};
use ridemap_integrators::{LANES, LaneBatch, Plant, Scheme};
use ridemap_roads::WhiteRoad;

use crate::engine::SimError;

/// What one benchmark run measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchInfo {
    /// Lanes advanced (grid points).
    pub points: usize,
    /// Steps per lane.
    pub steps: u64,
    /// Wall time of the stepping, s (road generation excluded).
    pub seconds: f64,
    /// `points · steps / seconds`.
    pub lane_steps_per_s: f64,
}

const BLOCK: usize = 8192;

/// Most steps of the untimed warm-up (a quarter of the timed steps, at most this).
const WARM_UP: u64 = 250_000;

/// Advances `points` lanes (log-spaced over the default grid's diagonal) by `steps`
/// steps of `dt` over one road, split over rayon's pool by chunks of lanes. With
/// `record = Some(D)` the kernel also records triangular averages every `D` steps, as a
/// map's cells do (the records are taken into reused buffers, as there, after every block
/// of steps rather than once per run, so that they stay small). The timed
/// pass follows an untimed warm-up of a quarter of the steps (at most 250 000), after
/// which the lanes are put back at rest.
///
/// # Errors
/// [`SimError::InvalidSetting`] for zero points or steps.
pub fn run(
    control: Control,
    scheme: Scheme,
    points: usize,
    steps: u64,
    record: Option<usize>,
) -> Result<BenchInfo, SimError> {
    if points == 0 {
        return Err(SimError::InvalidSetting {
            field: "points",
            value: "0".into(),
            allowed: "≥ 1".into(),
        });
    }
    if steps == 0 {
        return Err(SimError::InvalidSetting {
            field: "steps",
            value: "0".into(),
            allowed: "≥ 1".into(),
        });
    }
    let dt = 1e-4;
    let pts: Vec<(f64, f64)> = (0..points)
        .map(|i| {
            let t = i as f64 / (points.max(2) - 1) as f64;
            (1e2 * 1e3f64.powf(t), 1e5 * 1e-3f64.powf(t))
        })
        .collect();
    let plant = Plant { ms: 250.0, mu: 25.0, kt: 1e5 };
    let mut road = vec![0.0; BLOCK];
    WhiteRoad::new(0.01, dt)?.stream(1, 0).fill(&mut road);
    let threads = rayon::current_num_threads().max(1);
    let per = points.div_ceil(threads).div_ceil(LANES) * LANES;
    let mut batches: Vec<LaneBatch> = pts
        .chunks(per)
        .map(|c| {
            let mut b = LaneBatch::new(plant, c, Bounds::default(), dt);
            if let Some(d) = record {
                b.record_every(d);
            }
            b
        })
        .collect();
    let pass = |batches: &mut [LaneBatch], steps: u64| {
        batches.par_iter_mut().for_each(|b| match control {
            Control::Passive => go::<Passive>(b, scheme, &road, steps, record.is_some()),
            Control::Skyhook => go::<Skyhook>(b, scheme, &road, steps, record.is_some()),
            Control::Groundhook => go::<Groundhook>(b, scheme, &road, steps, record.is_some()),
        });
    };
    // Untimed, then back to rest: a cold start (threads waking, clocks ramping, first
    // touches of the batches' memory) cost about 0.1 s of a 0.5 s run on the dev machine.
    pass(&mut batches, (steps / 4).min(WARM_UP));
    batches.iter_mut().for_each(LaneBatch::reset);
    let t0 = Instant::now();
    pass(&mut batches, steps);
    let seconds = t0.elapsed().as_secs_f64();
    Ok(BenchInfo {
        points,
        steps,
        seconds,
        lane_steps_per_s: points as f64 * steps as f64 / seconds,
    })
}

fn go<L: DamperLaw>(b: &mut LaneBatch, scheme: Scheme, road: &[f64], steps: u64, record: bool) {
    let mut left = steps;
    let mut records = Vec::new();
    while left > 0 {
        let n = left.min(road.len() as u64) as usize;
        if record {
            b.advance_recording::<L>(scheme, &road[..n], true);
            b.take_records_into(&mut records);
            std::hint::black_box(&records);
        } else {
            b.advance::<L>(scheme, &road[..n], true);
        }
        left -= n as u64;
    }
}

/// Which arithmetic [`peak`] measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeakOp {
    /// Fused multiply-adds (`a = a · m + c`), the kernel's multiplies and multiply-adds.
    Fma,
    /// Adds (`a = a + c`), the kernel's adds and subtracts.
    Add,
    /// Both, one of each per element and step: shows whether they share units.
    Both,
}

/// Independent accumulator vectors: far more than latency × units (4 × 2 on the CPUs
/// we run on), few enough to stay in registers.
const PEAK_CHAINS: usize = 16;

struct PeakLoop {
    op: PeakOp,
    iters: u64,
}

impl pulp::WithSimd for PeakLoop {
    /// `(lane-operations done, a result to keep the loop alive)`.
    type Output = (f64, f64);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> (f64, f64) {
        let (m, c) = (simd.splat_f64s(0.999_999_9), simd.splat_f64s(1e-9));
        let one = simd.splat_f64s(1.0);
        // Sixteen named accumulators, so that they live in registers.
        let [mut a0, mut a1, mut a2, mut a3, mut a4, mut a5, mut a6, mut a7] = [one; 8];
        let [mut b0, mut b1, mut b2, mut b3, mut b4, mut b5, mut b6, mut b7] = [one; 8];
        macro_rules! each {
            ($f:expr, $($v:ident),*) => { $( $v = $f($v); )* };
        }
        let fma = |a| simd.mul_add_e_f64s(a, m, c);
        let add = |a| simd.add_f64s(a, c);
        for _ in 0..self.iters {
            match self.op {
                PeakOp::Fma => {
                    each!(fma, a0, a1, a2, a3, a4, a5, a6, a7);
                    each!(fma, b0, b1, b2, b3, b4, b5, b6, b7);
                }
                PeakOp::Add => {
                    each!(add, a0, a1, a2, a3, a4, a5, a6, a7);
                    each!(add, b0, b1, b2, b3, b4, b5, b6, b7);
                }
                PeakOp::Both => {
                    each!(fma, a0, a1, a2, a3, a4, a5, a6, a7);
                    each!(add, b0, b1, b2, b3, b4, b5, b6, b7);
                }
            }
        }
        let lanes = (size_of::<S::f64s>() / size_of::<f64>()) as f64;
        let keep: f64 = [a0, a1, a2, a3, a4, a5, a6, a7, b0, b1, b2, b3, b4, b5, b6, b7]
            .iter()
            .map(|&a| simd.reduce_sum_f64s(a))
            .sum();
        (self.iters as f64 * PEAK_CHAINS as f64 * lanes, keep)
    }
}

/// The machine's measured arithmetic peak for `op` on every rayon thread at once, in
/// double-precision lane-operations per second (an FMA counts as one operation), with
/// the best instruction set the CPU offers: the best of three timings. For the fraction-of-bound figures of
/// `cargo xtask bench-report`.
pub fn peak(op: PeakOp) -> f64 {
    let threads = rayon::current_num_threads().max(1);
    let iters = 20_000_000u64;
    // Each thread times its own loop (a thread of its own, so none waits to be
    // scheduled) and the rates add; the best of three, since a peak is what the machine
    // can do and anything else running only lowers it.
    let rate = || {
        let t0 = Instant::now();
        let (ops, keep) = pulp::Arch::new().dispatch(PeakLoop { op, iters });
        std::hint::black_box(keep);
        ops / t0.elapsed().as_secs_f64()
    };
    (0..3)
        .map(|_| {
            std::thread::scope(|s| {
                let handles: Vec<_> = (0..threads).map(|_| s.spawn(rate)).collect();
                handles.into_iter().map(|h| h.join().expect("a peak loop")).sum::<f64>()
            })
        })
        .fold(0.0, f64::max)
}
