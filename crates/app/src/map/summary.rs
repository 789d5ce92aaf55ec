//! `summary`: a map's optima and what is computed from them, as tables — `optimum.csv`
//! (each law's best cell of each minimised objective, against the passive car),
//! `refined.csv` (the refined optima beside those cells), `pareto.csv` (the fronts of
//! comfort against road holding) and `summary.md` (the settings, one line per law, the
//! optima tables, the comfort table and the active reference). Every number is the
//! product's: nothing is computed here.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use ridemap_engine::control::Control;
use ridemap_engine::objectives::{ACC_W_RMS, LIFT_OFF, Objective, SAG, TRAVEL_RMS, TYRE_LOAD_RMS};
use ridemap_engine::optima::{OptimumRow, TRAVEL_SIGMAS, minimised};
use ridemap_engine::optimize::Termination;
use ridemap_engine::refine::RefinedRow;
use ridemap_engine::{ControllerMap, MapResult, SimError};

use crate::format::sig;
use crate::map::product::{
    Active, Analysis, MapProduct, WhiteRow, cell_at, cell_runs, comfort_row, precision_plan,
};
use crate::map::write::{Writer, Wrote, io_err};

/// The optima's tables: `optimum.csv`, `refined.csv`, `pareto.csv`, `summary.md`.
#[derive(Debug, Clone, Copy)]
pub struct Summary;

impl Writer for Summary {
    fn name(&self) -> &'static str {
        "summary"
    }
    fn describe(&self) -> &'static str {
        "optimum.csv, refined.csv, pareto.csv and summary.md, the optima and fronts"
    }
    fn reads_analysis(&self) -> bool {
        true
    }
    fn write(&self, p: &MapProduct, dir: &Path, _: &[Wrote]) -> Result<Vec<String>, SimError> {
        let a = p.analysis()?;
        write_optimum(&a.optima, dir)?;
        write_refined(&a.refined, dir)?;
        write_fronts(a, dir)?;
        let path = dir.join("summary.md");
        fs::write(&path, summary(p, a)).map_err(|e| io_err(&path, e))?;
        Ok(["optimum.csv", "refined.csv", "pareto.csv", "summary.md"].map(String::from).to_vec())
    }
}

/// optimum.csv: each law's best cell of each minimised objective, against the passive car.
fn write_optimum(rows: &[OptimumRow], dir: &Path) -> Result<(), SimError> {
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
    for r in rows {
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
    Ok(())
}

/// pareto.csv: every law's front of comfort against road holding (from its cells, or
/// simulated), and the passive car's exact front refined between its optima.
fn write_fronts(a: &Analysis, dir: &Path) -> Result<(), SimError> {
    let (c, r) = a.pair;
    let fronts = &a.fronts;
    let path = dir.join("pareto.csv");
    let mut text =
        format!("controller,exact,refined,k_s,c_s,{0},{0}_se,{1},{1}_se", c.name, r.name);
    if a.travel {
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
    fs::write(&path, text).map_err(|e| io_err(&path, e))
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
pub(crate) fn summary(p: &MapProduct, a: &Analysis) -> String {
    let (result, rows) = (p.result, &a.optima[..]);
    let spec = &result.spec;
    let set = result.objectives();
    let (ks, cs) = (&spec.grid.ks, &spec.grid.cs);
    let objectives: Vec<&str> = minimised(set).map(|o| o.name).collect();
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
        let exact = a.exact_optima(constrained);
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
    tables(&mut md, false, (!p.spectral).then_some("Unconstrained"));
    if !spec.constraints.is_empty() {
        let _ = writeln!(
            md,
            "\n## Constraints: {} (feasible cells judged on each law's own estimates; the exact \
             passive row on its exact values)",
            spec.constraints.describe()
        );
        tables(&mut md, true, Some("Constrained"));
    }
    if a.comfort {
        comfort_table(&mut md, result, rows);
    }
    active_table(&mut md, result, &a.active);
    refined_table(&mut md, result, &a.refined);
    md
}

/// The ideal active suspension (`active-lqr`, exact) as the upper reference: at each law's
/// (constrained) comfort optimum's `k_s`, the LQR car's cost `J` beside the law's own, and
/// its a_w, travel and tyre load; on the white displacement road, where `J` is infinite, at
/// each law's `rms_h1` optimum's `k_s`, the LQR car's exact study objectives.
fn active_table(md: &mut String, result: &MapResult, active: &Active) {
    let _ = writeln!(md, "\n## Reference: the ideal active suspension (active-lqr, exact)\n");
    let rows = match active {
        Active::White(rows) => {
            white_active_table(md, rows);
            return;
        }
        Active::Lqr(rows) => rows,
    };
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
    for row in rows {
        let lqr = &row.lqr;
        let _ = writeln!(
            md,
            "| {} | {} | {} ± {} | {} | {} | {} | {} | {} | {} |",
            row.control,
            sig(row.k_s, 4),
            sig(row.j.value, 4),
            sig(row.j.se, 2),
            row.j_exact.map_or("—".to_string(), |j| sig(j, 4)),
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
fn white_active_table(md: &mut String, rows: &[WhiteRow]) {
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
    for row in rows {
        let lqr = &row.lqr;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            row.control,
            sig(row.k_s, 4),
            pm(row.rms_h1.value, row.rms_h1.se),
            sig(lqr.rms_h1, 4),
            pm(row.ms_acc.value, row.ms_acc.se),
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
