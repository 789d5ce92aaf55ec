//! ISO 8608 roads of a waviness other than 2: a bank of first-order processes. Their
//! spectrum against the ISO formula, their filters against their spectra, the exact
//! discretisation against the aliased continuous spectrum, and the generated samples
//! against the sample sequence's spectrum.

use std::f64::consts::PI;

use ridemap_roads::{Iso8608Road, RoadModel, ShapingFilter};
use ridemap_spectral::Welch;

const V80: f64 = 200.0 / 9.0;

/// The ISO 8608 formula with a first-order cut-off, written here from the standard:
/// `Gd(n0) (n/n0)^-w` above the cut-off, `Gd(n0) n0^w (n² + n_c²)^(−w/2)` in all.
fn iso(gd0: f64, w: f64, nc: f64, n: f64) -> f64 {
    gd0 * 0.1f64.powf(w) * (n * n + nc * nc).powf(-0.5 * w)
}

/// The rational road follows the ISO formula within 1 % from 0 to 100 Hz (the spatial
/// frequency `100 / V`) at every waviness the model allows and across speeds and
/// cut-offs; without a cut-off (w > 2) the velocity's own floor at 0.011 cycle/m stands in
/// below that frequency, and the test compares from 0.011 cycle/m up.
#[test]
fn a_bank_follows_the_power_law_within_one_percent() {
    let mut worst: f64 = 0.0;
    for w in [1.0, 1.3, 1.5, 1.8, 1.95, 1.99, 2.05, 2.1, 2.5, 3.0, 3.5] {
        for speed in [1.0, 10.0, V80, 40.0] {
            for nc in [0.011, 0.05, 0.0] {
                if nc == 0.0 && w < 2.0 {
                    continue;
                }
                let road = Iso8608Road::custom(1e-4, w, speed, nc).unwrap();
                assert!(road.bank_states() > 0);
                let top = 100.0 / speed;
                let lo: f64 = if nc == 0.0 { 0.011 } else { 0.0 };
                for i in 0..=2000 {
                    let n = if i == 0 && lo == 0.0 {
                        0.0
                    } else {
                        let l0 = if lo == 0.0 { (nc / 100.0).log10() } else { lo.log10() };
                        10f64.powf(l0 + (top.log10() - l0) * i as f64 / 2000.0)
                    };
                    let want = iso(1e-4, w, nc, n);
                    let f = road.formula_psd(n);
                    if nc > 0.0 {
                        assert!((f / want - 1.0).abs() < 1e-12, "formula at {n}: {f} vs {want}");
                    }
                    let dev = (road.spatial_psd(n) / f - 1.0).abs();
                    assert!(dev < 0.01, "w {w}, V {speed}, nc {nc}, n {n}: {dev}");
                    if nc == 0.0 && n >= 0.11 {
                        // A decade above the velocity's floor, the pure power law.
                        let pure = 1e-4 * (n / 0.1).powf(-w);
                        assert!((road.spatial_psd(n) / pure - 1.0).abs() < 0.02, "{n}");
                    }
                    worst = worst.max(dev);
                }
            }
        }
    }
    eprintln!("largest deviation from the ISO formula up to 100 Hz: {worst:.2e}");
}

/// `x` complex as `(re, im)`; solves `(s I − A) X = B` for the `n × m` matrix `X` by
/// Gaussian elimination with partial pivoting and returns `C X` (one value per noise).
fn transfer(f: &ShapingFilter, s: (f64, f64)) -> Vec<(f64, f64)> {
    let (n, m) = (f.states(), f.inputs());
    let mut a: Vec<Vec<(f64, f64)>> = (0..n)
        .map(|i| {
            let mut row: Vec<(f64, f64)> = (0..n)
                .map(|j| {
                    let d = if i == j { 1.0 } else { 0.0 };
                    (d * s.0 - f.a[i * n + j], d * s.1)
                })
                .collect();
            row.extend((0..m).map(|j| (f.b_at(i, j), 0.0)));
            row
        })
        .collect();
    let mul = |x: (f64, f64), y: (f64, f64)| (x.0 * y.0 - x.1 * y.1, x.0 * y.1 + x.1 * y.0);
    let div = |x: (f64, f64), y: (f64, f64)| {
        let d = y.0 * y.0 + y.1 * y.1;
        ((x.0 * y.0 + x.1 * y.1) / d, (x.1 * y.0 - x.0 * y.1) / d)
    };
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| {
                a[i][col].0.hypot(a[i][col].1).total_cmp(&a[j][col].0.hypot(a[j][col].1))
            })
            .unwrap();
        a.swap(col, p);
        for i in col + 1..n {
            let factor = div(a[i][col], a[col][col]);
            for j in col..n + m {
                let t = mul(factor, a[col][j]);
                a[i][j] = (a[i][j].0 - t.0, a[i][j].1 - t.1);
            }
        }
    }
    let mut x = vec![vec![(0.0, 0.0); m]; n];
    for i in (0..n).rev() {
        for k in 0..m {
            let mut v = a[i][n + k];
            for j in i + 1..n {
                let t = mul(a[i][j], x[j][k]);
                v = (v.0 - t.0, v.1 - t.1);
            }
            x[i][k] = div(v, a[i][i]);
        }
    }
    (0..m)
        .map(|k| {
            (0..n).fold((f.d[k], 0.0), |acc, i| {
                (acc.0 + f.c[i] * x[i][k].0, acc.1 + f.c[i] * x[i][k].1)
            })
        })
        .collect()
}

fn power(t: &[(f64, f64)]) -> f64 {
    t.iter().map(|v| v.0 * v.0 + v.1 * v.1).sum()
}

fn roads() -> Vec<Iso8608Road> {
    vec![
        Iso8608Road::custom(1e-4, 1.5, V80, 0.011).unwrap(),
        Iso8608Road::custom(1e-4, 2.5, V80, 0.011).unwrap(),
        Iso8608Road::custom(1e-4, 3.0, 10.0, 0.0).unwrap(),
    ]
}

/// The state-space filters the engine composes with the car say what the PSD formulas
/// say: the continuous `noise/π Σ_j |C (jω − A)⁻¹ B_j|²` is the road's temporal PSD, and
/// the discrete `noise dt/π Σ_j |C (e^{jω dt} − A)⁻¹ B_j|²` the sample sequence's.
#[test]
fn the_filters_have_the_road_spectra() {
    for road in roads() {
        let v = 2.0 * PI * road.speed();
        let k = road.continuous();
        for dt in [1e-3, 1e-2] {
            let d = road.discrete(dt);
            for i in 0..200 {
                let w = 10f64.powf(-1.0 + 3.5 * i as f64 / 200.0);
                let c = k.noise / PI * power(&transfer(&k, (0.0, w)));
                let want = road.spatial_psd(w / v) / v;
                assert!((c / want - 1.0).abs() < 1e-10, "{w}: {c} vs {want}");
                if w < PI / dt {
                    let q = ((w * dt).cos(), (w * dt).sin());
                    let s = d.noise * dt / PI * power(&transfer(&d, q));
                    let want = road.one_sided_psd(w, dt);
                    assert!((s / want - 1.0).abs() < 1e-9, "{w} at {dt}: {s} vs {want}");
                }
            }
        }
    }
}

/// The samples are the continuous road's at `t = n dt` (the discretisation is exact): the
/// sample sequence's PSD is the continuous spectrum aliased, `Σ_m S(ω + 2πm/dt)` (summed to
/// |m| = 2·10⁵, the `ω⁻²` tail beyond it added in closed form).
#[test]
fn the_discretisation_is_exact() {
    for road in roads() {
        let v = 2.0 * PI * road.speed();
        let s = |w: f64| road.spatial_psd(w.abs() / v) / v;
        for dt in [1e-3, 5e-3] {
            let big = 2e5;
            let omega_s = 2.0 * PI / dt;
            // The tail's level A in S ≈ A ω⁻² (0 for w > 2, whose S falls as ω⁻⁴).
            let far = 1e9;
            let tail_a = s(far) * far * far;
            for w in [0.3, 3.0, 30.0, 300.0, 0.9 * PI / dt] {
                let mut sum = s(w);
                for m in 1..=big as i64 {
                    let m = m as f64;
                    sum += s(w + m * omega_s) + s(w - m * omega_s);
                }
                sum += 2.0 * tail_a / (omega_s * omega_s * big);
                let got = road.one_sided_psd(w, dt);
                assert!(
                    (got / sum - 1.0).abs() < 1e-7,
                    "{} at {w}, {dt}: {got} vs {sum}",
                    road.describe()
                );
            }
        }
    }
}

/// The generated samples have the sample sequence's PSD: Welch over 16 records of 2²⁰
/// samples at dt = 1e-3 s, in bands from 0.5 to 400 Hz, within 4 standard errors (the
/// spread over records). The bands start at bin 33, where Hann's smoothing of these
/// spectra (at most `ω⁻³`) is below 1e-3.
#[test]
fn the_samples_have_the_spectrum() {
    let (dt, l, len, records) = (1e-3, 65_536, 1 << 20, 16);
    let welch = Welch { segment_len: l, ..Welch::default() };
    for (i, road) in roads().into_iter().enumerate() {
        let mut stream = road.stream(2026, i as u64, dt);
        let mut z = vec![0.0; len];
        let mut spectra = Vec::new();
        for _ in 0..records {
            stream.fill(&mut z);
            spectra.push(welch.psd(&z, dt).unwrap());
        }
        for hz in [(0.5, 1.0), (1.0, 4.0), (4.0, 16.0), (16.0, 64.0), (64.0, 400.0)] {
            let t = l as f64 * dt;
            let band = ((hz.0 * t).ceil() as usize, (hz.1 * t).ceil() as usize);
            let psd: Vec<f64> =
                (band.0..band.1).map(|k| road.one_sided_psd(spectra[0].w(k), dt)).collect();
            let r: Vec<f64> = spectra
                .iter()
                .map(|s| {
                    (band.0..band.1).map(|k| s.values[k] / psd[k - band.0]).sum::<f64>()
                        / (band.1 - band.0) as f64
                })
                .collect();
            let m = r.iter().sum::<f64>() / r.len() as f64;
            let se = (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (r.len() - 1) as f64).sqrt()
                / (r.len() as f64).sqrt();
            eprintln!(
                "w = {}: {hz:?} Hz: G/G_seq = {m:.5} ± {se:.5} (z = {:+.2})",
                road.waviness(),
                (m - 1.0) / se
            );
            assert!((m - 1.0).abs() < 4.0 * se, "w = {}, {hz:?} Hz: {m} ± {se}", road.waviness());
        }
    }
}
