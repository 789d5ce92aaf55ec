//! `ridemap map`: settings ([`MapConfig`], defaults = the study's, turned into the engine's
//! `MapSpec`), and output ([`write`], atomic: figures, tables, grids, manifest).

mod config;
pub mod dataset;
pub mod figures;
mod provenance;
mod report;
pub mod sweep;
mod write;

pub use config::{MapConfig, PrecisionText, RoadConfig, SpeedText, Speeds};
pub use provenance::Provenance;
pub use write::{comfort, write, write_all};
