//! Checkpoint, resume and shards (issue 11): a map killed with -9 and resumed, and a map
//! split into 1, 3 and 7 shards run as separate processes and merged, both write what one
//! uninterrupted run writes, byte for byte (map.csv, optimum.csv, npy).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;
use common::{ridemap_in, same_values};

fn scratch(name: &str) -> PathBuf {
    common::scratch("scale", name)
}

fn run(dir: &Path, args: &[&str]) {
    let r = ridemap_in(dir, args);
    assert!(r.status.success(), "{args:?}: {}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn killed_and_resumed_equals_one_run() {
    let d = scratch("resume");
    let args = ["--points", "12", "--runs", "3", "--duration", "120", "--seed", "5"];
    run(&d, &[&["map", "--out", "one"][..], &args].concat());
    // Kill it once some work units are checkpointed and before it is done.
    let units = common::killed_map(&d, "res", &args, 2);
    let done = std::fs::read_dir(&units).unwrap().count();
    assert!(done >= 2, "{done} units checkpointed");
    let r = ridemap_in(&d, &[&["map", "--out", "res", "--resume"][..], &args].concat());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("resuming,") && !err.contains("resuming, 0 of"), "{err}");
    same_values(&d.join("one"), &d.join("res"));
    assert!(!d.join(".res.ridemap").exists(), "staging removed");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn shards_merged_equal_one_run() {
    let d = scratch("shards");
    let args = [
        "--points",
        "9",
        "--runs",
        "3",
        "--duration",
        "30",
        "--seed",
        "2",
        "--variance-reduction",
        "control-variate",
        "--law-duration",
        "groundhook=40",
    ];
    run(&d, &[&["map", "--out", "one"][..], &args].concat());
    for n in [1usize, 3, 7] {
        let dirs: Vec<String> = (0..n).map(|i| format!("n{n}-s{i}")).collect();
        // Separate processes, as a job array runs them.
        let children: Vec<_> = dirs
            .iter()
            .enumerate()
            .map(|(i, out)| {
                let shard = format!("{i}/{n}");
                Command::new(env!("CARGO_BIN_EXE_ridemap"))
                    .current_dir(&d)
                    .args(
                        [&["map", "--out", out, "--shard", &shard, "--threads", "1"][..], &args]
                            .concat(),
                    )
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let merged = format!("n{n}-merged");
        let mut merge = vec!["merge", "--out", merged.as_str()];
        merge.extend(dirs.iter().rev().map(String::as_str));
        run(&d, &merge);
        same_values(&d.join("one"), &d.join(&merged));
    }
    // A split with a shard missing, or shards of another configuration, is refused.
    let r = ridemap_in(&d, &["merge", "--out", "bad", "n3-s0", "n3-s2"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("shard 1 is given 0 times"));
    let r = ridemap_in(&d, &["merge", "--out", "bad", "n3-s0", "n3-s1", "n7-s2"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(!d.join("bad").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// `deploy/slurm-map.sh` as a job array would run it (each task with its
/// SLURM_ARRAY_TASK_ID, an `sbatch` that records the merge it is asked to submit), then that
/// merge: the same products as one run.
#[cfg(unix)]
#[test]
fn the_slurm_script_shards_and_merges() {
    let d = scratch("slurm");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../deploy/slurm-map.sh");
    let bin = d.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, "#!/bin/sh\nfor a in \"$@\"; do case \"$a\" in --wrap=*) echo \"${a#--wrap=}\" >> \"$SBATCH_LOG\";; esac; done\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&sbatch, std::fs::Permissions::from_mode(0o755)).unwrap();
    let args = "--points 5 --runs 2 --duration 20 --seed 9";
    run(&d, &[&["map", "--out", "one"][..], &args.split(' ').collect::<Vec<_>>()].concat());
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    for i in 0..3 {
        let o = Command::new("bash")
            .arg(&script)
            .current_dir(&d)
            .env("PATH", &path)
            .env("RIDEMAP", env!("CARGO_BIN_EXE_ridemap"))
            .env("SHARDS", "3")
            .env("MAP_ARGS", args)
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_JOB_ID", "42")
            .env("SLURM_CPUS_PER_TASK", "1")
            .env("SBATCH_LOG", d.join("sbatch.log"))
            .output()
            .unwrap();
        assert!(o.status.success(), "task {i}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let merge = std::fs::read_to_string(d.join("sbatch.log")).unwrap();
    assert_eq!(merge.lines().count(), 1, "one merge submitted: {merge}");
    let o = Command::new("bash")
        .arg("-c")
        .arg(merge.trim())
        .current_dir(&d)
        .env("PATH", &path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let merge_bin = merge.split_whitespace().next().unwrap().to_string();
    assert_eq!(merge_bin, env!("CARGO_BIN_EXE_ridemap"));
    same_values(&d.join("one"), &d.join("ridemap-out"));
    std::fs::remove_dir_all(&d).unwrap();
}
