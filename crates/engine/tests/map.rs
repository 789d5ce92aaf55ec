//! A whole map through the engine: the control variate's passive companion when no
//! passive map is asked for, the paired tables, and the same bits on other thread counts.

use ridemap_engine::control::Control;
use ridemap_engine::objectives::{MS_ACC, MS_DISP, RMS_H1, STUDY};
use ridemap_engine::optima::optima;
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::{LawRun, MapResult, MapSpec, Parallelism, VarianceReduction, evaluate};

fn spec(laws: &[(Control, f64)], vr: VarianceReduction, parallelism: Parallelism) -> MapSpec {
    let axis = LogAxis::new(1e3, 1e5, 4).unwrap();
    MapSpec {
        grid: Grid { ks: axis, cs: axis },
        laws: laws.iter().map(|&(law, duration)| LawRun { law, duration }).collect(),
        runs: 4,
        variance_reduction: vr,
        parallelism,
        ..MapSpec::default()
    }
}

fn run(s: &MapSpec) -> MapResult {
    evaluate(s, |_| {}, &|_| {}).unwrap()
}

/// Skyhook alone with the control variate: a passive companion of its duration is run on
/// the same roads (and not reported as a map), the time-domain objectives are corrected
/// and the spectral ones are not, and the "% of passive" rows pair with the companion.
#[test]
fn control_variate_runs_a_passive_companion() {
    let cv = run(&spec(
        &[(Control::Skyhook, 12.0)],
        VarianceReduction::ControlVariate,
        Parallelism::Global,
    ));
    let plain =
        run(&spec(&[(Control::Skyhook, 12.0)], VarianceReduction::None, Parallelism::Global));
    assert_eq!(cv.maps.len(), 1);
    assert_eq!(cv.companions.len(), 1);
    assert_eq!((cv.companions[0].control, cv.companions[0].duration), (Control::Passive, 12.0));
    assert!(plain.companions.is_empty());
    let (a, b) = (&cv.maps[0].cells, &plain.maps[0].cells);
    for (c, p) in a.iter().zip(b) {
        for o in STUDY {
            if o.control_variate() {
                assert_ne!(c.get(o).value, p.get(o).value, "{} corrected", o.name);
            } else {
                assert_eq!(c.get(o), p.get(o), "{} untouched", o.name);
            }
        }
    }
    // The corrected rows' % of passive is against the scheme's exact answer; the others are
    // paired with the companion over the same roads.
    let rows = optima(&cv);
    for r in &rows {
        assert!(r.passive.is_some(), "{} paired with the companion", r.objective.name);
        let p = r.percent.unwrap();
        assert!(p.value.is_finite() && p.se.is_finite() && p.se > 0.0, "{:?}", r);
    }
    assert!(
        rows.iter().any(|r| r.objective == &MS_DISP) && rows.iter().any(|r| r.objective == &RMS_H1)
    );
    let _ = MS_ACC;
}

/// The map's numbers do not depend on the thread count (batches of lanes are sized by it).
#[test]
fn threads_change_no_bit() {
    let laws = [(Control::Passive, 12.0), (Control::Groundhook, 16.0)];
    let one = run(&spec(&laws, VarianceReduction::ControlVariate, Parallelism::Threads(1)));
    let two = run(&spec(&laws, VarianceReduction::ControlVariate, Parallelism::Threads(2)));
    assert_eq!((one.threads, two.threads), (1, 2));
    assert_eq!(one.exact, two.exact);
    for (a, b) in one.maps.iter().zip(&two.maps).chain(one.companions.iter().zip(&two.companions)) {
        assert_eq!(a.cells, b.cells, "{}", a.control);
        assert_eq!(a.reference, b.reference);
    }
    assert_eq!(optima(&one), optima(&two));
}
