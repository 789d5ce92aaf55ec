//! `rk4-dt`: the largest RK4 time step that is at least as accurate as the study's forward
//! Euler at dt = 1e-4 s against the analytic solution, over the default grid, with the
//! road's one-sided PSD held fixed (every figure here is per unit PSD).
//!
//! Everything is exact: each scheme's long-run mean squares come from its discrete
//! Lyapunov equation and its roadhold from its exact frequency response, so no noise
//! blurs the comparison. The accuracy of a scheme is the largest relative error over the
//! 41 × 41 grid of each of `ms_disp`, `ms_acc` and `roadhold`.

use std::path::Path;

use anyhow::Result;
use ridemap_engine::integrators::{Scheme, stability, stationary};
use ridemap_engine::model::{PeakSearch, QuarterCarParams};
use ridemap_engine::optimize::{Grid, LogAxis};

#[derive(serde::Serialize)]
struct Row {
    scheme: &'static str,
    dt: f64,
    max_rel_err_ms_disp: f64,
    max_rel_err_ms_acc: f64,
    max_rel_err_roadhold: f64,
    stable: bool,
}

fn errors(cells: &[(f64, f64)], scheme: Scheme, dt: f64) -> Result<Option<[f64; 3]>> {
    let search = PeakSearch { max_hz: 50.0, scan_points: 1500, ..PeakSearch::default() };
    let mut worst = [0.0f64; 3];
    for &(ks, cs) in cells {
        let car = QuarterCarParams { ks, cs, ..QuarterCarParams::default() }.build()?;
        if stability::spectral_radius(&car, scheme, dt)? >= 1.0 {
            return Ok(None);
        }
        let (d, a) = car.mean_squares()?;
        let (sd, sa) = stationary::mean_squares(&car, scheme, dt)?;
        let road = car.roadhold(&search).value;
        let sroad = search
            .run(|w| (stationary::frequency_response(&car, scheme, dt, w)[1] - 1.0).norm())
            .value;
        for (k, e) in [(sd / d - 1.0).abs(), (sa / a - 1.0).abs(), (sroad / road - 1.0).abs()]
            .into_iter()
            .enumerate()
        {
            worst[k] = worst[k].max(e);
        }
    }
    Ok(Some(worst))
}

pub fn run(quick: bool, out_dir: &Path) -> Result<bool> {
    let n = if quick { 9 } else { 41 };
    let axis = LogAxis::new(1e2, 1e5, n)?;
    let cells = Grid { ks: axis, cs: axis }.cells();
    println!(
        "rk4-dt{}: {n} × {n} grid; largest relative error over the grid against the analytic solution",
        if quick { " --quick" } else { "" }
    );
    let euler = errors(&cells, Scheme::Euler, 1e-4)?.expect("Euler is stable at 1e-4 on the grid");
    let mut rows = vec![Row {
        scheme: "euler",
        dt: 1e-4,
        max_rel_err_ms_disp: euler[0],
        max_rel_err_ms_acc: euler[1],
        max_rel_err_roadhold: euler[2],
        stable: true,
    }];
    let mut best = None;
    for dt in [1e-4, 1.5e-4, 2e-4, 2.5e-4, 3e-4, 3.5e-4, 4e-4, 5e-4, 6e-4] {
        let e = errors(&cells, Scheme::Rk4, dt)?;
        let stable = e.is_some();
        let e = e.unwrap_or([f64::INFINITY; 3]);
        if stable && e.iter().zip(&euler).all(|(r, eu)| r <= eu) {
            best = Some(dt);
        }
        rows.push(Row {
            scheme: "rk4",
            dt,
            max_rel_err_ms_disp: e[0],
            max_rel_err_ms_acc: e[1],
            max_rel_err_roadhold: e[2],
            stable,
        });
    }
    println!(
        "{:<6} {:>9} {:>12} {:>12} {:>12}",
        "scheme", "dt (s)", "ms_disp", "ms_acc", "roadhold"
    );
    for r in &rows {
        if r.stable {
            println!(
                "{:<6} {:>9.1e} {:>11.3}% {:>11.3}% {:>11.3}%",
                r.scheme,
                r.dt,
                100.0 * r.max_rel_err_ms_disp,
                100.0 * r.max_rel_err_ms_acc,
                100.0 * r.max_rel_err_roadhold
            );
        } else {
            println!("{:<6} {:>9.1e}  unstable somewhere on the grid", r.scheme, r.dt);
        }
    }
    std::fs::create_dir_all(out_dir)?;
    let path = out_dir.join(if quick { "rk4-dt-quick.csv" } else { "rk4-dt.csv" });
    let mut w = csv::Writer::from_path(&path)?;
    for r in &rows {
        w.serialize(r)?;
    }
    w.flush()?;
    match best {
        Some(dt) => println!(
            "largest RK4 dt at least as accurate as Euler at 1e-4 on every metric: {dt:e} s ({}× fewer steps)",
            dt / 1e-4
        ),
        None => println!("no RK4 dt in the sweep is at least as accurate as Euler at 1e-4"),
    }
    println!("wrote {}", path.display());
    Ok(true)
}
