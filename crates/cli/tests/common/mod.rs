//! Helpers the CLI's integration tests share.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// `ridemap ARGS` run in `dir`.
pub fn ridemap_in(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run ridemap")
}

/// The JSON files (complete work units) of a units directory, sorted.
pub fn unit_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> =
        std::fs::read_dir(dir).map(|d| d.map(|e| e.unwrap().path()).collect()).unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|x| x == "json"));
    v.sort();
    v
}

/// `ridemap map --out OUT ARGS` in `dir`, killed with -9 once at least `units` work units
/// are checkpointed (within a minute) and before its output is in place; the units
/// directory of its staging directory.
pub fn killed_map(dir: &Path, out: &str, args: &[&str], units: usize) -> PathBuf {
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridemap"))
        .current_dir(dir)
        .args([&["map", "--out", out][..], args].concat())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let checkpoints = dir.join(format!(".{out}.ridemap/units"));
    let t0 = Instant::now();
    while unit_files(&checkpoints).len() < units && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!dir.join(out).exists(), "killed before its output was in place");
    checkpoints
}

/// A fresh, empty scratch directory for one test.
pub fn scratch(kind: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ridemap-{kind}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// map.csv, optimum.csv and every npy grid of the map in `b` equal `a`'s, byte for byte.
pub fn same_values(a: &Path, b: &Path) {
    let list = |d: &Path| {
        let mut npy: Vec<String> = std::fs::read_dir(d.join("npy"))
            .unwrap()
            .map(|e| format!("npy/{}", e.unwrap().file_name().to_string_lossy()))
            .collect();
        npy.sort();
        [vec!["map.csv".to_string(), "optimum.csv".to_string()], npy].concat()
    };
    let files = list(a);
    assert_eq!(files, list(b), "the same files");
    for f in files {
        let (x, y) = (std::fs::read(a.join(&f)).unwrap(), std::fs::read(b.join(&f)).unwrap());
        assert!(x == y, "{f} of {} differs from {}", b.display(), a.display());
    }
}

/// Each `(args, want)` run in `dir` exits 2 with `want` in its message and leaves no `x`
/// (the cases' output directory) behind.
pub fn assert_refused(dir: &Path, cases: &[(Vec<&str>, &str)]) {
    for (args, want) in cases {
        let o = ridemap_in(dir, args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!dir.join("x").exists());
    }
}
