//! The objective registry (MISSION §3; names are part of the interface).
//!
//! An objective is a value of [`Objective`]: its name, unit, what it means, whether it is
//! minimised, whether maps draw it, and its [`Estimand`] — what it measures, from which
//! both how it is read from a cell's accumulators and how its exact passive value is
//! computed follow. [`OBJECTIVES`] lists them in column order; map.csv columns, npy names,
//! the summary tables, figures, the control variate and the convergence series all
//! iterate it. A new objective is one more constant here and one entry in the list (and,
//! for a new time-domain quadratic, one [`QuadraticOutput`] in the kernel's
//! `ridemap_integrators::OUTPUTS`).
//!
//! Normalisation: spectral objectives are properties of the transfer functions; the
//! time-domain mean squares are divided by the road's reference PSD (per unit one-sided
//! PSD in rad/s).

use std::f64::consts::PI;
use std::ops::Index;

use num_complex::Complex64;
use ridemap_integrators::outputs::{BODY_ACCELERATION, BODY_DISPLACEMENT, QuadraticOutput};
use ridemap_model::{Peak, PeakSearch, QuarterCar};

/// A transfer function from the road `z` that the spectral objectives read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Response {
    /// `H1 = x_s / z`, body transmissibility.
    H1,
    /// `H2 − 1 = (x_u − z) / z`, tyre deflection over road height.
    H2MinusOne,
}

impl Response {
    /// `R` from the transfer function it is built on (`x_s / z` for `H1`, `x_u / z` for
    /// `H2 − 1`; see [`Response::on_wheel`]).
    #[inline]
    pub fn map(self, h: Complex64) -> Complex64 {
        match self {
            Response::H1 => h,
            Response::H2MinusOne => h - 1.0,
        }
    }

    /// Whether `R` is built on the wheel's response `x_u / z` (else the body's).
    pub fn on_wheel(self) -> bool {
        self == Response::H2MinusOne
    }

    /// The exact peak of `|R|` of the continuous passive car (closed forms of §2).
    pub fn exact_peak(self, car: &QuarterCar, search: &PeakSearch) -> Peak {
        match self {
            Response::H1 => car.peak_h1(search),
            Response::H2MinusOne => car.roadhold(search),
        }
    }

    /// The time-domain output whose mean square per unit white PSD is `∫₀^∞ |R|² dw`, if
    /// that integral is finite.
    pub fn output(self) -> Option<QuadraticOutput> {
        match self {
            Response::H1 => Some(BODY_DISPLACEMENT),
            // |H2 − 1| → 1 as w → ∞: the integral diverges.
            Response::H2MinusOne => None,
        }
    }
}

/// What an objective measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimand {
    /// `∫₀^{w_max} |R|² dw` over the spectral band (rad/s); `dc` is the known `|R(0)|` that
    /// replaces the estimate's poorest bin. Exact: `∫₀^∞`, by the Lyapunov equation.
    BandIntegralSq {
        /// The response.
        response: Response,
        /// Its known value at DC.
        dc: Option<f64>,
    },
    /// `max |R|` over the band, above DC if `skip_dc`.
    PeakValue {
        /// The response.
        response: Response,
        /// Whether the DC bin is left out of the search.
        skip_dc: bool,
    },
    /// Where that peak lies, Hz.
    PeakHz {
        /// The response.
        response: Response,
        /// Whether the DC bin is left out of the search.
        skip_dc: bool,
    },
    /// The time-domain mean square of a kernel output over the road's reference PSD.
    MeanSquare(QuadraticOutput),
}

/// One objective: see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Objective {
    /// The interface name (map.csv column, npy file, JSON key).
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// What it is, in a phrase with its normalisation.
    pub meaning: &'static str,
    /// How a map estimates it.
    pub estimate: &'static str,
    /// Whether its minimum is an optimum (frequencies describe, they are not goals).
    pub minimised: bool,
    /// Whether maps draw it as figures.
    pub figure: bool,
    /// What it measures.
    pub estimand: Estimand,
}

/// `∫₀^∞ |H1|² dw`: the study's comfort objective f1 (its "RMS" is a mean square).
pub const RMS_H1: Objective = Objective {
    name: "rms_h1",
    unit: "rad/s",
    meaning: "∫₀^∞ |H1(w)|² dw = E[x_s²] / S on a white road",
    estimate: "∫ |Ĥ1|² dw up to the spectral band's top, Welch Ĥ1 = G_zx / G_zz on decimated records, |Ĥ1(0)| = 1",
    minimised: true,
    figure: true,
    estimand: Estimand::BandIntegralSq { response: Response::H1, dc: Some(1.0) },
};

/// `max |H2 − 1|`: the study's road-holding objective f2.
pub const ROADHOLD: Objective = Objective {
    name: "roadhold",
    unit: "-",
    meaning: "max_w |H2 − 1|, tyre deflection over road height (dimensionless)",
    estimate: "the largest |Ĥ2 − 1| over the band's bins above DC, refined by a parabola",
    minimised: true,
    figure: true,
    estimand: Estimand::PeakValue { response: Response::H2MinusOne, skip_dc: true },
};

/// Where `|H2 − 1|` peaks.
pub const ROADHOLD_HZ: Objective = Objective {
    name: "roadhold_hz",
    unit: "Hz",
    meaning: "where |H2 − 1| peaks",
    estimate: "where the roadhold peak lies",
    minimised: false,
    figure: false,
    estimand: Estimand::PeakHz { response: Response::H2MinusOne, skip_dc: true },
};

/// Where `|H1|` peaks.
pub const PEAK_HZ: Objective = Objective {
    name: "peak_hz",
    unit: "Hz",
    meaning: "where |H1| peaks",
    estimate: "the largest |Ĥ1| over the band's bins, refined by a parabola",
    minimised: false,
    figure: false,
    estimand: Estimand::PeakHz { response: Response::H1, skip_dc: false },
};

/// `E[x_s²] / S`: equals `rms_h1` for a linear car.
pub const MS_DISP: Objective = Objective {
    name: "ms_disp",
    unit: "rad/s",
    meaning: "E[x_s²] / S, S = the road's reference one-sided PSD in m²/(rad/s)",
    estimate: "the mean of x_s² over each run's steps after the burn-in, over S",
    minimised: true,
    figure: false,
    estimand: Estimand::MeanSquare(BODY_DISPLACEMENT),
};

/// `E[a_s²] / S`: what a passenger feels.
pub const MS_ACC: Objective = Objective {
    name: "ms_acc",
    unit: "rad/s⁵",
    meaning: "E[a_s²] / S, sprung acceleration (what a passenger feels)",
    estimate: "the mean of a_s² over each run's steps after the burn-in, over S",
    minimised: true,
    figure: false,
    estimand: Estimand::MeanSquare(BODY_ACCELERATION),
};

/// Every objective, in column order.
pub const OBJECTIVES: [&Objective; 6] =
    [&RMS_H1, &ROADHOLD, &ROADHOLD_HZ, &PEAK_HZ, &MS_DISP, &MS_ACC];

/// Reads the spectral objectives from an estimate of the responses.
pub trait ResponseEstimate {
    /// `∫₀^{w_max} |R|² dw` (rad/s), the DC value replaced by `dc` where given.
    fn band_integral_sq(&self, r: Response, w_max: f64, dc: Option<f64>) -> f64;
    /// `(max |R|, w)` over `w_min ≤ w ≤ w_max` (rad/s).
    fn peak(&self, r: Response, w_min: f64, w_max: f64) -> (f64, f64);
    /// The bin spacing of `r`, rad/s.
    fn dw(&self, r: Response) -> f64;
}

impl Objective {
    /// The objective's position in [`OBJECTIVES`].
    pub fn index(&self) -> usize {
        OBJECTIVES.iter().position(|o| o.name == self.name).expect("every objective is registered")
    }

    /// The registered objective called `name`.
    pub fn by_name(name: &str) -> Option<&'static Objective> {
        OBJECTIVES.iter().copied().find(|o| o.name == name)
    }

    /// Whether it is read from spectra (else from the kernel's time-domain sums).
    pub fn is_spectral(&self) -> bool {
        !matches!(self.estimand, Estimand::MeanSquare(_))
    }

    /// The kernel output a time-domain objective reads.
    pub fn output(&self) -> Option<QuadraticOutput> {
        match self.estimand {
            Estimand::MeanSquare(o) => Some(o),
            _ => None,
        }
    }

    /// Its value from estimated responses, band up to `w_max` rad/s (`None` for a
    /// time-domain objective).
    pub fn spectral_value(&self, est: &impl ResponseEstimate, w_max: f64) -> Option<f64> {
        let lowest = |r, skip: bool| if skip { est.dw(r) } else { 0.0 };
        Some(match self.estimand {
            Estimand::BandIntegralSq { response, dc } => est.band_integral_sq(response, w_max, dc),
            Estimand::PeakValue { response, skip_dc } => {
                est.peak(response, lowest(response, skip_dc), w_max).0
            }
            Estimand::PeakHz { response, skip_dc } => {
                est.peak(response, lowest(response, skip_dc), w_max).1 / (2.0 * PI)
            }
            Estimand::MeanSquare(_) => return None,
        })
    }

    /// Where the control variate applies: the time-domain mean squares (the convergence
    /// study measured no gain for the spectral objectives, validation/README.md).
    pub fn control_variate(&self) -> bool {
        !self.is_spectral()
    }
}

/// One value per registered objective, indexed by the objective.
#[derive(Debug, Clone, PartialEq)]
pub struct PerObjective<T>(Vec<T>);

impl<T> PerObjective<T> {
    /// `f(objective)` for every objective.
    pub fn from_fn(f: impl FnMut(&'static Objective) -> T) -> Self {
        Self(OBJECTIVES.iter().copied().map(f).collect())
    }

    /// `f(objective)` for every objective, failing on the first error.
    ///
    /// # Errors
    /// The first error `f` returns.
    pub fn try_from_fn<E>(f: impl FnMut(&'static Objective) -> Result<T, E>) -> Result<Self, E> {
        OBJECTIVES.iter().copied().map(f).collect::<Result<Vec<T>, E>>().map(Self)
    }

    /// `(objective, value)` in column order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static Objective, &T)> {
        OBJECTIVES.iter().copied().zip(&self.0)
    }

    /// `(objective, value)` in column order, the values mutably.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (&'static Objective, &mut T)> {
        OBJECTIVES.iter().copied().zip(&mut self.0)
    }

    /// The value of `o`, mutably.
    pub fn get_mut(&mut self, o: &Objective) -> &mut T {
        &mut self.0[o.index()]
    }
}

impl<T> IntoIterator for PerObjective<T> {
    type Item = (&'static Objective, T);
    type IntoIter = std::iter::Zip<
        std::iter::Copied<std::slice::Iter<'static, &'static Objective>>,
        std::vec::IntoIter<T>,
    >;
    fn into_iter(self) -> Self::IntoIter {
        OBJECTIVES.iter().copied().zip(self.0)
    }
}

impl<T> Index<&Objective> for PerObjective<T> {
    type Output = T;
    fn index(&self, o: &Objective) -> &T {
        &self.0[o.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_the_interface() {
        let names: Vec<&str> = OBJECTIVES.iter().map(|o| o.name).collect();
        assert_eq!(names, ["rms_h1", "roadhold", "roadhold_hz", "peak_hz", "ms_disp", "ms_acc"]);
        for (i, o) in OBJECTIVES.iter().enumerate() {
            assert_eq!(o.index(), i);
            assert_eq!(Objective::by_name(o.name), Some(*o));
        }
        // Every time-domain objective reads an output the kernel accumulates.
        for o in OBJECTIVES.iter().filter(|o| !o.is_spectral()) {
            assert!(o.output().unwrap().index().is_some(), "{}", o.name);
        }
    }
}
