//! `ridemap bounds`: a semi-active law's floor and ceiling factors swept at one design point.

use std::fmt::Write as _;
use std::path::Path;

use ridemap_app::format::sig;
use ridemap_app::map::figures::{self, Figure};
use ridemap_app::target::Target;
use ridemap_engine::bounds::{BoundsResult, BoundsSpec, bounds_study};
use ridemap_engine::control::Control;
use ridemap_engine::objectives::{ACC_W_RMS, RMS_H1, for_road};
use ridemap_engine::optimize::LogAxis;
use ridemap_engine::refine::{RefineSpec, refine};
use ridemap_engine::{LawRun, MapSpec, Parallelism, SimError, invalid};

use crate::args::MapArgs;
use crate::commands::map_config;
use ridemap_app::optimum::START_POINTS;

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
    for (field, set) in [
        ("controllers", m.controllers.is_some()),
        ("resume", m.resume),
        ("shard", m.shard.is_some()),
        ("refine", m.refine),
        ("variance-reduction", m.variance_reduction.is_some()),
    ] {
        if set {
            return Err(invalid(field, "given", "applies to `map` only"));
        }
    }
    if !args.control.is_semi_active() {
        return Err(invalid(
            "control",
            args.control,
            "must be a semi-active law (the bounds are its floor and ceiling)",
        ));
    }
    let mut cfg = map_config(m)?;
    if cfg.is_sweep() {
        return Err(invalid("speed", "a list", "must be one speed for bounds"));
    }
    if m.points.is_none() {
        cfg.points = START_POINTS;
    }
    cfg.controllers = vec![args.control.name().to_string()];
    let spec: MapSpec = cfg.to_spec(parallelism)?;
    let law = LawRun { law: args.control, duration: spec.laws[0].duration };
    let floors = axis("floors", &args.floors, LogAxis::new(0.0625, 1.0, 5).expect("valid"))?;
    let ceilings = axis("ceilings", &args.ceilings, LogAxis::new(1.0, 5.0625, 5).expect("valid"))?;
    let out = std::path::PathBuf::from(&cfg.out);
    let target = Target::prepare(&out, m.force, false)?;
    let comfort = if spec.road.physical() { &ACC_W_RMS } else { &RMS_H1 };
    let (point, how) = match (args.ks, args.cs) {
        (Some(k), Some(c)) => ((k, c), "the given design point".to_string()),
        (None, None) => {
            crate::say!(
                "ridemap bounds: finding {}'s {} optimum first (optimize)",
                args.control,
                comfort.name
            );
            let r = refine(&RefineSpec::new(spec.clone(), law, comfort, false))?;
            (
                (r.optimum.ks, r.optimum.cs),
                format!(
                    "{}'s refined {} optimum at the study's bounds ({} ± {})",
                    args.control,
                    comfort.name,
                    sig(r.optimum.value, 5),
                    sig(r.optimum.se, 2)
                ),
            )
        }
        _ => {
            return Err(invalid(
                if args.ks.is_none() { "ks" } else { "cs" },
                "missing",
                "give both --ks and --cs, or neither (the law's optimum)",
            ));
        }
    };
    spec.vehicle.at(point.0, point.1).build()?;
    let mut bs = BoundsSpec::new(spec.clone(), law, point);
    bs.floors = floors;
    bs.ceilings = ceilings;
    let t0 = std::time::Instant::now();
    let result = bounds_study(&bs)?;
    let dir = target.product();
    let mut files = vec![write_csv(&result, &dir)?];
    files.extend(write_figures(&result, cfg.dpi, &dir)?);
    let path = dir.join("summary.md");
    std::fs::write(&path, summary(&result, &how)).map_err(|e| io_err(&path, e))?;
    files.push("summary.md".into());
    let shown = target.path().to_path_buf();
    target.commit()?;
    let mut text = format!(
        "wrote {} files to {} in {:.1} s:\n",
        files.len(),
        shown.display(),
        t0.elapsed().as_secs_f64()
    );
    for f in files {
        let _ = writeln!(text, "  {}", shown.join(f).display());
    }
    Ok(text)
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(format!("could not write {}: {e}", path.display()))
}

fn write_csv(r: &BoundsResult, dir: &Path) -> Result<String, SimError> {
    let path = dir.join("bounds.csv");
    let set = for_road(&*r.spec.map.road);
    let mut text = String::from("controller,floor,ceiling");
    for o in set {
        let _ =
            write!(text, ",{0},{0}_se,{0}_percent_of_passive,{0}_percent_of_passive_se", o.name);
    }
    text.push('\n');
    let _ = write!(text, "passive,,");
    for o in set {
        let e = &r.passive[o];
        let _ = write!(text, ",{:e},{:e},1e2,0e0", e.value, e.se);
    }
    text.push('\n');
    for c in &r.cells {
        let _ = write!(text, "{},{:e},{:e}", r.spec.law.law, c.floor, c.ceiling);
        for o in set {
            let e = &c.objectives[o];
            let p = c.percent[o];
            let _ = write!(
                text,
                ",{:e},{:e},{},{}",
                e.value,
                e.se,
                p.map_or(String::new(), |p| format!("{:e}", p.value)),
                p.map_or(String::new(), |p| format!("{:e}", p.se))
            );
        }
        text.push('\n');
    }
    std::fs::write(&path, text).map_err(|e| io_err(&path, e))?;
    Ok("bounds.csv".into())
}

fn write_figures(r: &BoundsResult, dpi: u32, dir: &Path) -> Result<Vec<String>, SimError> {
    let sub = dir.join("figures");
    std::fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let grid = r.spec.grid();
    let mut files = Vec::new();
    for o in for_road(&*r.spec.map.road).iter().filter(|o| o.minimised && o.figure) {
        let values: Vec<f64> =
            r.cells.iter().map(|c| c.percent[o].map_or(f64::NAN, |p| p.value)).collect();
        if values.iter().all(|v| v.is_nan()) {
            continue;
        }
        let fig = Figure {
            title: format!(
                "{} {} as % of passive at k_s = {}, c_s = {}",
                r.spec.law.law,
                o.name,
                sig(r.spec.point.0, 4),
                sig(r.spec.point.1, 4)
            ),
            label: format!("{} (% of passive)", o.name),
            grid: &grid,
            values: &values,
            mark_min: true,
            linear: true,
            range: None,
            feasible: None,
            axes: [("floor", "floor factor (of c_s)"), ("ceiling", "ceiling factor (of c_s)")],
        };
        let stem = format!("bounds_{}_percent", o.name);
        figures::heatmap(&fig, &sub, &stem, dpi).map_err(|e| io_err(&sub, e))?;
        files.push(format!("figures/{stem}.png"));
        files.push(format!("figures/{stem}.svg"));
    }
    Ok(files)
}

fn summary(r: &BoundsResult, how: &str) -> String {
    let s = &r.spec;
    let set = for_road(&*s.map.road);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Bounds study: {} at k_s = {} N/m, c_s = {} N·s/m\n",
        s.law.law,
        sig(s.point.0, 5),
        sig(s.point.1, 5)
    );
    let _ = writeln!(
        md,
        "The point: {how}. {} runs × {} s per pair (burn-in {} s) on the same roads as the passive car at the point (seed {}); {} at dt = {} s; road: {}. Each value ± one standard error over runs; a percentage of passive is 100 × the ratio of the two means, its standard error that of the per-run ratios (paired over the common roads). At floor = ceiling = 1 the law is the passive damper.\n",
        s.map.runs,
        s.law.duration,
        r.burn_in,
        s.map.seed,
        s.map.scheme.name(),
        s.map.dt,
        s.map.road.describe()
    );
    let _ = writeln!(
        md,
        "Passive at the point: {}.\n",
        set.iter()
            .map(|o| format!(
                "{} = {} ± {} {}",
                o.name,
                sig(r.passive[o].value, 5),
                sig(r.passive[o].se, 2),
                o.unit
            ))
            .collect::<Vec<_>>()
            .join("; ")
    );
    let ceilings = s.ceilings.values();
    for o in set.iter().filter(|o| o.minimised && o.figure) {
        let _ = writeln!(md, "## {} as % of passive (rows: floor; columns: ceiling)\n", o.name);
        let _ = writeln!(
            md,
            "| floor \\ ceiling | {} |",
            ceilings.iter().map(|c| sig(*c, 4)).collect::<Vec<_>>().join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|".repeat(ceilings.len()));
        for (i, f) in s.floors.values().iter().enumerate() {
            let row: Vec<String> = (0..ceilings.len())
                .map(|j| {
                    r.cells[i * ceilings.len() + j].percent[o]
                        .map_or("-".into(), |p| format!("{:.2} ± {:.2}", p.value, p.se))
                })
                .collect();
            let _ = writeln!(md, "| {} | {} |", sig(*f, 4), row.join(" | "));
        }
        if let Some(best) = r
            .cells
            .iter()
            .filter_map(|c| c.percent[o].map(|p| (c, p)))
            .min_by(|a, b| a.1.value.total_cmp(&b.1.value))
        {
            let _ = writeln!(
                md,
                "\nBest: floor {}, ceiling {}: {:.2} ± {:.2} % of passive.\n",
                sig(best.0.floor, 4),
                sig(best.0.ceiling, 4),
                best.1.value,
                best.1.se
            );
        }
    }
    md
}
