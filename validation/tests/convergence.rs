//! The quick convergence study, pinned by insta snapshots: `cargo xtask convergence
//! --quick` runs this test (with output) and writes the quick tables to
//! `validation/convergence/quick/`.
//!
//! The study is deterministic (seeded roads; the results do not depend on the thread
//! count), so any change in a number is a change in the estimators or the simulation.
//! Floats are rounded by redactions to what the tables print, so that a change in the
//! last bits of an FFT does not fail the test while a change that matters does.

use std::path::PathBuf;

use ridemap_validation::convergence::{Protocol, run_and_write};

#[test]
fn quick_convergence_study_matches_its_snapshot() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("convergence/quick");
    let (study, snapshot) = run_and_write(&Protocol::quick(), &dir).expect("the quick study runs");
    eprintln!(
        "convergence --quick: {} repetitions in {:.1} s; tables in {}",
        study.protocol.reps,
        study.seconds,
        dir.display()
    );
    insta::assert_yaml_snapshot!("quick", snapshot, {
        ".burn_in_s" => insta::rounded_redaction(2),
        ".cells[].worst_cv_pct" => insta::rounded_redaction(2),
        ".cells[].ks_p" => insta::rounded_redaction(2),
        ".reductions[].cv_plain_pct" => insta::rounded_redaction(2),
        ".reductions[].cv_paired_pct" => insta::rounded_redaction(2),
        ".reductions[].cv_control_variate_pct" => insta::rounded_redaction(2),
        ".reductions[].factor_paired" => insta::rounded_redaction(2),
        ".reductions[].factor_control_variate" => insta::rounded_redaction(2),
        ".reductions[].median_factor_paired" => insta::rounded_redaction(2),
        ".reductions[].median_factor_control_variate" => insta::rounded_redaction(2),
        ".cheapest[].simulated_s" => insta::rounded_redaction(0),
        ".cheapest[].half_width_pct" => insta::rounded_redaction(2),
        ".cheapest[].saving_pct" => insta::rounded_redaction(2),
    });
}
