//! `ridemap map`: settings ([`MapConfig`], defaults = the study's, turned into the engine's
//! `MapSpec`), and output ([`write`], atomic: figures, tables, grids, manifest).

mod config;
pub mod figures;
mod write;

pub use config::MapConfig;
pub use write::write;
