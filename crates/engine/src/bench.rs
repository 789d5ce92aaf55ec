//! The kernel alone over one fixed block of road, as lane-steps per second: what
//! `ridemap bench` and `cargo xtask bench-report` measure.

use std::time::Instant;

use rayon::prelude::*;
use ridemap_control::{Bounds, Control};
use ridemap_integrators::{LANES, LaneBatch, Mode, OutputSet, Scheme};
use ridemap_roads::{RoadModel, WhiteRoad};

use crate::drive::{BLOCK, Replay, advance, for_each_block, lane_batch};
use crate::error::{SimError, invalid};
use crate::parallel::Parallelism;
use crate::prepare::gains_at;
use crate::spec::Vehicle;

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
    /// Threads the lanes were spread over.
    pub threads: usize,
}

/// The most lanes `run` advances (about 200 bytes each, 2 GB in all).
pub const MAX_POINTS: usize = 10_000_000;

/// The memory [`run`] needs for `points` lanes, bytes (an estimate within a small factor).
pub fn memory_bytes(points: usize) -> f64 {
    points as f64 * 200.0
}

/// Most steps of the untimed warm-up (a quarter of the timed steps, at most this).
const WARM_UP: u64 = 250_000;

/// Advances `points` lanes (log-spaced along the default grid's anti-diagonal, from
/// `(1e2, 1e5)` to `(1e5, 1e2)`) by `steps`
/// steps of `dt = 1e-4` s over one block of white road replayed (so its generation is not
/// timed), split over the threads by chunks of lanes. With `record = Some(D)` the kernel
/// also records triangular averages every `D` steps, as a map's cells do (the records are
/// taken into reused buffers, as there, after every block of steps rather than once per
/// run, so that they stay small). The timed pass follows an untimed warm-up of a quarter
/// of the steps (at most 250 000), after which the lanes are put back at rest.
///
/// # Errors
/// [`SimError::InvalidSetting`] for zero points, steps or record interval, or a bad thread
/// count.
pub fn run(
    control: Control,
    scheme: Scheme,
    points: usize,
    steps: u64,
    record: Option<usize>,
    outputs: OutputSet,
    parallelism: Parallelism,
) -> Result<BenchInfo, SimError> {
    if points == 0 {
        return Err(invalid("points", 0, "must be ≥ 1"));
    }
    if steps == 0 {
        return Err(invalid("steps", 0, "must be ≥ 1"));
    }
    if record == Some(0) {
        return Err(invalid("record", 0, "must be ≥ 1 step per record"));
    }
    if points > MAX_POINTS {
        return Err(invalid("points", points, format!("must be in [1, {MAX_POINTS}]")));
    }
    if let Some(d) = record
        && d as u64 > steps
    {
        return Err(invalid("record", d, format!("must be at most the steps ({steps})")));
    }
    let dt = 1e-4;
    let pts: Vec<(f64, f64)> = (0..points)
        .map(|i| {
            let t = i as f64 / (points.max(2) - 1) as f64;
            (1e2 * 1e3f64.powf(t), 1e5 * 1e-3f64.powf(t))
        })
        .collect();
    let mut road = vec![0.0; BLOCK];
    let white = WhiteRoad::new(0.01)?;
    white.stream(1, 0, dt).fill(&mut road);
    parallelism.install(|| {
        let gains = gains_at(Vehicle::default(), &pts, control, &white)?;
        let threads = rayon::current_num_threads().max(1);
        let per = points.div_ceil(threads).div_ceil(LANES) * LANES;
        let mut batches: Vec<LaneBatch> = pts
            .chunks(per)
            .enumerate()
            .map(|(k, c)| {
                let gains = gains.as_deref().map(|g| &g[k * per..][..c.len()]);
                let mut b = lane_batch(Vehicle::default(), c, Bounds::default(), dt, gains);
                b.set_outputs(outputs);
                if let Some(d) = record {
                    b.record_every(d);
                }
                b
            })
            .collect();
        let mode = if record.is_some() { Mode::RECORD } else { Mode::ACCUMULATE };
        let pass = |batches: &mut [LaneBatch], steps: u64| {
            batches.par_iter_mut().for_each(|b| {
                let mut records = Vec::new();
                for_each_block(&mut Replay(&road), steps, |rows| {
                    advance(b, control, scheme, rows, mode);
                    if record.is_some() {
                        b.take_records_into(&mut records);
                        std::hint::black_box(&records);
                    }
                });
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
            threads,
        })
    })?
}
