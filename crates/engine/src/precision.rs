//! Precision-targeted maps (MISSION §11, `map --precision`): the run length each cell needs
//! and the classes of run length a map's cells are grouped in.
//!
//! A cell's runs need two things of their length, both read from the passive car at the
//! cell's least damping (the nominal coefficient, or a semi-active law's floor), whose
//! slowest and narrowest mode dominates:
//! - **resolution**: Welch bins of at most `B / n_b`, `B = min 2|Re λ| / 2π` the narrowest
//!   mode's half-power bandwidth (Hz) and `n_b = max(4, 2 / √target)` bins per bandwidth (a
//!   window smooths a resonance by about `(bin / B)²`, so a finer target asks for finer
//!   bins); the record holds 3/2 of a segment of that length;
//! - **settling**: a burn-in of the car's settling time from rest (its covariance within
//!   1e-3 of the stationary one), so that the start-up biases no estimate by more than
//!   about 1e-3.
//!
//! On a physical road, whose objectives are time-domain, only the settling counts (with the
//! road's and the Wk filter's start-up); a run is at least as long as its burn-in and
//! [`PHYSICAL_MIN_RUN`].
//!
//! The cell runs the shortest **class** — the law's duration halved `k` times, never below
//! a record of one minimal Welch segment (10 s on a physical road) — that holds the
//! record, at most the law's
//! duration; every class has one burn-in, the longest settling time of the map's cells in
//! it. A cell's class reads the cell alone, so its result is the same bits whatever its
//! batch, the threads or the shards.

use ridemap_control::Control;

use crate::error::SimError;
use crate::spec::{LawRun, MapSpec, Precision};

/// The shortest run of a precision-targeted cell on a physical road, s: shorter runs' mean
/// squares are too skewed for a first stage of a few runs to judge their spread (measured,
/// class C at 80 km/h: 18.75 s runs' intervals covered 91.1 %, 75 s runs' 97.7 %).
pub const PHYSICAL_MIN_RUN: f64 = 60.0;

/// Welch bins per half-power bandwidth of the narrowest mode for `target`.
pub fn bins_per_bandwidth(target: f64) -> f64 {
    (2.0 / target.sqrt()).max(4.0)
}

/// What a cell's runs need: `(record length, settling time)`, s, for `run` at `cell` to
/// `precision`.
///
/// # Errors
/// An invalid car, or a mode or Lyapunov computation that fails.
pub fn needs(
    spec: &MapSpec,
    run: LawRun,
    (ks, cs): (f64, f64),
    precision: &Precision,
) -> Result<(f64, f64), SimError> {
    let c_min = if run.law.is_semi_active() { spec.bounds.floor() * cs } else { cs };
    let c_min = if run.law == Control::ActiveLqr { cs } else { c_min };
    let car = spec.vehicle.at(ks, c_min).build()?;
    let bandwidth = car
        .modes()?
        .iter()
        .map(|m| 2.0 * m.eigenvalue.re.abs() / (2.0 * std::f64::consts::PI))
        .fold(f64::INFINITY, f64::min);
    let settle = car.settling_time(1e-3, 0.5, run.duration)?;
    if spec.road.physical() {
        // Time-domain objectives only: no resolution to hold, but the road's and the Wk
        // filter's start-up too, and runs at least as long as the burn-in they pay.
        let settle = settle
            .max(crate::simulate::road_settling(&*spec.road, 1e-3))
            .max(crate::physical::weighting_settling(1e-3));
        return Ok((settle.max(PHYSICAL_MIN_RUN), settle));
    }
    let segment = bins_per_bandwidth(precision.target) / bandwidth;
    Ok((1.5 * segment, settle))
}

/// The classes of run length of `run`: its duration halved while a run still holds one
/// minimal Welch segment, longest first, s.
///
/// # Errors
/// The spectral plan's errors.
pub fn classes(spec: &MapSpec, run: LawRun) -> Result<Vec<f64>, SimError> {
    let plan = if spec.road.physical() { None } else { Some(spec.spectral.plan(spec.dt)?) };
    let mut out = vec![run.duration];
    loop {
        let next = out.last().expect("one class") / 2.0;
        let fits = match &plan {
            Some(plan) => plan.records(next, spec.dt, "duration").is_ok(),
            None => next >= crate::physical::MIN_DURATION,
        };
        if !fits {
            return Ok(out);
        }
        out.push(next);
    }
}

/// What a precision-targeted law runs over a map's cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The classes of run length, s ([`classes`]).
    pub lengths: Vec<f64>,
    /// Each cell's class (an index into `lengths`).
    pub class_of: Vec<usize>,
    /// Each class's burn-in, s: the longest settling time of its cells (`None` for a class
    /// no cell runs).
    pub burn_in: Vec<Option<f64>>,
}

impl Plan {
    /// The run length of cell `i`, s.
    pub fn duration(&self, i: usize) -> f64 {
        self.lengths[self.class_of[i]]
    }

    /// The burn-in of cell `i`'s class, s.
    pub fn burn_in_of(&self, i: usize) -> f64 {
        self.burn_in[self.class_of[i]].expect("a class its cells run")
    }
}

/// The [`Plan`] of `run` over `cells` to `precision`.
///
/// # Errors
/// As [`needs`].
pub fn plan(
    spec: &MapSpec,
    run: LawRun,
    cells: &[(f64, f64)],
    precision: &Precision,
) -> Result<Plan, SimError> {
    let lengths = classes(spec, run)?;
    let mut class_of = Vec::with_capacity(cells.len());
    let mut burn_in = vec![None::<f64>; lengths.len()];
    for &cell in cells {
        let (record, settle) = needs(spec, run, cell, precision)?;
        let k = lengths.iter().rposition(|&d| d >= record).unwrap_or(0);
        burn_in[k] = Some(burn_in[k].unwrap_or(0.0).max(settle));
        class_of.push(k);
    }
    Ok(Plan { lengths, class_of, burn_in })
}

/// Stein's rule over a batch's `cells` (see [`Precision`]): every cell runs
/// `precision.min_runs` roads, then, while its worst ratio `worst(ctx, i)` — the largest
/// half-width over `target · |value|` of its targeted objectives — exceeds 1, the runs that
/// bring it to 1 at that spread (the half-width goes as `1/√n` with `s₀` fixed) and a
/// check again, up to `max`. `run(ctx, r, active)` adds run `r` to the cells `active`
/// (indices, in order), all those still short of their count.
///
/// # Errors
/// The first error of `run` or `worst`.
pub(crate) fn sample<C>(
    ctx: &mut C,
    cells: usize,
    precision: &Precision,
    max: usize,
    mut run: impl FnMut(&mut C, usize, &[usize]) -> Result<(), SimError>,
    mut worst: impl FnMut(&mut C, usize) -> Result<f64, SimError>,
) -> Result<(), SimError> {
    let mut check = vec![precision.min_runs; cells];
    let mut active: Vec<usize> = (0..cells).collect();
    for r in 0..max {
        if active.is_empty() {
            break;
        }
        run(ctx, r, &active)?;
        let n = r + 1;
        let mut still = Vec::with_capacity(active.len());
        for i in active {
            if n < check[i] {
                still.push(i);
                continue;
            }
            let w = worst(ctx, i)?;
            if w <= 1.0 || n >= max {
                continue;
            }
            check[i] = ((n as f64 * w * w).ceil() as usize).max(n + 1).min(max);
            still.push(i);
        }
        active = still;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked: at (1e4, 1000) the body mode is near 1 Hz with damping ratio near 0.3,
    /// a bandwidth near 0.6 Hz: at a 20 % target, 4.5 bins (0.13 Hz) need a segment of
    /// 7.5 s and a record of 11 s, so the class is 600 s halved to 18.75 s; the softest
    /// corner needs the whole 600 s.
    #[test]
    fn classes_by_hand() {
        let spec = MapSpec::default();
        let run = spec.laws[0];
        let p = Precision::new(0.2);
        let classes = classes(&spec, run).unwrap();
        assert_eq!(classes, [600.0, 300.0, 150.0, 75.0, 37.5, 18.75, 9.375]);
        let (record, settle) = needs(&spec, run, (1e4, 1e3), &p).unwrap();
        assert!((10.0..13.0).contains(&record), "{record}");
        assert!(settle < record, "{settle}");
        let pl = plan(&spec, run, &[(1e4, 1e3), (1e2, 1e5)], &p).unwrap();
        assert_eq!(pl.class_of[0], 5);
        assert_eq!(bins_per_bandwidth(0.05), 2.0 / 0.05f64.sqrt());
        assert_eq!(bins_per_bandwidth(0.2), 4.47213595499958);
        assert!(needs(&spec, run, (1e2, 1e5), &p).unwrap().0 > 600.0);
        assert_eq!(pl.class_of[1], 0);
    }
}
