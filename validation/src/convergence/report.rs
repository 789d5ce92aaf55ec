//! The study's outputs: Markdown tables laid out like the study's (runs × duration) with
//! its values beside ours, and CSV of every cell.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use super::stats::{self, Cell, Cheapest, Reduction, Z95};
use super::{CONTROLS, Estimator, Study, metric_named, series};
use crate::normality::LillieforsNull;

/// Seed of the simulated Lilliefors null (apart from the roads' seeds by design: any
/// fixed value would do).
const NULL_SEED: u64 = 0x1111_ef05;

/// The study's worst-point CV of RMS (%), passive damper: `(runs, duration, value)`.
const STUDY_PASSIVE: [(usize, f64, f64); 12] = [
    (3, 50.0, 33.67),
    (3, 150.0, 17.43),
    (3, 600.0, 13.02),
    (7, 50.0, 24.09),
    (7, 150.0, 20.69),
    (7, 600.0, 8.07),
    (11, 50.0, 27.22),
    (11, 150.0, 18.13),
    (11, 600.0, 7.53),
    (20, 50.0, 23.11),
    (20, 150.0, 18.24),
    (20, 600.0, 7.71),
];

/// The study's semi-active values, 7 runs: `(law, duration, value)`.
const STUDY_SEMI: [(&str, f64, f64); 3] =
    [("groundhook", 600.0, 18.14), ("skyhook", 600.0, 8.14), ("groundhook", 1200.0, 11.30)];

fn study_value(control: &str, runs: usize, duration: f64) -> Option<f64> {
    if control == "passive" {
        STUDY_PASSIVE.iter().find(|s| s.0 == runs && s.1 == duration).map(|s| s.2)
    } else {
        STUDY_SEMI.iter().find(|s| s.0 == control && runs == 7 && s.1 == duration).map(|s| s.2)
    }
}

/// What the snapshot test pins: the tables' numbers, for the tables' run counts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Snapshot {
    /// Burn-in, s.
    pub burn_in_s: f64,
    /// Worst-point cells of the tables.
    pub cells: Vec<SnapshotCell>,
    /// Variance reduction at the tables' run counts.
    pub reductions: Vec<Reduction>,
    /// The cheapest settings.
    pub cheapest: Vec<Cheapest>,
}

/// One table cell, as pinned.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SnapshotCell {
    /// `law/estimator/metric`.
    pub series: String,
    /// Runs.
    pub runs: usize,
    /// Duration, s.
    pub duration_s: f64,
    /// Worst-point CV, %.
    pub worst_cv_pct: f64,
    /// The worst point.
    pub worst_point: String,
    /// Lilliefors p at the worst point.
    pub ks_p: Option<f64>,
}

fn exp10(v: f64) -> String {
    format!("1e{}", v.log10().round() as i32)
}

fn point(c: &Cell) -> String {
    format!("({}, {})", exp10(c.worst_k_s), exp10(c.worst_c_s))
}

fn dur(d: f64) -> String {
    format!("{d} s")
}

/// Writes `tables.md`, `cells.csv`, `reductions.csv` and `cheapest.csv` into `dir`, and
/// returns what the snapshot test pins.
///
/// # Errors
/// When a file cannot be written.
pub fn write_outputs(study: &Study, dir: &Path) -> Result<Snapshot> {
    let pr = &study.protocol;
    let null = LillieforsNull::simulate(pr.reps, pr.null_sims, NULL_SEED);
    let cells = stats::cells(study, &null);
    let reductions = stats::reductions(study);
    let cheapest = stats::cheapest(study, &cells, &reductions);
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let csv =
        |name: &str, rows: &dyn Fn(&mut csv::Writer<std::fs::File>) -> Result<()>| -> Result<()> {
            let path = dir.join(name);
            let mut w = csv::Writer::from_path(&path)
                .with_context(|| format!("writing {}", path.display()))?;
            rows(&mut w)?;
            w.flush()?;
            Ok(())
        };
    csv("cells.csv", &|w| cells.iter().try_for_each(|r| w.serialize(r).map_err(Into::into)))?;
    csv("reductions.csv", &|w| {
        reductions.iter().try_for_each(|r| w.serialize(r).map_err(Into::into))
    })?;
    csv("cheapest.csv", &|w| cheapest.iter().try_for_each(|r| w.serialize(r).map_err(Into::into)))?;
    let md = tables(study, &cells, &reductions, &cheapest);
    let path = dir.join("tables.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    let in_tables = |n: usize| pr.runs.contains(&n);
    Ok(Snapshot {
        burn_in_s: study.burn_in,
        cells: cells
            .iter()
            .filter(|c| in_tables(c.runs))
            .map(|c| SnapshotCell {
                series: format!("{}/{}/{}", c.control, c.estimator, c.metric),
                runs: c.runs,
                duration_s: c.duration_s,
                worst_cv_pct: c.worst_cv_pct,
                worst_point: point(c),
                ks_p: c.ks_p,
            })
            .collect(),
        reductions: reductions.into_iter().filter(|r| in_tables(r.runs)).collect(),
        cheapest,
    })
}

fn find<'a>(
    cells: &'a [Cell],
    control: &str,
    est: &str,
    metric: &str,
    n: usize,
    d: f64,
) -> &'a Cell {
    cells
        .iter()
        .find(|c| {
            c.control == control
                && c.estimator == est
                && c.metric == metric
                && c.runs == n
                && c.duration_s == d
        })
        .expect("every cell was computed")
}

/// A runs × duration table laid out like the study's, `f(runs, duration)` per cell.
fn grid(s: &mut String, pr: &super::Protocol, f: impl Fn(usize, f64) -> String) {
    let header: Vec<String> = pr.durations.iter().map(|&d| dur(d)).collect();
    let _ = writeln!(s, "| runs \\ duration | {} |", header.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(pr.durations.len()));
    for &n in &pr.runs {
        let row: Vec<String> = pr.durations.iter().map(|&d| f(n, d)).collect();
        let _ = writeln!(s, "| {n} | {} |", row.join(" | "));
    }
}

fn tables(
    study: &Study,
    cells: &[Cell],
    reductions: &[Reduction],
    cheapest: &[Cheapest],
) -> String {
    let pr = &study.protocol;
    let mut s = String::new();
    let threads = rayon::current_num_threads();
    let _ = writeln!(
        s,
        "# Convergence study ({}: `cargo xtask convergence{}`)\n",
        pr.name,
        if pr.name == "quick" { " --quick" } else { "" }
    );
    let _ = writeln!(
        s,
        "The study's nine points (k_s, c_s each in {{1e3, 1e4, 1e5}}), **R = {} independent repetitions** of every \
         cell, forward Euler at dt = 1e-4 s, roads shared by the nine points and the three laws within a \
         repetition (seed {}). Every record follows a burn-in of {} s. One pass of {} runs × {} s per repetition \
         gives every cell by nested prefixes (see validation/README.md). Simulation and estimation took \
         **{:.0} s** on {threads} threads.\n",
        pr.reps,
        pr.seed,
        study.burn_in,
        pr.max_runs(),
        pr.durations.last().expect("durations"),
        study.seconds,
    );
    let _ = writeln!(
        s,
        "**CV** = sd / mean of the R estimates, in %, at the worst of the nine points (for `peak_hz`, points \
         whose exact peak is at 0 Hz are left out). The 95 % interval's relative half-width is {Z95:.2} × CV, \
         so the study's target of 20 % is CV < {:.2} % and 5 % is CV < {:.2} %. Normality: Kolmogorov–Smirnov \
         against the normal fitted to the same R values, p-value Lilliefors-corrected by {} simulated normal \
         samples of {}. The study's values are in brackets where it reported one (its RMS, shown \
         beside every estimator's `rms_h1`, and the time domain's `ms_disp`).\n",
        20.0 / Z95,
        5.0 / Z95,
        pr.null_sims,
        pr.reps
    );
    // Headline.
    let (hn, hd) = (7, 600.0);
    if pr.runs.contains(&hn) && pr.durations.contains(&hd) {
        let _ = writeln!(s, "## Headline: passive damper, 7 runs × 600 s (the study's choice)\n");
        let _ = writeln!(
            s,
            "| estimator | metric | worst-point CV | worst point | Lilliefors p | bias at that point vs the scheme's exact value | study |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for &(e, m) in series() {
            let c = find(cells, "passive", e.name(), m.name(), hn, hd);
            let study = if m.estimates_rms_h1() { "8.07 % (RMS)" } else { "—" };
            let _ = writeln!(
                s,
                "| {} | `{}` | {:.2} % | {} | {} | {} | {study} |",
                e.name(),
                m.name(),
                c.worst_cv_pct,
                point(c),
                c.ks_p.map_or("—".into(), |p| format!("{p:.3}")),
                c.bias_pct.map_or("—".into(), |b| format!("{b:+.2} %"))
            );
        }
        let _ = writeln!(
            s,
            "\n`ms_disp` from the time domain estimates `rms_h1` too for the linear passive car (they are \
             equal, MISSION §3).\n"
        );
    }
    // Cheapest.
    let _ = writeln!(s, "## Cheapest settings\n");
    let _ = writeln!(
        s,
        "The least simulated time (runs × duration, burn-in excluded, at least 2 runs so that a standard \
         error exists) over the simulated run counts 2…{} and durations whose worst-point 95 % half-width is \
         under the target, against the study's choice (7 × 600 s; 7 × 1200 s for Groundhook). `rms_h1` is the \
         study's criterion (`ms_disp` for the time-domain estimator); `rms_h1+roadhold` asks it of both \
         map objectives (`peak_hz` is left out: where a response is flat or has two peaks of nearly one \
         height, which one is higher is a coin toss, so its spread says little about the estimator). Extrapolated rows (no simulated setting reached the target) scale the longest \
         setting's CV as 1/√(runs · duration).\n",
        pr.max_runs()
    );
    let _ = writeln!(
        s,
        "| law | estimator | method | criterion | target | setting | simulated | half-width | saving vs study |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for c in cheapest {
        let setting = match (c.runs, c.duration_s, c.extrapolated) {
            (Some(n), Some(d), _) => format!("{n} × {d} s"),
            (_, _, true) => "beyond the protocol (extrapolated)".into(),
            _ => "not reached; heavy-tailed (not normal), no extrapolation".into(),
        };
        let or_dash = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("—".into(), f);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} % | {setting} | {} | {} | {} |",
            c.control,
            c.estimator,
            c.method,
            c.criterion,
            c.target_pct,
            or_dash(c.simulated_s, &|v| format!("{v:.0} s")),
            or_dash(c.half_width_pct, &|v| format!("{v:.2} %")),
            or_dash(c.saving_pct, &|v| format!("{v:+.1} %"))
        );
    }
    // Variance reduction.
    let _ = writeln!(s, "\n## Variance reduction (semi-active laws)\n");
    let _ = writeln!(
        s,
        "Worst-point CV of the semi-active estimate: plain; **paired** over common random numbers, \
         `exact_passive · semi / passive` with the passive car on the same roads; and the **control \
         variate** `semi − β (passive − exact_passive)`, β = cov/var over the other repetitions. \
         `exact_passive` is the passive scheme's exact answer (its band-limited `∫|H1|²`, the peaks of its \
         frequency response, the exact expectation of the time-domain estimator); for the paper estimator \
         it is not that estimator's expectation (its smoothing and magnitude averaging bias it), so there \
         the reduced estimates inherit β × the paper's passive bias. Factor = plain CV / reduced CV at \
         the worst points; in brackets the median over the nine points of each point's own factor.\n"
    );
    // Which method is better, over every semi-active cell of the two estimators whose
    // estimates are normal (the paper estimator's heavy tails make any CV ratio noise).
    let pooled = |f: &dyn Fn(&Reduction) -> f64| {
        let v: Vec<f64> = reductions
            .iter()
            .filter(|r| {
                r.estimator != Estimator::Paper.name()
                    && !metric_named(r.metric).is_peak_hz()
                    && r.runs >= 2
            })
            .map(f)
            .filter(|v| v.is_finite())
            .collect();
        let n = v.len();
        (stats::median(v), n)
    };
    let (wp, cells_n) = pooled(&|r| r.factor_paired);
    let (wc, _) = pooled(&|r| r.factor_control_variate);
    let (mp, _) = pooled(&|r| r.median_factor_paired);
    let (mc, _) = pooled(&|r| r.median_factor_control_variate);
    let _ = writeln!(
        s,
        "Over all {cells_n} semi-active cells (runs 2…{}, every duration) of `welch` and `time-domain` for \
         `rms_h1`, `roadhold`, `ms_disp`: median factor at the worst point **paired {wp:.2}, control \
         variate {wc:.2}**; median over cells of the per-point median factor **paired {mp:.2}, control \
         variate {mc:.2}**. `ridemap map --variance-reduction control-variate` offers the control \
         variate.\n",
        pr.max_runs()
    );
    let _ = writeln!(
        s,
        "| law | estimator | metric | runs × duration | plain | paired | factor (median) | control variate | factor (median) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in reductions.iter().filter(|r| r.runs == 7 && pr.runs.contains(&7)) {
        let _ = writeln!(
            s,
            "| {} | {} | `{}` | {} × {} s | {:.2} % | {:.2} % | {:.2} ({:.2}) | {:.2} % | {:.2} ({:.2}) |",
            r.control,
            r.estimator,
            r.metric,
            r.runs,
            r.duration_s,
            r.cv_plain_pct,
            r.cv_paired_pct,
            r.factor_paired,
            r.median_factor_paired,
            r.cv_control_variate_pct,
            r.factor_control_variate,
            r.median_factor_control_variate
        );
    }
    // Per-law tables.
    for control in CONTROLS {
        let control = control.name();
        let _ = writeln!(s, "\n## {control}\n");
        for &(e, m) in series() {
            let _ = writeln!(s, "### {control} — {} — `{}`: worst-point CV\n", e.name(), m.name());
            let cell = |n: usize, d: f64| find(cells, control, e.name(), m.name(), n, d);
            grid(&mut s, pr, |n, d| {
                let ours = format!("{:.2} %", cell(n, d).worst_cv_pct);
                match study_value(control, n, d).filter(|_| m.estimates_rms_h1()) {
                    Some(v) => format!("{ours} [{v:.2} %]"),
                    None => ours,
                }
            });
            let _ = writeln!(
                s,
                "\nWorst point (k_s, c_s) and Lilliefors p; points of 9 non-normal at 5 %:\n"
            );
            grid(&mut s, pr, |n, d| {
                let c = cell(n, d);
                let p = c.ks_p.map_or("—".into(), |p| format!("{p:.2}"));
                format!("{} p {p}; {}", point(c), c.points_non_normal_5pct)
            });
            let _ = writeln!(s);
        }
    }
    s
}
