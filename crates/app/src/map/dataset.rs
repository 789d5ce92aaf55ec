//! A whole map as one list of named grids with units and meanings: what `map.nc` holds and
//! what the Python package's `ridemap.map` returns as an `xarray.Dataset`, made in one
//! place so that the two cannot drift apart.

use ridemap_engine::cells::CellEstimate;
use ridemap_engine::{MapResult, SimError};

/// The dimensions of a law's grid.
pub const CUBE: &[&str] = &["controller", "k_s", "c_s"];
/// The dimensions of the passive car's exact grid.
pub const PLANE: &[&str] = &["k_s", "c_s"];

/// One grid of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name: an objective's (`rms_h1`), with `_se`, `_hw` or `_exact`, or `feasible`,
    /// `runs`, `duration`.
    pub name: String,
    /// [`CUBE`] or [`PLANE`]; the values run over the last dimension fastest.
    pub dims: &'static [&'static str],
    /// Its units (`"1"` for a count or a flag).
    pub units: String,
    /// What it is.
    pub long_name: String,
    /// How an objective is estimated from the runs (objectives only).
    pub estimate: Option<&'static str>,
    /// The values in `dims` order.
    pub values: Vec<f64>,
}

/// A global attribute's value.
#[derive(Debug, Clone, PartialEq)]
pub enum Attr {
    /// Text.
    Text(String),
    /// A whole number that fits a NetCDF int.
    Int(i32),
    /// A number.
    Float(f64),
}

/// A map: its laws, axes, grids and description.
#[derive(Debug, Clone, PartialEq)]
pub struct MapDataset {
    /// The laws, in the map's order (the `controller` dimension).
    pub controllers: Vec<&'static str>,
    /// The axes `(name, units, long_name, values)`: `k_s` and `c_s`.
    pub axes: [(&'static str, &'static str, &'static str, Vec<f64>); 2],
    /// Every grid.
    pub variables: Vec<Variable>,
    /// The run's description: road, seed, step, integrator, run lengths, source.
    pub attrs: Vec<(&'static str, Attr)>,
}

/// The map of `result` as named grids.
///
/// # Errors
/// [`SimError`] when a precision-targeted law's plan cannot be rebuilt (it was built for
/// the same settings before, so this does not happen for a computed map).
pub fn dataset(result: &MapResult) -> Result<MapDataset, SimError> {
    let grid = result.grid();
    let mut variables = Vec::new();
    let cube = |name: String, units: &str, long_name: String, values: Vec<f64>| Variable {
        name,
        dims: CUBE,
        units: units.into(),
        long_name,
        estimate: None,
        values,
    };
    let over = |f: &dyn Fn(&CellEstimate) -> f64| -> Vec<f64> {
        result.maps.iter().flat_map(|m| m.cells.iter().map(f)).collect()
    };
    let set = result.objectives();
    for o in set {
        let value = cube(o.name.into(), o.unit, o.meaning.into(), over(&|x| x.get(o).value));
        variables.push(Variable { estimate: Some(o.estimate), ..value });
        let what = format!("standard error of {} over runs", o.name);
        variables.push(cube(format!("{}_se", o.name), o.unit, what, over(&|x| x.get(o).se)));
    }
    if !result.spec.constraints.is_empty() {
        let f = |x: &CellEstimate| f64::from(u8::from(result.spec.constraints.feasible(x)));
        let what = "meets the constraints (1) or not (0)".into();
        variables.push(cube("feasible".into(), "1", what, over(&f)));
    }
    if let Some(p) = &result.spec.precision {
        let runs = over(&|x| super::product::cell_runs(x) as f64);
        variables.push(cube("runs".into(), "1", "runs (roads) the cell took".into(), runs));
        let mut lengths = Vec::new();
        for m in &result.maps {
            lengths.extend(super::product::cell_durations(result, m)?);
        }
        variables.push(cube("duration".into(), "s", "length of each run, s".into(), lengths));
        let plans = result
            .maps
            .iter()
            .map(|m| super::product::precision_plan(result, m))
            .collect::<Result<Vec<_>, SimError>>()?;
        for o in set {
            let what = format!(
                "95 % half-width of {} (t quantile over the runs' spread, plus the passive car's computed Welch bias)",
                o.name
            );
            let hw = result
                .maps
                .iter()
                .zip(&plans)
                .flat_map(|(m, plan)| {
                    m.cells
                        .iter()
                        .enumerate()
                        .map(move |(i, x)| plan.half_width(p, i, o, &x.get(o).per_run))
                })
                .collect();
            variables.push(cube(format!("{}_hw", o.name), o.unit, what, hw));
        }
    }
    if !result.exact.is_empty() {
        for o in set {
            variables.push(Variable {
                name: format!("{}_exact", o.name),
                dims: PLANE,
                units: o.unit.into(),
                long_name: format!("passive exact {}", o.meaning),
                estimate: None,
                values: result.exact.iter().map(|e| e[o]).collect(),
            });
        }
    }
    let spec = &result.spec;
    let durations: serde_json::Map<String, serde_json::Value> = result
        .maps
        .iter()
        .map(|m| (m.control.name().to_string(), serde_json::json!(m.duration)))
        .collect();
    let mut attrs = vec![
        ("title", Attr::Text("ridemap response map".into())),
        ("road", Attr::Text(spec.road.name())),
        ("road_description", Attr::Text(spec.road.describe())),
        ("seed", i32::try_from(spec.seed).map_or(Attr::Text(spec.seed.to_string()), Attr::Int)),
        ("dt", Attr::Float(spec.dt)),
        ("integrator", Attr::Text(spec.scheme.name().into())),
    ];
    // A precision map's runs and lengths are per cell, in `runs` and `duration`.
    if spec.precision.is_none() {
        attrs.push(("runs", Attr::Int(i32::try_from(spec.runs).unwrap_or(i32::MAX))));
        let text = serde_json::Value::Object(durations).to_string();
        attrs.push(("durations_s", Attr::Text(text)));
    }
    attrs.push(("source", Attr::Text(concat!("ridemap ", env!("CARGO_PKG_VERSION")).into())));
    Ok(MapDataset {
        controllers: result.maps.iter().map(|m| m.control.name()).collect(),
        axes: [
            ("k_s", "N/m", "suspension spring stiffness", grid.ks.values()),
            ("c_s", "N·s/m", "nominal damping coefficient", grid.cs.values()),
        ],
        variables,
        attrs,
    })
}
