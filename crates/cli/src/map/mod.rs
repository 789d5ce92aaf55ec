//! `ridemap map`: response maps over a (k_s, c_s) grid.
//!
//! Settings ([`MapConfig`], defaults = the study's), evaluation ([`evaluate`]: exact
//! passive objectives and time-domain mean squares per controller, common random numbers
//! across cells and controllers), and output ([`write`], atomic). Spectral objectives,
//! figures and optimum tables build on this.

mod config;
pub mod figures;
mod run;
pub mod variance;
mod write;

pub use config::MapConfig;
pub use run::{ControllerMap, Exact, MapResult, evaluate};
pub use write::{MINIMISED, OBJECTIVES, OptimumRow, check_out, optima, write};
