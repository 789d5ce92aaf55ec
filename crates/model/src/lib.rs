//! The quarter-car model and its exact analytic solution.
//!
//! Two masses: the sprung body `ms` on a suspension spring `ks` and damper `cs`, over the
//! unsprung wheel `mu` on a tyre spring `kt` that touches the road `z(t)`. Positions are
//! absolute and vertical (MISSION §1).
//!
//! # Conventions
//! - Angular frequency `w` is in rad/s; every frequency this crate *reports* is in Hz
//!   (`*_hz`).
//! - `H1 = x_s / z` and `H2 = x_u / z` are dimensionless.
//! - Integrals of `|H|²` run over `w` in `[0, ∞)` (one-sided, per rad/s). They are the
//!   mean squares per unit one-sided road PSD in rad/s: `E[x_s²] = S · rms_h1` for a
//!   road with one-sided PSD `S` (m² per rad/s).
//! - Integrals are evaluated exactly from the state-space model and a Lyapunov equation,
//!   never by quadrature (see [`linalg`]).
//! - State order everywhere: `[x_s, x_u, v_s, v_u]`.
//!
//! The crate knows nothing about roads, controllers or time stepping.

mod analytic;
mod error;
pub mod linalg;
mod params;
mod peak;

pub use analytic::{Mode, StateSpace};
pub use error::ModelError;
pub use num_complex::Complex64;
pub use params::{QuarterCar, QuarterCarParams};
pub use peak::{PEAK_ACCURACY, Peak, PeakSearch};
