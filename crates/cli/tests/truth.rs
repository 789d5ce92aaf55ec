//! Issue 24's reproductions that are the summary's and the road's: every printed value says
//! whether it is exact or simulated, with its standard error where simulated (item 3), and
//! a `gd0` given with an ISO class is refused rather than ignored (item 9).

mod common;

use common::{ridemap_in, scratch};

/// The cells of a markdown table row.
fn cells(row: &str) -> Vec<String> {
    row.trim().trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()
}

/// `value ± se` as two numbers.
fn pm(cell: &str) -> (f64, f64) {
    let (v, se) = cell.split_once(" ± ").unwrap_or_else(|| panic!("no ± in `{cell}`"));
    (v.parse().unwrap(), se.parse().unwrap())
}

/// Item 3: the active-lqr table's "J of the law" was a simulated value with no standard
/// error, next to the LQR car's exact J (passive at (100, 100): 23.55 printed, exact 22.59).
/// Now the law's J is `mean ± se` over the runs and the passive car's exact J stands beside
/// it. Checked against J worked by hand from map.csv's columns at that cell: the exact
/// one from the `_exact` columns (to the 4 printed digits), the simulated one from the
/// estimates; and the simulated J lies within the t-quantile of 8 runs (t(7) at 0.9995,
/// 5.41) standard errors of the exact one.
#[test]
fn the_j_column_says_simulated_with_its_error_and_gives_the_exact_one() {
    let d = scratch("truth", "j");
    let out = ridemap_in(
        &d,
        &[
            "--threads",
            "2",
            "map",
            "--road",
            "iso8608:C",
            "--points",
            "3",
            "--runs",
            "8",
            "--duration",
            "30",
            "--controllers",
            "passive",
            "--out",
            "out",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(d.join("out/summary.md")).unwrap();
    let table = md.split("## Reference: the ideal active suspension").nth(1).unwrap();
    let header = table.lines().find(|l| l.starts_with("| controller")).unwrap();
    assert!(header.contains("J of the law, simulated") && header.contains("J of the law, exact"));
    assert!(header.contains("J of active-lqr, exact"), "{header}");
    let row = cells(table.lines().find(|l| l.starts_with("| passive |")).unwrap());
    let ks: f64 = row[1].parse().unwrap();
    let (j_sim, j_se) = pm(&row[2]);
    let j_exact: f64 = row[3].parse().unwrap();

    let csv = std::fs::read_to_string(d.join("out/map.csv")).unwrap();
    let mut lines = csv.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| names.iter().position(|c| *c == n).unwrap();
    // The comfort optimum: the least acc_w_rms of the map's passive cells.
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').skip(1).map(|x| x.parse().unwrap()).collect()).collect();
    let at = |n: &str| col(n) - 1;
    let best =
        rows.iter().min_by(|a, b| a[at("acc_w_rms")].total_cmp(&b[at("acc_w_rms")])).unwrap();
    assert_eq!(best[at("k_s")], ks);
    // J = E[a²] + E[(k_t (x_u − z) / M_s)²] + E[(k_s travel / M_s)²] with the study's car
    // (M_s 250 kg, M_u 25 kg), k_t (x_u − z) = tyre_load_rms (M_s + M_u) g.
    let j = |acc: f64, tyre: f64, travel: f64| {
        acc.powi(2) + (tyre * 275.0 * 9.81 / 250.0).powi(2) + (ks * travel / 250.0).powi(2)
    };
    let want_exact =
        j(best[at("acc_rms_exact")], best[at("tyre_load_rms_exact")], best[at("travel_rms_exact")]);
    assert!((j_exact / want_exact - 1.0).abs() < 1e-3, "{j_exact} vs {want_exact}");
    let want_sim = j(best[at("acc_rms")], best[at("tyre_load_rms")], best[at("travel_rms")]);
    assert!((j_sim / want_sim - 1.0).abs() < 1e-3, "{j_sim} vs {want_sim}");
    assert!(j_se > 0.0 && j_se < 0.2 * j_sim, "se {j_se}");
    assert!((j_sim - j_exact).abs() <= 5.41 * j_se, "{j_sim} ± {j_se} vs exact {j_exact}");
}

/// Item 9: `analytic --road iso8608:C --gd0 1e-2` equalled the run without `--gd0`, and a
/// map's manifest recorded 0.01 while summary.md described the class's 2.56e-4. The pair is
/// refused (exit 2, nothing on stdout), naming the field, its value and what to do; `iso8608`
/// with `gd0` still runs.
#[test]
fn a_gd0_with_an_iso_class_is_refused() {
    let d = scratch("truth", "gd0");
    for args in [
        &["analytic", "--ks", "1000", "--cs", "1000", "--road", "iso8608:C", "--gd0", "1e-2"][..],
        &[
            "map",
            "--points",
            "3",
            "--runs",
            "2",
            "--duration",
            "20",
            "--road",
            "iso8608:C",
            "--gd0",
            "1e-2",
            "--out",
            "out",
        ],
    ] {
        let out = ridemap_in(&d, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("`gd0` = 0.01 does not apply to road `iso8608:C`"), "{err}");
        assert!(err.contains("2.56e-4 m³") && err.contains("road `iso8608`"), "{err}");
        assert!(out.stdout.is_empty());
        assert!(!d.join("out").exists(), "no partial output");
    }
    let ok = ridemap_in(
        &d,
        &["analytic", "--ks", "1000", "--cs", "1000", "--road", "iso8608", "--gd0", "1e-2"],
    );
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
}
