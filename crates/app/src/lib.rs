//! The ridemap application layer, between the engine and its front ends (the `ridemap`
//! command line, the Python package): settings from TOML files ([`map::MapConfig`], turned
//! into the engine's typed [`ridemap_engine::MapSpec`]), the runs of a map orchestrated once
//! ([`run`]: install, plan, run, assemble, write — for a map, a speed sweep, a resumed run,
//! a shard and a merge), the `optimize` and `bounds` runs ([`optimize`], [`bounds`]), work
//! units on disk ([`units`]), output directories ([`target`]), the memory guard
//! ([`memory`]), the continuous optimum's search ([`optimum`]), a map's computed product
//! ([`map::MapProduct`]: the optima, refinements and fronts, computed once) and its
//! writers, pure functions of it behind one trait in one list ([`map::WRITERS`]: CSV, NPY,
//! NetCDF, summary, figures with the `figures` feature, report, manifest; `formats` chooses
//! among them), number formatting ([`format`]) and readable messages ([`say`]).
//!
//! Settings are defined once, as typed structs ([`map::MapConfig`], [`map::DurationFlags`])
//! whose fields carry their doc (unit, range, default): serde reads them from a TOML file or
//! the Python package's keywords, and with the `clap` feature (the command line's) clap
//! derives their flags and `--help` from the same fields; [`setting`] holds the one parser
//! of each named value, so an error reads the same whichever front end it came from.
//!
//! *Invariant: the app never prints and knows no terminal crate* (no indicatif; clap only
//! behind its `clap` feature, which only the command line turns on): what a run has to tell
//! the user goes through a [`run::Observer`] that the front end implements, and errors are the engine's [`ridemap_engine::SimError`] naming the
//! setting, its value and the allowed range. plotters is compiled only with the `figures`
//! feature (on by default; the Python extension builds without it). The computing is the
//! engine's: the same settings and seed give the same bits whichever front end runs them.

pub mod bounds;
pub mod format;
pub mod map;
pub mod memory;
pub mod optimize;
pub mod optimum;
pub mod run;
pub mod say;
pub mod setting;
pub mod simulate;
pub mod target;
pub mod units;
