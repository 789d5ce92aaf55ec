//! Pareto fronts (MISSION §11): the non-dominated set by hand, and the passive car's exact
//! front refined between the cells against the exact optima of each objective.

use ridemap_engine::control::Control;
use ridemap_engine::objectives::{Objective, RMS_H1, ROADHOLD, TRAVEL_RMS};
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::pareto::{Front, exact_front, map_fronts, non_dominated, pair};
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
        // Filtered on the estimates: no cell of the law's map beats a listed point in both,
        // and each carries its standard errors.
        let m = result.maps.iter().find(|m| m.control == law.law).unwrap();
        for p in &front.points {
            assert!(p.comfort.se > 0.0 && p.road.se > 0.0);
            assert!(!m.cells.iter().any(|cell| {
                cell.get(&ACC_W_RMS).value < p.comfort.value
                    && cell.get(&TYRE_LOAD_RMS).value < p.road.value
            }));
        }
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

// ---------------------------------------------------------------------------------------
// The exact front against dense scans of its box (issue 24): the scan, its values and the
// domination check are this file's own; only the value of the function at a point comes
// from the engine (`PassiveSolution`, through `exact_at`).

use ridemap_engine::MapResult;
use ridemap_engine::model::PeakSearch;
use ridemap_engine::plan::Planner;
use ridemap_engine::spec::Vehicle;

/// How far (relative, in both objectives at once) a listed point may be beaten.
const DOMINATION_TOL: f64 = 1e-6;

/// A passive-only map of the study's settings over `grid` with `vehicle`.
fn passive_spec(grid: Grid, vehicle: Vehicle) -> MapSpec {
    MapSpec {
        grid,
        vehicle,
        laws: vec![LawRun { law: Control::Passive, duration: 20.0 }],
        runs: 2,
        ..MapSpec::default()
    }
}

/// A map of `spec` with only its exact cells, computed here (no simulation: the exact
/// front reads only the exact cells).
fn exact_map(spec: MapSpec) -> MapResult {
    let exact =
        spec.grid.cells().iter().map(|&(ks, cs)| exact_at(&spec, ks, cs).unwrap()).collect();
    MapResult { spec, exact, maps: Vec::new(), companions: Vec::new(), threads: 1, seconds: 0.0 }
}

/// `(k_s, c_s, comfort, road holding)` at every point of an `n × n` log-spaced scan of the
/// grid's box (edges included) that meets the map's constraints, on every core.
fn dense_scan(spec: &MapSpec, n: usize) -> Vec<(f64, f64, f64, f64)> {
    let g = spec.grid;
    let (k0, k1) = (g.ks.at(0).ln(), g.ks.at(g.ks.len() - 1).ln());
    let (c0, c1) = (g.cs.at(0).ln(), g.cs.at(g.cs.len() - 1).ln());
    let at = |lo: f64, hi: f64, i: usize| (lo + (hi - lo) * i as f64 / (n - 1) as f64).exp();
    let (c, r) = pair(spec);
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let rows: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n * n);
    std::thread::scope(|s| {
        let handles: Vec<_> = rows
            .chunks(n.div_ceil(threads))
            .map(|chunk| {
                s.spawn(move || {
                    let mut v = Vec::new();
                    for &i in chunk {
                        for j in 0..n {
                            let (ks, cs) = (at(k0, k1, i), at(c0, c1, j));
                            let car = spec.vehicle.at(ks, cs).build().unwrap();
                            let search = PeakSearch::default();
                            let sol = Planner::new(&*spec.road).estimator().passive(
                                car,
                                &*spec.road,
                                &search,
                            );
                            let value = |o: &Objective| sol.value(o).unwrap();
                            if spec.constraints.admits(value) {
                                v.push((ks, cs, value(c), value(r)));
                            }
                        }
                    }
                    v
                })
            })
            .collect();
        for h in handles {
            out.extend(h.join().unwrap());
        }
    });
    out
}

/// The listed points that some scan point beats by more than `tol` (relative) in both
/// objectives, with their best such beater: `(point, beater)`.
fn dominated(
    front: &Front,
    scan: &[(f64, f64, f64, f64)],
    tol: f64,
) -> Vec<[(f64, f64, f64, f64); 2]> {
    // Scan sorted by comfort, with the running minimum of road holding.
    let mut s: Vec<(f64, f64, f64, f64)> = scan.to_vec();
    s.sort_by(|a, b| a.2.total_cmp(&b.2));
    let mut best: Vec<usize> = Vec::with_capacity(s.len());
    for i in 0..s.len() {
        let keep = best.last().is_some_and(|&b: &usize| s[b].3 <= s[i].3);
        best.push(if keep { *best.last().unwrap() } else { i });
    }
    let mut out = Vec::new();
    for p in &front.points {
        let (c, r) = (p.comfort.value, p.road.value);
        // Scan points with comfort < c (1 - tol).
        let n = s.partition_point(|q| q.2 < c * (1.0 - tol));
        if n > 0 && s[best[n - 1]].3 < r * (1.0 - tol) {
            out.push([(p.ks, p.cs, c, r), s[best[n - 1]]]);
        }
    }
    out
}

/// Checks `result`'s refined exact front: strictly sorted, the exact values at its points,
/// no point beaten beyond [`DOMINATION_TOL`] by a feasible point of an `n × n` scan or by a
/// feasible map cell, and both objectives' refined optima (`optimize --exact`'s) at its
/// ends to 1e-7.
fn check_exact_front(result: &MapResult, n: usize) -> Front {
    let spec = &result.spec;
    let (c, r) = pair(spec);
    let t = std::time::Instant::now();
    let front = exact_front(result, 32).unwrap();
    let seconds = t.elapsed().as_secs_f64();
    assert!(front.exact && front.refined && front.law == Control::Passive);
    assert!(front.points.len() >= 10, "{} points", front.points.len());
    for w in front.points.windows(2) {
        assert!(w[0].comfort.value < w[1].comfort.value && w[0].road.value > w[1].road.value);
    }
    for p in &front.points {
        let e = exact_at(spec, p.ks, p.cs).unwrap();
        assert_eq!((e[c], e[r]), (p.comfort.value, p.road.value));
        assert!(spec.constraints.feasible_exact(&e), "({}, {}) infeasible", p.ks, p.cs);
    }
    let t = std::time::Instant::now();
    let mut scan = dense_scan(spec, n);
    let scan_seconds = t.elapsed().as_secs_f64();
    scan.extend(
        spec.grid
            .cells()
            .iter()
            .zip(&result.exact)
            .filter(|(_, e)| spec.constraints.feasible_exact(e))
            .map(|(&(ks, cs), e)| (ks, cs, e[c], e[r])),
    );
    let bad = dominated(&front, &scan, DOMINATION_TOL);
    let passive = LawRun { law: Control::Passive, duration: 20.0 };
    let ends =
        [c, r].map(|o| refine(&RefineSpec::new(spec.clone(), passive, o, true)).unwrap().optimum);
    let (first, last) = (front.points.first().unwrap(), front.points.last().unwrap());
    eprintln!(
        "{} points in {seconds:.2} s (scan {n}², {scan_seconds:.1} s), {} dominated (closest \
         {:+.2e}); {} {:.10} (refined {:.10}), {} {:.10} (refined {:.10} at ({:.6e}, {:.6e}))",
        front.points.len(),
        bad.len(),
        closest(&front, &scan),
        c.name,
        first.comfort.value,
        ends[0].value,
        r.name,
        last.road.value,
        ends[1].value,
        ends[1].ks,
        ends[1].cs,
    );
    assert!(bad.is_empty(), "dominated (point, beater): {:?}", &bad[..bad.len().min(10)]);
    assert!(
        (first.comfort.value / ends[0].value - 1.0).abs() < 1e-7,
        "{} vs {}",
        first.comfort.value,
        ends[0].value
    );
    assert!(
        (last.road.value / ends[1].value - 1.0).abs() < 1e-7,
        "{} vs {}",
        last.road.value,
        ends[1].value
    );
    front
}

/// The most any scan point beats a listed point by in both objectives at once:
/// `max_p max_q min((c_p − c_q) / c_p, (r_p − r_q) / r_p)` (negative: nothing beats any).
fn closest(front: &Front, scan: &[(f64, f64, f64, f64)]) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    for p in &front.points {
        for q in scan {
            let by = ((p.comfort.value - q.2) / p.comfort.value)
                .min((p.road.value - q.3) / p.road.value);
            worst = worst.max(by);
        }
    }
    worst
}

/// A small deterministic generator (SplitMix64) for the property test's cases.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Log-uniform in `[lo, hi]`.
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi / lo).ln() * self.next()).exp()
    }
}

/// Over random cars (masses, tyre stiffness) and boxes (fixed seeds): the exact front has
/// no point beaten by more than 1e-6 (relative, in both objectives) by a 120 × 120 scan of
/// its box or by a map cell, and both refined optima are on it.
#[test]
fn the_exact_front_is_a_front_on_random_cars_and_boxes() {
    let mut rng = SplitMix(24);
    for case in 0..6 {
        let vehicle = Vehicle {
            ms: rng.log_uniform(150.0, 600.0),
            mu: rng.log_uniform(15.0, 80.0),
            kt: rng.log_uniform(5e4, 5e5),
        };
        let (ks_lo, ks_span) = (rng.log_uniform(1e2, 3e4), rng.log_uniform(10.0, 1e3));
        let (cs_lo, cs_span) = (rng.log_uniform(1e2, 3e3), rng.log_uniform(10.0, 1e3));
        let points = 4 + (rng.next() * 6.0) as usize;
        let grid = Grid {
            ks: LogAxis::new(ks_lo, ks_lo * ks_span, points).unwrap(),
            cs: LogAxis::new(cs_lo, cs_lo * cs_span, points).unwrap(),
        };
        eprintln!("case {case}: {vehicle:?}, {grid:?}");
        check_exact_front(&exact_map(passive_spec(grid, vehicle)), 120);
    }
}

/// The default 9-point map's box (1e2 to 1e5 N/m and N·s/m, the study's car): the exact
/// front against a 300 × 300 scan (issue 24's check).
#[test]
fn the_default_map_exact_front_survives_a_300_by_300_scan() {
    let axis = LogAxis::new(1e2, 1e5, 9).unwrap();
    check_exact_front(
        &exact_map(passive_spec(Grid { ks: axis, cs: axis }, Vehicle::default())),
        300,
    );
}

/// A physical road (ISO 8608 class C at 80 km/h: `acc_w_rms` against `tyre_load_rms`) with
/// a working-space constraint that binds on part of the box (the median cell's travel):
/// the exact front of the feasible points against a 100 × 100 scan's feasible points.
#[test]
fn the_exact_front_on_a_physical_road_with_a_constraint() {
    use ridemap_engine::optima::{Constraints, TRAVEL_SIGMAS};
    use ridemap_engine::roads::Iso8608Road;
    let mut spec = passive_spec(
        Grid { ks: LogAxis::new(3e3, 3e5, 7).unwrap(), cs: LogAxis::new(2e2, 2e4, 7).unwrap() },
        Vehicle::default(),
    );
    spec.road = std::sync::Arc::new(Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap());
    let mut travel: Vec<f64> = spec
        .grid
        .cells()
        .iter()
        .map(|&(ks, cs)| TRAVEL_SIGMAS * exact_at(&spec, ks, cs).unwrap()[&TRAVEL_RMS])
        .collect();
    travel.sort_by(f64::total_cmp);
    spec.constraints =
        Constraints { max_travel: Some(travel[travel.len() / 2]), ..Default::default() };
    let front = check_exact_front(&exact_map(spec), 60);
    assert!(front.points.iter().all(|p| p.travel.is_some()));
}
