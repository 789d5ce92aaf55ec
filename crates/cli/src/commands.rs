//! The commands: each turns its arguments into the app's or the engine's calls and returns
//! the text for stdout (messages go to stderr through `say!`, the map's progress to the
//! terminal's bar).

use std::fmt::Write as _;

use ridemap_app::format::sig;
use ridemap_app::map::{self, MapConfig};
use ridemap_app::memory::Memory;
use ridemap_app::run::{self, MapRun, Written};
use ridemap_app::say::transient_text;
use ridemap_app::simulate::SimulateConfig;
use ridemap_engine::integrators::OutputSet;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::objectives::ACC_W_RMS;
use ridemap_engine::plan::Planner;
use ridemap_engine::{Parallelism, SimError, invalid};
use serde_json::json;

use crate::args::{
    CarArgs, Given, Kernel, MapArgs, MergeArgs, OptimizeArgs, PointArgs, SimulateArgs,
};
use crate::output;
use crate::terminal::Terminal;

/// `ridemap map`: the settings, then the app's run (a map, a speed sweep, a resumed run or
/// a shard) with the terminal as its observer; the files written, for stdout.
pub(crate) fn run_map(
    args: &MapArgs,
    parallelism: Parallelism,
    memory: Memory,
) -> Result<String, SimError> {
    let cfg = args.config(MapConfig::default())?;
    let how = MapRun { force: args.force, resume: args.resume, shard: args.shard.clone() };
    let mut text = String::new();
    match run::run_map(&cfg, &how, parallelism, memory, &Terminal::new())? {
        Written::Map { out, files, seconds } => {
            let _ = writeln!(
                text,
                "wrote {} files to {} in {seconds:.1} s:",
                files.len(),
                out.display()
            );
            for f in files {
                let _ = writeln!(text, "  {}", f.display());
            }
        }
        Written::Sweep { out, files, speeds, seconds } => {
            let _ = writeln!(
                text,
                "wrote {} files for {speeds} speeds to {} in {seconds:.1} s; each law's optimum \
                 against speed in {}:",
                files.len(),
                out.display(),
                out.join("summary.md").display()
            );
            for f in files.iter().filter(|f| !f.contains('/') || f.starts_with("figures/")) {
                let _ = writeln!(text, "  {}", out.join(f).display());
            }
        }
        Written::Shard { out, index, count, units } => {
            let _ = writeln!(
                text,
                "wrote shard {index} of {count} ({units} work units) to {}",
                out.display()
            );
        }
    }
    Ok(text)
}

/// `ridemap merge`: the app's merge of the shards, for stdout the files written.
pub(crate) fn merge(args: &MergeArgs, parallelism: Parallelism) -> Result<String, SimError> {
    let merged = run::merge(
        &args.shards,
        &args.out,
        args.force,
        args.formats.as_deref(),
        parallelism,
        &Terminal::new(),
    )?;
    Ok(format!(
        "merged {} shards into {} files in {}\n",
        merged.shards,
        merged.files.len(),
        merged.out.display()
    ))
}

pub(crate) fn bench(
    kernel: Kernel,
    points: usize,
    steps: f64,
    json: bool,
    parallelism: Parallelism,
) -> Result<String, SimError> {
    let Kernel { control, scheme, record, outputs } = kernel;
    if !(1.0..=1e13).contains(&steps) || steps.fract() != 0.0 {
        return Err(invalid("steps", steps, "must be a whole number in [1, 1e13]"));
    }
    let info = ridemap_engine::bench::run(
        control,
        scheme,
        points,
        steps.round() as u64,
        record,
        outputs,
        parallelism,
    )?;
    if json {
        let v = json!({
            "lane_steps_per_s": info.lane_steps_per_s,
            "seconds": info.seconds,
            "points": info.points,
            "steps": info.steps,
            "control": control.name(),
            "integrator": scheme.name(),
            "record_every": record,
            "outputs": if outputs == OutputSet::Study { "study" } else { "physical" },
            "threads": info.threads,
        });
        Ok(json_text(&v))
    } else {
        Ok(format!(
            "{} {}: {} points × {} steps in {:.3} s = {:.4e} lane-steps/s on {} threads\n",
            control.name(),
            scheme,
            info.points,
            info.steps,
            info.seconds,
            info.lane_steps_per_s,
            info.threads
        ))
    }
}

pub(crate) fn analytic(
    args: &CarArgs,
    road_args: &Given<map::RoadConfig>,
    json: bool,
) -> Result<String, SimError> {
    let car = args.params().build()?;
    let mut road = map::RoadConfig::default();
    road_args.lay_over(&mut road)?;
    let road = road.one()?;
    let search = PeakSearch::default();
    let estimator = Planner::new(&*road).estimator();
    let values = estimator.passive(car, &*road, &search).values()?;
    let modes = car.modes()?;
    if json {
        let modes: Vec<_> = modes
            .iter()
            .map(|m| {
                json!({
                    "natural_hz": m.natural_hz,
                    "damping_ratio": m.damping_ratio,
                    "eigenvalue_re": m.eigenvalue.re,
                    "eigenvalue_im": m.eigenvalue.im,
                })
            })
            .collect();
        let mut v = serde_json::Map::new();
        for (o, &x) in values.iter() {
            v.insert(o.name.into(), json!(x));
        }
        v.insert("modes".into(), json!(modes));
        v.insert("road".into(), json!(road.name()));
        v.insert("road_description".into(), json!(road.describe()));
        // The ISO 2631-1 rating, where the weighted acceleration is among the values.
        if let Some(&x) = values.get(&ACC_W_RMS) {
            v.insert("comfort".into(), json!(map::comfort(x)));
        }
        return Ok(json_text(&v));
    }
    let mut text = format!(
        "Passive quarter car, k_s = {} N/m, c_s = {} N·s/m (M_s = {} kg, M_u = {} kg, k_u = {} N/m)\n",
        args.point.ks, args.point.cs, args.ms, args.mu, args.kt
    );
    text.push_str(&estimator.heading(&*road, true));
    let rows: Vec<Vec<String>> = values
        .iter()
        .map(|(o, &x)| {
            let mut meaning = o.meaning.to_string();
            if o.name == ACC_W_RMS.name {
                meaning = format!("{meaning}; ISO 2631-1 Annex C: {}", map::comfort(x));
            }
            output::row(o.name, x, o.unit, &meaning)
        })
        .collect();
    text.push_str(&output::table(&["quantity", "value", "unit", "meaning"], &rows));
    text.push_str("\nModes (eigenvalues of A):\n");
    let rows: Vec<Vec<String>> = modes
        .iter()
        .map(|m| {
            vec![
                format!("{:.6}", m.natural_hz),
                format!("{:.6}", m.damping_ratio),
                format!("{:.6} {:+.6}j", m.eigenvalue.re, m.eigenvalue.im),
            ]
        })
        .collect();
    text.push_str(&output::table(&["natural (Hz)", "damping ratio", "eigenvalue (1/s)"], &rows));
    Ok(text)
}

pub(crate) fn simulate(
    args: &SimulateArgs,
    parallelism: Parallelism,
    memory: Memory,
) -> Result<String, SimError> {
    let mut cfg = SimulateConfig::default();
    args.settings.lay_over(&mut cfg)?;
    let params = cfg.params(parallelism)?;
    let PointArgs { ks, cs } = args.point;
    let car = cfg.vehicle().at(ks, cs).build()?;
    memory.check(ridemap_engine::simulate::memory_bytes(1, &params))?;
    let info = ridemap_engine::simulate(cfg.vehicle(), &[(ks, cs)], &params)?;
    if let Some(t) = info.transient {
        crate::say!("warning: {}", transient_text(&t, cfg.duration));
    }
    if let Some(b) = info.scheme_bias {
        crate::say!("warning: {b}");
    }
    let p = &info.points[0];
    let search = PeakSearch::default();
    let estimator = Planner::new(&*params.road).estimator();
    let known = estimator.exact(cfg.control, car, &*params.road, &search)?;
    let estimates: Vec<_> =
        p.estimates.iter().filter_map(|(o, e)| e.as_ref().map(|e| (o, e))).collect();
    if args.json {
        let mut v = serde_json::Map::new();
        for &(o, e) in &estimates {
            v.insert(o.name.into(), json!(e.value));
            v.insert(format!("{}_se", o.name), json!(e.se));
            if let Some(x) = known.value(o) {
                v.insert(format!("{}_exact", o.name), json!(x));
            }
        }
        return Ok(json_text(&v));
    }
    let mut text = format!(
        "{} damper, k_s = {} N/m, c_s = {} N·s/m; {} at dt = {} s; {} runs × {} s after a {} s burn-in; seed {}\n",
        cfg.control.name(),
        ks,
        cs,
        cfg.integrator,
        cfg.dt,
        cfg.runs,
        cfg.duration,
        info.burn_in,
        cfg.seed
    );
    text.push_str(&estimator.heading(&*params.road, false));
    let mut rows = Vec::new();
    for &(o, e) in &estimates {
        rows.push(vec![
            o.name.to_string(),
            sig(e.value, 6),
            sig(e.se, 2),
            known.value(o).map_or("-".to_string(), |v| sig(v, 6)),
            o.unit.to_string(),
        ]);
    }
    text.push_str(&output::table(&["quantity", "estimate", "± se", "exact", "unit"], &rows));
    Ok(text)
}

/// A JSON value as pretty text with a final newline.
fn json_text(v: &impl serde::Serialize) -> String {
    serde_json::to_string_pretty(v).expect("JSON of plain data") + "\n"
}

/// `ridemap optimize`: the start map's settings (its grid, 9 × 9 unless `points` is set in
/// the file or by a flag, is the search's box), then the app's search and run.
pub(crate) fn optimize(args: &OptimizeArgs, parallelism: Parallelism) -> Result<String, SimError> {
    use ridemap_app::optimum::{START_POINTS, search};
    let m = &args.map;
    m.refuse(
        &[
            "controllers",
            "out",
            "dpi",
            "formats",
            "force",
            "resume",
            "shard",
            "variance_reduction",
            "refine",
        ],
        "applies to `map` only (optimize takes one --control and writes no files)",
    )?;
    let cfg = m.config(MapConfig { points: START_POINTS, ..MapConfig::default() })?;
    let (spec, mut rs) =
        search(&cfg, args.control, &args.objective, args.exact, args.final_runs, parallelism)?;
    rs.octave_limits.extend(args.octave_limits.iter().copied());
    let optimized = ridemap_app::optimize::run(spec, &rs)?;
    Ok(if args.json { optimized.json() } else { optimized.table() })
}
