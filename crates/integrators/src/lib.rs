//! Time stepping of the quarter car: forward Euler (the study's) and classical RK4,
//! advancing a **batch of lanes** — many grid points at once, structure of arrays, one
//! road sample per step shared by all lanes (or one per lane column).
//!
//! # Conventions
//! - State order `[x_s, x_u, v_s, v_u]`, SI units; the car starts from rest.
//! - The road sample `z_n` is held constant over step `n` (zero-order hold), for both
//!   schemes: RK4 evaluates all four stages with the same `z_n`.
//! - The damper law is evaluated at every stage from that stage's velocities.
//! - The kernel accumulates the squares of the linear forms [`OUTPUTS`] (data, not code:
//!   `x_s`, the body acceleration `a_s`, travel and tyre deflection) of the step variables
//!   (state, force, road sample) at the *start* of each step, those of the batch's
//!   [`OutputSet`] only (the study's, or the physical ride study's).
//! - For the passive damper the scheme is the linear map `x_{n+1} = Φ x_n + Γ z_n`;
//!   [`Scheme::step_matrices`] returns it, [`stability`] checks its spectral radius and
//!   [`stationary`] gives the exact covariances *of the scheme* under a white input, which
//!   is how an integrator bias is predicted rather than guessed.
//!
//! # Layout
//! `batch` (the [`LaneBatch`] API), `kernel` (the loop over a block of steps), `euler` and
//! `rk4` (one lane's step each), `record` (the on-the-fly recorder), `outputs` (what is
//! accumulated), `isa` (run-time choice of AVX-512, AVX2 + FMA or the baseline).
//!
//! The crate knows nothing about roads' statistics or about grids.

mod batch;
mod euler;
mod isa;
mod kernel;
pub mod outputs;
mod record;
mod rk4;
mod scheme;
pub mod stability;
pub mod stationary;

#[cfg(test)]
mod tests;

pub use batch::{LANES, LaneBatch, Mode, Plant};
pub use isa::{Isa, detected as detected_isa};
pub use kernel::RoadRow;
pub use outputs::{N_OUTPUTS, OUTPUTS, OutputSet, QuadraticOutput};
pub use scheme::Scheme;
pub use stability::IntegratorError;
