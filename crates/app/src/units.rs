//! Work units on disk: the checkpoints a long map keeps as it goes (for `--resume`) and the
//! products of a shard (for `ridemap merge`).
//!
//! A unit is one JSON file, `r<run>-b<batch>.json`, written to a temporary name and renamed,
//! so a file that exists is complete. Every number is stored as the bits of its `f64`
//! (`u64`), so a unit read back is the unit computed, bit for bit. Each file carries the
//! plan's fingerprint, which tells units of another configuration, and a checksum (FNV-1a
//! 64 of the compact JSON text of everything else in it, keys sorted, fingerprint
//! included), which tells a file changed or cut short: [`load`] sorts a directory's files
//! into the sound units, the damaged files and those of another configuration, and the
//! callers decide (`--resume` recomputes a damaged one, `merge` refuses it).

use std::fs;
use std::path::{Path, PathBuf};

use ridemap_engine::cells::{CellEstimate, Timing};
use ridemap_engine::map::{MapPlan, UnitId, UnitResult};
use ridemap_engine::objectives::{ObjectiveSet, PerObjective};
use ridemap_engine::plan::Planner;
use ridemap_engine::{ObjectiveEstimate, SimError, invalid};
use serde_json::{Value, json};

use crate::target::{FNV_START, fnv1a};

fn bits(v: f64) -> Value {
    json!(v.to_bits())
}

fn float(v: &Value) -> Option<f64> {
    v.as_u64().map(f64::from_bits)
}

/// The file name of work unit `id` in a units directory.
pub fn file_name(id: UnitId) -> String {
    format!("r{}-b{}.json", id.run, id.batch)
}

/// The checksum of a unit's JSON (without its `checksum`): FNV-1a 64 of its compact text
/// (serde_json's maps keep their keys sorted, so the text of a value read back is the text
/// written).
fn checksum(body: &Value) -> String {
    let text = serde_json::to_string(body).expect("JSON of plain data");
    format!("{:016x}", fnv1a(FNV_START, text.as_bytes()))
}

/// `body` with its checksum.
fn seal(mut body: Value) -> Value {
    let sum = checksum(&body);
    body["checksum"] = json!(sum);
    body
}

/// The body of a sealed unit, if its checksum matches; or why not.
fn open(mut v: Value) -> Result<Value, String> {
    let Some(map) = v.as_object_mut() else { return Err("not a JSON object".into()) };
    let Some(Value::String(sum)) = map.remove("checksum") else {
        return Err("it has no checksum".into());
    };
    if checksum(&v) != sum {
        return Err("its checksum does not match its contents: it was changed".into());
    }
    Ok(v)
}

/// The unit as JSON, with the plan's fingerprint.
fn to_json(fingerprint: u64, u: &UnitResult) -> Value {
    let cells: Vec<Value> = u
        .cells
        .iter()
        .map(|c| {
            let objectives: Vec<Value> = c
                .objectives
                .iter()
                .map(|(o, e)| {
                    json!({
                        "name": o.name,
                        "value": bits(e.value),
                        "se": bits(e.se),
                        "per_run": e.per_run.iter().map(|&v| v.to_bits()).collect::<Vec<_>>(),
                    })
                })
                .collect();
            json!({
                "ks": bits(c.ks),
                "cs": bits(c.cs),
                "coherence": c.coherence.map(bits),
                "objectives": objectives,
            })
        })
        .collect();
    json!({
        "fingerprint": format!("{fingerprint:016x}"),
        "run": u.id.run,
        "batch": u.id.batch,
        "timing": [bits(u.timing.simulate_s), bits(u.timing.decimate_s), bits(u.timing.spectral_s)],
        "cells": cells,
    })
}

/// The unit a JSON value holds, if it is one of `fingerprint`'s, with the objectives of
/// `set`.
fn from_json(fingerprint: u64, set: ObjectiveSet, v: &Value) -> Option<UnitResult> {
    if v["fingerprint"].as_str()? != format!("{fingerprint:016x}") {
        return None;
    }
    let id = UnitId { run: v["run"].as_u64()? as usize, batch: v["batch"].as_u64()? as usize };
    let t = v["timing"].as_array()?;
    let timing = Timing {
        simulate_s: float(t.first()?)?,
        decimate_s: float(t.get(1)?)?,
        spectral_s: float(t.get(2)?)?,
    };
    let mut cells = Vec::new();
    for c in v["cells"].as_array()? {
        let objectives = c["objectives"].as_array()?;
        let estimates = PerObjective::try_from_fn(set, |o| {
            let e = objectives.iter().find(|e| e["name"].as_str() == Some(o.name)).ok_or(())?;
            let per_run = e["per_run"]
                .as_array()
                .ok_or(())?
                .iter()
                .map(|r| float(r).ok_or(()))
                .collect::<Result<Vec<f64>, ()>>()?;
            Ok::<_, ()>(ObjectiveEstimate {
                value: float(&e["value"]).ok_or(())?,
                se: float(&e["se"]).ok_or(())?,
                per_run,
            })
        })
        .ok()?;
        cells.push(CellEstimate {
            ks: float(&c["ks"])?,
            cs: float(&c["cs"])?,
            objectives: estimates,
            coherence: match &c["coherence"] {
                Value::Null => None,
                x => Some(float(x)?),
            },
        });
    }
    Some(UnitResult { id, cells, timing })
}

/// Writes `unit` into `dir` (complete or not at all: a temporary file renamed).
///
/// # Errors
/// [`SimError::Io`] when the file cannot be written.
pub fn save(dir: &Path, fingerprint: u64, unit: &UnitResult) -> Result<(), SimError> {
    fs::create_dir_all(dir)
        .map_err(|e| SimError::Io(format!("could not create {}: {e}", dir.display())))?;
    let name = file_name(unit.id);
    let tmp = dir.join(format!(".{name}.tmp"));
    let text =
        serde_json::to_string(&seal(to_json(fingerprint, unit))).expect("JSON of plain data");
    fs::write(&tmp, text).and_then(|()| fs::rename(&tmp, dir.join(&name))).map_err(|e| {
        // A file cut short (a full disk) is not left to fill it further.
        let _ = fs::remove_file(&tmp);
        SimError::Io(format!("could not write {}: {e}", dir.join(&name).display()))
    })
}

/// What a directory of units holds for a plan.
#[derive(Debug, Default)]
pub struct Stored {
    /// The sound units of the plan, by id, each once.
    pub units: Vec<UnitResult>,
    /// Files that are not a sound unit of the plan (changed, cut short, not a unit, or
    /// named for another unit), each with why, sorted.
    pub damaged: Vec<(PathBuf, String)>,
    /// Sound units of another configuration (another fingerprint), sorted.
    pub foreign: Vec<PathBuf>,
}

/// Every `.json` file in `dir` (none if it does not exist), sorted into the units of
/// `plan`, damaged files and units of another configuration.
pub fn load(dir: &Path, plan: &MapPlan) -> Stored {
    let fingerprint = plan.fingerprint();
    let set = Planner::new(&*plan.spec().road).estimator().objectives();
    let wanted = plan.units();
    let mut stored = Stored::default();
    let Ok(entries) = fs::read_dir(dir) else { return stored };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    for path in paths {
        let read = fs::read_to_string(&path)
            .map_err(|e| format!("it cannot be read: {e}"))
            .and_then(|text| {
                serde_json::from_str::<Value>(&text)
                    .map_err(|e| format!("it is not whole JSON ({e}): it was cut short or changed"))
            })
            .and_then(open);
        let body = match read {
            Ok(body) => body,
            Err(why) => {
                stored.damaged.push((path, why));
                continue;
            }
        };
        if body["fingerprint"].as_str() != Some(format!("{fingerprint:016x}").as_str()) {
            stored.foreign.push(path);
            continue;
        }
        let unit = from_json(fingerprint, set, &body).filter(|u| wanted.contains(&u.id));
        let Some(unit) = unit else {
            stored.damaged.push((path, "it is not a work unit of this map".into()));
            continue;
        };
        let named = path.file_name().is_some_and(|n| n.to_string_lossy() == file_name(unit.id));
        if !named {
            let why = format!("it holds work unit {}, not its name's", file_name(unit.id));
            stored.damaged.push((path, why));
            continue;
        }
        stored.units.push(unit);
    }
    stored.units.sort_by_key(|u| u.id);
    stored.units.dedup_by_key(|u| u.id);
    stored
}

/// What a shard's directory holds besides its units: the configuration it ran, its place in
/// the split, and the plan's fingerprint.
pub const SHARD_FILE: &str = "shard.json";

/// Writes a shard's description into `dir`.
///
/// # Errors
/// [`SimError::Io`] when the file cannot be written.
pub fn save_shard(
    dir: &Path,
    config: &Value,
    fingerprint: u64,
    index: usize,
    count: usize,
    units: &[UnitId],
) -> Result<(), SimError> {
    let v = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "fingerprint": format!("{fingerprint:016x}"),
        "shard": index,
        "shards": count,
        "units": units.iter().map(|u| [u.run, u.batch]).collect::<Vec<_>>(),
        "config": config,
    });
    let path = dir.join(SHARD_FILE);
    fs::write(&path, serde_json::to_string_pretty(&v).expect("JSON of plain data"))
        .map_err(|e| SimError::Io(format!("could not write {}: {e}", path.display())))
}

/// A shard directory as `ridemap merge` reads it.
#[derive(Debug, Clone)]
pub struct Shard {
    /// Where it is.
    pub dir: PathBuf,
    /// Its index and the number of shards.
    pub index: usize,
    /// The number of shards of the split.
    pub count: usize,
    /// The plan's fingerprint, hex.
    pub fingerprint: String,
    /// The configuration it ran (the map's settings).
    pub config: Value,
}

/// Reads `dir/shard.json`.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming the directory when it is not a shard's.
pub fn read_shard(dir: &Path) -> Result<Shard, SimError> {
    let bad =
        |why: &str| invalid("shard", dir.display(), format!("a shard's output directory ({why})"));
    let text = fs::read_to_string(dir.join(SHARD_FILE))
        .map_err(|e| bad(&format!("no {SHARD_FILE}: {e}")))?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| bad(&format!("{SHARD_FILE} unreadable: {e}")))?;
    let field = |k: &str| {
        v[k].as_u64().map(|x| x as usize).ok_or_else(|| bad(&format!("no `{k}` in {SHARD_FILE}")))
    };
    Ok(Shard {
        dir: dir.to_path_buf(),
        index: field("shard")?,
        count: field("shards")?,
        fingerprint: v["fingerprint"].as_str().ok_or_else(|| bad("no fingerprint"))?.to_string(),
        config: v["config"].clone(),
    })
}

/// The units of shard `index` of `count`: every `count`-th unit of the plan, from the
/// `index`-th, so shards have equal shares of every law.
pub fn shard_units(plan: &MapPlan, index: usize, count: usize) -> Vec<UnitId> {
    plan.units()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % count == index)
        .map(|(_, u)| u)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridemap_engine::objectives::{PHYSICAL, STUDY};

    /// A unit read back is the unit written, bit for bit, and files of another fingerprint
    /// are not read.
    #[test]
    fn units_round_trip_bit_for_bit() {
        let cell = CellEstimate {
            ks: 1e3,
            cs: 0.1 + 0.2,
            objectives: PerObjective::from_fn(&STUDY, |o| ObjectiveEstimate {
                value: 1.0 / 3.0 + o.name.len() as f64,
                se: f64::MIN_POSITIVE,
                per_run: vec![std::f64::consts::PI, -0.0, 1e-300],
            }),
            coherence: Some(0.999_999_999_999_9),
        };
        // A physical cell has no coherence.
        let physical = CellEstimate {
            objectives: PerObjective::from_fn(&PHYSICAL, |o| ObjectiveEstimate {
                value: o.name.len() as f64 / 7.0,
                se: 0.1,
                per_run: vec![1.0 / 3.0, 2.0],
            }),
            coherence: None,
            ..cell.clone()
        };
        for (set, cells) in
            [(&STUDY[..], vec![cell.clone(), cell]), (&PHYSICAL[..], vec![physical])]
        {
            let unit = UnitResult {
                id: UnitId { run: 2, batch: 7 },
                cells,
                timing: Timing { simulate_s: 1.5, decimate_s: 0.25, spectral_s: 0.125 },
            };
            let v = seal(to_json(42, &unit));
            let back: Value = serde_json::from_str(&serde_json::to_string(&v).unwrap()).unwrap();
            let body = open(back).unwrap();
            assert_eq!(from_json(42, set, &body), Some(unit));
            assert_eq!(from_json(43, set, &body), None);
        }
    }

    /// A file with any one digit changed, or its checksum removed, does not open; the text
    /// as written does, pretty-printed or compact.
    #[test]
    fn a_changed_unit_fails_its_checksum() {
        let unit = UnitResult {
            id: UnitId { run: 0, batch: 1 },
            cells: vec![CellEstimate {
                ks: 1e4,
                cs: 1e3,
                objectives: PerObjective::from_fn(&STUDY, |o| ObjectiveEstimate {
                    value: o.name.len() as f64,
                    se: 0.5,
                    per_run: vec![1.0, 2.0],
                }),
                coherence: None,
            }],
            timing: Timing::default(),
        };
        let text = serde_json::to_string(&seal(to_json(7, &unit))).unwrap();
        let parse = |t: &str| open(serde_json::from_str(t).unwrap());
        assert!(parse(&text).is_ok());
        let pretty = serde_json::to_string_pretty(&serde_json::from_str::<Value>(&text).unwrap());
        assert!(parse(&pretty.unwrap()).is_ok());
        let mut changed = 0;
        for (i, c) in text.char_indices().filter(|(_, c)| c.is_ascii_digit()) {
            let other = char::from(b'0' + (c as u8 - b'0' + 1) % 10);
            let t = format!("{}{other}{}", &text[..i], &text[i + 1..]);
            // A change that breaks the JSON (a leading zero) is caught by the parser.
            if let Ok(v) = serde_json::from_str::<Value>(&t) {
                assert!(open(v).is_err(), "digit {i} changed unnoticed");
                changed += 1;
            }
        }
        assert!(changed > 100, "{changed} changes tried");
        let mut v: Value = serde_json::from_str(&text).unwrap();
        v.as_object_mut().unwrap().remove("checksum");
        assert!(open(v).is_err());
    }
}
