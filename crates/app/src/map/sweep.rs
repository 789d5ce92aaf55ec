//! A speed sweep's own products: one map per speed in its own directory (written by
//! [`crate::map::write_all`]), and beside them each law's optimum against speed —
//! `sweep.csv` and `summary.md` (the `summary` format),
//! `figures/optimum_vs_speed_<objective>.{png,svg}` (the `figures` format, with the
//! `figures` feature) and `manifest.json` (always). The optima are the constrained ones
//! where the map has constraints.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use ridemap_engine::objectives::{ACC_W_RMS, TRAVEL_RMS, TYRE_LOAD_RMS};
use ridemap_engine::optima::{OptimumRow, TRAVEL_SIGMAS, minimised};
use ridemap_engine::{MapResult, SimError};
use serde_json::json;

use crate::format::sig;
#[cfg(feature = "figures")]
use crate::map::figures::{self, Panel};
use crate::map::write::io_err;
use crate::map::{MapConfig, Provenance, comfort};

/// One speed's map.
#[derive(Debug)]
pub struct SpeedMap {
    /// m/s.
    pub mps: f64,
    /// As the user wrote it, for file names (`80kmh`).
    pub label: String,
    /// Its directory, relative to the sweep's.
    pub dir: String,
    /// The map.
    pub result: MapResult,
    /// Its optima (its product's).
    pub optima: Vec<OptimumRow>,
}

/// The rows the sweep reports: each law's optima, constrained where there are constraints.
fn rows(m: &SpeedMap) -> impl Iterator<Item = &OptimumRow> {
    let constrained = !m.result.spec.constraints.is_empty();
    m.optima.iter().filter(move |r| r.constrained == constrained)
}

/// Writes the sweep's own products into `dir`, returning their paths relative to it.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written.
pub fn write_sweep(
    maps: &[SpeedMap],
    config: &MapConfig,
    provenance: &Provenance,
    dir: &Path,
) -> Result<Vec<String>, SimError> {
    let first = &maps[0].result;
    let constraints = first.spec.constraints;
    let constrained = !constraints.is_empty();
    let mut files = Vec::new();

    let formats = config.formats()?;
    let summary = formats.contains("summary");
    if summary {
        let path = dir.join("sweep.csv");
        let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
        w.write_record([
            "speed_m_s",
            "speed_km_h",
            "controller",
            "objective",
            "constrained",
            "k_s",
            "c_s",
            "value",
            "value_se",
            "acc_w_rms",
            "travel_rms",
            "tyre_load_rms",
        ])
        .map_err(|e| io_err(&path, e))?;
        for m in maps {
            for r in rows(m) {
                let law = m.result.maps.iter().find(|x| x.control == r.control);
                let cell =
                    law.and_then(|l| l.cells.iter().find(|c| c.ks == r.k_s && c.cs == r.c_s));
                let at = |o| cell.map_or(String::new(), |c| format!("{:e}", c.get(o).value));
                w.write_record([
                    format!("{:e}", m.mps),
                    format!("{:e}", m.mps * 3.6),
                    r.control.name().to_string(),
                    r.objective.name.to_string(),
                    r.constrained.to_string(),
                    format!("{:e}", r.k_s),
                    format!("{:e}", r.c_s),
                    format!("{:e}", r.value.value),
                    format!("{:e}", r.value.se),
                    at(&ACC_W_RMS),
                    at(&TRAVEL_RMS),
                    at(&TYRE_LOAD_RMS),
                ])
                .map_err(|e| io_err(&path, e))?;
            }
        }
        w.flush().map_err(|e| io_err(&path, e))?;
        files.push("sweep.csv".to_string());
    }

    let laws: Vec<_> = first.maps.iter().map(|m| m.control).collect();
    let which = if constrained { "constrained optimum" } else { "optimum" };
    #[cfg(feature = "figures")]
    if formats.contains("figures") {
        let sub = dir.join("figures");
        fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
        for o in minimised(first.objectives()) {
            let line = |f: &dyn Fn(&OptimumRow) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
                laws.iter()
                    .map(|&law| {
                        let pts = maps
                            .iter()
                            .filter_map(|m| {
                                rows(m)
                                    .find(|r| r.control == law && r.objective.name == o.name)
                                    .map(|r| (m.mps * 3.6, f(r)))
                            })
                            .collect();
                        (law.name().to_string(), pts)
                    })
                    .collect()
            };
            let panels = [
                Panel {
                    label: format!("{} ({})", o.name, o.unit),
                    log: false,
                    lines: line(&|r| r.value.value),
                },
                Panel { label: "k_s (N/m)".into(), log: true, lines: line(&|r| r.k_s) },
                Panel { label: "c_s (N·s/m)".into(), log: true, lines: line(&|r| r.c_s) },
            ];
            let title = format!(
                "{} at each law's {which} against speed{}",
                o.name,
                if constrained { format!(" ({})", constraints.describe()) } else { String::new() }
            );
            let stem = format!("optimum_vs_speed_{}", o.name);
            figures::lines(&title, "speed (km/h)", &panels, &sub, &stem, config.dpi)
                .map_err(|e| io_err(&sub, e))?;
            files.extend(["png", "svg"].map(|e| format!("figures/{stem}.{e}")));
        }
    }

    if summary {
        let mut md = String::new();
        let _ = writeln!(md, "# ridemap speed sweep — summary\n");
        let _ = writeln!(
            md,
            "Road: {} at {} speeds; each speed's maps in its own directory ({}). {}Values ± one \
         standard error over runs; the roads of every speed are drawn from the same seeds.\n",
            first.spec.road.name(),
            maps.len(),
            maps.iter().map(|m| format!("`{}/`", m.dir)).collect::<Vec<_>>().join(", "),
            if constrained {
                format!("Optima within the constraints {}. ", constraints.describe())
            } else {
                String::new()
            }
        );
        for o in minimised(first.objectives()) {
            let _ = writeln!(
                md,
                "\n## {} ({}) at each law's {which}, (k_s N/m, c_s N·s/m)\n",
                o.name, o.unit
            );
            let names: Vec<&str> = laws.iter().map(|l| l.name()).collect();
            let _ = writeln!(md, "| speed | {} |", names.join(" | "));
            let _ = writeln!(md, "|---|{}", "---|".repeat(laws.len()));
            for m in maps {
                let rs: Vec<&OptimumRow> = rows(m).collect();
                let cells: Vec<String> =
                    laws.iter()
                        .map(|&law| {
                            rs.iter()
                                .find(|r| r.control == law && r.objective.name == o.name)
                                .map_or("no feasible cell".to_string(), |r| {
                                    let label = if o.name == ACC_W_RMS.name {
                                        format!(", {}", comfort(r.value.value))
                                    } else {
                                        String::new()
                                    };
                                    format!(
                                        "{} ± {} at ({}, {}){label}",
                                        sig(r.value.value, 4),
                                        sig(r.value.se, 2),
                                        sig(r.k_s, 4),
                                        sig(r.c_s, 4)
                                    )
                                })
                        })
                        .collect();
                let kmh = (m.mps * 3.6 * 100.0).round() / 100.0;
                let _ = writeln!(md, "| {kmh} km/h | {} |", cells.join(" | "));
            }
        }
        if constrained {
            let _ = writeln!(
                md,
                "\nTravel figures are {TRAVEL_SIGMAS} × travel_rms against the working space; each \
             speed's summary.md has the design figures at every optimum."
            );
        }
        let path = dir.join("summary.md");
        fs::write(&path, md).map_err(|e| io_err(&path, e))?;
        files.push("summary.md".into());
    }

    // The sweep's own files by format (each speed's manifest lists its map's).
    let (figs, tables): (Vec<&String>, Vec<&String>) =
        files.iter().partition(|f| f.starts_with("figures/"));
    let mut by_format = serde_json::Map::new();
    for (format, of) in [("summary", tables), ("figures", figs)] {
        if !of.is_empty() {
            by_format.insert(format.into(), json!(of));
        }
    }
    by_format.insert(crate::map::MANIFEST.into(), json!(["manifest.json"]));
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "provenance": provenance.json(),
        "config": config,
        "speeds": maps.iter().map(|m| json!({"m_s": m.mps, "label": m.label, "dir": m.dir})).collect::<Vec<_>>(),
        "formats": by_format,
    });
    let path = dir.join("manifest.json");
    fs::write(&path, serde_json::to_string_pretty(&manifest).expect("JSON of plain data"))
        .map_err(|e| io_err(&path, e))?;
    files.push("manifest.json".into());
    Ok(files)
}
