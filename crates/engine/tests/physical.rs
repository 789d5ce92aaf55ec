//! The physical ride study through the engine (MISSION §10): a reduced map on an ISO 8608
//! class C road at 80 km/h, its passive estimates against the exact values (the Lyapunov
//! equation of the car, the road filter and the Wk filter) for every objective, Euler and
//! RK4; the semi-active laws and the control variate on the same roads; the same bits
//! whatever the threads and whether the cells are a map or `simulate` points.

use std::sync::Arc;

use ridemap_engine::control::Control;
use ridemap_engine::integrators::Scheme;
use ridemap_engine::objectives::{LIFT_OFF, PHYSICAL, SAG, TRAVEL_RMS, TYRE_LOAD_RMS, lift_off};
use ridemap_engine::optima::{Constraints, optima};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::roads::Iso8608Road;
use ridemap_engine::{
    LawRun, MapResult, MapSpec, Parallelism, SimParams, VarianceReduction, evaluate, simulate,
};

/// Two by two passenger-car cells, class C at 80 km/h with the default cut-off.
fn spec(laws: &[Control], scheme: Scheme, runs: usize, duration: f64) -> MapSpec {
    MapSpec {
        grid: Grid {
            ks: LogAxis::new(1.5e4, 3e4, 2).unwrap(),
            cs: LogAxis::new(1000.0, 2500.0, 2).unwrap(),
        },
        laws: laws.iter().map(|&law| LawRun { law, duration }).collect(),
        runs,
        scheme,
        road: Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap()),
        ..MapSpec::default()
    }
}

fn run(s: &MapSpec) -> MapResult {
    evaluate(s, |_| {}, &|_| {}).unwrap()
}

/// Every passive estimate within 3 standard errors of the exact continuous value, for
/// Euler and RK4 at dt = 1e-4 s (their biases there, predicted by the schemes' exact
/// expectations, are far below a standard error; the records' smoothing and the digital
/// Wk filter's warping are below 0.2 % in the band where a_w lives). Twenty runs, so that
/// the estimated standard error is itself good to about 16 %.
#[test]
fn passive_estimates_match_the_exact_values() {
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let r = run(&spec(&[Control::Passive], scheme, 20, 30.0));
        let m = &r.maps[0];
        assert_eq!((m.max_hz, m.resolution_hz), (None, None));
        for (cell, exact) in m.cells.iter().zip(&r.exact) {
            assert_eq!(cell.coherence, None);
            for &o in &PHYSICAL {
                let (e, x) = (cell.get(o), exact[o]);
                if o.name == SAG.name {
                    assert_eq!((e.value, e.se), (x, 0.0));
                    continue;
                }
                if o.name == LIFT_OFF.name {
                    // A steep function of the tyre load (≈ 27 % per 1 % here): its error is
                    // the tyre load's, tested below; its delta-method standard error,
                    // evaluated at the estimate, is too lopsided for a z-score.
                    assert_eq!(e.value, lift_off(cell.get(&TYRE_LOAD_RMS).value));
                    continue;
                }
                let z = (e.value - x) / e.se;
                eprintln!("{scheme} ({}, {}) {}: z = {z:+.2}", cell.ks, cell.cs, o.name);
                assert!(
                    z.abs() <= 3.0,
                    "{scheme} ({}, {}) {}: {} ± {} against exact {x} (z = {z:.2})",
                    cell.ks,
                    cell.cs,
                    o.name,
                    e.value,
                    e.se
                );
            }
        }
    }
}

/// Roads of another waviness (`w = 1.5` with the cut-off, `w = 3` without: a bank of
/// first-order states), passive RK4 at dt = 1e-4 s: every estimate within 3 standard
/// errors of the exact value. (RK4, because the rougher `w = 1.5` road raises Euler's bias
/// at this dt to +0.47 % in acc_rms and +0.34 % in tyre_load_rms, as the scheme's exact
/// stationary values predict: two of this test's standard errors. RK4's are 4e-5 and
/// 1.0e-3, the latter the held road samples' own, a third of a standard error.)
#[test]
fn bank_roads_estimates_match_the_exact_values() {
    for (w, nc) in [(1.5, 0.011), (3.0, 0.0)] {
        let mut s = spec(&[Control::Passive], Scheme::Rk4, 20, 30.0);
        s.road = Arc::new(Iso8608Road::custom(2.56e-4, w, 80.0 / 3.6, nc).unwrap());
        let r = run(&s);
        for (cell, exact) in r.maps[0].cells.iter().zip(&r.exact) {
            for &o in PHYSICAL.iter().filter(|o| o.name != SAG.name && o.name != LIFT_OFF.name) {
                let (e, x) = (cell.get(o), exact[o]);
                let z = (e.value - x) / e.se;
                eprintln!("w {w} ({}, {}) {}: z = {z:+.2}", cell.ks, cell.cs, o.name);
                assert!(
                    z.abs() <= 3.0,
                    "w {w} ({}, {}) {}: {} ± {} vs {x}",
                    cell.ks,
                    cell.cs,
                    o.name,
                    e.value,
                    e.se
                );
            }
        }
    }
}

/// Semi-active maps on the same roads; with the control variate the kernel-read
/// objectives are corrected (their standard errors shrink, as the passive errors they
/// subtract are most of theirs) and the weighted acceleration is left as estimated.
#[test]
fn semi_active_maps_and_the_control_variate() {
    let laws = [Control::Passive, Control::Skyhook, Control::Groundhook];
    let plain = run(&spec(&laws, Scheme::Euler, 6, 20.0));
    let cv = run(&MapSpec {
        variance_reduction: VarianceReduction::ControlVariate,
        ..spec(&laws, Scheme::Euler, 6, 20.0)
    });
    for (a, b) in plain.maps.iter().zip(&cv.maps).filter(|(m, _)| m.control.is_semi_active()) {
        let mut ratios = Vec::new();
        for (x, y) in a.cells.iter().zip(&b.cells) {
            for &o in &PHYSICAL {
                let (e, c) = (x.get(o), y.get(o));
                assert!(e.value.is_finite() && e.se.is_finite(), "{} {}", a.control, o.name);
                if o.control_variate() {
                    ratios.push(c.se / e.se);
                    // The corrected value agrees with the plain one within their errors.
                    let z = (c.value - e.value) / e.se;
                    assert!(z.abs() < 4.0, "{} {}: {z}", a.control, o.name);
                } else if o.name != "lift_off" {
                    assert_eq!(c, e, "{} {} untouched", a.control, o.name);
                }
            }
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        assert!(median < 1.0, "{}: median se ratio {median}", a.control);
    }
}

/// The constrained optima lie in the feasible cells and are reported beside the others.
#[test]
fn constrained_optima_are_feasible() {
    let mut s = spec(&[Control::Passive, Control::Skyhook], Scheme::Euler, 3, 15.0);
    // A working space between the cells' 3σ travels, so that some cells are feasible and
    // some are not.
    let r0 = run(&s);
    let mut travel: Vec<f64> =
        r0.maps[0].cells.iter().map(|c| 3.0 * c.get(&TRAVEL_RMS).value).collect();
    travel.sort_by(f64::total_cmp);
    s.constraints =
        Constraints { max_travel: Some(0.5 * (travel[1] + travel[2])), ..Default::default() };
    let r = run(&s);
    let rows = optima(&r);
    assert!(rows.iter().any(|r| r.constrained) && rows.iter().any(|r| !r.constrained));
    for row in rows.iter().filter(|r| r.constrained) {
        let m = r.maps.iter().find(|m| m.control == row.control).unwrap();
        let cell = m.cells.iter().find(|c| c.ks == row.k_s && c.cs == row.c_s).unwrap();
        assert!(s.constraints.feasible(cell), "{row:?}");
    }
}

/// The same bits on one thread and on two, and a map cell equals the same point simulated
/// alone.
#[test]
fn same_bits_whatever_the_threads_and_the_batch() {
    let one = run(&MapSpec {
        parallelism: Parallelism::Threads(1),
        ..spec(&[Control::Skyhook], Scheme::Euler, 2, 12.0)
    });
    let two = run(&MapSpec {
        parallelism: Parallelism::Threads(2),
        ..spec(&[Control::Skyhook], Scheme::Euler, 2, 12.0)
    });
    for (a, b) in one.maps[0].cells.iter().zip(&two.maps[0].cells) {
        assert_eq!(a, b);
    }
    let s = spec(&[Control::Skyhook], Scheme::Euler, 2, 12.0);
    let params = SimParams { duration: 12.0, ..s.sim_params(s.laws[0]) };
    let cell = &one.maps[0].cells[3];
    let alone = simulate(s.vehicle, &[(cell.ks, cell.cs)], &params).unwrap();
    for &o in &PHYSICAL {
        assert_eq!(alone.points[0].get(o), Some(cell.get(o)), "{}", o.name);
    }
}
