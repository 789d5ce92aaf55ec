//! `map-accuracy`: every passive cell of a response map against exact references.
//!
//! Each cell's estimates are compared with two exact answers: the continuous analytic
//! solution (what the user wants) and the exact answer *of the discretised scheme*
//! (what the simulation can reach): its frequency response for `roadhold` and the
//! band-limited `∫|H1|²`, and the exact expectation of the time-domain estimator for
//! `ms_disp`. The second comparison is the pass/fail test; the gap between the two is the
//! integrator's bias, reported per cell.
//!
//! Resolution: the Welch estimate is the response smoothed by the Hann window's spectral
//! kernel, whose variance is σ² = Δf²/3 (Δf the bin width). For a resonance of half-power
//! full width W this lowers the peak of |H|, and the resonance's share of ∫|H|², by
//! β = 4σ²/W² = (4/3)(Δf/W)² to leading order. Each cell's β is computed from the scheme's
//! own |H2 − 1| peak and allowed twice over (for the higher orders); cells with β > 1 %
//! are listed as resolution-limited.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use ridemap_engine::exact::scheme_expectation;
use ridemap_engine::integrators::Scheme;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::objectives::{MS_DISP, RMS_H1, ROADHOLD};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::plan::Planner;
use ridemap_engine::simulate::estimate_cells;
use ridemap_engine::{Parallelism, SimParams, SpectralSpec, Vehicle};

use crate::reference::SchemeReference;

#[derive(serde::Serialize)]
struct Row {
    k_s: f64,
    c_s: f64,
    ms_disp: f64,
    ms_disp_se: f64,
    ms_disp_expected: f64,
    ms_disp_exact: f64,
    z_ms_disp: f64,
    rms_h1: f64,
    rms_h1_se: f64,
    rms_h1_scheme_band: f64,
    rms_h1_exact: f64,
    smoothing_bias: f64,
    roadhold: f64,
    roadhold_scheme: f64,
    roadhold_exact: f64,
    ok: bool,
}

/// z-score limit. Every cell's se comes from 7 runs (6 degrees of freedom) and the grid
/// has many cells, so 3 is a loose screen only in combination with the per-cell verdicts
/// printed; the check uses Student's t at 6 dof, two-sided 1e-3: 5.96.
const Z: f64 = 5.96;

pub fn run(quick: bool, out_dir: &Path, parallelism: Parallelism) -> Result<bool> {
    // Per cell, both use the default map's settings; --quick only coarsens the grid.
    let (points, runs, duration) = if quick { (9, 7, 600.0) } else { (41, 7, 600.0) };
    let axis = LogAxis::new(1e2, 1e5, points)?;
    let grid = Grid { ks: axis, cs: axis };
    let cells = grid.cells();
    let car = Vehicle::default();
    let scheme = Scheme::Euler;
    let params = SimParams { scheme, runs, duration, parallelism, ..SimParams::default() };
    println!(
        "map-accuracy{}: passive, {points} × {points} grid over [1e2, 1e5]², {scheme} at dt = {} s, {runs} runs × {duration} s",
        if quick { " --quick" } else { "" },
        params.dt
    );
    let t0 = Instant::now();
    let info = estimate_cells(car, &cells, &params, &SpectralSpec::default())?;
    let secs = t0.elapsed().as_secs_f64();
    let outputs = Planner::new(&*params.road).estimator().outputs();
    let (burn_steps, steps) = (info.burn_steps, info.steps);
    let search = PeakSearch { max_hz: info.max_hz, ..PeakSearch::default() };
    let mut rows = Vec::with_capacity(cells.len());
    for c in &info.cells {
        let qc = car.at(c.ks, c.cs).build()?;
        let (rms_exact, _) = qc.mean_squares()?;
        let sums =
            scheme_expectation(&qc, scheme, params.dt, &*params.road, outputs, burn_steps, steps)?;
        let ms_expected = sums[MS_DISP.output().and_then(|o| o.index()).expect("accumulated")]
            .expect("x_s is stationary on the white road");
        let (ms, rms, road) = (c.get(&MS_DISP), c.get(&RMS_H1), c.get(&ROADHOLD));
        let reference = SchemeReference::new(&qc, scheme, params.dt, info.max_hz)?;
        let band = reference.band_rms_h1;
        let road_scheme = reference.roadhold;
        let road_exact = qc.roadhold(&search);
        let width = reference.roadhold_width_hz;
        let beta = 4.0 / 3.0 * (info.resolution_hz / width).powi(2);
        let z_ms = (ms.value - ms_expected) / ms.se;
        let ok = z_ms.abs() <= Z
            && (rms.value - band).abs() <= Z * rms.se + 2.0 * beta * band
            && (road.value / road_scheme.value - 1.0).abs() <= 0.02 + 2.0 * beta;
        rows.push(Row {
            k_s: c.ks,
            c_s: c.cs,
            ms_disp: ms.value,
            ms_disp_se: ms.se,
            ms_disp_expected: ms_expected,
            ms_disp_exact: rms_exact,
            z_ms_disp: z_ms,
            rms_h1: rms.value,
            rms_h1_se: rms.se,
            rms_h1_scheme_band: band,
            rms_h1_exact: rms_exact,
            smoothing_bias: beta,
            roadhold: road.value,
            roadhold_scheme: road_scheme.value,
            roadhold_exact: road_exact.value,
            ok,
        });
    }
    std::fs::create_dir_all(out_dir)?;
    let path = out_dir.join(if quick { "map-accuracy-quick.csv" } else { "map-accuracy.csv" });
    let mut w =
        csv::Writer::from_path(&path).with_context(|| format!("writing {}", path.display()))?;
    for r in &rows {
        w.serialize(r)?;
    }
    w.flush()?;
    let n = rows.len();
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.ok).collect();
    let max_by = |f: &dyn Fn(&Row) -> f64| rows.iter().map(f).fold(0.0f64, f64::max);
    println!(
        "simulation and spectra: {secs:.1} s wall; {} Hz band, {:.4} Hz bins",
        info.max_hz, info.resolution_hz
    );
    println!("against the scheme's exact answers (the test):");
    println!(
        "  max |z| of ms_disp against the estimator's exact expectation: {:.2}",
        max_by(&|r| r.z_ms_disp.abs())
    );
    let sharp: Vec<&Row> = rows.iter().filter(|r| r.smoothing_bias <= 0.01).collect();
    let max_in =
        |set: &[&Row], f: &dyn Fn(&Row) -> f64| set.iter().map(|r| f(r)).fold(0.0f64, f64::max);
    println!("  resolved cells (predicted window smoothing β ≤ 1 %): {} of {n}", sharp.len());
    println!(
        "    max |rms_h1 − band-limited scheme value| / se: {:.2}; max |roadhold / scheme − 1|: {:.3} %",
        max_in(&sharp, &|r| (r.rms_h1 - r.rms_h1_scheme_band).abs() / r.rms_h1_se),
        100.0 * max_in(&sharp, &|r| (r.roadhold / r.roadhold_scheme - 1.0).abs())
    );
    let limited: Vec<&Row> = rows.iter().filter(|r| r.smoothing_bias > 0.01).collect();
    println!(
        "  resolution-limited cells (β > 1 %, a resonance narrower than 11.5 bins): {}",
        limited.len()
    );
    for r in limited.iter().filter(|r| r.smoothing_bias > 0.02).take(12) {
        println!(
            "    (k_s, c_s) = ({:.4e}, {:.4e}): roadhold {:+.2} % (predicted −{:.2} %), rms_h1 {:+.2} %",
            r.k_s,
            r.c_s,
            100.0 * (r.roadhold / r.roadhold_scheme - 1.0),
            100.0 * r.smoothing_bias,
            100.0 * (r.rms_h1 / r.rms_h1_scheme_band - 1.0)
        );
    }
    println!("against the continuous analytic solution (includes Euler's bias at this dt):");
    println!(
        "  max |ms_disp / exact − 1|: {:.2} %",
        100.0 * max_by(&|r| (r.ms_disp / r.ms_disp_exact - 1.0).abs())
    );
    println!(
        "  max |rms_h1 / exact − 1|: {:.2} %",
        100.0 * max_by(&|r| (r.rms_h1 / r.rms_h1_exact - 1.0).abs())
    );
    println!(
        "  max |roadhold / exact − 1|: {:.2} %; cells within 2 %: {} of {n}",
        100.0 * max_by(&|r| (r.roadhold / r.roadhold_exact - 1.0).abs()),
        rows.iter().filter(|r| (r.roadhold / r.roadhold_exact - 1.0).abs() <= 0.02).count()
    );
    println!(
        "  of that, the scheme's own bias: max |roadhold_scheme / exact − 1| = {:.2} %",
        100.0 * max_by(&|r| (r.roadhold_scheme / r.roadhold_exact - 1.0).abs())
    );
    for r in failed.iter().take(10) {
        println!(
            "  FAIL at (k_s, c_s) = ({:.4e}, {:.4e}): z_ms_disp {:.2}, rms_h1 {} vs {} ± {}, roadhold {} vs {}",
            r.k_s,
            r.c_s,
            r.z_ms_disp,
            r.rms_h1,
            r.rms_h1_scheme_band,
            r.rms_h1_se,
            r.roadhold,
            r.roadhold_scheme
        );
    }
    println!("wrote {}", path.display());
    println!(
        "map-accuracy: {} ({} of {n} cells pass)",
        if failed.is_empty() { "PASS" } else { "FAIL" },
        n - failed.len()
    );
    Ok(failed.is_empty())
}
