//! `ridemap._ridemap`: the engine behind the Python package (`python/ridemap/__init__.py`
//! shapes its results into numpy arrays and xarray Datasets). Settings arrive as JSON
//! objects of the CLI's TOML keys, so that defaults, validation and error messages are the
//! command line's own (`ridemap::map::MapConfig`); bad settings raise `ValueError` with
//! that message. The GIL is released while the engine computes.

use std::collections::HashMap;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use ridemap::map::MapConfig;
use ridemap_engine::control::{Bounds, Control};
use ridemap_engine::exact::PassiveSolution;
use ridemap_engine::integrators::Scheme;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::{BurnIn, Parallelism, SimError, SimParams, Vehicle, evaluate};
use serde_json::{Value, json};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The CLI's defaults with `settings` (a JSON object of TOML keys) laid over them; unknown
/// keys are errors, as in a TOML file (`ValueError` with serde's message naming the key).
fn config(settings: &str) -> PyResult<MapConfig> {
    let mut over: Value =
        serde_json::from_str(settings).map_err(|e| value_error(format!("settings: {e}")))?;
    // `duration` is every law's run length, as the command line's `--duration` (the TOML
    // key leaves Groundhook its study's 1200 s).
    let mut defaults = MapConfig::default();
    if let Some(d) = over.as_object_mut().and_then(|o| o.remove("duration")) {
        let seconds =
            d.as_f64().ok_or_else(|| value_error(format!("`duration` = {d}: a number")))?;
        defaults.set_every_duration(seconds);
    }
    let mut base = serde_json::to_value(defaults).map_err(|e| value_error(format!("{e}")))?;
    if let (Value::Object(b), Value::Object(o)) = (&mut base, over) {
        for (k, v) in o {
            if let (Some(Value::Object(r)), Value::Object(v)) = (b.get_mut(&k), &v)
                && k == "road"
            {
                r.extend(v.clone());
                continue;
            }
            b.insert(k, v);
        }
    }
    serde_json::from_value(base).map_err(|e| value_error(format!("settings: {e}")))
}

/// Every exact passive objective on `settings`' road (a JSON object with `road`, `ms`,
/// `mu`, `kt`) at each point `(k_s, c_s)`: name → values.
#[pyfunction]
fn analytic(
    py: Python<'_>,
    points: Vec<(f64, f64)>,
    settings: &str,
) -> PyResult<HashMap<String, Vec<f64>>> {
    let cfg = config(settings)?;
    py.detach(|| -> Result<_, SimError> {
        let road = cfg.road_at(0)?;
        let vehicle = Vehicle { ms: cfg.ms, mu: cfg.mu, kt: cfg.kt };
        let search = PeakSearch::default();
        let mut out: HashMap<String, Vec<f64>> = HashMap::new();
        for &(k, c) in &points {
            let car = vehicle.at(k, c).build()?;
            for (o, &x) in PassiveSolution::new(car, &*road, &search).values()?.iter() {
                out.entry(o.name.to_string()).or_default().push(x);
            }
        }
        Ok(out)
    })
    .map_err(value_error)
}

/// Simulated time-domain objectives at each point `(k_s, c_s)` with the CLI's `simulate`
/// settings (`control`, `runs`, `duration`, `dt`, `integrator`, `seed`, `burn_in`, `floor`,
/// `ceiling`, `alpha`, and the car and road as for `analytic`): name → values, with
/// `<name>_se`, and `<name>_exact` for the passive damper.
#[pyfunction]
fn simulate(
    py: Python<'_>,
    points: Vec<(f64, f64)>,
    settings: &str,
) -> PyResult<HashMap<String, Vec<f64>>> {
    let mut raw: serde_json::Map<String, Value> =
        serde_json::from_str(settings).map_err(|e| value_error(format!("settings: {e}")))?;
    // The command line's `simulate` defaults: the study's settings, as for a map.
    let study = MapConfig::default();
    let mut take = |k: &str, default: Value| raw.remove(k).unwrap_or(default);
    let control = take("control", json!(Control::Passive.name()));
    let runs = take("runs", json!(study.runs));
    let duration = take("duration", json!(study.duration));
    let dt = take("dt", json!(study.dt));
    let integrator = take("integrator", json!(study.integrator));
    let seed = take("seed", json!(study.seed));
    let burn_in = take("burn_in", json!("auto"));
    let floor = take("floor", json!(study.floor));
    let ceiling = take("ceiling", json!(study.ceiling));
    let alpha = take("alpha", json!(study.alpha));
    let cfg = config(&Value::Object(raw).to_string())?;
    let num = |field: &str, v: &Value| {
        v.as_f64().ok_or_else(|| value_error(format!("`{field}` = {v}: a number")))
    };
    let text = |field: &str, v: &Value| -> PyResult<String> {
        v.as_str().map(String::from).ok_or_else(|| value_error(format!("`{field}` = {v}: text")))
    };
    let control: Control = text("control", &control)?.parse().map_err(value_error)?;
    let scheme: Scheme = text("integrator", &integrator)?.parse().map_err(value_error)?;
    let burn_in = match burn_in.as_str() {
        Some("auto") => BurnIn::Auto,
        _ => BurnIn::Seconds(num("burn_in", &burn_in)?),
    };
    let whole = |field: &str, v: &Value| {
        v.as_u64().ok_or_else(|| value_error(format!("`{field}` = {v}: a whole number")))
    };
    let alpha = num("alpha", &alpha)?;
    let bounds = Bounds::new(num("floor", &floor)?, num("ceiling", &ceiling)?)
        .and_then(|b| b.with_alpha(alpha))
        .map_err(value_error)?;
    let params = SimParams {
        control,
        bounds,
        scheme,
        dt: num("dt", &dt)?,
        duration: num("duration", &duration)?,
        burn_in,
        runs: whole("runs", &runs)? as usize,
        seed: whole("seed", &seed)?,
        road: cfg.road_at(0).map_err(value_error)?,
        parallelism: Parallelism::Global,
    };
    let vehicle = Vehicle { ms: cfg.ms, mu: cfg.mu, kt: cfg.kt };
    py.detach(|| -> Result<_, SimError> {
        params.validate()?;
        for &(k, c) in &points {
            vehicle.at(k, c).build()?;
        }
        let info = ridemap_engine::simulate(vehicle, &points, &params)?;
        let search = PeakSearch::default();
        let mut out: HashMap<String, Vec<f64>> = HashMap::new();
        for p in &info.points {
            let car = vehicle.at(p.ks, p.cs).build()?;
            let known = ridemap::exact::Exact::new(control, car, &*params.road, &search)?;
            for (o, e) in p.estimates.iter() {
                let Some(e) = e else { continue };
                out.entry(o.name.to_string()).or_default().push(e.value);
                out.entry(format!("{}_se", o.name)).or_default().push(e.se);
                // As the CLI's: the passive car's, and the LQR car's on a physical road;
                // NaN where a covered value is left out, so that the points stay aligned.
                if known.covers(o) {
                    let x = known.value(o).unwrap_or(f64::NAN);
                    out.entry(format!("{}_exact", o.name)).or_default().push(x);
                }
            }
        }
        Ok(out)
    })
    .map_err(value_error)
}

/// A response map with `settings` (a JSON object of the CLI's TOML keys): a JSON text of
/// its description (`controllers`, `axes` and `variables` with their dims, units and
/// meanings, `attrs`) and the grids, name → values in their dims' order: the same list as
/// the CLI's `map.nc` (`ridemap::map::dataset`).
#[pyfunction]
fn map(py: Python<'_>, settings: &str) -> PyResult<(String, HashMap<String, Vec<f64>>)> {
    use ridemap::map::dataset::{Attr, dataset};
    let cfg = config(settings)?;
    py.detach(|| -> Result<_, SimError> {
        cfg.validate()?;
        if cfg.is_sweep() {
            return Err(ridemap_engine::invalid(
                "road.speed",
                "a list",
                "one speed: a sweep is the command line's `map`; from Python, call map once \
                 per speed",
            ));
        }
        let spec = cfg.to_spec(Parallelism::Global)?;
        let map = dataset(&evaluate(&spec, |_| {}, &|_| {})?)?;
        let mut grids: HashMap<String, Vec<f64>> = HashMap::new();
        let axes: Vec<Value> = map
            .axes
            .into_iter()
            .map(|(name, units, long_name, values)| {
                grids.insert(name.into(), values);
                json!({"name": name, "units": units, "long_name": long_name})
            })
            .collect();
        let variables: Vec<Value> = map
            .variables
            .into_iter()
            .map(|v| {
                let meta = json!({
                    "name": v.name, "dims": v.dims, "units": v.units,
                    "long_name": v.long_name, "estimate": v.estimate,
                });
                grids.insert(v.name, v.values);
                meta
            })
            .collect();
        let attrs: serde_json::Map<String, Value> = map
            .attrs
            .into_iter()
            .map(|(k, a)| {
                let v = match a {
                    Attr::Text(t) => json!(t),
                    Attr::Int(i) => json!(i),
                    Attr::Float(x) => json!(x),
                };
                (k.to_string(), v)
            })
            .collect();
        let meta = json!({
            "controllers": map.controllers, "axes": axes, "variables": variables, "attrs": attrs,
        });
        Ok((meta.to_string(), grids))
    })
    .map_err(value_error)
}

/// The continuous optimum of `objective` for `control` (the CLI's `optimize`): settings as
/// for `map` (the start map's grid, 9 × 9 unless `points` is given, is the search's box),
/// `exact` for the passive car's exact values, `final_runs` roads at the optimum (default
/// 4 × `runs`). A JSON text of the CLI's `optimize --json` fields that describe the result.
#[pyfunction]
#[pyo3(signature = (control, objective, exact, final_runs, settings))]
fn optimize(
    py: Python<'_>,
    control: &str,
    objective: &str,
    exact: bool,
    final_runs: Option<i64>,
    settings: &str,
) -> PyResult<String> {
    use ridemap::optimum::{START_POINTS, describe, search};
    let law: Control = control.parse().map_err(value_error)?;
    let has_points =
        serde_json::from_str::<Value>(settings).ok().is_some_and(|v| v.get("points").is_some());
    let mut cfg = config(settings)?;
    if !has_points {
        cfg.points = START_POINTS;
    }
    py.detach(|| -> Result<_, SimError> {
        let (spec, rs) = search(&cfg, law, objective, exact, final_runs, Parallelism::Global)?;
        Ok(describe(&ridemap_engine::refine::refine(&rs)?, &spec).to_string())
    })
    .map_err(value_error)
}

#[pymodule]
fn _ridemap(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(analytic, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(map, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
