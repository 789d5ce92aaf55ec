//! Integration and peak search over values on equally spaced bins `w_k = k dw`.

/// `∫₀^{w_max} v(w) dw` by the trapezoid rule through the bins, the last partial interval
/// closed by linear interpolation so the result is continuous in `w_max`. Beyond the last
/// bin the integral stops there; `w_max ≤ 0` gives 0.
pub(crate) fn trapezoid(v: &[f64], dw: f64, w_max: f64) -> f64 {
    if v.len() < 2 || w_max.is_nan() || w_max <= 0.0 {
        return 0.0;
    }
    let last = v.len() - 1;
    let x = (w_max / dw).min(last as f64);
    let k_end = (x.floor() as usize).min(last);
    let mut sum = 0.0;
    for k in 0..k_end {
        sum += 0.5 * (v[k] + v[k + 1]);
    }
    let t = x - k_end as f64;
    if t > 0.0 {
        let v_end = v[k_end] + (v[k_end + 1] - v[k_end]) * t;
        sum += 0.5 * (v[k_end] + v_end) * t;
    }
    sum * dw
}

/// Largest value over the bins with `w_min ≤ w_k ≤ w_max`, refined by the parabola
/// through it and its two neighbours (value against `w`). Returns `(value, w)`;
/// NaN bins are skipped, and an empty range gives `(NaN, NaN)`.
///
/// The neighbours may lie outside the range: the parabola needs them, and when the
/// largest in-range bin is not a local maximum (the range cuts a slope) no refinement is
/// made, so the result never leaves the bin grid's reading of the range.
pub(crate) fn peak(v: &[f64], dw: f64, w_min: f64, w_max: f64) -> (f64, f64) {
    let lo = (w_min / dw).ceil().max(0.0);
    let hi = (w_max / dw).floor().min(v.len() as f64 - 1.0);
    if v.is_empty() || lo.is_nan() || hi.is_nan() || lo > hi {
        return (f64::NAN, f64::NAN);
    }
    let Some(k) = (lo as usize..=hi as usize)
        .filter(|&k| !v[k].is_nan())
        .max_by(|&a, &b| v[a].total_cmp(&v[b]))
    else {
        return (f64::NAN, f64::NAN);
    };
    if k == 0 || k + 1 >= v.len() {
        return (v[k], k as f64 * dw);
    }
    let (a, b, c) = (v[k - 1], v[k], v[k + 1]);
    let curvature = a - 2.0 * b + c;
    let is_vertex = b >= a && b >= c && curvature < 0.0;
    if !is_vertex {
        return (b, k as f64 * dw);
    }
    let p = 0.5 * (a - c) / curvature;
    (b - 0.25 * (a - c) * p, (k as f64 + p) * dw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_is_exact_for_linear_values_and_partial_intervals() {
        let v: Vec<f64> = (0..11).map(|k| 2.0 + 3.0 * k as f64 * 0.5).collect();
        // v(w) = 2 + 3w on dw = 0.5; ∫₀^x = 2x + 1.5x².
        for x in [0.0, 0.2, 1.0, 2.75, 5.0] {
            let want = 2.0 * x + 1.5 * x * x;
            assert!((trapezoid(&v, 0.5, x) - want).abs() < 1e-12, "x = {x}");
        }
        assert_eq!(trapezoid(&v, 0.5, 99.0), trapezoid(&v, 0.5, 5.0));
        assert_eq!(trapezoid(&v, 0.5, -1.0), 0.0);
    }

    #[test]
    fn parabola_recovers_the_vertex_of_a_sampled_parabola() {
        let dw = 0.1;
        let v: Vec<f64> = (0..50).map(|k| 7.0 - (k as f64 * dw - 2.337).powi(2)).collect();
        let (p, w) = peak(&v, dw, 0.0, 10.0);
        assert!((p - 7.0).abs() < 1e-12 && (w - 2.337).abs() < 1e-12, "{p} at {w}");
        // A range cutting the slope returns its highest bin, unrefined.
        let (p, w) = peak(&v, dw, 0.0, 1.0);
        assert_eq!((p, w), (v[10], 1.0));
        assert!(peak(&v, dw, 3.01, 3.09).0.is_nan());
    }
}
