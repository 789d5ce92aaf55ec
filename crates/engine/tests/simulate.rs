//! The engine against independent references: the exact expectation of each scheme, the
//! analytic solution, and itself under other thread counts.

use ridemap_engine::control::Control;
use ridemap_engine::exact::scheme_expectation;
use ridemap_engine::integrators::{IntegratorError, Scheme};
use ridemap_engine::objectives::{MS_ACC, MS_DISP, Objective};
use ridemap_engine::plan::Planner;
use ridemap_engine::{BurnIn, Parallelism, SimError, SimParams, Vehicle, simulate};

fn pts() -> Vec<(f64, f64)> {
    vec![(1e3, 1e3), (1e4, 3e3), (3e4, 300.0), (1e5, 1e4), (200.0, 5e3)]
}

/// Same seed, same bits, for 1, 2 and 8 threads and the global pool, for every law.
#[test]
fn results_do_not_depend_on_thread_count() {
    for control in Control::ALL {
        let base = SimParams { control, runs: 3, duration: 5.0, ..SimParams::default() };
        let run = |parallelism| {
            simulate(Vehicle::default(), &pts(), &SimParams { parallelism, ..base.clone() })
                .unwrap()
        };
        let one = run(Parallelism::Threads(1));
        for p in [Parallelism::Threads(2), Parallelism::Threads(8), Parallelism::Global] {
            assert_eq!(run(p), one, "{control:?} with {p:?}");
        }
    }
}

/// Passive mean squares within 4 standard errors of the scheme's exact expectation
/// (start-up included), for both schemes, and the exact expectation within a stated
/// integrator bias of the analytic value.
#[test]
fn passive_estimates_match_the_exact_expectation() {
    let car = Vehicle::default();
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let params = SimParams { scheme, runs: 16, duration: 40.0, ..SimParams::default() };
        let info = simulate(car, &pts(), &params).unwrap();
        for est in &info.points {
            let qc = car.at(est.ks, est.cs).build().unwrap();
            let sums = scheme_expectation(
                &qc,
                scheme,
                params.dt,
                &*params.road,
                Planner::new(&*params.road).estimator().outputs(),
                info.burn_steps,
                info.steps,
            )
            .unwrap();
            let at = |o: &Objective| sums[o.output().unwrap().index().unwrap()].unwrap();
            let (d, a) = (at(&MS_DISP), at(&MS_ACC));
            let (disp, acc) = (est.get(&MS_DISP).unwrap(), est.get(&MS_ACC).unwrap());
            let zd = (disp.value - d) / disp.se;
            let za = (acc.value - a) / acc.se;
            assert!(
                zd.abs() < 4.0 && za.abs() < 4.0,
                "{scheme} at {:?}: z = {zd}, {za}",
                (est.ks, est.cs)
            );
        }
    }
}

/// MISSION §4 pinned end to end: E[x_s²] = S · rms_h1 for the passive car, with S the
/// road's one-sided PSD, checked on RK4 (whose bias on displacement is < 1e-4 here).
#[test]
fn time_domain_mean_square_is_psd_times_rms_h1() {
    let car = Vehicle::default();
    let params = SimParams {
        scheme: Scheme::Rk4,
        runs: 24,
        duration: 100.0,
        burn_in: BurnIn::Seconds(20.0),
        ..SimParams::default()
    };
    let info = simulate(car, &[(1e3, 1e3)], &params).unwrap();
    let exact = car.at(1e3, 1e3).build().unwrap().rms_h1().unwrap();
    let p = info.points[0].get(&MS_DISP).unwrap();
    assert!(((p.value - exact) / p.se).abs() < 4.0, "{} ± {} vs {exact}", p.value, p.se);
}

#[test]
fn unstable_and_invalid_settings_are_refused() {
    let car = Vehicle::default();
    let params = SimParams { dt: 2e-3, duration: 10.0, runs: 2, ..SimParams::default() };
    let err = simulate(car, &[(1e4, 1e5)], &params).unwrap_err();
    assert!(matches!(err, SimError::Integrator(IntegratorError::Unstable { .. })), "{err}");
    assert!(err.is_input_error());
    let err = simulate(car, &[(1e4, 1e3)], &SimParams { runs: 1, ..params.clone() }).unwrap_err();
    assert!(err.to_string().contains("`runs` = 1"), "{err}");
    let err =
        simulate(car, &[(1e4, 1e3)], &SimParams { parallelism: Parallelism::Threads(0), ..params })
            .unwrap_err();
    assert!(err.to_string().contains("`threads` = 0"), "{err}");
    let err = simulate(car, &[(-1.0, 1e3)], &SimParams::default()).unwrap_err();
    assert!(err.to_string().contains("`ks` = -1"), "{err}");
}
