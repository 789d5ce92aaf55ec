//! Output directories never lose data (issue 11): the reproductions of the data-loss
//! defects, a kill -9 at many moments of a `--force` run, concurrent runs, stale staging.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const SMALL: [&str; 6] = ["--points", "4", "--runs", "2", "--duration", "12"];

mod common;
use common::ridemap_in;

fn scratch(name: &str) -> PathBuf {
    common::scratch("target", name)
}

fn map_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["map", "--out", out];
    a.extend(SMALL);
    a.extend(extra);
    a
}

/// Every file below `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().display().to_string());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Names in `dir` that are not `keep`.
fn others(dir: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

/// `cd D && ridemap map … --out . --force` used to empty D: now refused, D untouched.
#[test]
fn out_dot_with_force_is_refused_and_loses_nothing() {
    let d = scratch("dot");
    std::fs::write(d.join("user.txt"), "keep me").unwrap();
    for out in [".", "./", "..", "../"] {
        let r = ridemap_in(&d, &map_args(out, &["--force"]));
        assert_eq!(r.status.code(), Some(2), "{out}");
        assert!(String::from_utf8_lossy(&r.stderr).contains("`out`"), "{out}");
    }
    // A directory of the user's files is not replaced either, --force or not.
    let r = ridemap_in(&d.join(".."), &map_args(d.to_str().unwrap(), &["--force"]));
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("holds other files"));
    assert_eq!(std::fs::read_to_string(d.join("user.txt")).unwrap(), "keep me");
    assert_eq!(others(&d, &[]), ["user.txt"]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// A file, a dangling link, an empty name and a path below a file are refused before any
/// work (no `ridemap map:` start line), and nothing is left behind.
#[test]
fn bad_targets_are_refused_before_any_work() {
    let d = scratch("bad");
    std::fs::write(d.join("afile"), "x").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink("nowhere", d.join("dangle")).unwrap();
    for out in ["afile", "dangle", "", "afile/below"] {
        if out == "dangle" && cfg!(not(unix)) {
            continue;
        }
        // The default map would take minutes: a refusal after the work would show.
        let r = ridemap_in(&d, &["map", "--out", out, "--force"]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{out}: {err}");
        assert!(err.contains("`out`") && !err.contains("cells,"), "{out}: {err}");
    }
    let mut left = others(&d, &[]);
    left.sort();
    assert_eq!(left, ["afile", "dangle"]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// A directory name of 255 bytes (the longest legal) works: its staging name is hashed.
#[test]
fn the_longest_legal_name_works() {
    let d = scratch("long");
    let name = "n".repeat(255);
    let r = ridemap_in(&d, &map_args(&name, &[]));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(d.join(&name).join("map.csv").exists());
    assert_eq!(others(&d, &[&name]), Vec::<String>::new(), "no staging left");
    std::fs::remove_dir_all(&d).unwrap();
}

/// kill -9 at many moments of a `--force` run over an existing output: the target always
/// holds a complete output, the old one or the new one; the next run cleans what the dead
/// ones left.
#[test]
fn kill_during_force_leaves_a_complete_old_or_new_output() {
    let d = scratch("kill");
    let (old_args, new_args) =
        (map_args("out", &["--seed", "1"]), map_args("ref", &["--seed", "2"]));
    assert!(ridemap_in(&d, &old_args).status.success());
    let t0 = std::time::Instant::now();
    assert!(ridemap_in(&d, &new_args).status.success());
    // How long a whole run takes here: the kills are spread over it.
    let run = t0.elapsed();
    let (old_csv, new_csv) = (
        std::fs::read(d.join("out/map.csv")).unwrap(),
        std::fs::read(d.join("ref/map.csv")).unwrap(),
    );
    assert_ne!(old_csv, new_csv);
    let want = files(&d.join("out"));
    assert_eq!(want, files(&d.join("ref")));
    let (mut saw_old, mut saw_new) = (0, 0);
    for i in 0..20u64 {
        // Delays spread over 1.2 runs' length (measured above), in a scrambled order, so
        // that compute, write and swap are all hit, and some runs finish.
        let delay = run.mul_f64(1.2 * (i * 13 % 20) as f64 / 20.0);
        let mut child = Command::new(env!("CARGO_BIN_EXE_ridemap"))
            .current_dir(&d)
            .args(map_args("out", &["--seed", "2", "--force"]))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        let _ = child.kill();
        let _ = child.wait();
        assert_eq!(files(&d.join("out")), want, "kill {i} after {delay:?}: incomplete");
        let csv = std::fs::read(d.join("out/map.csv")).unwrap();
        if csv == old_csv {
            saw_old += 1;
        } else {
            assert_eq!(csv, new_csv, "kill {i}: neither output");
            saw_new += 1;
            // Back to the old one for the next try.
            assert!(ridemap_in(&d, &[&old_args[..], &["--force"]].concat()).status.success());
        }
    }
    assert!(saw_old > 0 && saw_new > 0, "the kills hit both sides: {saw_old} old, {saw_new} new");
    // The next run into the target cleans what the last killed one left.
    assert!(ridemap_in(&d, &map_args("out", &["--seed", "2", "--force"])).status.success());
    let mut left = others(&d, &[]);
    left.sort();
    assert_eq!(left, ["out", "ref"], "no staging left");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Of two runs into one target at once, one wins and the other refuses, naming the run
/// that holds it; nothing is orphaned.
#[test]
fn concurrent_runs_one_wins() {
    let d = scratch("both");
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_ridemap"))
            .current_dir(&d)
            .args([
                "map",
                "--out",
                "out",
                "--force",
                "--points",
                "9",
                "--runs",
                "2",
                "--duration",
                "30",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let codes = [a.status.code(), b.status.code()];
    assert!(codes.contains(&Some(0)), "{codes:?}");
    let loser = if a.status.success() { &b } else { &a };
    if !loser.status.success() {
        assert_eq!(loser.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&loser.stderr).contains("no other run is writing"));
    }
    assert!(d.join("out/map.csv").exists());
    assert_eq!(others(&d, &["out"]), Vec::<String>::new(), "nothing orphaned");
    std::fs::remove_dir_all(&d).unwrap();
}

/// The staging directory of a dead run (its lock free) is cleaned by the next run.
#[test]
fn stale_staging_is_cleaned() {
    let d = scratch("stale");
    let staging = d.join(".out.ridemap");
    std::fs::create_dir_all(staging.join("product/figures")).unwrap();
    std::fs::write(staging.join("lock"), "pid 999999 on nowhere").unwrap();
    std::fs::write(staging.join("product/map.csv"), "half").unwrap();
    let r = ridemap_in(&d, &map_args("out", &[]));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!staging.exists());
    assert_ne!(std::fs::read_to_string(d.join("out/map.csv")).unwrap(), "half");
    std::fs::remove_dir_all(&d).unwrap();
}
