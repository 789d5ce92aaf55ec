//! Time stepping of the quarter car: forward Euler (the study's) and classical RK4,
//! advancing a **batch of lanes** — many grid points at once, structure of arrays, one
//! road sample per step shared by all lanes.
//!
//! # Conventions
//! - State order `[x_s, x_u, v_s, v_u]`, SI units; the car starts from rest.
//! - The road sample `z_n` is held constant over step `n` (zero-order hold), for both
//!   schemes: RK4 evaluates all four stages with the same `z_n`.
//! - The damper law is evaluated at every stage from that stage's velocities.
//! - Mean squares accumulate the state at the *start* of each step: `x_s(t_n)²` and the
//!   body acceleration `a_s(t_n)²` (which depends on the state only).
//! - For the passive damper the scheme is the linear map `x_{n+1} = Φ x_n + Γ z_n`;
//!   [`Scheme::step_matrices`] returns it, [`stability`] checks its spectral radius and
//!   [`stationary`] gives the exact long-run mean squares *of the scheme*, which is how an
//!   integrator bias is predicted rather than guessed.
//!
//! The crate knows nothing about roads' statistics or about grids.

mod batch;
mod scheme;
pub mod stability;
pub mod stationary;

pub use batch::{Isa, LANES, LaneBatch, Plant};
pub use scheme::Scheme;
pub use stability::IntegratorError;
