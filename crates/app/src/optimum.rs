//! `optimize` as a library call: the command line's `ridemap optimize` and the Python
//! package's `ridemap.optimize` set up the same search from a map's settings and describe
//! its result with the same fields.

use ridemap_engine::control::Control;
use ridemap_engine::objectives::minimised_named;
use ridemap_engine::optimize::Termination;
use ridemap_engine::plan::Planner;
use ridemap_engine::refine::{RefineSpec, Refined};
use ridemap_engine::{LawRun, MapSpec, Parallelism, SimError, invalid};
use serde_json::{Value, json};

use crate::map::MapConfig;

/// The start map's points per axis unless the settings give them.
pub const START_POINTS: usize = 9;

/// The search for the minimum of `objective` for `law` over `cfg`'s grid (the start map,
/// whose box bounds the search): the map's spec and the search's, `final_runs` roads at
/// the optimum (by default 4 × the runs).
///
/// # Errors
/// [`SimError::InvalidSetting`] for a speed sweep, an objective the road does not have, or
/// `final_runs` outside [2, `MAX_RUNS`]; the settings' own errors.
pub fn search(
    cfg: &MapConfig,
    law: Control,
    objective: &str,
    exact: bool,
    final_runs: Option<i64>,
    parallelism: Parallelism,
) -> Result<(MapSpec, RefineSpec), SimError> {
    if cfg.is_sweep() {
        return Err(invalid("speed", "a list", "must be one speed for optimize"));
    }
    let cfg = MapConfig { controllers: vec![law], ..cfg.clone() };
    let spec: MapSpec = cfg.to_spec(parallelism)?;
    let o = minimised_named(objective, Planner::new(&*spec.road).estimator().objectives())?;
    let run = LawRun { law, duration: spec.laws[0].duration };
    let mut rs = RefineSpec::new(spec.clone(), run, o, exact);
    if let Some(n) = final_runs {
        let max = ridemap_engine::spec::MAX_RUNS;
        if n < 2 || n > max as i64 {
            return Err(invalid(
                "final-runs",
                n,
                format!("must be a whole number from 2 to {max}"),
            ));
        }
        rs.final_runs = Some(n as usize);
    }
    Ok((spec, rs))
}

/// The simulated time a study-sized map of this law (41 × 41 cells, the same runs,
/// duration and burn-in) would take, s.
pub fn map_cost(spec: &MapSpec, r: &Refined) -> f64 {
    41.0 * 41.0 * spec.runs as f64 * (r.burn_in + spec.laws[0].duration)
}

/// The result `r` of a search on `spec` as `ridemap optimize --json` prints it (less its
/// wall time, `seconds`): the optimum with its standard error and unit, how the search
/// went, the best cell it started from, the runs and the simulated time.
pub fn describe(r: &Refined, spec: &MapSpec) -> Value {
    let o = r.objective;
    json!({
        "control": r.law.name(),
        "objective": o.name,
        "unit": o.unit,
        "exact": r.exact,
        "k_s": r.optimum.ks,
        "c_s": r.optimum.cs,
        "value": r.optimum.value,
        "value_se": r.optimum.se,
        "search_value": r.search_value,
        "evaluations": r.evaluations,
        "batches": r.batches,
        "iterations": r.iterations,
        "restarts": r.restarts,
        "converged": r.termination == Termination::Converged,
        "on_boundary": r.on_boundary,
        "start": {
            "k_s": r.start.ks, "c_s": r.start.cs, "value": r.start.value, "value_se": r.start.se,
            "cells": r.start_cells,
        },
        "runs": spec.runs,
        "final_runs": r.final_runs,
        "duration_s": spec.laws[0].duration,
        "burn_in_s": r.burn_in,
        "simulated_s": {
            "start_map": r.simulated_s[0],
            "search": r.simulated_s[1],
            "final": r.simulated_s[2],
            "total": r.simulated_s.iter().sum::<f64>(),
            "study_map_41x41": if r.exact { 0.0 } else { map_cost(spec, r) },
        },
        "constraints": spec.constraints.describe(),
        "road": spec.road.name(),
    })
}
