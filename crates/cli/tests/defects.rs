//! Issue 11's reproductions, each a regression test: the command as the report gave it, and
//! the clear error (exit code 2, naming the field, the value and the range) or the correct
//! answer it gives now. (The output-directory ones are in `target.rs`, the pipe ones in
//! `cli.rs`.)

use std::process::Command;

fn ridemap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap")).args(args).output().expect("run ridemap")
}

/// Exit code 2 and a message holding every one of `want`; nothing on stdout.
fn refused(args: &[&str], want: &[&str]) {
    let out = ridemap(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: `{w}` not in {err}");
    }
    assert!(out.stdout.is_empty(), "{args:?} wrote {}", String::from_utf8_lossy(&out.stdout));
}

/// Item 3: `analytic` printed rms_h1 = −10362, 35.0 (quadrature: 6.9115) and −1.66e24;
/// now the solve is guarded and refuses, naming the parameters.
#[test]
fn analytic_refuses_what_it_cannot_solve_accurately() {
    for (ks, cs) in [("1e-15", "1000"), ("1e-12", "1000"), ("1000", "1e20")] {
        refused(&["analytic", "--ks", ks, "--cs", cs], &["exact", "k_s =", "c_s =", "accurate"]);
    }
    refused(
        &["analytic", "--ks", "1000", "--cs", "1000", "--kt", "1e-10"],
        &["k_u = 0.0000000001"],
    );
}

/// Item 4: `--controllers passive,passive` gave duplicate rows.
#[test]
fn a_law_is_mapped_once() {
    refused(
        &[
            "map",
            "--points",
            "3",
            "--runs",
            "2",
            "--duration",
            "20",
            "--controllers",
            "passive,passive",
            "--out",
            "/tmp/ridemap-never",
        ],
        &["`controllers` = passive", "at most once"],
    );
}

/// Item 5: runs far shorter than the slowest mode gave ms_disp 4.6e-11 against an exact
/// 1.59; refused, with the duration that would do.
#[test]
fn runs_too_short_for_the_slowest_mode_are_refused() {
    refused(
        &[
            "simulate",
            "--ks",
            "1000",
            "--cs",
            "1000",
            "--ms",
            "1e10",
            "--runs",
            "2",
            "--duration",
            "20",
        ],
        &["`duration` = 20", "settles in", "must be ≥"],
    );
    // Milder cases run, with a warning saying how far off they are.
    let out =
        ridemap(&["simulate", "--ks", "1e5", "--cs", "100", "--runs", "2", "--duration", "30"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("warning:"));
}

/// Item 7: accepted sizes that aborted out of memory (exit 134) are refused before they
/// start.
#[test]
fn sizes_are_bounded_before_any_work() {
    refused(
        &[
            "map",
            "--points",
            "5",
            "--runs",
            "2",
            "--duration",
            "1e8",
            "--out",
            "/tmp/ridemap-never",
        ],
        &["`memory`", "GB"],
    );
    refused(
        &["bench", "--points", "10000000000", "--steps", "1"],
        &["`points` = 10000000000", "must be in [1, 10000000]"],
    );
    refused(
        &["simulate", "--ks", "1e3", "--cs", "1e3", "--runs", "10000000000", "--duration", "1"],
        &["`runs` = 10000000000"],
    );
    refused(
        &[
            "simulate",
            "--ks",
            "1e3",
            "--cs",
            "1e3",
            "--runs",
            "1000000",
            "--duration",
            "100",
            "--max-memory",
            "10M",
        ],
        &["`memory`", "--max-memory"],
    );
    refused(
        &["simulate", "--ks", "1e3", "--cs", "1e3", "--max-memory", "lots"],
        &["`max-memory` = lots"],
    );
}

/// Item 10: unclear messages, now naming the field, the value and the range.
#[test]
fn messages_name_field_value_and_range() {
    refused(
        &["simulate", "--ks", "1", "--cs", "1", "--runs", "-1"],
        &["`runs` = -1", "whole number ≥ 2"],
    );
    refused(&["map", "--points", "-3"], &["`points` = -3"]);
    refused(&["--threads", "-2", "analytic", "--ks", "1", "--cs", "1"], &["`threads` = -2"]);
    // The step cap in seconds, with the steps beside it.
    refused(
        &["simulate", "--ks", "1e3", "--cs", "1e3", "--duration", "1e9"],
        &["`duration` = 1000000000", "s (1e12 steps"],
    );
    // A mode too slow to simulate is called marginal, not given a contradicting limit.
    let out = ridemap(&[
        "simulate",
        "--ks",
        "1000",
        "--cs",
        "1000",
        "--kt",
        "1e-10",
        "--runs",
        "2",
        "--duration",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("marginal") && !err.contains("the largest stable dt there is 3"), "{err}");
    // The old key's errors name it.
    refused(
        &["map", "--groundhook-duration", "-1", "--out", "/tmp/ridemap-never"],
        &["`groundhook_duration` = -1"],
    );
}

/// Item 11: silent roundings and unbounded flags.
#[test]
fn no_silent_rounding_or_unbounded_flag() {
    refused(&["bench", "--steps", "2.4"], &["`steps` = 2.4", "whole number"]);
    refused(
        &["bench", "--points", "100", "--steps", "10", "--record", "20"],
        &["`record` = 20", "at most the steps"],
    );
    refused(
        &["simulate", "--ks", "1e3", "--cs", "1e3", "--burn-in", "1e13"],
        &["`burn-in`", "at most"],
    );
    // --duration sets every law's duration: the start line says so.
    let dir = std::env::temp_dir().join(format!("ridemap-defects-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("m.toml");
    std::fs::write(&cfg, "groundhook_duration = 40\n").unwrap();
    let out_dir = dir.join("out");
    let out = ridemap(&[
        "map",
        "--config",
        cfg.to_str().unwrap(),
        "--points",
        "3",
        "--runs",
        "2",
        "--duration",
        "20",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("groundhook (20 s per run)"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
