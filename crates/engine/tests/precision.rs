//! Precision-targeted maps (MISSION §11): every cell meets its target (or took the most
//! runs), the reported half-width is the one the stopping rule read, the bits do not
//! depend on the threads, and the intervals cover what the estimates converge to.

use ridemap_engine::control::Control;
use ridemap_engine::exact::scheme_expectation;
use ridemap_engine::objectives::{MS_ACC, MS_DISP, Objective, RMS_H1, ROADHOLD};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::precision::plan;
use ridemap_engine::{LawRun, MapSpec, Parallelism, Precision, Targets, evaluate};

/// A 4 × 4 map of passive and Skyhook to ±20 %, on the study's white road and on class C at
/// 80 km/h: every cell's targeted half-widths (`rms_h1` and `roadhold`, or `acc_w_rms` and
/// `tyre_load_rms`; Stein's, `t₀.₉₇₅,ₙ₀₋₁ s₀ / √n`) are within 20 % of their values or
/// the cell took the most runs; cells ran between `min_runs` and `max_runs` roads; the
/// classes of run length are the law's duration halved; and one thread gives the same
/// bits as two.
#[test]
fn precision_map_meets_its_target_with_the_same_bits() {
    use ridemap_engine::objectives::{ACC_W_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::roads::{Iso8608Road, RoadModel};
    let laws = [Control::Passive, Control::Skyhook].map(|law| LawRun { law, duration: 200.0 });
    let roads: [(std::sync::Arc<dyn RoadModel>, _); 2] = [
        (MapSpec::default().road, [&RMS_H1, &ROADHOLD]),
        (
            std::sync::Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap()),
            [&ACC_W_RMS, &TYRE_LOAD_RMS],
        ),
    ];
    for (road, targeted) in roads {
        let spec = MapSpec {
            grid: Grid {
                ks: LogAxis::new(1e4, 1e5, 4).unwrap(),
                cs: LogAxis::new(3e2, 1e4, 4).unwrap(),
            },
            laws: laws.to_vec(),
            precision: Some(Precision::new(0.2).with_runs(4, 24)),
            road,
            ..MapSpec::default()
        };
        let p = spec.precision.unwrap();
        let run = |threads| {
            let spec = MapSpec { parallelism: Parallelism::Threads(threads), ..spec.clone() };
            evaluate(&spec, |_| {}, &|_| {}).unwrap()
        };
        let (one, two) = (run(1), run(2));
        let cells = spec.grid.cells();
        for (m, (a, b)) in laws.iter().zip(one.maps.iter().zip(&two.maps)) {
            let pl = plan(&spec, *m, &cells, &p).unwrap();
            assert!(pl.lengths.contains(&200.0) && pl.lengths.iter().all(|&d| d <= 200.0));
            for (i, (x, y)) in a.cells.iter().zip(&b.cells).enumerate() {
                assert_eq!(x.objectives, y.objectives, "{} cell {i}: threads", m.law);
                let n = x.get(targeted[0]).per_run.len();
                assert!((p.min_runs..=p.max_runs).contains(&n), "{} cell {i}: {n} runs", m.law);
                for o in targeted {
                    let e = x.get(o);
                    assert_eq!(e.per_run.len(), n);
                    let hw = p.half_width_of(&e.per_run);
                    assert!(
                        hw <= p.target * e.value.abs() || n == p.max_runs,
                        "{} cell {i} {}: ±{hw} on {} after {n} runs",
                        m.law,
                        o.name,
                        e.value
                    );
                }
            }
            let runs: Vec<usize> =
                a.cells.iter().map(|c| c.get(targeted[0]).per_run.len()).collect();
            eprintln!("{} on {}: runs {runs:?}", m.law, spec.road.name());
        }
    }
}

/// An RMS objective's scale at a car (1, or the tyre stiffness over the static load).
type Scale = fn(&ridemap_engine::model::QuarterCar) -> f64;

/// The fraction of a passive precision map's intervals, over seeds 1 to 8 of `base`, that
/// cover the square root (RMS objectives) or the value (mean squares) of the Euler scheme's
/// exact expected mean square at each cell's run length and burn-in: `steps(burn-in s,
/// run s)` gives the burn-in and recorded steps, `outputs` the objectives with their
/// kernel output's index and scale (`None` for a mean square).
fn coverage(
    base: &MapSpec,
    steps: impl Fn(f64, f64) -> (u64, u64),
    outputs: &[(&Objective, usize, Option<Scale>)],
) -> f64 {
    let law = base.laws[0];
    let p = base.precision.unwrap();
    let pl = plan(base, law, &base.grid.cells(), &p).unwrap();
    let (mut inside, mut total) = (0, 0);
    for seed in 1..=8 {
        let spec = MapSpec { seed, ..base.clone() };
        let result = evaluate(&spec, |_| {}, &|_| {}).unwrap();
        for (i, cell) in result.maps[0].cells.iter().enumerate() {
            let (burn, run) = steps(pl.burn_in_of(i), pl.duration(i));
            let car = spec.vehicle.at(cell.ks, cell.cs).build().unwrap();
            let want =
                scheme_expectation(&car, spec.scheme, spec.dt, &*spec.road, burn, run).unwrap();
            for &(o, slot, scale) in outputs {
                let ms = want[slot].unwrap();
                let exact = scale.map_or(ms, |f| f(&car) * ms.sqrt());
                let e = cell.get(o);
                total += 1;
                inside += usize::from((e.value - exact).abs() <= p.half_width_of(&e.per_run));
            }
        }
    }
    eprintln!("coverage {inside}/{total} = {:.3}", inside as f64 / total as f64);
    inside as f64 / total as f64
}

/// The stopping rule does not understate its error: the reported 95 % half-width (Stein's)
/// covers the exact expectation of the time-domain estimators `ms_disp` and `ms_acc` (the
/// Euler scheme's own at the cell's run length and burn-in, start-up included: what the
/// estimates converge to, so the check isolates the rule) in 95 ± 3 % of intervals, on a
/// 6 × 6 passive map over 8 seeds at a 10 % target on every minimised objective (576
/// intervals; measured 95.1 %). Before Stein's interval, the spread of all `n` runs under
/// a sequential rule covered 88.9 % (4 of these seeds): such a rule stops where the
/// spread happens to be small.
#[test]
fn precision_intervals_cover_the_schemes_expectation() {
    let base = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e3, 1e5, 6).unwrap(),
            cs: LogAxis::new(3e2, 1e4, 6).unwrap(),
        },
        laws: vec![LawRun { law: Control::Passive, duration: 600.0 }],
        precision: Some(Precision::new(0.1).with_objectives(Targets::Minimised)),
        ..MapSpec::default()
    };
    let sp = base.spectral.plan(base.dt).unwrap();
    let steps = |burn: f64, run: f64| {
        (sp.burn_steps(burn, base.dt), sp.records(run, base.dt, "duration").unwrap().0)
    };
    let c = coverage(&base, steps, &[(&MS_DISP, 0, None), (&MS_ACC, 1, None)]);
    assert!((c - 0.95).abs() <= 0.03, "coverage {c}");
}

/// The same on a physical road (class C at 80 km/h, time-domain objectives only): the
/// reported half-widths of `acc_rms`, `travel_rms` and `tyre_load_rms` (RMS values, Stein's
/// interval on the runs' RMS) cover the square root of the Euler scheme's exact expected
/// mean square at the cell's run length and burn-in in 95 ± 3 % of intervals, on a 4 × 4
/// passive map over 8 seeds at a 10 % target on every minimised objective (384 intervals;
/// measured 97.7 % with runs of at least `PHYSICAL_MIN_RUN`, 91.1 % when 18.75 s runs were
/// allowed).
#[test]
fn physical_precision_intervals_cover_the_schemes_expectation() {
    use ridemap_engine::objectives::{ACC_RMS, TRAVEL_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::physical::{burn_steps, record_factor, run_steps};
    use ridemap_engine::roads::Iso8608Road;
    let base = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e4, 1e5, 4).unwrap(),
            cs: LogAxis::new(3e2, 1e4, 4).unwrap(),
        },
        laws: vec![LawRun { law: Control::Passive, duration: 300.0 }],
        road: std::sync::Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap()),
        precision: Some(Precision::new(0.1).with_objectives(Targets::Minimised)),
        ..MapSpec::default()
    };
    let f = record_factor(base.dt).unwrap();
    let steps = |burn: f64, run: f64| (burn_steps(burn, base.dt, f), run_steps(run, base.dt, f));
    let one: Scale = |_| 1.0;
    let tyre: Scale = |car| car.kt() / ((car.ms() + car.mu()) * 9.81);
    let c = coverage(
        &base,
        steps,
        &[(&ACC_RMS, 1, Some(one)), (&TRAVEL_RMS, 2, Some(one)), (&TYRE_LOAD_RMS, 3, Some(tyre))],
    );
    assert!((c - 0.95).abs() <= 0.03, "coverage {c}");
}

/// The coverage of `law`'s reported half-widths of `outputs` on the precision map `base`
/// over seeds 1 to 10, against long-run references: for each class of run length, a fixed
/// map of 96 runs at that length on other roads (seed 1000).
fn coverage_of_references(base: &MapSpec, outputs: &[&Objective], seeds: u64) -> f64 {
    let law = base.laws[0].law;
    let p = base.precision.unwrap();
    let pl = plan(base, base.laws[0], &base.grid.cells(), &p).unwrap();
    let references: Vec<_> = pl
        .lengths
        .iter()
        .map(|&duration| {
            let spec = MapSpec {
                laws: vec![LawRun { law, duration }],
                runs: 96,
                seed: 1000,
                precision: None,
                ..base.clone()
            };
            evaluate(&spec, |_| {}, &|_| {}).unwrap().maps.remove(0)
        })
        .collect();
    let (mut inside, mut total, mut ratio) = (0, 0, Vec::new());
    for seed in 1..=seeds {
        let result = evaluate(&MapSpec { seed, ..base.clone() }, |_| {}, &|_| {}).unwrap();
        for (i, cell) in result.maps[0].cells.iter().enumerate() {
            let reference = &references[pl.class_of[i]].cells[i];
            for &o in outputs {
                let (e, r) = (cell.get(o), reference.get(o));
                let hw = p.half_width_of(&e.per_run);
                total += 1;
                inside += usize::from((e.value - r.value).abs() <= hw);
                ratio.push(1.96 * r.se / hw);
            }
        }
    }
    ratio.sort_by(f64::total_cmp);
    let c = inside as f64 / total as f64;
    eprintln!(
        "{law}: coverage {inside}/{total} = {c:.3}; reference 1.96 se / half-width: median {:.2}",
        ratio[ratio.len() / 2]
    );
    c
}

/// Skyhook and Groundhook have no exact expectation, so their intervals are checked
/// against long-run references ([`coverage_of_references`]), whose 1.96 se is about a
/// quarter of the intervals' half-width (so the reference's own scatter alone lowers the
/// expected coverage from 95 % to about 94.3 %). The reported half-widths of `acc_rms`,
/// `travel_rms` and `tyre_load_rms` cover the reference in 95 ± 3 % of intervals per law,
/// on a 3 × 3 map over 10 seeds at a 10 % target on every minimised objective (class C at
/// 80 km/h, 270 intervals per law; measured Skyhook 96.3 %, Groundhook 93.0 %).
#[test]
fn semi_active_precision_intervals_cover_long_run_references() {
    use ridemap_engine::objectives::{ACC_RMS, TRAVEL_RMS, TYRE_LOAD_RMS};
    use ridemap_engine::roads::Iso8608Road;
    for law in [Control::Skyhook, Control::Groundhook] {
        let base = MapSpec {
            grid: Grid {
                ks: LogAxis::new(1e4, 1e5, 3).unwrap(),
                cs: LogAxis::new(3e2, 1e4, 3).unwrap(),
            },
            laws: vec![LawRun { law, duration: 300.0 }],
            road: std::sync::Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap()),
            precision: Some(Precision::new(0.1).with_objectives(Targets::Minimised)),
            ..MapSpec::default()
        };
        let c = coverage_of_references(&base, &[&ACC_RMS, &TRAVEL_RMS, &TYRE_LOAD_RMS], 10);
        assert!((c - 0.95).abs() <= 0.03, "{law}: coverage {c}");
    }
}

/// The same on the study's white road for its own objectives and target: the reported
/// half-widths of the spectral `rms_h1` and `roadhold` (Welch over each run) cover the
/// long-run references in 95 ± 3 % of intervals per law, on a 4 × 4 map over 20 seeds at
/// the study's 20 % (640 intervals per law; measured Skyhook 95.3 %, Groundhook 96.9 %,
/// Groundhook's references' 1.96 se a median 0.72 of the half-width, since most of its
/// cells took the most runs). Too long for CI (4 min): run with `--ignored`.
#[test]
#[ignore = "minutes: the study's white-road coverage, run by hand"]
fn semi_active_white_road_intervals_cover_long_run_references() {
    for law in [Control::Skyhook, Control::Groundhook] {
        let base = MapSpec {
            grid: Grid {
                ks: LogAxis::new(3e3, 3e4, 4).unwrap(),
                cs: LogAxis::new(3e2, 3e3, 4).unwrap(),
            },
            laws: vec![LawRun { law, duration: 600.0 }],
            precision: Some(Precision::new(0.2)),
            ..MapSpec::default()
        };
        let c = coverage_of_references(&base, &[&RMS_H1, &ROADHOLD], 20);
        assert!((c - 0.95).abs() <= 0.03, "{law}: coverage {c}");
    }
}
