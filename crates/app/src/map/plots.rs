//! `figures` (with the `figures` feature): a map's figures as PNG and SVG — the Pareto
//! fronts (`figures/pareto`), every drawn objective's heat map and surface per law, the
//! passive car's exact ones beside its numerical ones and their relative difference, and
//! a precision map's simulated time per cell. Every number drawn is the product's.

use std::fs;
use std::path::Path;

use ridemap_engine::control::Control;
use ridemap_engine::{MapResult, SimError};

use crate::format::sig;
use crate::map::figures::{self, Figure};
use crate::map::product::{Analysis, MapProduct, cell_runs, precision_plan};
use crate::map::write::{Writer, Wrote, io_err};

/// The figures, PNG and SVG.
#[derive(Debug, Clone, Copy)]
pub struct Figures;

impl Writer for Figures {
    fn name(&self) -> &'static str {
        "figures"
    }
    fn describe(&self) -> &'static str {
        "figures/, PNG and SVG heat maps, surfaces and the Pareto fronts"
    }
    fn reads_analysis(&self) -> bool {
        true
    }
    fn write(&self, p: &MapProduct, dir: &Path, _: &[Wrote]) -> Result<Vec<String>, SimError> {
        let dpi = p.config.dpi;
        pareto_figure(p.result, p.analysis()?, dpi, dir)?;
        let mut files: Vec<String> = ["png", "svg"].map(|e| format!("figures/pareto.{e}")).to_vec();
        files.extend(write_figures(p.result, dpi, dir)?);
        Ok(files)
    }
}

/// figures/pareto.{png,svg}: the fronts of pareto.csv.
fn pareto_figure(result: &MapResult, a: &Analysis, dpi: u32, dir: &Path) -> Result<(), SimError> {
    let (c, r) = a.pair;
    let fronts = &a.fronts;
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

/// The heat maps and surfaces of every objective.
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
