//! `ridemap._ridemap`: the engine behind the Python package (`python/ridemap/__init__.py`
//! shapes its results into numpy arrays and xarray Datasets). Settings arrive as JSON
//! objects of the CLI's TOML keys, so that defaults, validation and error messages are the
//! command line's own (`ridemap_app::map::MapConfig`); bad settings raise `ValueError` with
//! that message (a non-finite number arrives as `{"__float__": "nan"}`, which JSON cannot
//! hold, and is checked as the command line checks it). `map` and `simulate` share the
//! command line's memory guard (`ridemap_app::memory`, the settings' `max_memory`). The GIL is
//! released while the engine computes.

use std::collections::HashMap;

use pyo3::exceptions::{PyRuntimeWarning, PyValueError};
use pyo3::prelude::*;
use ridemap_app::map::{DurationFlags, MapConfig};
use ridemap_app::memory::Memory;
use ridemap_app::simulate::SimulateConfig;
use ridemap_engine::control::Control;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::plan::Planner;
use ridemap_engine::{Parallelism, SimError, Vehicle, evaluate};
use serde_json::{Value, json};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(ridemap_app::say::readable(&e.to_string()))
}

/// The key of a non-finite number, which JSON cannot hold: the package sends `nan`, `inf`
/// and `-inf` as `{"__float__": "nan"}` (`ridemap/__init__.py`).
const NON_FINITE: &str = "__float__";

/// `v` as a number: a JSON number, or a non-finite one in its object.
fn number(v: &Value) -> Option<f64> {
    if let Some(x) = v.as_f64() {
        return Some(x);
    }
    let o = v.as_object().filter(|o| o.len() == 1)?;
    match o.get(NON_FINITE)?.as_str()? {
        "nan" => Some(f64::NAN),
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// `v` as TOML, which holds non-finite numbers (`None` for JSON's null: a key left out).
fn to_toml(v: &Value) -> Option<toml::Value> {
    Some(match v {
        Value::Null => return None,
        Value::Bool(b) => toml::Value::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64()?),
        },
        Value::String(t) => toml::Value::String(t.clone()),
        Value::Array(a) => toml::Value::Array(a.iter().filter_map(to_toml).collect()),
        Value::Object(o) => match number(v) {
            Some(x) if !x.is_finite() => toml::Value::Float(x),
            _ => toml::Value::Table(
                o.iter().filter_map(|(k, v)| Some((k.clone(), to_toml(v)?))).collect(),
            ),
        },
    })
}

/// A JSON object of settings from the package, with its own key taken out: `max_memory`
/// (as the CLI's `--max-memory`: by default, what the system has available), the memory
/// guard of `map` and `simulate`, as the command line's.
fn settings(text: &str) -> PyResult<(serde_json::Map<String, Value>, Memory)> {
    let mut over: serde_json::Map<String, Value> =
        serde_json::from_str(text).map_err(|e| value_error(format!("settings: {e}")))?;
    let flag = match over.remove("max_memory") {
        None | Some(Value::Null) => None,
        Some(Value::String(t)) => Some(t),
        Some(v) => Some(v.to_string()),
    };
    let memory = Memory::from_flag(flag.as_deref()).map_err(value_error)?;
    Ok((over, memory))
}

/// `base` (the CLI's defaults for the command) with `over` (TOML keys) laid over them by
/// the app's own [`MapConfig::over`], as a TOML file's keys are: unknown keys are errors
/// (`ValueError` with serde's message naming the key), and every value is checked as the
/// command line checks it. `duration` is every law's run length, as the command line's
/// `--duration` (the TOML key leaves Groundhook its study's 1200 s).
fn config(mut over: serde_json::Map<String, Value>, mut base: MapConfig) -> PyResult<MapConfig> {
    if let Some(d) = over.remove("duration") {
        let seconds =
            number(&d).ok_or_else(|| value_error(format!("`duration` = {d}: a number")))?;
        DurationFlags { duration: Some(seconds), ..DurationFlags::default() }.apply(&mut base);
    }
    let keys = match to_toml(&Value::Object(over)) {
        Some(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    base.over(keys).map_err(|e| value_error(format!("settings: {e}")))
}

/// Every exact passive objective on `settings`' road (a JSON object with `road`, `ms`,
/// `mu`, `kt`) at each point `(k_s, c_s)`: name → values.
#[pyfunction]
fn analytic(
    py: Python<'_>,
    points: Vec<(f64, f64)>,
    settings: &str,
) -> PyResult<HashMap<String, Vec<f64>>> {
    let cfg = config(self::settings(settings)?.0, MapConfig::default())?;
    py.detach(|| -> Result<_, SimError> {
        let road = cfg.road_at(0)?;
        let vehicle = Vehicle { ms: cfg.ms, mu: cfg.mu, kt: cfg.kt };
        let search = PeakSearch::default();
        let estimator = Planner::new(&*road).estimator();
        let mut out: HashMap<String, Vec<f64>> = HashMap::new();
        for &(k, c) in &points {
            let car = vehicle.at(k, c).build()?;
            for (o, &x) in estimator.passive(car, &*road, &search).values()?.iter() {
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
    let (raw, memory) = self::settings(settings)?;
    // The command line's `simulate` settings, read as its flags are (`ridemap_app::simulate`).
    let keys = match to_toml(&Value::Object(raw)) {
        Some(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    let cfg =
        SimulateConfig::default().over(keys).map_err(|e| value_error(format!("settings: {e}")))?;
    let control = cfg.control;
    let params = cfg.params(Parallelism::Global).map_err(value_error)?;
    let vehicle = cfg.vehicle();
    let (out, scheme_bias) = py
        .detach(|| -> Result<_, SimError> {
            for &(k, c) in &points {
                vehicle.at(k, c).build()?;
            }
            params.validate()?;
            memory.check(ridemap_engine::simulate::memory_bytes(points.len(), &params))?;
            let info = ridemap_engine::simulate(vehicle, &points, &params)?;
            let search = PeakSearch::default();
            let estimator = Planner::new(&*params.road).estimator();
            let mut out: HashMap<String, Vec<f64>> = HashMap::new();
            for p in &info.points {
                let car = vehicle.at(p.ks, p.cs).build()?;
                let known = estimator.exact(control, car, &*params.road, &search)?;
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
            Ok((out, info.scheme_bias))
        })
        .map_err(value_error)?;
    // As the command line's warning on stderr.
    if let Some(b) = scheme_bias {
        let text = std::ffi::CString::new(b.to_string()).expect("no NUL in a message");
        PyErr::warn(py, &py.get_type::<PyRuntimeWarning>(), &text, 1)?;
    }
    Ok(out)
}

/// A response map with `settings` (a JSON object of the CLI's TOML keys): a JSON text of
/// its description (`controllers`, `axes` and `variables` with their dims, units and
/// meanings, `attrs`) and the grids, name → values in their dims' order: the same list as
/// the CLI's `map.nc` (`ridemap_app::map::dataset`).
#[pyfunction]
fn map(py: Python<'_>, settings: &str) -> PyResult<(String, HashMap<String, Vec<f64>>)> {
    use ridemap_app::map::dataset::{Attr, dataset};
    let (settings, memory) = self::settings(settings)?;
    let cfg = config(settings, MapConfig::default())?;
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
        // The command line's guard: a map that would not fit is refused before it starts.
        memory.check(spec.memory_bytes()?)?;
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
    use ridemap_app::optimum::{START_POINTS, describe, search};
    let law: Control = control.parse().map_err(value_error)?;
    let settings = self::settings(settings)?.0;
    let cfg = config(settings, MapConfig { points: START_POINTS, ..MapConfig::default() })?;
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
