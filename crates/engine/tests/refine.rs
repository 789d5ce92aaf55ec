//! The continuous optimiser (MISSION §11) against dense scans of the exact objectives, and
//! its simulated mode's common random numbers.

use std::sync::Arc;

use ridemap_engine::control::Control;
use ridemap_engine::exact::PassiveSolution;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::objectives::{ACC_W_RMS, Objective, RMS_H1, ROADHOLD};
use ridemap_engine::optima::Constraints;
use ridemap_engine::optimize::{Grid, LogAxis, Termination};
use ridemap_engine::plan::Planner;
use ridemap_engine::refine::{RefineSpec, exact_at, refine};
use ridemap_engine::roads::Iso8608Road;
use ridemap_engine::{LawRun, MapSpec, Parallelism, evaluate};

fn passive(duration: f64) -> LawRun {
    LawRun { law: Control::Passive, duration }
}

/// The exact value of `o` at `(k_s, c_s)` on `sol` (one car's [`PassiveSolution`], which
/// computes only what is asked of it, with the bits of [`exact_at`]'s table), or `∞` where
/// the map's constraints exclude the car.
fn feasible_value(map: &MapSpec, sol: &PassiveSolution<'_>, o: &Objective) -> f64 {
    if map.constraints.admits(|c| sol.value(c).unwrap()) {
        sol.value(o).unwrap()
    } else {
        f64::INFINITY
    }
}

/// One car's exact solution on the map's road (as [`exact_at`] solves it).
fn solution<'a>(map: &'a MapSpec, search: &'a PeakSearch, ks: f64, cs: f64) -> PassiveSolution<'a> {
    Planner::new(&*map.road).estimator().passive(
        map.vehicle.at(ks, cs).build().unwrap(),
        &*map.road,
        search,
    )
}

/// For each of `objectives`, its smallest feasible exact value by a zooming scan in
/// `(ln k_s, ln c_s)`: `first × first` over the box (one scan for all the objectives,
/// each point's car solved once), then `zooms` times `n × n` over ±`margin` cells of the
/// objective's best so far (each zoom shrinks the cell `(n − 1) / (2 margin)`-fold).
/// Each point's value is the exact one, `exact_at`'s.
fn dense_scan(
    map: &MapSpec,
    objectives: &[&Objective],
    first: usize,
    zoom: (usize, f64, usize),
) -> Vec<(f64, f64, f64)> {
    let (n_zoom, margin, zooms) = zoom;
    use rayon::prelude::*;
    let g = map.grid;
    let search = PeakSearch::default();
    let (box_lo, box_hi) = (
        [g.ks.at(0).ln(), g.cs.at(0).ln()],
        [g.ks.at(g.ks.len() - 1).ln(), g.cs.at(g.cs.len() - 1).ln()],
    );
    let points = |lo: [f64; 2], hi: [f64; 2], n: usize| {
        let step = [(hi[0] - lo[0]) / (n - 1) as f64, (hi[1] - lo[1]) / (n - 1) as f64];
        let at =
            move |k: usize| (lo[0] + (k / n) as f64 * step[0], lo[1] + (k % n) as f64 * step[1]);
        (step, at)
    };
    // The least of `(value, x, y)`, the first of equals (as a sequential scan finds it).
    let least = |a: (f64, f64, f64), b: (f64, f64, f64)| if b.0 < a.0 { b } else { a };
    let none = (f64::INFINITY, 0.0, 0.0);
    let (step, at) = points(box_lo, box_hi, first);
    let values: Vec<Vec<f64>> = (0..first * first)
        .into_par_iter()
        .map(|k| {
            let (x, y) = at(k);
            let sol = solution(map, &search, x.exp(), y.exp());
            objectives.iter().map(|o| feasible_value(map, &sol, o)).collect()
        })
        .collect();
    let mut out = Vec::new();
    for (j, &o) in objectives.iter().enumerate() {
        let mut best = (0..first * first).fold(none, |b, k| {
            let (x, y) = at(k);
            least(b, (values[k][j], x, y))
        });
        let mut step = step;
        for _ in 0..zooms {
            let (dx, dy) = (margin * step[0], margin * step[1]);
            let lo = [(best.1 - dx).max(box_lo[0]), (best.2 - dy).max(box_lo[1])];
            let hi = [(best.1 + dx).min(box_hi[0]), (best.2 + dy).min(box_hi[1])];
            let (s, at) = points(lo, hi, n_zoom);
            let found = (0..n_zoom * n_zoom)
                .into_par_iter()
                .map(|k| {
                    let (x, y) = at(k);
                    (feasible_value(map, &solution(map, &search, x.exp(), y.exp()), o), x, y)
                })
                .reduce(|| none, least);
            best = least(best, found);
            step = s;
        }
        out.push((best.0, best.1.exp(), best.2.exp()));
    }
    out
}

/// The passive exact roadhold (the peak of |H2 − 1|: a minimax of the two resonance peaks,
/// not smooth at its optimum) and rms_h1 (smooth) over the study's grid: the refined
/// optimum agrees with a dense scan to 1e-6 relative in value. (The scan zooms by ±3 cells:
/// the minimax's valley runs diagonally, and a tighter zoom loses it, ending 1e-6 high.)
#[test]
fn exact_optima_agree_with_a_dense_scan() {
    let map = MapSpec { laws: vec![passive(600.0)], ..MapSpec::default() };
    let objectives = [&ROADHOLD, &RMS_H1];
    let scans = dense_scan(&map, &objectives, 201, (41, 3.0, 10));
    for (o, (scan, ks, cs)) in objectives.into_iter().zip(scans) {
        let r = refine(&RefineSpec::new(map.clone(), passive(600.0), o, true)).unwrap();
        let rel = r.optimum.value / scan - 1.0;
        eprintln!(
            "{}: refined {:.12e} at ({:.6e}, {:.6e}) in {} points ({} restarts); scan {scan:.12e} \
             at ({ks:.6e}, {cs:.6e}); relative {rel:+.2e}; best cell {:.6e}",
            o.name,
            r.optimum.value,
            r.optimum.ks,
            r.optimum.cs,
            r.evaluations,
            r.restarts,
            r.start.value
        );
        assert!(rel.abs() < 1e-6, "{}: {rel}", o.name);
        assert_eq!(r.termination, Termination::Converged);
        assert!(r.optimum.value <= r.start.value);
        assert_eq!(r.optimum.se, 0.0);
    }
}

/// A constrained exact optimum on a physical road: the comfort optimum of a passive car on
/// class C at 80 km/h with a 60 mm working space lies on the travel constraint, and the
/// extreme barrier finds it to 1e-6 against the scan of the feasible points.
#[test]
fn a_constrained_exact_optimum_agrees_with_a_dense_scan() {
    let map = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e4, 1e5, 11).unwrap(),
            cs: LogAxis::new(300.0, 1e4, 11).unwrap(),
        },
        laws: vec![passive(60.0)],
        road: Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap()),
        constraints: Constraints { max_travel: Some(0.06), ..Constraints::default() },
        ..MapSpec::default()
    };
    let r = refine(&RefineSpec::new(map.clone(), passive(60.0), &ACC_W_RMS, true)).unwrap();
    let (scan, ks, cs) = dense_scan(&map, &[&ACC_W_RMS], 41, (21, 2.0, 10))[0];
    let rel = r.optimum.value / scan - 1.0;
    eprintln!(
        "acc_w_rms, 3 travel_rms ≤ 0.06 m: refined {:.10} at ({:.5e}, {:.5e}), scan {scan:.10} \
         at ({ks:.5e}, {cs:.5e}): {rel:+.2e}",
        r.optimum.value, r.optimum.ks, r.optimum.cs
    );
    assert!(rel.abs() < 1e-6, "{rel}");
    let v = exact_at(&map, r.optimum.ks, r.optimum.cs).unwrap();
    assert!(map.constraints.feasible_exact(&v));
}

/// Simulated (Skyhook rms_h1 on a reduced map): the start is the map's best cell with its
/// very bits (the same roads and burn-in), the search only improves on it, and the whole
/// result is the same bits on one thread or two.
#[test]
fn simulated_refinement_uses_the_maps_roads() {
    let sky = LawRun { law: Control::Skyhook, duration: 40.0 };
    let map = MapSpec {
        grid: Grid {
            ks: LogAxis::new(3e3, 3e4, 4).unwrap(),
            cs: LogAxis::new(300.0, 3000.0, 4).unwrap(),
        },
        laws: vec![sky],
        runs: 3,
        parallelism: Parallelism::Threads(2),
        ..MapSpec::default()
    };
    let m = evaluate(&map, |_| {}, &|_| {}).unwrap();
    let values: Vec<f64> = m.maps[0].cells.iter().map(|c| c.get(&RMS_H1).value).collect();
    let best = map.grid.argmin(&values).unwrap().unwrap();
    let mut spec = RefineSpec::new(map.clone(), sky, &RMS_H1, false);
    spec.final_runs = Some(6);
    let r = refine(&spec).unwrap();
    assert_eq!((r.start.ks, r.start.cs, r.start.value), (best.ks, best.cs, best.value));
    assert_eq!(r.start.se, m.maps[0].cells[best.index].get(&RMS_H1).se);
    assert!(r.search_value <= r.start.value);
    assert_eq!(r.final_runs, 6);
    let mut single = spec.clone();
    single.map.parallelism = Parallelism::Threads(1);
    let one = refine(&single).unwrap();
    assert_eq!(one, r);
    eprintln!("{r:?}");
}

/// Settings the optimiser refuses, naming them.
#[test]
fn bad_settings_are_refused() {
    let map = MapSpec { laws: vec![passive(600.0)], ..MapSpec::default() };
    let e = refine(&RefineSpec::new(
        map.clone(),
        passive(600.0),
        &ridemap_engine::objectives::PEAK_HZ,
        true,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("`objective` = peak_hz is out of range: must be one of rms_h1"), "{e}");
    let sky = LawRun { law: Control::Skyhook, duration: 600.0 };
    let e = refine(&RefineSpec::new(map, sky, &RMS_H1, true)).unwrap_err().to_string();
    assert!(e.starts_with("`control` = skyhook is out of range: must be passive"), "{e}");
}

/// Octave-band limits on `|H1|` (exact mode): the band maximum against brute force, and
/// the passive roadhold optimum under a limit that binds in the 2 Hz band against a dense
/// scan of the feasible points, to 1e-6.
#[test]
fn octave_band_limits_bind_and_agree_with_a_scan() {
    use ridemap_engine::model::QuarterCar;
    use ridemap_engine::refine::OctaveLimit;
    let car = QuarterCar::new(4.4e4, 4.3e3).unwrap();
    for centre in [0.5, 1.0, 2.0, 4.0, 8.0, 16.0] {
        let l = OctaveLimit { centre_hz: centre, max_gain: 1.0 };
        let brute = (0..=20_000)
            .map(|i| centre / 2f64.sqrt() * 2f64.powf(i as f64 / 20_000.0))
            .map(|hz| car.h1(2.0 * std::f64::consts::PI * hz).norm())
            .fold(0.0, f64::max);
        let got = l.band_max(&car);
        assert!(
            got >= brute * (1.0 - 1e-12) && got <= brute * (1.0 + 1e-6),
            "{centre}: {got} vs {brute}"
        );
    }
    let map = MapSpec {
        grid: Grid {
            ks: LogAxis::new(1e3, 1e5, 11).unwrap(),
            cs: LogAxis::new(300.0, 3e4, 11).unwrap(),
        },
        laws: vec![passive(600.0)],
        ..MapSpec::default()
    };
    let free = refine(&RefineSpec::new(map.clone(), passive(600.0), &ROADHOLD, true)).unwrap();
    let opt = QuarterCar::new(free.optimum.ks, free.optimum.cs).unwrap();
    let limit = OctaveLimit {
        centre_hz: 2.0,
        max_gain: 0.9 * OctaveLimit { centre_hz: 2.0, max_gain: 1.0 }.band_max(&opt),
    };
    let mut spec = RefineSpec::new(map.clone(), passive(600.0), &ROADHOLD, true);
    spec.octave_limits = vec![limit];
    let r = refine(&spec).unwrap();
    let at = QuarterCar::new(r.optimum.ks, r.optimum.cs).unwrap();
    let band = limit.band_max(&at);
    assert!(
        band <= limit.max_gain && band > limit.max_gain * (1.0 - 1e-4),
        "binding: {band} vs {}",
        limit.max_gain
    );
    assert!(r.optimum.value > free.optimum.value);
    // The scan: the feasible points' least roadhold.
    use rayon::prelude::*;
    let g = map.grid;
    let (mut lo, mut hi) =
        ([g.ks.at(0).ln(), g.cs.at(0).ln()], [g.ks.at(10).ln(), g.cs.at(10).ln()]);
    let (blo, bhi) = (lo, hi);
    let mut best = (f64::INFINITY, 0.0, 0.0);
    let search = PeakSearch::default();
    for n in std::iter::once(101).chain([41; 10]) {
        let step = [(hi[0] - lo[0]) / (n - 1) as f64, (hi[1] - lo[1]) / (n - 1) as f64];
        let found = (0..n * n)
            .into_par_iter()
            .map(|k| {
                let (x, y) = (lo[0] + (k / n) as f64 * step[0], lo[1] + (k % n) as f64 * step[1]);
                let c = QuarterCar::new(x.exp(), y.exp()).unwrap();
                // The roadhold only where the limit admits the car (exact_at's value there).
                let v = if limit.band_max(&c) <= limit.max_gain {
                    solution(&map, &search, x.exp(), y.exp()).value(&ROADHOLD).unwrap()
                } else {
                    f64::INFINITY
                };
                (v, x, y)
            })
            .reduce(|| (f64::INFINITY, 0.0, 0.0), |a, b| if b.0 < a.0 { b } else { a });
        if found.0 < best.0 {
            best = found;
        }
        lo = [(best.1 - 3.0 * step[0]).max(blo[0]), (best.2 - 3.0 * step[1]).max(blo[1])];
        hi = [(best.1 + 3.0 * step[0]).min(bhi[0]), (best.2 + 3.0 * step[1]).min(bhi[1])];
    }
    let rel = r.optimum.value / best.0 - 1.0;
    eprintln!(
        "roadhold with |H1| ≤ {:.4} in the 2 Hz band: {:.10} at ({:.5e}, {:.5e}); scan {:.10}; free {:.10}; {rel:+.2e}",
        limit.max_gain, r.optimum.value, r.optimum.ks, r.optimum.cs, best.0, free.optimum.value
    );
    assert!(rel.abs() < 1e-6, "{rel}");
    // Simulated refinement refuses them.
    let mut sim =
        RefineSpec::new(map, LawRun { law: Control::Skyhook, duration: 60.0 }, &ROADHOLD, false);
    sim.octave_limits = vec![limit];
    assert!(
        refine(&sim)
            .unwrap_err()
            .to_string()
            .starts_with("`octave_limits` = 1 bands is out of range")
    );
}
