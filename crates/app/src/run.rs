//! A map's runs, orchestrated once for every front end: install the parallelism, plan the
//! work units, run them (checkpointing each), assemble the map and write its products —
//! for one map ([`run_map`]), a speed sweep (a map with several speeds), a resumed run,
//! a shard, and a merge of shards ([`merge`]).
//!
//! What the user is shown goes through an [`Observer`] given by the caller: the progress
//! of the computing in lane-steps and the run's messages as [`Message`]s. The app never
//! prints; the command line draws a progress bar and writes the messages to stderr,
//! another front end may ignore them ([`Quiet`]).

use std::path::{Path, PathBuf};

use ridemap_engine::map::{MapPlan, UnitId, UnitResult};
use ridemap_engine::{Parallelism, SimError, invalid};
use serde_json::json;

use crate::format::sig;
use crate::map::{self, MapConfig, MapProduct, Provenance};
use crate::memory::Memory;
use crate::say::transient_text;
use crate::target::{self, Target};
use crate::units;

/// A message of a run for the user, in the order the run comes to it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Message {
    /// What the run is doing (the map's size, a resumption, a refinement): the command
    /// line writes it as `ridemap map: <text>`.
    Note(String),
    /// Something about the results or the checkpoints the user should know: the command
    /// line writes it as `warning: <text>`.
    Warning(String),
}

/// What a run tells its front end as it goes. Progress comes from the worker threads.
pub trait Observer: Sync {
    /// A computation starts; its size comes with [`Observer::total`].
    fn begin(&self);
    /// The computation's size: `lane_steps` to do.
    fn total(&self, lane_steps: u64);
    /// `lane_steps` more done.
    fn advance(&self, lane_steps: u64);
    /// The computation is over (done or failed).
    fn end(&self);
    /// A message for the user.
    fn message(&self, message: Message);
}

/// An observer that shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Observer for Quiet {
    fn begin(&self) {}
    fn total(&self, _: u64) {}
    fn advance(&self, _: u64) {}
    fn end(&self) {}
    fn message(&self, _: Message) {}
}

/// How a map is run, besides its settings.
#[derive(Debug, Clone, Default)]
pub struct MapRun {
    /// Replace an existing output directory (only an untouched ridemap output).
    pub force: bool,
    /// Continue from the checkpoints a stopped run left in the output directory.
    pub resume: bool,
    /// Compute only one shard of the work units: `I/N`, or `auto/N` (I from Slurm's
    /// `SLURM_ARRAY_TASK_ID` or Kubernetes' `JOB_COMPLETION_INDEX`), as the user wrote it.
    pub shard: Option<String>,
}

/// What a map run wrote.
#[derive(Debug, Clone, PartialEq)]
pub enum Written {
    /// One map: its files (paths under `out`) and the computing's seconds.
    Map { out: PathBuf, files: Vec<PathBuf>, seconds: f64 },
    /// A speed sweep: its files (relative to `out`), the number of speeds and the seconds
    /// of the whole sweep.
    Sweep { out: PathBuf, files: Vec<String>, speeds: usize, seconds: f64 },
    /// One shard: its index and count and the number of its work units, in `out`.
    Shard { out: PathBuf, index: usize, count: usize, units: usize },
}

/// What a merge wrote: the map of `shards` shards, its files (paths under `out`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Merged {
    pub out: PathBuf,
    pub shards: usize,
    pub files: Vec<PathBuf>,
}

/// The map (or speed sweep) of `cfg`, run as `run` says on `parallelism`, within `memory`,
/// its products written to `cfg.out`.
///
/// # Errors
/// An input error naming the setting (settings, shard, resume, output directory, memory),
/// or the engine's or the writers' error; the checkpoints a failed run has finished are
/// kept, and the error says so.
pub fn run_map(
    cfg: &MapConfig,
    run: &MapRun,
    parallelism: Parallelism,
    memory: Memory,
    observer: &dyn Observer,
) -> Result<Written, SimError> {
    if cfg.is_sweep() {
        return run_sweep(cfg, run, parallelism, memory, observer);
    }
    let spec = cfg.to_spec(parallelism)?;
    memory.check(spec.memory_bytes()?)?;
    let shard = run.shard.as_deref().map(parse_shard).transpose()?;
    let out = PathBuf::from(&cfg.out);
    let target = Target::prepare(&out, run.force, run.resume)?;
    let laws: Vec<String> =
        spec.laws.iter().map(|r| format!("{} ({} s per run)", r.law, r.duration)).collect();
    observer.message(Message::Note(format!(
        "{} × {} cells, {} runs, {}, {} at dt = {} s",
        cfg.points,
        cfg.points,
        cfg.runs,
        laws.join(", "),
        cfg.integrator,
        cfg.dt
    )));
    observer.begin();
    let started = Provenance::now(&spec);
    let t0 = std::time::Instant::now();
    let computed = spec.parallelism.install(|| {
        let plan = MapPlan::new(&spec)?;
        let fingerprint = plan.fingerprint();
        let wanted = match shard {
            Some((i, n)) => units::shard_units(&plan, i, n),
            None => plan.units(),
        };
        let done: Vec<UnitResult> = if run.resume {
            resumed(&target.units(), &plan, observer)?
                .into_iter()
                .filter(|u| wanted.contains(&u.id))
                .collect()
        } else {
            Vec::new()
        };
        let todo: Vec<UnitId> =
            wanted.iter().filter(|id| !done.iter().any(|d| d.id == **id)).copied().collect();
        if run.resume {
            observer.message(Message::Note(format!(
                "resuming, {} of {} work units already done{}",
                done.len(),
                wanted.len(),
                if done.is_empty() {
                    " (no usable checkpoints of an earlier run: starting afresh)"
                } else {
                    ""
                }
            )));
        }
        observer.total(plan.lane_steps(&todo));
        let (dir, failed) = (target.units(), std::sync::Mutex::new(None));
        let results = plan
            .run_units(&todo, &|n| observer.advance(n), &|u| {
                if let Err(e) = units::save(&dir, fingerprint, u) {
                    failed.lock().expect("not poisoned").get_or_insert(e);
                }
            })
            .map_err(|e| kept(e, &dir))?;
        if let Some(e) = failed.into_inner().expect("not poisoned") {
            return Err(kept(e, &dir));
        }
        Ok((plan, done, results, wanted))
    });
    observer.end();
    let (plan, mut done, results, wanted) = computed??;
    done.extend(results);
    let provenance = started.with_fingerprint(plan.fingerprint());
    let units_dir = target.units();
    if let Some((index, count)) = shard {
        return write_shard(target, cfg, &plan, index, count, &wanted, &provenance)
            .map_err(|e| kept(e, &units_dir));
    }
    let result = spec.parallelism.install(|| plan.assemble(done, t0.elapsed().as_secs_f64()))??;
    for m in &result.maps {
        if let Some(t) = &m.transient {
            observer.message(Message::Warning(format!(
                "{}: {}",
                m.control,
                transient_text(t, m.duration)
            )));
        }
    }
    let files = MapProduct::new(&result, cfg, &provenance, observer)
        .and_then(|product| map::write(&product, target))
        .map_err(|e| kept(e, &units_dir))?;
    Ok(Written::Map { out, files, seconds: result.seconds })
}

/// A map over several speeds: one map per speed into its own directory of the target,
/// from the same seeds, and each law's optimum against speed beside them; the target is
/// put in place once, with everything.
fn run_sweep(
    cfg: &MapConfig,
    run: &MapRun,
    parallelism: Parallelism,
    memory: Memory,
    observer: &dyn Observer,
) -> Result<Written, SimError> {
    if run.resume || run.shard.is_some() {
        return Err(invalid(
            if run.resume { "resume" } else { "shard" },
            run.shard.clone().unwrap_or_else(|| "true".into()),
            "applies to one map: run a speed sweep's speeds one at a time (--speed V) to \
             resume or shard them",
        ));
    }
    let speeds = cfg.speeds()?;
    let mut specs = Vec::with_capacity(speeds.len());
    for i in 0..speeds.len() {
        let spec = cfg.to_spec_at(parallelism, i)?;
        memory.check(spec.memory_bytes()?)?;
        specs.push(spec);
    }
    let out = PathBuf::from(&cfg.out);
    let target = Target::prepare(&out, run.force, false)?;
    let product = target.product();
    let t0 = std::time::Instant::now();
    let mut maps = Vec::with_capacity(specs.len());
    let mut files = Vec::new();
    for (spec, (mps, label)) in specs.iter().zip(&speeds) {
        observer.message(Message::Note(format!(
            "{} at {label} ({} m/s): {} × {} cells, {} runs, {}",
            spec.road.name(),
            sig(*mps, 4),
            cfg.points,
            cfg.points,
            cfg.runs,
            spec.laws
                .iter()
                .map(|r| format!("{} ({} s per run)", r.law, r.duration))
                .collect::<Vec<_>>()
                .join(", ")
        )));
        let started = Provenance::now(spec);
        let t = std::time::Instant::now();
        observer.begin();
        let result = spec.parallelism.install(|| {
            let plan = MapPlan::new(spec)?;
            let units = plan.units();
            observer.total(plan.lane_steps(&units));
            let results = plan.run_units(&units, &|n| observer.advance(n), &|_| {})?;
            let provenance = started.with_fingerprint(plan.fingerprint());
            plan.assemble(results, t.elapsed().as_secs_f64()).map(|r| (r, provenance))
        })?;
        observer.end();
        let (result, provenance) = result?;
        for m in &result.maps {
            if let Some(tr) = &m.transient {
                observer.message(Message::Warning(format!(
                    "{label}: {}: {}",
                    m.control,
                    transient_text(tr, m.duration)
                )));
            }
        }
        let dir = format!("speed-{}", label.replace(['/', '.'], "_"));
        let one = MapConfig {
            road: map::RoadConfig {
                speed: Some(map::Speeds::One(map::SpeedText::Mps(*mps))),
                ..cfg.road.clone()
            },
            ..cfg.clone()
        };
        let sub = product.join(&dir);
        std::fs::create_dir_all(&sub)
            .map_err(|e| SimError::Io(format!("could not create {}: {e}", sub.display())))?;
        // The speed's product, written; its optima kept for the sweep's own tables.
        let optima = {
            let product = MapProduct::new(&result, &one, &provenance, observer)?;
            for f in map::write_all(&product, &sub)? {
                files.push(format!("{dir}/{f}"));
            }
            match product.analysis {
                Some(a) => a.optima,
                None => ridemap_engine::optima::optima(&result),
            }
        };
        maps.push(map::sweep::SpeedMap { mps: *mps, label: label.clone(), dir, result, optima });
    }
    let provenance = Provenance::now(&specs[0]);
    files.extend(map::sweep::write_sweep(&maps, cfg, &provenance, &product)?);
    target.commit()?;
    Ok(Written::Sweep { out, files, speeds: maps.len(), seconds: t0.elapsed().as_secs_f64() })
}

/// Puts the shards in `dirs` (`map --shard I/N`) together into `out` (replaced with
/// `force`): checks that they are one split of one configuration, complete, assembles the
/// map and writes what one run of the map would, bit for bit: its product is computed once,
/// here (the shards hold cells only). It writes the formats of the shards' configuration
/// (`map --formats … --shard I/N`; the first shard's, where they were run with different
/// ones), or `formats` where given (`merge --formats`).
///
/// # Errors
/// An input error naming the shard (another configuration or version, one missing or
/// given twice, a work unit damaged or missing) or the output directory (not apart from
/// the shards); the writers' error.
pub fn merge(
    dirs: &[PathBuf],
    out: &str,
    force: bool,
    formats: Option<&[String]>,
    parallelism: Parallelism,
    observer: &dyn Observer,
) -> Result<Merged, SimError> {
    let shards: Vec<units::Shard> =
        dirs.iter().map(|d| units::read_shard(d)).collect::<Result<_, _>>()?;
    let first = &shards[0];
    for s in &shards[1..] {
        if s.fingerprint != first.fingerprint
            || without_formats(&s.config) != without_formats(&first.config)
            || s.count != first.count
        {
            return Err(invalid(
                "shard",
                s.dir.display(),
                format!(
                    "a shard of the same map as {} (its configuration differs)",
                    first.dir.display()
                ),
            ));
        }
    }
    let n = first.count;
    for i in 0..n {
        let with: Vec<&units::Shard> = shards.iter().filter(|s| s.index == i).collect();
        if with.len() != 1 {
            return Err(invalid(
                "shards",
                format!("{} directories", shards.len()),
                format!("each of the {n} shards once (shard {i} is given {} times)", with.len()),
            ));
        }
    }
    let mut cfg: MapConfig = serde_json::from_value(first.config.clone()).map_err(|e| {
        invalid("shard", first.dir.display(), format!("a readable configuration ({e})"))
    })?;
    cfg.out = out.to_string();
    if let Some(f) = formats {
        cfg.formats = Some(f.to_vec());
    }
    let spec = cfg.to_spec(parallelism)?;
    let out = PathBuf::from(out);
    apart_from_shards(&out, &shards)?;
    let target = Target::prepare(&out, force, false)?;
    let t0 = std::time::Instant::now();
    let result = spec.parallelism.install(|| {
        let plan = MapPlan::new(&spec)?;
        if format!("{:016x}", plan.fingerprint()) != first.fingerprint {
            return Err(invalid(
                "shard",
                first.dir.display(),
                "a shard made by this version of ridemap (its fingerprint differs)",
            ));
        }
        let mut all: Vec<UnitResult> = Vec::new();
        for s in &shards {
            all.extend(shard_units_checked(s, &plan)?);
        }
        let provenance = Provenance::now(&spec).with_fingerprint(plan.fingerprint());
        plan.assemble(all, t0.elapsed().as_secs_f64()).map(|r| (r, provenance))
    })?;
    let (result, provenance) = result?;
    let product = MapProduct::new(&result, &cfg, &provenance, observer)?;
    let files = map::write(&product, target)?;
    Ok(Merged { out, shards: n, files })
}

/// A shard's configuration less its `formats`: which files a shard's run would have
/// written changes no number, so shards run with other `--formats` are one map.
fn without_formats(config: &serde_json::Value) -> serde_json::Value {
    let mut c = config.clone();
    if let Some(o) = c.as_object_mut() {
        o.remove("formats");
    }
    c
}

/// The checkpoints a `--resume` continues from: the sound ones of `plan` in `dir`. A damaged
/// one (changed, cut short) is named, removed and computed again, as if the kill had come
/// before it; checkpoints of another configuration are refused (the run that was stopped
/// had other settings: resuming with these would silently throw its work away).
pub fn resumed(
    dir: &Path,
    plan: &MapPlan,
    observer: &dyn Observer,
) -> Result<Vec<UnitResult>, SimError> {
    let stored = units::load(dir, plan);
    if let Some(first) = stored.foreign.first() {
        return Err(SimError::Unusable {
            field: "resume".into(),
            value: dir.display().to_string(),
            reason: format!(
                "its checkpoints must be of this run's configuration, but {} of them ({} \
                 among them) are of another configuration: the run that was stopped had other \
                 settings. Rerun with those to continue it, or without --resume to start \
                 afresh (which discards them)",
                stored.foreign.len(),
                first.file_name().unwrap_or_default().to_string_lossy()
            ),
        });
    }
    for (file, why) in &stored.damaged {
        observer.message(Message::Warning(format!(
            "checkpoint {} is damaged ({why}): it is discarded and its work unit computed \
             again",
            file.display()
        )));
        let _ = std::fs::remove_file(file);
    }
    Ok(stored.units)
}

/// `e`, saying that the checkpoints in `dir` are kept for `--resume` (a run that fails
/// after some work, for want of space say, keeps them: see `Target`'s drop).
pub fn kept(e: SimError, dir: &Path) -> SimError {
    let n = std::fs::read_dir(dir).map_or(0, |d| {
        d.filter(|e| e.as_ref().is_ok_and(|e| e.path().extension().is_some_and(|x| x == "json")))
            .count()
    });
    if n == 0 {
        return e;
    }
    let (units, are) = if n == 1 { ("work unit", "is") } else { ("work units", "are") };
    let note = format!(
        "the {n} {units} finished {are} kept in {}: once the cause is fixed, the same command \
         with --resume continues from them",
        dir.display()
    );
    match e {
        SimError::Io(what) => SimError::Io(format!("{what}; {note}")),
        SimError::Unusable { field, value, reason } => {
            SimError::Unusable { field, value, reason: format!("{reason}; {note}") }
        }
        e => e,
    }
}

/// `merge`'s output must be apart from its inputs: not a shard, inside one or holding one
/// (compared as real paths, however they are spelled), so a merge never replaces a shard.
pub fn apart_from_shards(out: &Path, shards: &[units::Shard]) -> Result<(), SimError> {
    // The real path of `out`, which need not exist: its longest existing ancestor's, and
    // the rest as given.
    let mut real = std::path::absolute(out).unwrap_or_else(|_| out.to_path_buf());
    let mut rest = Vec::new();
    while !real.exists() {
        let (Some(name), Some(parent)) = (real.file_name(), real.parent()) else { break };
        rest.push(name.to_os_string());
        real = parent.to_path_buf();
    }
    let mut real = real.canonicalize().unwrap_or(real);
    real.extend(rest.iter().rev());
    for s in shards {
        let Ok(shard) = s.dir.canonicalize() else { continue };
        let how = if real == shard {
            "is"
        } else if real.starts_with(&shard) {
            "is inside"
        } else if shard.starts_with(&real) {
            "holds"
        } else {
            continue;
        };
        return Err(SimError::Unusable {
            field: "out".into(),
            value: out.display().to_string(),
            reason: format!(
                "it must be a directory apart from the shards merged (it {how} shard {}, \
                 and a merge must not change its inputs)",
                s.dir.display()
            ),
        });
    }
    Ok(())
}

/// The work units of shard `s`, each it should hold present and sound; or a refusal naming
/// the shard and the file (a unit changed, cut short, missing or of another configuration).
pub fn shard_units_checked(s: &units::Shard, plan: &MapPlan) -> Result<Vec<UnitResult>, SimError> {
    let dir = s.dir.join("units");
    let refuse = |what: String| SimError::Unusable {
        field: "shard".into(),
        value: s.dir.display().to_string(),
        reason: format!(
            "its work units must be sound, and {what}; remove the shard's directory and run \
             it again (map --shard {}/{} with its settings)",
            s.index, s.count
        ),
    };
    let mut stored = units::load(&dir, plan);
    if let Some((file, why)) = stored.damaged.first() {
        return Err(refuse(format!("{} is damaged ({why})", file.display())));
    }
    if let Some(file) = stored.foreign.first() {
        return Err(refuse(format!("{} is a unit of another configuration", file.display())));
    }
    let want = units::shard_units(plan, s.index, s.count);
    let missing: Vec<&UnitId> =
        want.iter().filter(|id| !stored.units.iter().any(|u| u.id == **id)).collect();
    if let Some(first) = missing.first() {
        let more = if missing.len() > 1 {
            format!(" (and {} more of its {})", missing.len() - 1, want.len())
        } else {
            String::new()
        };
        return Err(refuse(format!(
            "{} is missing{more}",
            dir.join(units::file_name(**first)).display()
        )));
    }
    stored.units.retain(|u| want.contains(&u.id));
    Ok(stored.units)
}

/// `--shard I/N`: shard `I` (from 0) of `N`; `auto/N` takes `I` from Slurm's
/// `SLURM_ARRAY_TASK_ID` or Kubernetes' `JOB_COMPLETION_INDEX`.
pub fn parse_shard(text: &str) -> Result<(usize, usize), SimError> {
    let bad = |why: String| invalid("shard", text, why);
    let (i, n) =
        text.split_once('/').ok_or_else(|| bad("must be I/N, e.g. 0/4 or auto/4".into()))?;
    let n: usize = n
        .trim()
        .parse()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| bad("N must be a whole number ≥ 1".into()))?;
    let i: usize = if i.trim() == "auto" {
        let from = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
            .iter()
            .find_map(|v| std::env::var(v).ok().map(|x| (*v, x)));
        let (var, value) = from.ok_or_else(|| {
            bad("auto needs SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX in the environment".into())
        })?;
        value.trim().parse().map_err(|_| bad(format!("{var} = {value} is not a whole number")))?
    } else {
        i.trim().parse().map_err(|_| bad("I must be a whole number or auto".into()))?
    };
    if i >= n {
        return Err(bad(format!("I must be in [0, {n})")));
    }
    Ok((i, n))
}

/// A shard's products: its units, `shard.json` and a manifest, put in place of the target.
pub fn write_shard(
    target: Target,
    cfg: &MapConfig,
    plan: &MapPlan,
    index: usize,
    count: usize,
    units_of: &[UnitId],
    provenance: &Provenance,
) -> Result<Written, SimError> {
    let product = target.product();
    let io =
        |e: std::io::Error| SimError::Io(format!("could not write {}: {e}", product.display()));
    // Without its output directory, which differs from shard to shard.
    let config = serde_json::to_value(MapConfig { out: String::new(), ..cfg.clone() })
        .expect("JSON of plain data");
    units::save_shard(&product, &config, plan.fingerprint(), index, count, units_of)?;
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "shard": index,
        "shards": count,
        "units": units_of.len(),
        "provenance": provenance.json(),
    });
    let text = serde_json::to_string_pretty(&manifest).expect("JSON of plain data") + "\n";
    std::fs::write(product.join("manifest.json"), text).map_err(io)?;
    // The units last (should the commit fail, the target puts them back for --resume).
    std::fs::rename(target.units(), product.join(target::UNITS))
        .or_else(|_| std::fs::create_dir_all(product.join(target::UNITS)))
        .map_err(io)?;
    let out = target.path().to_path_buf();
    target.commit()?;
    Ok(Written::Shard { out, index, count, units: units_of.len() })
}
