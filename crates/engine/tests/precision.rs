//! Precision-targeted maps (MISSION §11): every cell meets its target (or took the most
//! runs), the reported half-width is the one the stopping rule read, the bits do not
//! depend on the threads, and the intervals cover what the estimates converge to.

use ridemap_engine::control::Control;
use ridemap_engine::exact::scheme_expectation;
use ridemap_engine::model::Complex64;
use ridemap_engine::objectives::{MS_ACC, MS_DISP, Objective, RMS_H1, ROADHOLD};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::plan::Planner;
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
    let kernel = Planner::new(&*base.road).estimator().outputs();
    let (mut inside, mut total) = (0, 0);
    for seed in 1..=8 {
        let spec = MapSpec { seed, ..base.clone() };
        let result = evaluate(&spec, |_| {}, &|_| {}).unwrap();
        for (i, cell) in result.maps[0].cells.iter().enumerate() {
            let (burn, run) = steps(pl.burn_in_of(i), pl.duration(i));
            let car = spec.vehicle.at(cell.ks, cell.cs).build().unwrap();
            let want =
                scheme_expectation(&car, spec.scheme, spec.dt, &*spec.road, kernel, burn, run)
                    .unwrap();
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
/// intervals; measured 95.1 %, 94.6 % since the white road's run lengths and stopping read
/// the Welch bias, issue 24). Before Stein's interval, the spread of all `n` runs under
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
/// over seeds 1 to 10, against long-run references: for each class of run length that a
/// cell of the plan runs, a fixed map of 96 runs at that length on other roads (seed 1000).
/// (The plan's other classes, which no cell runs, need no reference: on the semi-active
/// test's map every cell is of one class out of five.)
fn coverage_of_references(base: &MapSpec, outputs: &[&Objective], seeds: u64) -> f64 {
    let law = base.laws[0].law;
    let p = base.precision.unwrap();
    let pl = plan(base, base.laws[0], &base.grid.cells(), &p).unwrap();
    let references: Vec<_> = pl
        .lengths
        .iter()
        .enumerate()
        .map(|(k, &duration)| {
            pl.class_of.contains(&k).then(|| {
                let spec = MapSpec {
                    laws: vec![LawRun { law, duration }],
                    runs: 96,
                    seed: 1000,
                    precision: None,
                    ..base.clone()
                };
                evaluate(&spec, |_| {}, &|_| {}).unwrap().maps.remove(0)
            })
        })
        .collect();
    let (mut inside, mut total, mut ratio) = (0, 0, Vec::new());
    for seed in 1..=seeds {
        let result = evaluate(&MapSpec { seed, ..base.clone() }, |_| {}, &|_| {}).unwrap();
        for (i, cell) in result.maps[0].cells.iter().enumerate() {
            let reference = &references[pl.class_of[i]].as_ref().unwrap().cells[i];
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

/// The passive white-road maps of `grid` at `target` (RK4, the study's 600 s) over
/// `seeds`: the number of their reported half-widths ([`Plan::half_width`], map.csv's
/// `_hw`) of `rms_h1` and `roadhold` that hold the continuous exact value
/// ([`ridemap_engine::exact::PassiveSolution`]), and the number of intervals.
fn exact_coverage(
    grid: Grid,
    precision: Precision,
    seeds: std::ops::RangeInclusive<u64>,
) -> (usize, usize) {
    use ridemap_engine::integrators::Scheme;
    use ridemap_engine::model::PeakSearch;
    let base = MapSpec {
        grid,
        laws: vec![LawRun { law: Control::Passive, duration: 600.0 }],
        scheme: Scheme::Rk4,
        precision: Some(precision),
        ..MapSpec::default()
    };
    let p = base.precision.unwrap();
    let t0 = std::time::Instant::now();
    let pl = plan(&base, base.laws[0], &base.grid.cells(), &p).unwrap();
    let search = PeakSearch::default();
    let (mut inside, mut total) = (0, 0);
    for seed in seeds {
        let spec = MapSpec { seed, ..base.clone() };
        let result = evaluate(&spec, |_| {}, &|_| {}).unwrap();
        for (i, cell) in result.maps[0].cells.iter().enumerate() {
            let car = spec.vehicle.at(cell.ks, cell.cs).build().unwrap();
            let exact = Planner::new(&*spec.road).estimator().passive(car, &*spec.road, &search);
            for o in [&RMS_H1, &ROADHOLD] {
                let (e, want) = (cell.get(o), exact.value(o).unwrap());
                let hw = pl.half_width(&p, i, o, &e.per_run);
                total += 1;
                if (e.value - want).abs() <= hw {
                    inside += 1;
                } else {
                    eprintln!(
                        "seed {seed}: {} at ({:.4e}, {:.4e}) missed: error {:+.4}, half-width {:.4} (relative)",
                        o.name,
                        cell.ks,
                        cell.cs,
                        e.value / want - 1.0,
                        hw / want
                    );
                }
            }
        }
    }
    eprintln!(
        "exact coverage {inside}/{total} = {:.3} ({:.0} s)",
        inside as f64 / total as f64,
        t0.elapsed().as_secs_f64()
    );
    (inside, total)
}

/// A passive RK4 precision map at 5 % covers the continuous exact values (issue 24): the
/// reported half-widths of `rms_h1` and `roadhold` (Stein's plus the computed bias of the
/// Welch estimates, `Plan::half_width`) hold the exact value in at least 93 % of
/// intervals, on a 4 × 4 map of the study's box over seeds 1 to 8, at most 10 runs a cell
/// (256 intervals: the binomial standard error of a 95 % coverage is 1.36 %, so 93 % is
/// 1.5 of them below; the cells of one seed share their roads, so the intervals are not
/// quite independent). Measured 252/256 = 98.4 % (70 s of CPU); a 5 × 5 map over 6 seeds at up to 16 runs covered
/// 292/300 = 97.3 % (and the 21 × 21 case 86.1 % before the bias entered the run
/// lengths and the half-width, 98.1 % after).
#[test]
fn precision_intervals_cover_the_exact_values() {
    let axis = LogAxis::new(1e2, 1e5, 4).unwrap();
    let p = Precision::new(0.05).with_runs(5, 10);
    let (inside, total) = exact_coverage(Grid { ks: axis, cs: axis }, p, 1..=8);
    assert!(inside as f64 >= 0.93 * total as f64, "{inside}/{total}");
}

/// The issue's own case: a 21 × 21 passive RK4 map of the study's box at 5 %, seed 7
/// (882 intervals, binomial standard error 0.7 %). Measured: 759/882 = 86.1 % before
/// (385 s on two cores shared with other work, 104 s of CPU), 865/882 = 98.1 % after
/// (818 s, 113 s of CPU). Run with `--ignored`.
#[test]
#[ignore = "minutes: the issue's 21 × 21 case, run by hand"]
fn precision_intervals_cover_the_exact_values_21() {
    let axis = LogAxis::new(1e2, 1e5, 21).unwrap();
    let (inside, total) = exact_coverage(Grid { ks: axis, cs: axis }, Precision::new(0.05), 7..=7);
    assert!(inside as f64 >= 0.93 * total as f64, "{inside}/{total}");
}

/// The continuous Hann window's spectral kernel per bin, `|W(x/T)|² / (T ∫w²)` at `x` bins
/// from its centre: `⅔ (sin πx / (πx (1 − x²)))²`, with its limits at 0 and ±1.
fn hann_kernel(x: f64) -> f64 {
    use std::f64::consts::PI;
    let a = if x.abs() < 1e-9 {
        1.0
    } else if (x.abs() - 1.0).abs() < 1e-9 {
        0.5
    } else {
        (PI * x).sin() / (PI * x * (1.0 - x * x))
    };
    2.0 / 3.0 * a * a
}

/// `E Ĥ` at bin `k` of segments of `t` s, the road record lagging by `tau` s, by the
/// frequency-domain convolution of the exact `H` (the closed form, `h(w)`) with the Hann
/// window's kernel, shifted in time by `tau` (a factor `e^{−jντ}`): Simpson's rule on ±400
/// bins in steps of 1/64 bin (the kernel falls as x⁻⁶, its tail beyond is below 1e-13).
fn convolved(h: impl Fn(f64) -> Complex64, t: f64, tau: f64, k: usize) -> Complex64 {
    use std::f64::consts::PI;
    let (span, per) = (400.0, 64usize);
    let n = (2.0 * span) as usize * per;
    let step = 1.0 / per as f64;
    let mut sum = Complex64::new(0.0, 0.0);
    for i in 0..=n {
        let x = -span + i as f64 * step;
        let wgt = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let shift = Complex64::from_polar(1.0, -2.0 * PI * x * tau / t);
        sum += h(2.0 * PI * (k as f64 - x) / t) * shift * (wgt * hann_kernel(x));
    }
    sum * (step / 3.0)
}

/// The expectation of the Welch transfer estimates that the precision rule reads
/// ([`expected_transfers`]: the impulse response times the window's lag product shifted
/// by the records' offset, in closed form over the car's poles) equals an independent
/// computation: the exact `H1`, `H2` (the closed forms of MISSION §2) convolved
/// numerically with the Hann window's spectral kernel (times the offset's phase), to 1e-7
/// of the peak `|H|` at the bins around both modes and across the band, for lightly and
/// heavily damped cars at the segment lengths of the study's run classes, without an
/// offset and with the map's (0.332 s); the kernel integrates to 1, and with long segments
/// the expectation tends to `H`.
#[test]
fn expected_transfers_match_the_kernel_convolution() {
    use ridemap_engine::precision::expected_transfers;
    assert!((convolved(|_| 1.0.into(), 100.0, 0.0, 5).re - 1.0).abs() < 1e-12);
    let spec = MapSpec::default();
    let sp = spec.spectral.plan(spec.dt).unwrap();
    let offset = ridemap_engine::cells::record_offset(&sp.design, spec.dt);
    assert!((offset - 0.3323).abs() < 1e-3, "{offset}");
    let cases = [
        (1e4, 100.0, 163.84),
        (1e5, 300.0, 40.96),
        (1e2, 1e3, 327.68),
        (3e3, 1e4, 20.48),
        (1e5, 1e5, 10.24),
        (1e4, 3e3, 5.12),
    ];
    for (ks, cs, t) in cases {
        for tau in [0.0, offset] {
            let car = spec.vehicle.at(ks, cs).build().unwrap();
            let bins = (20.0 * t) as usize;
            let [h1, h2] = expected_transfers(&car, t, tau, bins + 1).unwrap();
            let modes = car.modes().unwrap();
            let mut at: Vec<usize> = (0..bins).step_by(bins / 23).collect();
            for m in &modes {
                let k = (m.eigenvalue.im / (2.0 * std::f64::consts::PI) * t).round() as usize;
                at.extend(k.saturating_sub(3)..=(k + 3).min(bins));
            }
            let scale = (0..=bins).map(|k| h1[k].norm().max(h2[k].norm())).fold(0.0, f64::max);
            for k in at {
                let a = convolved(|w| car.h1(w), t, tau, k);
                let b = convolved(|w| car.h2(w), t, tau, k);
                let at = format!("({ks}, {cs}) T {t} τ {tau} k {k}");
                assert!((h1[k] - a).norm() <= 1e-7 * scale, "{at}: {} vs {a}", h1[k]);
                assert!((h2[k] - b).norm() <= 1e-7 * scale, "{at}: {} vs {b}", h2[k]);
            }
        }
    }
    let car = spec.vehicle.at(1e4, 1e3).build().unwrap();
    let [h1, _] = expected_transfers(&car, 1e5, offset, 200_000).unwrap();
    let w = 2.0 * std::f64::consts::PI * 1.0;
    assert!((h1[100_000] - car.h1(w)).norm() < 1e-6 * car.h1(w).norm());
}

/// The plan keeps the computed bias of the targeted estimates below a fifth of the target
/// wherever the law's duration allows: on a 7 × 7 map of the study's box at 5 %, each
/// cell's class is the shortest whose bias ([`ResolutionBias::worst`]) is under 1 % among
/// those the bandwidth rule allows, or the longest (the stiff, lightly damped corner, where
/// even 600 s leaves 5 %: there the reported half-width carries it).
#[test]
fn plan_keeps_the_bias_under_a_fifth_of_the_target() {
    use ridemap_engine::precision::{BIAS_SHARE, ResolutionBias, least_damped, needs};
    let axis = LogAxis::new(1e2, 1e5, 7).unwrap();
    let spec = MapSpec {
        grid: Grid { ks: axis, cs: axis },
        laws: vec![LawRun { law: Control::Passive, duration: 600.0 }],
        precision: Some(Precision::new(0.05)),
        ..MapSpec::default()
    };
    let (p, run) = (spec.precision.unwrap(), spec.laws[0]);
    let cells = spec.grid.cells();
    let pl = plan(&spec, run, &cells, &p).unwrap();
    let mut capped = 0;
    for (i, &c) in cells.iter().enumerate() {
        let b = ResolutionBias::new(&spec, &least_damped(&spec, run, c).unwrap()).unwrap();
        let k = pl.class_of[i];
        let bias = b.worst(pl.lengths[k], &p).unwrap();
        if bias > BIAS_SHARE * p.target {
            assert_eq!(k, 0, "{c:?}: bias {bias} on class {k}");
            capped += 1;
        }
        let (record, _) = needs(&spec, run, c, &p).unwrap();
        if let Some(&shorter) = pl.lengths.get(k + 1).filter(|&&d| d >= record) {
            let b2 = b.worst(shorter, &p).unwrap();
            assert!(b2 > BIAS_SHARE * p.target, "{c:?}: {shorter} s would do ({b2})");
        }
    }
    assert!(capped <= 2, "{capped} cells capped");
}

/// The computed bias of the Welch estimates ([`ResolutionBias::biases`]) is the map
/// estimator's: fixed passive RK4 maps of 48 runs at one run length (seed 1000), where the
/// pooled `rms_h1` and `roadhold` minus the exact value equal the computed bias within 4
/// standard errors (the runs' spread) plus 2e-4 of the value (the variance's own share in
/// `|Ĥ|²`, of the order of `(1 − γ²) / segments`), for well-damped cells on the shortest
/// class (computed bias under 1 %) and lightly damped ones on a 75 s class (computed bias
/// 2 % to 20 %: the old rule's failure).
#[test]
fn computed_bias_is_the_estimators() {
    use ridemap_engine::integrators::Scheme;
    use ridemap_engine::model::PeakSearch;
    use ridemap_engine::precision::ResolutionBias;
    let cases =
        [((8.9125e3, 1.7783e4), (2.2387e3, 4.4668e3), 9.375), ((1e3, 1e5), (1e2, 3.1623e2), 75.0)];
    let search = PeakSearch::default();
    for (ks, cs, duration) in cases {
        let spec = MapSpec {
            grid: Grid {
                ks: LogAxis::new(ks.0, ks.1, 2).unwrap(),
                cs: LogAxis::new(cs.0, cs.1, 2).unwrap(),
            },
            laws: vec![LawRun { law: Control::Passive, duration }],
            scheme: Scheme::Rk4,
            runs: 48,
            seed: 1000,
            ..MapSpec::default()
        };
        let result = evaluate(&spec, |_| {}, &|_| {}).unwrap();
        for cell in &result.maps[0].cells {
            let car = spec.vehicle.at(cell.ks, cell.cs).build().unwrap();
            let exact = Planner::new(&*spec.road).estimator().passive(car, &*spec.road, &search);
            let bias = ResolutionBias::new(&spec, &car).unwrap().biases(duration).unwrap();
            for (o, b) in bias {
                let (e, want) = (cell.get(o), exact.value(o).unwrap());
                let off = e.value - want - b;
                eprintln!(
                    "({:.4e}, {:.4e}) {duration} s {}: error {:+.5}, computed bias {:+.5}, se {:.5} (relative)",
                    cell.ks,
                    cell.cs,
                    o.name,
                    (e.value - want) / want,
                    b / want,
                    e.se / want
                );
                assert!(
                    off.abs() <= 4.0 * e.se + 2e-4 * want,
                    "{} at ({}, {}): {off}",
                    o.name,
                    cell.ks,
                    cell.cs
                );
            }
        }
    }
}
