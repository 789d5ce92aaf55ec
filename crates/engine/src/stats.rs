//! The statistics every estimate is made of: a value with its standard error over
//! independent runs, and each run's own values. The lowest module of the engine: it
//! imports nothing of the crate.

/// A value and its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub se: f64,
}

/// An estimate with its standard error over runs, and the runs' own values.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectiveEstimate {
    /// The value (from spectra pooled over all runs for spectral objectives; the mean
    /// over runs for mean squares).
    pub value: f64,
    /// Standard error: sd of the per-run values / √runs (after the control variate, that of
    /// the corrected values, for the degrees of freedom the fit leaves).
    pub se: f64,
    /// Each run's value, in run order: run `r` of every cell and law saw the same road,
    /// so ratios between them are paired comparisons.
    pub per_run: Vec<f64>,
}

impl ObjectiveEstimate {
    /// The value and its standard error.
    pub fn estimate(&self) -> Estimate {
        Estimate { value: self.value, se: self.se }
    }

    /// The mean of `per_run` with its standard error.
    pub fn mean_of(per_run: Vec<f64>) -> Self {
        let (value, se) = mean_se(per_run.iter().copied());
        Self { value, se, per_run }
    }
}

/// Mean and standard error of the mean (sample standard deviation / √n); NaN standard
/// error for fewer than two values.
pub fn mean_se(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}
