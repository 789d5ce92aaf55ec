//! The command line as a user meets it: exit codes, messages, JSON fields.

use std::process::Command;

fn ridemap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap")).args(args).output().expect("run ridemap")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn analytic_reference_value_to_six_figures() {
    let v = json(&ridemap(&["analytic", "--ks", "1000", "--cs", "1000", "--json"]));
    let rms = v["rms_h1"].as_f64().unwrap();
    assert_eq!(format!("{rms:.5}"), "8.50131");
    for k in ["ms_acc", "roadhold", "roadhold_hz", "peak_hz"] {
        assert!(v[k].as_f64().unwrap().is_finite(), "{k}");
    }
    assert!(!v["modes"].as_array().unwrap().is_empty());
}

#[test]
fn bad_input_exits_2_naming_the_field() {
    for (args, field) in [
        (vec!["analytic", "--ks", "-5", "--cs", "1000"], "`ks` = -5"),
        (vec!["analytic", "--ks", "1000", "--cs", "0"], "`cs` = 0"),
        (vec!["simulate", "--ks", "1000", "--cs", "1000", "--runs", "1"], "`runs` = 1"),
        (vec!["simulate", "--ks", "1000", "--cs", "1000", "--dt", "-1"], "`dt` = -1"),
        (vec!["simulate", "--ks", "1000", "--cs", "1000", "--burn-in", "soon"], "`burn-in` = soon"),
        (
            vec!["simulate", "--ks", "1e4", "--cs", "1e5", "--dt", "2e-3", "--duration", "5"],
            "largest stable dt",
        ),
    ] {
        let out = ridemap(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(field), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} wrote output");
    }
    assert_eq!(
        ridemap(&["simulate", "--control", "sky", "--ks", "1", "--cs", "1"]).status.code(),
        Some(2)
    );
}

#[test]
fn simulate_json_has_exactly_the_documented_fields() {
    let base =
        ["simulate", "--ks", "1000", "--cs", "1000", "--runs", "3", "--duration", "10", "--json"];
    let v = json(&ridemap(&base));
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        ["ms_acc", "ms_acc_exact", "ms_acc_se", "ms_disp", "ms_disp_exact", "ms_disp_se"]
    );
    let mut args = base.to_vec();
    args.extend(["--control", "groundhook"]);
    let v = json(&ridemap(&args));
    assert_eq!(v.as_object().unwrap().len(), 4, "no exact values for a semi-active law");
}

#[test]
fn bench_reports_its_throughput_fields() {
    let v = json(&ridemap(&[
        "bench",
        "--control",
        "skyhook",
        "--points",
        "20",
        "--steps",
        "2000",
        "--json",
    ]));
    assert_eq!(v["points"], 20);
    assert_eq!(v["steps"], 2000);
    assert_eq!(v["control"], "skyhook");
    let (rate, secs) = (v["lane_steps_per_s"].as_f64().unwrap(), v["seconds"].as_f64().unwrap());
    assert!((rate * secs / 40_000.0 - 1.0).abs() < 1e-9, "rate × seconds = lane-steps");
    assert_eq!(ridemap(&["bench", "--points", "0"]).status.code(), Some(2));
}

/// A closed pipe ends quietly with success; a full device is an error with exit code 1
/// (issue 11: both used to panic with exit 101).
#[test]
fn closed_pipe_is_quiet_and_a_full_device_is_an_error() {
    // The pipe's read end is closed before the command writes a byte: every write meets
    // a closed pipe, deterministically.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_ridemap"))
        .args(["analytic", "--ks", "1000", "--cs", "1000"])
        .stdout(writer)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    #[cfg(target_os = "linux")]
    {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_ridemap"))
            .args(["analytic", "--ks", "1000", "--cs", "1000"])
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains("could not write the output"));
    }
}
