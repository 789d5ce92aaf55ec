//! The control-variate option of the semi-active maps: the time-domain mean squares
//! (`ms_disp`, `ms_acc`) of each semi-active cell are corrected by the passive car on the
//! same roads, whose exact answer is known,
//! `y = x − β (p − e)`, with `β = cov(x, p) / var(p)` fitted per cell and objective over
//! the cell's runs (the runs of both saw the same roads). The exact passive answers `e`
//! are the *scheme's* (what the passive estimates converge to, so `y` stays unbiased for
//! the semi-active car as simulated): the exact expectations of the time-domain
//! estimators, start-up included (two Stein equations per cell).

use rayon::prelude::*;
use ridemap_integrators::{Scheme, stationary};
use ridemap_model::QuarterCarParams;

use crate::cells::{CellEstimate, Estimate};
use crate::engine::{SimError, mean_se};

/// The passive scheme's exact answers at one cell, for the estimators of a map of one
/// duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveReference {
    /// Expected time-domain `ms_disp` estimate, rad/s.
    pub ms_disp: f64,
    /// Expected time-domain `ms_acc` estimate, rad/s⁵.
    pub ms_acc: f64,
}

impl PassiveReference {
    /// The reference for an objective's `per_run` index (ms_disp 4, ms_acc 5), `None` for
    /// the objectives the control variate leaves alone.
    pub fn by_index(&self, k: usize) -> Option<f64> {
        match k {
            4 => Some(self.ms_disp),
            5 => Some(self.ms_acc),
            _ => None,
        }
    }
}

/// The references of every cell: `burn_steps` and `steps` as the map's estimators used
/// them.
///
/// # Errors
/// When a scheme's Lyapunov equation cannot be solved.
pub fn passive_references(
    car: QuarterCarParams,
    cells: &[(f64, f64)],
    scheme: Scheme,
    dt: f64,
    burn_steps: u64,
    steps: u64,
) -> Result<Vec<PassiveReference>, SimError> {
    cells
        .par_iter()
        .map(|&(ks, cs)| {
            let c = QuarterCarParams { ks, cs, ..car }.build()?;
            let (ms_disp, ms_acc) =
                stationary::estimator_expectation(&c, scheme, dt, burn_steps, steps)?;
            Ok(PassiveReference { ms_disp, ms_acc })
        })
        .collect()
}

/// Corrects `semi` by `passive` (the same cell, the same roads) with the control variate
/// for `ms_disp` and `ms_acc`. Each per-run value is corrected too, and the standard errors
/// come from the corrected per-run spread.
///
/// The spectral objectives are left as estimated: the convergence study and a 9 × 9 map
/// measured no gain for them (median standard-error ratio 1.00–1.05 once the fitted β's
/// degree of freedom is paid for) — the passive Welch estimate has almost no error to
/// subtract, and the semi-active error is the response the road does not explain
/// linearly. For the mean squares the median ratio is 0.45–0.65.
pub fn apply(semi: &mut CellEstimate, passive: &CellEstimate, reference: &PassiveReference) {
    let n = semi.per_run.len().min(passive.per_run.len());
    for k in CORRECTED {
        let e = reference.by_index(k).expect("a corrected objective");
        let x: Vec<f64> = semi.per_run[..n].iter().map(|r| r[k]).collect();
        let p: Vec<f64> = passive.per_run[..n].iter().map(|r| r[k]).collect();
        let beta = slope(&x, &p);
        let (value, passive_value) = match k {
            4 => (&mut semi.ms_disp, passive.ms_disp.value),
            _ => (&mut semi.ms_acc, passive.ms_acc.value),
        };
        let (_, se) = mean_se(x.iter().zip(&p).map(|(a, b)| a - beta * b));
        // β was fitted on these runs: the residuals have n − 2 degrees of freedom.
        let dof = if n > 2 { ((n - 1) as f64 / (n - 2) as f64).sqrt() } else { 1.0 };
        *value = Estimate { value: value.value - beta * (passive_value - e), se: se * dof };
        for (r, pv) in semi.per_run[..n].iter_mut().zip(&p) {
            r[k] -= beta * (pv - e);
        }
    }
}

/// The `per_run` indices the control variate corrects: `ms_disp`, `ms_acc`.
pub const CORRECTED: [usize; 2] = [4, 5];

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

    fn cell(per_run: Vec<[f64; 6]>) -> CellEstimate {
        let est = |k: usize| {
            let (m, se) = mean_se(per_run.iter().map(|r| r[k]));
            Estimate { value: m, se }
        };
        CellEstimate {
            ks: 1e4,
            cs: 1e3,
            ms_disp: est(4),
            ms_acc: est(5),
            rms_h1: est(0),
            roadhold: est(1),
            roadhold_hz: est(2),
            peak_hz: est(3),
            coherence: 1.0,
            per_run,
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
        let semi =
            cell(p.iter().zip(&noise).map(|(&p, &n)| [2.0 + 0.5 * (p - 1.0) + n; 6]).collect());
        let passive = cell(p.iter().map(|&p| [p; 6]).collect());
        let reference = PassiveReference { ms_disp: 0.9, ms_acc: 0.9 };
        let mut corrected = semi.clone();
        apply(&mut corrected, &passive, &reference);
        let x: Vec<f64> = semi.per_run.iter().map(|r| r[0]).collect();
        assert!((slope(&x, &p) - 0.5).abs() < 1e-12);
        let sd_noise = (noise.iter().map(|v| v * v).sum::<f64>() / 4.0).sqrt();
        for est in [corrected.ms_disp, corrected.ms_acc] {
            assert!((est.value - 1.95).abs() < 1e-12, "{est:?}");
            let se = sd_noise / 5f64.sqrt() * (4.0f64 / 3.0).sqrt();
            assert!((est.se - se).abs() < 1e-12, "{est:?}");
        }
        assert!((corrected.per_run[0][4] - (x[0] - 0.5 * (0.8 - 0.9))).abs() < 1e-12);
        // The spectral objectives untouched.
        assert_eq!(corrected.rms_h1, semi.rms_h1);
        assert_eq!(corrected.roadhold, semi.roadhold);
        assert_eq!(corrected.peak_hz, semi.peak_hz);
        assert_eq!(corrected.roadhold_hz, semi.roadhold_hz);
        assert_eq!(corrected.per_run[0][0], semi.per_run[0][0]);
    }
}
