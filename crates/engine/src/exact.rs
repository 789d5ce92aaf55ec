//! Exact answers for the passive car, reaching the road only through its model's shaping
//! filters: the continuous car's objectives (Lyapunov equation of the car and road filter
//! together, peaks of the closed-form responses), and the exact expectation of the
//! time-domain estimators of a *discretised* scheme (the discrete filter composed with the
//! scheme's step map, start-up included), which the control variate and the validation
//! studies compare with; and what `simulate` shows beside its estimates ([`Exact`]).
//!
//! Which objectives and kernel outputs a road's values are computed for (its [`Family`],
//! its [`OutputSet`]) the caller says, from the road's cell estimator
//! (`crate::plan::Planner`): this module never asks the road's family.

use std::cell::OnceCell;

use faer::Mat;
use ridemap_control::Control;
use ridemap_integrators::outputs::{N_OUTPUTS, OUTPUTS, OutputSet, QuadraticOutput};
use ridemap_integrators::{Scheme, stationary};
use ridemap_model::{Complex64, ModelError, Peak, PeakSearch, QuarterCar, StateSpace, linalg};
use ridemap_roads::{RoadModel, ShapingFilter};
use ridemap_spectral::Weighting;

use crate::error::{SimError, invalid};
use crate::objectives::{
    ACC_RMS, ACC_W_RMS, Estimand, Family, Objective, PerObjective, Response, TRAVEL_RMS,
    TYRE_LOAD_RMS, lift_off, sag,
};

/// The car (continuous `x' = A x + b z`, or a scheme's `x_{n+1} = A x_n + b z_n`) driven by
/// a road filter's output `z`, as one linear system driven by the filter's white noise `ε`.
///
/// In **absolute** coordinates the state is `[x, ξ]`: `[[A, b C_r], [0, A_r]]` with input
/// `[b D_r; B_r]` (a filter without states leaves `A` and scales `b` by `D_r`). A road
/// whose sample is a filter state (`D_r = 0`, the ISO 8608 road) is composed in
/// **relative** coordinates instead, positions measured from the road, `p = x − e z` with
/// `e = [1, 1, 0, 0]`: since a level road displaced by `z` leaves the car at rest at
/// `x = e z` (`A e + b = 0`, and `Φ e + Γ = e` for a consistent scheme), `p' = A p − e ż`
/// and `p_{n+1} = Φ p_n − e (z_{n+1} − z_n)`. Road states that `ż` (or `z_{n+1} − z_n`)
/// does not read are dropped: on the velocity-white road (cut-off 0) `z` wanders without
/// bound, yet every output that is a difference of positions (travel, tyre deflection,
/// acceleration) is stationary and computed from the car's states alone.
#[derive(Debug, Clone)]
struct Composite {
    a: Mat<f64>,
    /// The input matrix, states × the filter's noises.
    b: Mat<f64>,
    noise: f64,
    /// Relative coordinates.
    relative: bool,
    /// The road filter's `C_r` over its kept states (after the car's four).
    c_road: Vec<f64>,
    /// Whether `C_r` reads a dropped (wandering) road state.
    wanders: bool,
    /// The road's feed-through `D_r` (absolute coordinates only), one per noise.
    d_road: Vec<f64>,
}

const E: [f64; 4] = [1.0, 1.0, 0.0, 0.0];

impl Composite {
    /// `a`, `b` (the car's, continuous or discrete) with the filter `f`; `discrete` says
    /// whether the increment is `z_{n+1} − z_n` (else `ż`).
    fn new(a: &Mat<f64>, b: &[f64; 4], f: &ShapingFilter, discrete: bool) -> Self {
        let (r, m) = (f.states(), f.inputs());
        if f.d.iter().any(|&v| v != 0.0) || r == 0 {
            let n = 4 + r;
            let aug = Mat::from_fn(n, n, |i, j| match (i < 4, j < 4) {
                (true, true) => a[(i, j)],
                (true, false) => b[i] * f.c[j - 4],
                (false, true) => 0.0,
                (false, false) => f.a[(i - 4) * r + (j - 4)],
            });
            let input =
                Mat::from_fn(n, m, |i, j| if i < 4 { b[i] * f.d[j] } else { f.b_at(i - 4, j) });
            return Self {
                a: aug,
                b: input,
                noise: f.noise,
                relative: false,
                c_road: f.c.clone(),
                wanders: false,
                d_road: f.d.clone(),
            };
        }
        // The road's increment reads the filter through `C (A_r − δ I)` (δ = 1 for a step,
        // 0 for a derivative) and the noise through `C B_r`.
        let delta = if discrete { 1.0 } else { 0.0 };
        let ca: Vec<f64> = (0..r)
            .map(|j| (0..r).map(|k| f.c[k] * f.a[k * r + j]).sum::<f64>() - delta * f.c[j])
            .collect();
        let cb: Vec<f64> = (0..m).map(|j| (0..r).map(|k| f.c[k] * f.b_at(k, j)).sum()).collect();
        // Kept: the states the increment reads, and those the kept states read.
        let mut keep: Vec<bool> = ca.iter().map(|&v| v != 0.0).collect();
        loop {
            let more: Vec<usize> = (0..r)
                .filter(|&j| !keep[j] && (0..r).any(|i| keep[i] && f.a[i * r + j] != 0.0))
                .collect();
            if more.is_empty() {
                break;
            }
            more.into_iter().for_each(|j| keep[j] = true);
        }
        let kept: Vec<usize> = (0..r).filter(|&j| keep[j]).collect();
        let n = 4 + kept.len();
        let aug = Mat::from_fn(n, n, |i, j| match (i < 4, j < 4) {
            (true, true) => a[(i, j)],
            (true, false) => -E[i] * ca[kept[j - 4]],
            (false, true) => 0.0,
            (false, false) => f.a[kept[i - 4] * r + kept[j - 4]],
        });
        let input =
            Mat::from_fn(n, m, |i, j| if i < 4 { -E[i] * cb[j] } else { f.b_at(kept[i - 4], j) });
        Self {
            a: aug,
            b: input,
            noise: f.noise,
            relative: true,
            c_road: kept.iter().map(|&j| f.c[j]).collect(),
            wanders: (0..r).any(|j| !keep[j] && f.c[j] != 0.0),
            d_road: vec![0.0; m],
        }
    }

    fn states(&self) -> usize {
        self.b.nrows()
    }

    /// `B Bᵀ`.
    fn q(&self) -> Mat<f64> {
        let b = &self.b;
        Mat::from_fn(b.nrows(), b.nrows(), |i, j| {
            (0..b.ncols()).map(|k| b[(i, k)] * b[(j, k)]).sum()
        })
    }

    /// The row of `y = c · x + d z` on the composite state and the variance per unit noise
    /// that `d D_r` feeds straight through (absolute coordinates); `None` where `y` reads a
    /// road state that was dropped (it wanders: no stationary value).
    fn row(&self, c: [f64; 4], d: f64) -> Option<(Vec<f64>, f64)> {
        let on_road = if self.relative { c[0] + c[1] + d } else { d };
        if self.wanders && on_road != 0.0 {
            return None;
        }
        let mut row: Vec<f64> = c.to_vec();
        row.extend(self.c_road.iter().map(|&v| on_road * v));
        row.resize(self.states(), 0.0);
        Some((row, self.d_road.iter().map(|&v| (d * v) * (d * v)).sum()))
    }

    /// The continuous system with a weighting filter `x_w' = A_w x_w + B_w a_s` appended,
    /// `a_s = acc · x` (a row over this system's states), and the row of its output
    /// `a_w = C_w x_w + D_w a_s`.
    fn weighted(&self, acc: &[f64], w: &Weighting) -> (Self, Vec<f64>) {
        let f = w.state_space();
        let (n, m) = (self.states(), f.b.len());
        let a = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
            (true, true) => self.a[(i, j)],
            (true, false) => 0.0,
            (false, true) => f.b[i - n] * acc[j],
            (false, false) => f.a[(i - n) * m + (j - n)],
        });
        let b =
            Mat::from_fn(n + m, self.b.ncols(), |i, j| if i < n { self.b[(i, j)] } else { 0.0 });
        let row = (0..n + m).map(|j| if j < n { f.d * acc[j] } else { f.c[j - n] }).collect();
        (Self { a, b, ..self.clone() }, row)
    }
}

/// The exact passive answers at one point, computed on demand and kept: one Lyapunov
/// solve per input (unit white for the transfer-function integrals, the road model for
/// the mean squares, the road model with the Wk filter for the weighted acceleration) and
/// one peak search per response.
#[derive(Debug)]
pub struct PassiveSolution<'a> {
    car: QuarterCar,
    road: &'a dyn RoadModel,
    family: Family,
    search: &'a PeakSearch,
    white: OnceCell<(Composite, linalg::Solution)>,
    driven: OnceCell<(Composite, linalg::Solution)>,
    weighted: OnceCell<f64>,
    peaks: [OnceCell<Peak>; 2],
}

/// The unit white input of the transfer-function integrals: `∫₀^∞ |H|² dw = π c P cᵀ`.
fn unit_white() -> ShapingFilter {
    ShapingFilter { a: vec![], b: vec![], c: vec![], d: vec![1.0], noise: std::f64::consts::PI }
}

impl<'a> PassiveSolution<'a> {
    /// The answers of `car` on `road`, whose objectives and kernel outputs are `family`'s
    /// (its cell estimator's), peaks found by `search`.
    pub fn new(
        car: QuarterCar,
        road: &'a dyn RoadModel,
        family: Family,
        search: &'a PeakSearch,
    ) -> Self {
        Self {
            car,
            road,
            family,
            search,
            white: OnceCell::new(),
            driven: OnceCell::new(),
            weighted: OnceCell::new(),
            peaks: Default::default(),
        }
    }

    /// The Lyapunov solution of the car driven by `filter`, balanced where the kernel's
    /// outputs need it (see `linalg::continuous_guarded`).
    fn covariance<'s>(
        &'s self,
        cell: &'s OnceCell<(Composite, linalg::Solution)>,
        filter: &ShapingFilter,
    ) -> Result<&'s (Composite, linalg::Solution), ModelError> {
        if let Some(p) = cell.get() {
            return Ok(p);
        }
        let ss = self.car.state_space();
        let sys = Composite::new(&ss.a, &ss.b, filter, false);
        // The rows the guard checks: the road family's kernel outputs (the study's x_s and
        // a_s on the white road, so that its values keep their bits).
        let set = self.family.outputs();
        let rows: Vec<Vec<f64>> = OUTPUTS
            .iter()
            .enumerate()
            .filter(|&(k, _)| set.has(k))
            .filter_map(|(_, o)| {
                let (c, d) = o.physical(&ss);
                sys.row(c, d).filter(|(_, feed)| *feed == 0.0).map(|(r, _)| r)
            })
            .collect();
        let rows: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
        let p = match linalg::continuous_guarded(&sys.a, &sys.q(), &rows) {
            Err(ModelError::SingularLyapunov) => {
                return Err(self.car.inaccurate("x_s", f64::INFINITY, f64::INFINITY));
            }
            other => other?,
        };
        Ok(cell.get_or_init(|| (sys, p)))
    }

    /// The mean square of `out` per unit reference PSD on the road (absolute on a
    /// physical road, whose reference PSD is 1); `None` where it is infinite (an output
    /// that the road's white noise reaches directly, `d D ≠ 0`) or not stationary (one that
    /// reads a wandering road, such as `x_s` on the velocity-white road).
    ///
    /// # Errors
    /// When the Lyapunov equation cannot be solved accurately.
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
        cell: &OnceCell<(Composite, linalg::Solution)>,
        filter: &ShapingFilter,
    ) -> Result<Option<f64>, ModelError> {
        let (sys, sol) = self.covariance(cell, filter)?;
        let (c, d) = out.physical(&self.car.state_space());
        let Some((row, feed)) = sys.row(c, d) else { return Ok(None) };
        if feed != 0.0 {
            return Ok(None);
        }
        self.car.check(sol, out.name(), &row)?;
        Ok(Some(sys.noise * linalg::quadratic_form(&row, &sol.p)))
    }

    /// The mean square of the Wk-weighted body acceleration (ISO 2631-1), m²/s⁴ on a
    /// physical road: the Lyapunov equation of the car, the road filter and the Wk filter
    /// together.
    ///
    /// # Errors
    /// When the Lyapunov equation cannot be solved accurately.
    pub fn weighted_mean_square(&self) -> Result<f64, ModelError> {
        if let Some(&v) = self.weighted.get() {
            return Ok(v);
        }
        let ss = self.car.state_space();
        let sys = Composite::new(&ss.a, &ss.b, &self.road.continuous(), false);
        let (acc, _) = sys.row(ss.c_acc, 0.0).expect("acceleration reads no road state");
        let (big, row) = sys.weighted(&acc, &Weighting::wk());
        let sol = self.car.lyapunov(&big.a, &big.q(), &[("a_w", &row)])?;
        let v = big.noise * linalg::quadratic_form(&row, &sol.p);
        Ok(*self.weighted.get_or_init(|| v))
    }

    /// The peak of `|R|`.
    ///
    /// # Errors
    /// A resonance too sharp to place in double precision (refused, naming the car).
    pub fn peak(&self, r: Response) -> Result<Peak, ModelError> {
        let i = match r {
            Response::H1 => 0,
            Response::H2MinusOne => 1,
        };
        if let Some(&p) = self.peaks[i].get() {
            return Ok(p);
        }
        let p = r.exact_peak(&self.car, self.search)?;
        Ok(*self.peaks[i].get_or_init(|| p))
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
            Estimand::PeakValue { response, .. } => self.peak(response)?.value,
            Estimand::PeakHz { response, .. } => self.peak(response)?.hz,
            Estimand::MeanSquare(out) => self.mean_square(&out)?.ok_or_else(infinite)?,
            Estimand::Rms { output, scale } => {
                scale.factor(&self.car) * self.mean_square(&output)?.ok_or_else(infinite)?.sqrt()
            }
            Estimand::WeightedRms => self.weighted_mean_square()?.sqrt(),
            Estimand::LiftOff => lift_off(self.value(&TYRE_LOAD_RMS)?),
            Estimand::Sag => sag(&self.car),
        })
    }

    /// Every objective's exact value, for the objectives of maps on this road.
    ///
    /// # Errors
    /// As [`PassiveSolution::value`].
    pub fn values(&self) -> Result<PerObjective<f64>, SimError> {
        PerObjective::try_from_fn(self.family.objectives(), |o| self.value(o))
    }
}

/// The scheme and the road's discrete filter composed, with `B Bᵀ`.
fn scheme_system(
    car: &QuarterCar,
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
) -> (Composite, Mat<f64>) {
    let (phi, gamma) = scheme.step_matrices(car, dt);
    let sys = Composite::new(&phi, &gamma, &road.discrete(dt), true);
    let q = sys.q();
    (sys, q)
}

/// `c M cᵀ` (with the straight-through noise) of every output of `set` that has a
/// stationary value on this composite, `None` for the others.
fn outputs_of(
    car: &QuarterCar,
    sys: &Composite,
    set: OutputSet,
    m: &Mat<f64>,
) -> [Option<f64>; N_OUTPUTS] {
    let ss = car.state_space();
    std::array::from_fn(|k| {
        if !set.has(k) {
            return None;
        }
        let (c, d) = OUTPUTS[k].physical(&ss);
        // The feed-through `d D ε_n` is the step's own noise, independent of the state at
        // its start: it adds `noise |d D|²`.
        sys.row(c, d).map(|(row, feed)| sys.noise * (linalg::quadratic_form(&row, m) + feed))
    })
}

/// The exact expectation of the time-domain estimator of every kernel output in `outputs`
/// (the road's cell estimator's; per unit reference PSD; `None` for the others and for
/// outputs without a stationary value) for the passive `car` simulated by `scheme` at `dt` on `road` from
/// rest, skipping `burn_steps` steps and averaging `steps`: what the estimates converge to.
///
/// # Errors
/// When a Stein equation cannot be solved.
pub fn scheme_expectation(
    car: &QuarterCar,
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
    outputs: OutputSet,
    burn_steps: u64,
    steps: u64,
) -> Result<[Option<f64>; N_OUTPUTS], ModelError> {
    let (sys, q) = scheme_system(car, scheme, dt, road);
    let m = stationary::window_mean_covariance(&sys.a, &q, burn_steps, steps)?;
    Ok(outputs_of(car, &sys, outputs, &m))
}

/// The long-run mean square of every kernel output in `outputs` (per unit reference PSD) of the passive `car` simulated by `scheme` at `dt` on `road`: the
/// stationary covariance of the scheme and the road's discrete filter together.
///
/// # Errors
/// When the Stein equation cannot be solved.
pub fn scheme_stationary(
    car: &QuarterCar,
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
    outputs: OutputSet,
) -> Result<[Option<f64>; N_OUTPUTS], ModelError> {
    let (sys, q) = scheme_system(car, scheme, dt, road);
    let p = linalg::discrete(&sys.a, &q)?;
    Ok(outputs_of(car, &sys, outputs, &p))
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
    /// The output, such as `x_s` or `a_s`.
    pub output: &'static str,
    /// `E[estimate] / stationary − 1`.
    pub bias: f64,
    /// The point's settling time from rest (its slowest mode's share of the covariance
    /// down to 1e-3), s.
    pub settling_s: f64,
}

/// The worst [`Transient`] over `points` for runs of `steps` after `burn_steps` at `dt`,
/// over the kernel outputs in `outputs`.
///
/// # Errors
/// When a Stein equation cannot be solved.
pub fn worst_transient(
    vehicle: crate::spec::Vehicle,
    points: &[(f64, f64)],
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
    outputs: OutputSet,
    burn_steps: u64,
    steps: u64,
) -> Result<Option<Transient>, SimError> {
    use rayon::prelude::*;
    let per_point: Vec<Option<(f64, f64, usize, f64)>> = points
        .par_iter()
        .map(|&(ks, cs)| {
            let car = vehicle.at(ks, cs).build()?;
            let expected = scheme_expectation(&car, scheme, dt, road, outputs, burn_steps, steps)?;
            let stationary = scheme_stationary(&car, scheme, dt, road, outputs)?;
            Ok::<_, SimError>(
                (0..N_OUTPUTS)
                    .filter_map(|k| Some((ks, cs, k, expected[k]? / stationary[k]? - 1.0)))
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
    use crate::objectives::{
        ACC_RMS, ACC_W_RMS, LIFT_OFF, MS_ACC, MS_DISP, PEAK_HZ, PHYSICAL, RMS_H1, ROADHOLD, SAG,
        STUDY, TRAVEL_RMS,
    };
    use ridemap_model::QuarterCarParams;
    use ridemap_roads::{Iso8608Road, WhiteRoad};
    use std::f64::consts::PI;

    /// The passive car's answers on `road`, for its family as the planner picks it.
    fn passive<'a>(
        car: QuarterCar,
        road: &'a dyn RoadModel,
        search: &'a PeakSearch,
    ) -> PassiveSolution<'a> {
        crate::plan::Planner::new(road).estimator().passive(car, road, search)
    }

    /// Cars across the passenger-car range (and the study's), `(k_s, c_s, M_s, M_u, k_t)`.
    const CARS: [(f64, f64, f64, f64, f64); 5] = [
        (2e4, 1500.0, 250.0, 25.0, 1e5),
        (1e3, 1e3, 250.0, 25.0, 1e5),
        (1e5, 100.0, 250.0, 25.0, 1e5),
        (3.5e4, 3000.0, 400.0, 45.0, 2.5e5),
        (1.5e4, 900.0, 150.0, 20.0, 1.8e5),
    ];

    /// `∫_lo^hi f(x) dx` by composite Simpson in `u = ln x` (`dx = x du`) on `n` intervals:
    /// the independent quadrature the exact values are checked against.
    fn simpson_ln(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        let (u0, u1) = (lo.ln(), hi.ln());
        let h = (u1 - u0) / n as f64;
        let g = |u: f64| {
            let x = u.exp();
            f(x) * x
        };
        let inner: f64 =
            (1..n).map(|i| g(u0 + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
        (g(u0) + g(u1) + inner) * h / 3.0
    }

    fn car((ks, cs, ms, mu, kt): (f64, f64, f64, f64, f64)) -> QuarterCar {
        QuarterCarParams { ms, mu, kt, ks, cs }.build().unwrap()
    }

    /// MISSION §10's closed forms on the velocity-white road (no cut-off), to 1e-9:
    /// `σ²(z̈_s) = q (c_s² k_t + k_s² (m_s + m_u)) / (2 c_s m_s²)` and
    /// `σ²(x_s − x_u) = q (m_s + m_u) / (2 c_s)`; the sag is `m_s g / k_s`.
    #[test]
    fn velocity_white_road_gives_the_closed_forms() {
        let search = PeakSearch::default();
        for class in ['A', 'C', 'H'] {
            let road = Iso8608Road::class(class, 80.0 / 3.6, 0.0).unwrap();
            let q = road.velocity_intensity();
            for p in CARS {
                let (ks, cs, ms, mu, kt) = p;
                let sol = passive(car(p), &road, &search);
                let acc = q * (cs * cs * kt + ks * ks * (ms + mu)) / (2.0 * cs * ms * ms);
                let travel = q * (ms + mu) / (2.0 * cs);
                let got_acc = sol.value(&ACC_RMS).unwrap().powi(2);
                let got_travel = sol.value(&TRAVEL_RMS).unwrap().powi(2);
                assert!((got_acc / acc - 1.0).abs() < 1e-9, "{class} {p:?}: {got_acc} vs {acc}");
                assert!((got_travel / travel - 1.0).abs() < 1e-9, "{class} {p:?}");
                assert_eq!(sol.value(&SAG).unwrap(), ms * 9.81 / ks);
                // x_s itself wanders with the road: no stationary value.
                assert_eq!(
                    sol.mean_square(&ridemap_integrators::outputs::BODY_DISPLACEMENT).unwrap(),
                    None
                );
            }
        }
    }

    /// The cut-off's effect vanishes as it goes to zero: every physical objective at
    /// `n_c` = 1e-2 … 1e-6 cycle/m approaches its value without a cut-off, the distance
    /// shrinking with `n_c` (at least fivefold per decade; first order in `α = 2π n_c V`).
    #[test]
    fn the_cut_off_effect_vanishes_with_it() {
        let search = PeakSearch::default();
        let p = CARS[0];
        let at = |nc: f64| {
            let road = Iso8608Road::class('C', 80.0 / 3.6, nc).unwrap();
            passive(car(p), &road, &search).values().unwrap()
        };
        let none = at(0.0);
        for o in PHYSICAL.iter().filter(|o| o.name != SAG.name) {
            let d: Vec<f64> = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6]
                .iter()
                .map(|&nc| (at(nc)[o] / none[o] - 1.0).abs())
                .collect();
            for w in d.windows(2) {
                assert!(w[1] < w[0] / 5.0, "{}: {d:?}", o.name);
            }
            assert!(d[4] < 1e-5, "{}: {d:?}", o.name);
        }
    }

    /// The Lyapunov values of the weighted acceleration and the tyre load with the cut-off
    /// against an independent quadrature of their spectra: the road velocity's two-sided
    /// PSD in Hz is `q ω² / (ω² + α²)`, the responses to it are `jω H1` (acceleration,
    /// through `Wk`) and `(H2 − 1) / (jω)` (tyre deflection); Simpson's rule in ln f.
    #[test]
    fn weighted_acceleration_and_tyre_load_match_quadrature() {
        let search = PeakSearch::default();
        let road = Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap();
        let (q, alpha) = (road.velocity_intensity(), road.alpha());
        let wk = Weighting::wk();
        for p in CARS {
            let c = car(p);
            let sol = passive(c, &road, &search);
            let velocity = |w: f64| q * w * w / (w * w + alpha * alpha);
            let integrate =
                |f: &dyn Fn(f64) -> f64| simpson_ln(&|hz| 2.0 * f(hz), 1e-5, 1e5, 400_000);
            let aw = integrate(&|hz| {
                let w = 2.0 * PI * hz;
                wk.magnitude(hz).powi(2) * (w * c.h1(w)).norm_sqr() * velocity(w)
            });
            // Above 1e5 Hz |H2 − 1| = 1 and the velocity is white: the tail is
            // ∫ 2 q / (2π f)² df = 2 q / (4π² · 1e5).
            let tyre = integrate(&|hz| {
                let w = 2.0 * PI * hz;
                (c.h2(w) - 1.0).norm_sqr() / (w * w) * velocity(w)
            }) + 2.0 * q / (4.0 * PI * PI * 1e5);
            let got_aw = sol.value(&ACC_W_RMS).unwrap().powi(2);
            let scale = c.kt() / ((c.ms() + c.mu()) * 9.81);
            let got_tyre = (sol.value(&crate::objectives::TYRE_LOAD_RMS).unwrap() / scale).powi(2);
            assert!((got_aw / aw - 1.0).abs() < 1e-6, "{p:?}: a_w² {got_aw} vs {aw}");
            assert!((got_tyre / tyre - 1.0).abs() < 1e-6, "{p:?}: tyre {got_tyre} vs {tyre}");
            let r = sol.value(&crate::objectives::TYRE_LOAD_RMS).unwrap();
            assert_eq!(sol.value(&LIFT_OFF).unwrap(), crate::objectives::lift_off(r));
        }
    }

    /// Roads of another waviness (a bank of first-order states; with `w = 3` and no
    /// cut-off the displacement wanders and is dropped in relative coordinates): the
    /// Lyapunov values of every physical objective against an independent quadrature of
    /// the responses to the road's displacement spectrum `S(ω)` (from its spatial PSD):
    /// `ω² H1` (acceleration, through Wk for a_w), `H1 − H2` (travel), `H2 − 1` (tyre
    /// deflection); Simpson's rule in ln ω over 1e-4 … 1e8 rad/s.
    #[test]
    fn bank_roads_match_quadrature() {
        let search = PeakSearch::default();
        let wk = Weighting::wk();
        for (w, nc) in [(1.5, 0.011), (2.5, 0.011), (3.0, 0.0)] {
            let road = Iso8608Road::custom(2.56e-4, w, 80.0 / 3.6, nc).unwrap();
            let v = 2.0 * PI * road.speed();
            let psd = |om: f64| road.spatial_psd(om / v) / v;
            for p in CARS {
                let c = car(p);
                let sol = passive(c, &road, &search);
                let integrate =
                    |f: &dyn Fn(f64) -> f64| simpson_ln(&|om| f(om) * psd(om), 1e-4, 1e8, 400_000);
                let acc = integrate(&|om| (om * om * c.h1(om)).norm_sqr());
                let aw = integrate(&|om| {
                    wk.magnitude(om / (2.0 * PI)).powi(2) * (om * om * c.h1(om)).norm_sqr()
                });
                let travel = integrate(&|om| (c.h1(om) - c.h2(om)).norm_sqr());
                // Above 1e8 rad/s |H2 − 1| = 1 and S ≈ S(1e8) (1e8/ω)²: the tail 1e8 S(1e8).
                let tyre = integrate(&|om| (c.h2(om) - 1.0).norm_sqr()) + 1e8 * psd(1e8);
                let scale = c.kt() / ((c.ms() + c.mu()) * 9.81);
                for (o, want) in [
                    (&ACC_RMS, acc),
                    (&ACC_W_RMS, aw),
                    (&TRAVEL_RMS, travel),
                    (&crate::objectives::TYRE_LOAD_RMS, tyre * scale * scale),
                ] {
                    let got = sol.value(o).unwrap().powi(2);
                    assert!(
                        (got / want - 1.0).abs() < 1e-6,
                        "w {w}, {p:?} {}: {got} vs {want}",
                        o.name
                    );
                }
            }
        }
    }

    /// The LQR car: its gains minimise its cost among linear state feedbacks (every gain
    /// perturbed by ±1 % of the largest, one at a time and all together at random, raises
    /// `J`), it beats the passive car at every damping on a grid (the passive damper is one
    /// such feedback), its reported values are those of its closed loop, and it needs a
    /// physical road.
    #[test]
    fn active_lqr_is_optimal_among_feedbacks() {
        let search = PeakSearch::default();
        for nc in [0.011, 0.0] {
            let road = Iso8608Road::class('C', 80.0 / 3.6, nc).unwrap();
            for p in CARS {
                let c = car(p);
                let lqr = active_lqr(&c, &road).unwrap();
                assert!(lqr.iterations < 30, "{}", lqr.iterations);
                let again = active_with(&c, &road, Some(lqr.gains.clone())).unwrap();
                assert!((again.cost / lqr.cost - 1.0).abs() < 1e-12);
                let big = lqr.gains.iter().map(|v| v.abs()).fold(0.0, f64::max);
                // A fixed-seed LCG (Knuth's MMIX constants) for the random directions.
                let mut state: u64 = 7;
                let mut next = || {
                    state =
                        state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (state >> 11) as f64 / (1u64 << 53) as f64
                };
                for trial in 0..(2 * lqr.gains.len() + 10) {
                    let mut g = lqr.gains.clone();
                    if trial < 2 * g.len() {
                        g[trial / 2] += if trial % 2 == 0 { 0.01 } else { -0.01 } * big;
                    } else {
                        for v in &mut g {
                            *v += 0.01 * big * (next() - 0.5);
                        }
                    }
                    if let Ok(other) = active_with(&c, &road, Some(g)) {
                        assert!(
                            other.cost > lqr.cost,
                            "{p:?}, trial {trial}: {} ≤ {}",
                            other.cost,
                            lqr.cost
                        );
                    }
                }
                for cs in [100.0, 300.0, 1000.0, 3000.0, 1e4] {
                    let v = passive(
                        QuarterCarParams { cs, ..params(p) }.build().unwrap(),
                        &road,
                        &search,
                    )
                    .values()
                    .unwrap();
                    let scale = c.kt() / ((c.ms() + c.mu()) * 9.81);
                    let j = active_cost(
                        &c,
                        v[&ACC_RMS].powi(2),
                        (v[&crate::objectives::TYRE_LOAD_RMS] / scale).powi(2),
                        v[&TRAVEL_RMS].powi(2),
                    );
                    assert!(lqr.cost < j, "{p:?} at c_s {cs}: {} ≥ {j}", lqr.cost);
                }
                // The passive damper as a feedback reproduces the passive car's values.
                let mut g = vec![0.0; lqr.gains.len()];
                (g[2], g[3]) = (-c.cs(), c.cs());
                let as_feedback = active_with(&c, &road, Some(g)).unwrap();
                let v = passive(c, &road, &search).values().unwrap();
                assert!((as_feedback.acc_rms / v[&ACC_RMS] - 1.0).abs() < 1e-9);
                assert!((as_feedback.acc_w_rms / v[&ACC_W_RMS] - 1.0).abs() < 1e-9);
                assert!((as_feedback.travel_rms / v[&TRAVEL_RMS] - 1.0).abs() < 1e-9);
                assert!(
                    (as_feedback.tyre_load_rms / v[&crate::objectives::TYRE_LOAD_RMS] - 1.0).abs()
                        < 1e-9
                );
            }
        }
        assert!(active_lqr(&car(CARS[0]), &WhiteRoad::new(0.01).unwrap()).is_err());
    }

    /// The `clipped-lqr` gains. The LQR gain does not depend on the disturbance, and the
    /// white displacement road's absolute design and the velocity-white road's relative one
    /// have the same `A`, input and cost (the tyre's `E[z²]` aside): so their gains agree,
    /// written over the kernel's `d, t, v_s, v_u`, while only the white road's reads `z`
    /// (`g₄ = g₁`: the force reads `x_u`). With a cut-off, the gains tend to the
    /// velocity-white road's as it goes to 0. A bank road falls back to the velocity-white
    /// design. And the feedback matrix of the velocity-white gains is the LQR's closed loop:
    /// its eigenvalues are those of the composite's `A − B_u K`.
    #[test]
    fn clipped_lqr_gains_across_roads() {
        for p in CARS {
            let c = car(p);
            let white = lqr_feedback(&c, &WhiteRoad::new(0.01).unwrap()).unwrap();
            let vw = Iso8608Road::class('C', 80.0 / 3.6, 0.0).unwrap();
            let vel = lqr_feedback(&c, &vw).unwrap();
            let scale = vel.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for k in 0..4 {
                assert!((white[k] - vel[k]).abs() < 1e-9 * scale, "{p:?} gain {k}");
            }
            assert_eq!((white[4], vel[4]), (white[1], 0.0));
            let near =
                lqr_feedback(&c, &Iso8608Road::class('C', 80.0 / 3.6, 1e-7).unwrap()).unwrap();
            for k in 0..5 {
                assert!(
                    (near[k] - vel[k]).abs() < 1e-4 * scale,
                    "{p:?} gain {k}: {near:?} vs {vel:?}"
                );
            }
            let bank = Iso8608Road::custom(256e-6, 2.5, 80.0 / 3.6, 0.0).unwrap();
            assert_eq!(lqr_feedback(&c, &bank).unwrap(), vel);
            let lqr = active_lqr(&c, &vw).unwrap();
            let mut want: Vec<f64> = eigen_moduli(&feedback_matrix(&c, &vel));
            let d = design(&c, &vw.continuous(), Some(lqr.gains.clone())).unwrap();
            let n = d.sys.states();
            let acl = Mat::from_fn(n, n, |i, j| d.sys.a[(i, j)] - d.bu[i] * d.k[j]);
            let mut got = eigen_moduli(&acl);
            want.sort_by(f64::total_cmp);
            got.sort_by(f64::total_cmp);
            for (a, b) in got.iter().zip(&want) {
                assert!((a / b - 1.0).abs() < 1e-9, "{p:?}: {got:?} vs {want:?}");
            }
        }
    }

    /// The white road's values of a feedback: with the passive damper's gains they are the
    /// passive car's exact values (Lyapunov and the closed-form peak search), to 1e-9.
    #[test]
    fn white_road_values_of_a_feedback() {
        let search = PeakSearch::default();
        for p in CARS {
            let c = car(p);
            let w = white_values(&c, &[0.0, 0.0, -c.cs(), c.cs(), 0.0], &search).unwrap();
            let v = passive(c, &WhiteRoad::new(0.01).unwrap(), &search).values().unwrap();
            for (got, want) in
                [(w.rms_h1, v[&RMS_H1]), (w.ms_acc, v[&MS_ACC]), (w.roadhold, v[&ROADHOLD])]
            {
                assert!((got / want - 1.0).abs() < 1e-9, "{p:?}: {got} vs {want}");
            }
            let lqr = active_white(&c, &search).unwrap();
            assert!(lqr.rms_h1 > 0.0 && lqr.roadhold_hz > 0.0);
        }
    }

    fn eigen_moduli(a: &Mat<f64>) -> Vec<f64> {
        a.eigenvalues().unwrap().iter().map(|l| l.norm()).collect()
    }

    fn params((ks, cs, ms, mu, kt): (f64, f64, f64, f64, f64)) -> QuarterCarParams {
        QuarterCarParams { ms, mu, kt, ks, cs }
    }

    /// On the white road every exact value is the model's own, bit for bit: the road's
    /// filter adds no state and scales by one.
    #[test]
    fn white_road_values_are_the_models() {
        let road = WhiteRoad::new(0.01).unwrap();
        let search = PeakSearch::default();
        for (ks, cs) in [(1e3, 1e3), (1e5, 1e2), (2e2, 3e4)] {
            let car = QuarterCar::new(ks, cs).unwrap();
            let sol = passive(car, &road, &search);
            let (rms, acc) = car.mean_squares().unwrap();
            let v = sol.values().unwrap();
            assert_eq!(v[&RMS_H1], rms);
            assert_eq!(v[&MS_DISP], rms);
            assert_eq!(v[&MS_ACC], acc);
            assert_eq!(v[&ROADHOLD], car.roadhold(&search).value);
            assert_eq!(v[&PEAK_HZ], car.peak_h1(&search).hz);
            assert_eq!(v.iter().count(), STUDY.len());
        }
        assert!(
            (passive(QuarterCar::new(1e3, 1e3).unwrap(), &road, &search).value(&RMS_H1).unwrap()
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
                    d: vec![0.0],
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
        let got =
            passive(car, &road, &search).mean_square(&BODY_DISPLACEMENT_OUT).unwrap().unwrap();
        let f = |w: f64| car.h1(w).norm_sqr() * road.one_sided_psd(w, 0.0);
        // Below 1e-5 rad/s |H1| = 1 and S_z = 1/a²: the tail is 1e-5 / a².
        let want = simpson_ln(&f, 1e-5, 1e5, 200_000) + 1e-5 / 9.0;
        assert!((got / want - 1.0).abs() < 1e-7, "{got} vs {want}");
    }

    const BODY_DISPLACEMENT_OUT: QuadraticOutput = ridemap_integrators::outputs::BODY_DISPLACEMENT;

    /// Tyre deflection `x_u − z` on the white road has infinite variance (|H2 − 1| → 1 as
    /// w → ∞): no finite exact value, never a number.
    #[test]
    fn a_road_fed_output_has_no_finite_value_on_a_white_road() {
        let (road, search) = (WhiteRoad::new(0.01).unwrap(), PeakSearch::default());
        let tyre = QuadraticOutput::new("x_u - z", [0.0, 1.0, 0.0, 0.0, 0.0, -1.0]);
        let sol = passive(QuarterCar::new(1e4, 1e3).unwrap(), &road, &search);
        assert_eq!(sol.mean_square(&tyre).unwrap(), None);
        assert_eq!(sol.band_integral_sq(Response::H2MinusOne).unwrap(), None);
    }

    /// `simulate`'s exact values: every objective of the passive car, the LQR car's where
    /// its cost is finite (a physical road, not the white one), no other law's.
    #[test]
    fn exact_values_of_each_law() {
        let search = PeakSearch::default();
        let c = QuarterCar::new(2e4, 1500.0).unwrap();
        let iso = Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap();
        let white = WhiteRoad::new(0.01).unwrap();
        let lqr = active_lqr(&c, &iso).unwrap();
        // The families as the planner picks them.
        let family = |road: &dyn RoadModel| crate::plan::Planner::new(road).estimator().family();
        let (physical, study) = (family(&iso), family(&white));
        let on = Exact::new(Control::ActiveLqr, c, &iso, physical, &search).unwrap();
        assert!(on.covers(&ACC_RMS));
        assert_eq!(on.value(&ACC_RMS), Some(lqr.acc_rms));
        assert_eq!(on.value(&ACC_W_RMS), lqr.value(&ACC_W_RMS));
        let off = Exact::new(Control::ActiveLqr, c, &white, study, &search).unwrap();
        assert!(!off.covers(&MS_ACC) && off.value(&MS_ACC).is_none());
        let passive = Exact::new(Control::Passive, c, &white, study, &search).unwrap();
        let sol = PassiveSolution::new(c, &white, study, &search);
        for o in STUDY {
            assert!(passive.covers(o));
            assert_eq!(passive.value(o), sol.value(o).ok(), "{}", o.name);
        }
        let sky = Exact::new(Control::Skyhook, c, &iso, physical, &search).unwrap();
        assert!(PHYSICAL.iter().all(|o| !sky.covers(o) && sky.value(o).is_none()));
    }

    /// The scheme's expectation through the white road's discrete filter equals the
    /// direct window mean of the scheme's own recursion.
    #[test]
    fn scheme_expectation_is_the_window_mean() {
        let car = QuarterCar::new(1e5, 100.0).unwrap();
        let (dt, n0, n) = (1e-3, 300u64, 2000u64);
        let road = WhiteRoad::new(0.01).unwrap();
        let got =
            scheme_expectation(&car, Scheme::Rk4, dt, &road, OutputSet::Study, n0, n).unwrap();
        let (phi, gamma) = Scheme::Rk4.step_matrices(&car, dt);
        let q = Mat::from_fn(4, 4, |i, j| gamma[i] * gamma[j]);
        let m = stationary::window_mean_covariance(&phi, &q, n0, n).unwrap();
        let ss = car.state_space();
        let norm = std::f64::consts::PI / dt;
        assert_eq!(got[0], Some(norm * linalg::quadratic_form(&ss.c_disp, &m)));
        assert_eq!(got[1], Some(norm * linalg::quadratic_form(&ss.c_acc, &m)));
        assert_eq!(got[2..], [None, None], "outputs the study's set leaves out");
    }
}

/// The ideal active suspension (`active-lqr`, MISSION §11): the damper replaced by a force
/// `u` between body and wheel (on the wheel, positive up; the spring stays), chosen by
/// full-state feedback `u = −K ξ` over the car and the road filter's states (relative
/// coordinates, as [`PassiveSolution`]) to minimise the quadratic cost
/// `J = E[a_s²] + E[(k_t (x_u − z) / M_s)²] + E[(k_s (x_s − x_u) / M_s)²]`: body
/// acceleration, and the tyre and spring forces per unit body mass, all in (m/s²)². The
/// cost is finite on a physical road (the road velocity white or coloured); `u` enters
/// `a_s` directly, so the weight on `u²` is `1/M_s²` and the problem is regular. `K` by
/// Kleinman's iteration (Lyapunov solves, from the passive damper at `c_s`), to 1e-12.
/// Being linear, the closed loop's objectives are exact (Lyapunov); no causal law that
/// sees the same state, linear or not, has a smaller `J` (LQG with full state).
#[derive(Debug, Clone, PartialEq)]
pub struct ActiveSolution {
    /// The gains over the composite state (the car's four, then the kept road states).
    pub gains: Vec<f64>,
    /// `J`, (m/s²)².
    pub cost: f64,
    /// `acc_rms`, `travel_rms`, `tyre_load_rms` and `acc_w_rms` of the closed loop.
    pub acc_rms: f64,
    /// RMS travel, m.
    pub travel_rms: f64,
    /// RMS dynamic tyre load over the static load.
    pub tyre_load_rms: f64,
    /// RMS Wk-weighted body acceleration, m/s².
    pub acc_w_rms: f64,
    /// RMS active force, N.
    pub force_rms: f64,
    /// Kleinman iterations.
    pub iterations: usize,
}

impl ActiveSolution {
    /// The closed loop's exact value of `o`: one of its time-domain objectives
    /// (`acc_rms`, `acc_w_rms`, `travel_rms`, `tyre_load_rms`), none for the others.
    pub fn value(&self, o: &Objective) -> Option<f64> {
        [
            (&ACC_RMS, self.acc_rms),
            (&ACC_W_RMS, self.acc_w_rms),
            (&TRAVEL_RMS, self.travel_rms),
            (&TYRE_LOAD_RMS, self.tyre_load_rms),
        ]
        .into_iter()
        .find(|(x, _)| x.name == o.name)
        .map(|(_, v)| v)
    }
}

/// The cost `J` of [`ActiveSolution`] for values of `E[a_s²]`, `E[(x_u − z)²]`,
/// `E[(x_s − x_u)²]`.
pub fn active_cost(car: &QuarterCar, acc_ms: f64, tyre_ms: f64, travel_ms: f64) -> f64 {
    let m = car.ms();
    acc_ms + (car.kt() / m).powi(2) * tyre_ms + (car.ks() / m).powi(2) * travel_ms
}

/// The LQR car at `car`'s `(k_s, M_s, M_u, k_t)` on `road` (its `c_s` only starts the
/// iteration).
///
/// # Errors
/// A road whose objectives are not physical, or a Lyapunov solve that fails.
pub fn active_lqr(car: &QuarterCar, road: &dyn RoadModel) -> Result<ActiveSolution, SimError> {
    active_with(car, road, None)
}

/// The LQR car's design: the composite of the undamped car and the road filter, the force's
/// input column, the gains, and the rows of the cost's outputs.
struct Design {
    sys: Composite,
    bu: Vec<f64>,
    k: Vec<f64>,
    iterations: usize,
    acc: Vec<f64>,
    tyre: Vec<f64>,
    travel: Vec<f64>,
}

/// The gains of the LQR car on the road `f` (its `C_r` and `A_r`; the noise does not
/// change them), or `gains` given (the same composite state). On a road with feed-through
/// (the white displacement road) the composite is absolute and the tyre deflection's
/// `E[z²]`, which no feedback changes, drops out of the cost: the gains stay finite.
fn design(
    car: &QuarterCar,
    f: &ShapingFilter,
    gains: Option<Vec<f64>>,
) -> Result<Design, SimError> {
    let (ms, mu, kt, ks) = (car.ms(), car.mu(), car.kt(), car.ks());
    // The open-loop car without damper.
    let rows: [[f64; 4]; 4] = [
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [-ks / ms, ks / ms, 0.0, 0.0],
        [ks / mu, -(ks + kt) / mu, 0.0, 0.0],
    ];
    let a0 = Mat::from_fn(4, 4, |i, j| rows[i][j]);
    let b0 = [0.0, 0.0, 0.0, kt / mu];
    let sys = Composite::new(&a0, &b0, f, false);
    let n = sys.states();
    let bu: Vec<f64> =
        (0..n).map(|i| [0.0, 0.0, -1.0 / ms, 1.0 / mu].get(i).copied().unwrap_or(0.0)).collect();
    // Outputs y = C ξ + D u, weighted: a_s (D = −1/M_s), tyre and spring forces per M_s.
    let ss = StateSpace { a: a0.clone(), b: b0, c_disp: [1.0, 0.0, 0.0, 0.0], c_acc: rows[2] };
    let row = |out: &QuadraticOutput| {
        let (c, d) = out.physical(&ss);
        sys.row(c, d).map(|(r, _)| r).expect("a relative output")
    };
    use ridemap_integrators::outputs::{BODY_ACCELERATION, TRAVEL, TYRE_DEFLECTION};
    let acc = row(&BODY_ACCELERATION);
    let tyre = row(&TYRE_DEFLECTION);
    let travel = row(&TRAVEL);
    let outputs: [(Vec<f64>, f64, f64); 3] = [
        (acc.clone(), -1.0 / ms, 1.0),
        (tyre.clone(), 0.0, (kt / ms).powi(2)),
        (travel.clone(), 0.0, (ks / ms).powi(2)),
    ];
    let q: Mat<f64> =
        Mat::from_fn(n, n, |i, j| outputs.iter().map(|(c, _, w)| w * c[i] * c[j]).sum::<f64>());
    let nn: Vec<f64> = (0..n).map(|i| outputs.iter().map(|(c, d, w)| w * c[i] * d).sum()).collect();
    let r: f64 = outputs.iter().map(|(_, d, w)| w * d * d).sum();
    // K₀: the passive damper at c_s, u = c_s (v_s − v_u).
    let mut k: Vec<f64> = (0..n)
        .map(|i| match i {
            2 => -car.cs(),
            3 => car.cs(),
            _ => 0.0,
        })
        .collect();
    let closed = |k: &[f64]| Mat::from_fn(n, n, |i, j| sys.a[(i, j)] - bu[i] * k[j]);
    let mut iterations = 0;
    if let Some(g) = gains {
        assert_eq!(g.len(), n, "one gain per composite state");
        k = g;
    } else {
        loop {
            iterations += 1;
            let acl = closed(&k);
            let qk = Mat::from_fn(n, n, |i, j| {
                q[(i, j)] - nn[i] * k[j] - k[i] * nn[j] + r * k[i] * k[j]
            });
            // A_kᵀ P + P A_k + Q_k = 0.
            let p = linalg::continuous(&acl.transpose().to_owned(), &qk)?;
            let next: Vec<f64> = (0..n)
                .map(|j| ((0..n).map(|i| bu[i] * p[(i, j)]).sum::<f64>() + nn[j]) / r)
                .collect();
            let change = next.iter().zip(&k).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let scale = next.iter().map(|v| v.abs()).fold(0.0, f64::max);
            k = next;
            if change <= 1e-12 * scale || iterations == 100 {
                break;
            }
        }
    }
    Ok(Design { sys, bu, k, iterations, acc, tyre, travel })
}

/// The `clipped-lqr` law's gains at `car`'s spring on `road`: the LQR car's gains (those of
/// [`active_lqr`]) written over what the kernel's law reads, `u = −(g₀ d + g₁ t + g₂ v_s +
/// g₃ v_u + g₄ z)` with travel `d = x_s − x_u`, tyre deflection `t = x_u − z` and road
/// height `z` (see `ridemap_control::Coefficients::gains`).
///
/// - On the white displacement road the design is in absolute coordinates, `u = −K x`,
///   the tyre deflection's `E[z²]` dropped from the cost (no feedback changes it): `g₄ =
///   g₁`, so the force reads `x_u` and not the white sample.
/// - On the velocity-white ISO 8608 road (cut-off 0) the road has no state the cost reads:
///   `g₄ = 0`; with a cut-off the road's one state is `z`, read directly.
/// - A road of another waviness is a bank of states the law cannot see: there the gains are
///   the velocity-white road's, the textbook design model (which needs no road state).
///
/// # Errors
/// A Lyapunov solve that fails.
pub fn lqr_feedback(car: &QuarterCar, road: &dyn RoadModel) -> Result<[f64; 5], SimError> {
    let d = design(car, &road.continuous(), None)?;
    let k = &d.k;
    let base = [k[0], k[0] + k[1], k[2], k[3]];
    match (d.sys.relative, &d.sys.c_road[..]) {
        // u = −(K₀ x_s + K₁ x_u + …), x_s = d + t + z, x_u = t + z.
        (false, []) => Ok([base[0], base[1], base[2], base[3], base[1]]),
        // u = −(K₀ (x_s − z) + K₁ (x_u − z) + … + K₄ ξ), z = c ξ.
        (true, []) => Ok([base[0], base[1], base[2], base[3], 0.0]),
        (true, &[c]) if c != 0.0 => Ok([base[0], base[1], base[2], base[3], k[4] / c]),
        _ => {
            let velocity_white =
                ridemap_roads::Iso8608Road::class('C', 20.0, 0.0).expect("a valid road");
            lqr_feedback(car, &velocity_white)
        }
    }
}

/// The state matrix of `car` (its spring, masses and tyre; not its damper) with the active
/// force `u = −(g₀ d + g₁ t + g₂ v_s + g₃ v_u + g₄ z)` in absolute coordinates `[x_s, x_u,
/// v_s, v_u]`, the road an input: `M_s a_s = −k_s d − u`, `M_u a_u = k_s d + u − k_t x_u`
/// (+ `k_t z`).
pub fn feedback_matrix(car: &QuarterCar, g: &[f64; 5]) -> Mat<f64> {
    let (ms, mu, kt, ks) = (car.ms(), car.mu(), car.kt(), car.ks());
    // −u over [x_s, x_u, v_s, v_u]: d = x_s − x_u, t = x_u − z.
    let minus_u = [g[0], g[1] - g[0], g[2], g[3]];
    let rows: [[f64; 4]; 4] = [
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        std::array::from_fn(|j| ([-ks, ks, 0.0, 0.0][j] + minus_u[j]) / ms),
        std::array::from_fn(|j| ([ks, -ks - kt, 0.0, 0.0][j] - minus_u[j]) / mu),
    ];
    Mat::from_fn(4, 4, |i, j| rows[i][j])
}

/// The LQR car's exact values on the study's white displacement road, per unit road PSD
/// (the study's objectives, MISSION §3): its gains from [`lqr_feedback`] on that road (the
/// cost `J` without the tyre's `E[z²]`), which reads no white sample, so the closed loop is
/// `x' = A_cl x + b z` with the passive car's `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WhiteActive {
    /// `rms_h1`: `∫₀^∞ |H1|² dw`, rad/s.
    pub rms_h1: f64,
    /// `ms_acc`: `∫₀^∞ |w² H1|² dw` (`E[a_s²] / S`), rad/s⁵.
    pub ms_acc: f64,
    /// `roadhold`: `max |H2 − 1|`.
    pub roadhold: f64,
    /// Where `|H2 − 1|` peaks, Hz.
    pub roadhold_hz: f64,
}

/// The LQR car at `car`'s spring on the white displacement road (see [`WhiteActive`]).
///
/// # Errors
/// A Lyapunov solve that fails.
pub fn active_white(car: &QuarterCar, search: &PeakSearch) -> Result<WhiteActive, SimError> {
    let road = ridemap_roads::WhiteRoad::new(0.01).expect("a valid road");
    let g = lqr_feedback(car, &road)?;
    white_values(car, &g, search)
}

/// [`WhiteActive`]'s values for the feedback `g` (which must read no white sample:
/// `g₁ = g₄`).
fn white_values(
    car: &QuarterCar,
    g: &[f64; 5],
    search: &PeakSearch,
) -> Result<WhiteActive, SimError> {
    assert_eq!(g[1], g[4], "the white road's force reads x_u, not the sample");
    let a = feedback_matrix(car, g);
    let b = [0.0, 0.0, 0.0, car.kt() / car.mu()];
    let q = Mat::from_fn(4, 4, |i, j| b[i] * b[j]);
    let p = linalg::continuous(&a, &q)?;
    let acc: Vec<f64> = (0..4).map(|j| a[(2, j)]).collect();
    let pi = std::f64::consts::PI;
    // H(jw) = (jw I − A)⁻¹ b by Gaussian elimination with partial pivoting.
    let response = |w: f64| -> [Complex64; 4] {
        let mut m: Vec<[Complex64; 5]> = (0..4)
            .map(|i| {
                std::array::from_fn(|j| match j {
                    4 => Complex64::new(b[i], 0.0),
                    _ => Complex64::new(-a[(i, j)], if i == j { w } else { 0.0 }),
                })
            })
            .collect();
        for k in 0..4 {
            let piv = (k..4).max_by(|&x, &y| m[x][k].norm().total_cmp(&m[y][k].norm())).unwrap();
            m.swap(k, piv);
            for i in k + 1..4 {
                let f = m[i][k] / m[k][k];
                for j in k..5 {
                    let v = m[k][j];
                    m[i][j] -= f * v;
                }
            }
        }
        let mut x = [Complex64::new(0.0, 0.0); 4];
        for i in (0..4).rev() {
            let sum: Complex64 = (i + 1..4).map(|j| m[i][j] * x[j]).sum();
            x[i] = (m[i][4] - sum) / m[i][i];
        }
        x
    };
    let peak = search.run(|w| (response(w)[1] - 1.0).norm());
    Ok(WhiteActive {
        rms_h1: pi * p[(0, 0)],
        ms_acc: pi * linalg::quadratic_form(&acc, &p),
        roadhold: peak.value,
        roadhold_hz: peak.hz,
    })
}

/// The closed loop of `car` on `road` with the LQR gains, or with `gains` given (the same
/// composite state), and its objectives.
fn active_with(
    car: &QuarterCar,
    road: &dyn RoadModel,
    gains: Option<Vec<f64>>,
) -> Result<ActiveSolution, SimError> {
    if !lqr_cost_finite(road) {
        return Err(invalid(
            "road",
            road.name(),
            "must be a physical road for active-lqr (on the white displacement road its cost is infinite)",
        ));
    }
    let (ms, mu, kt) = (car.ms(), car.mu(), car.kt());
    let Design { sys, bu, k, iterations, acc, tyre, travel } =
        design(car, &road.continuous(), gains)?;
    let n = sys.states();
    let closed = |k: &[f64]| Mat::from_fn(n, n, |i, j| sys.a[(i, j)] - bu[i] * k[j]);
    let acl = closed(&k);
    let sigma = linalg::continuous(&acl, &sys.q())?;
    let ms_of = |c: &[f64]| sys.noise * linalg::quadratic_form(c, &sigma);
    let acc_cl: Vec<f64> = (0..n).map(|j| acc[j] + (1.0 / ms) * k[j]).collect();
    let (acc_ms, tyre_ms, travel_ms, force_ms) =
        (ms_of(&acc_cl), ms_of(&tyre), ms_of(&travel), ms_of(&k));
    // The weighted acceleration: the closed loop with the Wk filter on a_s appended.
    let closed_sys = Composite { a: acl, ..sys.clone() };
    let (big, wrow) = closed_sys.weighted(&acc_cl, &Weighting::wk());
    let sig_w = linalg::continuous(&big.a, &big.q())?;
    let aw_ms = sys.noise * linalg::quadratic_form(&wrow, &sig_w);
    let scale = kt / ((ms + mu) * 9.81);
    Ok(ActiveSolution {
        cost: active_cost(car, acc_ms, tyre_ms, travel_ms),
        acc_rms: acc_ms.sqrt(),
        travel_rms: travel_ms.sqrt(),
        tyre_load_rms: scale * tyre_ms.sqrt(),
        acc_w_rms: aw_ms.sqrt(),
        force_rms: force_ms.sqrt(),
        gains: k,
        iterations,
    })
}

/// Whether the LQR car's cost is finite on `road`: its height does not feed the road's
/// white noise straight through (`D = 0`; on the white displacement road the tyre
/// deflection's mean square is infinite).
fn lqr_cost_finite(road: &dyn RoadModel) -> bool {
    road.continuous().d.iter().all(|&d| d == 0.0)
}

/// What is known exactly at one point for one law: every passive objective (Lyapunov, on
/// any road), and where the LQR cost is finite (a physical road) the `active-lqr` car's
/// time-domain objectives (its closed loop is linear too). Other laws have none.
#[derive(Debug)]
pub struct Exact<'a> {
    passive: Option<PassiveSolution<'a>>,
    active: Option<ActiveSolution>,
}

impl<'a> Exact<'a> {
    /// `control`'s exact values for `car` on `road`, whose objectives are `family`'s (its
    /// cell estimator's), peaks found by `search`.
    ///
    /// # Errors
    /// The LQR design's Lyapunov solve failing.
    pub fn new(
        control: Control,
        car: QuarterCar,
        road: &'a dyn RoadModel,
        family: Family,
        search: &'a PeakSearch,
    ) -> Result<Self, SimError> {
        let passive =
            (control == Control::Passive).then(|| PassiveSolution::new(car, road, family, search));
        let active = (control == Control::ActiveLqr && lqr_cost_finite(road))
            .then(|| active_lqr(&car, road))
            .transpose()?;
        Ok(Self { passive, active })
    }

    /// Whether the law has an exact value of `o` here (the passive car has every
    /// objective's, though [`Self::value`] may still leave one out).
    pub fn covers(&self, o: &Objective) -> bool {
        self.passive.is_some() || self.active_value(o).is_some()
    }

    /// The exact value of `o`, if known. A passive value outside the range where it is
    /// accurate is left out, not fatal: the simulation does not depend on it.
    pub fn value(&self, o: &Objective) -> Option<f64> {
        match &self.passive {
            Some(s) => s.value(o).ok(),
            None => self.active_value(o),
        }
    }

    fn active_value(&self, o: &Objective) -> Option<f64> {
        self.active.as_ref()?.value(o)
    }
}
