//! Precision-targeted maps (MISSION §11, `map --precision`): the run length each cell needs
//! and the classes of run length a map's cells are grouped in.
//!
//! A cell's runs need three things of their length, all read from the passive car at the
//! cell's least damping (the nominal coefficient, or a semi-active law's floor), whose
//! slowest and narrowest mode dominates:
//! - **resolution**: Welch bins of at most `B / n_b`, `B = min 2|Re λ| / 2π` the narrowest
//!   mode's half-power bandwidth (Hz) and `n_b = max(4, 2 / √target)` bins per bandwidth (a
//!   window smooths a resonance by about `(bin / B)²`, so a finer target asks for finer
//!   bins); the record holds 3/2 of a segment of that length;
//! - **bias** (white road): the computed bias of the Welch estimates of the targeted
//!   spectral objectives, `|E[estimate] − exact| / exact` ([`ResolutionBias`], in closed form
//!   for the passive car: [`expected_transfers`]), below [`BIAS_SHARE`] of the target — the
//!   rule above is a rough guide to it only: a segment a little short of it (the segment
//!   is a power of two), the window's weighing of the records' 0.33 s offset (a few per
//!   cent of `rms_h1` on 5 s segments) and the band's top are not in it, and alone it let
//!   a 5 % map's intervals cover the exact values in 86 % of cells (issue 24);
//! - **settling**: a burn-in of the car's settling time from rest (its covariance within
//!   1e-3 of the stationary one), so that the start-up biases no estimate by more than
//!   about 1e-3.
//!
//! On a physical road, whose objectives are time-domain, only the settling counts (with the
//! road's and the Wk filter's start-up); a run is at least as long as its burn-in and
//! [`PHYSICAL_MIN_RUN`].
//!
//! The cell runs the shortest **class** — the law's duration halved `k` times, never below
//! a record of one minimal Welch segment (10 s on a physical road) — that holds the
//! record and meets the bias, at most the law's duration; every class has one burn-in, the
//! longest settling time of the map's cells in it. A cell's class reads the cell alone, so
//! its result is the same bits whatever its batch, the threads or the shards.
//!
//! The **reported half-width** of a passive cell ([`Plan::half_width`], map.csv's `_hw`) is
//! Stein's statistical one plus the computed bias at the cell's run length. The run length
//! alone cannot keep the intervals honest: where the runs agree closely (a well-damped car,
//! coherence ≈ 1) Stein's half-width is far below the target, 1e-4 of the value, while the
//! band's truncation at `band_hz` biases `rms_h1` by a few 1e-4 at every run length; and a
//! law's duration caps the run length where the bias would need more. The stopping rule
//! asks Stein's half-width for what the target leaves after the bias ([`room`]), so the
//! reported half-width meets the target (but where the bias takes more than half of it);
//! the run count still reads only `s₀` and fixed numbers, so Stein's coverage argument
//! stands.
//! Other laws' Welch estimates have no exact expectation, so their half-widths are
//! Stein's alone; their run lengths read the passive car at their least damping.

use std::f64::consts::PI;

use num_complex::Complex64;
use rayon::prelude::*;
use ridemap_control::Control;
use ridemap_model::{PeakSearch, QuarterCar};
use ridemap_spectral::Transfer;

use crate::error::SimError;
use crate::objectives::{Objective, PerObjective, Response, ResponseEstimate, STUDY};
use crate::plan::Planner;
use crate::spec::{LawRun, MapSpec, Precision};

pub use crate::cells::bins_per_bandwidth;
pub use crate::physical::PHYSICAL_MIN_RUN;

/// What a cell's runs need: `(record length, settling time)`, s, for `run` at `cell` to
/// `precision`.
///
/// # Errors
/// An invalid car, or a mode or Lyapunov computation that fails.
pub fn needs(
    spec: &MapSpec,
    run: LawRun,
    (ks, cs): (f64, f64),
    precision: &Precision,
) -> Result<(f64, f64), SimError> {
    let car = least_damped(spec, run, (ks, cs))?;
    let bandwidth = car
        .modes()?
        .iter()
        .map(|m| 2.0 * m.eigenvalue.re.abs() / (2.0 * std::f64::consts::PI))
        .fold(f64::INFINITY, f64::min);
    let settle = car.settling_time(1e-3, 0.5, run.duration)?;
    let estimator = Planner::new(&*spec.road).estimator();
    Ok(estimator.precision_needs(&*spec.road, settle, bandwidth, precision))
}

/// The classes of run length of `run`: its duration halved while a run still holds one
/// minimal Welch segment, longest first, s.
///
/// # Errors
/// The spectral plan's errors.
pub fn classes(spec: &MapSpec, run: LawRun) -> Result<Vec<f64>, SimError> {
    Planner::new(&*spec.road).estimator().classes(spec.dt, run.duration, &spec.spectral)
}

/// What a precision-targeted law runs over a map's cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The classes of run length, s ([`classes`]).
    pub lengths: Vec<f64>,
    /// Each cell's class (an index into `lengths`).
    pub class_of: Vec<usize>,
    /// Each class's burn-in, s: the longest settling time of its cells (`None` for a class
    /// no cell runs).
    pub burn_in: Vec<Option<f64>>,
    /// Each cell's computed bias of its estimates, `|E[estimate] − exact|` at its run
    /// length ([`ResolutionBias::biases`]): the passive law's spectral objectives on the
    /// white road, 0 elsewhere (no exact expectation of another law's Welch estimate).
    pub bias: Vec<PerObjective<f64>>,
}

impl Plan {
    /// The run length of cell `i`, s.
    pub fn duration(&self, i: usize) -> f64 {
        self.lengths[self.class_of[i]]
    }

    /// The burn-in of cell `i`'s class, s.
    pub fn burn_in_of(&self, i: usize) -> f64 {
        self.burn_in[self.class_of[i]].expect("a class its cells run")
    }

    /// The 95 % half-width a precision map reports for objective `o` of cell `i` from its
    /// runs' values `per_run`: Stein's ([`Precision::half_width_of`]) plus the cell's
    /// computed bias ([`Plan::bias`]).
    pub fn half_width(
        &self,
        precision: &Precision,
        i: usize,
        o: &Objective,
        per_run: &[f64],
    ) -> f64 {
        precision.half_width_of(per_run) + self.bias[i].get(o).copied().unwrap_or(0.0)
    }
}

/// The [`Plan`] of `run` over `cells` to `precision`.
///
/// # Errors
/// As [`needs`].
pub fn plan(
    spec: &MapSpec,
    run: LawRun,
    cells: &[(f64, f64)],
    precision: &Precision,
) -> Result<Plan, SimError> {
    let estimator = Planner::new(&*spec.road).estimator();
    let lengths = classes(spec, run)?;
    let set = estimator.objectives();
    // Each cell alone (its class, burn-in and bias read nothing else), in parallel: the
    // bias is a few milliseconds a cell.
    let per_cell = cells
        .par_iter()
        .map(|&cell| {
            let (record, settle) = needs(spec, run, cell, precision)?;
            let mut k = lengths.iter().rposition(|&d| d >= record).unwrap_or(0);
            let mut of_cell = PerObjective::from_fn(set, |_| 0.0);
            let passive = run.law == Control::Passive;
            if estimator.spectral() && (k > 0 || passive) {
                let resolution = ResolutionBias::new(spec, &least_damped(spec, run, cell)?)?;
                let mut biases = resolution.biases(lengths[k])?;
                while k > 0
                    && resolution.worst_of(&biases, precision) > BIAS_SHARE * precision.target
                {
                    k -= 1;
                    biases = resolution.biases(lengths[k])?;
                }
                if passive {
                    for (o, b) in biases {
                        *of_cell.get_mut(o) = b.abs();
                    }
                }
            }
            Ok((k, settle, of_cell))
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    let mut class_of = Vec::with_capacity(cells.len());
    let mut burn_in = vec![None::<f64>; lengths.len()];
    let mut bias = Vec::with_capacity(cells.len());
    for (k, settle, of_cell) in per_cell {
        burn_in[k] = Some(burn_in[k].unwrap_or(0.0).max(settle));
        class_of.push(k);
        bias.push(of_cell);
    }
    Ok(Plan { lengths, class_of, burn_in, bias })
}

pub use crate::sampling::room;

/// The share of the target that the Welch estimates' own (resolution) bias may take: a
/// fifth, so that at a half-width of the target (σ ≈ target / 1.96) the bias shifts an
/// interval by at most 0.39 σ (its coverage stays above 93 %).
pub const BIAS_SHARE: f64 = 0.2;

/// The passive car whose modes a cell's run length reads: damping `cs`, or a semi-active
/// law's floor.
///
/// # Errors
/// An invalid car.
pub fn least_damped(
    spec: &MapSpec,
    run: LawRun,
    (ks, cs): (f64, f64),
) -> Result<QuarterCar, SimError> {
    let c_min = if run.law.is_semi_active() { spec.bounds.floor() * cs } else { cs };
    let c_min = if run.law == Control::ActiveLqr { cs } else { c_min };
    Ok(spec.vehicle.at(ks, c_min).build()?)
}

/// `∫₀¹ (1 − u) e^{σu} du = (e^σ − 1 − σ) / σ²` and `∫₀¹ e^{σu} du = (e^σ − 1) / σ`, given
/// `e = e^σ` (by series near σ = 0, where the closed forms cancel).
fn ramp_and_flat(sigma: Complex64, e: Complex64) -> (Complex64, Complex64) {
    if sigma.norm() < 0.5 {
        // Σ σⁿ / (n + 2)! and Σ σⁿ / (n + 1)!: 18 terms leave < 1e-17 at |σ| < 0.5.
        let (mut ramp, mut flat) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
        let mut term = Complex64::new(1.0, 0.0);
        for n in 0..18 {
            term /= (n + 1) as f64;
            flat += term;
            ramp += term / (n + 2) as f64;
            term *= sigma;
        }
        return (ramp, flat);
    }
    let inv = sigma.inv();
    let flat = (e - 1.0) * inv;
    ((flat - 1.0) * inv, flat)
}

/// `∫₀¹ e^{σu} ρ(u) du`, `ρ(u) = ⅔ (1 − u)(1 + ½ cos 2πu) + sin(2πu) / 2π` the periodic
/// Hann window's normalised lag product at lag `uT` (`∫ w(t) w(t + uT) dt / ∫ w²`), given
/// `e = e^σ` (the same for `σ ± 2πj`).
fn lag_window_integral(sigma: Complex64, e: Complex64) -> Complex64 {
    let j2pi = Complex64::new(0.0, 2.0 * PI);
    let (r0, _) = ramp_and_flat(sigma, e);
    let (rp, fp) = ramp_and_flat(sigma + j2pi, e);
    let (rm, fm) = ramp_and_flat(sigma - j2pi, e);
    r0 * (2.0 / 3.0) + (rp + rm) / 6.0 + (fp - fm) * Complex64::new(0.0, -1.0 / (4.0 * PI))
}

/// The expectations of the Hann–Welch transfer estimates `Ĥ1 = G_zx_s / G_zz` and
/// `Ĥ2 = G_zx_u / G_zz` of the passive `car` on a white road, on segments of `t` s whose
/// road record lags the response records by `tau` s (`0 ≤ tau < t`; the map's
/// [`crate::cells::record_offset`], divided out afterwards as a phase), at the bins
/// `w_k = 2πk / t`, `k < bins`; `None` where the modal form below is ill-conditioned
/// (nearly coincident poles: it then misses the closed form by more than 1e-9).
///
/// The expectation of a Welch cross-spectrum of a linear system is its true one convolved
/// with the window's spectral kernel `|W|² / ∫|W|²`: in the time domain, the
/// cross-covariance times the window's lag product `ρ` ([`lag_window_integral`]). The
/// response at lag `s` from the road record is `h(s + τ)`, so after the phase correction,
/// over `G_zz`'s flat expectation, `E Ĥ(w) = ∫ h(s) ρ(|s − τ| / t) e^{−jws} ds` over
/// `0 ≤ s ≤ τ + t`: the window weighs the response's first instants by its lag product at
/// `τ`, not at 0 — at the decimator's 0.33 s delay and a 5 s segment, a 2.8 % loss. With
/// `h(s) = Σᵢ rᵢ e^{λᵢs}` over the car's four poles and `e^{−j w_k t} = 1` at the bins,
/// each term is closed. The ratio of the two expectations stands for the expectation of
/// the ratio: pooled over many segments, the difference is of the order of the estimate's
/// variance, not of its resolution. The records' own filters (the decimator, the
/// triangular average) spread them by a few hundredths of a second, neglected.
pub fn expected_transfers(
    car: &QuarterCar,
    t: f64,
    tau: f64,
    bins: usize,
) -> Option<[Vec<Complex64>; 2]> {
    let poles: Vec<Complex64> = car
        .modes()
        .ok()?
        .iter()
        .flat_map(|m| {
            let l = m.eigenvalue;
            if l.im > 0.0 { vec![l, l.conj()] } else { vec![l] }
        })
        .collect();
    if poles.len() != 4 {
        return None;
    }
    // H = N(s) / D(s) in s = jw, scaled by m_s: D = ξ Π (s − λᵢ), N1 = K_s K_u + K_u C s,
    // N2 = N1 + K_u s² (MISSION §2).
    let ms = car.ms();
    let (ks, ku, c, xi) = (car.ks() / ms, car.kt() / ms, car.cs() / ms, car.mu() / ms);
    let n1 = |s: Complex64| ks * ku + ku * c * s;
    let n2 = |s: Complex64| n1(s) + ku * s * s;
    let residues = |n: &dyn Fn(Complex64) -> Complex64| -> Vec<Complex64> {
        (0..4)
            .map(|i| {
                let d: Complex64 =
                    (0..4).filter(|&j| j != i).map(|j| poles[i] - poles[j]).product();
                n(poles[i]) / (xi * d)
            })
            .collect()
    };
    let (r1, r2) = (residues(&n1), residues(&n2));
    // The modal form must reproduce the closed form (it does not where poles nearly
    // coincide): checked at the slowest pole's frequency and the fastest's.
    let modal = |r: &[Complex64], w: f64| -> Complex64 {
        r.iter().zip(&poles).map(|(r, l)| r / (Complex64::new(0.0, w) - l)).sum()
    };
    for w in poles.iter().map(|l| l.norm()) {
        let (a, b) = (modal(&r1, w), car.h1(w));
        let (a2, b2) = (modal(&r2, w), car.h2(w));
        if (a - b).norm() > 1e-9 * b.norm().max(1.0) || (a2 - b2).norm() > 1e-9 * b2.norm().max(1.0)
        {
            return None;
        }
    }
    let j = Complex64::new(0.0, 1.0);
    let kappa = 2.0 * PI / t;
    let (rot, c0) = (Complex64::from_polar(1.0, kappa * tau), 1.0 - tau / t);
    // `∫₀^τ (c0 + s/t) e^{qs} ds` and `∫₀^τ e^{qs} ds`, given `e^{qτ}`.
    let head = |q: Complex64, e: Complex64| -> (Complex64, Complex64) {
        let (ramp, flat) = ramp_and_flat(q * tau, e);
        let m0 = flat * tau;
        let m1 = (flat - ramp) * tau * tau;
        (m0 * c0 + m1 / t, m0)
    };
    let e_t: Vec<Complex64> = poles.iter().map(|l| (l * t).exp()).collect();
    let e_tau: Vec<Complex64> = poles.iter().map(|l| (l * tau).exp()).collect();
    let mut h1 = Vec::with_capacity(bins);
    let mut h2 = Vec::with_capacity(bins);
    for k in 0..bins {
        let w = kappa * k as f64;
        let shift = Complex64::from_polar(1.0, -w * tau);
        let (mut a, mut b) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
        for i in 0..4 {
            let s = poles[i] - j * w;
            // s ≥ τ: ρ((s − τ)/t) over the segment's lags.
            let tail = lag_window_integral(s * t, e_t[i]) * (e_tau[i] * shift * t);
            // s < τ: ρ((τ − s)/t), its cosine and sine at 2π(τ − s)/t as e^{±jκ(τ − s)}.
            let e = e_tau[i] * shift;
            let (l0, _) = head(s, e);
            let (lm, fm) = head(s - j * kappa, e * rot.conj());
            let (lp, fp) = head(s + j * kappa, e * rot);
            let lead = l0 * (2.0 / 3.0)
                + (lm * rot + lp * rot.conj()) / 6.0
                + (fm * rot - fp * rot.conj()) * Complex64::new(0.0, -1.0 / (4.0 * PI));
            let p = tail + lead;
            a += r1[i] * p;
            b += r2[i] * p;
        }
        h1.push(a);
        h2.push(b);
    }
    Some([h1, h2])
}

/// Expected transfer estimates, read by the spectral objectives as the estimates are.
struct Expected([Transfer; 2]);

impl ResponseEstimate for Expected {
    fn band_integral_sq(&self, r: Response, w_max: f64, dc: Option<f64>) -> f64 {
        self.0[r.on_wheel() as usize].band_integral_of(w_max, dc, |h| r.map(h).norm_sqr())
    }

    fn peak(&self, r: Response, w_min: f64, w_max: f64) -> (f64, f64) {
        self.0[r.on_wheel() as usize].peak(w_min, w_max, |h| r.map(h).norm_sqr().sqrt())
    }

    fn dw(&self, r: Response) -> f64 {
        self.0[r.on_wheel() as usize].dw
    }
}

/// The bias of a white-road map's spectral estimates at one passive car: the exact values
/// of its minimised spectral objectives (`rms_h1`, `roadhold`), computed once, against the
/// expectation of their estimates at a run length.
#[derive(Debug)]
pub struct ResolutionBias<'s> {
    spec: &'s MapSpec,
    car: QuarterCar,
    /// The minimised spectral objectives with their exact values.
    exact: Vec<(&'static Objective, f64)>,
}

impl<'s> ResolutionBias<'s> {
    /// For `car` on `spec`'s white road.
    ///
    /// # Errors
    /// When an exact value cannot be computed.
    pub fn new(spec: &'s MapSpec, car: &QuarterCar) -> Result<Self, SimError> {
        let search = PeakSearch::default();
        let solution = Planner::new(&*spec.road).estimator().passive(*car, &*spec.road, &search);
        let exact = STUDY
            .iter()
            .copied()
            .filter(|o| o.is_spectral() && o.minimised)
            .map(|o| Ok((o, solution.value(o)?)))
            .collect::<Result<_, SimError>>()?;
        Ok(Self { spec, car: *car, exact })
    }

    /// `E[estimate] − exact` of each objective on runs of `duration` s: the Welch segment
    /// and band of the map's spectral plan, the estimates' own trapezoid and parabola over
    /// [`expected_transfers`] (so the band's truncation and the DC bin are in it too).
    /// Infinite where those cannot be computed.
    ///
    /// # Errors
    /// The spectral plan's errors (a run too short for a segment).
    pub fn biases(&self, duration: f64) -> Result<Vec<(&'static Objective, f64)>, SimError> {
        let plan = self.spec.spectral.plan(self.spec.dt)?;
        let (_, _, segment_len) = plan.records(duration, self.spec.dt, "duration")?;
        let t = segment_len as f64 * plan.dt_d;
        let dw = 2.0 * PI / t;
        let w_max = plan.w_max();
        let bins = ((w_max / dw).ceil() as usize + 2).min(segment_len / 2 + 1);
        let tau = crate::cells::record_offset(&plan.design, self.spec.dt);
        let Some([h1, h2]) = expected_transfers(&self.car, t, tau, bins) else {
            return Ok(self.exact.iter().map(|&(o, _)| (o, f64::INFINITY)).collect());
        };
        let transfer =
            |h: Vec<Complex64>| Transfer { dw, coherence: vec![1.0; h.len()], h, segments: 1 };
        let expected = Expected([transfer(h1), transfer(h2)]);
        Ok(self
            .exact
            .iter()
            .map(|&(o, exact)| {
                let v = o.spectral_value(&expected, w_max).expect("a spectral objective");
                (o, if v.is_finite() { v - exact } else { f64::INFINITY })
            })
            .collect())
    }

    /// The largest `|E[estimate] − exact| / |exact|` on runs of `duration` s of the
    /// objectives `precision` targets.
    ///
    /// # Errors
    /// As [`ResolutionBias::biases`].
    pub fn worst(&self, duration: f64, precision: &Precision) -> Result<f64, SimError> {
        Ok(self.worst_of(&self.biases(duration)?, precision))
    }

    /// The largest `|bias| / |exact|` among `biases` (from [`ResolutionBias::biases`]) of
    /// the objectives `precision` targets.
    pub fn worst_of(&self, biases: &[(&'static Objective, f64)], precision: &Precision) -> f64 {
        biases
            .iter()
            .zip(&self.exact)
            .filter(|((o, _), _)| precision.objectives.covers(o))
            .map(|((_, b), (_, exact))| (b / exact).abs())
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked: at (1e4, 1000) the body mode is near 1 Hz with damping ratio near 0.3,
    /// a bandwidth near 0.6 Hz: at a 20 % target, 4.5 bins (0.13 Hz) need a segment of
    /// 7.5 s and a record of 11 s, so the class is 600 s halved to 18.75 s; the softest
    /// corner needs the whole 600 s.
    #[test]
    fn classes_by_hand() {
        let spec = MapSpec::default();
        let run = spec.laws[0];
        let p = Precision::new(0.2);
        let classes = classes(&spec, run).unwrap();
        assert_eq!(classes, [600.0, 300.0, 150.0, 75.0, 37.5, 18.75, 9.375]);
        let (record, settle) = needs(&spec, run, (1e4, 1e3), &p).unwrap();
        assert!((10.0..13.0).contains(&record), "{record}");
        assert!(settle < record, "{settle}");
        let pl = plan(&spec, run, &[(1e4, 1e3), (1e2, 1e5)], &p).unwrap();
        assert_eq!(pl.class_of[0], 5);
        assert_eq!(bins_per_bandwidth(0.05), 2.0 / 0.05f64.sqrt());
        assert_eq!(bins_per_bandwidth(0.2), 4.47213595499958);
        assert!(needs(&spec, run, (1e2, 1e5), &p).unwrap().0 > 600.0);
        assert_eq!(pl.class_of[1], 0);
    }
}
