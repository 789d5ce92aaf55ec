//! What a cell estimator gives: every objective of a cell with its standard error, and
//! where the threads' time went.

use crate::objectives::{Objective, PerObjective};
use crate::stats::ObjectiveEstimate;

/// Every objective of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellEstimate {
    /// Suspension stiffness, N/m.
    pub ks: f64,
    /// Nominal damping, N·s/m.
    pub cs: f64,
    /// Every objective of the road's family.
    pub objectives: PerObjective<ObjectiveEstimate>,
    /// Mean coherence z → x_s over the band (1 for a linear system), where transfer
    /// functions were estimated (the study's objectives).
    pub coherence: Option<f64>,
}

impl CellEstimate {
    /// The estimate of `o`.
    pub fn get(&self, o: &Objective) -> &ObjectiveEstimate {
        &self.objectives[o]
    }
}

/// Thread-seconds (summed over worker threads) of the parts of a cell estimator's work.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// The kernel, with the road samples it is fed, s.
    pub simulate_s: f64,
    /// Each run's road through the anti-alias decimator (with its own road draw), s.
    pub decimate_s: f64,
    /// Records taken, Welch spectra, transfer estimates and objectives, s.
    pub spectral_s: f64,
}

impl Timing {
    /// Spectral estimation and decimation as a fraction of all three.
    pub fn spectral_fraction(&self) -> f64 {
        (self.decimate_s + self.spectral_s) / (self.simulate_s + self.decimate_s + self.spectral_s)
    }
}
