//! `--formats` (TOML `formats`): a map writes the formats chosen and its manifest, the same
//! bytes as a map of every format; a name that is not a format is refused before any work;
//! the writers' list has distinct names and every writer of a default map is in its
//! manifest.

use std::collections::BTreeSet;
use std::path::Path;

mod common;
use common::{ridemap_in, scratch};

const MAP9: [&str; 10] =
    ["map", "--points", "9", "--runs", "3", "--duration", "60", "--seed", "1", "--out"];

fn ok(out: &std::process::Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every file below `dir`, relative to it, sorted.
fn files(dir: &Path) -> BTreeSet<String> {
    fn walk(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let e = e.unwrap();
            let name = format!("{prefix}{}", e.file_name().to_string_lossy());
            if e.file_type().unwrap().is_dir() {
                walk(&e.path(), &format!("{name}/"), out);
            } else {
                out.insert(name);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, "", &mut out);
    out
}

/// `--formats csv` writes map.csv, manifest.json and files.json (the index every output
/// ends with, which `--force` checks before replacing it: not a format, and always
/// there) and nothing else; map.csv is the same bytes as the default map's. The default
/// map has every writer of the list, each with its files in the manifest, every one of
/// them in files.json with nothing else beside.
#[test]
fn formats_csv_writes_map_csv_and_the_manifest_only() {
    let d = scratch("formats", "csv");
    ok(&ridemap_in(&d, &[&MAP9[..], &["all", "--threads", "2"]].concat()));
    let text =
        ok(&ridemap_in(&d, &[&MAP9[..], &["csv", "--formats", "csv", "--threads", "2"]].concat()));
    assert!(text.starts_with("wrote 2 files"), "{text}");
    let want: BTreeSet<String> =
        ["map.csv", "manifest.json", "files.json"].map(String::from).into();
    assert_eq!(files(&d.join("csv")), want);
    let (a, b) = (
        std::fs::read(d.join("all/map.csv")).unwrap(),
        std::fs::read(d.join("csv/map.csv")).unwrap(),
    );
    assert!(a == b, "map.csv differs with --formats csv");
    let manifest = json(&d.join("csv/manifest.json"));
    assert_eq!(
        manifest["formats"],
        serde_json::json!({"csv": ["map.csv"], "manifest": ["manifest.json"]})
    );
    assert_eq!(manifest["config"]["formats"], serde_json::json!(["csv"]));

    // The writers' list: distinct names, the manifest among them, and in a default map
    // every one wrote files that the manifest lists under its name and files.json indexes.
    let names: Vec<&str> = ridemap_app::map::WRITERS.iter().map(|w| w.name()).collect();
    let distinct: BTreeSet<&str> = names.iter().copied().collect();
    assert_eq!(distinct.len(), names.len(), "{names:?}");
    assert!(names.contains(&ridemap_app::map::MANIFEST));
    let all = d.join("all");
    let manifest = json(&all.join("manifest.json"));
    let by_format = manifest["formats"].as_object().unwrap();
    let listed: Vec<&str> = by_format.keys().map(String::as_str).collect();
    assert_eq!(listed.iter().copied().collect::<BTreeSet<_>>(), distinct, "every writer ran");
    let index = json(&all.join("files.json"));
    let indexed: BTreeSet<String> = index["files"].as_object().unwrap().keys().cloned().collect();
    let mut of_writers = BTreeSet::new();
    for (format, wrote) in by_format {
        let wrote = wrote.as_array().unwrap();
        assert!(!wrote.is_empty(), "{format} wrote nothing");
        for f in wrote {
            let f = f.as_str().unwrap();
            assert!(indexed.contains(f), "{format}'s {f} is not in files.json");
            assert!(of_writers.insert(f.to_string()), "{f} listed twice");
        }
    }
    assert_eq!(of_writers, indexed, "files.json lists what the writers wrote, and no more");
    let mut on_disk = files(&all);
    on_disk.remove("files.json");
    assert_eq!(on_disk, indexed);
    // The report lists the files and shows the manifest as written.
    let report = std::fs::read_to_string(all.join("report.html")).unwrap();
    assert!(
        report.contains("<code>npy/k_s.npy</code>")
            && report.contains("<code>manifest.json</code>")
    );
    assert!(report.contains("src=\"data:image/png;base64,"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A name that is not a format is an input error (exit 2) naming `formats`, the name and
/// the formats there are, from the flag and from a TOML file (with its line), and nothing
/// is written; so is an empty list.
#[test]
fn a_bad_format_is_refused_before_any_work() {
    let d = scratch("formats", "bad");
    std::fs::write(d.join("m.toml"), "points = 3\nformats = [\"csv\", \"xlsx\"]\n").unwrap();
    for (args, value) in [
        (vec!["map", "--formats", "csv,pdf", "--points", "3", "--out", "out"], "pdf"),
        (vec!["map", "--config", "m.toml", "--out", "out"], "xlsx"),
        (vec!["map", "--formats", "", "--points", "3", "--out", "out"], "[]"),
    ] {
        let r = ridemap_in(&d, &args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains(&format!("`formats` = {value}")), "{e}");
        for name in ["csv", "npy", "netcdf", "summary", "figures", "report", "manifest"] {
            assert!(e.contains(name), "{e} does not name {name}");
        }
        assert!(!d.join("out").exists(), "{args:?} wrote output");
        assert!(!d.join(".out.ridemap").exists(), "{args:?} left a staging directory");
    }
    let r = ridemap_in(&d, &["map", "--config", "m.toml", "--out", "out"]);
    assert!(String::from_utf8_lossy(&r.stderr).contains("m.toml, line 2"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A report without figures says so instead of showing an empty section, and lists its
/// files; the summary's tables are there as in a full map.
#[test]
fn a_report_without_figures_says_so() {
    let d = scratch("formats", "report");
    let args =
        ["map", "--points", "3", "--runs", "2", "--duration", "12", "--formats", "report,csv"];
    ok(&ridemap_in(&d, &[&args[..], &["--out", "out"]].concat()));
    let want: BTreeSet<String> =
        ["map.csv", "report.html", "manifest.json", "files.json"].map(String::from).into();
    assert_eq!(files(&d.join("out")), want);
    let html = std::fs::read_to_string(d.join("out/report.html")).unwrap();
    assert!(html.contains("No figures: the <code>figures</code> format was not chosen"));
    assert!(!html.contains("<figure>"));
    assert!(html.contains("Position (k_s N/m, c_s N·s/m)"), "the summary's tables");
    assert!(html.contains("<li>csv: <code>map.csv</code></li>"), "the files");
    assert!(html.contains("<li>report: <code>report.html</code></li>"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Shards keep their configuration's formats for the merge; `merge --formats` chooses
/// others; either way the files are those of one run with the same formats.
#[test]
fn merge_writes_the_shards_formats_or_its_own() {
    let d = scratch("formats", "merge");
    let base = ["map", "--points", "3", "--runs", "2", "--duration", "12", "--formats", "csv,npy"];
    ok(&ridemap_in(&d, &[&base[..], &["--out", "whole"]].concat()));
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = format!("s{i}");
        ok(&ridemap_in(&d, &[&base[..], &["--shard", &shard, "--out", &out]].concat()));
    }
    ok(&ridemap_in(&d, &["merge", "s0", "s1", "--out", "merged"]));
    assert_eq!(files(&d.join("merged")), files(&d.join("whole")));
    for f in files(&d.join("whole")).iter().filter(|f| f.ends_with(".npy") || f.ends_with(".csv")) {
        let (a, b) = (
            std::fs::read(d.join("whole").join(f)).unwrap(),
            std::fs::read(d.join("merged").join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs");
    }
    ok(&ridemap_in(&d, &["merge", "s0", "s1", "--formats", "netcdf", "--out", "nc"]));
    let want: BTreeSet<String> = ["map.nc", "manifest.json", "files.json"].map(String::from).into();
    assert_eq!(files(&d.join("nc")), want);
    // Shards run with other formats are still one map: the merge writes the first's.
    let other = ["map", "--points", "3", "--runs", "2", "--duration", "12", "--formats", "npy"];
    ok(&ridemap_in(&d, &[&other[..], &["--shard", "1/2", "--out", "t1"]].concat()));
    ok(&ridemap_in(&d, &["merge", "s0", "t1", "--out", "mixed"]));
    assert_eq!(files(&d.join("mixed")), files(&d.join("whole")));
    let r = ridemap_in(&d, &["merge", "s0", "s1", "--formats", "xml", "--out", "bad"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("`formats` = xml"));
    assert!(!d.join("bad").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// A speed sweep writes the chosen formats in every speed's directory and, of its own
/// products, those of the formats chosen (sweep.csv and summary.md are the summary's).
#[test]
fn a_speed_sweep_honours_the_formats() {
    let d = scratch("formats", "sweep");
    let args = [
        "map",
        "--points",
        "3",
        "--runs",
        "2",
        "--duration",
        "12",
        "--road",
        "iso8608:C",
        "--speed",
        "30km/h,60km/h",
        "--controllers",
        "passive",
        "--formats",
        "csv",
        "--out",
        "out",
    ];
    ok(&ridemap_in(&d, &args));
    let want: BTreeSet<String> = [
        "files.json",
        "manifest.json",
        "speed-30kmh/manifest.json",
        "speed-30kmh/map.csv",
        "speed-60kmh/manifest.json",
        "speed-60kmh/map.csv",
    ]
    .map(String::from)
    .into();
    assert_eq!(files(&d.join("out")), want);
    std::fs::remove_dir_all(&d).unwrap();
}
