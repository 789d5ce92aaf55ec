//! The objective registry (MISSION §3 and §10; names are part of the interface).
//!
//! An objective is a value of [`Objective`]: its name, unit, what it means, whether it is
//! minimised, whether maps draw it, the [`Family`] of roads it belongs to, and its
//! [`Estimand`] — what it measures, from which both how it is read from a cell's
//! accumulators and how its exact passive value is computed follow. Two sets list them in
//! column order: [`STUDY`] (the study's, on its white displacement road) and [`PHYSICAL`]
//! (the physical ride study's, on a physical road such as ISO 8608); a road's cell
//! estimator (`crate::plan::Planner`) gives its set, and map.csv columns, npy names, the summary tables, figures, the control
//! variate and the convergence series all iterate it. A new objective is one more constant
//! here and one entry in its set (and, for a new time-domain quadratic, one
//! [`QuadraticOutput`] in the kernel's `ridemap_integrators::OUTPUTS` and its output set).
//!
//! Normalisation: the study's spectral objectives are properties of the transfer
//! functions; its time-domain mean squares are divided by the road's reference PSD (per
//! unit one-sided PSD in rad/s). The physical objectives are absolute, in SI units: RMS
//! values (not mean squares), dimensionless ratios and probabilities, metres.

use std::f64::consts::PI;
use std::ops::Index;

use num_complex::Complex64;
use ridemap_integrators::outputs::{
    BODY_ACCELERATION, BODY_DISPLACEMENT, OutputSet, QuadraticOutput, TRAVEL, TYRE_DEFLECTION,
};
use ridemap_model::{ModelError, Peak, PeakSearch, QuarterCar};

use crate::stats::{ObjectiveEstimate, mean_se};

/// Standard gravity, m/s² (MISSION §10: 9.81).
pub const G: f64 = 9.81;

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
    ///
    /// # Errors
    /// [`ModelError::InaccuratePeak`] where the peak is a resonance too sharp to place in
    /// double precision (see [`QuarterCar::try_roadhold`]).
    pub fn exact_peak(self, car: &QuarterCar, search: &PeakSearch) -> Result<Peak, ModelError> {
        match self {
            Response::H1 => car.try_peak_h1(search),
            Response::H2MinusOne => car.try_roadhold(search),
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
    /// The RMS of a kernel output times a scale: `scale · √E[y²]`.
    Rms {
        /// The output.
        output: QuadraticOutput,
        /// What multiplies its RMS.
        scale: Scale,
    },
    /// The RMS of the body acceleration through a frequency weighting (ISO 2631-1 Wk).
    WeightedRms,
    /// The Gaussian probability that the dynamic tyre load exceeds the static load, from
    /// the tyre-load RMS `r`: `Φ(−1/r)` (the load is zero-mean Gaussian for the passive car
    /// on a Gaussian road; for a semi-active law an approximation).
    LiftOff,
    /// The static deflection `M_s g / k_s`, m: a property of the spring, not simulated.
    Sag,
}

/// What multiplies an RMS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Nothing: the output's own unit.
    One,
    /// `k_t / ((M_s + M_u) g)`: tyre deflection to dynamic tyre force over the static load.
    TyreLoad,
}

impl Scale {
    /// The factor for a car.
    pub fn factor(self, car: &QuarterCar) -> f64 {
        match self {
            Scale::One => 1.0,
            Scale::TyreLoad => car.kt() / ((car.ms() + car.mu()) * G),
        }
    }
}

/// The roads an objective belongs to: the registry's tag of the objectives (and kernel
/// outputs) that one cell estimator gives. Which family a road is, only the planner
/// (`crate::plan::Planner`) asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// The study's white displacement road: per unit road PSD.
    Study,
    /// A physical road (ISO 8608): absolute, SI units.
    Physical,
}

impl Family {
    /// Its objectives, in column order.
    pub fn objectives(self) -> ObjectiveSet {
        match self {
            Family::Study => &STUDY,
            Family::Physical => &PHYSICAL,
        }
    }

    /// The kernel outputs its time-domain objectives read.
    pub fn outputs(self) -> OutputSet {
        match self {
            Family::Study => OutputSet::Study,
            Family::Physical => OutputSet::Physical,
        }
    }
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
    /// The roads it belongs to.
    pub family: Family,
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
    family: Family::Study,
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
    family: Family::Study,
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
    family: Family::Study,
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
    family: Family::Study,
    estimand: Estimand::PeakHz { response: Response::H1, skip_dc: false },
};

/// `E[x_s²] / S`: equals `rms_h1` for a linear car.
pub const MS_DISP: Objective = Objective {
    name: "ms_disp",
    unit: "rad/s",
    meaning: "E[x_s²] / S, S = the road's reference one-sided PSD in m²/(rad/s)",
    estimate: "the mean of x_s² over each run's steps after the burn-in, over S",
    minimised: true,
    figure: true,
    family: Family::Study,
    estimand: Estimand::MeanSquare(BODY_DISPLACEMENT),
};

/// `E[a_s²] / S`: what a passenger feels.
pub const MS_ACC: Objective = Objective {
    name: "ms_acc",
    unit: "rad/s⁵",
    meaning: "E[a_s²] / S, sprung acceleration (what a passenger feels)",
    estimate: "the mean of a_s² over each run's steps after the burn-in, over S",
    minimised: true,
    figure: true,
    family: Family::Study,
    estimand: Estimand::MeanSquare(BODY_ACCELERATION),
};

/// RMS body acceleration.
pub const ACC_RMS: Objective = Objective {
    name: "acc_rms",
    unit: "m/s²",
    meaning: "RMS body (sprung-mass) acceleration",
    estimate: "√ of the mean over runs of each run's mean a_s² after the burn-in (the standard error by the delta method)",
    minimised: true,
    figure: true,
    family: Family::Physical,
    estimand: Estimand::Rms { output: BODY_ACCELERATION, scale: Scale::One },
};

/// RMS ISO 2631-1 Wk-weighted body acceleration.
pub const ACC_W_RMS: Objective = Objective {
    name: "acc_w_rms",
    unit: "m/s²",
    meaning: "RMS ISO 2631-1 Wk-weighted body acceleration a_w (band-limited Wk, 0.4–100 Hz): the comfort measure",
    estimate: "a_s as second differences of x_s records at ≥ 1 kHz, through the digital Wk filter (bilinear, pre-warped) from the start of each run, mean square after the burn-in; √ of the mean over runs",
    minimised: true,
    figure: true,
    family: Family::Physical,
    estimand: Estimand::WeightedRms,
};

/// RMS suspension travel.
pub const TRAVEL_RMS: Objective = Objective {
    name: "travel_rms",
    unit: "m",
    meaning: "RMS suspension travel x_s − x_u (3× it must fit the working space)",
    estimate: "√ of the mean over runs of each run's mean (x_s − x_u)² after the burn-in",
    minimised: false,
    figure: true,
    family: Family::Physical,
    estimand: Estimand::Rms { output: TRAVEL, scale: Scale::One },
};

/// RMS dynamic tyre load over the static load.
pub const TYRE_LOAD_RMS: Objective = Objective {
    name: "tyre_load_rms",
    unit: "-",
    meaning: "RMS dynamic tyre force k_t (x_u − z) over the static load (M_s + M_u) g: road holding",
    estimate: "k_t / ((M_s + M_u) g) × √ of the mean over runs of each run's mean (x_u − z)² after the burn-in",
    minimised: true,
    figure: true,
    family: Family::Physical,
    estimand: Estimand::Rms { output: TYRE_DEFLECTION, scale: Scale::TyreLoad },
};

/// Gaussian lift-off probability.
pub const LIFT_OFF: Objective = Objective {
    name: "lift_off",
    unit: "-",
    meaning: "Gaussian probability that the dynamic tyre load exceeds the static load (the tyre unloads fully), Φ(−1/tyre_load_rms)",
    estimate: "Φ(−1/tyre_load_rms) of the tyre-load estimate (the standard error by the delta method)",
    minimised: false,
    figure: true,
    family: Family::Physical,
    estimand: Estimand::LiftOff,
};

/// Static deflection.
pub const SAG: Objective = Objective {
    name: "sag",
    unit: "m",
    meaning: "static deflection M_s g / k_s of the spring under the body",
    estimate: "M_s g / k_s (exact; standard error 0)",
    minimised: false,
    figure: true,
    family: Family::Physical,
    estimand: Estimand::Sag,
};

/// A set of objectives, in column order.
pub type ObjectiveSet = &'static [&'static Objective];

/// The study's objectives, in column order (MISSION §3).
pub const STUDY: [&Objective; 6] = [&RMS_H1, &ROADHOLD, &ROADHOLD_HZ, &PEAK_HZ, &MS_DISP, &MS_ACC];

/// The physical ride study's objectives, in column order (MISSION §10).
pub const PHYSICAL: [&Objective; 6] =
    [&ACC_RMS, &ACC_W_RMS, &TRAVEL_RMS, &TYRE_LOAD_RMS, &LIFT_OFF, &SAG];

/// Every objective: the study's, then the physical ones.
pub const OBJECTIVES: [&Objective; 12] = [
    &RMS_H1,
    &ROADHOLD,
    &ROADHOLD_HZ,
    &PEAK_HZ,
    &MS_DISP,
    &MS_ACC,
    &ACC_RMS,
    &ACC_W_RMS,
    &TRAVEL_RMS,
    &TYRE_LOAD_RMS,
    &LIFT_OFF,
    &SAG,
];

/// The minimised objective called `name` in `set`, a road's objectives (what `optimize`
/// may minimise).
///
/// # Errors
/// [`crate::SimError::InvalidSetting`] naming `objective` and listing the road's choices.
pub fn minimised_named(
    name: &str,
    set: ObjectiveSet,
) -> Result<&'static Objective, crate::SimError> {
    set.iter().copied().find(|o| o.name == name && o.minimised).ok_or_else(|| {
        let names: Vec<&str> = set.iter().filter(|o| o.minimised).map(|o| o.name).collect();
        crate::invalid(
            "objective",
            name,
            format!("must be one of {} on this road", names.join(", ")),
        )
    })
}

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

    /// Whether it is read from spectra.
    pub fn is_spectral(&self) -> bool {
        matches!(
            self.estimand,
            Estimand::BandIntegralSq { .. } | Estimand::PeakValue { .. } | Estimand::PeakHz { .. }
        )
    }

    /// The kernel output a time-domain objective reads (its mean square or RMS).
    pub fn output(&self) -> Option<QuadraticOutput> {
        match self.estimand {
            Estimand::MeanSquare(o) | Estimand::Rms { output: o, .. } => Some(o),
            Estimand::BandIntegralSq { .. }
            | Estimand::PeakValue { .. }
            | Estimand::PeakHz { .. }
            | Estimand::WeightedRms
            | Estimand::LiftOff
            | Estimand::Sag => None,
        }
    }

    /// Whether its values are RMS values (square roots of mean squares): the control
    /// variate then works on their squares, and the standard error is the delta method's.
    pub fn is_rms(&self) -> bool {
        matches!(self.estimand, Estimand::Rms { .. } | Estimand::WeightedRms)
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
            Estimand::MeanSquare(_)
            | Estimand::Rms { .. }
            | Estimand::WeightedRms
            | Estimand::LiftOff
            | Estimand::Sag => return None,
        })
    }

    /// Where the control variate applies: the kernel's time-domain mean squares and RMS
    /// values, whose exact passive expectation is known for the scheme as simulated (the
    /// convergence study measured no gain for the spectral objectives, validation/README.md;
    /// the weighted acceleration passes through the records, whose scheme expectation is not
    /// computed).
    pub fn control_variate(&self) -> bool {
        self.output().is_some()
    }
}

/// The estimate of an RMS objective from each run's mean square of its output: the value
/// `scale · √(mean)`, its standard error by the delta method `scale · se(mean) / (2 √mean)`,
/// and each run's own `scale · √(its mean square)`.
pub fn rms_estimate(per_run_ms: &[f64], scale: f64) -> ObjectiveEstimate {
    let (mean, se) = mean_se(per_run_ms.iter().copied());
    let value = scale * mean.sqrt();
    ObjectiveEstimate {
        value,
        se: if mean > 0.0 { scale * se / (2.0 * mean.sqrt()) } else { 0.0 },
        per_run: per_run_ms.iter().map(|&m| scale * m.sqrt()).collect(),
    }
}

/// `Φ(x)`, the standard normal distribution function.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)
}

/// The lift-off probability `Φ(−1/r)` of a tyre-load RMS `r`.
pub fn lift_off(r: f64) -> f64 {
    if r > 0.0 { normal_cdf(-1.0 / r) } else { 0.0 }
}

/// The lift-off estimate from the tyre-load estimate: `Φ(−1/r)` per run and of the value,
/// the standard error by the delta method, `φ(1/r) / r² · se(r)`.
pub fn lift_off_estimate(tyre: &ObjectiveEstimate) -> ObjectiveEstimate {
    let r = tyre.value;
    let density = |x: f64| (-0.5 * x * x).exp() / (2.0 * PI).sqrt();
    ObjectiveEstimate {
        value: lift_off(r),
        se: if r > 0.0 { density(1.0 / r) / (r * r) * tyre.se } else { 0.0 },
        per_run: tyre.per_run.iter().map(|&v| lift_off(v)).collect(),
    }
}

/// The static deflection `M_s g / k_s` of a car, m.
pub fn sag(car: &QuarterCar) -> f64 {
    car.ms() * G / car.ks()
}

/// One value per objective of a set, indexed by the objective.
#[derive(Debug, Clone, PartialEq)]
pub struct PerObjective<T> {
    set: ObjectiveSet,
    values: Vec<T>,
}

impl<T> PerObjective<T> {
    /// `f(objective)` for every objective of `set`.
    pub fn from_fn(set: ObjectiveSet, f: impl FnMut(&'static Objective) -> T) -> Self {
        Self { set, values: set.iter().copied().map(f).collect() }
    }

    /// `f(objective)` for every objective of `set`, failing on the first error.
    ///
    /// # Errors
    /// The first error `f` returns.
    pub fn try_from_fn<E>(
        set: ObjectiveSet,
        f: impl FnMut(&'static Objective) -> Result<T, E>,
    ) -> Result<Self, E> {
        let values = set.iter().copied().map(f).collect::<Result<Vec<T>, E>>()?;
        Ok(Self { set, values })
    }

    /// The objectives, in column order.
    pub fn set(&self) -> ObjectiveSet {
        self.set
    }

    /// `(objective, value)` in column order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static Objective, &T)> {
        self.set.iter().copied().zip(&self.values)
    }

    /// `(objective, value)` in column order, the values mutably.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (&'static Objective, &mut T)> {
        self.set.iter().copied().zip(&mut self.values)
    }

    fn position(&self, o: &Objective) -> Option<usize> {
        self.set.iter().position(|x| x.name == o.name)
    }

    /// The value of `o`, if the set has it.
    pub fn get(&self, o: &Objective) -> Option<&T> {
        self.position(o).map(|i| &self.values[i])
    }

    /// The value of `o`, mutably.
    ///
    /// # Panics
    /// When the set does not have `o`.
    pub fn get_mut(&mut self, o: &Objective) -> &mut T {
        let i = self.position(o).unwrap_or_else(|| panic!("no objective {} here", o.name));
        &mut self.values[i]
    }
}

impl<T> IntoIterator for PerObjective<T> {
    type Item = (&'static Objective, T);
    type IntoIter = std::iter::Zip<
        std::iter::Copied<std::slice::Iter<'static, &'static Objective>>,
        std::vec::IntoIter<T>,
    >;
    fn into_iter(self) -> Self::IntoIter {
        self.set.iter().copied().zip(self.values)
    }
}

impl<T> Index<&Objective> for PerObjective<T> {
    type Output = T;
    /// # Panics
    /// When the set does not have `o`.
    fn index(&self, o: &Objective) -> &T {
        self.get(o).unwrap_or_else(|| panic!("no objective {} here", o.name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_the_interface() {
        let names: Vec<&str> = STUDY.iter().map(|o| o.name).collect();
        assert_eq!(names, ["rms_h1", "roadhold", "roadhold_hz", "peak_hz", "ms_disp", "ms_acc"]);
        let names: Vec<&str> = PHYSICAL.iter().map(|o| o.name).collect();
        assert_eq!(
            names,
            ["acc_rms", "acc_w_rms", "travel_rms", "tyre_load_rms", "lift_off", "sag"]
        );
        for (i, o) in OBJECTIVES.iter().enumerate() {
            assert_eq!(o.index(), i);
            assert_eq!(Objective::by_name(o.name), Some(*o));
        }
        for (set, family) in [(&STUDY[..], Family::Study), (&PHYSICAL[..], Family::Physical)] {
            assert!(set.iter().all(|o| o.family == family));
            assert_eq!(family.objectives(), set);
            // Every kernel output a family reads is in its kernel's output set.
            for o in set.iter().filter_map(|o| o.output()) {
                assert!(family.outputs().contains(&o), "{}", o.name());
            }
        }
        assert_eq!(STUDY.len() + PHYSICAL.len(), OBJECTIVES.len());
        // Every kernel-read objective reads an output the kernel accumulates.
        for o in OBJECTIVES.iter().filter_map(|o| o.output()) {
            assert!(o.index().is_some(), "{}", o.name());
        }
    }

    /// Hand-worked: runs of mean squares 1, 4, 9 with scale 2 give the value 2 √(14/3),
    /// per-run values 2, 4, 6, and the standard error 2 se(mean) / (2 √mean); the lift-off
    /// probability and its delta-method error against tabulated normal values.
    #[test]
    fn rms_and_lift_off_estimates() {
        let e = rms_estimate(&[1.0, 4.0, 9.0], 2.0);
        let mean: f64 = 14.0 / 3.0;
        assert!((e.value - 2.0 * mean.sqrt()).abs() < 1e-15);
        assert_eq!(e.per_run, [2.0, 4.0, 6.0]);
        let var = [1.0, 4.0, 9.0].iter().map(|v: &f64| (v - mean).powi(2)).sum::<f64>() / 2.0;
        let se_mean = (var / 3.0).sqrt();
        assert!((e.se - 2.0 * se_mean / (2.0 * mean.sqrt())).abs() < 1e-15);
        // Φ(−1/r) at r = 0.5: Φ(−2) = 0.0227501319481792 (tables); statrs' erfc is good to
        // about 5e-11 relative there, and 1e-9 at Φ(−6) = 9.86587645037698e-10.
        assert!((lift_off(0.5) / 0.022_750_131_948_179_2 - 1.0).abs() < 1e-9, "{}", lift_off(0.5));
        assert!((lift_off(1.0 / 6.0) / 9.865_876_450_376_98e-10 - 1.0).abs() < 1e-8);
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-16);
        let l = lift_off_estimate(&ObjectiveEstimate { value: 0.5, se: 0.01, per_run: vec![0.5] });
        // φ(2) / 0.25 · 0.01 with φ(2) = 0.053990966513188.
        assert!((l.se - 0.053_990_966_513_188 / 0.25 * 0.01).abs() < 1e-14);
        let car = QuarterCar::new(2.0e4, 1e3).unwrap();
        assert!((sag(&car) - 250.0 * 9.81 / 2.0e4).abs() < 1e-16);
        assert!((Scale::TyreLoad.factor(&car) - 1e5 / (275.0 * 9.81)).abs() < 1e-12);
    }
}
