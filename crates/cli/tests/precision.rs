//! `ridemap map --precision` as a user runs it (issue 14): map.csv's per-cell runs, run
//! length and half-widths, the simulated-time figure, the summary line, refused settings.

mod common;

use common::{assert_refused, ridemap_in, scratch};

/// A 3 × 3 precision map: map.csv carries `runs`, `duration` and every objective's `_hw`,
/// each targeted half-width within 20 % of its value (or the cell took the most runs),
/// the half-width Stein's (`t₀.₉₇₅,₄ · se` where a cell stopped at five runs; the passive
/// car's `rms_h1` and `roadhold` add their computed bias); the simulated-time figure and
/// the summary line exist; bad settings exit 2 naming the field and leave nothing.
#[test]
fn a_precision_map_reports_its_runs_and_half_widths() {
    let d = scratch("precision", "map");
    let args = ["map", "--points", "3", "--precision", "20%", "--max-runs", "16", "--out", "m"];
    let out = ridemap_in(&d, &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(d.join("m/map.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 27);
    let t = |n: usize| -> f64 {
        // t₀.₉₇₅ by degrees of freedom, from tables.
        [
            12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
            2.160, 2.145, 2.131,
        ][n - 2]
    };
    for r in &rows {
        let v = |name: &str| r[col(name)].parse::<f64>().unwrap();
        let n = r[col("runs")].parse::<usize>().unwrap();
        assert!((5..=16).contains(&n), "{r:?}");
        assert!(v("duration") <= if r[0] == "groundhook" { 1200.0 } else { 600.0 });
        // Stein's half-width t₀.₉₇₅,₄ s₀ / √n from the first five runs: where a cell stopped
        // at five, t₄ · se.
        // The passive car's spectral half-widths add the computed bias of its Welch
        // estimates (issue 24), so they are at least Stein's.
        for o in ["rms_h1", "roadhold", "ms_disp", "ms_acc"] {
            let (hw, se) = (v(&format!("{o}_hw")), v(&format!("{o}_se")));
            let biased = r[0] == "passive" && o.starts_with('r');
            if n == 5 && biased {
                assert!(hw / (t(n) * se) > 1.0 - 1e-3, "{o}: {hw} vs {}", t(n) * se);
            } else if n == 5 {
                assert!((hw / (t(n) * se) - 1.0).abs() < 1e-3, "{o}: {hw} vs {}", t(n) * se);
            }
        }
        for o in ["rms_h1", "roadhold"] {
            assert!(v(&format!("{o}_hw")) <= 0.2 * v(o).abs() || n == 16, "{r:?}");
        }
    }
    // map.nc holds the same runs, run lengths and half-widths, over (controller, k_s, c_s)
    // in map.csv's row order.
    let mut nc = netcdf3::FileReader::open(d.join("m/map.nc")).unwrap();
    for name in ["runs", "duration", "rms_h1_hw", "roadhold_hw", "ms_acc_hw"] {
        let grid = nc.read_var_f64(name).unwrap();
        let csv: Vec<f64> = rows.iter().map(|r| r[col(name)].parse().unwrap()).collect();
        assert_eq!(grid, csv, "{name}");
    }
    let (ds, _) = nc.close();
    assert_eq!(ds.get_var_attr_as_string("rms_h1_hw", "units").as_deref(), Some("rad/s"));
    let md = std::fs::read_to_string(d.join("m/summary.md")).unwrap();
    assert!(md.contains("**to ±20.0 % (95 %)** on rms_h1 and roadhold"), "{md}");
    assert!(d.join("m/figures/passive_simulated_time_top.png").exists());
    assert_refused(
        &d,
        &[
            (vec!["map", "--precision", "150%", "--out", "x"], "`precision` = 150%"),
            (vec!["map", "--precision", "fast", "--out", "x"], "`precision` = fast"),
            (vec!["map", "--precision", "20%", "--min-runs", "2", "--out", "x"], "`min_runs` = 2"),
            (
                vec!["map", "--precision", "20%", "--precision-objectives", "some", "--out", "x"],
                "`precision_objectives` = some",
            ),
            (
                vec![
                    "map",
                    "--precision",
                    "20%",
                    "--variance-reduction",
                    "control-variate",
                    "--out",
                    "x",
                ],
                "`precision` = 0.2",
            ),
        ],
    );
    std::fs::remove_dir_all(&d).unwrap();
}
