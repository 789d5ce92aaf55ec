//! The validation harness's command line: `analytic` (the time-domain simulation against
//! the exact analytic solution) lives here; the other studies in the library. Run them
//! through `cargo xtask` (`validate-analytic`, `validate-map`, `rk4-dt`, `convergence`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use ridemap_engine::exact::scheme_expectation;
use ridemap_engine::integrators::Scheme;
use ridemap_engine::objectives::{MS_ACC, MS_DISP};
use ridemap_engine::plan::Planner;
use ridemap_engine::study::NINE_POINTS;
use ridemap_engine::{Parallelism, SimParams, Vehicle, simulate};

use ridemap_validation::{convergence, map_accuracy, rk4_dt};

/// Largest |z| accepted without an explanation.
const Z_LIMIT: f64 = 4.0;

struct Settings {
    runs: usize,
    duration: f64,
    csv: &'static str,
}

const QUICK: Settings = Settings { runs: 24, duration: 60.0, csv: "analytic-quick.csv" };
const FULL: Settings = Settings { runs: 40, duration: 600.0, csv: "analytic.csv" };

/// The study's nine points and a 5 × 5 log grid over [1e2, 1e5]².
fn points() -> Vec<(&'static str, f64, f64)> {
    let mut v: Vec<_> = NINE_POINTS.iter().map(|&(ks, cs)| ("study", ks, cs)).collect();
    let axis: Vec<f64> = (0..5).map(|i| 10f64.powf(2.0 + 0.75 * i as f64)).collect();
    for &ks in &axis {
        for &cs in &axis {
            v.push(("grid", ks, cs));
        }
    }
    v
}

#[derive(serde::Serialize)]
struct Row {
    set: &'static str,
    scheme: &'static str,
    quantity: &'static str,
    k_s: f64,
    c_s: f64,
    exact: f64,
    estimate: f64,
    se: f64,
    z: f64,
    rel_bias: f64,
    scheme_expected: f64,
    scheme_rel_bias: f64,
    z_scheme: f64,
    verdict: String,
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<bool> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut quick = false;
    let mut parallelism = Parallelism::Global;
    let mut out_dir = PathBuf::from("validation");
    let mut it = args.iter();
    let study = match it.next().map(String::as_str) {
        Some(s @ ("analytic" | "map-accuracy" | "rk4-dt" | "convergence")) => s.to_string(),
        other => bail!(
            "usage: ridemap-validation analytic|map-accuracy|rk4-dt|convergence [--quick] [--out DIR] [--threads N] (got {other:?})"
        ),
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--quick" => quick = true,
            "--out" => out_dir = it.next().context("--out needs a directory")?.into(),
            "--threads" => {
                let n = it.next().context("--threads needs a number")?;
                let n =
                    n.parse().with_context(|| format!("`threads` = {n} is not a whole number"))?;
                parallelism = Parallelism::Threads(n);
            }
            _ => bail!("unknown argument `{a}`: expected --quick, --out DIR or --threads N"),
        }
    }
    if study == "map-accuracy" {
        return map_accuracy::run(quick, &out_dir, parallelism);
    }
    if study == "rk4-dt" {
        return rk4_dt::run(quick, &out_dir);
    }
    if study == "convergence" {
        let protocol =
            if quick { convergence::Protocol::quick() } else { convergence::Protocol::full() };
        let dir = out_dir.join(if quick { "convergence/quick" } else { "convergence" });
        let (study, _) = parallelism.install(|| convergence::run_and_write(&protocol, &dir))??;
        println!(
            "convergence ({}): {} repetitions in {:.0} s; wrote tables.md, cells.csv, reductions.csv, cheapest.csv to {}",
            protocol.name,
            protocol.reps,
            study.seconds,
            dir.display()
        );
        return Ok(true);
    }
    let s = if quick { &QUICK } else { &FULL };
    let pts = points();
    let grid: Vec<(f64, f64)> = pts.iter().map(|p| (p.1, p.2)).collect();
    let car = Vehicle::default();
    println!(
        "validate-analytic{}: passive damper, {} points, {} runs × {} s per scheme at dt = 1e-4 s, seed 1",
        if quick { " --quick" } else { "" },
        pts.len(),
        s.runs,
        s.duration
    );
    println!(
        "Mean squares per unit one-sided road PSD (ms_disp in rad/s, ms_acc in rad/s⁵); z = \
         (estimate − exact) / se;\nz_scheme compares with the exact expectation of the \
         discretised scheme (discrete Lyapunov, start-up included).\n"
    );
    let mut rows = Vec::new();
    let mut ok = true;
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let params = SimParams {
            scheme,
            runs: s.runs,
            duration: s.duration,
            parallelism,
            ..SimParams::default()
        };
        let t0 = Instant::now();
        let info = simulate(car, &grid, &params)?;
        let secs = t0.elapsed().as_secs_f64();
        let outputs = Planner::new(&*params.road).estimator().outputs();
        let burn_steps = info.burn_steps;
        println!(
            "{scheme}: {:.1} s wall, burn-in {} s, {} accumulated steps per run",
            secs, info.burn_in, info.steps
        );
        for (p, est) in pts.iter().zip(&info.points) {
            let qc = car.at(p.1, p.2).build()?;
            let exact = qc.mean_squares()?;
            let expected = scheme_expectation(
                &qc,
                scheme,
                params.dt,
                &*params.road,
                outputs,
                burn_steps,
                info.steps,
            )?;
            let (disp, acc) = (
                est.get(&MS_DISP).expect("a time-domain objective"),
                est.get(&MS_ACC).expect("a time-domain objective"),
            );
            let at = |o: &ridemap_engine::objectives::Objective| {
                expected[o.output().and_then(|q| q.index()).expect("an accumulated output")]
                    .expect("stationary on the white road")
            };
            for (quantity, ex, sch, e, se) in [
                ("ms_disp", exact.0, at(&MS_DISP), disp.value, disp.se),
                ("ms_acc", exact.1, at(&MS_ACC), acc.value, acc.se),
            ] {
                let z = (e - ex) / se;
                let z_scheme = (e - sch) / se;
                let scheme_rel_bias = sch / ex - 1.0;
                let verdict = if z.abs() <= Z_LIMIT {
                    "ok".to_string()
                } else if z_scheme.abs() <= Z_LIMIT {
                    format!("bias of {scheme} explains it ({:+.2} %)", 100.0 * scheme_rel_bias)
                } else {
                    ok = false;
                    "FAIL".to_string()
                };
                rows.push(Row {
                    set: p.0,
                    scheme: scheme.name(),
                    quantity,
                    k_s: p.1,
                    c_s: p.2,
                    exact: ex,
                    estimate: e,
                    se,
                    z,
                    rel_bias: e / ex - 1.0,
                    scheme_expected: sch,
                    scheme_rel_bias,
                    z_scheme,
                    verdict,
                });
            }
        }
    }
    println!();
    print_table(&rows);
    std::fs::create_dir_all(&out_dir)?;
    let path = out_dir.join(s.csv);
    let mut w =
        csv::Writer::from_path(&path).with_context(|| format!("writing {}", path.display()))?;
    for r in &rows {
        w.serialize(r)?;
    }
    w.flush()?;
    let worst = rows.iter().map(|r| r.z_scheme.abs()).fold(0.0, f64::max);
    let biased: Vec<&Row> = rows.iter().filter(|r| r.verdict.starts_with("bias")).collect();
    println!("\nwrote {}", path.display());
    println!("largest |z_scheme| = {worst:.2} over {} comparisons", rows.len());
    for r in &biased {
        println!(
            "integrator bias: {} {} at k_s = {:.4e}, c_s = {:.4e}: {:+.3} % measured, {:+.3} % predicted",
            r.scheme,
            r.quantity,
            r.k_s,
            r.c_s,
            100.0 * r.rel_bias,
            100.0 * r.scheme_rel_bias
        );
    }
    println!("{}", if ok { "validate-analytic: PASS" } else { "validate-analytic: FAIL" });
    Ok(ok)
}

fn print_table(rows: &[Row]) {
    println!(
        "{:<6} {:<6} {:<8} {:>10} {:>10} {:>14} {:>14} {:>12} {:>7} {:>9} {:>9} {:>8}  verdict",
        "set",
        "scheme",
        "quantity",
        "k_s",
        "c_s",
        "exact",
        "estimate",
        "se",
        "z",
        "rel_bias",
        "sch_bias",
        "z_sch"
    );
    for r in rows {
        println!(
            "{:<6} {:<6} {:<8} {:>10.4e} {:>10.4e} {:>14.6e} {:>14.6e} {:>12.4e} {:>7.2} {:>8.3}% {:>8.3}% {:>8.2}  {}",
            r.set,
            r.scheme,
            r.quantity,
            r.k_s,
            r.c_s,
            r.exact,
            r.estimate,
            r.se,
            r.z,
            100.0 * r.rel_bias,
            100.0 * r.scheme_rel_bias,
            r.z_scheme,
            r.verdict
        );
    }
}
