//! Exact answers for the passive car, reaching the road only through its model's shaping
//! filters: the continuous car's objectives (Lyapunov equation of the car and road filter
//! together, peaks of the closed-form responses), and the exact expectation of the
//! time-domain estimators of a *discretised* scheme (the discrete filter composed with the
//! scheme's step map, start-up included), which the control variate and the validation
//! studies compare with.

use std::cell::OnceCell;

use faer::Mat;
use ridemap_integrators::outputs::{N_OUTPUTS, OUTPUTS, QuadraticOutput};
use ridemap_integrators::{Scheme, stationary};
use ridemap_model::{ModelError, Peak, PeakSearch, QuarterCar, linalg};
use ridemap_roads::{RoadModel, ShapingFilter};

use crate::error::{SimError, invalid};
use crate::objectives::{Estimand, Objective, PerObjective, Response};

/// `[[A, b C_r], [0, A_r]]` and `[b D_r; B_r]`: the 4-state car `x' = A x + b z` (or
/// `x_{n+1} = A x_n + b z_n`) driven by the filter's output `z`. A filter without states
/// leaves `A` as it is and scales `b` by `D`.
fn augment(a: &Mat<f64>, b: &[f64; 4], f: &ShapingFilter) -> (Mat<f64>, Vec<f64>) {
    let (r, n) = (f.states(), 4 + f.states());
    let aug = Mat::from_fn(n, n, |i, j| match (i < 4, j < 4) {
        (true, true) => a[(i, j)],
        (true, false) => b[i] * f.c[j - 4],
        (false, true) => 0.0,
        (false, false) => f.a[(i - 4) * r + (j - 4)],
    });
    let input = (0..n).map(|i| if i < 4 { b[i] * f.d } else { f.b[i - 4] }).collect();
    (aug, input)
}

/// `noise · c M cᵀ` for the output `y = c x + d z` on the augmented state (`c` extended by
/// `d C_r` on the filter's states).
fn quadratic(c4: [f64; 4], d: f64, f: &ShapingFilter, m: &Mat<f64>) -> f64 {
    let c: Vec<f64> = c4.iter().copied().chain(f.c.iter().map(|&cr| d * cr)).collect();
    f.noise * linalg::quadratic_form(&c, m)
}

/// The exact passive answers at one point, computed on demand and kept: one Lyapunov
/// solve per input (unit white for the transfer-function integrals, the road model for
/// the mean squares) and one peak search per response.
#[derive(Debug)]
pub struct PassiveSolution<'a> {
    car: QuarterCar,
    road: &'a dyn RoadModel,
    search: &'a PeakSearch,
    white: OnceCell<linalg::Solution>,
    driven: OnceCell<linalg::Solution>,
    peaks: [OnceCell<Peak>; 2],
}

/// The unit white input of the transfer-function integrals: `∫₀^∞ |H|² dw = π c P cᵀ`.
fn unit_white() -> ShapingFilter {
    ShapingFilter { a: vec![], b: vec![], c: vec![], d: 1.0, noise: std::f64::consts::PI }
}

impl<'a> PassiveSolution<'a> {
    /// The answers of `car` on `road`, peaks found by `search`.
    pub fn new(car: QuarterCar, road: &'a dyn RoadModel, search: &'a PeakSearch) -> Self {
        Self {
            car,
            road,
            search,
            white: OnceCell::new(),
            driven: OnceCell::new(),
            peaks: Default::default(),
        }
    }

    /// The Lyapunov solution of the car driven by `filter`, balanced where the kernel's
    /// outputs need it (see `linalg::continuous_guarded`).
    fn covariance<'s>(
        &'s self,
        cell: &'s OnceCell<linalg::Solution>,
        filter: &ShapingFilter,
    ) -> Result<&'s linalg::Solution, ModelError> {
        if let Some(p) = cell.get() {
            return Ok(p);
        }
        let ss = self.car.state_space();
        let (a, b) = augment(&ss.a, &ss.b, filter);
        let q = Mat::from_fn(b.len(), b.len(), |i, j| b[i] * b[j]);
        let rows: Vec<Vec<f64>> = OUTPUTS
            .iter()
            .map(|o| {
                let (c, d) = o.physical(&ss);
                c.iter().copied().chain(filter.c.iter().map(|&cr| d * cr)).collect()
            })
            .collect();
        let rows: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
        let p = match linalg::continuous_guarded(&a, &q, &rows) {
            Err(ModelError::SingularLyapunov) => {
                return Err(self.car.inaccurate("x_s", f64::INFINITY, f64::INFINITY));
            }
            other => other?,
        };
        Ok(cell.get_or_init(|| p))
    }

    /// The mean square of `out` per unit reference PSD on the road; `None` where it is
    /// infinite (an output that the road's white noise reaches directly, `d D ≠ 0`).
    ///
    /// # Errors
    /// When the Lyapunov equation cannot be solved.
    pub fn mean_square(&self, out: &QuadraticOutput) -> Result<Option<f64>, ModelError> {
        self.continuous_mean_square(out, &self.driven, &self.road.continuous())
    }

    /// `∫₀^∞ |R|² dw` (rad/s), `None` where it diverges.
    ///
    /// # Errors
    /// When the Lyapunov equation cannot be solved.
    pub fn band_integral_sq(&self, r: Response) -> Result<Option<f64>, ModelError> {
        let Some(out) = r.output() else { return Ok(None) };
        self.continuous_mean_square(&out, &self.white, &unit_white())
    }

    fn continuous_mean_square(
        &self,
        out: &QuadraticOutput,
        cell: &OnceCell<linalg::Solution>,
        filter: &ShapingFilter,
    ) -> Result<Option<f64>, ModelError> {
        let (c, d) = out.physical(&self.car.state_space());
        if d * filter.d != 0.0 {
            return Ok(None);
        }
        let sol = self.covariance(cell, filter)?;
        let row: Vec<f64> = c.iter().copied().chain(filter.c.iter().map(|&cr| d * cr)).collect();
        self.car.check(sol, out.name(), &row)?;
        Ok(Some(quadratic(c, d, filter, &sol.p)))
    }

    /// The peak of `|R|`.
    pub fn peak(&self, r: Response) -> Peak {
        let i = match r {
            Response::H1 => 0,
            Response::H2MinusOne => 1,
        };
        *self.peaks[i].get_or_init(|| r.exact_peak(&self.car, self.search))
    }

    /// The exact value of `o`.
    ///
    /// # Errors
    /// When a Lyapunov equation cannot be solved, or the value is infinite.
    pub fn value(&self, o: &Objective) -> Result<f64, SimError> {
        let infinite = || invalid("objective", o.name, "has no finite exact value");
        Ok(match o.estimand {
            Estimand::BandIntegralSq { response, .. } => {
                self.band_integral_sq(response)?.ok_or_else(infinite)?
            }
            Estimand::PeakValue { response, .. } => self.peak(response).value,
            Estimand::PeakHz { response, .. } => self.peak(response).hz,
            Estimand::MeanSquare(out) => self.mean_square(&out)?.ok_or_else(infinite)?,
        })
    }

    /// Every objective's exact value.
    ///
    /// # Errors
    /// As [`PassiveSolution::value`].
    pub fn values(&self) -> Result<PerObjective<f64>, SimError> {
        PerObjective::try_from_fn(|o| self.value(o))
    }
}

/// The exact expectation of the time-domain estimator of every kernel output (per unit
/// reference PSD) for the passive `car` simulated by `scheme` at `dt` on `road` from rest,
/// skipping `burn_steps` steps and averaging `steps`: what the estimates converge to.
///
/// # Errors
/// When a Stein equation cannot be solved.
pub fn scheme_expectation(
    car: &QuarterCar,
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
    burn_steps: u64,
    steps: u64,
) -> Result<[f64; N_OUTPUTS], ModelError> {
    let (phi, gamma) = scheme.step_matrices(car, dt);
    let filter = road.discrete(dt);
    let (phi, b) = augment(&phi, &gamma, &filter);
    let q = Mat::from_fn(b.len(), b.len(), |i, j| b[i] * b[j]);
    let m = stationary::window_mean_covariance(&phi, &q, burn_steps, steps)?;
    let ss = car.state_space();
    // The feed-through `d D ε_n` is the step's own noise, independent of the state at its
    // start: it adds `noise (d D)²`.
    Ok(std::array::from_fn(|k| {
        let (c, d) = OUTPUTS[k].physical(&ss);
        let q = quadratic(c, d, &filter, &m);
        if d == 0.0 { q } else { q + filter.noise * (d * filter.d).powi(2) }
    }))
}

/// The long-run mean square of every kernel output (per unit reference PSD) of the passive
/// `car` simulated by `scheme` at `dt` on `road`: the stationary covariance of the scheme
/// and the road's discrete filter together.
///
/// # Errors
/// When the Stein equation cannot be solved.
pub fn scheme_stationary(
    car: &QuarterCar,
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
) -> Result<[f64; N_OUTPUTS], ModelError> {
    let (phi, gamma) = scheme.step_matrices(car, dt);
    let filter = road.discrete(dt);
    let (phi, b) = augment(&phi, &gamma, &filter);
    let q = Mat::from_fn(b.len(), b.len(), |i, j| b[i] * b[j]);
    let p = linalg::discrete(&phi, &q)?;
    let ss = car.state_space();
    Ok(std::array::from_fn(|k| {
        let (c, d) = OUTPUTS[k].physical(&ss);
        let q = quadratic(c, d, &filter, &p);
        if d == 0.0 { q } else { q + filter.noise * (d * filter.d).powi(2) }
    }))
}

/// How far a run's time-domain estimates sit from the long-run values because the car
/// starts from rest: the worst relative bias `E[estimate] / stationary − 1` over the points
/// and the kernel's outputs, for the passive car at the nominal damping (for a semi-active
/// law, the passive car at its nominal coefficient stands in: the start-up transient is the
/// car's slow modes, which the law moves little).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transient {
    /// The point, N/m.
    pub ks: f64,
    /// The point, N·s/m.
    pub cs: f64,
    /// The output, `x_s` or `a_s`.
    pub output: &'static str,
    /// `E[estimate] / stationary − 1`.
    pub bias: f64,
    /// The point's settling time from rest (its slowest mode's share of the covariance
    /// down to 1e-3), s.
    pub settling_s: f64,
}

/// The worst [`Transient`] over `points` for runs of `steps` after `burn_steps` at `dt`.
///
/// # Errors
/// When a Stein equation cannot be solved.
pub fn worst_transient(
    vehicle: crate::spec::Vehicle,
    points: &[(f64, f64)],
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
    burn_steps: u64,
    steps: u64,
) -> Result<Option<Transient>, SimError> {
    use rayon::prelude::*;
    let per_point: Vec<Option<(f64, f64, usize, f64)>> = points
        .par_iter()
        .map(|&(ks, cs)| {
            let car = vehicle.at(ks, cs).build()?;
            let expected = scheme_expectation(&car, scheme, dt, road, burn_steps, steps)?;
            let stationary = scheme_stationary(&car, scheme, dt, road)?;
            Ok::<_, SimError>(
                (0..N_OUTPUTS)
                    .map(|k| (ks, cs, k, expected[k] / stationary[k] - 1.0))
                    .max_by(|a, b| a.3.abs().total_cmp(&b.3.abs())),
            )
        })
        .collect::<Result<_, _>>()?;
    // The first point of the largest bias, in point order, whatever the threads.
    let Some((ks, cs, k, bias)) =
        per_point.into_iter().flatten().reduce(|a, b| if b.3.abs() > a.3.abs() { b } else { a })
    else {
        return Ok(None);
    };
    let settling_s = vehicle.at(ks, cs).build()?.slowest_settling(1e-3)?;
    Ok(Some(Transient { ks, cs, output: OUTPUTS[k].name(), bias, settling_s }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objectives::{MS_ACC, MS_DISP, OBJECTIVES, PEAK_HZ, RMS_H1, ROADHOLD};
    use ridemap_roads::WhiteRoad;

    /// On the white road every exact value is the model's own, bit for bit: the road's
    /// filter adds no state and scales by one.
    #[test]
    fn white_road_values_are_the_models() {
        let road = WhiteRoad::new(0.01).unwrap();
        let search = PeakSearch::default();
        for (ks, cs) in [(1e3, 1e3), (1e5, 1e2), (2e2, 3e4)] {
            let car = QuarterCar::new(ks, cs).unwrap();
            let sol = PassiveSolution::new(car, &road, &search);
            let (rms, acc) = car.mean_squares().unwrap();
            let v = sol.values().unwrap();
            assert_eq!(v[&RMS_H1], rms);
            assert_eq!(v[&MS_DISP], rms);
            assert_eq!(v[&MS_ACC], acc);
            assert_eq!(v[&ROADHOLD], car.roadhold(&search).value);
            assert_eq!(v[&PEAK_HZ], car.peak_h1(&search).hz);
            assert_eq!(v.iter().count(), OBJECTIVES.len());
        }
        assert!(
            (PassiveSolution::new(QuarterCar::new(1e3, 1e3).unwrap(), &road, &search)
                .value(&RMS_H1)
                .unwrap()
                - 8.50131)
                .abs()
                < 0.5e-5
        );
    }

    /// A road with a state: z the output of `ξ' = −a ξ + ε` (first-order coloured noise).
    /// For the body displacement the augmented Lyapunov equation must equal the frequency
    /// integral `∫₀^∞ |H1|² S_z(w) dw` with `S_z = (noise/π) / (w² + a²)` one-sided, here
    /// by Simpson's rule in ln w (an independent quadrature).
    #[test]
    fn a_coloured_road_matches_the_frequency_integral() {
        #[derive(Debug)]
        struct Coloured(f64);
        impl RoadModel for Coloured {
            fn name(&self) -> String {
                "coloured".into()
            }
            fn check(&self, _: f64) -> Result<(), ridemap_roads::RoadError> {
                Ok(())
            }
            fn stream(&self, _: u64, _: u64, _: f64) -> Box<dyn ridemap_roads::SampleStream> {
                unimplemented!("not simulated")
            }
            fn one_sided_psd(&self, w: f64, _: f64) -> f64 {
                1.0 / (w * w + self.0 * self.0)
            }
            fn reference_psd(&self, _: f64) -> f64 {
                1.0
            }
            fn continuous(&self) -> ShapingFilter {
                ShapingFilter {
                    a: vec![-self.0],
                    b: vec![1.0],
                    c: vec![1.0],
                    d: 0.0,
                    noise: std::f64::consts::PI,
                }
            }
            fn discrete(&self, _: f64) -> ShapingFilter {
                unimplemented!("not simulated")
            }
        }
        let road = Coloured(3.0);
        let search = PeakSearch::default();
        let car = QuarterCar::new(2e4, 1500.0).unwrap();
        let got = PassiveSolution::new(car, &road, &search)
            .mean_square(&BODY_DISPLACEMENT_OUT)
            .unwrap()
            .unwrap();
        let (u0, u1, n) = ((1e-5f64).ln(), (1e5f64).ln(), 200_000);
        let h = (u1 - u0) / n as f64;
        let f = |u: f64| {
            let w = u.exp();
            car.h1(w).norm_sqr() * road.one_sided_psd(w, 0.0) * w
        };
        let inner: f64 =
            (1..n).map(|i| f(u0 + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
        // Below 1e-5 rad/s |H1| = 1 and S_z = 1/a²: the tail is 1e-5 / a².
        let want = (f(u0) + f(u1) + inner) * h / 3.0 + 1e-5 / 9.0;
        assert!((got / want - 1.0).abs() < 1e-7, "{got} vs {want}");
    }

    const BODY_DISPLACEMENT_OUT: QuadraticOutput = ridemap_integrators::outputs::BODY_DISPLACEMENT;

    /// Tyre deflection `x_u − z` on the white road has infinite variance (|H2 − 1| → 1 as
    /// w → ∞): no finite exact value, never a number.
    #[test]
    fn a_road_fed_output_has_no_finite_value_on_a_white_road() {
        let (road, search) = (WhiteRoad::new(0.01).unwrap(), PeakSearch::default());
        let tyre = QuadraticOutput::new("x_u - z", [0.0, 1.0, 0.0, 0.0, 0.0, -1.0]);
        let sol = PassiveSolution::new(QuarterCar::new(1e4, 1e3).unwrap(), &road, &search);
        assert_eq!(sol.mean_square(&tyre).unwrap(), None);
        assert_eq!(sol.band_integral_sq(Response::H2MinusOne).unwrap(), None);
    }

    /// The scheme's expectation through the white road's discrete filter equals the
    /// direct window mean of the scheme's own recursion.
    #[test]
    fn scheme_expectation_is_the_window_mean() {
        let car = QuarterCar::new(1e5, 100.0).unwrap();
        let (dt, n0, n) = (1e-3, 300u64, 2000u64);
        let road = WhiteRoad::new(0.01).unwrap();
        let got = scheme_expectation(&car, Scheme::Rk4, dt, &road, n0, n).unwrap();
        let (phi, gamma) = Scheme::Rk4.step_matrices(&car, dt);
        let q = Mat::from_fn(4, 4, |i, j| gamma[i] * gamma[j]);
        let m = stationary::window_mean_covariance(&phi, &q, n0, n).unwrap();
        let ss = car.state_space();
        let norm = std::f64::consts::PI / dt;
        assert_eq!(got[0], norm * linalg::quadratic_form(&ss.c_disp, &m));
        assert_eq!(got[1], norm * linalg::quadratic_form(&ss.c_acc, &m));
    }
}
