//! The validation studies of ridemap: each compares what the simulation estimates with an
//! exact reference, or measures how its estimates converge. The command line
//! (`ridemap-validation`, driven by `cargo xtask`) and the snapshot tests call them.

pub mod convergence;
pub mod map_accuracy;
pub mod normality;
pub mod reference;
pub mod rk4_dt;
