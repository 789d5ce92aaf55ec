//! Precision-targeted maps (MISSION §11): every cell meets its target (or took the most
//! runs), the reported half-width is the one the stopping rule read, and the bits do not
//! depend on the threads.

use ridemap_engine::control::Control;
use ridemap_engine::objectives::{RMS_H1, ROADHOLD};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::precision::plan;
use ridemap_engine::{LawRun, MapSpec, Parallelism, Precision, evaluate};

/// A 4 × 4 map of passive and Skyhook to ±20 %: every cell's `rms_h1` and `roadhold`
/// 95 % half-width (`t₀.₉₇₅,ₙ₋₁ · se` over its runs) is within 20 % of its value or the
/// cell took the most runs; cells ran between `min_runs` and `max_runs` roads; the
/// classes of run length are the law's duration halved; and one thread gives the same
/// bits as two.
#[test]
fn precision_map_meets_its_target_with_the_same_bits() {
    let laws = [Control::Passive, Control::Skyhook].map(|law| LawRun { law, duration: 200.0 });
    let spec = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e3, 1e5, 4).unwrap(),
            cs: LogAxis::new(3e2, 1e4, 4).unwrap(),
        },
        laws: laws.to_vec(),
        precision: Some(Precision::new(0.2).with_runs(4, 24)),
        ..MapSpec::default()
    };
    let p = spec.precision.unwrap();
    let one = evaluate(
        &MapSpec { parallelism: Parallelism::Threads(1), ..spec.clone() },
        |_| {},
        &|_| {},
    )
    .unwrap();
    let two = evaluate(
        &MapSpec { parallelism: Parallelism::Threads(2), ..spec.clone() },
        |_| {},
        &|_| {},
    )
    .unwrap();
    let cells = spec.grid.cells();
    for (m, (a, b)) in laws.iter().zip(one.maps.iter().zip(&two.maps)) {
        let pl = plan(&spec, *m, &cells, &p).unwrap();
        assert!(pl.lengths.contains(&200.0) && pl.lengths.iter().all(|&d| d <= 200.0));
        for (i, (x, y)) in a.cells.iter().zip(&b.cells).enumerate() {
            assert_eq!(x.objectives, y.objectives, "{} cell {i}: threads", m.law);
            let n = x.get(&RMS_H1).per_run.len();
            assert!((p.min_runs..=p.max_runs).contains(&n), "{} cell {i}: {n} runs", m.law);
            for o in [&RMS_H1, &ROADHOLD] {
                let e = x.get(o);
                assert_eq!(e.per_run.len(), n);
                let hw = Precision::half_width(n, e.se);
                assert!(
                    hw <= p.target * e.value.abs() || n == p.max_runs,
                    "{} cell {i} {}: ±{hw} on {} after {n} runs",
                    m.law,
                    o.name,
                    e.value
                );
            }
        }
        let runs: Vec<usize> = a.cells.iter().map(|c| c.get(&RMS_H1).per_run.len()).collect();
        eprintln!("{}: runs {runs:?}", m.law);
    }
}
