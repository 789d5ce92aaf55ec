//! The `ridemap` command line's library: settings from TOML files and flags turned into the
//! engine's typed [`ridemap_engine::MapSpec`] ([`map::MapConfig`]), the writers of a map's
//! files (CSV, NPY, Markdown, JSON), its figures, and number formatting.
//!
//! Of the crates a user calls, this is the only one that knows clap, TOML, CSV/NPY,
//! plotters and indicatif (the validation harness writes its own CSV reports); the
//! computing is `ridemap-engine`'s.

pub mod exact;
pub mod format;
pub mod map;
pub mod optimum;
pub mod target;
pub mod units;
