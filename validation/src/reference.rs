//! Exact answers of the *discretised* passive scheme, which the estimators converge to:
//! its band-limited `∫|H1|²`, and the peaks of its frequency response.

use std::f64::consts::PI;

use anyhow::Result;
use ridemap::integrators::{Scheme, stationary};
use ridemap::model::{Peak, PeakSearch, QuarterCar};

/// Simpson's rule for `f` over `[a, b]` with `n` (even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n).map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
    (f(a) + f(b) + inner) * h / 3.0
}

/// One passive point's exact scheme answers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SchemeReference {
    /// `∫₀^{w_max} |H1|²` of the scheme's response: its stationary mean square less the
    /// smooth tail above the band (rad/s).
    pub band_rms_h1: f64,
    /// `max |H2 − 1|` of the scheme's response, and where.
    pub roadhold: Peak,
    /// Half-power full width of that peak, Hz.
    pub roadhold_width_hz: f64,
    /// `max |H1|` of the scheme's response, and where.
    pub peak_h1: Peak,
}

impl SchemeReference {
    /// The answers of `scheme` at `dt` for `car`, band up to `max_hz`.
    ///
    /// # Errors
    /// When the scheme's Lyapunov equation cannot be solved.
    pub fn new(car: &QuarterCar, scheme: Scheme, dt: f64, max_hz: f64) -> Result<Self> {
        let w_max = 2.0 * PI * max_hz;
        let response = |w: f64| stationary::frequency_response(car, scheme, dt, w);
        let (stat, _) = stationary::mean_squares(car, scheme, dt)?;
        let tail = simpson(|w| response(w)[0].norm_sqr(), w_max, PI / dt, 20_000);
        let search = PeakSearch { max_hz, ..PeakSearch::default() };
        let road = |w: f64| (response(w)[1] - 1.0).norm();
        let roadhold = search.run(road);
        Ok(Self {
            band_rms_h1: stat - tail,
            roadhold,
            roadhold_width_hz: search.half_power_width(road, roadhold),
            peak_h1: search.run(|w| response(w)[0].norm()),
        })
    }
}
