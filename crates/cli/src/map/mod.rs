//! `ridemap map`: settings ([`MapConfig`], defaults = the study's, turned into the engine's
//! `MapSpec`), and output ([`write`], atomic: figures, tables, grids, manifest).

mod config;
pub mod figures;
mod provenance;
mod write;

pub use config::MapConfig;
pub use provenance::Provenance;
pub use write::write;
