//! Issue 24 items 1 and 8 as a user meets them: `roadhold` across the tie of its two peaks,
//! `optimize --exact` against the true optimum, and the extreme cars whose peaks lay
//! outside the old scan or were too sharp for it. Every reference here is the test's
//! own and shares no code with ridemap: the peaks are the stationary points of
//! `|H|² = N(s) / D(s)` in `s = w²` from the equations of motion, `rms_h1` a quadrature
//! of the same `|H1|²`.

mod common;

use std::f64::consts::PI;

use common::{ridemap_in, scratch};

/// A car's parameters: M_s, M_u, k_u, k_s, c_s.
#[derive(Debug, Clone, Copy)]
struct Car {
    ms: f64,
    mu: f64,
    kt: f64,
    ks: f64,
    cs: f64,
}

fn car(ks: f64, cs: f64) -> Car {
    Car { ms: 250.0, mu: 25.0, kt: 1e5, ks, cs }
}

/// `(|H|², d ln |H|² / ds)` at `s = w²`, for `H2 − 1` (`wheel`) or `H1`:
/// `Δ = (k_u − M_u s)(k_s − M_s s) − k_s M_s s + j c_s w (k_u − (M_s + M_u) s)`,
/// `H1 = k_u (k_s + j c_s w) / Δ`, `H2 − 1 = s ((M_s + M_u)(k_s + j c_s w) − M_s M_u s) / Δ`.
fn response(c: Car, wheel: bool, s: f64) -> (f64, f64) {
    let Car { ms, mu, kt, ks, cs } = c;
    let m = ms + mu;
    let re = (kt - mu * s) * (ks - ms * s) - ks * ms * s;
    let dre = -mu * (ks - ms * s) - ms * (kt - mu * s) - ks * ms;
    let im2 = cs * cs * s * (kt - m * s).powi(2);
    let dim2 = cs * cs * (kt - m * s).powi(2) - 2.0 * m * cs * cs * s * (kt - m * s);
    let (d, dd) = (re * re + im2, 2.0 * re * dre + dim2);
    let (n, dn) = if wheel {
        let a = (m * ks - ms * mu * s).powi(2) + m * m * cs * cs * s;
        let da = -2.0 * ms * mu * (m * ks - ms * mu * s) + m * m * cs * cs;
        (s * s * a, 2.0 * s * a + s * s * da)
    } else {
        (kt * kt * (ks * ks + cs * cs * s), kt * kt * cs * cs)
    };
    (n / d, dn / n - dd / d)
}

/// The local maxima `(value, hz)` of `|H|` over `s` in `[s0, s1]`: where the log-derivative
/// changes sign from + to − on `n` log-spaced points, bisected in ln s to the
/// floating-point limit.
fn maxima(c: Car, wheel: bool, s0: f64, s1: f64, n: usize) -> Vec<(f64, f64)> {
    let (l0, l1) = (s0.ln(), s1.ln());
    let at = |i: usize| l0 + (l1 - l0) * i as f64 / n as f64;
    let slope = |u: f64| response(c, wheel, u.exp()).1;
    let mut out = Vec::new();
    let mut prev = slope(at(0));
    for i in 1..=n {
        let next = slope(at(i));
        if prev > 0.0 && next <= 0.0 {
            let (mut a, mut b) = (at(i - 1), at(i));
            loop {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                if slope(m) > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            let (va, vb) = (response(c, wheel, a.exp()).0, response(c, wheel, b.exp()).0);
            let (u, v) = if va >= vb { (a, va) } else { (b, vb) };
            out.push((v.sqrt(), (0.5 * u).exp() / (2.0 * PI)));
        }
        prev = next;
    }
    out
}

/// The global maximum `(value, hz)` of `|H2 − 1|` (`wheel`) or `|H1|` over every
/// frequency: the local maxima over w in 1e-12–1e12 rad/s, and the limits at DC and at
/// infinity (`|H2 − 1|`: 0 and 1; `|H1|`: 1 and 0).
fn reference_peak(c: Car, wheel: bool) -> (f64, f64) {
    let limits =
        if wheel { [(0.0, 0.0), (1.0, f64::INFINITY)] } else { [(1.0, 0.0), (0.0, f64::INFINITY)] };
    maxima(c, wheel, 1e-24, 1e24, 400_000)
        .into_iter()
        .chain(limits)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap()
}

/// `roadhold` of a car of the optimiser's box (k_s, c_s in 1e2–1e5, the study's masses
/// and tyre: every stationary point lies in w 0.01–1e4 rad/s), a lighter scan.
fn roadhold_in_box(c: Car) -> f64 {
    maxima(c, true, 1e-4, 1e8, 8000).into_iter().map(|m| m.0).fold(1.0, f64::max)
}

/// `rms_h1 = ∫₀^∞ |H1|² dw` by composite Simpson in ln w over 1e-5–1e5 rad/s (40 000
/// intervals) of the reference's `|H1|²`, with the tails: `|H1| = 1` below, and
/// `|H1|² → (k_u c_s / (M_s M_u))² / w⁶` above.
fn reference_rms_h1(c: Car) -> f64 {
    let (w0, w1, n) = (1e-5f64, 1e5f64, 40_000);
    let (l0, l1) = (w0.ln(), w1.ln());
    let h = (l1 - l0) / n as f64;
    let sum: f64 = (0..=n)
        .map(|i| {
            let w = (l0 + h * i as f64).exp();
            let wt = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            wt * response(c, false, w * w).0 * w
        })
        .sum();
    let tail = (c.kt * c.cs / (c.ms * c.mu)).powi(2) / (5.0 * w1.powi(5));
    sum * h / 3.0 + w0 + tail
}

fn json(d: &std::path::Path, args: &[&str]) -> serde_json::Value {
    let out = ridemap_in(d, args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn analytic(d: &std::path::Path, c: Car) -> std::process::Output {
    let s = |x: f64| format!("{x:e}");
    ridemap_in(
        d,
        &[
            "analytic",
            "--ks",
            &s(c.ks),
            "--cs",
            &s(c.cs),
            "--ms",
            &s(c.ms),
            "--mu",
            &s(c.mu),
            "--kt",
            &s(c.kt),
            "--json",
        ],
    )
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// The references' own check: the quadrature gives MISSION §2's 8.50131 at (1000,
/// 1000), and the peaks of a car whose |H1| is a known second-order resonance (a rigid
/// wheel, k_u = 1e16: |H1| = |k_s + j c_s w| / |k_s − M_s w² + j c_s w|, whose peak is
/// closed-form) agree with it.
#[test]
fn the_references_are_right() {
    assert!((reference_rms_h1(car(1000.0, 1000.0)) - 8.50131).abs() < 0.5e-5);
    let (ms, ks, cs) = (250.0, 1e4, 300.0);
    let (peak, _) = reference_peak(Car { ms, mu: 25.0, kt: 1e16, ks, cs }, false);
    // The closed form's maximum on a grid of step 1e-5 rad/s (its peak, ζ ≈ 0.1, is
    // resolved to about 3e-10).
    let f = |w: f64| {
        let n = ks * ks + (cs * w).powi(2);
        (n / ((ks - ms * w * w).powi(2) + (cs * w).powi(2))).sqrt()
    };
    let best = (1..2_000_000).map(|i| f(i as f64 * 1e-5)).fold(0.0, f64::max);
    assert!(rel(peak, best) < 1e-9, "{peak} vs {best}");
}

/// Item 1: `analytic`'s `roadhold` across the tie of the ≈2.7 Hz and ≈12 Hz peaks, 61
/// points of k_s 44527–44533 at c_s = 4347 (the lead of one peak over the other within
/// ±3e-5; the old search was up to 1e-5 low here), equals the reference to 1e-9.
#[test]
fn analytic_roadhold_across_the_tie() {
    let d = scratch("peaks", "tie");
    let mut leads = [false, false];
    for i in 0..=60 {
        let c = car(44_527.0 + 0.1 * i as f64, 4347.0);
        let out = analytic(&d, c);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let (want, hz) = reference_peak(c, true);
        leads[usize::from(hz > 6.0)] = true;
        let got = v["roadhold"].as_f64().unwrap();
        assert!(rel(got, want) < 1e-9, "{c:?}: {got} vs {want} at {hz} Hz");
        assert!(rel(v["roadhold_hz"].as_f64().unwrap(), hz) < 1e-6, "{c:?}: {v}");
    }
    assert_eq!(leads, [true, true], "the walk crosses the tie");
}

/// A zooming scan for the minimum of `f` over the box `[lo, hi]` (a smooth `f`): a grid
/// of 33 × 33, then the box of ±4 cells around the best, clipped to the original box,
/// until the cells are below 1e-10.
fn zoom(f: &dyn Fn(f64, f64) -> f64, lo: [f64; 2], hi: [f64; 2]) -> (f64, [f64; 2]) {
    let n = 33;
    let (mut a, mut b) = (lo, hi);
    let mut best = (f64::INFINITY, lo);
    for _ in 0..200 {
        let h = [(b[0] - a[0]) / (n - 1) as f64, (b[1] - a[1]) / (n - 1) as f64];
        for i in 0..n {
            for j in 0..n {
                let x = [a[0] + h[0] * i as f64, a[1] + h[1] * j as f64];
                let v = f(x[0], x[1]);
                if v < best.0 {
                    best = (v, x);
                }
            }
        }
        if h[0].max(h[1]) < 1e-10 {
            break;
        }
        for k in 0..2 {
            a[k] = (best.1[k] - 4.0 * h[k]).max(lo[k]);
            b[k] = (best.1[k] + 4.0 * h[k]).min(hi[k]);
        }
    }
    best
}

/// The minimax of `roadhold` over the box in (ln k_s, ln c_s): a zooming scan of the
/// reference locates the valley; there the two peaks tie (the maximum of two smooth
/// functions is least on the curve where they are equal, unless one alone has an
/// interior minimum below the other, which the scan would show): along that curve,
/// `c_s(k_s)` by bisection of the peaks' difference, the tied value minimised over
/// ln k_s by golden section. Checked as the minimum: no point of a ring around it, nor of
/// the scan, is lower.
fn true_roadhold_optimum(lo: [f64; 2], hi: [f64; 2]) -> (f64, [f64; 2]) {
    let f = |x: f64, y: f64| roadhold_in_box(car(x.exp(), y.exp()));
    // The valley: a coarse zoom (it stops near the tie curve, not at the optimum).
    let mut coarse = (f64::INFINITY, lo);
    let (mut a, mut b) = (lo, hi);
    for _ in 0..6 {
        let n = 33;
        let h = [(b[0] - a[0]) / (n - 1) as f64, (b[1] - a[1]) / (n - 1) as f64];
        for i in 0..n {
            for j in 0..n {
                let x = [a[0] + h[0] * i as f64, a[1] + h[1] * j as f64];
                let v = f(x[0], x[1]);
                if v < coarse.0 {
                    coarse = (v, x);
                }
            }
        }
        for k in 0..2 {
            a[k] = (coarse.1[k] - 6.0 * h[k]).max(lo[k]);
            b[k] = (coarse.1[k] + 6.0 * h[k]).min(hi[k]);
        }
    }
    // The two peaks near the valley, low and high frequency.
    let peaks = |x: f64, y: f64| {
        let m = maxima(car(x.exp(), y.exp()), true, 1e-4, 1e8, 8000);
        let low = m.iter().filter(|p| p.1 < 6.0).map(|p| p.0).fold(0.0, f64::max);
        let high = m.iter().filter(|p| p.1 >= 6.0).map(|p| p.0).fold(0.0, f64::max);
        (low, high)
    };
    // On the tie: c_s where the peaks are equal, for ln k_s = x.
    let tie = |x: f64| {
        let (mut a, mut b) = (coarse.1[1] - 0.2, coarse.1[1] + 0.2);
        let sign = |y: f64| {
            let (l, h) = peaks(x, y);
            l > h
        };
        let sa = sign(a);
        assert_ne!(sa, sign(b), "the tie is bracketed at ln k_s = {x}");
        loop {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if sign(m) == sa { a = m } else { b = m }
        }
        let y = 0.5 * (a + b);
        (f(x, y), y)
    };
    let (mut a, mut b) = (coarse.1[0] - 0.2, coarse.1[0] + 0.2);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (c, d) = (b - r * (b - a), a + r * (b - a));
        if tie(c).0 < tie(d).0 { b = d } else { a = c }
    }
    let x = 0.5 * (a + b);
    let (value, y) = tie(x);
    assert!(
        value <= coarse.0 + 1e-12,
        "the tie's minimum {value} is below the scan's {}",
        coarse.0
    );
    for k in 0..64 {
        let t = 2.0 * PI * k as f64 / 64.0;
        let around = f(x + 1e-4 * t.cos(), y + 1e-4 * t.sin());
        assert!(around >= value * (1.0 - 1e-12), "{around} below {value} near the optimum");
    }
    (value, [x, y])
}

/// Item 1's `optimize --exact`, and `rms_h1`'s: the value it reports is the reference at
/// its own point to 1e-9, and within 1e-7 of the true optimum over the box (never below
/// it by more than the references' agreement).
#[test]
fn optimize_exact_reaches_the_true_optimum() {
    let d = scratch("peaks", "optimize");
    let (lo, hi) = ([1e2f64.ln(), 1e2f64.ln()], [1e5f64.ln(), 1e5f64.ln()]);
    for objective in ["roadhold", "rms_h1"] {
        let v = json(
            &d,
            &["optimize", "--control", "passive", "--objective", objective, "--exact", "--json"],
        );
        let c = car(v["k_s"].as_f64().unwrap(), v["c_s"].as_f64().unwrap());
        let got = v["value"].as_f64().unwrap();
        let (there, (best, x)) = if objective == "roadhold" {
            (reference_peak(c, true).0, true_roadhold_optimum(lo, hi))
        } else {
            let f = |x: f64, y: f64| reference_rms_h1(car(x.exp(), y.exp()));
            (reference_rms_h1(c), zoom(&f, lo, hi))
        };
        eprintln!(
            "{objective}: optimize {got:.12} at ({}, {}), reference there {there:.12}; \
             true optimum {best:.12} at ({:.4}, {:.4})",
            c.ks,
            c.cs,
            x[0].exp(),
            x[1].exp()
        );
        assert!(rel(got, there) < 1e-9, "{objective}: {got} at {c:?}, reference {there}");
        assert!(got <= best * (1.0 + 1e-7), "{objective}: {got} vs the optimum {best}");
        assert!(got >= best * (1.0 - 1e-9), "{objective}: {got} below the optimum {best}");
    }
}

/// Item 8: a wheel mode above the old scan's 1 kHz (k_u = 1e9: 68.2 at 999.99 Hz for
/// 158.1 at 1006.6 Hz; M_u = 1e-3), and resonances too sharp for it (k_s = 0.1,
/// c_s = 1e-6): `analytic` answers both peaks to 1e-9 of the reference, or refuses with
/// exit 2 naming the parameters.
#[test]
fn extreme_cars_are_exact_or_refused() {
    let d = scratch("peaks", "extreme");
    for c in [
        Car { kt: 1e9, ..car(1e3, 1e3) },
        Car { mu: 1e-3, ..car(1e3, 1e3) },
        Car { mu: 1e-3, ..car(1e4, 1e3) },
        car(0.1, 1e-6),
    ] {
        let out = analytic(&d, c);
        let err = String::from_utf8_lossy(&out.stderr);
        if out.status.code() == Some(2) {
            assert!(out.stdout.is_empty());
            for want in [format!("k_s = {}", c.ks), format!("c_s = {}", c.cs)] {
                assert!(err.contains(&want), "{c:?}: `{want}` not in {err}");
            }
            continue;
        }
        assert!(out.status.success(), "{c:?}: {err}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for (name, hz_name, wheel) in
            [("roadhold", "roadhold_hz", true), ("peak_h1", "peak_hz", false)]
        {
            let (want, hz) = reference_peak(c, wheel);
            let got = if wheel {
                v[name].as_f64().unwrap()
            } else {
                // analytic prints where |H1| peaks, not its value: the reference's value
                // there must be the peak's.
                let w = 2.0 * PI * v[hz_name].as_f64().unwrap();
                response(c, false, w * w).0.sqrt()
            };
            assert!(rel(got, want) < 1e-9, "{c:?} {name}: {got} vs {want} at {hz} Hz ({v})");
            if hz > 0.0 {
                assert!(rel(v[hz_name].as_f64().unwrap(), hz) < 1e-6, "{c:?} {hz_name}: {v}");
            }
        }
    }
}
