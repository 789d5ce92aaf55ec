//! `ridemap optimize` as a user runs it (issue 13): the exact passive optimum, a simulated
//! refinement on a reduced grid, and refused settings.

mod common;

use common::{assert_refused, ridemap_in, scratch};

fn ok(out: &std::process::Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn json(d: &std::path::Path, args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(&ridemap_in(d, args))).unwrap()
}

/// The exact passive roadhold: the refined optimum is no worse than the best cell of the
/// start map, lies inside the box and matches `analytic` at its point to the printed
/// digits; the simulated Skyhook refinement on a reduced grid reports its costs and a
/// final standard error from 4 × the runs.
#[test]
fn optimize_prints_the_optimum() {
    let d = scratch("optimize", "prints");
    let v = json(
        &d,
        &["optimize", "--control", "passive", "--objective", "roadhold", "--exact", "--json"],
    );
    let (ks, cs, value) =
        (v["k_s"].as_f64().unwrap(), v["c_s"].as_f64().unwrap(), v["value"].as_f64().unwrap());
    assert!(value <= v["start"]["value"].as_f64().unwrap());
    assert_eq!(v["converged"], true);
    assert_eq!(v["value_se"], 0.0);
    let a = json(&d, &["analytic", "--ks", &ks.to_string(), "--cs", &cs.to_string(), "--json"]);
    assert_eq!(a["roadhold"].as_f64().unwrap(), value);
    let s = json(
        &d,
        &[
            "optimize",
            "--control",
            "skyhook",
            "--objective",
            "rms_h1",
            "--points",
            "3",
            "--runs",
            "3",
            "--duration",
            "30",
            "--json",
        ],
    );
    assert_eq!(
        (s["runs"].as_u64(), s["final_runs"].as_u64(), s["start"]["cells"].as_u64()),
        (Some(3), Some(12), Some(9))
    );
    assert!(s["search_value"].as_f64().unwrap() <= s["start"]["value"].as_f64().unwrap());
    assert!(s["value_se"].as_f64().unwrap() > 0.0);
    let sim = &s["simulated_s"];
    let per = 3.0 * (30.0 + s["burn_in_s"].as_f64().unwrap());
    assert_eq!(sim["start_map"].as_f64().unwrap(), 9.0 * per);
    assert_eq!(sim["final"].as_f64().unwrap(), 4.0 * per);
    assert_eq!(sim["search"].as_f64().unwrap(), s["evaluations"].as_f64().unwrap() * per);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Bad settings: exit 2, naming the setting.
#[test]
fn optimize_refuses_bad_settings() {
    let d = scratch("optimize", "refuses");
    for (args, want) in [
        (
            vec!["optimize", "--objective", "peak_hz", "--exact"],
            "`objective` = peak_hz is out of range: must be one of rms_h1, roadhold",
        ),
        (vec!["optimize", "--objective", "acc_w_rms", "--exact"], "`objective` = acc_w_rms"),
        (
            vec!["optimize", "--control", "skyhook", "--objective", "rms_h1", "--exact"],
            "`control` = skyhook",
        ),
        (vec!["optimize", "--objective", "rms_h1", "--final-runs", "1"], "`final-runs` = 1"),
        (vec!["optimize", "--objective", "rms_h1", "--out", "x"], "`out` = given"),
        (vec!["optimize", "--objective", "rms_h1", "--dpi", "300"], "`dpi` = given"),
        (
            vec!["optimize", "--objective", "roadhold", "--exact", "--octave-limits", "2:1.9"],
            "`octave-limits` = 2:1.9",
        ),
        (
            vec!["optimize", "--objective", "roadhold", "--octave-limits", "2=1.9"],
            "`octave_limits` = 1 bands",
        ),
        (
            vec!["optimize", "--objective", "roadhold", "--exact", "--octave-limits", "2=-1"],
            "`octave_limits` = -1",
        ),
        (
            vec![
                "optimize",
                "--objective",
                "rms_h1",
                "--exact",
                "--speed",
                "30,60km/h",
                "--road",
                "iso8608:C",
            ],
            "`speed`",
        ),
    ] {
        let out = ridemap_in(&d, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// `ridemap bounds` writes its CSV (a passive row and one per pair), summary and figures,
/// and refuses bad settings with exit 2 and nothing written.
#[test]
fn bounds_writes_csv_and_figures() {
    let d = scratch("optimize", "bounds");
    let out = ridemap_in(
        &d,
        &[
            "bounds",
            "--control",
            "skyhook",
            "--ks",
            "2e4",
            "--cs",
            "1500",
            "--runs",
            "3",
            "--duration",
            "30",
            "--floors",
            "0.25,1,3",
            "--ceilings",
            "1,2,2",
            "--out",
            "b",
        ],
    );
    ok(&out);
    let csv = std::fs::read_to_string(d.join("b/bounds.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 1 + 6, "{csv}");
    assert!(
        lines[0].starts_with("controller,floor,ceiling,rms_h1,rms_h1_se,rms_h1_percent_of_passive")
    );
    assert!(lines[1].starts_with("passive,,,"));
    // floor = ceiling = 1: the passive damper.
    let unit = lines.iter().find(|l| l.starts_with("skyhook,1e0,1e0,")).unwrap();
    assert!(
        unit.split(',').nth(5) == Some("1e2") && unit.split(',').nth(6) == Some("0e0"),
        "{unit}"
    );
    for f in
        ["summary.md", "figures/bounds_rms_h1_percent.png", "figures/bounds_roadhold_percent.svg"]
    {
        assert!(d.join("b").join(f).exists(), "{f}");
    }
    assert_refused(
        &d,
        &[
            (
                vec!["bounds", "--control", "passive", "--ks", "1e4", "--cs", "1e3", "--out", "x"],
                "`control` = passive",
            ),
            (vec!["bounds", "--ks", "1e4", "--out", "x"], "`cs` = missing"),
            (
                vec!["bounds", "--ks", "1e4", "--cs", "1e3", "--floors", "0.5,2,3", "--out", "x"],
                "`floors` = 0.5,2,3",
            ),
            (
                vec!["bounds", "--ks", "1e4", "--cs", "1e3", "--ceilings", "1,5", "--out", "x"],
                "`ceilings` = 1,5",
            ),
        ],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// Every map writes refined.csv (the passive exact optima refined) and pareto.csv with each
/// law's front and the passive car's exact one, whose points are the exact values there,
/// and figures/pareto.
#[test]
fn a_map_writes_refined_optima_and_pareto_fronts() {
    let d = scratch("optimize", "pareto");
    ok(&ridemap_in(&d, &["map", "--points", "3", "--runs", "2", "--duration", "20", "--out", "m"]));
    let refined = std::fs::read_to_string(d.join("m/refined.csv")).unwrap();
    assert!(refined.lines().any(|l| l.starts_with("passive,roadhold,false,true,")), "{refined}");
    let pareto = std::fs::read_to_string(d.join("m/pareto.csv")).unwrap();
    let mut lines = pareto.lines();
    assert_eq!(
        lines.next(),
        Some("controller,exact,refined,k_s,c_s,rms_h1,rms_h1_se,roadhold,roadhold_se")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for law in ["passive", "skyhook", "groundhook"] {
        assert!(rows.iter().any(|r| r[0] == law && r[1] == "false" && r[2] == "false"), "{law}");
    }
    let exact: Vec<&Vec<&str>> = rows.iter().filter(|r| r[1] == "true").collect();
    assert!(exact.len() > 3);
    // Exact points say so with standard errors 0; simulated ones carry theirs.
    for r in &rows {
        let se = [r[6], r[8]].map(|s| s.parse::<f64>().unwrap());
        assert!(
            if r[1] == "true" { se == [0.0, 0.0] } else { se[0] > 0.0 && se[1] > 0.0 },
            "{r:?}"
        );
    }
    // The front's ends are refined.csv's exact optima (rms_h1 first, roadhold last).
    let optimum = |o: &str| {
        let row: Vec<&str> = refined
            .lines()
            .find(|l| l.starts_with(&format!("passive,{o},false,true,")))
            .unwrap()
            .split(',')
            .collect();
        [row[4], row[5], row[6]].map(|s| s.parse::<f64>().unwrap())
    };
    let v = |r: &[&str], i: usize| r[i].parse::<f64>().unwrap();
    let (first, last) = (exact[0], exact[exact.len() - 1]);
    assert_eq!([v(first, 3), v(first, 4), v(first, 5)], optimum("rms_h1"));
    assert_eq!([v(last, 3), v(last, 4), v(last, 7)], optimum("roadhold"));
    for r in exact.iter().step_by(exact.len() / 3) {
        let a = json(&d, &["analytic", "--ks", r[3], "--cs", r[4], "--json"]);
        let v = |s: &str| s.parse::<f64>().unwrap();
        assert!((a["rms_h1"].as_f64().unwrap() / v(r[5]) - 1.0).abs() < 1e-12, "{r:?}");
        assert!((a["roadhold"].as_f64().unwrap() / v(r[7]) - 1.0).abs() < 1e-12, "{r:?}");
    }
    assert!(d.join("m/figures/pareto.png").exists() && d.join("m/figures/pareto.svg").exists());
    // The summary carries the LQR car's exact reference on the white road too: a row per law.
    let md = std::fs::read_to_string(d.join("m/summary.md")).unwrap();
    let section = md.split("## Reference: the ideal active suspension").nth(1).unwrap();
    for law in ["passive", "skyhook", "groundhook"] {
        assert!(section.lines().any(|l| l.starts_with(&format!("| {law} | "))), "{section}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}
