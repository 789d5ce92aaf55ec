//! Pareto fronts (MISSION §11): the non-dominated set by hand, and the passive car's exact
//! front refined between the cells against the exact optima of each objective.

use ridemap_engine::control::Control;
use ridemap_engine::objectives::{RMS_H1, ROADHOLD};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::pareto::{Front, exact_front, map_fronts, non_dominated};
use ridemap_engine::refine::{RefineSpec, exact_at, refine};
use ridemap_engine::{LawRun, MapSpec, evaluate};

/// Every point of `grid` is matched or beaten in both objectives by a point of `front`.
fn assert_no_worse(front: &Front, grid: &Front) {
    for g in &grid.points {
        assert!(
            front
                .points
                .iter()
                .any(|p| p.comfort.value <= g.comfort.value && p.road.value <= g.road.value),
            "{} at ({}, {})",
            front.law,
            g.ks,
            g.cs
        );
    }
}

#[test]
fn non_dominated_by_hand() {
    // (1, 5) (2, 3) (3, 4) (4, 1) (2, 3.5) (NaN, 0) (5, 1): the front is (1,5), (2,3), (4,1).
    let v =
        [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (2.0, 3.5), (f64::NAN, 0.0), (5.0, 1.0)];
    assert_eq!(non_dominated(&v), vec![0, 1, 3]);
    assert!(non_dominated(&[]).is_empty());
}

/// On a coarse 4 × 4 map over the study's box: the refined exact front reaches both
/// objectives' exact optima (refined on their own, checked against dense scans in
/// tests/refine.rs) to 1e-6, every one of its points is the exact value there, it is
/// non-dominated, and it is no worse anywhere than the grid's exact front.
#[test]
fn the_exact_front_spans_the_exact_optima() {
    let sky = LawRun { law: Control::Skyhook, duration: 20.0 };
    let passive = LawRun { law: Control::Passive, duration: 20.0 };
    let spec = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e2, 1e5, 4).unwrap(),
            cs: LogAxis::new(1e2, 1e5, 4).unwrap(),
        },
        laws: vec![passive, sky],
        runs: 2,
        ..MapSpec::default()
    };
    let result = evaluate(&spec, |_| {}, &|_| {}).unwrap();
    let fronts = map_fronts(&result);
    assert_eq!(
        fronts.iter().map(|f| (f.law, f.exact)).collect::<Vec<_>>(),
        [(Control::Passive, false), (Control::Skyhook, false), (Control::Passive, true)]
    );
    let grid = fronts.last().unwrap();
    let front = exact_front(&result, 8).unwrap();
    assert!(front.refined && front.points.len() > grid.points.len());
    let ends = [&RMS_H1, &ROADHOLD]
        .map(|o| refine(&RefineSpec::new(spec.clone(), passive, o, true)).unwrap().optimum.value);
    let (first, last) = (front.points.first().unwrap(), front.points.last().unwrap());
    assert!(
        (first.comfort.value / ends[0] - 1.0).abs() < 1e-6,
        "{} vs {}",
        first.comfort.value,
        ends[0]
    );
    assert!((last.road.value / ends[1] - 1.0).abs() < 1e-6, "{} vs {}", last.road.value, ends[1]);
    for w in front.points.windows(2) {
        assert!(w[0].comfort.value < w[1].comfort.value && w[0].road.value > w[1].road.value);
    }
    for p in &front.points {
        let e = exact_at(&spec, p.ks, p.cs).unwrap();
        assert_eq!((e[&RMS_H1], e[&ROADHOLD]), (p.comfort.value, p.road.value));
    }
    assert_no_worse(&front, grid);
    eprintln!(
        "{} points from {:.5} at ({:.4e}, {:.4e}) to {:.5} at ({:.4e}, {:.4e})",
        front.points.len(),
        first.comfort.value,
        first.ks,
        first.cs,
        last.road.value,
        last.ks,
        last.cs
    );
}

/// Simulated fronts (`map --refine`), on a 4 × 4 map of class C at 80 km/h (RK4, whose
/// time-domain estimates are unbiased to about 1e-3, a tenth of their standard error
/// here): each law's front refined by ε-constraint searches over the map's roads is
/// non-dominated, no worse anywhere than the map's own front (whose cells it includes),
/// and denser; the passive car's refined points sit at their exact values within their
/// standard errors (|z| < 4 over both objectives of every point: the front is the least of
/// many noisy values, which biases it low by about one standard error).
#[test]
fn simulated_fronts_refine_the_map_fronts() {
    use ridemap_engine::integrators::Scheme;
    use ridemap_engine::objectives::{ACC_W_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::pareto::simulated_front;
    use ridemap_engine::roads::Iso8608Road;
    let laws = [Control::Passive, Control::Skyhook].map(|law| LawRun { law, duration: 30.0 });
    let spec = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e4, 1e5, 4).unwrap(),
            cs: LogAxis::new(3e2, 1e4, 4).unwrap(),
        },
        laws: laws.to_vec(),
        runs: 3,
        scheme: Scheme::Rk4,
        road: std::sync::Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap()),
        ..MapSpec::default()
    };
    let result = evaluate(&spec, |_| {}, &|_| {}).unwrap();
    let grids = map_fronts(&result);
    let mut worst = 0.0f64;
    for (law, grid) in laws.iter().zip(&grids) {
        let front = simulated_front(&result, *law, 4).unwrap();
        assert!(front.refined && !front.exact && front.law == law.law);
        assert!(front.points.len() > grid.points.len(), "{}", law.law);
        for w in front.points.windows(2) {
            assert!(w[0].comfort.value < w[1].comfort.value && w[0].road.value > w[1].road.value);
        }
        assert_no_worse(&front, grid);
        if law.law != Control::Passive {
            continue;
        }
        for p in &front.points {
            let e = exact_at(&spec, p.ks, p.cs).unwrap();
            let z = [
                (p.comfort.value - e[&ACC_W_RMS]) / p.comfort.se,
                (p.road.value - e[&TYRE_LOAD_RMS]) / p.road.se,
            ];
            eprintln!("({:.4e}, {:.4e}): z = {:+.2}, {:+.2}", p.ks, p.cs, z[0], z[1]);
            worst = worst.max(z[0].abs()).max(z[1].abs());
        }
    }
    assert!(worst < 4.0, "worst |z| {worst}");
}
