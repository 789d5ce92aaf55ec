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
    /// The Lyapunov equation is singular: the system matrix is not stable, or so close to
    /// it that the solve fails.
    #[error(
        "the Lyapunov equation is singular (the system is not asymptotically stable, or too \
         close to it to solve)"
    )]
    SingularLyapunov,
    /// The eigenvalue solver did not converge.
    #[error("the eigenvalue solver did not converge")]
    Eigen,
    /// An exact value would not be accurate: outside the range where the Lyapunov solve
    /// is trustworthy.
    #[error(
        "the exact `{output}` at k_s = {ks} N/m, c_s = {cs} N·s/m (M_s = {ms} kg, M_u = {mu} kg, \
         k_u = {kt} N/m) could be off by {bound:.1e} relative (the Lyapunov equation's condition \
         number is {kappa:.1e}): outside the range where the analytic solution is accurate to \
         1e-4; a passenger car's range (M_s 100–1000 kg, M_u 10–100 kg, k_u 5e4–5e5 N/m, \
         k_s and c_s 1e2–1e5) always is"
    )]
    Inaccurate {
        /// The output, `x_s` or `a_s`.
        output: &'static str,
        /// Suspension stiffness, N/m.
        ks: f64,
        /// Damping, N·s/m.
        cs: f64,
        /// Sprung mass, kg.
        ms: f64,
        /// Unsprung mass, kg.
        mu: f64,
        /// Tyre stiffness, N/m.
        kt: f64,
        /// The estimated relative error.
        bound: f64,
        /// The condition number.
        kappa: f64,
    },
    /// A peak would not be accurate: it lies on a resonance so sharp (damping ratio ζ)
    /// that double precision cannot place it finely enough (relative error about
    /// `(ε / ζ)²` with ε the resolution of ln w).
    #[error(
        "the exact `{output}` at k_s = {ks} N/m, c_s = {cs} N·s/m (M_s = {ms} kg, M_u = {mu} kg, \
         k_u = {kt} N/m) could be off by {bound:.1e} relative: it lies on a resonance of \
         damping ratio {damping_ratio:.1e}, too sharp to resolve in double precision to 1e-9 \
         (a damping ratio above about 2e-11 is)"
    )]
    InaccuratePeak {
        /// The peak, `roadhold` or `peak_h1`.
        output: &'static str,
        /// Suspension stiffness, N/m.
        ks: f64,
        /// Damping, N·s/m.
        cs: f64,
        /// Sprung mass, kg.
        ms: f64,
        /// Unsprung mass, kg.
        mu: f64,
        /// Tyre stiffness, N/m.
        kt: f64,
        /// The resonance's damping ratio.
        damping_ratio: f64,
        /// The estimated relative error.
        bound: f64,
    },
}
