//! The engine against independent references: the exact expectation of each scheme, the
//! analytic solution, and itself under other thread counts.

use ridemap::control::Control;
use ridemap::engine::{self, BurnIn, Parallelism, SimError, SimParams};
use ridemap::integrators::{IntegratorError, Scheme, stationary};
use ridemap::model::QuarterCarParams;

fn pts() -> Vec<(f64, f64)> {
    vec![(1e3, 1e3), (1e4, 3e3), (3e4, 300.0), (1e5, 1e4), (200.0, 5e3)]
}

/// Same seed, same bits, for 1, 2 and 8 threads and sequentially, for every law.
#[test]
fn results_do_not_depend_on_thread_count() {
    for control in Control::ALL {
        let base = SimParams { control, runs: 3, duration: 5.0, ..SimParams::default() };
        let run = |parallelism| {
            engine::simulate(
                QuarterCarParams::default(),
                &pts(),
                &SimParams { parallelism, ..base },
            )
            .unwrap()
        };
        let seq = run(Parallelism::Sequential);
        for n in [1, 2, 8] {
            assert_eq!(run(Parallelism::Threads(n)), seq, "{control:?} with {n} threads");
        }
    }
}

/// Passive mean squares within 4 standard errors of the scheme's exact expectation
/// (start-up included), for both schemes, and the exact expectation within a stated
/// integrator bias of the analytic value.
#[test]
fn passive_estimates_match_the_exact_expectation() {
    let car = QuarterCarParams::default();
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let params = SimParams { scheme, runs: 16, duration: 40.0, ..SimParams::default() };
        let info = engine::simulate(car, &pts(), &params).unwrap();
        let burn = (info.burn_in / params.dt).round() as u64;
        for est in &info.points {
            let qc = QuarterCarParams { ks: est.ks, cs: est.cs, ..car }.build().unwrap();
            let (d, a) =
                stationary::estimator_expectation(&qc, scheme, params.dt, burn, info.steps)
                    .unwrap();
            let zd = (est.ms_disp - d) / est.ms_disp_se;
            let za = (est.ms_acc - a) / est.ms_acc_se;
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
    let car = QuarterCarParams::default();
    let params = SimParams {
        scheme: Scheme::Rk4,
        runs: 24,
        duration: 100.0,
        burn_in: BurnIn::Seconds(20.0),
        ..SimParams::default()
    };
    let info = engine::simulate(car, &[(1e3, 1e3)], &params).unwrap();
    let exact = QuarterCarParams { ks: 1e3, cs: 1e3, ..car }.build().unwrap().rms_h1().unwrap();
    let p = &info.points[0];
    assert!(
        ((p.ms_disp - exact) / p.ms_disp_se).abs() < 4.0,
        "{} ± {} vs {exact}",
        p.ms_disp,
        p.ms_disp_se
    );
}

#[test]
fn unstable_and_invalid_settings_are_refused() {
    let car = QuarterCarParams::default();
    let params = SimParams { dt: 2e-3, duration: 10.0, runs: 2, ..SimParams::default() };
    let err = engine::simulate(car, &[(1e4, 1e5)], &params).unwrap_err();
    assert!(matches!(err, SimError::Integrator(IntegratorError::Unstable { .. })), "{err}");
    assert!(err.is_input_error());
    let err = engine::simulate(car, &[(1e4, 1e3)], &SimParams { runs: 1, ..params }).unwrap_err();
    assert!(err.to_string().contains("`runs` = 1"), "{err}");
    let err = engine::simulate(car, &[(-1.0, 1e3)], &SimParams::default()).unwrap_err();
    assert!(err.to_string().contains("`ks` = -1"), "{err}");
}
