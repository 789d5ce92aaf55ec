//! Pins the road's PSD convention (MISSION §4): the Welch spectrum of a generated record
//! equals `sigma² dt / π` per rad/s across the band, within its standard error.

use ridemap_roads::{RoadModel, WhiteRoad};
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
