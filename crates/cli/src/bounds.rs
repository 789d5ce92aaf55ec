//! `ridemap bounds`: a semi-active law's floor and ceiling factors swept at one design
//! point. Its flags here; the study and its files are the app's ([`ridemap_app::bounds`]).

use std::fmt::Write as _;

use ridemap_app::bounds::{self, BoundsRun};
use ridemap_app::map::MapConfig;
use ridemap_app::optimum::START_POINTS;
use ridemap_engine::control::Control;
use ridemap_engine::optimize::LogAxis;
use ridemap_engine::{Parallelism, SimError, invalid};

use crate::args::MapArgs;
use crate::terminal::Terminal;

/// `ridemap bounds`'s own flags.
#[derive(Debug, clap::Args)]
pub struct BoundsArgs {
    /// The semi-active law.
    #[arg(long, default_value = "skyhook")]
    pub control: Control,
    /// The design point's stiffness, N/m (with --cs; without both, the law's refined
    /// comfort optimum: rms_h1 on the white road, acc_w_rms on a physical one).
    #[arg(long, value_parser = crate::args::real("ks", "finite and > 0 (N/m)"), allow_negative_numbers = true)]
    pub ks: Option<f64>,
    /// The design point's damping, N·s/m.
    #[arg(long, value_parser = crate::args::real("cs", "finite and > 0 (N·s/m)"), allow_negative_numbers = true)]
    pub cs: Option<f64>,
    /// Floor factors as LO,HI,N (log-spaced; default 0.0625,1,5: × 2 apart, 0.5 among them).
    #[arg(long)]
    pub floors: Option<String>,
    /// Ceiling factors as LO,HI,N (log-spaced; default 1,5.0625,5: × 1.5 apart, 1.5 among
    /// them).
    #[arg(long)]
    pub ceilings: Option<String>,
    /// The map's settings: roads, runs, durations, road model; --out and --force.
    #[command(flatten)]
    pub map: MapArgs,
}

fn axis(field: &str, text: &Option<String>, default: LogAxis) -> Result<LogAxis, SimError> {
    let Some(t) = text else { return Ok(default) };
    let bad = |why: &str| invalid(field, t, why.to_string());
    let parts: Vec<&str> = t.split(',').map(str::trim).collect();
    let [lo, hi, n] = parts[..] else { return Err(bad("must be LO,HI,N, e.g. 0.1,1,5")) };
    let (lo, hi): (f64, f64) = match (lo.parse(), hi.parse()) {
        (Ok(a), Ok(b)) => (a, b),
        _ => return Err(bad("LO and HI must be numbers")),
    };
    let n: usize = n.parse().map_err(|_| bad("N must be a whole number from 2 to 41"))?;
    if !(2..=41).contains(&n) {
        return Err(bad("N must be a whole number from 2 to 41"));
    }
    if field == "floors" && !(lo > 0.0 && hi <= 1.0 && lo < hi) {
        return Err(bad("must have 0 < LO < HI ≤ 1 (a floor is a fraction of c_s)"));
    }
    if field == "ceilings" && !(lo >= 1.0 && lo < hi && hi <= 100.0) {
        return Err(bad("must have 1 ≤ LO < HI ≤ 100 (a ceiling is a multiple of c_s)"));
    }
    LogAxis::new(lo, hi, n).map_err(|e| bad(&e.to_string()))
}

/// Runs `ridemap bounds`.
///
/// # Errors
/// Bad settings (named), or the engine's errors.
pub fn run(args: &BoundsArgs, parallelism: Parallelism) -> Result<String, SimError> {
    let m = &args.map;
    m.refuse(
        &["controllers", "formats", "resume", "shard", "refine", "variance_reduction"],
        "applies to `map` only",
    )?;
    bounds::check_law(args.control)?;
    let cfg = m.config(MapConfig { points: START_POINTS, ..MapConfig::default() })?;
    let spec = bounds::spec(&cfg, args.control, parallelism)?;
    let run = BoundsRun {
        law: args.control,
        ks: args.ks,
        cs: args.cs,
        floors: axis("floors", &args.floors, bounds::default_floors())?,
        ceilings: axis("ceilings", &args.ceilings, bounds::default_ceilings())?,
        out: std::path::PathBuf::from(&cfg.out),
        force: m.force,
        dpi: cfg.dpi,
    };
    let written = bounds::run(&spec, &run, &Terminal::named("bounds"))?;
    let mut text = format!(
        "wrote {} files to {} in {:.1} s:\n",
        written.files.len(),
        written.out.display(),
        written.seconds
    );
    for f in &written.files {
        let _ = writeln!(text, "  {}", written.out.join(f).display());
    }
    Ok(text)
}
