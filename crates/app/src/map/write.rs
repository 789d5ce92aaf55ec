//! Writing a map's files. Everything is written into a fresh sibling directory that is
//! renamed into place at the end, so a failure leaves no partial output. Every list of
//! objectives here is the engine's registry.

use std::fmt::Write as _;
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use ridemap_engine::control::Control;
use ridemap_engine::exact::{active_cost, active_lqr};
use ridemap_engine::objectives::{
    ACC_RMS, ACC_W_RMS, LIFT_OFF, MS_ACC, Objective, RMS_H1, SAG, TRAVEL_RMS, TYRE_LOAD_RMS,
};
use ridemap_engine::optima::{OptimumRow, TRAVEL_SIGMAS, exact_optima, minimised, optima};
use ridemap_engine::optimize::Termination;
use ridemap_engine::pareto::{
    Front, exact_front, exact_front_from, map_fronts, pair, simulated_front,
};
use ridemap_engine::refine::{RefinedRow, refine_map};
use ridemap_engine::{ControllerMap, MapResult, SimError};
use serde_json::json;

use crate::format::sig;
#[cfg(feature = "figures")]
use crate::map::figures::{self, Figure};
use crate::map::{MapConfig, Provenance};
use crate::run::{Message, Observer};
use crate::target::Target;

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(format!("could not write {}: {e}", path.display()))
}

/// Writes every output file of `result` (made from `config`) into `target`'s staging
/// directory, puts them in place of the target at once, and returns their paths.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written (the target then holds its old output,
/// or nothing if it had none).
pub fn write(
    result: &MapResult,
    config: &MapConfig,
    provenance: &Provenance,
    target: Target,
    observer: &dyn Observer,
) -> Result<Vec<PathBuf>, SimError> {
    let written = write_all(result, config, provenance, &target.product(), observer)?;
    let out = target.path().to_path_buf();
    target.commit()?;
    Ok(written.iter().map(|f| out.join(f)).collect())
}

/// Writes every output file of `result` into `dir` (a speed sweep's per-speed directory),
/// returning their paths relative to it.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written.
pub fn write_all(
    result: &MapResult,
    config: &MapConfig,
    provenance: &Provenance,
    dir: &Path,
    observer: &dyn Observer,
) -> Result<Vec<String>, SimError> {
    let mut files = vec![write_csv(result, dir)?];
    files.extend(write_npy(result, dir)?);
    files.push(write_netcdf(result, dir)?);
    files.extend(write_optimum(result, config.refine, config.dpi, dir, observer)?);
    #[cfg(feature = "figures")]
    files.extend(write_figures(result, config.dpi, dir)?);
    files.push(write_manifest(result, config, provenance, dir)?);
    files.push(crate::map::report::write_report(result, dir, &files)?);
    Ok(files)
}

fn write_csv(result: &MapResult, dir: &Path) -> Result<String, SimError> {
    let path = dir.join("map.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    let set = result.objectives();
    let spectral = !result.spec.road.physical();
    let constrained = !result.spec.constraints.is_empty();
    let mut header = vec!["controller".to_string(), "k_s".into(), "c_s".into()];
    for o in set {
        header.push(o.name.into());
        header.push(format!("{}_se", o.name));
    }
    for o in set {
        header.push(format!("{}_exact", o.name));
    }
    if spectral {
        header.push("coherence".into());
    }
    if constrained {
        header.push("feasible".into());
    }
    let precise = result.spec.precision.is_some();
    if precise {
        header.extend(["runs".into(), "duration".into()]);
        header.extend(set.iter().map(|o| format!("{}_hw", o.name)));
    }
    w.write_record(&header).map_err(|e| io_err(&path, e))?;
    for m in &result.maps {
        let durations = cell_durations(result, m)?;
        let plan = if precise { Some(precision_plan(result, m)?) } else { None };
        for (i, ((cell, ex), duration)) in
            m.cells.iter().zip(&result.exact).zip(durations).enumerate()
        {
            let mut row = vec![
                m.control.name().to_string(),
                format!("{:e}", cell.ks),
                format!("{:e}", cell.cs),
            ];
            for (_, e) in cell.objectives.iter() {
                row.push(format!("{:e}", e.value));
                row.push(format!("{:e}", e.se));
            }
            for (_, &e) in ex.iter() {
                row.push(if m.control == Control::Passive {
                    format!("{e:e}")
                } else {
                    String::new()
                });
            }
            if spectral {
                row.push(cell.coherence.map_or(String::new(), |c| format!("{c:e}")));
            }
            if constrained {
                row.push(result.spec.constraints.feasible(cell).to_string());
            }
            if precise {
                row.push(cell_runs(cell).to_string());
                row.push(format!("{duration:e}"));
                let p = result.spec.precision.as_ref().expect("a precision map");
                let plan = plan.as_ref().expect("a precision map's plan");
                for (o, e) in cell.objectives.iter() {
                    row.push(format!("{:e}", plan.half_width(p, i, o, &e.per_run)));
                }
            }
            w.write_record(&row).map_err(|e| io_err(&path, e))?;
        }
    }
    w.flush().map_err(|e| io_err(&path, e))?;
    Ok("map.csv".into())
}

/// A precision-targeted law's line in summary.md: its target, runs, run lengths and
/// simulated time against the fixed settings', and the cells the most runs left outside
/// the target.
fn precision_line(
    md: &mut String,
    result: &MapResult,
    m: &ControllerMap,
    p: &ridemap_engine::Precision,
) {
    let Ok(plan) = precision_plan(result, m) else { return };
    let runs: Vec<usize> = m.cells.iter().map(cell_runs).collect();
    let simulated: f64 = runs
        .iter()
        .enumerate()
        .map(|(i, &n)| n as f64 * (plan.burn_in_of(i) + plan.duration(i)))
        .sum();
    let fixed = m.cells.len() as f64 * result.spec.runs as f64 * (m.burn_in + m.duration);
    let over = m
        .cells
        .iter()
        .filter(|c| {
            p.worst_ratio(c.objectives.iter().map(|(o, e)| (o, e.value, &e.per_run[..]))) > 1.0
        })
        .count();
    let targeted: Vec<&str> =
        result.objectives().iter().filter(|o| p.objectives.covers(o)).map(|o| o.name).collect();
    let lengths = (0..m.cells.len()).map(|i| plan.duration(i));
    let (lo, hi) = lengths.fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(d), b.max(d)));
    let _ = writeln!(
        md,
        "  - **to ±{} % (95 %)** on {}: {}–{} runs per cell (mean {:.2}; first check after {}, \
         at most {}) of {}–{} s (by the cell's narrowest mode), {} s simulated with burn-in, \
         against {} s for {} runs of {} s everywhere; {}",
        sig(100.0 * p.target, 3),
        targeted.join(" and "),
        runs.iter().min().unwrap_or(&0),
        runs.iter().max().unwrap_or(&0),
        runs.iter().sum::<usize>() as f64 / runs.len().max(1) as f64,
        p.min_runs,
        p.max_runs,
        sig(lo, 4),
        sig(hi, 4),
        sig(simulated, 3),
        sig(fixed, 3),
        result.spec.runs,
        m.duration,
        if over == 0 {
            "every cell within the target".to_string()
        } else {
            format!(
                "**{over} of {} cells outside the target after {} runs**",
                m.cells.len(),
                p.max_runs
            )
        }
    );
}

/// A precision-targeted law's plan over the map's cells (the engine's, made once).
pub(super) fn precision_plan(
    result: &MapResult,
    m: &ControllerMap,
) -> Result<ridemap_engine::precision::Plan, SimError> {
    debug_assert!(result.spec.precision.is_some(), "a precision-targeted map");
    m.plan.clone().ok_or_else(|| {
        ridemap_engine::invalid("precision", m.control, "must be set for a precision map's plan")
    })
}

/// Each cell's run length, s: its precision class's, or the law's.
pub(super) fn cell_durations(result: &MapResult, m: &ControllerMap) -> Result<Vec<f64>, SimError> {
    if result.spec.precision.is_none() {
        return Ok(vec![m.duration; m.cells.len()]);
    }
    let plan = precision_plan(result, m)?;
    Ok((0..m.cells.len()).map(|i| plan.duration(i)).collect())
}

/// The runs a cell took (every objective has one value per run).
pub(super) fn cell_runs(cell: &ridemap_engine::cells::CellEstimate) -> usize {
    cell.objectives.iter().next().map_or(0, |(_, e)| e.per_run.len())
}

fn npy(path: &Path, shape: &[u64], values: impl IntoIterator<Item = f64>) -> Result<(), SimError> {
    let file = fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(BufWriter::new(file))
        .begin_nd()
        .map_err(|e| io_err(path, e))?;
    w.extend(values).map_err(|e| io_err(path, e))?;
    w.finish().map_err(|e| io_err(path, e))
}

/// One `(n_ks, n_cs)` float64 grid per law, objective and its standard error, the exact
/// passive grids, and the axes: `npy/<controller>_<objective>[_se].npy`,
/// `npy/passive_<objective>_exact.npy`, `npy/k_s.npy`, `npy/c_s.npy`; with constraints,
/// each law's feasible cells as 1.0 (else 0.0), `npy/<controller>_feasible.npy`.
fn write_npy(result: &MapResult, dir: &Path) -> Result<Vec<String>, SimError> {
    let sub = dir.join("npy");
    fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let grid = result.grid();
    let shape = [grid.ks.len() as u64, grid.cs.len() as u64];
    let mut files = Vec::new();
    let mut put = |name: String, shape: &[u64], values: Vec<f64>| -> Result<(), SimError> {
        npy(&sub.join(&name), shape, values)?;
        files.push(format!("npy/{name}"));
        Ok(())
    };
    put("k_s.npy".into(), &shape[..1], grid.ks.values())?;
    put("c_s.npy".into(), &shape[1..], grid.cs.values())?;
    let set = result.objectives();
    for m in &result.maps {
        let c = m.control.name();
        if !result.spec.constraints.is_empty() {
            let f =
                m.cells.iter().map(|x| f64::from(u8::from(result.spec.constraints.feasible(x))));
            put(format!("{c}_feasible.npy"), &shape, f.collect())?;
        }
        for o in set {
            let name = o.name;
            put(
                format!("{c}_{name}.npy"),
                &shape,
                m.cells.iter().map(|x| x.get(o).value).collect(),
            )?;
            put(
                format!("{c}_{name}_se.npy"),
                &shape,
                m.cells.iter().map(|x| x.get(o).se).collect(),
            )?;
        }
    }
    for o in set {
        put(
            format!("passive_{}_exact.npy", o.name),
            &shape,
            result.exact.iter().map(|e| e[o]).collect(),
        )?;
    }
    Ok(files)
}

/// The whole map in one NetCDF-3 classic file, `map.nc`, that `xarray.open_dataset` loads
/// as a Dataset with dims `controller`, `k_s`, `c_s`: every objective `<name>` and its
/// standard error `<name>_se` over `(controller, k_s, c_s)`, the passive car's exact values
/// `<name>_exact` over `(k_s, c_s)`, each with `units`, `long_name` and, for the estimates,
/// how they are estimated; the axes with their units; and the controllers' names as a
/// character coordinate (`_Encoding = "utf-8"`, which xarray decodes to strings). With
/// constraints, `feasible` (1 or 0) over `(controller, k_s, c_s)`; with a precision target,
/// `runs` and `duration` (s).
fn write_netcdf(result: &MapResult, dir: &Path) -> Result<String, SimError> {
    use crate::map::dataset::{Attr, dataset};
    use netcdf3::{DataSet, FileWriter, Version};
    const NAME: &str = "map.nc";
    let path = dir.join(NAME);
    let err = |e: &dyn std::fmt::Debug| io_err(&path, format!("{e:?}"));
    let map = dataset(result)?;
    let width = map.controllers.iter().map(|n| n.len()).max().unwrap_or(1);
    let mut ds = DataSet::new();
    (|| -> Result<(), netcdf3::error::InvalidDataSet> {
        ds.add_fixed_dim("controller", map.controllers.len())?;
        for (axis, _, _, values) in &map.axes {
            ds.add_fixed_dim(*axis, values.len())?;
        }
        ds.add_fixed_dim("name_length", width)?;
        ds.add_var_u8("controller", &["controller", "name_length"])?;
        ds.add_var_attr_string("controller", "_Encoding", "utf-8")?;
        ds.add_var_attr_string("controller", "long_name", "damper law")?;
        for (axis, unit, what, _) in &map.axes {
            ds.add_var_f64(axis, &[*axis])?;
            ds.add_var_attr_string(axis, "units", *unit)?;
            ds.add_var_attr_string(axis, "long_name", *what)?;
        }
        for v in &map.variables {
            ds.add_var_f64(&v.name, v.dims)?;
            ds.add_var_attr_string(&v.name, "units", &v.units)?;
            ds.add_var_attr_string(&v.name, "long_name", &v.long_name)?;
            if let Some(e) = v.estimate {
                ds.add_var_attr_string(&v.name, "estimate", e)?;
            }
        }
        for (name, value) in &map.attrs {
            match value {
                Attr::Text(t) => ds.add_global_attr_string(name, t)?,
                Attr::Int(i) => ds.add_global_attr_i32(name, vec![*i])?,
                Attr::Float(x) => ds.add_global_attr_f64(name, vec![*x])?,
            }
        }
        Ok(())
    })()
    .map_err(|e| err(&e))?;
    let chars: Vec<u8> = map
        .controllers
        .iter()
        .flat_map(|n| n.bytes().chain(std::iter::repeat(0)).take(width))
        .collect();
    let mut w = FileWriter::create_new(&path).map_err(|e| err(&e))?;
    w.set_def(&ds, Version::Classic, 0).map_err(|e| err(&e))?;
    w.write_var_u8("controller", &chars).map_err(|e| err(&e))?;
    for (axis, _, _, values) in &map.axes {
        w.write_var_f64(axis, values).map_err(|e| err(&e))?;
    }
    for v in &map.variables {
        w.write_var_f64(&v.name, &v.values).map_err(|e| err(&e))?;
    }
    w.close().map_err(|e| err(&e))?;
    Ok(NAME.into())
}

fn write_optimum(
    result: &MapResult,
    refine: bool,
    dpi: u32,
    dir: &Path,
    observer: &dyn Observer,
) -> Result<Vec<String>, SimError> {
    let rows = optima(result);
    if refine {
        observer
            .message(Message::Note("refining every law's optima by simulation (--refine)".into()));
    }
    let refined = result.spec.parallelism.install(|| refine_map(result, refine))??;
    let path = dir.join("optimum.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    w.write_record([
        "controller",
        "objective",
        "k_s",
        "c_s",
        "value",
        "value_se",
        "passive_value",
        "passive_value_se",
        "percent_of_passive",
        "percent_of_passive_se",
        "constrained",
    ])
    .map_err(|e| io_err(&path, e))?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
    for r in &rows {
        w.write_record([
            r.control.name().to_string(),
            r.objective.name.to_string(),
            format!("{:e}", r.k_s),
            format!("{:e}", r.c_s),
            format!("{:e}", r.value.value),
            format!("{:e}", r.value.se),
            opt(r.passive.map(|p| p.value)),
            opt(r.passive.map(|p| p.se)),
            opt(r.percent.map(|p| p.value)),
            opt(r.percent.map(|p| p.se)),
            r.constrained.to_string(),
        ])
        .map_err(|e| io_err(&path, e))?;
    }
    w.flush().map_err(|e| io_err(&path, e))?;
    write_refined(&refined, dir)?;
    let mut fronts = map_fronts(result);
    fronts.pop();
    if refine {
        observer.message(Message::Note(
            "refining every law's Pareto front by simulation (--refine)".into(),
        ));
        let spec = &result.spec;
        for (front, law) in fronts.iter_mut().zip(&spec.laws) {
            *front = spec.parallelism.install(|| simulated_front(result, *law, 4))??;
        }
    }
    // The passive car's exact front, between the exact optima refined above (under the
    // map's constraints, as the front's).
    let (c, r) = pair(&result.spec);
    let constrained = !result.spec.constraints.is_empty();
    let end = |o: &Objective| {
        refined
            .iter()
            .find(|row| {
                row.constrained == constrained
                    && row.refined.exact
                    && row.refined.objective.name == o.name
            })
            .map(|row| row.refined.optimum)
    };
    let exact = match (end(c), end(r)) {
        (Some(a), Some(b)) => {
            result.spec.parallelism.install(|| exact_front_from(result, EXACT_LEVELS, [a, b]))
        }
        _ => result.spec.parallelism.install(|| exact_front(result, EXACT_LEVELS)),
    };
    fronts.push(exact??);
    write_fronts(result, &fronts, dpi, dir)?;
    let path = dir.join("summary.md");
    let mut md = summary(result, &rows);
    refined_table(&mut md, result, &refined);
    fs::write(&path, md).map_err(|e| io_err(&path, e))?;
    let mut files: Vec<String> =
        vec!["optimum.csv".into(), "refined.csv".into(), "pareto.csv".into()];
    if cfg!(feature = "figures") {
        files.extend(["figures/pareto.png".into(), "figures/pareto.svg".into()]);
    }
    files.push("summary.md".into());
    Ok(files)
}

/// ε-levels of the passive car's exact front (between its two refined optima).
const EXACT_LEVELS: usize = 32;

/// pareto.csv and figures/pareto.{png,svg} (with the `figures` feature): every law's front
/// of comfort against road holding from its cells, and the passive car's exact front
/// refined between them.
#[cfg_attr(not(feature = "figures"), allow(unused_variables))]
fn write_fronts(
    result: &MapResult,
    fronts: &[Front],
    dpi: u32,
    dir: &Path,
) -> Result<(), SimError> {
    let (c, r) = pair(&result.spec);
    let physical = result.spec.road.physical();
    let path = dir.join("pareto.csv");
    let mut text =
        format!("controller,exact,refined,k_s,c_s,{0},{0}_se,{1},{1}_se", c.name, r.name);
    if physical {
        text += ",travel_rms";
    }
    text.push('\n');
    for f in fronts {
        for p in &f.points {
            let _ = write!(
                text,
                "{},{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
                f.law,
                f.exact,
                f.refined,
                p.ks,
                p.cs,
                p.comfort.value,
                p.comfort.se,
                p.road.value,
                p.road.se
            );
            if let Some(t) = p.travel {
                let _ = write!(text, ",{t:e}");
            }
            text.push('\n');
        }
    }
    fs::write(&path, text).map_err(|e| io_err(&path, e))?;
    #[cfg(feature = "figures")]
    pareto_figure(result, fronts, dpi, dir)?;
    Ok(())
}

/// figures/pareto.{png,svg}: the fronts of pareto.csv.
#[cfg(feature = "figures")]
fn pareto_figure(
    result: &MapResult,
    fronts: &[Front],
    dpi: u32,
    dir: &Path,
) -> Result<(), SimError> {
    let (c, r) = pair(&result.spec);
    let sub = dir.join("figures");
    fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let lines = fronts
        .iter()
        .map(|f| {
            let name = if f.exact { format!("{}, exact", f.law) } else { f.law.to_string() };
            // At most 200 markers a line.
            let every = f.points.len().div_ceil(200).max(1);
            let pts: Vec<(f64, f64)> = f
                .points
                .iter()
                .enumerate()
                .filter(|(i, _)| i % every == 0 || *i + 1 == f.points.len())
                .map(|(_, p)| (p.comfort.value, p.road.value))
                .collect();
            (name, pts)
        })
        .collect();
    let panel = figures::Panel { label: format!("{} ({})", r.name, r.unit), log: true, lines };
    let constrained = if result.spec.constraints.is_empty() {
        String::new()
    } else {
        format!(", {}", result.spec.constraints.describe())
    };
    figures::lines(
        &format!(
            "Pareto fronts: {} against {}{constrained} (lower left is better)",
            r.name, c.name
        ),
        &format!("{} ({})", c.name, c.unit),
        &[panel],
        &sub,
        "pareto",
        dpi,
    )
    .map_err(|e| io_err(&sub, e))
}

/// refined.csv: each refined optimum beside the map's best cell it started from.
fn write_refined(rows: &[RefinedRow], dir: &Path) -> Result<(), SimError> {
    let path = dir.join("refined.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    w.write_record([
        "controller",
        "objective",
        "constrained",
        "exact",
        "k_s",
        "c_s",
        "value",
        "value_se",
        "cell_k_s",
        "cell_c_s",
        "cell_value",
        "cell_value_se",
        "points",
        "converged",
        "on_boundary",
        "final_runs",
        "simulated_s",
    ])
    .map_err(|e| io_err(&path, e))?;
    for row in rows {
        let r = &row.refined;
        w.write_record([
            r.law.name().to_string(),
            r.objective.name.to_string(),
            row.constrained.to_string(),
            r.exact.to_string(),
            format!("{:e}", r.optimum.ks),
            format!("{:e}", r.optimum.cs),
            format!("{:e}", r.optimum.value),
            format!("{:e}", r.optimum.se),
            format!("{:e}", r.start.ks),
            format!("{:e}", r.start.cs),
            format!("{:e}", r.start.value),
            format!("{:e}", r.start.se),
            r.evaluations.to_string(),
            (r.termination == Termination::Converged).to_string(),
            r.on_boundary.to_string(),
            r.final_runs.to_string(),
            format!("{:e}", r.simulated_s.iter().sum::<f64>()),
        ])
        .map_err(|e| io_err(&path, e))?;
    }
    w.flush().map_err(|e| io_err(&path, e))
}

/// The summary's table of refined optima beside the best cells.
fn refined_table(md: &mut String, result: &MapResult, rows: &[RefinedRow]) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Refined optima: Nelder–Mead over (ln k_s, ln c_s) inside the grid's box from the \
         best cell\n\nExact rows minimise the passive car's exact value; simulated rows minimise \
         the estimate over the map's {} roads (the same roads at every point, no variance \
         reduction) and report the value over {} roads (the map's and more) at the optimum \
         found: the best cell's value is the least of many noisy cells and so biased low, the \
         refined one much less so. An optimum on the grid's edge is marked \"edge\".\n",
        result.spec.runs,
        4 * result.spec.runs
    );
    let _ = writeln!(
        md,
        "| controller | objective | best cell (k_s, c_s): value | refined (k_s, c_s): value | points |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for row in rows {
        let r = &row.refined;
        let se = |v: f64| if r.exact { String::new() } else { format!(" ± {}", sig(v, 2)) };
        let law = if r.exact { format!("{}, exact", r.law) } else { r.law.to_string() };
        let what = if row.constrained {
            format!("{} (constrained)", r.objective.name)
        } else {
            r.objective.name.to_string()
        };
        let _ = writeln!(
            md,
            "| {law} | {what} | ({}, {}): {}{} | ({}, {}): {}{}{} | {} |",
            sig(r.start.ks, 4),
            sig(r.start.cs, 4),
            sig(r.start.value, 6),
            se(r.start.se),
            sig(r.optimum.ks, 6),
            sig(r.optimum.cs, 6),
            sig(r.optimum.value, 6),
            se(r.optimum.se),
            if r.on_boundary { ", edge" } else { "" },
            r.evaluations
        );
    }
}

/// ISO 2631-1:1997 Annex C's likely reactions of passengers to a weighted RMS acceleration
/// (m/s²), as the standard's overlapping ranges: every label whose range holds `a`.
pub fn comfort(a: f64) -> String {
    const RANGES: [(f64, f64, &str); 6] = [
        (0.0, 0.315, "not uncomfortable"),
        (0.315, 0.63, "a little uncomfortable"),
        (0.5, 1.0, "fairly uncomfortable"),
        (0.8, 1.6, "uncomfortable"),
        (1.25, 2.5, "very uncomfortable"),
        (2.0, f64::INFINITY, "extremely uncomfortable"),
    ];
    let labels: Vec<&str> =
        RANGES.iter().filter(|(lo, hi, _)| a >= *lo && a < *hi).map(|r| r.2).collect();
    labels.join(" / ")
}

/// The summary's text: settings, one line per law, and the optima tables (constrained ones
/// too, with the comfort and design figures at each law's constrained comfort optimum).
fn summary(result: &MapResult, rows: &[OptimumRow]) -> String {
    let spec = &result.spec;
    let set = result.objectives();
    let (ks, cs) = (&spec.grid.ks, &spec.grid.cs);
    let objectives: Vec<&str> = minimised(set).map(|o| o.name).collect();
    let physical = spec.road.physical();
    let mut md = String::new();
    let _ = writeln!(md, "# ridemap response maps — summary\n");
    let _ = writeln!(
        md,
        "{} × {} log grid, k_s ∈ [{:e}, {:e}] N/m, c_s ∈ [{:e}, {:e}] N·s/m; {} at dt = {} s; \
         {} runs per cell; bounds {} / {}; seed {}; road: {}. Values ± one standard error over \
         runs. Objectives: {}.\n",
        ks.len(),
        cs.len(),
        ks.at(0),
        ks.at(ks.len() - 1),
        cs.at(0),
        cs.at(cs.len() - 1),
        spec.scheme.name(),
        spec.dt,
        spec.runs,
        spec.bounds.floor(),
        spec.bounds.ceiling(),
        spec.seed,
        spec.road.describe(),
        set.iter()
            .map(|o| format!("`{}` ({}) {}", o.name, o.unit, o.meaning))
            .collect::<Vec<_>>()
            .join("; ")
    );
    let corrected: Vec<&str> = set.iter().filter(|o| o.control_variate()).map(|o| o.name).collect();
    for m in &result.maps {
        let how = match (m.max_hz, m.resolution_hz) {
            (Some(hz), Some(bins)) => format!(
                "spectral objectives up to {hz:.1} Hz on {bins:.4} Hz bins; thread time {:.1} s \
                 simulation, {:.1} s road decimation, {:.1} s spectral ({:.0} % decimation + \
                 spectral)",
                m.timing.simulate_s,
                m.timing.decimate_s,
                m.timing.spectral_s,
                100.0 * m.timing.spectral_fraction()
            ),
            _ => format!(
                "weighted acceleration from x_s records at {} Hz; thread time {:.1} s \
                 simulation, {:.1} s records and Wk filter",
                sig(
                    1.0 / (ridemap_engine::physical::record_factor(spec.dt).unwrap_or(1) as f64
                        * spec.dt),
                    4
                ),
                m.timing.simulate_s,
                m.timing.spectral_s
            ),
        };
        let per_run = if spec.precision.is_some() {
            format!("runs of at most {} s (each cell's length below)", m.duration)
        } else {
            format!("{} s per run (burn-in {} s)", m.duration, m.burn_in)
        };
        let how = if spec.precision.is_some() {
            how.replace(" Hz bins;", " Hz bins at the longest runs;")
        } else {
            how
        };
        let _ = writeln!(
            md,
            "- {}: {per_run}, {how}{}",
            m.control.name(),
            if m.reference.is_some() {
                format!(
                    "; {} corrected by the passive control variate (semi − β (passive − exact \
                     passive), β per cell over its runs; their % of passive against the passive \
                     scheme's exact answer)",
                    corrected.join(", ")
                )
            } else {
                String::new()
            }
        );
        if let Some(p) = &spec.precision {
            precision_line(&mut md, result, m, p);
        }
        if let Some(t) = &m.transient {
            let _ = writeln!(
                md,
                "  - **start-up bias**: at (k_s, c_s) = ({}, {}) the car settles from rest in {} s, \
                 so {} s runs estimate `{}` {:+.1} % off its long-run value (exact for the passive \
                 car); runs of at least {} s let it settle within their burn-in",
                sig(t.ks, 4),
                sig(t.cs, 4),
                sig(t.settling_s, 3),
                m.duration,
                t.output,
                100.0 * t.bias,
                sig(10.0 * t.settling_s, 3)
            );
        }
    }
    let laws: Vec<Control> = result.maps.iter().map(|m| m.control).collect();
    let tables = |md: &mut String, constrained: bool, label: Option<&str>| {
        let heading = |text: &str| match label {
            None => text[..1].to_uppercase() + &text[1..],
            Some(l) => format!("{l}: {text}"),
        };
        let pick: Vec<&OptimumRow> = rows.iter().filter(|r| r.constrained == constrained).collect();
        let row_of =
            |law: Control, o: &str| pick.iter().find(|r| r.control == law && r.objective.name == o);
        // One row per law, one column per minimised objective.
        let grid = |md: &mut String, title: String, cell: &dyn Fn(Control, &str) -> String| {
            let _ = writeln!(md, "\n## {title}\n");
            let _ = writeln!(md, "| controller | {} |", objectives.join(" | "));
            let _ = writeln!(md, "|---|{}", "---|".repeat(objectives.len()));
            for &law in &laws {
                let cells: Vec<String> = objectives.iter().map(|o| cell(law, o)).collect();
                let _ = writeln!(md, "| {law} | {} |", cells.join(" | "));
            }
        };
        let value = heading(
            "value at each controller's minimum, as % of the passive value at the same (k_s, c_s)",
        );
        grid(md, value, &|law, o| {
            row_of(law, o)
                .and_then(|r| r.percent)
                .map_or("-".to_string(), |p| format!("{:.2} ± {:.2} %", p.value, p.se))
        });
        let position = heading("position (k_s N/m, c_s N·s/m) and value of each minimum");
        grid(md, position, &|law, o| {
            row_of(law, o).map_or("-".to_string(), |r| {
                format!(
                    "({}, {}): {} ± {}",
                    sig(r.k_s, 4),
                    sig(r.c_s, 4),
                    sig(r.value.value, 5),
                    sig(r.value.se, 2)
                )
            })
        });
        let exact = exact_optima(result, constrained);
        if !exact.is_empty() {
            let cells: Vec<String> = objectives
                .iter()
                .map(|o| {
                    exact.iter().find(|(e, _)| e.name == *o).map_or("-".to_string(), |(_, a)| {
                        format!("({}, {}): {}", sig(a.ks, 4), sig(a.cs, 4), sig(a.value, 5))
                    })
                })
                .collect();
            let _ = writeln!(md, "| passive, exact | {} |", cells.join(" | "));
        }
    };
    // The study's headings as they were; the physical study's say which optima they are.
    tables(&mut md, false, physical.then_some("Unconstrained"));
    if !spec.constraints.is_empty() {
        let _ = writeln!(
            md,
            "\n## Constraints: {} (feasible cells judged on each law's own estimates; the exact \
             passive row on its exact values)",
            spec.constraints.describe()
        );
        tables(&mut md, true, Some("Constrained"));
    }
    if physical {
        comfort_table(&mut md, result, rows);
    }
    active_table(&mut md, result, rows);
    md
}

/// The law's (constrained) comfort optimum, the minimum of `acc_w_rms`.
fn comfort_row(rows: &[OptimumRow], law: Control, constrained: bool) -> Option<&OptimumRow> {
    rows.iter().find(|r| {
        r.control == law && r.objective.name == ACC_W_RMS.name && r.constrained == constrained
    })
}

/// The ideal active suspension (`active-lqr`, exact) as the upper reference: at each law's
/// (constrained) comfort optimum's `k_s`, the LQR car's cost `J` beside the law's own, and
/// its a_w, travel and tyre load; on the white displacement road, where `J` is infinite, at
/// each law's `rms_h1` optimum's `k_s`, the LQR car's exact study objectives.
fn active_table(md: &mut String, result: &MapResult, rows: &[OptimumRow]) {
    let _ = writeln!(md, "\n## Reference: the ideal active suspension (active-lqr, exact)\n");
    if !result.spec.road.physical() {
        white_active_table(md, result, rows);
        return;
    }
    let _ = writeln!(
        md,
        "Full-state feedback over the car and the road filter (the damper replaced by an \
         ideal force), minimising J = E[a_s²] + E[(k_t (x_u − z)/M_s)²] + E[(k_s (x_s − x_u)/M_s)²] \
         ((m/s²)²); no law that sees the same state does better on J. Each row: a law's \
         comfort optimum{} and the LQR car with the same k_s.\n",
        if result.spec.constraints.is_empty() { "" } else { " within the constraints" }
    );
    let _ = writeln!(
        md,
        "J of the law is simulated (its mean over the map's runs ± one standard error); for the \
         passive car its exact value is beside it. Every active-lqr column is exact.\n"
    );
    let _ = writeln!(
        md,
        "| controller | k_s (N/m) | J of the law, simulated ((m/s²)²) | J of the law, exact | J of active-lqr, exact | active-lqr a_w (m/s²) | {TRAVEL_SIGMAS} × travel_rms (m) | tyre_load_rms (-) | RMS force (N) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let constrained = !result.spec.constraints.is_empty();
    let v = result.spec.vehicle;
    let cells = result.spec.grid.cells();
    for m in &result.maps {
        let Some(r) = comfort_row(rows, m.control, constrained) else { continue };
        let Some(cell) = cell_at(m, r) else { continue };
        let Ok(car) = v.at(r.k_s, r.c_s).build() else { continue };
        let Ok(lqr) = active_lqr(&car, &*result.spec.road) else { continue };
        let scale = car.kt() / ((car.ms() + car.mu()) * 9.81);
        let j_of = |acc: f64, tyre: f64, travel: f64| {
            active_cost(&car, acc.powi(2), (tyre / scale).powi(2), travel.powi(2))
        };
        let (acc, tyre, travel) =
            (cell.get(&ACC_RMS), cell.get(&TYRE_LOAD_RMS), cell.get(&TRAVEL_RMS));
        // The objectives' values are the square roots of the runs' mean mean squares, so J of
        // the values is the mean of the runs' J; its standard error is their spread's.
        let j = j_of(acc.value, tyre.value, travel.value);
        let per_run = (0..acc.per_run.len().min(tyre.per_run.len()).min(travel.per_run.len()))
            .map(|k| j_of(acc.per_run[k], tyre.per_run[k], travel.per_run[k]));
        let (_, j_se) = ridemap_engine::mean_se(per_run);
        let exact = (m.control == Control::Passive)
            .then(|| cells.iter().position(|&(ks, cs)| ks == r.k_s && cs == r.c_s))
            .flatten()
            .map_or("—".to_string(), |i| {
                let e = &result.exact[i];
                sig(j_of(e[&ACC_RMS], e[&TYRE_LOAD_RMS], e[&TRAVEL_RMS]), 4)
            });
        let _ = writeln!(
            md,
            "| {} | {} | {} ± {} | {} | {} | {} | {} | {} | {} |",
            m.control,
            sig(r.k_s, 4),
            sig(j, 4),
            sig(j_se, 2),
            exact,
            sig(lqr.cost, 4),
            sig(lqr.acc_w_rms, 4),
            sig(TRAVEL_SIGMAS * lqr.travel_rms, 4),
            sig(lqr.tyre_load_rms, 4),
            sig(lqr.force_rms, 4),
        );
    }
}

/// [`active_table`] on the white displacement road: the LQR car's exact `rms_h1`, `ms_acc`
/// and `roadhold` at each law's `rms_h1` optimum's `k_s`, beside the law's own there.
fn white_active_table(md: &mut String, result: &MapResult, rows: &[OptimumRow]) {
    let _ = writeln!(
        md,
        "Full-state feedback (the damper replaced by an ideal force), its gains minimising \
         J = E[a_s²] + E[(k_t (x_u − z)/M_s)²] + E[(k_s (x_s − x_u)/M_s)²] without the tyre's \
         E[z²] (infinite on this road, and no feedback changes it). J weighs acceleration, \
         tyre and spring forces, not the body's displacement: the LQR car is no reference \
         for `rms_h1`. Exact by Lyapunov, per unit road PSD. Each row: a law's `rms_h1` \
         optimum and the LQR car with the same k_s.\n"
    );
    let _ = writeln!(
        md,
        "The law's columns are simulated (the mean over the map's runs ± one standard error); \
         the active-lqr ones exact.\n"
    );
    let _ = writeln!(
        md,
        "| controller | k_s (N/m) | rms_h1 of the law, simulated (rad/s) | active-lqr rms_h1, exact | ms_acc of the law, simulated (rad/s⁵) | active-lqr ms_acc, exact | active-lqr roadhold, exact (-) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    let pm = |value: f64, se: f64| format!("{} ± {}", sig(value, 4), sig(se, 2));
    let search = ridemap_engine::model::PeakSearch::default();
    for m in &result.maps {
        let Some(r) = rows
            .iter()
            .find(|r| r.control == m.control && r.objective.name == RMS_H1.name && !r.constrained)
        else {
            continue;
        };
        let Some(cell) = cell_at(m, r) else { continue };
        let Ok(car) = result.spec.vehicle.at(r.k_s, r.c_s).build() else { continue };
        let Ok(lqr) = ridemap_engine::exact::active_white(&car, &search) else { continue };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            m.control,
            sig(r.k_s, 4),
            pm(r.value.value, r.value.se),
            sig(lqr.rms_h1, 4),
            pm(cell.get(&MS_ACC).value, cell.get(&MS_ACC).se),
            sig(lqr.ms_acc, 4),
            sig(lqr.roadhold, 4),
        );
    }
}

/// At each law's (constrained, where there are constraints) comfort optimum — the minimum of
/// `acc_w_rms` — its comfort label and design figures.
fn comfort_table(md: &mut String, result: &MapResult, rows: &[OptimumRow]) {
    let constrained = !result.spec.constraints.is_empty();
    let _ = writeln!(
        md,
        "\n## Comfort optimum of each controller{}: ISO 2631-1 a_w, its comfort label \
         (Annex C), and the design figures there\n",
        if constrained { " within the constraints" } else { "" }
    );
    let _ = writeln!(
        md,
        "| controller | k_s (N/m) | c_s (N·s/m) | a_w (m/s²) | comfort | {TRAVEL_SIGMAS} × travel_rms (m) | tyre_load_rms (-) | lift_off (-) | sag (m) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let pm = |e: &ridemap_engine::ObjectiveEstimate, k: f64| {
        format!("{} ± {}", sig(k * e.value, 4), sig(k * e.se, 2))
    };
    for m in &result.maps {
        let Some(r) = comfort_row(rows, m.control, constrained) else {
            let _ = writeln!(md, "| {} | no feasible cell | | | | | | | |", m.control);
            continue;
        };
        let Some(cell) = cell_at(m, r) else { continue };
        let get = |o: &Objective| cell.get(o);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            m.control,
            sig(r.k_s, 4),
            sig(r.c_s, 4),
            pm(get(&ACC_W_RMS), 1.0),
            comfort(get(&ACC_W_RMS).value),
            pm(get(&TRAVEL_RMS), TRAVEL_SIGMAS),
            pm(get(&TYRE_LOAD_RMS), 1.0),
            pm(get(&LIFT_OFF), 1.0),
            sig(get(&SAG).value, 4),
        );
    }
}

/// The cell of `m` an optimum row lies at.
fn cell_at<'m>(
    m: &'m ControllerMap,
    r: &OptimumRow,
) -> Option<&'m ridemap_engine::cells::CellEstimate> {
    m.cells.iter().find(|c| c.ks == r.k_s && c.cs == r.c_s)
}

/// The heat maps and surfaces of every objective (with the `figures` feature).
#[cfg(feature = "figures")]
fn write_figures(result: &MapResult, dpi: u32, dir: &Path) -> Result<Vec<String>, SimError> {
    let sub = dir.join("figures");
    fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let mut files = Vec::new();
    let mut pairs = Vec::new();
    let fig_err = |e: figures::FigureError| io_err(&sub, e);
    let mut both = |fig: &Figure, stem: &str| -> Result<(), SimError> {
        figures::heatmap(fig, &sub, &format!("{stem}_top"), dpi).map_err(fig_err)?;
        figures::surface(fig, &sub, &format!("{stem}_iso"), dpi).map_err(fig_err)?;
        for v in ["top", "iso"] {
            for ext in ["png", "svg"] {
                files.push(format!("figures/{stem}_{v}.{ext}"));
            }
        }
        Ok(())
    };
    let grid = result.grid();
    let constraints = result.spec.constraints;
    let exact_feasible: Option<Vec<bool>> = (!constraints.is_empty())
        .then(|| result.exact.iter().map(|e| constraints.feasible_exact(e)).collect());
    for m in &result.maps {
        let feasible: Option<Vec<bool>> = (!constraints.is_empty())
            .then(|| m.cells.iter().map(|c| constraints.feasible(c)).collect());
        let runs_text = match &result.spec.precision {
            Some(p) => {
                let plan = precision_plan(result, m)?;
                let seconds: Vec<f64> = m
                    .cells
                    .iter()
                    .enumerate()
                    .map(|(i, c)| cell_runs(c) as f64 * (plan.burn_in_of(i) + plan.duration(i)))
                    .collect();
                let title = format!(
                    "{} simulated time per cell to ±{} % (95 %), burn-in included",
                    m.control.name(),
                    sig(100.0 * p.target, 3)
                );
                let fig = Figure {
                    title,
                    label: "simulated time (s)".into(),
                    grid,
                    values: &seconds,
                    mark_min: false,
                    linear: false,
                    range: None,
                    feasible: None,
                    axes: figures::KS_CS,
                };
                both(&fig, &format!("{}_simulated_time", m.control.name()))?;
                format!("to ±{} % (95 %)", sig(100.0 * p.target, 3))
            }
            None => format!("{} × {} s", result.spec.runs, m.duration),
        };
        for o in result.objectives().iter().filter(|o| o.figure) {
            let (name, unit) = (o.name, o.unit);
            let values: Vec<f64> = m.cells.iter().map(|c| c.get(o).value).collect();
            let label = format!("{name} ({unit})");
            let title = format!("{} {name}, {runs_text}", m.control.name());
            both(
                &Figure {
                    title,
                    label: label.clone(),
                    grid,
                    values: &values,
                    mark_min: o.minimised,
                    linear: false,
                    range: None,
                    feasible: feasible.as_deref(),
                    axes: figures::KS_CS,
                },
                &format!("{}_{name}", m.control.name()),
            )?;
            if m.control == Control::Passive {
                let exact_v: Vec<f64> = result.exact.iter().map(|e| e[o]).collect();
                let title = format!("passive {name}, exact (analytic)");
                both(
                    &Figure {
                        title,
                        label,
                        grid,
                        values: &exact_v,
                        mark_min: o.minimised,
                        linear: false,
                        range: None,
                        feasible: exact_feasible.as_deref(),
                        axes: figures::KS_CS,
                    },
                    &format!("passive_{name}_exact"),
                )?;
                let numerical = Figure {
                    title: format!("passive {name}, numerical"),
                    label: format!("{name} ({unit})"),
                    grid,
                    values: &values,
                    mark_min: o.minimised,
                    linear: false,
                    range: None,
                    feasible: None,
                    axes: figures::KS_CS,
                };
                let analytic = Figure {
                    title: format!("passive {name}, exact (analytic)"),
                    values: &exact_v,
                    ..numerical.clone()
                };
                let stem = format!("passive_{name}_exact_vs_numerical");
                figures::side_by_side(&analytic, &numerical, &sub, &stem, dpi).map_err(fig_err)?;
                pairs.extend(["png", "svg"].map(|e| format!("figures/{stem}.{e}")));
                let rel: Vec<f64> =
                    values.iter().zip(&exact_v).map(|(n, e)| 100.0 * (n / e - 1.0)).collect();
                let title = format!("passive {name}: numerical vs exact");
                let label = "relative difference (%)".to_string();
                both(
                    &Figure {
                        title,
                        label,
                        grid,
                        values: &rel,
                        mark_min: false,
                        linear: true,
                        range: None,
                        feasible: None,
                        axes: figures::KS_CS,
                    },
                    &format!("passive_{name}_reldiff"),
                )?;
            }
        }
    }
    files.extend(pairs);
    Ok(files)
}

fn write_manifest(
    result: &MapResult,
    config: &MapConfig,
    provenance: &Provenance,
    dir: &Path,
) -> Result<String, SimError> {
    let mut units = serde_json::Map::new();
    units.insert("k_s".into(), json!("N/m"));
    units.insert("c_s".into(), json!("N·s/m"));
    for o in result.objectives() {
        units.insert(
            o.name.into(),
            json!(format!("{}: {}; estimated as {}", o.unit, o.meaning, o.estimate)),
        );
    }
    units.insert("*_se".into(), json!("standard error over runs"));
    units.insert("*_exact".into(), json!("analytic, passive"));
    if result.spec.precision.is_some() {
        units.insert(
            "*_hw".into(),
            json!("95 % half-width: t quantile over the runs' spread, plus the passive car's computed Welch bias"),
        );
        units.insert("runs".into(), json!("1: runs (roads) the cell took"));
        units.insert("duration".into(), json!("s: length of each of the cell's runs"));
    }
    if !result.spec.constraints.is_empty() {
        units.insert("feasible".into(), json!("1: meets the constraints (1) or not (0)"));
    }
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "provenance": provenance.json(),
        "config": config,
        "seed": result.spec.seed,
        "threads": result.threads,
        "road": result.spec.road.name(),
        "road_description": result.spec.road.describe(),
        "constraints": (!result.spec.constraints.is_empty()).then(|| result.spec.constraints.describe()),
        "durations_s": result.spec.laws.iter().map(|r| (r.law.name().to_string(), json!(r.duration))).collect::<serde_json::Map<_, _>>(),
        "cells": result.exact.len(),
        "units": units,
        "controllers": result.maps.iter().map(|m| json!({
            "controller": m.control.name(),
            "duration_s": m.duration,
            "burn_in_s": m.burn_in,
            "max_hz": m.max_hz,
            "resolution_hz": m.resolution_hz,
            "thread_seconds": {
                "simulate": m.timing.simulate_s,
                "decimate": m.timing.decimate_s,
                "spectral": m.timing.spectral_s,
            },
            "control_variate": m.reference.is_some(),
            "start_up_bias": m.transient.map(|t| json!({
                "k_s": t.ks, "c_s": t.cs, "output": t.output, "relative_bias": t.bias,
                "settling_s": t.settling_s,
            })),
        })).collect::<Vec<_>>(),
        "seconds": result.seconds,
    });
    let path = dir.join("manifest.json");
    fs::write(&path, serde_json::to_string_pretty(&manifest).expect("JSON of plain data"))
        .map_err(|e| io_err(&path, e))?;
    Ok("manifest.json".into())
}
