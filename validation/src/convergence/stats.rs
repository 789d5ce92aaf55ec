//! From the repetitions' estimates to the study's tables: worst-point coefficients of
//! variation, normality, variance reduction and the cheapest settings.

use super::{CONTROLS, Study, estimators, metric_named, points, series};
use crate::normality::LillieforsNull;

/// z of a two-sided 95 % normal interval: the interval's relative half-width is
/// `Z95 · CV` (the study's criterion; the normality test says when to trust it).
pub const Z95: f64 = 1.959_963_984_540_054;

/// One (controller, estimator, metric, runs, duration) cell.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Cell {
    /// Damper law.
    pub control: &'static str,
    /// Estimator.
    pub estimator: &'static str,
    /// Metric.
    pub metric: &'static str,
    /// Runs per estimate.
    pub runs: usize,
    /// Simulated time per run after the burn-in, s.
    pub duration_s: f64,
    /// Coefficient of variation (sd / mean over the repetitions) at the worst point, %.
    pub worst_cv_pct: f64,
    /// The worst point's k_s, N/m.
    pub worst_k_s: f64,
    /// The worst point's c_s, N·s/m.
    pub worst_c_s: f64,
    /// Mean of the estimates at the worst point (the metric's unit).
    pub worst_mean: f64,
    /// The passive scheme's exact answer at the worst point (passive only).
    pub exact: Option<f64>,
    /// (mean − exact) / exact at the worst point, % (passive only).
    pub bias_pct: Option<f64>,
    /// Kolmogorov–Smirnov distance of the worst point's estimates from their fitted normal.
    pub ks_statistic: Option<f64>,
    /// Its Lilliefors-corrected p-value.
    pub ks_p: Option<f64>,
    /// Points (of those with spread) rejected as non-normal at the 5 % level.
    pub points_non_normal_5pct: usize,
}

/// Coefficients of variation of a semi-active cell with and without variance reduction.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Reduction {
    /// Damper law (semi-active).
    pub control: &'static str,
    /// Estimator.
    pub estimator: &'static str,
    /// Metric.
    pub metric: &'static str,
    /// Runs per estimate.
    pub runs: usize,
    /// Simulated time per run after the burn-in, s.
    pub duration_s: f64,
    /// Worst-point CV of the plain estimate, %.
    pub cv_plain_pct: f64,
    /// Worst-point CV of the paired (common-random-number) ratio estimate
    /// `exact_passive · semi / passive`, %.
    pub cv_paired_pct: f64,
    /// Worst-point CV of the control-variate estimate
    /// `semi − β (passive − exact_passive)`, β leave-one-out over the repetitions, %.
    pub cv_control_variate_pct: f64,
    /// `cv_plain / cv_paired` at the worst points.
    pub factor_paired: f64,
    /// `cv_plain / cv_control_variate` at the worst points.
    pub factor_control_variate: f64,
    /// Median over the nine points of each point's `cv_plain / cv_paired`.
    pub median_factor_paired: f64,
    /// Median over the nine points of each point's `cv_plain / cv_control_variate`.
    pub median_factor_control_variate: f64,
}

/// The cheapest setting that reaches a target.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Cheapest {
    /// Damper law.
    pub control: &'static str,
    /// Estimator.
    pub estimator: &'static str,
    /// `plain`, `paired` or `control-variate`.
    pub method: &'static str,
    /// `rms_h1` (`ms_disp` for the time-domain estimator) or `rms_h1+roadhold`, the two
    /// objectives of the maps (what the estimator gives of them).
    pub criterion: &'static str,
    /// Target relative half-width of the 95 % interval, %.
    pub target_pct: f64,
    /// Runs, when a simulated setting reaches the target.
    pub runs: Option<usize>,
    /// Duration per run, s, when a simulated setting reaches the target.
    pub duration_s: Option<f64>,
    /// Simulated time runs × duration, s (burn-in excluded); extrapolated when no
    /// simulated setting reaches the target, and none when the plain estimates at the
    /// longest setting fail the heavy-tail screen (Lilliefors p < 0.01 at a worst point:
    /// the CV need not fall as 1/√time).
    pub simulated_s: Option<f64>,
    /// The 95 % half-width reached, % (the target when extrapolated).
    pub half_width_pct: Option<f64>,
    /// Whether `simulated_s` is extrapolated from the longest setting with
    /// CV ∝ 1/√(runs · duration).
    pub extrapolated: bool,
    /// The study's choice for this law, s (7 × 600 s; 7 × 1200 s for Groundhook).
    pub study_s: f64,
    /// 1 − simulated / study, %.
    pub saving_pct: Option<f64>,
}

/// The median (the mean of the two middle values for an even count); NaN when empty.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

struct Moments {
    mean: f64,
    sd: f64,
}

fn moments(x: &[f64]) -> Moments {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    Moments { mean, sd }
}

fn cv(x: &[f64]) -> f64 {
    let m = moments(x);
    m.sd / m.mean.abs()
}

/// Whether point `p` counts for series `s`: a peak frequency whose exact value is 0 Hz
/// (a response largest at w = 0) has no meaningful relative spread.
fn counts(study: &Study, s: usize, d: usize, p: usize) -> bool {
    !series()[s].1.is_peak_hz() || study.exact(s, d, p) > 0.0
}

/// Worst point of `f(point)` (a CV) over the counted points: `(value, point)`.
fn worst(study: &Study, s: usize, d: usize, f: impl Fn(usize) -> f64) -> (f64, usize) {
    (0..9)
        .filter(|&p| counts(study, s, d, p))
        .map(|p| (f(p), p))
        .filter(|(v, _)| v.is_finite())
        .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// Every cell, all run counts `1..=max` and all durations.
pub fn cells(study: &Study, null: &LillieforsNull) -> Vec<Cell> {
    let pr = &study.protocol;
    let pts = points();
    let mut out = Vec::new();
    for (c, control) in CONTROLS.iter().enumerate() {
        for (s, (est, metric)) in series().iter().enumerate() {
            for n in 1..=pr.max_runs() {
                for (d, &dur) in pr.durations.iter().enumerate() {
                    let (w, p) = worst(study, s, d, |p| cv(&study.sample(c, s, d, n, p)));
                    let x = study.sample(c, s, d, n, p);
                    let m = moments(&x);
                    let test = (m.sd > 0.0).then(|| null.test(&x));
                    let non_normal = (0..9)
                        .filter(|&q| counts(study, s, d, q))
                        .filter(|&q| {
                            let y = study.sample(c, s, d, n, q);
                            moments(&y).sd > 0.0 && null.test(&y).p_value < 0.05
                        })
                        .count();
                    let exact = (c == 0).then(|| study.exact(s, d, p));
                    out.push(Cell {
                        control: control.name(),
                        estimator: est.name(),
                        metric: metric.name(),
                        runs: n,
                        duration_s: dur,
                        worst_cv_pct: 100.0 * w,
                        worst_k_s: pts[p].0,
                        worst_c_s: pts[p].1,
                        worst_mean: m.mean,
                        exact,
                        bias_pct: exact.map(|e| 100.0 * (m.mean / e - 1.0)),
                        ks_statistic: test.map(|t| t.statistic),
                        ks_p: test.map(|t| t.p_value),
                        points_non_normal_5pct: non_normal,
                    });
                }
            }
        }
    }
    out
}

/// The paired ratio and control-variate estimates of semi-active controller `c` at one
/// point, from the repetitions of the semi-active and passive estimates.
fn reduced(x: &[f64], p: &[f64], exact: f64) -> (Vec<f64>, Vec<f64>) {
    let ratio = x.iter().zip(p).map(|(a, b)| exact * a / b).collect();
    let r = x.len();
    let (sx, sp) = (x.iter().sum::<f64>(), p.iter().sum::<f64>());
    let (sxp, spp) =
        (x.iter().zip(p).map(|(a, b)| a * b).sum::<f64>(), p.iter().map(|b| b * b).sum::<f64>());
    // β from the other repetitions, so that no estimate is corrected with its own noise.
    let cv = (0..r)
        .map(|i| {
            let m = (r - 1) as f64;
            let (mx, mp) = ((sx - x[i]) / m, (sp - p[i]) / m);
            let cov = (sxp - x[i] * p[i]) / m - mx * mp;
            let var = (spp - p[i] * p[i]) / m - mp * mp;
            let beta = if var > 0.0 { cov / var } else { 0.0 };
            x[i] - beta * (p[i] - exact)
        })
        .collect();
    (ratio, cv)
}

/// Variance reduction of every semi-active cell (all run counts and durations).
pub fn reductions(study: &Study) -> Vec<Reduction> {
    let pr = &study.protocol;
    let mut out = Vec::new();
    for (c, control) in CONTROLS.iter().enumerate().skip(1) {
        for (s, (est, metric)) in series().iter().enumerate() {
            for n in 1..=pr.max_runs() {
                for (d, &dur) in pr.durations.iter().enumerate() {
                    let per_point: Vec<[f64; 3]> = (0..9)
                        .map(|q| {
                            let x = study.sample(c, s, d, n, q);
                            let p = study.sample(0, s, d, n, q);
                            let (ratio, cvar) = reduced(&x, &p, study.exact(s, d, q));
                            [cv(&x), cv(&ratio), cv(&cvar)]
                        })
                        .collect();
                    let w = |k: usize| worst(study, s, d, |q| per_point[q][k]).0;
                    let (plain, paired, cvar) = (w(0), w(1), w(2));
                    let median = |k: usize| {
                        let f: Vec<f64> = (0..9)
                            .filter(|&q| counts(study, s, d, q))
                            .map(|q| per_point[q][0] / per_point[q][k])
                            .filter(|v| v.is_finite())
                            .collect();
                        median(f)
                    };
                    out.push(Reduction {
                        control: control.name(),
                        estimator: est.name(),
                        metric: metric.name(),
                        runs: n,
                        duration_s: dur,
                        cv_plain_pct: 100.0 * plain,
                        cv_paired_pct: 100.0 * paired,
                        cv_control_variate_pct: 100.0 * cvar,
                        factor_paired: plain / paired,
                        factor_control_variate: plain / cvar,
                        median_factor_paired: median(1),
                        median_factor_control_variate: median(2),
                    });
                }
            }
        }
    }
    out
}

/// The study's choice of simulated time per estimate for a law, s.
pub fn study_choice(control: &str) -> f64 {
    if control == "groundhook" { 7.0 * 1200.0 } else { 7.0 * 600.0 }
}

/// The cheapest settings (at least 2 runs, so that a standard error exists) reaching a
/// 95 % half-width of 20 % and 5 %, per law, estimator and method.
pub fn cheapest(study: &Study, cells: &[Cell], reductions: &[Reduction]) -> Vec<Cheapest> {
    let pr = &study.protocol;
    let mut out = Vec::new();
    for control in CONTROLS {
        let control = control.name();
        for est in estimators() {
            let methods: &[&'static str] = if control == "passive" {
                &["plain"]
            } else {
                &["plain", "paired", "control-variate"]
            };
            for &method in methods {
                for criterion in ["rms_h1", "rms_h1+roadhold"] {
                    // The worst CV over the criterion's metrics, per (runs, duration).
                    let worst_cv = |n: usize, dur: f64| -> f64 {
                        let mut w = 0.0f64;
                        for &(e, m) in series() {
                            let wanted = e == est
                                && match criterion {
                                    "rms_h1" => m.estimates_rms_h1(),
                                    _ => !m.is_peak_hz(),
                                };
                            if !wanted {
                                continue;
                            }
                            let v = if method == "plain" {
                                cells
                                    .iter()
                                    .find(|c| {
                                        c.control == control
                                            && c.estimator == e.name()
                                            && c.metric == m.name()
                                            && c.runs == n
                                            && c.duration_s == dur
                                    })
                                    .map(|c| c.worst_cv_pct)
                            } else {
                                reductions
                                    .iter()
                                    .find(|r| {
                                        r.control == control
                                            && r.estimator == e.name()
                                            && r.metric == m.name()
                                            && r.runs == n
                                            && r.duration_s == dur
                                    })
                                    .map(|r| {
                                        if method == "paired" {
                                            r.cv_paired_pct
                                        } else {
                                            r.cv_control_variate_pct
                                        }
                                    })
                            };
                            w = w.max(v.expect("every cell was computed"));
                        }
                        w
                    };
                    for target in [20.0, 5.0] {
                        let mut best: Option<(usize, f64, f64)> = None;
                        for n in 2..=pr.max_runs() {
                            for &dur in &pr.durations {
                                let hw = Z95 * worst_cv(n, dur);
                                let cost = n as f64 * dur;
                                if hw < target && best.is_none_or(|b| cost < b.0 as f64 * b.1) {
                                    best = Some((n, dur, hw));
                                }
                            }
                        }
                        let study_s = study_choice(control);
                        let row = match best {
                            Some((n, dur, hw)) => Cheapest {
                                control,
                                estimator: est.name(),
                                method,
                                criterion,
                                target_pct: target,
                                runs: Some(n),
                                duration_s: Some(dur),
                                simulated_s: Some(n as f64 * dur),
                                half_width_pct: Some(hw),
                                extrapolated: false,
                                study_s,
                                saving_pct: Some(100.0 * (1.0 - n as f64 * dur / study_s)),
                            },
                            None => {
                                let (n, dur) = (pr.max_runs(), pr.max_duration());
                                let hw = Z95 * worst_cv(n, dur);
                                // Extrapolate only where the longest setting's plain
                                // estimates pass a heavy-tail screen at the worst point of
                                // each of the criterion's metrics: Lilliefors p ≥ 0.01
                                // (stricter than the tables' 5 % so that the one test in
                                // twenty a normal sample fails does not stop it).
                                let normal = cells.iter().all(|c| {
                                    !(c.control == control
                                        && c.estimator == est.name()
                                        && (criterion != "rms_h1"
                                            || metric_named(c.metric).estimates_rms_h1())
                                        && !metric_named(c.metric).is_peak_hz()
                                        && c.runs == n
                                        && c.duration_s == dur
                                        && c.ks_p.is_some_and(|p| p < 0.01))
                                });
                                let t = normal.then(|| n as f64 * dur * (hw / target).powi(2));
                                Cheapest {
                                    control,
                                    estimator: est.name(),
                                    method,
                                    criterion,
                                    target_pct: target,
                                    runs: None,
                                    duration_s: None,
                                    simulated_s: t,
                                    half_width_pct: normal.then_some(target),
                                    extrapolated: normal,
                                    study_s,
                                    saving_pct: t.map(|t| 100.0 * (1.0 - t / study_s)),
                                }
                            }
                        };
                        out.push(row);
                    }
                }
            }
        }
    }
    out
}
