//! The lane batch against independent references: exact solutions, one lane at a time,
//! the step matrices, and itself under other instruction sets.

use crate::*;
use ridemap_control::{
    Add, Bounds, ClippedLqr, Coefficients, DamperLaw, Groundhook, Passive, Sensed, Skyhook,
};
use ridemap_model::{QuarterCar, linalg::expm};

/// Recording without accumulating.
const RECORD_ONLY: Mode = Mode { accumulate: false, record: true };

fn plant() -> Plant {
    Plant { ms: 250.0, mu: 25.0, kt: 1e5 }
}

/// Exact response to a road step of height h from rest: x(t) = x_eq + e^{At}(0 − x_eq),
/// x_eq = [h, h, 0, 0]. The error at T shrinks with the scheme's order.
#[test]
fn convergence_order_on_a_road_step() {
    let (ks, cs, h, t_end) = (2e4, 1500.0, 0.01, 0.4);
    let car = QuarterCar::new(ks, cs).unwrap();
    let e = expm(&car.state_space().a, t_end);
    let exact: Vec<f64> =
        (0..4).map(|i| h * [1.0, 1.0, 0.0, 0.0][i] - h * (e[(i, 0)] + e[(i, 1)])).collect();
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let err = |n: usize| {
            let mut b = LaneBatch::new(plant(), &[(ks, cs)], Bounds::default(), t_end / n as f64);
            b.advance::<Passive, _>(scheme, &vec![h; n], Mode::STEP);
            let s = b.state(0);
            // Error in x_s relative to the step height.
            (s[0] - exact[0]).abs() / h
        };
        // Step counts in each scheme's asymptotic range, above round-off.
        let n = if scheme == Scheme::Euler { 4000 } else { 100 };
        let (e1, e2) = (err(n), err(2 * n));
        let order = (e1 / e2).log2();
        let want = scheme.order() as f64;
        assert!((order - want).abs() < 0.15, "{scheme}: order {order} ({e1:e}, {e2:e})");
    }
}

/// Lanes are independent: a lane gives the same bits alone or among others, and padding
/// does not leak.
#[test]
fn lanes_are_independent() {
    let pts: Vec<(f64, f64)> =
        (0..13).map(|i| (1e3 * (i + 1) as f64, 500.0 + 100.0 * i as f64)).collect();
    let road: Vec<f64> = (0..5000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
    let mut all = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
    all.advance::<Skyhook, _>(Scheme::Rk4, &road, Mode::ACCUMULATE);
    for (i, &p) in pts.iter().enumerate() {
        let mut one = LaneBatch::new(plant(), &[p], Bounds::default(), 1e-4);
        one.advance::<Skyhook, _>(Scheme::Rk4, &road, Mode::ACCUMULATE);
        assert_eq!(one.state(0), all.state(i));
        assert_eq!(one.sums(0), all.sums(i));
    }
    // Advancing in two blocks is the same as one.
    let mut split = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
    split.advance::<Skyhook, _>(Scheme::Rk4, &road[..1234], Mode::ACCUMULATE);
    split.advance::<Skyhook, _>(Scheme::Rk4, &road[1234..], Mode::ACCUMULATE);
    assert_eq!(split.state(5), all.state(5));
    assert_eq!(split.accumulated_steps(), 5000);
}

/// A reset batch is a new one: a second run after `reset` (with reserved records,
/// taken into reused vectors) gives the first run's bits.
#[test]
fn reset_batch_repeats_a_new_one() {
    let pts: Vec<(f64, f64)> =
        (0..LANES + 3).map(|i| (2e3 * (1 + i % 4) as f64, 400.0 + 80.0 * i as f64)).collect();
    let road: Vec<f64> = (0..3000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
    let mut b = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
    b.record_every(20);
    b.reserve_records(road.len() / 20);
    let mut first = Vec::new();
    let mut again = Vec::new();
    b.advance::<Skyhook, _>(Scheme::Euler, &road, Mode::RECORD);
    let state: Vec<_> = (0..pts.len()).map(|i| (b.state(i), b.sums(i))).collect();
    b.take_records_into(&mut first);
    b.reset();
    assert_eq!((b.accumulated_steps(), b.state(4), b.sums(4)), (0, [0.0; 4], [0.0; N_OUTPUTS]));
    b.advance::<Skyhook, _>(Scheme::Euler, &road, Mode::RECORD);
    assert_eq!(state, (0..pts.len()).map(|i| (b.state(i), b.sums(i))).collect::<Vec<_>>());
    b.take_records_into(&mut again);
    assert_eq!(first, again);
    assert_eq!(first.len(), pts.len());
    assert_eq!(first[3].0.len(), road.len() / 20 - 1);
}

/// With a road per lane column, lane `i` is bit for bit the lane of a one-point batch
/// over the shared road `road[·][i % LANES]`, recording or not, for both schemes.
#[test]
fn per_lane_roads_equal_shared_roads_column_by_column() {
    let pts: Vec<(f64, f64)> =
        (0..2 * LANES).map(|i| (1e3 * (1 + i % 5) as f64, 300.0 + 50.0 * i as f64)).collect();
    let rows: Vec<[f64; LANES]> = (0..2000)
        .map(|t| std::array::from_fn(|l| (((t + 37 * l) * 7919) % 1000) as f64 * 1e-5 - 5e-3))
        .collect();
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let mut all = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-4);
        all.record_every(10);
        all.advance::<Groundhook, _>(scheme, &rows[..700], Mode::ACCUMULATE);
        all.advance::<Groundhook, _>(scheme, &rows[700..], Mode::RECORD);
        let records = all.take_records();
        for (i, &p) in pts.iter().enumerate() {
            let column: Vec<f64> = rows.iter().map(|r| r[i % LANES]).collect();
            let mut one = LaneBatch::new(plant(), &[p], Bounds::default(), 1e-4);
            one.record_every(10);
            one.advance::<Groundhook, _>(scheme, &column[..700], Mode::ACCUMULATE);
            one.advance::<Groundhook, _>(scheme, &column[700..], Mode::RECORD);
            assert_eq!(one.state(0), all.state(i), "{scheme} lane {i}");
            assert_eq!(one.sums(0), all.sums(i), "{scheme} lane {i}");
            assert_eq!(one.take_records()[0], records[i], "{scheme} lane {i}");
        }
    }
}

/// The sums are the squares of the [`OUTPUTS`] forms of the state and force at the start
/// of each accumulated step, in physical units (`Σ x_s²`, `Σ a_s²` with `a_s` from the
/// state space, `Σ (x_s − x_u)²`, `Σ (x_u − z)²`), computed here step by step from the
/// lane's state: each output set's own forms, zero for the others.
#[test]
fn sums_are_the_outputs_squared() {
    let (pts, dt) = ([(1e4, 1e3), (2e3, 300.0)], 1e-3);
    let road: Vec<f64> = (0..400).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
    for set in [OutputSet::Study, OutputSet::Physical] {
        let mut b = LaneBatch::new(plant(), &pts, Bounds::default(), dt);
        b.set_outputs(set);
        let mut want = [[0.0; N_OUTPUTS]; 2];
        for &z in &road {
            for (i, &(ks, cs)) in pts.iter().enumerate() {
                let ss = ridemap_model::QuarterCar::new(ks, cs).unwrap().state_space();
                let x = b.state(i);
                for (k, out) in OUTPUTS.iter().enumerate() {
                    let (c, d) = out.physical(&ss);
                    let y: f64 = (0..4).map(|j| c[j] * x[j]).sum::<f64>() + d * z;
                    want[i][k] += y * y;
                }
            }
            b.advance::<Passive, _>(Scheme::Euler, &[z], Mode::ACCUMULATE);
        }
        for i in 0..2 {
            for (k, (got, want)) in b.sums(i).into_iter().zip(want[i]).enumerate() {
                if set.has(k) {
                    assert!(
                        (got / want - 1.0).abs() < 1e-9,
                        "{set:?} lane {i} output {k}: {got:e} vs {want:e}"
                    );
                } else {
                    assert_eq!(got, 0.0, "{set:?} lane {i} output {k}");
                }
            }
        }
    }
}

/// Recorded values are the triangular averages of the states at the start of each
/// step, and recording does not change the trajectory.
#[test]
fn records_block_means() {
    let pts = [(1e4, 1e3), (2e3, 300.0)];
    let road: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect();
    let mut rec = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-3);
    rec.record_every(10);
    let mut step = LaneBatch::new(plant(), &pts, Bounds::default(), 1e-3);
    let mut states = vec![Vec::new(); 2];
    for &z in &road {
        for (i, s) in states.iter_mut().enumerate() {
            s.push(step.state(i));
        }
        step.advance::<Skyhook, _>(Scheme::Euler, &[z], Mode::STEP);
    }
    rec.advance::<Skyhook, _>(Scheme::Euler, &road[..337], RECORD_ONLY);
    rec.advance::<Skyhook, _>(Scheme::Euler, &road[337..], RECORD_ONLY);
    assert_eq!(rec.state(1), step.state(1));
    let records = rec.take_records();
    assert!(rec.take_records().iter().all(|r| r.0.is_empty()));
    for (i, (xs, xu)) in records.iter().enumerate() {
        assert_eq!(xs.len(), 99);
        let weight = |j: usize| if j < 10 { j + 1 } else { 20 - j } as f64 / 110.0;
        for m in [0, 41, 98] {
            let want_s: f64 = (0..20).map(|j| weight(j) * states[i][10 * m + j][0]).sum();
            let want_u: f64 = (0..20).map(|j| weight(j) * states[i][10 * m + j][1]).sum();
            assert!((xs[m] - want_s).abs() <= 1e-13 * want_s.abs().max(1e-12), "{m}");
            assert!((xu[m] - want_u).abs() <= 1e-13 * want_u.abs().max(1e-12), "{m}");
        }
    }
}

fn run_isa<L: DamperLaw>(
    pts: &[(f64, f64)],
    road: &[f64],
    scheme: Scheme,
    isa: Isa,
    recording: bool,
) -> LaneBatch {
    let mut b = LaneBatch::new(plant(), pts, Bounds::default(), 1e-4);
    b.set_gains(&test_gains(pts));
    b.set_isa(isa);
    if recording {
        b.record_every(7);
        b.advance::<L, _>(scheme, road, Mode::RECORD);
    } else {
        b.advance::<L, _>(scheme, road, Mode::ACCUMULATE);
    }
    b
}

fn test_points() -> Vec<(f64, f64)> {
    // Three chunks: a pair for the two-chunk Euler path and a single one.
    (0..40).map(|i| (1e2 * 1.2f64.powi(i), 1e5 / 1.2f64.powi(i))).collect()
}

/// Feedback gains of the size an LQR gives (N/m, N·s/m), varying with the point.
fn test_gains(pts: &[(f64, f64)]) -> Vec<[f64; 5]> {
    pts.iter().map(|&(ks, cs)| [0.3 * ks, -2e4, -1.2 * cs, 0.4 * cs, 0.1 * ks]).collect()
}

fn test_road() -> Vec<f64> {
    (0..3000).map(|i| ((i * 7919) % 1000) as f64 * 1e-5 - 5e-3).collect()
}

/// The fused paths (AVX-512 and AVX2 + FMA) give the same bits for every law and
/// scheme, and so do the two-chunk and one-chunk Euler loops (plain and recording).
#[test]
fn fused_instruction_sets_agree_bit_for_bit() {
    let (pts, road) = (test_points(), test_road());
    fn check<L: DamperLaw>(pts: &[(f64, f64)], road: &[f64]) {
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let mut a = run_isa::<L>(pts, road, scheme, Isa::Detect, true);
            let mut b = run_isa::<L>(pts, road, scheme, Isa::Avx2, true);
            let c = run_isa::<L>(pts, road, scheme, Isa::Detect, false);
            for i in 0..pts.len() {
                assert_eq!(a.state(i), b.state(i), "{scheme} lane {i}");
                assert_eq!(a.sums(i), b.sums(i), "{scheme} lane {i}");
                assert_eq!(a.state(i), c.state(i), "{scheme} lane {i}, recording or not");
                assert_eq!(a.sums(i), c.sums(i), "{scheme} lane {i}, recording or not");
            }
            assert_eq!(a.take_records(), b.take_records());
        }
    }
    check::<Passive>(&pts, &road);
    check::<Skyhook>(&pts, &road);
    check::<Groundhook>(&pts, &road);
    check::<Add>(&pts, &road);
    check::<ClippedLqr>(&pts, &road);
}

/// Without FMA every multiply-add rounds twice instead of once: at most one extra
/// rounding of ½ ulp per operation and step. The scheme is stable (errors are not
/// amplified), so after `N` steps the paths differ by at most about (operations per
/// step) · ε · N relative to the state's scale; the bound below allows 64 ε N.
#[test]
fn baseline_differs_from_fused_by_rounding_alone() {
    let (pts, road) = (test_points(), test_road());
    let tol = 64.0 * f64::EPSILON * road.len() as f64;
    fn check<L: DamperLaw>(pts: &[(f64, f64)], road: &[f64], tol: f64) -> f64 {
        let mut worst = 0.0f64;
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let a = run_isa::<L>(pts, road, scheme, Isa::Detect, false);
            let b = run_isa::<L>(pts, road, scheme, Isa::Baseline, false);
            for i in 0..pts.len() {
                let (sa, sb) = (a.state(i), b.state(i));
                let scale = sa.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for k in 0..4 {
                    let d = (sa[k] - sb[k]).abs() / scale;
                    assert!(d <= tol, "{scheme} lane {i} state {k}: {d:e} > {tol:e}");
                    worst = worst.max(d);
                }
                for (k, (sa, sb)) in a.sums(i).into_iter().zip(b.sums(i)).enumerate() {
                    let name = OUTPUTS[k].name();
                    assert!((sa - sb).abs() <= tol * sa, "{scheme} lane {i} Σ{name}²");
                }
            }
        }
        worst
    }
    let worst = check::<Passive>(&pts, &road, tol)
        .max(check::<Skyhook>(&pts, &road, tol))
        .max(check::<Groundhook>(&pts, &road, tol))
        .max(check::<Add>(&pts, &road, tol))
        .max(check::<ClippedLqr>(&pts, &road, tol));
    // The paths must really differ where FMA exists, or this test tests nothing.
    #[cfg(target_arch = "x86_64")]
    if pulp::x86::V3::try_new().is_some() {
        assert!(worst > 0.0);
    }
}

/// Passive Euler in the batch is the step map Φ, Γ of the scheme, to round-off.
#[test]
fn batch_matches_step_matrices() {
    let car = QuarterCar::new(5e3, 800.0).unwrap();
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let (phi, gamma) = scheme.step_matrices(&car, 1e-3);
        let road = [0.01, -0.02, 0.005, 0.0, 0.03];
        let mut b = LaneBatch::new(plant(), &[(5e3, 800.0)], Bounds::default(), 1e-3);
        let mut x = [0.0; 4];
        for &z in &road {
            b.advance::<Passive, _>(scheme, &[z], Mode::STEP);
            x = std::array::from_fn(|i| {
                (0..4).map(|j| phi[(i, j)] * x[j]).sum::<f64>() + gamma[i] * z
            });
        }
        let s = b.state(0);
        for i in 0..4 {
            assert!((s[i] - x[i]).abs() < 1e-12 * x[i].abs().max(1e-6), "{scheme} {i}");
        }
    }
}

/// The laws that read the spring, the tyre and the road (`add`, `clipped-lqr`) in the
/// batch's scaled units equal forward Euler written in physical units, the law evaluated
/// on the physical state with the physical coefficients and gains: the kernel scales
/// every gain and reads every position right, to round-off.
#[test]
fn spring_and_gain_laws_match_textbook_euler() {
    fn check<L: DamperLaw>() {
        let (pts, road) = (test_points(), test_road());
        let gains = test_gains(&pts);
        let (p, dt) = (plant(), 1e-4);
        let mut b = LaneBatch::new(p, &pts, Bounds::default(), dt);
        b.set_gains(&gains);
        b.advance::<L, _>(Scheme::Euler, &road, Mode::STEP);
        for (i, (&(ks, cs), g)) in pts.iter().zip(&gains).enumerate() {
            let co = Coefficients::new(cs, Bounds::default()).with_spring(ks).with_gains(*g);
            let [mut xs, mut xu, mut vs, mut vu] = [0.0; 4];
            for &z in &road {
                let s = Sensed { vs, vu, travel: xs - xu, tyre: xu - z, road: z };
                let f = ks * (xs - xu) + L::force_with(&co, &s);
                (xs, xu, vs, vu) = (
                    xs + dt * vs,
                    xu + dt * vu,
                    vs - dt * f / p.ms,
                    vu + dt * (f + p.kt * (z - xu)) / p.mu,
                );
            }
            let got = b.state(i);
            let want = [xs, xu, vs, vu];
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..4 {
                let d = (got[k] - want[k]).abs() / scale;
                assert!(d < 1e-9, "{} lane {i} state {k}: {got:?} against {want:?}", L::INFO.name);
            }
        }
    }
    check::<Add>();
    check::<ClippedLqr>();
}
