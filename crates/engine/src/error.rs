//! The engine's one error type.

use ridemap_control::ControlError;
use ridemap_integrators::IntegratorError;
use ridemap_model::ModelError;
use ridemap_roads::RoadError;
use ridemap_spectral::SpectralError;
use thiserror::Error;

/// Why a simulation or a map was refused or failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A setting is out of range.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    InvalidSetting {
        /// The setting's name: as the command line or the TOML file spells it, or a phrase
        /// naming it (`duration of groundhook`).
        field: String,
        /// The rejected value, as given.
        value: String,
        /// The allowed range.
        allowed: String,
    },
    /// A path or resource given cannot be used (it exists as the wrong kind, is busy, or
    /// cannot be made).
    #[error("`{field}` = {value} cannot be used: {reason}")]
    Unusable {
        /// The setting's name.
        field: String,
        /// The value given.
        value: String,
        /// Why, and what would do.
        reason: String,
    },
    /// A model parameter is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A road parameter is invalid.
    #[error(transparent)]
    Road(#[from] RoadError),
    /// Damper bounds are invalid.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The scheme is unstable at a point, or a run blew up.
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    /// A spectral setting is invalid.
    #[error(transparent)]
    Spectral(#[from] SpectralError),
    /// The threads asked for could not be started (a failure of the system, not of the
    /// input).
    #[error("{0}")]
    Threads(String),
    /// Reading or writing a file failed after the input was accepted (a full disk, say).
    #[error("{0}")]
    Io(String),
}

impl SimError {
    /// Whether the error is the user's input (exit code 2) rather than a failure during
    /// the run.
    pub fn is_input_error(&self) -> bool {
        !matches!(
            self,
            SimError::Integrator(IntegratorError::BlowUp { .. })
                | SimError::Threads(_)
                | SimError::Io(_)
        )
    }
}

/// [`SimError::InvalidSetting`] from its three parts.
pub fn invalid(
    field: impl Into<String>,
    value: impl ToString,
    allowed: impl Into<String>,
) -> SimError {
    SimError::InvalidSetting {
        field: field.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}
