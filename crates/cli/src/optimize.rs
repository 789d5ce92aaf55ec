//! `ridemap optimize`: the continuous optimum of one objective for one law.

use std::fmt::Write as _;

use ridemap_app::optimum::{START_POINTS, describe, map_cost, search};
use ridemap_engine::control::Control;
use ridemap_engine::optimize::Termination;
use ridemap_engine::refine::{Refined, refine};
use ridemap_engine::{MapSpec, Parallelism, SimError, invalid};
use serde_json::json;

use crate::args::MapArgs;
use crate::commands::map_config;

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
        ("dpi", m.dpi.is_some()),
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
    let (spec, mut rs) =
        search(&cfg, args.control, &args.objective, args.exact, args.final_runs, parallelism)?;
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
    Ok(if args.json {
        json_text(&r, &spec, seconds)
    } else {
        table(&r, &spec, seconds, map_cost(&spec, &r))
    })
}

fn json_text(r: &Refined, spec: &MapSpec, seconds: f64) -> String {
    let mut v = describe(r, spec);
    v["seconds"] = json!(seconds);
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
