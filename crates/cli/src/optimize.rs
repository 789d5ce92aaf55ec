//! `ridemap optimize`: the continuous optimum of one objective for one law.

use std::fmt::Write as _;

use ridemap_engine::control::Control;
use ridemap_engine::objectives::minimised_named;
use ridemap_engine::optimize::Termination;
use ridemap_engine::refine::{RefineSpec, Refined, refine};
use ridemap_engine::{LawRun, MapSpec, Parallelism, SimError, invalid};
use serde_json::json;

use crate::{MapArgs, map_config};

/// The start map's points per axis unless `--points` or the TOML file sets them.
pub const START_POINTS: usize = 9;

/// `ridemap optimize`'s own flags.
#[derive(Debug, clap::Args)]
pub struct OptimizeArgs {
    /// Damper law.
    #[arg(long, default_value = "passive")]
    pub control: Control,
    /// The objective to minimise (one of the road's: rms_h1, roadhold, ms_disp, ms_acc on
    /// the white road; acc_rms, acc_w_rms, tyre_load_rms, lift_off on a physical one).
    #[arg(long)]
    pub objective: String,
    /// Exact values of the passive car instead of simulation.
    #[arg(long)]
    pub exact: bool,
    /// Roads of the final evaluation at the optimum (default 4 × --runs).
    #[arg(long, allow_negative_numbers = true)]
    pub final_runs: Option<i64>,
    /// Octave-band limits on the body's transmissibility |x_s / z| with --exact, as
    /// CENTRE_HZ=GAIN pairs, e.g. 1=1.5,2=1.2 (max |H1| over [f_c/√2, f_c √2] ≤ GAIN).
    #[arg(long, value_delimiter = ',')]
    pub octave_limits: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The map's settings: the start map (its grid, default 9 × 9, is the search's box),
    /// roads, durations, road model and constraints.
    #[command(flatten)]
    pub map: MapArgs,
}

/// Runs `ridemap optimize`.
///
/// # Errors
/// Bad settings (named), or the engine's errors.
pub fn run(args: &OptimizeArgs, parallelism: Parallelism) -> Result<String, SimError> {
    let m = &args.map;
    for (field, set) in [
        ("controllers", m.controllers.is_some()),
        ("out", m.out.is_some()),
        ("force", m.force),
        ("resume", m.resume),
        ("shard", m.shard.is_some()),
        ("variance-reduction", m.variance_reduction.is_some()),
        ("refine", m.refine),
    ] {
        if set {
            return Err(invalid(
                field,
                "given",
                "applies to `map` only (optimize takes one --control and writes no files)",
            ));
        }
    }
    let mut cfg = map_config(m)?;
    let toml_points = match &m.config {
        Some(path) => std::fs::read_to_string(path)
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .is_some_and(|t| t.contains_key("points")),
        None => false,
    };
    if m.points.is_none() && !toml_points {
        cfg.points = START_POINTS;
    }
    if cfg.is_sweep() {
        return Err(invalid("speed", "a list", "must be one speed for optimize"));
    }
    cfg.controllers = vec![args.control.name().to_string()];
    let spec: MapSpec = cfg.to_spec(parallelism)?;
    let objective = minimised_named(&args.objective, &*spec.road)?;
    let law = LawRun { law: args.control, duration: spec.laws[0].duration };
    let mut rs = RefineSpec::new(spec.clone(), law, objective, args.exact);
    if let Some(n) = args.final_runs {
        if n < 2 || n > ridemap_engine::spec::MAX_RUNS as i64 {
            return Err(invalid(
                "final-runs",
                n,
                format!("must be a whole number from 2 to {}", ridemap_engine::spec::MAX_RUNS),
            ));
        }
        rs.final_runs = Some(n as usize);
    }
    for pair in &args.octave_limits {
        let bad = || invalid("octave-limits", pair, "must be CENTRE_HZ=GAIN, e.g. 2=1.2");
        let (f, g) = pair.split_once('=').ok_or_else(bad)?;
        let (Ok(centre_hz), Ok(max_gain)) = (f.trim().parse::<f64>(), g.trim().parse::<f64>())
        else {
            return Err(bad());
        };
        rs.octave_limits.push(ridemap_engine::refine::OctaveLimit { centre_hz, max_gain });
    }
    let t0 = std::time::Instant::now();
    let r = refine(&rs)?;
    let seconds = t0.elapsed().as_secs_f64();
    let map_cost = map_cost(&spec, &r);
    Ok(if args.json {
        json_text(&r, &spec, seconds, map_cost)
    } else {
        table(&r, &spec, seconds, map_cost)
    })
}

/// The simulated time a study-sized map of this law (41 × 41 cells, the same runs,
/// duration and burn-in) would take, s.
fn map_cost(spec: &MapSpec, r: &Refined) -> f64 {
    41.0 * 41.0 * spec.runs as f64 * (r.burn_in + spec.laws[0].duration)
}

fn json_text(r: &Refined, spec: &MapSpec, seconds: f64, map_cost: f64) -> String {
    let o = r.objective;
    let v = json!({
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
            "study_map_41x41": if r.exact { 0.0 } else { map_cost },
        },
        "constraints": spec.constraints.describe(),
        "road": spec.road.name(),
        "seconds": seconds,
    });
    let mut text = serde_json::to_string_pretty(&v).expect("a JSON value");
    text.push('\n');
    text
}

fn table(r: &Refined, spec: &MapSpec, seconds: f64, map_cost: f64) -> String {
    let o = r.objective;
    let mut t = String::new();
    let what = if r.exact {
        "exact".to_string()
    } else {
        format!("{} runs × {} s", spec.runs, spec.laws[0].duration)
    };
    let _ = writeln!(
        t,
        "Continuous optimum of {} ({}, {}) for {}: Nelder–Mead over (ln k_s, ln c_s) inside the start map's box, from its best cell ({what}).",
        o.name, o.unit, o.meaning, r.law
    );
    let _ = writeln!(t, "Road: {}.", spec.road.describe());
    if !spec.constraints.is_empty() {
        let _ = writeln!(t, "Constraints: {}.", spec.constraints.describe());
    }
    let se = |v: f64| if r.exact { "-".to_string() } else { format!("{v:.3e}") };
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "{:<26} {:>12} {:>14} {:>14} {:>10}",
        "", "k_s (N/m)", "c_s (N·s/m)", o.name, "± se"
    );
    let _ = writeln!(
        t,
        "{:<26} {:>12.5e} {:>14.5e} {:>14.6e} {:>10}",
        format!("best of {} cells", r.start_cells),
        r.start.ks,
        r.start.cs,
        r.start.value,
        se(r.start.se)
    );
    let label =
        if r.exact { "refined".to_string() } else { format!("refined ({} roads)", r.final_runs) };
    let _ = writeln!(
        t,
        "{:<26} {:>12.5e} {:>14.5e} {:>14.6e} {:>10}",
        label,
        r.optimum.ks,
        r.optimum.cs,
        r.optimum.value,
        se(r.optimum.se)
    );
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "Search: {} points in {} batches ({} iterations, {} restarts), {}{}.",
        r.evaluations,
        r.batches,
        r.iterations,
        r.restarts,
        if r.termination == Termination::Converged {
            "converged"
        } else {
            "stopped at the evaluation budget"
        },
        if r.on_boundary {
            "; the optimum is on the box's edge (widen the grid to look beyond it)"
        } else {
            ""
        }
    );
    if !r.exact {
        let total: f64 = r.simulated_s.iter().sum();
        let _ = writeln!(
            t,
            "Simulated time (points × runs × (burn-in {} s + duration)): start map {:.3e} s, search {:.3e} s, final {:.3e} s; total {:.3e} s against {:.3e} s for a 41 × 41 map of this law at these settings.",
            r.burn_in, r.simulated_s[0], r.simulated_s[1], r.simulated_s[2], total, map_cost
        );
        let _ = writeln!(
            t,
            "The search's own value there over the map's {} roads: {:.6e}.",
            spec.runs, r.search_value
        );
    }
    let _ = writeln!(t, "Wall time {seconds:.1} s.");
    t
}
