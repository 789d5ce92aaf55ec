//! `bounds` as a library call: a semi-active law's floor and ceiling factors swept at one
//! design point (the engine's [`bounds_study`]), from a map's settings, its products
//! written — bounds.csv, the percent-of-passive figures (with the `figures` feature) and
//! summary.md. The front end parses its arguments and shows the [`Message`]s and the
//! files written; the computing and the files are the same whichever front end runs it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ridemap_engine::bounds::{BoundsResult, BoundsSpec, bounds_study};
use ridemap_engine::control::Control;
use ridemap_engine::objectives::ObjectiveSet;
use ridemap_engine::optimize::LogAxis;
use ridemap_engine::plan::Planner;
use ridemap_engine::refine::{RefineSpec, refine};
use ridemap_engine::{LawRun, MapSpec, Parallelism, SimError, invalid};

use crate::format::sig;
use crate::map::MapConfig;
#[cfg(feature = "figures")]
use crate::map::figures::{self, Figure};
use crate::run::{Message, Observer};
use crate::target::Target;

/// The floor factors swept unless given: 0.0625 … 1, × 2 apart (0.5 among them).
pub fn default_floors() -> LogAxis {
    LogAxis::new(0.0625, 1.0, 5).expect("valid")
}

/// The ceiling factors swept unless given: 1 … 5.0625, × 1.5 apart (1.5 among them).
pub fn default_ceilings() -> LogAxis {
    LogAxis::new(1.0, 5.0625, 5).expect("valid")
}

/// Checks that `law` has bounds to sweep.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `control` for a law that is not semi-active.
pub fn check_law(law: Control) -> Result<(), SimError> {
    if !law.is_semi_active() {
        return Err(invalid(
            "control",
            law,
            "must be a semi-active law (the bounds are its floor and ceiling)",
        ));
    }
    Ok(())
}

/// The map spec of a bounds study of `law` over `cfg` (one speed; the law alone).
///
/// # Errors
/// [`SimError::InvalidSetting`] for a speed sweep; the settings' own errors.
pub fn spec(cfg: &MapConfig, law: Control, parallelism: Parallelism) -> Result<MapSpec, SimError> {
    if cfg.is_sweep() {
        return Err(invalid("speed", "a list", "must be one speed for bounds"));
    }
    let cfg = MapConfig { controllers: vec![law], ..cfg.clone() };
    cfg.to_spec(parallelism)
}

/// A bounds study besides its map spec.
#[derive(Debug, Clone)]
pub struct BoundsRun {
    /// The semi-active law.
    pub law: Control,
    /// The design point's stiffness, N/m, and damping, N·s/m: both, or neither for the
    /// law's refined comfort optimum (the road's cell estimator's comfort objective).
    pub ks: Option<f64>,
    /// See `ks`.
    pub cs: Option<f64>,
    /// The floor factors swept.
    pub floors: LogAxis,
    /// The ceiling factors swept.
    pub ceilings: LogAxis,
    /// The output directory.
    pub out: PathBuf,
    /// Replace an existing output directory (only an untouched ridemap output).
    pub force: bool,
    /// The figures' resolution, dots per inch.
    pub dpi: u32,
}

/// What a bounds study wrote: its files (relative to `out`) and the seconds from the
/// study's start (after any optimum search) to the files in place.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundsWritten {
    pub out: PathBuf,
    pub files: Vec<String>,
    pub seconds: f64,
}

/// Runs the bounds study `run` on `spec` (from [`spec`]) and writes its products to
/// `run.out`; what the run does first (the optimum search) is told to `observer`.
///
/// # Errors
/// An input error naming the setting (the output directory, the design point), or the
/// engine's or the writers' error.
pub fn run(
    spec: &MapSpec,
    run: &BoundsRun,
    observer: &dyn Observer,
) -> Result<BoundsWritten, SimError> {
    let law = LawRun { law: run.law, duration: spec.laws[0].duration };
    let target = Target::prepare(&run.out, run.force, false)?;
    let (comfort, _) = Planner::new(&*spec.road).estimator().pair();
    let (point, how) = match (run.ks, run.cs) {
        (Some(k), Some(c)) => ((k, c), "the given design point".to_string()),
        (None, None) => {
            observer.message(Message::Note(format!(
                "finding {}'s {} optimum first (optimize)",
                run.law, comfort.name
            )));
            let r = refine(&RefineSpec::new(spec.clone(), law, comfort, false))?;
            (
                (r.optimum.ks, r.optimum.cs),
                format!(
                    "{}'s refined {} optimum at the study's bounds ({} ± {})",
                    run.law,
                    comfort.name,
                    sig(r.optimum.value, 5),
                    sig(r.optimum.se, 2)
                ),
            )
        }
        _ => {
            return Err(invalid(
                if run.ks.is_none() { "ks" } else { "cs" },
                "missing",
                "give both --ks and --cs, or neither (the law's optimum)",
            ));
        }
    };
    spec.vehicle.at(point.0, point.1).build()?;
    let mut bs = BoundsSpec::new(spec.clone(), law, point);
    bs.floors = run.floors;
    bs.ceilings = run.ceilings;
    let t0 = std::time::Instant::now();
    let result = bounds_study(&bs)?;
    let dir = target.product();
    let mut files = vec![write_csv(&result, &dir)?];
    #[cfg(feature = "figures")]
    files.extend(write_figures(&result, run.dpi, &dir)?);
    #[cfg(not(feature = "figures"))]
    let _ = run.dpi;
    let path = dir.join("summary.md");
    std::fs::write(&path, summary(&result, &how)).map_err(|e| io_err(&path, e))?;
    files.push("summary.md".into());
    let out = target.path().to_path_buf();
    target.commit()?;
    Ok(BoundsWritten { out, files, seconds: t0.elapsed().as_secs_f64() })
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(format!("could not write {}: {e}", path.display()))
}

/// The objectives of the study's road, in column order.
fn objectives(r: &BoundsResult) -> ObjectiveSet {
    Planner::new(&*r.spec.map.road).estimator().objectives()
}

fn write_csv(r: &BoundsResult, dir: &Path) -> Result<String, SimError> {
    let path = dir.join("bounds.csv");
    let set = objectives(r);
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

#[cfg(feature = "figures")]
fn write_figures(r: &BoundsResult, dpi: u32, dir: &Path) -> Result<Vec<String>, SimError> {
    let sub = dir.join("figures");
    std::fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let grid = r.spec.grid();
    let mut files = Vec::new();
    for o in objectives(r).iter().filter(|o| o.minimised && o.figure) {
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
    let set = objectives(r);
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
