//! The bounds study (MISSION §11, the study's future work): a semi-active law at one design
//! point with its floor and ceiling factors swept, every objective against the passive car
//! at the same point on the same roads.
//!
//! Each `(floor, ceiling)` pair is simulated over the same `runs` roads as the passive car
//! (same seed, same burn-in), so the percentage of passive is a paired comparison: the
//! mean of the per-run ratios, with their standard error. At `floor = ceiling = 1` every
//! semi-active law is the passive damper, bit for bit (100 %, standard error 0).

use ridemap_control::Control;
use ridemap_optimize::{Grid, LogAxis};

use crate::error::{SimError, invalid};
use crate::objectives::PerObjective;
use crate::plan::Planner;
use crate::simulate::prepare;
use crate::spec::{BurnIn, LawRun, MapSpec};
use crate::stats::{Estimate, ObjectiveEstimate, mean_se};

/// What to sweep.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct BoundsSpec {
    /// The settings (vehicle, road, runs, scheme, dt, seed, spectral); its grid and laws
    /// are not read.
    pub map: MapSpec,
    /// The semi-active law and its run duration.
    pub law: LawRun,
    /// The design point `(k_s, c_s)`, N/m and N·s/m.
    pub point: (f64, f64),
    /// The floor factors (log-spaced). By default, 0.0625 … 1, five (× 2 each: the study's
    /// 0.5 among them).
    pub floors: LogAxis,
    /// The ceiling factors (log-spaced). By default, 1 … 5.0625, five (× 1.5 each: the
    /// study's 1.5 among them).
    pub ceilings: LogAxis,
}

impl BoundsSpec {
    /// The default sweep for `law` at `point` on `map`'s settings.
    pub fn new(map: MapSpec, law: LawRun, point: (f64, f64)) -> Self {
        Self {
            map,
            law,
            point,
            floors: LogAxis::new(0.0625, 1.0, 5).expect("a valid axis"),
            ceilings: LogAxis::new(1.0, 5.0625, 5).expect("a valid axis"),
        }
    }

    /// The `(floor, ceiling)` grid, floor the slow index (as `k_s` in a map).
    pub fn grid(&self) -> Grid {
        Grid { ks: self.floors, cs: self.ceilings }
    }
}

/// One `(floor, ceiling)` pair.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundsCell {
    /// Floor factor.
    pub floor: f64,
    /// Ceiling factor.
    pub ceiling: f64,
    /// Every objective of the road's family.
    pub objectives: PerObjective<ObjectiveEstimate>,
    /// `100 · law / passive` per objective (paired over runs), where the passive value is
    /// non-zero.
    pub percent: PerObjective<Option<Estimate>>,
}

/// The sweep's result.
#[derive(Debug, Clone)]
pub struct BoundsResult {
    /// The sweep.
    pub spec: BoundsSpec,
    /// The passive car at the point, on the same roads.
    pub passive: PerObjective<ObjectiveEstimate>,
    /// Every pair, in grid order (floor slow).
    pub cells: Vec<BoundsCell>,
    /// Burn-in per run, s.
    pub burn_in: f64,
}

/// Runs the sweep.
///
/// # Errors
/// A law that is not semi-active; invalid settings; the engine's errors at a pair (an
/// unstable ceiling, a blow-up).
pub fn bounds_study(spec: &BoundsSpec) -> Result<BoundsResult, SimError> {
    if !spec.law.law.is_semi_active() {
        return Err(invalid(
            "control",
            spec.law.law,
            "must be a semi-active law (the bounds are its floor and ceiling)",
        ));
    }
    spec.map.validate()?;
    let points = [spec.point];
    let mut params = spec.map.sim_params(spec.law);
    let passive_params = crate::spec::SimParams { control: Control::Passive, ..params.clone() };
    let burn_in = prepare(spec.map.vehicle, &points, &passive_params)?;
    params.burn_in = BurnIn::Seconds(burn_in);
    let passive_params =
        crate::spec::SimParams { burn_in: BurnIn::Seconds(burn_in), ..passive_params };
    let passive = crate::refine::estimates_at(&spec.map, &passive_params, &points)?.remove(0);
    let set = Planner::new(&*spec.map.road).estimator().objectives();
    let mut cells = Vec::new();
    for (floor, ceiling) in spec.grid().cells() {
        let bounds =
            ridemap_control::Bounds::new(floor, ceiling)?.with_alpha(spec.map.bounds.alpha())?;
        let p = crate::spec::SimParams { bounds, ..params.clone() };
        let objectives = crate::refine::estimates_at(&spec.map, &p, &points)?.remove(0);
        let percent = PerObjective::from_fn(set, |o| {
            let (law, pas) = (&objectives[o], &passive[o]);
            (pas.value != 0.0 && pas.per_run.iter().all(|v| *v != 0.0)).then(|| {
                let (_, se) = mean_se(law.per_run.iter().zip(&pas.per_run).map(|(x, y)| x / y));
                Estimate { value: 100.0 * (law.value / pas.value), se: 100.0 * se }
            })
        });
        cells.push(BoundsCell { floor, ceiling, objectives, percent });
    }
    Ok(BoundsResult { spec: spec.clone(), passive, cells, burn_in })
}
