//! Same values: `ridemap map` reproduces, byte for byte, the map.csv, optimum.csv and npy
//! grids that the code before the engine moved into its own crate wrote (committed under
//! `tests/golden/`, made by `ridemap map` at commit 2c3ea5b; optimum.csv has since gained a
//! last column, `constrained`, appended to the golden files as `false`); and its results
//! do not depend on the thread count.
//!
//! Except the passive car's exact peaks (`roadhold_exact`, `roadhold_hz_exact`,
//! `peak_hz_exact`): issue 24's peak search refines every local maximum from samples that
//! follow the car's modes, so it lands on the same maxima by other last steps. Their
//! values agree to rounding (1e-13 relative: at a maximum the value is second-order in the
//! location) and their frequencies to 1e-6 relative (a broad peak's location is fixed only
//! to about the square root of rounding over its curvature).
//!
//! The numbers are the fused-multiply-add path's (AVX2 + FMA or AVX-512, which agree bit
//! for bit); on a CPU without FMA the kernel rounds differently (by a tested bound), so
//! there the comparison is skipped.

use std::path::{Path, PathBuf};
use std::process::Command;

fn ridemap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap")).args(args).output().expect("run ridemap")
}

fn fused() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("avx2");
    #[allow(unreachable_code)]
    false
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ridemap-golden-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

mod common;

/// The exact peak columns and their relative tolerances (see the module docs).
const PEAKS: [(&str, f64); 3] =
    [("roadhold_exact", 1e-13), ("roadhold_hz_exact", 1e-6), ("peak_hz_exact", 1e-6)];

fn close(name: &str, tol: f64, want: f64, got: f64) {
    assert!((got - want).abs() <= tol * want.abs(), "{name}: {got} vs {want}");
}

/// As `common::same_values`, but the exact peaks within [`PEAKS`]' tolerances.
fn assert_same_values(want: &Path, got: &Path) {
    let peak_npy = |f: &str| PEAKS.iter().find(|(n, _)| f == format!("npy/passive_{n}.npy"));
    let mut files: Vec<String> = std::fs::read_dir(want.join("npy"))
        .unwrap()
        .map(|e| format!("npy/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    files.sort();
    for f in files.iter().chain(&["optimum.csv".to_string()]) {
        let (x, y) = (std::fs::read(want.join(f)).unwrap(), std::fs::read(got.join(f)).unwrap());
        if let Some(&(name, tol)) = peak_npy(f) {
            let read =
                |b: &[u8]| -> Vec<f64> { npyz::NpyFile::new(b).unwrap().into_vec().unwrap() };
            let (a, b) = (read(&x), read(&y));
            assert_eq!(a.len(), b.len(), "{f}");
            a.iter().zip(&b).for_each(|(&a, &b)| close(name, tol, a, b));
        } else {
            assert!(x == y, "{f} of {} differs from {}", got.display(), want.display());
        }
    }
    let (a, b) = (
        std::fs::read_to_string(want.join("map.csv")).unwrap(),
        std::fs::read_to_string(got.join("map.csv")).unwrap(),
    );
    let header: Vec<&str> = a.lines().next().unwrap().split(',').collect();
    assert_eq!(a.lines().count(), b.lines().count(), "map.csv's rows");
    for (x, y) in a.lines().zip(b.lines()) {
        for ((name, u), v) in header.iter().zip(x.split(',')).zip(y.split(',')) {
            match PEAKS.iter().find(|(n, _)| n == name) {
                Some(&(_, tol)) if u != v => {
                    close(name, tol, u.parse().unwrap(), v.parse().unwrap())
                }
                _ => assert_eq!(u, v, "map.csv's {name}"),
            }
        }
    }
}

fn map_into(dir: &Path, args: &[&str]) {
    let mut a = vec!["map", "--out", dir.to_str().unwrap()];
    a.extend(args);
    let r = ridemap(&a);
    assert!(r.status.success(), "{args:?}: {}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn map_values_equal_the_outputs_before_the_engine_moved() {
    if !fused() {
        eprintln!("skipped: the golden outputs are the FMA path's");
        return;
    }
    let golden = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let rk4 = golden.join("rk4map/map.toml");
    for (name, args) in [
        (
            "map9",
            vec![
                "--points",
                "9",
                "--runs",
                "3",
                "--duration",
                "60",
                "--seed",
                "1",
                "--controllers",
                "passive,skyhook,groundhook",
            ],
        ),
        (
            "cv5",
            vec![
                "--points",
                "5",
                "--runs",
                "4",
                "--duration",
                "40",
                "--groundhook-duration",
                "80",
                "--variance-reduction",
                "control-variate",
                "--seed",
                "3",
                "--controllers",
                "passive,skyhook,groundhook",
            ],
        ),
        ("rk4map", vec!["--config", rk4.to_str().unwrap()]),
    ] {
        let dir = scratch(name);
        map_into(&dir, &args);
        assert_same_values(&golden.join(name), &dir);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Same seed, same bits on one thread and on two, for the whole map (144 cells: batches of
/// 48 lanes on one thread, 32 on two).
#[test]
fn threads_do_not_change_the_bits() {
    let args = ["--points", "12", "--runs", "2", "--duration", "12", "--seed", "4"];
    let (one, two) = (scratch("t1"), scratch("t2"));
    map_into(&one, &[&["--threads", "1"][..], &args].concat());
    map_into(&two, &[&["--threads", "2"][..], &args].concat());
    common::same_values(&one, &two);
    let manifest = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("manifest.json")).unwrap()).unwrap()
    };
    assert_eq!(manifest(&one)["threads"], 1);
    assert_eq!(manifest(&two)["threads"], 2);
    for d in [one, two] {
        std::fs::remove_dir_all(d).unwrap();
    }
    let r = ridemap(&["--threads", "0", "analytic", "--ks", "1e3", "--cs", "1e3"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("`threads` = 0"));
}

/// The spectral band is set in Hz: at dt = 2e-4 s the records are decimated by 100
/// instead of 200 and the band is still 20 Hz, as summary.md and the manifest say.
#[test]
fn the_band_stays_20_hz_at_another_time_step() {
    let dir = scratch("dt");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("map.toml");
    std::fs::write(&cfg, "dt = 2e-4\npoints = 3\nruns = 2\nduration = 30\ncontrollers = [\"passive\", \"skyhook\"]\n")
        .unwrap();
    let out = dir.join("out");
    map_into(&out, &["--config", cfg.to_str().unwrap()]);
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert_eq!(summary.matches("spectral objectives up to 20.0 Hz").count(), 2, "{summary}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    for c in manifest["controllers"].as_array().unwrap() {
        assert!((c["max_hz"].as_f64().unwrap() - 20.0).abs() < 1e-12, "{c}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
