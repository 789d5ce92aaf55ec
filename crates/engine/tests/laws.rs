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

/// `active-lqr` (exact) is no worse than any semi-active law on its own quadratic cost
/// `J = E[a_s²] + E[(k_t (x_u − z)/M_s)²] + E[(k_s (x_s − x_u)/M_s)²]` at the same point:
/// each law's `J` from its simulated per-run mean squares (class C at 80 km/h, 10 runs ×
/// 30 s, RK4) lies more than 3 standard errors above the LQR's.
#[test]
fn active_lqr_is_no_worse_than_any_semi_active_law() {
    use ridemap_engine::exact::{active_cost, active_lqr};
    use ridemap_engine::integrators::Scheme;
    use ridemap_engine::model::QuarterCar;
    use ridemap_engine::objectives::{ACC_RMS, TRAVEL_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::roads::Iso8608Road;
    use ridemap_engine::{SimParams, Vehicle, mean_se, simulate};
    use std::sync::Arc;
    let road = Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap());
    for (ks, cs) in [(2e4, 1500.0), (1e4, 600.0)] {
        let car = QuarterCar::new(ks, cs).unwrap();
        let lqr = active_lqr(&car, &*road).unwrap();
        let scale = car.kt() / ((car.ms() + car.mu()) * 9.81);
        for law in Control::ALL.into_iter().filter(|l| l.is_semi_active()).chain([Control::Passive])
        {
            let params = SimParams {
                control: law,
                runs: 10,
                duration: 30.0,
                scheme: Scheme::Rk4,
                road: road.clone(),
                ..SimParams::default()
            };
            let info = simulate(Vehicle::default(), &[(ks, cs)], &params).unwrap();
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
