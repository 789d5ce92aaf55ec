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
    let laws = [Control::Passive, Control::SkyhookOnOff, Control::GroundhookOnOff, Control::Hybrid];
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
