//! `ridemap map`: settings ([`MapConfig`], defaults = the study's, turned into the engine's
//! `MapSpec`), and output ([`write`], atomic: tables, grids, manifest, report and, with the
//! `figures` feature, figures).

mod config;
pub mod dataset;
#[cfg(feature = "figures")]
pub mod figures;
mod provenance;
mod report;
pub mod sweep;
mod write;

pub use config::{DEFAULT_DPI, DPI_RANGE, MapConfig, PrecisionText, RoadConfig, SpeedText, Speeds};
pub use provenance::Provenance;
pub use write::{comfort, write, write_all};
