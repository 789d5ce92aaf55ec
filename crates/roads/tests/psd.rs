//! Pins the roads' PSD conventions: for the white road (MISSION §4) the Welch spectrum of a
//! generated record equals `sigma² dt / π` per rad/s across the band, within its standard
//! error; for the ISO 8608 roads (MISSION §10) it is the ISO spectrum at the vehicle's
//! speed, and `one_sided_psd` that of the sample sequence.

use std::f64::consts::PI;

use rand_distr::{Distribution, StandardNormal};
use ridemap_roads::{Iso8608Road, RoadModel, RoadSettings, WhiteRoad, by_name, substream};
use ridemap_spectral::{Spectrum, Welch};

#[test]
fn generated_record_has_the_stated_one_sided_psd() {
    let (road, dt) = (WhiteRoad::new(0.01).unwrap(), 1e-4);
    let s_one_sided = road.reference_psd(dt);
    assert!((s_one_sided - 0.01f64.powi(2) * 1e-4 / std::f64::consts::PI).abs() < 1e-24);

    let mut z = vec![0.0; 4_000_000];
    road.stream(2026, 0, dt).fill(&mut z);
    let welch = Welch { segment_len: 1024, ..Welch::default() };
    let chunks: Vec<Spectrum<f64>> = z.chunks(200_000).map(|c| welch.psd(c, dt).unwrap()).collect();
    let nb = chunks[0].values.len();
    // Low, middle and top of the band up to (not including) the Nyquist bin.
    for band in [(1, nb / 8), (nb / 8, nb / 2), (nb / 2, nb - 1)] {
        let r: Vec<f64> = chunks
            .iter()
            .map(|s| s.values[band.0..band.1].iter().sum::<f64>() / (band.1 - band.0) as f64)
            .map(|g| g / s_one_sided)
            .collect();
        let m = r.iter().sum::<f64>() / r.len() as f64;
        let sd = (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (r.len() - 1) as f64).sqrt();
        let se = sd / (r.len() as f64).sqrt();
        assert!((m - 1.0).abs() < 4.0 * se, "band {band:?}: G/S = {m} ± {se}");
    }
    // Parseval: the spectrum's integral is the sample mean square.
    let ms = z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64;
    let integral = chunks.iter().map(Spectrum::integral).sum::<f64>() / chunks.len() as f64;
    assert!((integral / ms - 1.0).abs() < 0.01, "{integral} vs {ms}");
}

#[test]
fn psd_at_is_flat_below_nyquist_only() {
    let road = WhiteRoad::new(1.0).unwrap();
    assert_eq!(road.one_sided_psd(1.0, 1e-3), road.reference_psd(1e-3));
    assert_eq!(road.one_sided_psd(4000.0, 1e-3), 0.0);
}

// ---------------------------------------------------------------------------------------
// ISO 8608 roads (MISSION §10).

/// The study's default speed, 80 km/h, m/s.
const V80: f64 = 200.0 / 9.0;

/// Mean and standard error of per-record values.
fn mean_se(r: &[f64]) -> (f64, f64) {
    let m = r.iter().sum::<f64>() / r.len() as f64;
    let sd = (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (r.len() - 1) as f64).sqrt();
    (m, sd / (r.len() as f64).sqrt())
}

/// The band mean of `f(k)` over bins `band`.
fn band_mean(band: (usize, usize), f: impl Fn(usize) -> f64) -> f64 {
    (band.0..band.1).map(f).sum::<f64>() / (band.1 - band.0) as f64
}

/// The bins of `[lo, hi)` Hz for segments of `l` samples at `dt`.
fn bins(hz: (f64, f64), l: usize, dt: f64) -> (usize, usize) {
    let t = l as f64 * dt;
    ((hz.0 * t).ceil() as usize, (hz.1 * t).ceil() as usize)
}

/// The ISO formula as a temporal one-sided PSD per rad/s at speed `v`: a spatial
/// frequency `n = w / (2π V)`, and `dn = dw / (2π V)`, so `G(w) = Gd(n) / (2π V)`.
fn iso_temporal(road: &Iso8608Road, w: f64) -> f64 {
    let v = road.speed();
    road.spatial_psd(w / (2.0 * PI * v)) / (2.0 * PI * v)
}

/// The exact expectation of Welch's (periodic Hann) estimate at bin `k` of the stream's
/// process `z_{i+1} = a z_i + s ε_i`, stationary for `a < 1`. The segment's DFT is
/// `X = Σ_m ε_m s V_m` with `V_m = Σ_{i>m} w_i a^{i−1−m} e^{−jθi}` (`θ = 2πk/L`), so
/// `E|X|² = s² (Σ_{m=0}^{L−1} |V_m|² + |Y|² / (1 − a²))`, `Y = Σ_i w_i a^i e^{−jθi}` the
/// noise before the segment. For a random walk (`a = 1`) that earlier noise is the
/// segment's offset, which the periodic Hann window takes to bins 0 and 1 only
/// (`Y = W(θ_k) = 0` exactly for `2 ≤ k ≤ L − 2`): it is left out, whatever the offset.
fn expected_welch(a: f64, s2: f64, dt: f64, l: usize, k: usize) -> f64 {
    let win: Vec<f64> =
        (0..l).map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / l as f64).cos()).collect();
    let u = win.iter().map(|v| v * v).sum::<f64>() / l as f64;
    let phase = |i: usize| {
        let t = -2.0 * PI * ((k * i) % l) as f64 / l as f64;
        (t.cos(), t.sin())
    };
    let (mut re, mut im, mut sum) = (0.0f64, 0.0f64, 0.0f64);
    for m in (0..l).rev() {
        sum += re * re + im * im;
        // V_{m−1} = w_m e^{−jθm} + a V_m.
        let (c, s) = phase(m);
        (re, im) = (win[m] * c + a * re, win[m] * s + a * im);
    }
    // After the loop (re, im) = w_0 + a V_0 = Y.
    let before = if a < 1.0 {
        (re * re + im * im) / (1.0 - a * a)
    } else {
        assert!(k >= 2 && (re * re + im * im) < 1e-20, "offset leaks into bin {k}");
        0.0
    };
    s2 * (sum + before) * dt / (PI * l as f64 * u)
}

/// Class C at 80 km/h with the default cut-off and with none: the Welch spectrum of the
/// generated samples is the ISO spectrum `Gd(n0) n0² / (n² + n_c²)` as a temporal PSD, in
/// bands across 0.5–40 Hz, within 4 standard errors (from the spread over independent
/// records).
///
/// At `dt = 5e-4` s (Nyquist 1 kHz) what separates the estimator's expectation from the
/// continuous ISO spectrum is far below that: the AR(1) sequence's PSD (`one_sided_psd`)
/// exceeds the continuous one by `≈ 1 + ((w dt)² + (α dt)²) / 12`, 1.3e-3 at 40 Hz; Hann's
/// smoothing of a `w⁻²` spectrum adds `≈ 1/k²` at bin `k` (3.5e-3 at 0.5 Hz, bin 17).
/// Without a cut-off the road is a random walk: each segment's offset goes to bins 0 and 1
/// only (the periodic Hann window's transform vanishes at every other bin), and its trend
/// within the segment leaks `≈ k⁻⁴` of the spectrum, so bins from 17 on are free of it.
/// The exact expectation of the estimator ([`expected_welch`]) pins all of it: within half
/// a standard error of the ISO spectrum in every band (an eighth of the tolerance).
#[test]
fn iso_class_c_has_the_iso_spectrum_at_80_kmh() {
    let (dt, l, len, records) = (5e-4, 65_536, 1 << 20, 16);
    let welch = Welch { segment_len: l, ..Welch::default() };
    let bands_hz = [(0.5, 1.0), (1.0, 2.5), (2.5, 6.0), (6.0, 15.0), (15.0, 40.0)];
    for (cutoff, run) in [(RoadSettings::default().cutoff, 1), (0.0, 2)] {
        let road = Iso8608Road::class('C', V80, cutoff).unwrap();
        let (a, s2) = (road.discrete(dt).a[0], road.discrete(dt).noise);
        let mut stream = road.stream(2026, run, dt);
        let mut z = vec![0.0; len];
        let (mut zs, mut vs) = (Vec::new(), Vec::new());
        for _ in 0..records {
            stream.fill(&mut z);
            zs.push(welch.psd(&z, dt).unwrap());
            if cutoff == 0.0 {
                // The velocity (first differences over dt) is white: q / π per rad/s.
                let v: Vec<f64> = z.windows(2).map(|p| (p[1] - p[0]) / dt).collect();
                vs.push(welch.psd(&v, dt).unwrap());
            }
        }
        for hz in bands_hz {
            let band = bins(hz, l, dt);
            let r: Vec<f64> = zs
                .iter()
                .map(|s| band_mean(band, |k| s.values[k] / iso_temporal(&road, s.w(k))))
                .collect();
            let (m, se) = mean_se(&r);
            let w = |k: usize| 2.0 * PI * k as f64 / (l as f64 * dt);
            let disc =
                band_mean(band, |k| road.one_sided_psd(w(k), dt) / iso_temporal(&road, w(k)));
            let bias =
                band_mean(band, |k| expected_welch(a, s2, dt, l, k) / iso_temporal(&road, w(k)));
            eprintln!(
                "cutoff {cutoff}: {hz:?} Hz, bins {band:?}: G/G_iso = {m:.5} ± {se:.5} \
                 (z = {:+.2}); sequence/ISO − 1 = {:.1e}, E[Welch]/ISO − 1 = {:.1e}",
                (m - 1.0) / se,
                disc - 1.0,
                bias - 1.0
            );
            assert!((m - 1.0).abs() < 4.0 * se, "cutoff {cutoff}, {hz:?} Hz: {m} ± {se}");
            assert!((disc - 1.0).abs() < 0.5 * se && (bias - 1.0).abs() < 0.5 * se);
        }
        if cutoff > 0.0 {
            continue;
        }
        // The velocity over the whole band up to (not including) the Nyquist bin: white,
        // so no leakage anywhere.
        let q_pi = road.velocity_intensity() / PI;
        let nb = vs[0].values.len();
        for band in [(1, 64), (64, nb / 8), (nb / 8, nb / 2), (nb / 2, nb - 1)] {
            let r: Vec<f64> = vs.iter().map(|s| band_mean(band, |k| s.values[k]) / q_pi).collect();
            let (m, se) = mean_se(&r);
            eprintln!(
                "velocity, bins {band:?}: G/(q/π) = {m:.5} ± {se:.5} (z = {:+.2})",
                (m - 1.0) / se
            );
            assert!((m - 1.0).abs() < 4.0 * se, "velocity, bins {band:?}: {m} ± {se}");
        }
    }
}

/// `one_sided_psd` is the PSD of the sample sequence itself, exactly: at a coarse
/// `dt = 0.01` s (Nyquist 50 Hz) the Welch estimate matches it within 4 standard errors in
/// every band up to the Nyquist bin, while the continuous spectrum `q / (π (w² + α²))` is
/// too low near Nyquist by the aliasing factor (≈ (π/2)² / sin²(π/2) = 2.47 there). The
/// bands start at bin 32, where the estimator's exact expectation is within half a
/// standard error of the formula.
#[test]
fn one_sided_psd_is_the_sample_sequences_psd() {
    let (dt, l) = (0.01, 4096);
    let road = Iso8608Road::class('C', V80, RoadSettings::default().cutoff).unwrap();
    let (a, s2) = (road.discrete(dt).a[0], road.discrete(dt).noise);
    let mut z = vec![0.0; 4_000_000];
    road.stream(7, 0, dt).fill(&mut z);
    let welch = Welch { segment_len: l, ..Welch::default() };
    let chunks: Vec<Spectrum<f64>> = z.chunks(200_000).map(|c| welch.psd(c, dt).unwrap()).collect();
    let nb = chunks[0].values.len();
    let continuous = |w: f64| {
        let al = road.alpha();
        road.velocity_intensity() / (PI * (w * w + al * al))
    };
    for band in [(32, 128), (128, 512), (512, 1536), (1536, nb - 1)] {
        let r: Vec<f64> = chunks
            .iter()
            .map(|s| band_mean(band, |k| s.values[k] / road.one_sided_psd(s.w(k), dt)))
            .collect();
        let (m, se) = mean_se(&r);
        let s0 = &chunks[0];
        let bias =
            band_mean(band, |k| expected_welch(a, s2, dt, l, k) / road.one_sided_psd(s0.w(k), dt));
        let alias = band_mean(band, |k| road.one_sided_psd(s0.w(k), dt) / continuous(s0.w(k)));
        eprintln!(
            "bins {band:?}: G/one_sided_psd = {m:.5} ± {se:.5} (z = {:+.2}); \
             E[Welch]/one_sided_psd − 1 = {:.1e}; one_sided_psd/continuous = {alias:.4}",
            (m - 1.0) / se,
            bias - 1.0
        );
        assert!((m - 1.0).abs() < 4.0 * se, "bins {band:?}: {m} ± {se}");
        assert!((bias - 1.0).abs() < 0.5 * se);
        if band.0 >= 1536 {
            // The continuous formula is many standard errors off here.
            assert!(alias > 1.5 && m * alias > 1.0 + 100.0 * se, "{alias}");
        }
    }
    assert_eq!(road.one_sided_psd(PI / dt, dt), 0.0);
    assert_eq!(road.one_sided_psd(-1.0, dt), road.one_sided_psd(1.0, dt));
}

/// At low frequency the sequence's PSD is the continuous one, larger by the aliasing
/// factor `1 + ((w dt)² + (α dt)²) / 12 + O(θ⁴)`; without a cut-off the factor is exactly
/// `(θ/2)² / sin²(θ/2)`, `θ = w dt`.
#[test]
fn one_sided_psd_tends_to_the_continuous_psd() {
    for (cutoff, dt) in [(0.011, 1e-3), (0.5, 1e-3), (1.0, 2e-3), (0.0, 1e-3)] {
        let road = Iso8608Road::class('D', V80, cutoff).unwrap();
        let (q, al) = (road.velocity_intensity(), road.alpha());
        for w in [0.1, 1.0, 10.0, 100.0, 300.0] {
            let theta = w * dt;
            let b = al * dt;
            let ratio = road.one_sided_psd(w, dt) / (q / (PI * (w * w + al * al)));
            let want = 1.0 + (theta * theta + b * b) / 12.0;
            let tol = (theta * theta + b * b).powi(2) / 100.0 + 1e-14;
            assert!((ratio - want).abs() < tol, "cutoff {cutoff}, w {w}: {ratio} vs {want}");
            // And it is the ISO spectrum's temporal form.
            let iso = iso_temporal(&road, w) / (q / (PI * (w * w + al * al)));
            assert!((iso - 1.0).abs() < 1e-14, "{iso}");
            if cutoff == 0.0 {
                let exact = (theta / 2.0).powi(2) / (theta / 2.0).sin().powi(2);
                assert!((ratio / exact - 1.0).abs() < 1e-12, "{ratio} vs {exact}");
            }
        }
    }
}

/// A long record with the cut-off has the stationary variance `q / (2α)` and mean 0,
/// within 4 standard errors of an AR(1) of coefficient `a`: the sample mean's variance is
/// `σ² (1 + a) / ((1 − a) N)`, the sample mean square's `2σ⁴ (1 + a²) / ((1 − a²) N)`.
/// The start at rest biases the mean square by `σ² / ((1 − a²) N)` only (1e-5 here).
#[test]
fn record_has_the_stationary_variance() {
    let dt = 0.01;
    let road = Iso8608Road::class('C', V80, RoadSettings::default().cutoff).unwrap();
    let a = road.discrete(dt).a[0];
    let var = road.velocity_intensity() / (2.0 * road.alpha());
    // The discrete filter's stationary variance is the continuous one.
    assert!((road.discrete(dt).noise / (1.0 - a * a) / var - 1.0).abs() < 1e-12);
    let n = 4_000_000;
    let mut z = vec![0.0; n];
    road.stream(11, 0, dt).fill(&mut z);
    let nf = n as f64;
    let mean = z.iter().sum::<f64>() / nf;
    let ms = z.iter().map(|v| v * v).sum::<f64>() / nf;
    let se_mean = (var * (1.0 + a) / ((1.0 - a) * nf)).sqrt();
    let se_ms = var * (2.0 * (1.0 + a * a) / ((1.0 - a * a) * nf)).sqrt();
    eprintln!(
        "mean = {mean:.3e} (z = {:+.2}); mean square / (q/2α) = {:.5} ± {:.5} (z = {:+.2})",
        mean / se_mean,
        ms / var,
        se_ms / var,
        (ms - var) / se_ms
    );
    assert!(mean.abs() < 4.0 * se_mean);
    assert!((ms - var).abs() < 4.0 * se_ms);
}

/// The stream starts at rest (`z_0 = 0`) and steps `z_{n+1} = a z_n + s ε_n` with `ε_n`
/// the standard normals of `substream(seed, run)` and `(a, s²)` the discrete filter's:
/// bit for bit. Streams are keyed by `(seed, run)` and reproducible.
#[test]
fn iso_stream_starts_at_rest_and_is_keyed() {
    let dt = 1e-3;
    for cutoff in [0.011, 0.0] {
        let road = Iso8608Road::class('E', 30.0, cutoff).unwrap();
        let f = road.discrete(dt);
        let (a, s) = (f.a[0], f.noise.sqrt());
        let mut got = vec![1.0; 64];
        road.stream(5, 9, dt).fill(&mut got);
        assert_eq!(got[0], 0.0);
        let mut rng = substream(5, 9);
        let mut z = 0.0;
        for g in &got {
            assert_eq!(*g, z);
            let e: f64 = StandardNormal.sample(&mut rng);
            z = a * z + s * e;
        }
        let mut one = road.iso_stream(5, 9, dt);
        let each: Vec<f64> = (0..64).map(|_| one.next_sample()).collect();
        assert_eq!(each, got);
        let draw = |seed, run| {
            let mut v = vec![0.0; 16];
            road.stream(seed, run, dt).fill(&mut v);
            v
        };
        assert_eq!(draw(7, 3), draw(7, 3));
        assert_ne!(draw(7, 3), draw(7, 4));
        assert_ne!(draw(7, 3), draw(8, 3));
        // In pieces, the same sequence.
        let mut pieces = road.stream(5, 9, dt);
        let (mut p, mut q) = (vec![0.0; 10], vec![0.0; 54]);
        pieces.fill(&mut p);
        pieces.fill(&mut q);
        assert_eq!([p, q].concat(), got);
    }
}

/// The class table (geometric means 16e-6 · 4^i m³, A … H), `q`, `α`, the spatial PSD and
/// the filters, per unit reference PSD = absolute (the reference is 1).
#[test]
fn iso_classes_and_filters() {
    let letters = ['A', 'B', 'C', 'D', 'E', 'F', 'G', 'H'];
    for (i, (c, g)) in Iso8608Road::CLASSES.iter().enumerate() {
        assert_eq!(*c, letters[i]);
        assert_eq!(*g, 16e-6 * 4f64.powi(i as i32));
        assert_eq!(Iso8608Road::class(*c, V80, 0.011).unwrap().gd0(), *g);
    }
    assert_eq!(Iso8608Road::CLASSES[2].1, 256e-6);
    let c = Iso8608Road::class('C', V80, 0.011).unwrap();
    assert_eq!((c.speed(), c.cutoff(), c.gd0()), (V80, 0.011, 2.56e-4));
    let q = 2.0 * PI * PI * 0.01 * 2.56e-4 * V80;
    assert!((c.velocity_intensity() / q - 1.0).abs() < 1e-15);
    assert!((c.velocity_intensity() - 1.1229e-3).abs() < 1e-7);
    assert!((c.alpha() / (2.0 * PI * 0.011 * V80) - 1.0).abs() < 1e-15);
    // Without the cut-off, the ISO formula: Gd(n0) at n0, a quarter an octave up.
    let pure = Iso8608Road::class('C', V80, 0.0).unwrap();
    assert!((pure.spatial_psd(0.1) / 2.56e-4 - 1.0).abs() < 1e-15);
    assert!((pure.spatial_psd(0.2) / pure.spatial_psd(0.1) - 0.25).abs() < 1e-15);
    // With it, flat below the cut-off: half the pure value at n = n_c.
    assert!((c.spatial_psd(0.011) / pure.spatial_psd(0.011) - 0.5).abs() < 1e-15);
    let dt = 1e-3;
    assert_eq!(c.reference_psd(dt), 1.0);
    assert!(c.physical() && !WhiteRoad::new(0.01).unwrap().physical());
    let k = c.continuous();
    assert_eq!(
        (k.a.clone(), k.b.clone(), k.c.clone(), k.d),
        (vec![-c.alpha()], vec![1.0], vec![1.0], vec![0.0])
    );
    assert_eq!(k.noise, c.velocity_intensity());
    let d = c.discrete(dt);
    assert_eq!((d.states(), d.a[0], d.d.clone()), (1, (-c.alpha() * dt).exp(), vec![0.0]));
    let s2 = q * (1.0 - d.a[0] * d.a[0]) / (2.0 * c.alpha());
    assert!((d.noise / s2 - 1.0).abs() < 1e-9);
    assert_eq!(pure.discrete(dt).a, [1.0]);
    assert!((pure.discrete(dt).noise / (q * dt) - 1.0).abs() < 1e-15);
}

/// Errors name the field, the value and the allowed range.
#[test]
fn iso_errors_name_field_value_and_range() {
    let msg = |r: Result<Iso8608Road, ridemap_roads::RoadError>| r.unwrap_err().to_string();
    assert_eq!(
        msg(Iso8608Road::class('C', 0.0, 0.011)),
        "`speed` = 0 is out of range: must be finite, > 0 and ≤ 150 (m/s)"
    );
    assert!(msg(Iso8608Road::class('C', 151.0, 0.011)).starts_with("`speed` = 151 is out"));
    assert!(msg(Iso8608Road::class('C', f64::NAN, 0.011)).starts_with("`speed` = NaN is out"));
    assert_eq!(
        msg(Iso8608Road::class('C', V80, -1.0)),
        "`cutoff` = -1 is out of range: must be finite, ≥ 0 and ≤ 1 (cycle/m)"
    );
    assert!(msg(Iso8608Road::class('C', V80, 1.5)).starts_with("`cutoff` = 1.5 is out"));
    assert_eq!(
        msg(Iso8608Road::custom(1e-4, 2.02, V80, 0.011)),
        "`waviness` = 2.02 is out of range: must be finite, in [1, 3.5] and not in (2, 2.05) \
         (2: the first-order road)"
    );
    assert!(msg(Iso8608Road::custom(1e-4, 0.9, V80, 0.011)).starts_with("`waviness` = 0.9 is"));
    assert!(msg(Iso8608Road::custom(1e-4, 3.6, V80, 0.011)).starts_with("`waviness` = 3.6 is"));
    assert_eq!(
        msg(Iso8608Road::custom(1e-4, 1.5, V80, 0.0)),
        "`cutoff` = 0 is out of range: must be > 0 for a waviness below 2 (the road's variance \
         is infinite without one)"
    );
    assert_eq!(
        msg(Iso8608Road::custom(2.0, 2.0, V80, 0.011)),
        "`gd0` = 2 is out of range: must be finite, > 0 and ≤ 1 (m³)"
    );
    assert!(msg(Iso8608Road::custom(0.0, 2.0, V80, 0.011)).starts_with("`gd0` = 0 is out"));
    let z = msg(Iso8608Road::class('Z', V80, 0.011));
    assert!(z.starts_with("`road` = iso8608:Z is out of range: expected one of white, iso8608:A"));
    assert!(z.contains("iso8608:H"), "{z}");
    let by = |name: &str, s: RoadSettings| by_name(name, &s).unwrap_err().to_string();
    assert_eq!(by("iso8608:Z", RoadSettings::default()), z);
    assert!(by("iso8608", RoadSettings::default()).starts_with("`gd0` is not set: road `iso8608`"),);
    let s = RoadSettings { speed: 0.0, ..RoadSettings::default() };
    assert!(by("iso8608:c", s).starts_with("`speed` = 0 is out of range"));
    let s = RoadSettings { gd0: Some(1e-4), cutoff: -1.0, ..RoadSettings::default() };
    assert!(by("iso8608", s).starts_with("`cutoff` = -1 is out of range"));
    let c = Iso8608Road::class('C', V80, 0.011).unwrap();
    assert!(c.check(0.0).unwrap_err().to_string().starts_with("`dt` = 0 is out of range"));
    assert!(c.check(1e-3).is_ok());
}
