//! Writing a map's files. Everything is written into a fresh sibling directory that is
//! renamed into place at the end, so a failure leaves no partial output. Every list of
//! objectives here is the engine's registry.

use std::fmt::Write as _;
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use ridemap_engine::control::Control;
use ridemap_engine::objectives::OBJECTIVES;
use ridemap_engine::optima::{exact_optima, minimised, optima};
use ridemap_engine::{MapResult, SimError};
use serde_json::json;

use crate::format::sig;
use crate::map::figures::{self, Figure};
use crate::map::{MapConfig, Provenance};
use crate::target::Target;

fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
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
) -> Result<Vec<PathBuf>, SimError> {
    let written = write_all(result, config, provenance, &target.product())?;
    let out = target.path().to_path_buf();
    target.commit()?;
    Ok(written.iter().map(|f| out.join(f)).collect())
}

fn write_all(
    result: &MapResult,
    config: &MapConfig,
    provenance: &Provenance,
    dir: &Path,
) -> Result<Vec<String>, SimError> {
    let mut files = vec![write_csv(result, dir)?];
    files.extend(write_npy(result, dir)?);
    files.extend(write_optimum(result, dir)?);
    files.extend(write_figures(result, dir)?);
    files.push(write_manifest(result, config, provenance, dir)?);
    Ok(files)
}

fn write_csv(result: &MapResult, dir: &Path) -> Result<String, SimError> {
    let path = dir.join("map.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    let mut header = vec!["controller".to_string(), "k_s".into(), "c_s".into()];
    for o in OBJECTIVES {
        header.push(o.name.into());
        header.push(format!("{}_se", o.name));
    }
    for o in OBJECTIVES {
        header.push(format!("{}_exact", o.name));
    }
    header.push("coherence".into());
    w.write_record(&header).map_err(|e| io_err(&path, e))?;
    for m in &result.maps {
        for (cell, ex) in m.cells.iter().zip(&result.exact) {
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
                row.push(if m.control.is_semi_active() { String::new() } else { format!("{e:e}") });
            }
            row.push(format!("{:e}", cell.coherence));
            w.write_record(&row).map_err(|e| io_err(&path, e))?;
        }
    }
    w.flush().map_err(|e| io_err(&path, e))?;
    Ok("map.csv".into())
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
/// `npy/passive_<objective>_exact.npy`, `npy/k_s.npy`, `npy/c_s.npy`.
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
    for m in &result.maps {
        let c = m.control.name();
        for o in OBJECTIVES {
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
    for o in OBJECTIVES {
        put(
            format!("passive_{}_exact.npy", o.name),
            &shape,
            result.exact.iter().map(|e| e[o]).collect(),
        )?;
    }
    Ok(files)
}

fn write_optimum(result: &MapResult, dir: &Path) -> Result<Vec<String>, SimError> {
    let rows = optima(result);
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
        ])
        .map_err(|e| io_err(&path, e))?;
    }
    w.flush().map_err(|e| io_err(&path, e))?;

    let spec = &result.spec;
    let (ks, cs) = (&spec.grid.ks, &spec.grid.cs);
    let objectives: Vec<&str> = minimised().map(|o| o.name).collect();
    let mut md = String::new();
    let _ = writeln!(md, "# ridemap response maps — summary\n");
    let _ = writeln!(
        md,
        "{} × {} log grid, k_s ∈ [{:e}, {:e}] N/m, c_s ∈ [{:e}, {:e}] N·s/m; {} at dt = {} s; \
         {} runs per cell; bounds {} / {}; seed {}; {} road. Values ± one standard error over \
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
        spec.road.name(),
        OBJECTIVES
            .iter()
            .map(|o| format!("`{}` ({}) {}", o.name, o.unit, o.meaning))
            .collect::<Vec<_>>()
            .join("; ")
    );
    let corrected: Vec<&str> =
        OBJECTIVES.iter().filter(|o| o.control_variate()).map(|o| o.name).collect();
    for m in &result.maps {
        let _ = writeln!(
            md,
            "- {}: {} s per run (burn-in {} s), spectral objectives up to {:.1} Hz on {:.4} Hz bins; \
             thread time {:.1} s simulation, {:.1} s road decimation, {:.1} s spectral ({:.0} % decimation + spectral){}",
            m.control.name(),
            m.duration,
            m.burn_in,
            m.max_hz,
            m.resolution_hz,
            m.timing.simulate_s,
            m.timing.decimate_s,
            m.timing.spectral_s,
            100.0 * m.timing.spectral_fraction(),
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
    let _ = writeln!(
        md,
        "\n## Value at each controller's minimum, as % of the passive value at the same (k_s, c_s)\n"
    );
    let _ = writeln!(md, "| controller | {} |", objectives.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(objectives.len()));
    let laws: Vec<Control> = result.maps.iter().map(|m| m.control).collect();
    let row_of =
        |law: Control, o: &str| rows.iter().find(|r| r.control == law && r.objective.name == o);
    for &law in &laws {
        let cells: Vec<String> = objectives
            .iter()
            .map(|o| {
                row_of(law, o)
                    .and_then(|r| r.percent)
                    .map_or("-".to_string(), |p| format!("{:.2} ± {:.2} %", p.value, p.se))
            })
            .collect();
        let _ = writeln!(md, "| {law} | {} |", cells.join(" | "));
    }
    let _ = writeln!(md, "\n## Position (k_s N/m, c_s N·s/m) and value of each minimum\n");
    let _ = writeln!(md, "| controller | {} |", objectives.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(objectives.len()));
    for &law in &laws {
        let cells: Vec<String> = objectives
            .iter()
            .map(|o| {
                row_of(law, o).map_or("-".to_string(), |r| {
                    format!(
                        "({}, {}): {} ± {}",
                        sig(r.k_s, 4),
                        sig(r.c_s, 4),
                        sig(r.value.value, 5),
                        sig(r.value.se, 2)
                    )
                })
            })
            .collect();
        let _ = writeln!(md, "| {law} | {} |", cells.join(" | "));
    }
    let exact = exact_optima(result);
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
    let path = dir.join("summary.md");
    fs::write(&path, md).map_err(|e| io_err(&path, e))?;
    Ok(vec!["optimum.csv".into(), "summary.md".into()])
}

fn write_figures(result: &MapResult, dir: &Path) -> Result<Vec<String>, SimError> {
    let sub = dir.join("figures");
    fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let mut files = Vec::new();
    let mut pairs = Vec::new();
    let fig_err = |e: figures::FigureError| io_err(&sub, e);
    let mut both = |fig: &Figure, stem: &str| -> Result<(), SimError> {
        figures::heatmap(fig, &sub, &format!("{stem}_top")).map_err(fig_err)?;
        figures::surface(fig, &sub, &format!("{stem}_iso")).map_err(fig_err)?;
        for v in ["top", "iso"] {
            for ext in ["png", "svg"] {
                files.push(format!("figures/{stem}_{v}.{ext}"));
            }
        }
        Ok(())
    };
    let grid = result.grid();
    for m in &result.maps {
        for o in OBJECTIVES.iter().filter(|o| o.figure) {
            let (name, unit) = (o.name, o.unit);
            let values: Vec<f64> = m.cells.iter().map(|c| c.get(o).value).collect();
            let label = format!("{name} ({unit})");
            let title =
                format!("{} {name}, {} × {} s", m.control.name(), result.spec.runs, m.duration);
            both(
                &Figure {
                    title,
                    label: label.clone(),
                    grid,
                    values: &values,
                    mark_min: true,
                    linear: false,
                    range: None,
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
                        mark_min: true,
                        linear: false,
                        range: None,
                    },
                    &format!("passive_{name}_exact"),
                )?;
                let numerical = Figure {
                    title: format!("passive {name}, numerical"),
                    label: format!("{name} ({unit})"),
                    grid,
                    values: &values,
                    mark_min: true,
                    linear: false,
                    range: None,
                };
                let analytic = Figure {
                    title: format!("passive {name}, exact (analytic)"),
                    values: &exact_v,
                    ..numerical.clone()
                };
                let stem = format!("passive_{name}_exact_vs_numerical");
                figures::side_by_side(&analytic, &numerical, &sub, &stem).map_err(fig_err)?;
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
    for o in OBJECTIVES {
        units.insert(
            o.name.into(),
            json!(format!("{}: {}; estimated as {}", o.unit, o.meaning, o.estimate)),
        );
    }
    units.insert("*_se".into(), json!("standard error over runs"));
    units.insert("*_exact".into(), json!("analytic, passive"));
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "provenance": provenance.json(),
        "config": config,
        "seed": result.spec.seed,
        "threads": result.threads,
        "road": result.spec.road.name(),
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
