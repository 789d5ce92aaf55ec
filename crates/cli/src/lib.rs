//! ridemap: response maps of a quarter-vehicle suspension.
//!
//! This crate is the facade over the workspace's focused crates and holds the engine
//! that ties them together: it runs many grid points as lanes over shared roads, spread
//! over threads, and turns the sums into estimates with standard errors.
//!
//! # Conventions
//! - Every mean square is reported **per unit one-sided road PSD in rad/s**
//!   (`E[x²] / S`, `S = σ² dt / π`), so it does not depend on the road amplitude and the
//!   passive values equal the analytic integrals (`ms_disp` ≈ `rms_h1`).
//! - Standard errors are over independent runs: `sd(run estimates) / √runs`.
//! - Same seed, same bits: run `r` always draws road `(seed, r)`, and a lane's arithmetic
//!   does not depend on its batch or thread.

pub mod bench;
pub mod cells;
pub mod engine;
pub mod format;
pub mod map;

pub use ridemap_control as control;
pub use ridemap_integrators as integrators;
pub use ridemap_model as model;
pub use ridemap_optimize as optimize;
pub use ridemap_roads as roads;
pub use ridemap_spectral as spectral;
