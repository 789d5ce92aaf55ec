//! Writing a map's files. Everything is written into a fresh sibling directory that is
//! renamed into place at the end, so a failure leaves no partial output.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::engine::SimError;
use crate::map::MapResult;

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

/// Writes `map.csv` and `manifest.json` under `out`.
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

fn write_all(result: &MapResult, dir: &Path) -> Result<Vec<&'static str>, SimError> {
    let path = dir.join("map.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    let header = [
        "controller",
        "k_s",
        "c_s",
        "ms_disp",
        "ms_disp_se",
        "ms_acc",
        "ms_acc_se",
        "rms_h1_exact",
        "ms_disp_exact",
        "ms_acc_exact",
        "roadhold_exact",
        "roadhold_hz_exact",
        "peak_hz_exact",
    ];
    w.write_record(header).map_err(|e| io_err(&path, e))?;
    for m in &result.maps {
        for (cell, ex) in m.cells.iter().zip(&result.exact) {
            let mut row = vec![
                m.control.name().to_string(),
                format!("{:e}", cell.ks),
                format!("{:e}", cell.cs),
                format!("{:e}", cell.ms_disp),
                format!("{:e}", cell.ms_disp_se),
                format!("{:e}", cell.ms_acc),
                format!("{:e}", cell.ms_acc_se),
            ];
            if m.control.is_semi_active() {
                row.extend(std::iter::repeat_n(String::new(), 6));
            } else {
                for v in [ex.rms_h1, ex.rms_h1, ex.ms_acc, ex.roadhold, ex.roadhold_hz, ex.peak_hz]
                {
                    row.push(format!("{v:e}"));
                }
            }
            w.write_record(&row).map_err(|e| io_err(&path, e))?;
        }
    }
    w.flush().map_err(|e| io_err(&path, e))?;

    let c = &result.config;
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "config": c,
        "seed": c.seed,
        "threads": rayon::current_num_threads(),
        "cells": result.exact.len(),
        "units": {
            "k_s": "N/m", "c_s": "N·s/m",
            "ms_disp": "rad/s: E[x_s²] / S, S = one-sided road PSD in m²/(rad/s)",
            "ms_acc": "rad/s⁵: E[a_s²] / S",
            "rms_h1": "rad/s: ∫₀^∞ |H1|² dw",
            "roadhold": "dimensionless: max |H2 − 1|",
            "*_hz": "Hz", "*_se": "standard error over runs",
        },
        "controllers": result.maps.iter().map(|m| json!({
            "controller": m.control.name(),
            "duration_s": m.duration,
            "burn_in_s": m.burn_in,
            "seconds": m.seconds,
        })).collect::<Vec<_>>(),
        "seconds": result.seconds,
    });
    let path = dir.join("manifest.json");
    fs::write(&path, serde_json::to_string_pretty(&manifest).expect("JSON of plain data"))
        .map_err(|e| io_err(&path, e))?;
    Ok(vec!["map.csv", "manifest.json"])
}
