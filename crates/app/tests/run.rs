//! The app's runs as library calls: what an observer is told (the progress adds up to the
//! total announced, the messages come as notes and warnings, in order) and a map made of
//! two shards merged is the map of one run, file for file.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use ridemap_app::map::MapConfig;
use ridemap_app::memory::Memory;
use ridemap_app::run::{MapRun, Message, Observer, Written, merge, run_map};
use ridemap_engine::Parallelism;
use ridemap_engine::control::Control;

/// Records what a run tells it.
#[derive(Debug, Default)]
struct Record {
    begun: AtomicU64,
    ended: AtomicU64,
    total: AtomicU64,
    done: AtomicU64,
    messages: Mutex<Vec<Message>>,
}

impl Observer for Record {
    fn begin(&self) {
        self.begun.fetch_add(1, Ordering::Relaxed);
    }
    fn total(&self, lane_steps: u64) {
        self.total.fetch_add(lane_steps, Ordering::Relaxed);
    }
    fn advance(&self, lane_steps: u64) {
        self.done.fetch_add(lane_steps, Ordering::Relaxed);
    }
    fn end(&self) {
        self.ended.fetch_add(1, Ordering::Relaxed);
    }
    fn message(&self, message: Message) {
        self.messages.lock().unwrap().push(message);
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ridemap-app-run-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn small(out: &Path) -> MapConfig {
    let mut cfg =
        MapConfig { points: 3, runs: 2, out: out.display().to_string(), ..Default::default() };
    cfg.set_every_duration(12.0);
    cfg
}

fn memory() -> Memory {
    Memory::from_flag(None).unwrap()
}

#[test]
fn a_map_tells_its_observer_its_progress_and_messages() {
    let dir = scratch("map");
    let cfg =
        MapConfig { refine: true, controllers: vec![Control::Passive], ..small(&dir.join("m")) };
    let seen = Record::default();
    let written =
        run_map(&cfg, &MapRun::default(), Parallelism::Threads(2), memory(), &seen).unwrap();
    let Written::Map { out, files, .. } = written else { panic!("one map: {written:?}") };
    assert_eq!(out, dir.join("m"));
    assert!(files.iter().all(|f| f.starts_with(&out) && f.exists()), "{files:?}");
    assert!(files.iter().any(|f| f.ends_with("map.csv")));
    assert!(files.iter().any(|f| f.ends_with("figures/pareto.png")), "the figures feature is on");
    assert_eq!(seen.begun.load(Ordering::Relaxed), 1);
    assert_eq!(seen.ended.load(Ordering::Relaxed), 1);
    let total = seen.total.load(Ordering::Relaxed);
    assert!(total > 0);
    assert_eq!(seen.done.load(Ordering::Relaxed), total, "the progress adds up to the total");
    let messages = seen.messages.lock().unwrap().clone();
    let notes: Vec<&str> = messages
        .iter()
        .filter_map(|m| match m {
            Message::Note(t) => Some(t.as_str()),
            Message::Warning(_) => None,
        })
        .collect();
    assert_eq!(notes.len(), 3, "{messages:?}");
    assert!(
        notes[0].starts_with("3 × 3 cells, 2 runs, passive (12 s per run), euler"),
        "{notes:?}"
    );
    assert_eq!(notes[1], "refining every law's optima by simulation (--refine)");
    assert_eq!(notes[2], "refining every law's Pareto front by simulation (--refine)");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_shards_merged_are_the_map_of_one_run() {
    let dir = scratch("shards");
    let quiet = ridemap_app::run::Quiet;
    let whole = small(&dir.join("whole"));
    run_map(&whole, &MapRun::default(), Parallelism::Threads(2), memory(), &quiet).unwrap();
    let mut shards = Vec::new();
    for i in 0..2 {
        let out = dir.join(format!("shard-{i}"));
        let run = MapRun { shard: Some(format!("{i}/2")), ..Default::default() };
        let written = run_map(&small(&out), &run, Parallelism::Threads(1), memory(), &quiet);
        match written.unwrap() {
            Written::Shard { out: o, index, count, units } => {
                assert_eq!((o, index, count), (out.clone(), i, 2));
                assert!(units > 0);
            }
            w => panic!("a shard: {w:?}"),
        }
        shards.push(out);
    }
    let merged_out = dir.join("merged");
    let merged = merge(
        &shards,
        &merged_out.display().to_string(),
        false,
        None,
        Parallelism::Threads(2),
        &quiet,
    )
    .unwrap();
    assert_eq!(merged.shards, 2);
    assert_eq!(merged.out, merged_out);
    for name in ["map.csv", "optimum.csv", "pareto.csv"] {
        let a = std::fs::read(dir.join("whole").join(name)).unwrap();
        let b = std::fs::read(merged_out.join(name)).unwrap();
        assert!(a == b, "{name} differs between the whole map and the merged shards");
    }
    // A bad shard is an input error naming the setting, before any work.
    let bad = MapRun { shard: Some("2/2".into()), ..Default::default() };
    let e = run_map(&small(&dir.join("bad")), &bad, Parallelism::Threads(1), memory(), &quiet)
        .unwrap_err();
    assert!(e.is_input_error());
    assert!(e.to_string().contains("shard"), "{e}");
    assert!(!dir.join("bad").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
