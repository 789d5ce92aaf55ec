//! ridemap-engine: the one place that turns a typed study specification into estimates.
//!
//! A [`MapSpec`] (grid, vehicle, laws with their durations, scheme, time step, bounds,
//! road model, spectral settings in Hz, seed, variance reduction, parallelism) goes to
//! [`map::evaluate`], which returns every law's map with standard errors and the exact
//! passive values; [`optima`] turns that into the study's summary tables. The pieces are
//! public for the validation studies and benchmarks: [`simulate`] (time-domain estimates
//! at some points, the burn-in rule), [`plan`] (the road's cell estimator, picked once:
//! [`cells`] on the white road, every objective of a cell from one pass with Welch
//! spectra; [`physical`] on a physical one), [`drive`] (the one feed-and-advance loop),
//! [`exact`] (exact answers through the road model), [`variance`] (the control variate)
//! and [`bench`] (the kernel's rate).
//!
//! Module layers (each imports only those below it): [`stats`]; [`objectives`] and the
//! constraints; [`spec`]; [`drive`], [`exact`], [`prepare`] (checks, gains, burn-in rule)
//! and the sampling rule; [`estimator`] (the [`estimator::CellEstimator`] trait); its
//! two implementations [`cells`] and [`physical`]; [`plan`]; then [`simulate`],
//! [`precision`], [`map`], [`optima`], [`refine`], [`pareto`], [`bounds`].
//!
//! # Registries
//! - Laws: `ridemap_control::Control` (one file per law, one registry entry), dispatched
//!   to their kernel in [`drive::advance`] only.
//! - Objectives: [`objectives::OBJECTIVES`]; everything that lists objectives iterates it.
//! - Roads: `ridemap_roads::RoadModel`, reached only through the model.
//!
//! # Conventions
//! - Time-domain mean squares are reported **per unit one-sided road PSD in rad/s**
//!   (`E[x²] / S`, `S` the road's reference PSD), so they do not depend on the road
//!   amplitude; on the white road the passive values equal the analytic integrals
//!   (`ms_disp` ≈ `rms_h1`).
//! - Standard errors are over independent runs: `sd(run estimates) / √runs`.
//! - Same seed, same bits: run `r` always draws road `(seed, r)`, a lane's arithmetic
//!   does not depend on its batch or thread, and sums are reduced in a fixed order.
//!
//! The engine knows no command line, file format, plotting or terminal: its dependencies
//! are the physics crates, faer, num-complex, rayon and thiserror.

pub mod bench;
pub mod bounds;
pub mod cells;
mod constraints;
pub mod drive;
mod error;
pub mod estimator;
pub mod exact;
pub mod map;
pub mod objectives;
pub mod optima;
mod parallel;
pub mod pareto;
pub mod physical;
pub mod plan;
pub mod precision;
pub mod prepare;
pub mod refine;
mod sampling;
pub mod simulate;
pub mod spec;
pub mod stats;
pub mod study;
pub mod variance;

pub use error::{SimError, invalid};
pub use map::{ControllerMap, MapResult, evaluate};
pub use parallel::Parallelism;
pub use simulate::{PointEstimate, SchemeBias, SimInfo, simulate};
pub use spec::{
    BurnIn, LawRun, MapSpec, Precision, SimParams, SpectralSpec, Targets, VarianceReduction,
    Vehicle,
};
pub use stats::{Estimate, ObjectiveEstimate, mean_se};

pub use ridemap_control as control;
pub use ridemap_integrators as integrators;
pub use ridemap_model as model;
pub use ridemap_optimize as optimize;
pub use ridemap_roads as roads;
pub use ridemap_spectral as spectral;
