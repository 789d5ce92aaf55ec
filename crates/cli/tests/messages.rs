//! Issue 24's items 10 and 12 (messages), each a regression test: the command as the
//! report gave it, and the clear error (exit code 2, naming the field, the value and the
//! range, nothing on stdout) or the warning it gives now.

mod common;

use std::process::{Command, Stdio};

fn ridemap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap")).args(args).output().expect("run ridemap")
}

/// Exit code 2 and a message holding every one of `want` and none of `not`; nothing on
/// stdout. The message, for more checks.
fn refused(args: &[&str], want: &[&str], not: &[&str]) -> String {
    let out = ridemap(args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: `{w}` not in {err}");
    }
    for n in not {
        assert!(!err.contains(n), "{args:?}: `{n}` in {err}");
    }
    assert!(out.stdout.is_empty(), "{args:?} wrote {}", String::from_utf8_lossy(&out.stdout));
    err
}

/// `ridemap ARGS` with stderr on a device that refuses every write.
fn with_full_stderr(args: &[&str]) -> std::process::Output {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full");
    Command::new(env!("CARGO_BIN_EXE_ridemap"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(full)
        .output()
        .expect("run ridemap")
}

/// Item 10: `analytic --ks -1 --cs 100 2>/dev/full` exited 101 (a panic in `eprintln!`);
/// the same for map's progress lines and simulate's warnings. Now a failing stderr is
/// quiet and the exit code is the command's own: 2 for bad input, 0 with the output on
/// stdout for a run that worked.
#[test]
fn a_failing_stderr_keeps_the_exit_code() {
    let out = with_full_stderr(&["analytic", "--ks", "-1", "--cs", "100"]);
    assert_eq!(out.status.code(), Some(2));
    let out = with_full_stderr(&["map", "--points", "3", "--controllers", "nope"]);
    assert_eq!(out.status.code(), Some(2));
    // Clap's own errors too.
    let out = with_full_stderr(&["analytic", "--ks"]);
    assert_eq!(out.status.code(), Some(2));
    // A warning (the start from rest) on a run that works.
    let out = with_full_stderr(&[
        "simulate",
        "--ks",
        "1e5",
        "--cs",
        "100",
        "--runs",
        "2",
        "--duration",
        "30",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert!(v["ms_acc"].as_f64().is_some_and(f64::is_finite), "{v}");
    // A map, whose progress lines go to stderr.
    let dir = common::scratch("messages", "full-stderr");
    let o = dir.join("o");
    let out = with_full_stderr(&[
        "map",
        "--points",
        "3",
        "--runs",
        "2",
        "--duration",
        "20",
        "--controllers",
        "passive",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("map.csv"));
    assert!(o.join("map.csv").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Item 12: `--ks 1e308` printed a 309-digit integer in the message; numbers longer than
/// 24 characters are now written in scientific notation (shorter ones as before).
#[test]
fn huge_numbers_are_written_readably() {
    let err = refused(&["analytic", "--ks", "1e308", "--cs", "100"], &["k_s = 1e308 N/m"], &[]);
    let longest = err.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0);
    assert!(longest <= 24, "a run of {longest} digits in {err}");
    refused(
        &["simulate", "--ks", "1e3", "--cs", "1e3", "--duration", "1e300"],
        &["`duration` = 1e300"],
        &["0000000000"],
    );
    // Short ones as written.
    refused(
        &["analytic", "--ks", "1000", "--cs", "1000", "--kt", "1e-10"],
        &["k_u = 0.0000000001"],
        &[],
    );
}

/// Item 12: the `--speed` message had a run of 22 spaces in it.
#[test]
fn the_speed_message_reads_as_one_sentence() {
    for speed in ["abc", "1000000km/h"] {
        refused(
            &["analytic", "--ks", "1e4", "--cs", "1e3", "--road", "iso8608:C", "--speed", speed],
            &[&format!("`speed` = {speed}"), "(0, 150] m/s", "80km/h, 22.2m/s or a number of m/s"],
            &["  "],
        );
    }
}

/// Item 12: `--dpi nan` said "invalid digit found in string", `--ks abc` "invalid float
/// literal", with no range: now every number flag names the field, the value and the
/// range.
#[test]
fn unreadable_numbers_name_field_value_and_range() {
    let parser = ["invalid digit", "invalid float literal"];
    refused(&["map", "--dpi", "nan"], &["`dpi` = nan", "[50, 600] dots per inch"], &parser);
    refused(&["map", "--dpi", "20"], &["`dpi` = 20", "[50, 600] dots per inch"], &parser);
    refused(&["analytic", "--ks", "abc", "--cs", "100"], &["`ks` = abc", "> 0", "N/m"], &parser);
    refused(&["analytic", "--ks", "1e3", "--cs", "x"], &["`cs` = x", "> 0", "N·s/m"], &parser);
    for (flag, field, range) in [
        ("--ms", "ms", "kg"),
        ("--mu", "mu", "kg"),
        ("--kt", "kt", "N/m"),
        ("--dt", "dt", "(0, 0.1] s"),
        ("--duration", "duration", "> 0 s"),
        ("--floor", "floor", "> 0"),
        ("--ceiling", "ceiling", "floor"),
        ("--alpha", "alpha", "[0, 1]"),
        ("--cutoff", "cutoff", "cycle/m"),
        ("--gd0", "gd0", "m³"),
        ("--waviness", "waviness", "3.5"),
    ] {
        refused(
            &["simulate", "--ks", "1e3", "--cs", "1e3", flag, "1,5"],
            &[&format!("`{field}` = 1,5"), range],
            &parser,
        );
    }
    for (flag, field, range) in [
        ("--min-runs", "min_runs", "[3, 10000]"),
        ("--max-runs", "max_runs", "10000]"),
        ("--max-sag", "max_sag", "> 0 m"),
        ("--max-travel", "max_travel", "> 0 m"),
        ("--max-lift-off", "max_lift_off", "(0, 1)"),
        ("--groundhook-duration", "groundhook_duration", "> 0 s"),
    ] {
        refused(&["map", flag, "many"], &[&format!("`{field}` = many"), range], &parser);
    }
    refused(&["bench", "--steps", "lots"], &["`steps` = lots", "[1, 1e13]"], &parser);
}

/// Item 12: in a TOML file, duplicate controllers and `iso8608:Z` were reported without
/// the file and the line, where every other bad setting gives them.
#[test]
fn toml_errors_all_give_file_and_line() {
    let dir = common::scratch("messages", "toml");
    let never = dir.join("never");
    for (name, text, want) in [
        (
            "dup.toml",
            "points = 3\nruns = 2\ncontrollers = [\"passive\", \"passive\"]\n",
            "`controllers` = passive",
        ),
        ("z.toml", "points = 3\n[road]\nmodel = \"iso8608:Z\"\n", "`road` = iso8608:Z"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let line = text.lines().count();
        refused(
            &["map", "--config", path.to_str().unwrap(), "--out", never.to_str().unwrap()],
            &[want, &format!("({}, line {line})", path.display())],
            &[],
        );
    }
    assert!(!never.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Item 12: `simulate --ks 1e5 --cs 1e4 --dt 4.75e-3` (stable, inside the guard) returned
/// `ms_acc` 2.0e11 against an exact 1.0e8 without a word. Now the scheme's own bias (its
/// exact long-run mean square, the discrete Lyapunov equation) is reported beside the
/// results above 5 %, with a step that keeps it within 5 %. Checked against the
/// simulation itself: the predicted value of the scheme is what the runs measured, within
/// their standard error; at the step it proposes there is no warning.
#[test]
fn the_schemes_own_bias_is_reported() {
    let args = |dt: &str| {
        let v = [
            "simulate",
            "--ks",
            "1e5",
            "--cs",
            "1e4",
            "--dt",
            dt,
            "--runs",
            "16",
            "--duration",
            "120",
            "--json",
        ];
        v.map(String::from)
    };
    let run = |dt: &str| {
        let a = args(dt);
        let out = ridemap(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (v, String::from_utf8_lossy(&out.stderr).to_string())
    };
    let (v, err) = run("4.75e-3");
    let warning = err.lines().find(|l| l.contains("bias of its own")).unwrap_or_else(|| {
        panic!("no warning of the scheme's bias in {err}");
    });
    assert!(warning.starts_with("warning: ") && warning.contains("ms_acc"), "{warning}");
    // The numbers it names: the scheme's value, the car's, and a step that would do.
    let number_after = |key: &str| -> f64 {
        let at = warning.find(key).unwrap_or_else(|| panic!("`{key}` not in {warning}"));
        let rest = &warning[at + key.len()..];
        let end = rest.find(|c: char| !(c.is_ascii_digit() || ".e-+".contains(c))).unwrap();
        rest[..end].parse().unwrap_or_else(|_| panic!("{} in {warning}", &rest[..end]))
    };
    let scheme = number_after("long-run ms_acc is ");
    let exact = number_after("the car's exact ");
    let dt = number_after("dt ≤ ");
    let (est, se) = (v["ms_acc"].as_f64().unwrap(), v["ms_acc_se"].as_f64().unwrap());
    assert!(((exact - v["ms_acc_exact"].as_f64().unwrap()) / exact).abs() < 1e-3, "{warning}");
    assert!((est - scheme).abs() < 4.0 * se, "runs {est} ± {se}, scheme {scheme}");
    assert!(est > 100.0 * exact && est - exact > 4.0 * se, "{est} ± {se} against {exact}");
    assert!(dt > 1e-6 && dt < 4.75e-3, "{dt}");
    // At the step it names, no warning, and the runs measure the car within 5 % (and
    // their standard error).
    let (v, err) = run(&format!("{dt:e}"));
    assert!(!err.contains("bias of its own"), "{err}");
    let (est, se) = (v["ms_acc"].as_f64().unwrap(), v["ms_acc_se"].as_f64().unwrap());
    assert!((est - exact).abs() < 0.05 * exact + 4.0 * se, "{est} ± {se} against {exact}");
    // A car and step the scheme handles well: no warning.
    let out =
        ridemap(&["simulate", "--ks", "2e4", "--cs", "1.5e3", "--runs", "2", "--duration", "30"]);
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("bias of its own"));
}
