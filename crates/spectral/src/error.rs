use thiserror::Error;

/// Why a spectrum, transfer estimate or decimator could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpectralError {
    /// The record is shorter than one segment.
    #[error("record of {len} samples is shorter than one segment of {segment_len}")]
    TooShort {
        /// Samples in the record.
        len: usize,
        /// Samples per segment.
        segment_len: usize,
    },
    /// A parameter is out of range.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    InvalidParameter {
        /// The parameter's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// Two records of different lengths were given for a cross-spectrum.
    #[error("records differ in length: {0} and {1}")]
    LengthMismatch(usize, usize),
    /// Spectra (or runs) to be combined were not taken on the same bins.
    #[error("`{field}` differs between the spectra combined: {left} and {right}")]
    Mismatch {
        /// What differs (`dw`, `bins`, `segments`, `dt`).
        field: &'static str,
        /// The value already held.
        left: f64,
        /// The value offered.
        right: f64,
    },
}

/// `dt` must be a positive finite time step.
pub(crate) fn check_dt(dt: f64) -> Result<(), SpectralError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(SpectralError::InvalidParameter {
            field: "dt",
            value: dt,
            allowed: "must be finite and > 0 (s)",
        })
    }
}

/// Bin spacings computed from the same `dt` and length agree to rounding; anything
/// further apart means the spectra were taken on different bins.
pub(crate) fn check_same_dw(left: f64, right: f64) -> Result<(), SpectralError> {
    if (left - right).abs() <= 1e-9 * left.abs().max(right.abs()) {
        Ok(())
    } else {
        Err(SpectralError::Mismatch { field: "dw", left, right })
    }
}
