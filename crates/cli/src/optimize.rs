//! `ridemap optimize`: the continuous optimum of one objective for one law. Its flags here;
//! the search, its run and its text are the app's ([`ridemap_app::optimum`],
//! [`ridemap_app::optimize`]).

use ridemap_app::optimum::{START_POINTS, search};
use ridemap_engine::control::Control;
use ridemap_engine::{Parallelism, SimError, invalid};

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
    let optimized = ridemap_app::optimize::run(spec, &rs)?;
    Ok(if args.json { optimized.json() } else { optimized.table() })
}
