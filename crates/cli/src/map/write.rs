//! Writing a map's files. Everything is written into a fresh sibling directory that is
//! renamed into place at the end, so a failure leaves no partial output.

use std::fmt::Write as _;
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use ridemap_control::Control;
use serde_json::json;

use crate::cells::{CellEstimate, Estimate};
use crate::engine::{SimError, mean_se};
use crate::format::sig;
use crate::map::figures::{self, Figure};
use crate::map::{Exact, MapResult};

/// The objectives, in column order, with their units (MISSION §3).
pub const OBJECTIVES: [(&str, &str); 6] = [
    ("rms_h1", "rad/s"),
    ("roadhold", "-"),
    ("roadhold_hz", "Hz"),
    ("peak_hz", "Hz"),
    ("ms_disp", "rad/s"),
    ("ms_acc", "rad/s⁵"),
];

/// Objectives whose minimum is an optimum (the frequencies are descriptions, not goals).
pub const MINIMISED: [&str; 4] = ["rms_h1", "roadhold", "ms_disp", "ms_acc"];

fn estimate(c: &CellEstimate, name: &str) -> Estimate {
    match name {
        "rms_h1" => c.rms_h1,
        "roadhold" => c.roadhold,
        "roadhold_hz" => c.roadhold_hz,
        "peak_hz" => c.peak_hz,
        "ms_disp" => c.ms_disp,
        "ms_acc" => c.ms_acc,
        _ => unreachable!("objective names are fixed"),
    }
}

fn exact(e: &Exact, name: &str) -> f64 {
    match name {
        "rms_h1" | "ms_disp" => e.rms_h1,
        "roadhold" => e.roadhold,
        "roadhold_hz" => e.roadhold_hz,
        "peak_hz" => e.peak_hz,
        "ms_acc" => e.ms_acc,
        _ => unreachable!("objective names are fixed"),
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::InvalidSetting {
        field: "out",
        value: path.display().to_string(),
        allowed: format!("a writable directory ({e})"),
    }
}

/// Refuses an existing output directory unless `force`.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `out`.
pub fn check_out(out: &Path, force: bool) -> Result<(), SimError> {
    if out.exists() && !force {
        return Err(SimError::InvalidSetting {
            field: "out",
            value: out.display().to_string(),
            allowed: "a directory that does not exist yet (or pass --force to replace it)".into(),
        });
    }
    Ok(())
}

/// Writes every output file under `out` and returns their paths.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `out` when it cannot be written.
pub fn write(result: &MapResult, out: &Path, force: bool) -> Result<Vec<PathBuf>, SimError> {
    check_out(out, force)?;
    let name =
        out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let staging = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    if staging.exists() {
        fs::remove_dir_all(&staging).map_err(|e| io_err(&staging, e))?;
    }
    fs::create_dir_all(&staging).map_err(|e| io_err(&staging, e))?;
    let written = write_all(result, &staging).inspect_err(|_| {
        let _ = fs::remove_dir_all(&staging);
    })?;
    if out.exists() {
        fs::remove_dir_all(out).map_err(|e| io_err(out, e))?;
    }
    fs::rename(&staging, out).map_err(|e| io_err(out, e))?;
    Ok(written.iter().map(|f| out.join(f)).collect())
}

fn write_all(result: &MapResult, dir: &Path) -> Result<Vec<String>, SimError> {
    let mut files = vec![write_csv(result, dir)?];
    files.extend(write_npy(result, dir)?);
    files.extend(write_optimum(result, dir)?);
    files.extend(write_figures(result, dir)?);
    files.push(write_manifest(result, dir)?);
    Ok(files)
}

fn write_csv(result: &MapResult, dir: &Path) -> Result<String, SimError> {
    let path = dir.join("map.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    let mut header = vec!["controller".to_string(), "k_s".into(), "c_s".into()];
    for (name, _) in OBJECTIVES {
        header.push(name.into());
        header.push(format!("{name}_se"));
    }
    for (name, _) in OBJECTIVES {
        header.push(format!("{name}_exact"));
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
            for (name, _) in OBJECTIVES {
                let e = estimate(cell, name);
                row.push(format!("{:e}", e.value));
                row.push(format!("{:e}", e.se));
            }
            for (name, _) in OBJECTIVES {
                row.push(if m.control.is_semi_active() {
                    String::new()
                } else {
                    format!("{:e}", exact(ex, name))
                });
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

/// One `(n_ks, n_cs)` float64 grid per controller, objective and its standard error, the
/// exact passive grids, and the axes: `npy/<controller>_<objective>[_se].npy`,
/// `npy/passive_<objective>_exact.npy`, `npy/k_s.npy`, `npy/c_s.npy`.
fn write_npy(result: &MapResult, dir: &Path) -> Result<Vec<String>, SimError> {
    let sub = dir.join("npy");
    fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let shape = [result.grid.ks.len() as u64, result.grid.cs.len() as u64];
    let mut files = Vec::new();
    let mut put = |name: String, shape: &[u64], values: Vec<f64>| -> Result<(), SimError> {
        npy(&sub.join(&name), shape, values)?;
        files.push(format!("npy/{name}"));
        Ok(())
    };
    put("k_s.npy".into(), &shape[..1], result.grid.ks.values())?;
    put("c_s.npy".into(), &shape[1..], result.grid.cs.values())?;
    for m in &result.maps {
        for (name, _) in OBJECTIVES {
            let c = m.control.name();
            put(
                format!("{c}_{name}.npy"),
                &shape,
                m.cells.iter().map(|x| estimate(x, name).value).collect(),
            )?;
            put(
                format!("{c}_{name}_se.npy"),
                &shape,
                m.cells.iter().map(|x| estimate(x, name).se).collect(),
            )?;
        }
    }
    for (name, _) in OBJECTIVES {
        put(
            format!("passive_{name}_exact.npy"),
            &shape,
            result.exact.iter().map(|e| exact(e, name)).collect(),
        )?;
    }
    Ok(files)
}

/// One optimum: where a controller's objective is smallest, and how it compares with the
/// passive damper at the same (k_s, c_s).
#[derive(Debug, Clone, PartialEq)]
pub struct OptimumRow {
    /// Controller name.
    pub controller: &'static str,
    /// Objective name.
    pub objective: &'static str,
    /// Position of the minimum, N/m.
    pub k_s: f64,
    /// Position of the minimum, N·s/m.
    pub c_s: f64,
    /// The minimum and its standard error.
    pub value: Estimate,
    /// The passive value at the same point, when passive was simulated (mapped, or run
    /// as the control variate's companion): from a passive map
    /// of the same duration over the same roads when there is one (always with the
    /// control variate), else from the passive map (Groundhook's longer runs against
    /// the passive 600 s ones by default: then the pairing covers the first 600 s of
    /// each road only).
    pub passive: Option<Estimate>,
    /// `100 · value / passive` and its standard error from the per-run ratios: run `r` of
    /// both saw the same road, so the ratio is a paired comparison. For a map corrected by
    /// the control variate, `100 · value / exact passive` (the scheme's exact answer the
    /// correction used) and the corrected value's standard error.
    pub percent: Option<Estimate>,
}

/// The study's two summary tables in one list: every controller × minimised objective.
pub fn optima(result: &MapResult) -> Vec<OptimumRow> {
    let passive_maps: Vec<&crate::map::ControllerMap> = result
        .maps
        .iter()
        .filter(|m| m.control == Control::Passive)
        .chain(&result.companions)
        .collect();
    let mut rows = Vec::new();
    for m in &result.maps {
        let passive = passive_maps
            .iter()
            .find(|p| p.duration == m.duration)
            .or(passive_maps.first())
            .copied();
        for name in MINIMISED {
            let values: Vec<f64> = m.cells.iter().map(|c| estimate(c, name).value).collect();
            let Ok(Some(opt)) = result.grid.argmin(&values) else { continue };
            let value = estimate(&m.cells[opt.index], name);
            let p = passive.map(|p| estimate(&p.cells[opt.index], name));
            let k = OBJECTIVES.iter().position(|(o, _)| *o == name).expect("a listed objective");
            let corrected = m.reference.as_ref().and_then(|r| r[opt.index].by_index(k));
            let percent = match corrected {
                Some(e) => {
                    Some(Estimate { value: 100.0 * value.value / e, se: 100.0 * value.se / e })
                }
                None => passive.zip(p).map(|(pm, p)| {
                    let (a, b) = (&m.cells[opt.index].per_run, &pm.cells[opt.index].per_run);
                    let (_, se) = mean_se(a.iter().zip(b).map(|(x, y)| x[k] / y[k]));
                    Estimate { value: 100.0 * value.value / p.value, se: 100.0 * se }
                }),
            };
            rows.push(OptimumRow {
                controller: m.control.name(),
                objective: name,
                k_s: opt.ks,
                c_s: opt.cs,
                value,
                passive: p,
                percent,
            });
        }
    }
    rows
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
            r.controller.to_string(),
            r.objective.to_string(),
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

    let c = &result.config;
    let mut md = String::new();
    let _ = writeln!(md, "# ridemap response maps — summary\n");
    let _ = writeln!(
        md,
        "{} × {} log grid, k_s ∈ [{:e}, {:e}] N/m, c_s ∈ [{:e}, {:e}] N·s/m; {} at dt = {} s; \
         {} runs per cell; bounds {} / {}; seed {}. Values ± one standard error over runs. \
         Mean squares per unit one-sided road PSD in rad/s (`rms_h1`, `ms_disp` in rad/s, \
         `ms_acc` in rad/s⁵); `roadhold` = max |H2 − 1| (dimensionless).\n",
        c.points,
        c.points,
        c.ks_min,
        c.ks_max,
        c.cs_min,
        c.cs_max,
        c.integrator,
        c.dt,
        c.runs,
        c.floor,
        c.ceiling,
        c.seed
    );
    for m in &result.maps {
        let _ = writeln!(
            md,
            "- {}: {} s per run (burn-in {} s), spectral objectives up to {:.1} Hz on {:.4} Hz bins, {:.1} s wall; \
             thread time {:.1} s simulation, {:.1} s road decimation, {:.1} s spectral ({:.0} % decimation + spectral){}",
            m.control.name(),
            m.duration,
            m.burn_in,
            m.max_hz,
            m.resolution_hz,
            m.seconds,
            m.timing.simulate_s,
            m.timing.decimate_s,
            m.timing.spectral_s,
            100.0 * m.timing.spectral_fraction(),
            if m.reference.is_some() {
                "; ms_disp, ms_acc corrected by the passive control variate \
                 (semi − β (passive − exact passive), β per cell over its runs; their % of \
                 passive against the passive scheme's exact answer)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(
        md,
        "\n## Value at each controller's minimum, as % of the passive value at the same (k_s, c_s)\n"
    );
    let _ = writeln!(md, "| controller | {} |", MINIMISED.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(MINIMISED.len()));
    let names: Vec<&str> = result.maps.iter().map(|m| m.control.name()).collect();
    for ctl in &names {
        let cells: Vec<String> = MINIMISED
            .iter()
            .map(|o| {
                rows.iter()
                    .find(|r| r.controller == *ctl && r.objective == *o)
                    .and_then(|r| r.percent)
                    .map_or("-".to_string(), |p| format!("{:.2} ± {:.2} %", p.value, p.se))
            })
            .collect();
        let _ = writeln!(md, "| {ctl} | {} |", cells.join(" | "));
    }
    let _ = writeln!(md, "\n## Position (k_s N/m, c_s N·s/m) and value of each minimum\n");
    let _ = writeln!(md, "| controller | {} |", MINIMISED.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(MINIMISED.len()));
    for ctl in &names {
        let cells: Vec<String> = MINIMISED
            .iter()
            .map(|o| {
                rows.iter().find(|r| r.controller == *ctl && r.objective == *o).map_or(
                    "-".to_string(),
                    |r| {
                        format!(
                            "({}, {}): {} ± {}",
                            sig(r.k_s, 4),
                            sig(r.c_s, 4),
                            sig(r.value.value, 5),
                            sig(r.value.se, 2)
                        )
                    },
                )
            })
            .collect();
        let _ = writeln!(md, "| {ctl} | {} |", cells.join(" | "));
    }
    let exact_rms: Vec<f64> = result.exact.iter().map(|e| e.rms_h1).collect();
    let exact_road: Vec<f64> = result.exact.iter().map(|e| e.roadhold).collect();
    if let (Ok(Some(a)), Ok(Some(b))) =
        (result.grid.argmin(&exact_rms), result.grid.argmin(&exact_road))
    {
        let _ = writeln!(
            md,
            "| passive, exact | ({}, {}): {} | ({}, {}): {} | ({}, {}): {} | - |",
            sig(a.ks, 4),
            sig(a.cs, 4),
            sig(a.value, 5),
            sig(b.ks, 4),
            sig(b.cs, 4),
            sig(b.value, 5),
            sig(a.ks, 4),
            sig(a.cs, 4),
            sig(a.value, 5)
        );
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
    for m in &result.maps {
        for (name, unit) in [("rms_h1", "rad/s"), ("roadhold", "-")] {
            let values: Vec<f64> = m.cells.iter().map(|c| estimate(c, name).value).collect();
            let label = format!("{name} ({unit})");
            let title =
                format!("{} {name}, {} × {} s", m.control.name(), result.config.runs, m.duration);
            both(
                &Figure {
                    title,
                    label: label.clone(),
                    grid: &result.grid,
                    values: &values,
                    mark_min: true,
                    linear: false,
                    range: None,
                },
                &format!("{}_{name}", m.control.name()),
            )?;
            if m.control == Control::Passive {
                let exact_v: Vec<f64> = result.exact.iter().map(|e| exact(e, name)).collect();
                let title = format!("passive {name}, exact (analytic)");
                both(
                    &Figure {
                        title,
                        label,
                        grid: &result.grid,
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
                    grid: &result.grid,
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
                        grid: &result.grid,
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

fn write_manifest(result: &MapResult, dir: &Path) -> Result<String, SimError> {
    let c = &result.config;
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "config": c,
        "seed": c.seed,
        "threads": rayon::current_num_threads(),
        "cells": result.exact.len(),
        "units": {
            "k_s": "N/m", "c_s": "N·s/m",
            "rms_h1": "rad/s: ∫ |Ĥ1|² dw up to max_hz (Welch H = G_zx / G_zz on decimated records)",
            "roadhold": "dimensionless: max |Ĥ2 − 1|",
            "ms_disp": "rad/s: E[x_s²] / S, S = one-sided road PSD in m²/(rad/s)",
            "ms_acc": "rad/s⁵: E[a_s²] / S",
            "*_hz": "Hz", "*_se": "standard error over runs", "*_exact": "analytic, passive",
        },
        "controllers": result.maps.iter().map(|m| json!({
            "controller": m.control.name(),
            "duration_s": m.duration,
            "burn_in_s": m.burn_in,
            "max_hz": m.max_hz,
            "resolution_hz": m.resolution_hz,
            "seconds": m.seconds,
            "thread_seconds": {
                "simulate": m.timing.simulate_s,
                "decimate": m.timing.decimate_s,
                "spectral": m.timing.spectral_s,
            },
            "control_variate": m.reference.is_some(),
        })).collect::<Vec<_>>(),
        "seconds": result.seconds,
    });
    let path = dir.join("manifest.json");
    fs::write(&path, serde_json::to_string_pretty(&manifest).expect("JSON of plain data"))
        .map_err(|e| io_err(&path, e))?;
    Ok("manifest.json".into())
}
