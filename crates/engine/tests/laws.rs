//! The laws past the study (MISSION §11) through the engine: `hybrid` at α = 1 and 0 is
//! Skyhook and Groundhook, bit for bit, in a whole map; the switch laws map and sit where
//! their forces say against the continuous ones.

use ridemap_engine::control::{Bounds, Control};
use ridemap_engine::objectives::{RMS_H1, ROADHOLD};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::{LawRun, MapResult, MapSpec, evaluate};

fn map(laws: &[Control], bounds: Bounds) -> MapResult {
    let spec = MapSpec {
        grid: Grid {
            ks: LogAxis::new(3e3, 3e4, 3).unwrap(),
            cs: LogAxis::new(300.0, 3000.0, 3).unwrap(),
        },
        laws: laws.iter().map(|&law| LawRun { law, duration: 30.0 }).collect(),
        runs: 3,
        bounds,
        ..MapSpec::default()
    };
    evaluate(&spec, |_| {}, &|_| {}).unwrap()
}

/// `hybrid` with α = 1 is Skyhook's map and with α = 0 Groundhook's, every objective and
/// every run, bit for bit.
#[test]
fn hybrid_ends_are_skyhook_and_groundhook() {
    for (alpha, law) in [(1.0, Control::Skyhook), (0.0, Control::Groundhook)] {
        let b = Bounds::default().with_alpha(alpha).unwrap();
        let r = map(&[law, Control::Hybrid], b);
        let (a, h) = (&r.maps[0], &r.maps[1]);
        assert_eq!(h.control, Control::Hybrid);
        for (x, y) in a.cells.iter().zip(&h.cells) {
            assert_eq!(x.objectives, y.objectives, "α = {alpha} against {law}");
        }
    }
}

/// The switch laws map every cell; at a floor of 1 (floor = ceiling = 1) every semi-active
/// law is the passive damper, so their maps equal the passive map's values; at the
/// study's bounds the switch forms differ from the continuous ones.
#[test]
fn switch_laws_map_and_reduce_to_passive() {
    let laws = [
        Control::Passive,
        Control::SkyhookOnOff,
        Control::GroundhookOnOff,
        Control::Hybrid,
        Control::Add,
        Control::ClippedLqr,
    ];
    let r = map(&laws, Bounds::new(1.0, 1.0).unwrap());
    for m in &r.maps[1..] {
        for (p, c) in r.maps[0].cells.iter().zip(&m.cells) {
            for o in [&RMS_H1, &ROADHOLD] {
                let (a, b) = (p.get(o).value, c.get(o).value);
                assert!((a / b - 1.0).abs() < 1e-12, "{} {}: {a} vs {b}", m.control, o.name);
            }
        }
    }
    let r = map(&[Control::Skyhook, Control::SkyhookOnOff], Bounds::default());
    let differ = r.maps[0]
        .cells
        .iter()
        .zip(&r.maps[1].cells)
        .any(|(a, b)| a.get(&RMS_H1).value != b.get(&RMS_H1).value);
    assert!(differ);
}

/// `runs` runs × 30 s of RK4 at one point on `road`.
fn simulate_rk4(
    law: Control,
    runs: usize,
    road: std::sync::Arc<dyn ridemap_engine::roads::RoadModel>,
    point: (f64, f64),
) -> ridemap_engine::SimInfo {
    use ridemap_engine::integrators::Scheme;
    use ridemap_engine::{SimParams, Vehicle, simulate};
    let params = SimParams {
        control: law,
        runs,
        duration: 30.0,
        scheme: Scheme::Rk4,
        road,
        ..SimParams::default()
    };
    simulate(Vehicle::default(), &[point], &params).unwrap()
}

/// `active-lqr` (exact) is no worse than any semi-active law on its own quadratic cost
/// `J = E[a_s²] + E[(k_t (x_u − z)/M_s)²] + E[(k_s (x_s − x_u)/M_s)²]` at the same point:
/// each law's `J` from its simulated per-run mean squares (class C at 80 km/h, 10 runs ×
/// 30 s, RK4) lies more than 3 standard errors above the LQR's.
#[test]
fn active_lqr_is_no_worse_than_any_semi_active_law() {
    use ridemap_engine::exact::{active_cost, active_lqr};
    use ridemap_engine::mean_se;
    use ridemap_engine::model::QuarterCar;
    use ridemap_engine::objectives::{ACC_RMS, TRAVEL_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::roads::Iso8608Road;
    use std::sync::Arc;
    let road = Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap());
    for (ks, cs) in [(2e4, 1500.0), (1e4, 600.0)] {
        let car = QuarterCar::new(ks, cs).unwrap();
        let lqr = active_lqr(&car, &*road).unwrap();
        let scale = car.kt() / ((car.ms() + car.mu()) * 9.81);
        for law in Control::ALL.into_iter().filter(|l| l.is_semi_active()).chain([Control::Passive])
        {
            let info = simulate_rk4(law, 10, road.clone(), (ks, cs));
            let e = &info.points[0].estimates;
            let per = |o| e[o].as_ref().unwrap().per_run.clone();
            let (acc, tyre, travel) = (per(&ACC_RMS), per(&TYRE_LOAD_RMS), per(&TRAVEL_RMS));
            let j: Vec<f64> = (0..acc.len())
                .map(|r| {
                    active_cost(&car, acc[r].powi(2), (tyre[r] / scale).powi(2), travel[r].powi(2))
                })
                .collect();
            let (m, se) = mean_se(j.iter().copied());
            eprintln!(
                "({ks}, {cs}) {law}: J = {m:.4} ± {se:.4} against active-lqr {:.4} (m/s²)²",
                lqr.cost
            );
            assert!(m - 3.0 * se > lqr.cost, "{law}: {m} ± {se} vs {}", lqr.cost);
        }
    }
}

/// The simulated `active-lqr` law (the kernel's feedback with the engine's gains) has the
/// exact closed loop's values (Lyapunov, `exact::active_lqr`): on class C at 80 km/h with
/// the cut-off (the law reads the road state `z`) and without (velocity-white), 20 runs ×
/// 30 s of RK4, every objective within 3.5 standard errors (16 comparisons). The held road
/// samples bias RK4 by about 1e-3, a tenth of a standard error here.
#[test]
fn simulated_active_lqr_has_its_exact_values() {
    use ridemap_engine::exact::active_lqr;
    use ridemap_engine::model::QuarterCar;
    use ridemap_engine::objectives::{ACC_RMS, ACC_W_RMS, TRAVEL_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::roads::Iso8608Road;
    use std::sync::Arc;
    let mut worst = 0.0f64;
    for cutoff in [0.011, 0.0] {
        let road = Arc::new(Iso8608Road::class('C', 80.0 / 3.6, cutoff).unwrap());
        for (ks, cs) in [(2e4, 1500.0), (1e4, 600.0)] {
            let lqr = active_lqr(&QuarterCar::new(ks, cs).unwrap(), &*road).unwrap();
            let info = simulate_rk4(Control::ActiveLqr, 20, road.clone(), (ks, cs));
            let e = &info.points[0].estimates;
            for (o, exact) in [
                (&ACC_RMS, lqr.acc_rms),
                (&ACC_W_RMS, lqr.acc_w_rms),
                (&TRAVEL_RMS, lqr.travel_rms),
                (&TYRE_LOAD_RMS, lqr.tyre_load_rms),
            ] {
                let est = e[o].as_ref().unwrap();
                let z = (est.value - exact) / est.se;
                eprintln!(
                    "cut-off {cutoff}, ({ks}, {cs}) {}: {} ± {} against {exact}: z = {z:+.2}",
                    o.name, est.value, est.se
                );
                assert!(z.abs() < 3.5, "cut-off {cutoff} ({ks}, {cs}) {}: z = {z}", o.name);
                worst = worst.max(z.abs());
            }
        }
    }
    eprintln!("worst |z| = {worst:.2}");
}

/// On the study's white displacement road the simulated `active-lqr` law has its exact
/// values too (`exact::active_white`: the LQR gains without the tyre's `E[z²]`, which read
/// no white sample): the time-domain `ms_disp` and `ms_acc` of 20 runs × 30 s of RK4
/// within 3.5 standard errors, at two points.
#[test]
fn simulated_active_lqr_on_the_white_road() {
    use ridemap_engine::exact::active_white;
    use ridemap_engine::model::{PeakSearch, QuarterCar};
    use ridemap_engine::objectives::{MS_ACC, MS_DISP};
    use ridemap_engine::roads::WhiteRoad;
    let road = std::sync::Arc::new(WhiteRoad::new(0.01).unwrap());
    for (ks, cs) in [(2e4, 1500.0), (1e4, 600.0)] {
        let exact =
            active_white(&QuarterCar::new(ks, cs).unwrap(), &PeakSearch::default()).unwrap();
        let info = simulate_rk4(Control::ActiveLqr, 20, road.clone(), (ks, cs));
        let e = &info.points[0].estimates;
        for (o, want) in [(&MS_DISP, exact.rms_h1), (&MS_ACC, exact.ms_acc)] {
            let est = e[o].as_ref().unwrap();
            let z = (est.value - want) / est.se;
            eprintln!(
                "({ks}, {cs}) {}: {} ± {} against {want}: z = {z:+.2}",
                o.name, est.value, est.se
            );
            assert!(z.abs() < 3.5, "({ks}, {cs}) {}: z = {z}", o.name);
        }
    }
}
