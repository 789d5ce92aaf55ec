//! Issue 24's fault reproductions (items 5, 6, 7 and three of 12), each as the report gave
//! it: `--force` over a user's files, a merge into one of its own shards, a corrupted
//! checkpoint or shard unit, a resume with other settings, a truncated or missing unit,
//! and a disk that fills up mid-run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{ridemap_in, same_values, unit_files};

/// The small map.
const SMALL: [&str; 8] =
    ["--points", "5", "--runs", "2", "--duration", "20", "--controllers", "passive"];

fn scratch(name: &str) -> PathBuf {
    common::scratch("faults", name)
}

fn map_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["map", "--out", out];
    a.extend(SMALL);
    a.extend(extra);
    a
}

fn ok(dir: &Path, args: &[&str]) -> Output {
    let r = ridemap_in(dir, args);
    assert!(r.status.success(), "{args:?}: {}", String::from_utf8_lossy(&r.stderr));
    r
}

/// Exit code 2 with every one of `want` in the message; returns the message.
fn refused(dir: &Path, args: &[&str], want: &[&str]) -> String {
    let r = ridemap_in(dir, args);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: `{w}` not in {err}");
    }
    err
}

/// Every file below `dir` with its bytes, relative paths sorted.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().display().to_string();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Changes one digit of the first stored value (cell 0's rms_h1) of the unit at `path`, as
/// the issue did by hand: the JSON stays valid, the number is another.
fn change_one_digit(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let at = text.find("\"value\":").unwrap() + "\"value\":".len() + 4;
    let d = text.as_bytes()[at];
    assert!(d.is_ascii_digit(), "{}", &text[at - 12..at + 4]);
    let mut bytes = text.into_bytes();
    bytes[at] = b'0' + (d - b'0' + 1) % 10;
    std::fs::write(path, bytes).unwrap();
}

/// Item 5: `--force` deleted a user's files inside an earlier output (and a plain directory
/// holding a copied manifest.json). Now it replaces only an untouched output: anything else
/// in it is refused, named, and kept.
#[test]
fn force_replaces_only_an_untouched_output() {
    let d = scratch("force");
    ok(&d, &map_args("o", &[]));
    let o = d.join("o");
    std::fs::write(o.join("SENTINEL"), "keep\n").unwrap();
    std::fs::create_dir(o.join("mydata")).unwrap();
    std::fs::write(o.join("mydata/thesis.tex"), "k\n").unwrap();
    let before = contents(&o);
    let err = refused(&d, &map_args("o", &["--force"]), &["`out`", "SENTINEL", "mydata"]);
    assert!(!err.contains("cells,"), "refused before any work: {err}");
    assert_eq!(contents(&o), before, "nothing of the old output or the user's touched");
    // One of the two removed: the other is still named.
    std::fs::remove_file(o.join("SENTINEL")).unwrap();
    let err = refused(&d, &map_args("o", &["--force"]), &["mydata"]);
    assert!(!err.contains("SENTINEL"), "{err}");
    // A file of the output edited is the user's too.
    std::fs::remove_dir_all(o.join("mydata")).unwrap();
    let summary = std::fs::read(o.join("summary.md")).unwrap();
    std::fs::write(o.join("summary.md"), [&summary[..], b"my notes\n"].concat()).unwrap();
    refused(&d, &map_args("o", &["--force"]), &["summary.md", "changed"]);
    // Untouched again (the file as ridemap wrote it): replaced.
    std::fs::write(o.join("summary.md"), &summary).unwrap();
    ok(&d, &map_args("o", &["--force", "--seed", "3"]));
    assert_ne!(contents(&o), before);
    // A files ridemap wrote and the user then deleted is no loss: still an output.
    std::fs::remove_file(o.join("map.nc")).unwrap();
    ok(&d, &map_args("o", &["--force"]));
    assert!(o.join("map.nc").exists());

    // A plain directory with a copied manifest.json is not an output, with or without
    // other files in it.
    let p = d.join("p");
    std::fs::create_dir(&p).unwrap();
    std::fs::copy(o.join("manifest.json"), p.join("manifest.json")).unwrap();
    refused(&d, &map_args("p", &["--force"]), &["`out`", "not a ridemap output"]);
    std::fs::write(p.join("notes.txt"), "mine").unwrap();
    refused(&d, &map_args("p", &["--force"]), &["`out`"]);
    assert_eq!(std::fs::read_to_string(p.join("notes.txt")).unwrap(), "mine");
    assert!(p.join("manifest.json").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 5 for the other commands that write through the same target: `bounds` (whose
/// output `--force` could not replace at all, having no manifest) and `merge`.
#[test]
fn force_is_the_same_for_bounds_and_merge() {
    let d = scratch("force-other");
    let bounds = [
        "bounds",
        "--ks",
        "20000",
        "--cs",
        "2000",
        "--runs",
        "2",
        "--duration",
        "20",
        "--floors",
        "0.25,0.5,2",
        "--ceilings",
        "1.5,2,2",
        "--out",
        "b",
    ];
    ok(&d, &bounds);
    ok(&d, &[&bounds[..], &["--force"]].concat());
    std::fs::write(d.join("b/notes.txt"), "mine").unwrap();
    refused(&d, &[&bounds[..], &["--force"]].concat(), &["notes.txt"]);
    assert_eq!(std::fs::read_to_string(d.join("b/notes.txt")).unwrap(), "mine");

    ok(&d, &map_args("s0", &["--shard", "0/1"]));
    ok(&d, &["merge", "s0", "--out", "m"]);
    ok(&d, &["merge", "s0", "--out", "m", "--force"]);
    std::fs::write(d.join("m/notes.txt"), "mine").unwrap();
    refused(&d, &["merge", "s0", "--out", "m", "--force"], &["notes.txt"]);
    assert_eq!(std::fs::read_to_string(d.join("m/notes.txt")).unwrap(), "mine");
    // A shard's output (a re-run of a job array's task) is replaced as any other.
    ok(&d, &map_args("s0", &["--shard", "0/1", "--force"]));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 5, during the run: a file put into the old output while a `--force` run computes is
/// seen just before the exchange; the run is refused then, the old output and the file are
/// kept, and so are the checkpoints, which a `--resume` finishes from once the file is
/// moved out.
#[test]
fn a_file_added_during_a_force_run_is_kept() {
    let d = scratch("force-during");
    ok(&d, &map_args("o", &[]));
    let old = contents(&d.join("o"));
    let args = ["--points", "12", "--runs", "3", "--duration", "120", "--seed", "5"];
    let run = [&["map", "--out", "o", "--force"][..], &args].concat();
    let child = Command::new(env!("CARGO_BIN_EXE_ridemap"))
        .current_dir(&d)
        .args(&run)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let units = d.join(".o.ridemap/units");
    let t0 = Instant::now();
    while unit_files(&units).is_empty() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::fs::write(d.join("o/notes.txt"), "mine").unwrap();
    let r = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("notes.txt") && err.contains("--resume"), "{err}");
    assert_eq!(std::fs::read_to_string(d.join("o/notes.txt")).unwrap(), "mine");
    std::fs::remove_file(d.join("o/notes.txt")).unwrap();
    assert_eq!(contents(&d.join("o")), old, "the old output untouched");
    let n = unit_files(&units).len();
    assert!(n > 0, "the checkpoints kept");
    let r = ok(&d, &[&run[..], &["--resume"]].concat());
    assert!(String::from_utf8_lossy(&r.stderr).contains(&format!("resuming, {n} of {n}")));
    ok(&d, &[&["map", "--out", "one"][..], &args].concat());
    same_values(&d.join("one"), &d.join("o"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 6: `merge s0 s1 s2 --out s1 --force` replaced one of its own shards. Now an output
/// that is an input, inside one or holding one is refused, however it is spelled.
#[test]
fn merge_refuses_an_output_among_its_inputs() {
    let d = scratch("merge-self");
    std::fs::create_dir(d.join("all")).unwrap();
    let shards: Vec<String> = (0..3).map(|i| format!("all/s{i}")).collect();
    for (i, s) in shards.iter().enumerate() {
        ok(&d, &map_args(s, &["--shard", &format!("{i}/3")]));
    }
    let before = contents(&d.join("all"));
    let (s0, s1, s2) = (shards[0].as_str(), shards[1].as_str(), shards[2].as_str());
    for out in ["all/s1", "all/s1/", "./all/../all/s1", "all/s1/merged", "all"] {
        let err = refused(&d, &["merge", s0, s1, s2, "--out", out, "--force"], &["`out`"]);
        assert!(err.contains("shard") && err.contains("all/s1") || out == "all", "{out}: {err}");
    }
    assert_eq!(contents(&d.join("all")), before, "the shards untouched");
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        1,
        "nothing left beside them: {:?}",
        std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect::<Vec<_>>()
    );
    ok(&d, &["merge", s0, s1, s2, "--out", "merged"]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 7: a map killed with -9, one digit of a checkpoint changed, then resumed: exit 0
/// with a wrong rms_h1. Now the damaged checkpoint is named, discarded and computed again,
/// and the output is the same bits as one uninterrupted run.
#[test]
fn a_damaged_checkpoint_is_recomputed_on_resume() {
    let d = scratch("resume-tampered");
    let args = ["--points", "12", "--runs", "3", "--duration", "120", "--seed", "5"];
    ok(&d, &[&["map", "--out", "one"][..], &args].concat());
    let units = common::killed_map(&d, "res", &args, 2);
    let done = unit_files(&units);
    assert!(done.len() >= 2, "{} units checkpointed", done.len());
    change_one_digit(&done[0]);
    let name = done[0].file_name().unwrap().to_string_lossy().into_owned();
    let r = ridemap_in(&d, &[&["map", "--out", "res", "--resume"][..], &args].concat());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("warning") && err.contains(&name), "the damaged file named: {err}");
    let kept = done.len() - 1;
    assert!(err.contains(&format!("resuming, {kept} of")), "{err}");
    same_values(&d.join("one"), &d.join("res"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 7 and 12: `merge` accepted a tampered unit (exit 0, wrong values), and of a
/// truncated one said only that units were missing. Now a tampered, truncated, missing or
/// foreign unit is refused with exit 2 naming the shard and the file.
#[test]
fn merge_refuses_a_damaged_unit_naming_shard_and_file() {
    let d = scratch("merge-tampered");
    ok(&d, &map_args("one", &[]));
    for i in 0..2 {
        ok(&d, &map_args(&format!("s{i}"), &["--shard", &format!("{i}/2")]));
    }
    ok(&d, &map_args("other", &["--shard", "1/2", "--seed", "9"]));
    let file = unit_files(&d.join("s1/units"))[0].clone();
    let name = file.file_name().unwrap().to_string_lossy().into_owned();
    let good = std::fs::read(&file).unwrap();
    let merge = ["merge", "s0", "s1", "--out", "m"];

    change_one_digit(&file);
    refused(&d, &merge, &["s1", &name, "checksum"]);
    assert!(!d.join("m").exists());

    std::fs::write(&file, &good[..good.len() / 2]).unwrap();
    refused(&d, &merge, &["s1", &name]);

    std::fs::remove_file(&file).unwrap();
    refused(&d, &merge, &["s1", &name, "missing"]);

    // A unit of another configuration (its own checksum right) in its place.
    std::fs::copy(d.join("other/units").join(&name), &file).unwrap();
    refused(&d, &merge, &["s1", &name]);

    std::fs::write(&file, &good).unwrap();
    ok(&d, &merge);
    same_values(&d.join("one"), &d.join("m"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 12: a resume with other settings said "resuming, 0 of N" and silently threw the
/// finished units away. Now it is refused (exit 2), saying why and how to start afresh,
/// and the checkpoints are kept for a resume with the right settings.
#[test]
fn resume_with_other_settings_is_refused() {
    let d = scratch("resume-other");
    ok(&d, &map_args("one", &["--seed", "4"]));
    // A killed run's staging directory: its checkpoints (a whole shard's units, here).
    ok(&d, &map_args("s", &["--shard", "0/1", "--seed", "4"]));
    let units = d.join(".res.ridemap/units");
    std::fs::create_dir_all(&units).unwrap();
    for f in unit_files(&d.join("s/units")) {
        std::fs::copy(&f, units.join(f.file_name().unwrap())).unwrap();
    }
    let n = unit_files(&units).len();
    let before = contents(&units);
    refused(
        &d,
        &map_args("res", &["--resume", "--seed", "5"]),
        &["another configuration", "without --resume"],
    );
    assert_eq!(contents(&units), before, "the checkpoints kept");
    assert!(!d.join("res").exists());
    let r = ok(&d, &map_args("res", &["--resume", "--seed", "4"]));
    assert!(String::from_utf8_lossy(&r.stderr).contains(&format!("resuming, {n} of {n}")));
    same_values(&d.join("one"), &d.join("res"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Item 12: a disk that filled up removed every checkpoint, so `--resume` could not
/// continue once space was freed. A tmpfs of 200 kB holds the checkpoints (25 kB) but not
/// the products (about 3 MB): the run fails, the checkpoints stay, and after the file
/// system is grown `--resume` finishes from them with the same bits as one run.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_keeps_the_checkpoints() {
    let d = scratch("full");
    let m = d.join("m");
    std::fs::create_dir(&m).unwrap();
    let mount =
        Command::new("mount").args(["-t", "tmpfs", "-o", "size=200k", "tmpfs"]).arg(&m).output();
    if !mount.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: cannot mount a tmpfs here (needs root): {mount:?}");
        std::fs::remove_dir_all(&d).unwrap();
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(self.0).status();
        }
    }
    let _unmount = Unmount(&m);
    ok(&d, &map_args("one", &[]));
    let r = ridemap_in(&m, &map_args("out", &[]));
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left") && err.contains("--resume"), "{err}");
    assert!(!m.join("out").exists(), "no partial output");
    let units = unit_files(&m.join(".out.ridemap/units"));
    assert_eq!(units.len(), 2, "the checkpoints kept: {err}");
    let grown = Command::new("mount").args(["-o", "remount,size=16m"]).arg(&m).status().unwrap();
    assert!(grown.success());
    let r = ok(&m, &map_args("out", &["--resume"]));
    assert!(String::from_utf8_lossy(&r.stderr).contains("resuming, 2 of 2"));
    same_values(&d.join("one"), &m.join("out"));
    assert!(!m.join(".out.ridemap").exists(), "staging removed");
    drop(_unmount);
    std::fs::remove_dir_all(&d).unwrap();
}
