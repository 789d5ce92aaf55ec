//! The commands: each turns its arguments into the app's or the engine's calls and returns
//! the text for stdout (messages go to stderr through `say!`, the map's progress to the
//! terminal's bar).

use std::fmt::Write as _;

use ridemap_app::format::sig;
use ridemap_app::map::{self, MapConfig};
use ridemap_app::memory::Memory;
use ridemap_app::run::{self, MapRun, Written};
use ridemap_app::say::transient_text;
use ridemap_engine::control::{Bounds, Control};
use ridemap_engine::integrators::OutputSet;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::objectives::ACC_W_RMS;
use ridemap_engine::plan::Planner;
use ridemap_engine::{BurnIn, Parallelism, SimError, SimParams, invalid};
use serde_json::json;

use crate::args::{CarArgs, Kernel, MapArgs, MergeArgs, RoadArgs, SimulateArgs};
use crate::output;
use crate::terminal::Terminal;

/// The map's settings: the TOML file's, then the flags over them.
pub(crate) fn map_config(args: &MapArgs) -> Result<MapConfig, SimError> {
    let mut cfg = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                invalid("config", path.display(), format!("a readable TOML file ({e})"))
            })?;
            MapConfig::from_toml(&text, &path.display().to_string())?
        }
        None => MapConfig::default(),
    };
    if let Some(v) = args.points {
        cfg.points = v;
    }
    if let Some(v) = args.runs {
        cfg.runs = v;
    }
    if let Some(v) = args.duration {
        cfg.set_every_duration(v);
    }
    if let Some(v) = args.groundhook_duration {
        // The older flag sets the older key (so its errors name it), over the file's table.
        cfg.durations.remove(Control::Groundhook.name());
        cfg.groundhook_duration = Some(v);
    }
    for pair in &args.law_duration {
        let bad = |why: String| invalid("law-duration", pair, why);
        let (law, seconds) = pair
            .split_once('=')
            .ok_or_else(|| bad("must be LAW=SECONDS, e.g. groundhook=1200".into()))?;
        let law: Control = law.trim().parse().map_err(bad)?;
        let seconds: f64 = match seconds.trim().parse() {
            Ok(v) if f64::is_finite(v) && v > 0.0 => v,
            _ => return Err(bad("the seconds must be a finite number > 0".into())),
        };
        cfg.durations.insert(law.name().to_string(), seconds);
    }
    if let Some(v) = &args.controllers {
        cfg.controllers = v.clone();
    }
    if let Some(v) = args.seed {
        cfg.seed = v;
    }
    if let Some(v) = &args.out {
        cfg.out = v.clone();
    }
    if let Some(v) = args.dpi {
        cfg.dpi = v;
    }
    if let Some(v) = &args.formats {
        cfg.formats = Some(v.clone());
    }
    if let Some(v) = &args.variance_reduction {
        cfg.variance_reduction = v.clone();
    }
    if let Some(v) = &args.precision {
        cfg.precision = Some(map::PrecisionText::Text(v.clone()));
    }
    if let Some(v) = args.min_runs {
        cfg.min_runs = v;
    }
    if let Some(v) = args.max_runs {
        cfg.max_runs = v;
    }
    if let Some(v) = &args.precision_objectives {
        cfg.precision_objectives = v.clone();
    }
    if let Some(v) = &args.road {
        cfg.road.model = v.clone();
    }
    if let Some(v) = &args.speed {
        let list: Vec<map::SpeedText> = v.iter().map(|s| map::SpeedText::Text(s.clone())).collect();
        cfg.road.speed = Some(if list.len() == 1 {
            map::Speeds::One(list[0].clone())
        } else {
            map::Speeds::Many(list)
        });
    }
    if let Some(v) = args.cutoff {
        cfg.road.cutoff = Some(v);
    }
    if let Some(v) = args.gd0 {
        cfg.road.gd0 = Some(v);
    }
    if let Some(v) = args.waviness {
        cfg.road.waviness = Some(v);
    }
    if let Some(v) = args.max_sag {
        cfg.max_sag = Some(v);
    }
    if let Some(v) = args.max_travel {
        cfg.max_travel = Some(v);
    }
    if let Some(v) = args.max_lift_off {
        cfg.max_lift_off = Some(v);
    }
    if args.refine {
        cfg.refine = true;
    }
    if let Some(v) = args.alpha {
        cfg.alpha = v;
    }
    Ok(cfg)
}

/// `ridemap map`: the settings, then the app's run (a map, a speed sweep, a resumed run or
/// a shard) with the terminal as its observer; the files written, for stdout.
pub(crate) fn run_map(
    args: &MapArgs,
    parallelism: Parallelism,
    memory: Memory,
) -> Result<String, SimError> {
    let cfg = map_config(args)?;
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
    road_args: &RoadArgs,
    json: bool,
) -> Result<String, SimError> {
    let car = args.params().build()?;
    let road = road_args.road()?;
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
        args.ks, args.cs, args.ms, args.mu, args.kt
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
    let burn_in = if args.burn_in == "auto" {
        BurnIn::Auto
    } else {
        let v: f64 = args
            .burn_in
            .parse()
            .map_err(|_| invalid("burn-in", &args.burn_in, "a number of seconds ≥ 0, or `auto`"))?;
        BurnIn::Seconds(v)
    };
    let params = SimParams {
        control: args.control,
        bounds: Bounds::new(args.floor, args.ceiling)?.with_alpha(args.alpha)?,
        scheme: args.integrator,
        dt: args.dt,
        duration: args.duration,
        burn_in,
        runs: args.runs,
        seed: args.seed,
        road: args.road.road()?,
        parallelism,
    };
    let car = args.car.params().build()?;
    params.validate()?;
    memory.check(ridemap_engine::simulate::memory_bytes(1, &params))?;
    let info =
        ridemap_engine::simulate(args.car.vehicle(), &[(args.car.ks, args.car.cs)], &params)?;
    if let Some(t) = info.transient {
        crate::say!("warning: {}", transient_text(&t, args.duration));
    }
    if let Some(b) = info.scheme_bias {
        crate::say!("warning: {b}");
    }
    let p = &info.points[0];
    let search = PeakSearch::default();
    let estimator = Planner::new(&*params.road).estimator();
    let known = estimator.exact(args.control, car, &*params.road, &search)?;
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
        args.control.name(),
        args.car.ks,
        args.car.cs,
        args.integrator,
        args.dt,
        args.runs,
        args.duration,
        info.burn_in,
        args.seed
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
