//! `ridemap map` end to end on a small grid.

use std::process::Command;

fn ridemap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap")).args(args).output().expect("run ridemap")
}

#[test]
fn small_map_writes_its_files_and_refuses_to_overwrite() {
    let dir = std::env::temp_dir().join(format!("ridemap-map-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let args = ["map", "--points", "3", "--runs", "2", "--duration", "12", "--out", out];
    let r = ridemap(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = std::fs::read_to_string(dir.join("map.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 3 * 9, "header + 3 controllers × 9 cells");
    let header: Vec<&str> = lines[0].split(',').collect();
    let mut want = vec!["controller", "k_s", "c_s"];
    let names = ["rms_h1", "roadhold", "roadhold_hz", "peak_hz", "ms_disp", "ms_acc"];
    let se: Vec<String> = names.iter().map(|n| format!("{n}_se")).collect();
    let ex: Vec<String> = names.iter().map(|n| format!("{n}_exact")).collect();
    for (n, s) in names.iter().zip(&se) {
        want.extend([*n, s.as_str()]);
    }
    want.extend(ex.iter().map(String::as_str));
    want.push("coherence");
    assert_eq!(header, want);
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    // Passive rows carry the exact value of the analytic solution at their cell.
    let first: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(first[0], "passive");
    let (ks, cs): (f64, f64) = (first[1].parse().unwrap(), first[2].parse().unwrap());
    let exact = ridemap_engine::model::QuarterCar::new(ks, cs).unwrap().rms_h1().unwrap();
    let col = header.iter().position(|h| *h == "rms_h1_exact").unwrap();
    assert_eq!(first[col].parse::<f64>().unwrap(), exact);
    for f in [
        "optimum.csv",
        "summary.md",
        "npy/passive_rms_h1.npy",
        "npy/k_s.npy",
        "figures/skyhook_roadhold_top.png",
        "figures/passive_rms_h1_reldiff_iso.svg",
        "figures/passive_roadhold_exact_vs_numerical.png",
    ] {
        assert!(dir.join(f).metadata().unwrap().len() > 0, "{f}");
    }
    // The .npy grid holds the CSV's numbers in (k_s, c_s) order.
    let npy = std::fs::read(dir.join("npy/passive_rms_h1_exact.npy")).unwrap();
    let arr = npyz::NpyFile::new(&npy[..]).unwrap();
    assert_eq!(arr.shape(), &[3, 3]);
    let v: Vec<f64> = arr.into_vec().unwrap();
    assert_eq!(v[0], exact);
    // map.nc (NetCDF-3 classic) holds every law's grids over (controller, k_s, c_s), the
    // same bits as the .npy files, with units.
    let mut nc = netcdf3::FileReader::open(dir.join("map.nc")).unwrap();
    assert_eq!(nc.version(), netcdf3::Version::Classic);
    let chars = nc.read_var_u8("controller").unwrap();
    let width = chars.len() / 3;
    let laws: Vec<String> = chars
        .chunks(width)
        .map(|c| String::from_utf8(c.iter().copied().take_while(|&b| b != 0).collect()).unwrap())
        .collect();
    assert_eq!(laws, ["passive", "skyhook", "groundhook"]);
    let cube = nc.read_var_f64("roadhold_se").unwrap();
    for (i, law) in laws.iter().enumerate() {
        let npy = std::fs::read(dir.join(format!("npy/{law}_roadhold_se.npy"))).unwrap();
        let want: Vec<f64> = npyz::NpyFile::new(&npy[..]).unwrap().into_vec().unwrap();
        assert_eq!(cube[i * 9..(i + 1) * 9], want[..], "{law}");
    }
    assert_eq!(nc.read_var_f64("rms_h1_exact").unwrap(), v);
    let (ds, _) = nc.close();
    for (dim, n) in [("controller", 3), ("k_s", 3), ("c_s", 3)] {
        assert_eq!(ds.dim_size(dim), Some(n), "{dim}");
    }
    for (var, unit) in [("rms_h1", "rad/s"), ("ms_acc_se", "rad/s⁵"), ("c_s", "N·s/m")] {
        assert_eq!(ds.get_var_attr_as_string(var, "units").as_deref(), Some(unit), "{var}");
    }
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("as % of the passive value") && summary.contains("Position"));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["config"]["points"], 3);
    assert_eq!(manifest["seed"], 1);

    let again = ridemap(&args);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(ridemap(&forced).status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_settings_exit_2_and_write_nothing() {
    let dir = std::env::temp_dir().join(format!("ridemap-map-bad-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    for (args, field) in [
        (vec!["--points", "1"], "`points` = 1"),
        (vec!["--runs", "1"], "`runs` = 1"),
        (vec!["--controllers", "passive,sky"], "`controllers` = sky"),
        (vec!["--duration", "-3"], "`duration` = -3"),
        (vec!["--variance-reduction", "magic"], "`variance_reduction` = magic"),
        (vec!["--dpi", "20"], "`dpi` = 20 is out of range: must be in [50, 600] dots per inch"),
        (vec!["--dpi", "1200"], "`dpi` = 1200"),
    ] {
        let mut a = vec!["map", "--out", out];
        a.extend(args.iter());
        let r = ridemap(&a);
        assert_eq!(r.status.code(), Some(2), "{a:?}");
        assert!(String::from_utf8_lossy(&r.stderr).contains(field), "{a:?}");
        assert!(!dir.exists(), "{a:?} left output behind");
    }
}
