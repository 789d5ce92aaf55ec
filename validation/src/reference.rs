//! Exact answers of the *discretised* passive scheme, which the estimators converge to:
//! its band-limited `∫|H1|²`, and the peaks of its frequency response.

use std::f64::consts::PI;

use anyhow::Result;
use ridemap_engine::integrators::outputs::N_OUTPUTS;
use ridemap_engine::integrators::{Scheme, stationary};
use ridemap_engine::model::{Peak, PeakSearch, QuarterCar};
use ridemap_engine::objectives::{Estimand, Objective, Response};

/// One passive point's exact scheme answers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SchemeReference {
    /// `∫₀^{w_max} |H1|²` of the scheme's response (rad/s).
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
        let response = stationary::SchemeResponse::new(car, scheme, dt);
        let search = PeakSearch { max_hz, ..PeakSearch::default() };
        let road = |w: f64| (response.at(w)[1] - 1.0).norm();
        let roadhold = search.run(road);
        Ok(Self {
            band_rms_h1: stationary::band_mean_square(car, scheme, dt, 2.0 * PI * max_hz)?,
            roadhold,
            roadhold_width_hz: search.half_power_width(road, roadhold),
            peak_h1: search.run(|w| response.at(w)[0].norm()),
        })
    }

    /// The scheme's exact answer for objective `o` as the map estimates it, with `sums`
    /// the exact expectations of the time-domain estimators
    /// (`ridemap_engine::exact::scheme_expectation`); `None` where none is computed here.
    pub fn value(&self, o: &Objective, sums: &[Option<f64>; N_OUTPUTS]) -> Option<f64> {
        let peak = |r: Response| if r.on_wheel() { self.roadhold } else { self.peak_h1 };
        match o.estimand {
            Estimand::BandIntegralSq { response: Response::H1, .. } => Some(self.band_rms_h1),
            Estimand::BandIntegralSq { .. } => None,
            Estimand::PeakValue { response, .. } => Some(peak(response).value),
            Estimand::PeakHz { response, .. } => Some(peak(response).hz),
            Estimand::MeanSquare(out) => out.index().and_then(|k| sums[k]),
            // The physical ride study's objectives are not the study's.
            _ => None,
        }
    }
}
