//! `ridemap map`: settings ([`MapConfig`], defaults = the study's, turned into the engine's
//! `MapSpec`), the computed product of a map ([`MapProduct`]: the optima, refinements and
//! fronts, computed once), and its writers ([`WRITERS`], pure functions of the product;
//! [`write`] is atomic): tables, grids, summary, report, manifest and, with the `figures`
//! feature, figures.

mod config;
pub mod dataset;
#[cfg(feature = "figures")]
pub mod figures;
#[cfg(feature = "figures")]
mod plots;
mod product;
mod provenance;
mod report;
mod summary;
pub mod sweep;
mod write;

pub use config::{
    DEFAULT_DPI, DPI_RANGE, DurationFlags, MapConfig, RoadConfig, SpeedText, Speeds, law_duration,
};
pub use product::{Active, Analysis, LqrRow, MapProduct, WhiteRow};
pub use provenance::Provenance;
pub use summary::comfort;
pub use write::{
    Csv, Formats, MANIFEST, Manifest, NetCdf, Npy, WRITERS, Writer, Wrote, write, write_all,
    write_each,
};
