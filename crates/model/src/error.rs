use thiserror::Error;

/// Why a model could not be built or solved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A physical parameter is non-finite, zero or negative.
    #[error("`{field}` = {value} is out of range: it must be finite and > 0 ({unit})")]
    InvalidParameter {
        /// The parameter's name as the command line spells it (`ks`, `cs`, `ms`, `mu`, `kt`).
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Unit of the parameter, for the message.
        unit: &'static str,
    },
    /// The Lyapunov equation is singular: the system matrix is not stable.
    #[error("the Lyapunov equation is singular (the system is not asymptotically stable)")]
    SingularLyapunov,
    /// The eigenvalue solver did not converge.
    #[error("the eigenvalue solver did not converge")]
    Eigen,
}
