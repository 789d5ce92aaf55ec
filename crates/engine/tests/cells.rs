//! Spectral objectives of passive cells against exact references: a reduced version of
//! the map's accuracy check (issue 3 item 5). The reference for each cell is the exact
//! answer *of the discretised scheme* (its frequency response and stationary mean
//! square), whose difference from the continuous analytic solution is the documented
//! integrator bias; both are printed.

use ridemap_engine::cells::CellsInfo;
use ridemap_engine::integrators::{Scheme, stationary};
use ridemap_engine::model::PeakSearch;
use ridemap_engine::objectives::{RMS_H1, ROADHOLD, ROADHOLD_HZ};
use ridemap_engine::simulate::estimate_cells;
use ridemap_engine::{Parallelism, SimParams, SpectralSpec, Vehicle};

#[test]
fn passive_spectral_objectives_match_the_exact_solution() {
    let car = Vehicle::default();
    let pts = [(1e2, 1e2), (1e2, 1e5), (1e3, 1e3), (1e4, 3e3), (1e5, 1e3), (1e5, 1e2), (1e5, 1e5)];
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let params = SimParams { scheme, runs: 3, duration: 1400.0, ..SimParams::default() };
        let spec = SpectralSpec::default();
        let info = estimate_cells(car, &pts, &params, &spec).unwrap();
        let search = PeakSearch { max_hz: info.max_hz, ..PeakSearch::default() };
        for c in &info.cells {
            let exact = car.at(c.ks, c.cs).build().unwrap();
            let (rms_est, road_est) = (c.get(&RMS_H1), c.get(&ROADHOLD));
            let rms = exact.rms_h1().unwrap();
            let road = exact.roadhold(&search);
            let w_max = 2.0 * std::f64::consts::PI * info.max_hz;
            // The estimator integrates up to the band edge: so does the reference
            // (Simpson over the scheme's exact response).
            let n = 200_000;
            let h = w_max / n as f64;
            let rms_scheme = (0..=n)
                .map(|i| {
                    let wt = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    let w = i as f64 * h;
                    wt * stationary::frequency_response(&exact, scheme, params.dt, w)[0].norm_sqr()
                })
                .sum::<f64>()
                * h
                / 3.0;
            let road_scheme = search.run(|w| {
                (stationary::frequency_response(&exact, scheme, params.dt, w)[1] - 1.0).norm()
            });
            let at = format!("{scheme} at (k_s, c_s) = ({}, {})", c.ks, c.cs);
            eprintln!(
                "{at}: rms_h1 {:.5} ± {:.1e} vs scheme {rms_scheme:.5} (exact {rms:.5}); \
                 roadhold {:.5} vs scheme {:.5} (exact {:.5}) at {:.3} Hz; coherence {:.5}",
                rms_est.value,
                rms_est.se,
                road_est.value,
                road_scheme.value,
                road.value,
                c.get(&ROADHOLD_HZ).value,
                c.coherence.unwrap()
            );
            // The Hann window's spectral kernel has variance Δf²/3: a resonance of
            // half-power width W loses β = (4/3)(Δf/W)² of its peak and of its share of
            // ∫|H|² to leading order; allow twice that for the higher orders.
            let width = search.half_power_width(
                |w| (stationary::frequency_response(&exact, scheme, params.dt, w)[1] - 1.0).norm(),
                road_scheme,
            );
            let beta = 4.0 / 3.0 * (info.resolution_hz / width).powi(2);
            let err = (rms_est.value - rms_scheme).abs();
            assert!(
                err < 3.0 * rms_est.se + 2.0 * beta * rms_scheme,
                "{at}: rms_h1 off by {err:e} (se {:e}, smoothing β {beta:e})",
                rms_est.se
            );
            assert!(
                (road_est.value / road_scheme.value - 1.0).abs() < 0.02 + 2.0 * beta,
                "{at}: roadhold"
            );
            // A flat peak fixes its value far better than its place: check that the
            // scheme's response at the estimated frequency is within 2 % of its peak.
            let w_est = 2.0 * std::f64::consts::PI * c.get(&ROADHOLD_HZ).value;
            let there =
                (stationary::frequency_response(&exact, scheme, params.dt, w_est)[1] - 1.0).norm();
            assert!(
                there / road_scheme.value > 0.98,
                "{at}: roadhold_hz {}",
                c.get(&ROADHOLD_HZ).value
            );
        }
    }
}

/// Same seed, same bits: the cell estimates (batches are sized by the thread count) do
/// not depend on it, for a semi-active law.
#[test]
fn cells_do_not_depend_on_thread_count() {
    use ridemap_engine::control::Control;
    let car = Vehicle::default();
    let pts: Vec<(f64, f64)> =
        (0..40).map(|i| (1e2 * 1.18f64.powi(i), 1e5 / 1.18f64.powi(i))).collect();
    let run = |n: usize| {
        let params = SimParams {
            control: Control::Skyhook,
            runs: 2,
            duration: 60.0,
            parallelism: Parallelism::Threads(n),
            ..SimParams::default()
        };
        estimate_cells(car, &pts, &params, &SpectralSpec::default()).unwrap()
    };
    // Everything but the timings.
    let bits =
        |i: CellsInfo| (i.cells, i.burn_in, i.max_hz, i.resolution_hz, i.burn_steps, i.steps);
    let one = bits(run(1));
    assert_eq!(bits(run(2)), one);
    assert_eq!(bits(run(8)), one);
}
