//! The physical ride study as a user runs it (issue 12): an ISO 8608 road at a speed,
//! constraints, a speed sweep, `analytic` on a physical road, and the errors of settings
//! that do not fit the road.

mod common;

use common::{ridemap_in, scratch};

const REDUCED: &str = "points = 4\nruns = 3\nduration = 20\nks_min = 8e3\nks_max = 6e4\n\
                       cs_min = 600\ncs_max = 5000\n";

fn ok(out: &std::process::Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The command with a TOML for a reduced grid: maps, constrained optima and
/// figures in physical units.
#[test]
fn class_c_at_80_kmh_with_a_60_mm_working_space() {
    let d = scratch("physical", "map");
    std::fs::write(d.join("reduced.toml"), REDUCED).unwrap();
    ok(&ridemap_in(
        &d,
        &[
            "map",
            "--config",
            "reduced.toml",
            "--road",
            "iso8608:C",
            "--speed",
            "80km/h",
            "--max-travel",
            "0.06",
            "--out",
            "out",
        ],
    ));
    let out = d.join("out");
    let csv = std::fs::read_to_string(out.join("map.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in [
        "acc_rms",
        "acc_w_rms_se",
        "travel_rms_exact",
        "tyre_load_rms",
        "lift_off",
        "sag_exact",
        "feasible",
    ] {
        assert!(header.contains(&col), "{col} in {header:?}");
    }
    assert!(!header.contains(&"rms_h1") && !header.contains(&"coherence"));
    // 16 cells × 3 laws, the passive rows with exact values, the semi-active without.
    assert_eq!(csv.lines().count(), 1 + 3 * 16);
    let optimum = std::fs::read_to_string(out.join("optimum.csv")).unwrap();
    assert!(optimum.lines().any(|l| l.contains(",acc_w_rms,") && l.ends_with(",true")));
    assert!(optimum.lines().any(|l| l.contains(",acc_w_rms,") && l.ends_with(",false")));
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for text in [
        "ISO 8608 class C",
        "3 × travel_rms ≤ 0.06 m",
        "## Constrained: position",
        "## Comfort optimum of each controller within the constraints",
        "uncomfortable",
    ] {
        assert!(summary.contains(text), "{text} in summary.md");
    }
    for fig in
        ["passive_acc_w_rms_top.svg", "skyhook_acc_rms_top.png", "passive_travel_rms_exact_top.svg"]
    {
        assert!(out.join("figures").join(fig).exists(), "{fig}");
    }
    let svg = std::fs::read_to_string(out.join("figures/passive_acc_w_rms_top.svg")).unwrap();
    assert!(svg.contains("feasible min") || svg.contains("no feasible cell"));
    assert!(svg.contains("m/s²"));
    assert!(out.join("npy/passive_feasible.npy").exists());
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["road"], "iso8608:C");
    assert_eq!(manifest["constraints"], "3 × travel_rms ≤ 0.06 m");
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--speed 30,60km/h`: one map per speed, from the same seeds, and each law's optimum
/// against speed.
#[test]
fn a_speed_sweep_maps_each_speed() {
    let d = scratch("physical", "sweep");
    std::fs::write(d.join("reduced.toml"), REDUCED).unwrap();
    let text = ok(&ridemap_in(
        &d,
        &[
            "map",
            "--config",
            "reduced.toml",
            "--road",
            "iso8608:B",
            "--speed",
            "30km/h,60km/h",
            "--controllers",
            "passive,skyhook",
            "--max-travel",
            "0.08",
            "--out",
            "sweep",
        ],
    ));
    assert!(text.contains("2 speeds"), "{text}");
    let out = d.join("sweep");
    for dir in ["speed-30kmh", "speed-60kmh"] {
        assert!(out.join(dir).join("map.csv").exists(), "{dir}");
    }
    let sweep = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    // 2 speeds × 2 laws × 3 minimised objectives, constrained.
    assert_eq!(sweep.lines().count(), 1 + 2 * 2 * 3, "{sweep}");
    assert!(sweep.lines().skip(1).all(|l| l.split(',').nth(4) == Some("true")));
    assert!(out.join("figures/optimum_vs_speed_acc_w_rms.svg").exists());
    // The faster the car on the same road, the rougher the ride: passive a_w at its
    // optimum grows with speed (a_w² is proportional to V on a velocity-white road).
    let aw: Vec<f64> = sweep
        .lines()
        .filter(|l| l.contains(",passive,acc_w_rms,"))
        .map(|l| l.split(',').nth(7).unwrap().parse().unwrap())
        .collect();
    assert!(aw[1] > aw[0], "{aw:?}");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| 30 km/h |") && summary.contains("| 60 km/h |"), "{summary}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// `analytic` on the velocity-white road equals MISSION §10's closed forms.
#[test]
fn analytic_on_a_physical_road() {
    let d = scratch("physical", "analytic");
    let text = ok(&ridemap_in(
        &d,
        &[
            "analytic",
            "--ks",
            "2e4",
            "--cs",
            "1500",
            "--road",
            "iso8608:C",
            "--speed",
            "80km/h",
            "--cutoff",
            "0",
            "--json",
        ],
    ));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let q = 2.0 * std::f64::consts::PI.powi(2) * 0.1f64.powi(2) * 256e-6 * (80.0 / 3.6);
    let acc =
        q * (1500.0f64.powi(2) * 1e5 + 2e4f64.powi(2) * 275.0) / (2.0 * 1500.0 * 250.0 * 250.0);
    let travel = q * 275.0 / (2.0 * 1500.0);
    let got = |k: &str| v[k].as_f64().unwrap();
    assert!((got("acc_rms").powi(2) / acc - 1.0).abs() < 1e-9, "{v}");
    assert!((got("travel_rms").powi(2) / travel - 1.0).abs() < 1e-9, "{v}");
    assert!((got("sag") - 250.0 * 9.81 / 2e4).abs() < 1e-15);
    assert!(got("acc_w_rms") < got("acc_rms"));
    assert_eq!(v["comfort"], "uncomfortable");
    assert_eq!(v["road"], "iso8608:C");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Settings that do not fit the road are refused, naming the setting (exit 2).
#[test]
fn settings_that_do_not_fit_the_road_are_refused() {
    let d = scratch("physical", "errors");
    std::fs::write(
        d.join("wavy.toml"),
        "points = 3\n[road]\nmodel = \"iso8608:C\"\nwaviness = 2.02\n",
    )
    .unwrap();
    for (args, want) in [
        (vec!["map", "--speed", "80km/h", "--out", "x"], "`speed` = 80km/h"),
        (vec!["map", "--max-travel", "0.06", "--out", "x"], "`max_travel` = 0.06"),
        (vec!["map", "--road", "iso8608:C", "--speed", "0", "--out", "x"], "`speed` = 0"),
        (vec!["map", "--road", "iso8608:C", "--speed", "fast", "--out", "x"], "`speed` = fast"),
        (vec!["map", "--road", "iso8608:Z", "--out", "x"], "iso8608:H"),
        (vec!["map", "--road", "iso8608", "--out", "x"], "`gd0` is not set"),
        (vec!["map", "--road", "iso8608:C", "--cutoff", "-1", "--out", "x"], "`cutoff` = -1"),
        (
            vec!["map", "--road", "iso8608:C", "--max-lift-off", "2", "--out", "x"],
            "`max_lift_off` = 2",
        ),
        (vec!["map", "--config", "wavy.toml", "--out", "x"], "`waviness` = 2.02"),
        (
            vec!["map", "--road", "iso8608:C", "--speed", "30km/h,30km/h", "--out", "x"],
            "at most once",
        ),
        (
            vec![
                "map",
                "--road",
                "iso8608:C",
                "--speed",
                "30km/h,60km/h",
                "--resume",
                "--out",
                "x",
            ],
            "`resume`",
        ),
        (vec!["map", "--road", "iso8608:C", "--config", "wavy.toml", "--out", "x"], "line 4"),
        (vec!["analytic", "--ks", "1e4", "--cs", "1e3", "--cutoff", "0"], "`cutoff` = 0"),
        (
            vec!["simulate", "--ks", "1e4", "--cs", "1e3", "--road", "iso8608:C", "--dt", "5e-3"],
            "`dt` = 0.005",
        ),
    ] {
        let out = ridemap_in(&d, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!d.join("x").exists(), "{args:?} left output");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// `simulate` on a physical road prints every physical objective with its standard error
/// and, for the passive car, its exact value.
#[test]
fn simulate_on_a_physical_road() {
    let d = scratch("physical", "simulate");
    let text = ok(&ridemap_in(
        &d,
        &[
            "simulate",
            "--ks",
            "2e4",
            "--cs",
            "1500",
            "--road",
            "iso8608:C",
            "--runs",
            "3",
            "--duration",
            "20",
            "--json",
        ],
    ));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["acc_rms", "acc_w_rms", "travel_rms", "tyre_load_rms", "lift_off", "sag"] {
        let (e, se, x) =
            (v[k].as_f64(), v[format!("{k}_se")].as_f64(), v[format!("{k}_exact")].as_f64());
        assert!(e.is_some() && se.is_some() && x.is_some(), "{k}: {v}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--waviness` reaches the road for `analytic` and `simulate`: on a measured road of
/// w = 2.5 without a cut-off, `simulate`'s RK4 estimates (12 runs × 30 s) lie within 3.5
/// standard errors of `analytic`'s exact values, which differ from the w = 2 road's by
/// more than 5 %.
#[test]
fn a_measured_road_of_another_waviness() {
    let d = scratch("physical", "waviness");
    let road =
        ["--road", "iso8608", "--gd0", "2.56e-4", "--cutoff", "0", "--ks", "2e4", "--cs", "1500"];
    let json = |extra: &[&str]| -> serde_json::Value {
        let mut args = extra.to_vec();
        args.extend(road);
        args.push("--json");
        serde_json::from_str(&ok(&ridemap_in(&d, &args))).unwrap()
    };
    let exact = json(&["analytic", "--waviness", "2.5"]);
    let plain = json(&["analytic"]);
    let sim = json(&[
        "simulate",
        "--waviness",
        "2.5",
        "--runs",
        "12",
        "--duration",
        "30",
        "--integrator",
        "rk4",
    ]);
    for k in ["acc_rms", "acc_w_rms", "travel_rms", "tyre_load_rms"] {
        let (x, e, se) = (
            exact[k].as_f64().unwrap(),
            sim[k].as_f64().unwrap(),
            sim[format!("{k}_se")].as_f64().unwrap(),
        );
        assert_eq!(sim[format!("{k}_exact")].as_f64().unwrap(), x, "{k}");
        assert!(((e - x) / se).abs() < 3.5, "{k}: {e} ± {se} vs {x}");
        let w2 = plain[k].as_f64().unwrap();
        assert!((w2 / x - 1.0).abs() > 0.05, "{k}: w = 2 gives {w2}, w = 2.5 {x}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}
