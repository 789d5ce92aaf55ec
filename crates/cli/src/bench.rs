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

/// Advances `points` lanes (log-spaced over the default grid's diagonal) by `steps`
/// steps of `dt` over one road, split over rayon's pool by chunks of lanes. With
/// `record = Some(D)` the kernel also records triangular averages every `D` steps, as a
/// map's cells do (the records are taken after every block of steps, as there).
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
    let t0 = Instant::now();
    batches.par_iter_mut().for_each(|b| match control {
        Control::Passive => go::<Passive>(b, scheme, &road, steps, record.is_some()),
        Control::Skyhook => go::<Skyhook>(b, scheme, &road, steps, record.is_some()),
        Control::Groundhook => go::<Groundhook>(b, scheme, &road, steps, record.is_some()),
    });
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
    while left > 0 {
        let n = left.min(road.len() as u64) as usize;
        if record {
            b.advance_recording::<L>(scheme, &road[..n], true);
            std::hint::black_box(b.take_records());
        } else {
            b.advance::<L>(scheme, &road[..n], true);
        }
        left -= n as u64;
    }
}
