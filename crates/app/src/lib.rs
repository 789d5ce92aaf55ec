//! The `ridemap` command line's library: settings from TOML files and flags turned into the
//! engine's typed [`ridemap_engine::MapSpec`] ([`map::MapConfig`]), the writers of a map's
//! files (CSV, NPY, Markdown, JSON), its figures, and number formatting.
//!
//! Of the crates a user calls, this is the only one that knows clap, TOML, CSV/NPY,
//! plotters and indicatif (the validation harness writes its own CSV reports); the
//! computing is `ridemap-engine`'s. Its messages go to stderr through [`say!`], which a
//! stderr that cannot be written does not make fail.

pub mod exact;
pub mod format;
pub mod map;
pub mod memory;
pub mod optimum;
pub mod say;
pub mod target;
pub mod units;
