//! The control-variate option of the semi-active maps: each time-domain mean square of a
//! semi-active cell is corrected by the passive car on the same roads, whose exact answer
//! is known, `y = x − β (p − e)`, with `β = cov(x, p) / var(p)` fitted per cell and
//! objective over the cell's runs (the runs of both saw the same roads). The exact
//! passive answers `e` are the *scheme's* (what the passive estimates converge to, so `y`
//! stays unbiased for the semi-active car as simulated): the exact expectations of the
//! time-domain estimators, start-up included ([`crate::exact::scheme_expectation`]). An RMS
//! objective (the physical ride study's) is corrected on its squares, the mean squares
//! whose expectation is exact, and its lift-off probability follows the corrected tyre
//! load.
//!
//! The spectral objectives are left as estimated: the convergence study and a 9 × 9 map
//! measured no gain for them (median standard-error ratio 1.00–1.05 once the fitted β's
//! degree of freedom is paid for) — the passive Welch estimate has almost no error to
//! subtract, and the semi-active error is the response the road does not explain
//! linearly. For the mean squares the median ratio is 0.45–0.65.

use rayon::prelude::*;
use ridemap_integrators::Scheme;
use ridemap_roads::RoadModel;

use crate::cells::CellEstimate;
use crate::error::SimError;
use crate::estimator::CellEstimator;
use crate::exact::scheme_expectation;
use crate::objectives::{Estimand, LIFT_OFF, PerObjective, TYRE_LOAD_RMS, lift_off_estimate};
use crate::spec::Vehicle;
use crate::stats::mean_se;

/// The passive scheme's exact answers at one cell for the estimators of a map of one
/// duration, in the objectives' own units (an RMS objective's is the RMS of the exact
/// mean square): `Some` for every objective the control variate corrects.
#[derive(Debug, Clone, PartialEq)]
pub struct PassiveReference(pub PerObjective<Option<f64>>);

/// The references of every cell for `estimator`'s objectives: `burn_steps` and `steps` as
/// the map's estimators used them.
///
/// # Errors
/// When a scheme's Lyapunov equation cannot be solved.
pub fn passive_references(
    estimator: &dyn CellEstimator,
    vehicle: Vehicle,
    cells: &[(f64, f64)],
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
    burn_steps: u64,
    steps: u64,
) -> Result<Vec<PassiveReference>, SimError> {
    cells
        .par_iter()
        .map(|&(ks, cs)| {
            let c = vehicle.at(ks, cs).build()?;
            let outputs = estimator.outputs();
            let sums = scheme_expectation(&c, scheme, dt, road, outputs, burn_steps, steps)?;
            Ok(PassiveReference(PerObjective::from_fn(estimator.objectives(), |o| {
                let q = o.output().filter(|_| o.control_variate())?;
                let ms = sums[q.index().expect("accumulated")]?;
                match o.estimand {
                    Estimand::Rms { scale, .. } => Some(scale.factor(&c) * ms.sqrt()),
                    Estimand::MeanSquare(_) => Some(ms),
                    // Not kernel outputs: no control variate (filtered out above).
                    Estimand::BandIntegralSq { .. }
                    | Estimand::PeakValue { .. }
                    | Estimand::PeakHz { .. }
                    | Estimand::WeightedRms
                    | Estimand::LiftOff
                    | Estimand::Sag => None,
                }
            })))
        })
        .collect()
}

/// Corrects `semi` by `passive` (the same cell, the same roads) with the control variate
/// for every objective `reference` has a value for. Each per-run value is corrected too,
/// and the standard errors come from the corrected per-run spread. An RMS objective is
/// corrected on its squares and its standard error is the delta method's.
pub fn apply(semi: &mut CellEstimate, passive: &CellEstimate, reference: &PassiveReference) {
    for (o, e) in reference.0.iter() {
        let Some(e) = *e else { continue };
        let pc = passive.get(o);
        let est = semi.objectives.get_mut(o);
        let n = est.per_run.len().min(pc.per_run.len());
        // β was fitted on these runs: the residuals have n − 2 degrees of freedom.
        let dof = if n > 2 { ((n - 1) as f64 / (n - 2) as f64).sqrt() } else { 1.0 };
        if o.is_rms() {
            let sq = |v: &[f64]| -> Vec<f64> { v.iter().map(|r| r * r).collect() };
            let (x, p, e) = (sq(&est.per_run[..n]), sq(&pc.per_run[..n]), e * e);
            let beta = slope(&x, &p);
            let corrected: Vec<f64> = x.iter().zip(&p).map(|(a, b)| a - beta * (b - e)).collect();
            let (ms, se) = mean_se(corrected.iter().copied());
            let ms = ms.max(0.0);
            est.value = ms.sqrt();
            est.se = if ms > 0.0 { se * dof / (2.0 * ms.sqrt()) } else { 0.0 };
            est.per_run = corrected.iter().map(|v| v.max(0.0).sqrt()).collect();
            continue;
        }
        let (x, p) = (&est.per_run[..n], &pc.per_run[..n]);
        let beta = slope(x, p);
        let (_, se) = mean_se(x.iter().zip(p).map(|(a, b)| a - beta * b));
        est.value -= beta * (pc.value - e);
        est.se = se * dof;
        for (r, pv) in est.per_run[..n].iter_mut().zip(&pc.per_run[..n]) {
            *r -= beta * (pv - e);
        }
    }
    if semi.objectives.get(&LIFT_OFF).is_some() {
        let derived = lift_off_estimate(semi.get(&TYRE_LOAD_RMS));
        *semi.objectives.get_mut(&LIFT_OFF) = derived;
    }
}

/// Least-squares slope of `x` on `p` (0 when `p` does not vary).
fn slope(x: &[f64], p: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, mp) = (x.iter().sum::<f64>() / n, p.iter().sum::<f64>() / n);
    let cov: f64 = x.iter().zip(p).map(|(a, b)| (a - mx) * (b - mp)).sum();
    let var: f64 = p.iter().map(|b| (b - mp).powi(2)).sum();
    if var > 0.0 { cov / var } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objectives::{MS_ACC, MS_DISP, STUDY};
    use crate::stats::ObjectiveEstimate;

    fn cell(per_run: Vec<f64>) -> CellEstimate {
        CellEstimate {
            ks: 1e4,
            cs: 1e3,
            objectives: PerObjective::from_fn(&STUDY, |_| {
                ObjectiveEstimate::mean_of(per_run.clone())
            }),
            coherence: Some(1.0),
        }
    }

    /// Hand-worked: semi = 2 + 0.5 (p − 1) + noise, with noise of zero mean and
    /// orthogonal to the passive's deviations, so the fitted β is exactly 0.5; the passive
    /// mean is 1.0 against an exact 0.9, so the corrected value is 2 − 0.5 · 0.1 = 1.95 and
    /// its standard error is the noise's alone, sd(noise) / √5 with the residuals' 3
    /// degrees of freedom (sd over n − 1 = 4, times √(4/3)).
    #[test]
    fn removes_the_part_explained_by_the_passive_error() {
        let p = [0.8, 0.9, 1.0, 1.1, 1.2];
        let noise = [0.01, -0.02, 0.02, -0.02, 0.01];
        let x: Vec<f64> = p.iter().zip(&noise).map(|(&p, &n)| 2.0 + 0.5 * (p - 1.0) + n).collect();
        let semi = cell(x.clone());
        let passive = cell(p.to_vec());
        let reference =
            PassiveReference(PerObjective::from_fn(&STUDY, |o| o.control_variate().then_some(0.9)));
        let mut corrected = semi.clone();
        apply(&mut corrected, &passive, &reference);
        assert!((slope(&x, &p) - 0.5).abs() < 1e-12);
        let sd_noise = (noise.iter().map(|v| v * v).sum::<f64>() / 4.0).sqrt();
        for o in [&MS_DISP, &MS_ACC] {
            let est = corrected.get(o);
            assert!((est.value - 1.95).abs() < 1e-12, "{est:?}");
            let se = sd_noise / 5f64.sqrt() * (4.0f64 / 3.0).sqrt();
            assert!((est.se - se).abs() < 1e-12, "{est:?}");
            assert!((est.per_run[0] - (x[0] - 0.5 * (0.8 - 0.9))).abs() < 1e-12);
        }
        // The spectral objectives untouched.
        for o in STUDY.iter().filter(|o| o.is_spectral()) {
            assert_eq!(corrected.get(o), semi.get(o), "{}", o.name);
        }
    }
}
