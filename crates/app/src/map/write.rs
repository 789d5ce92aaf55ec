//! Writing a map's files: the writers, pure functions of a [`MapProduct`] behind one trait
//! ([`Writer`]), in one list ([`WRITERS`]); `--formats` (TOML `formats`) chooses among
//! them ([`Formats`]), the manifest is always written. Everything is written into a fresh
//! sibling directory that is renamed into place at the end, so a failure leaves no partial
//! output. Every list of objectives here is the engine's registry.

use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use ridemap_engine::control::Control;
use ridemap_engine::{SimError, invalid};
use serde_json::json;

use crate::map::product::{MapProduct, cell_durations, cell_runs, precision_plan};
use crate::target::Target;

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(format!("could not write {}: {e}", path.display()))
}

/// What one writer wrote: its format's name and its files, relative to the output.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Wrote {
    /// The format ([`Writer::name`]).
    pub format: &'static str,
    /// Its files, in the order written.
    pub files: Vec<String>,
}

/// One output format: a pure function of a map's product that writes its files. It does
/// no numerical work: what it needs computed is in the product ([`Writer::reads_analysis`],
/// [`Writer::reads_dataset`] say what the product must hold for it).
pub trait Writer: Sync + std::fmt::Debug {
    /// The format's name, as `--formats` and the TOML `formats` spell it.
    fn name(&self) -> &'static str;
    /// What it writes, in a phrase (for the help).
    fn describe(&self) -> &'static str;
    /// Whether it reads the product's optima, refinements and fronts.
    fn reads_analysis(&self) -> bool {
        false
    }
    /// Whether it reads the product's named grids (`map.nc`'s).
    fn reads_dataset(&self) -> bool {
        false
    }
    /// Writes its files into `dir`, returning their paths relative to it; `before` is what
    /// the writers before it in [`WRITERS`] wrote.
    ///
    /// # Errors
    /// [`SimError::Io`] when a file cannot be written.
    fn write(
        &self,
        product: &MapProduct,
        dir: &Path,
        before: &[Wrote],
    ) -> Result<Vec<String>, SimError>;
}

/// Every output format, in the order they are written: the report after the files it
/// shows, the manifest (always written) last.
pub const WRITERS: &[&dyn Writer] = &[
    &Csv,
    &Npy,
    &NetCdf,
    &crate::map::summary::Summary,
    #[cfg(feature = "figures")]
    &crate::map::plots::Figures,
    &crate::map::report::Report,
    &Manifest,
];

/// The name of the format that is always written.
pub const MANIFEST: &str = "manifest";

/// The formats a map writes: some of [`WRITERS`], in its order, the manifest always
/// among them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Formats {
    chosen: Vec<&'static str>,
}

impl Formats {
    /// Every format of this build.
    pub fn all() -> Self {
        Self { chosen: WRITERS.iter().map(|w| w.name()).collect() }
    }

    /// The formats named in `names` (`None`: every one), and the manifest.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `formats`, the name and the formats there are.
    pub fn named(names: Option<&[String]>) -> Result<Self, SimError> {
        let Some(names) = names else { return Ok(Self::all()) };
        let known: Vec<&str> = WRITERS.iter().map(|w| w.name()).collect();
        let names: Vec<&str> = names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()).collect();
        if names.is_empty() {
            return Err(invalid(
                "formats",
                "[]",
                format!("must name at least one of {}", known.join(", ")),
            ));
        }
        if let Some(bad) = names.iter().find(|n| !known.contains(n)) {
            let built = if *bad == "figures" {
                " (this ridemap was built without its `figures` feature)"
            } else {
                ""
            };
            return Err(invalid(
                "formats",
                bad,
                format!("each must be one of {}{built}", known.join(", ")),
            ));
        }
        let chosen = known.into_iter().filter(|k| *k == MANIFEST || names.contains(k)).collect();
        Ok(Self { chosen })
    }

    /// The chosen formats' names, in [`WRITERS`]' order.
    pub fn names(&self) -> &[&'static str] {
        &self.chosen
    }

    /// Whether `name` is chosen.
    pub fn contains(&self, name: &str) -> bool {
        self.chosen.contains(&name)
    }

    /// The chosen writers, in [`WRITERS`]' order.
    pub fn writers(&self) -> impl Iterator<Item = &'static dyn Writer> + '_ {
        WRITERS.iter().copied().filter(|w| self.contains(w.name()))
    }

    /// Whether a chosen writer reads the product's analysis.
    pub fn reads_analysis(&self) -> bool {
        self.writers().any(|w| w.reads_analysis())
    }

    /// Whether a chosen writer reads the product's named grids.
    pub fn reads_dataset(&self) -> bool {
        self.writers().any(|w| w.reads_dataset())
    }
}

/// Writes the chosen files of `product` into `target`'s staging directory, puts them in
/// place of the target at once, and returns their paths.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written (the target then holds its old output,
/// or nothing if it had none).
pub fn write(product: &MapProduct, target: Target) -> Result<Vec<PathBuf>, SimError> {
    let written = write_all(product, &target.product())?;
    let out = target.path().to_path_buf();
    target.commit()?;
    Ok(written.iter().map(|f| out.join(f)).collect())
}

/// Writes the chosen files of `product` into `dir` (a speed sweep's per-speed directory),
/// returning their paths relative to it.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written.
pub fn write_all(product: &MapProduct, dir: &Path) -> Result<Vec<String>, SimError> {
    Ok(write_each(product, dir)?.into_iter().flat_map(|w| w.files).collect())
}

/// Writes the chosen files of `product` into `dir`, returning what each writer wrote.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written.
pub fn write_each(product: &MapProduct, dir: &Path) -> Result<Vec<Wrote>, SimError> {
    let mut wrote = Vec::new();
    for w in product.formats.writers() {
        let files = w.write(product, dir, &wrote)?;
        wrote.push(Wrote { format: w.name(), files });
    }
    Ok(wrote)
}

/// `map.csv`: one row per law and cell, every objective with its standard error, the
/// passive car's exact values, and (as the map has them) coherence, feasibility and the
/// precision target's runs, run lengths and half-widths.
#[derive(Debug, Clone, Copy)]
pub struct Csv;

impl Writer for Csv {
    fn name(&self) -> &'static str {
        "csv"
    }
    fn describe(&self) -> &'static str {
        "map.csv, every cell of every law"
    }
    fn write(&self, p: &MapProduct, dir: &Path, _: &[Wrote]) -> Result<Vec<String>, SimError> {
        Ok(vec![write_csv(p, dir)?])
    }
}

/// `npy/`: every grid as a NumPy array.
#[derive(Debug, Clone, Copy)]
pub struct Npy;

impl Writer for Npy {
    fn name(&self) -> &'static str {
        "npy"
    }
    fn describe(&self) -> &'static str {
        "npy/, one NumPy grid per law and objective"
    }
    fn write(&self, p: &MapProduct, dir: &Path, _: &[Wrote]) -> Result<Vec<String>, SimError> {
        write_npy(p, dir)
    }
}

/// `map.nc`: the whole map as one NetCDF-3 file.
#[derive(Debug, Clone, Copy)]
pub struct NetCdf;

impl Writer for NetCdf {
    fn name(&self) -> &'static str {
        "netcdf"
    }
    fn describe(&self) -> &'static str {
        "map.nc, the whole map as one NetCDF file (xarray)"
    }
    fn reads_dataset(&self) -> bool {
        true
    }
    fn write(&self, p: &MapProduct, dir: &Path, _: &[Wrote]) -> Result<Vec<String>, SimError> {
        Ok(vec![write_netcdf(p, dir)?])
    }
}

/// `manifest.json`: the settings, provenance, units and per-law facts of the run, and the
/// files each format wrote. Always written, last.
#[derive(Debug, Clone, Copy)]
pub struct Manifest;

impl Writer for Manifest {
    fn name(&self) -> &'static str {
        MANIFEST
    }
    fn describe(&self) -> &'static str {
        "manifest.json, the settings, provenance and files (always written)"
    }
    fn write(&self, p: &MapProduct, dir: &Path, before: &[Wrote]) -> Result<Vec<String>, SimError> {
        let path = dir.join(MANIFEST_FILE);
        fs::write(&path, manifest_text(p, &with_manifest(before))).map_err(|e| io_err(&path, e))?;
        Ok(vec![MANIFEST_FILE.into()])
    }
}

/// The manifest's file.
pub const MANIFEST_FILE: &str = "manifest.json";

/// `before` and the manifest's own entry: what the manifest lists.
pub(crate) fn with_manifest(before: &[Wrote]) -> Vec<Wrote> {
    let mut all = before.to_vec();
    all.push(Wrote { format: MANIFEST, files: vec![MANIFEST_FILE.into()] });
    all
}

fn write_csv(p: &MapProduct, dir: &Path) -> Result<String, SimError> {
    let result = p.result;
    let path = dir.join("map.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| io_err(&path, e))?;
    let set = result.objectives();
    let spectral = p.spectral;
    let constrained = !result.spec.constraints.is_empty();
    let mut header = vec!["controller".to_string(), "k_s".into(), "c_s".into()];
    for o in set {
        header.push(o.name.into());
        header.push(format!("{}_se", o.name));
    }
    for o in set {
        header.push(format!("{}_exact", o.name));
    }
    if spectral {
        header.push("coherence".into());
    }
    if constrained {
        header.push("feasible".into());
    }
    let precise = result.spec.precision.is_some();
    if precise {
        header.extend(["runs".into(), "duration".into()]);
        header.extend(set.iter().map(|o| format!("{}_hw", o.name)));
    }
    w.write_record(&header).map_err(|e| io_err(&path, e))?;
    for m in &result.maps {
        let durations = cell_durations(result, m)?;
        let plan = if precise { Some(precision_plan(result, m)?) } else { None };
        for (i, ((cell, ex), duration)) in
            m.cells.iter().zip(&result.exact).zip(durations).enumerate()
        {
            let mut row = vec![
                m.control.name().to_string(),
                format!("{:e}", cell.ks),
                format!("{:e}", cell.cs),
            ];
            for (_, e) in cell.objectives.iter() {
                row.push(format!("{:e}", e.value));
                row.push(format!("{:e}", e.se));
            }
            for (_, &e) in ex.iter() {
                row.push(if m.control == Control::Passive {
                    format!("{e:e}")
                } else {
                    String::new()
                });
            }
            if spectral {
                row.push(cell.coherence.map_or(String::new(), |c| format!("{c:e}")));
            }
            if constrained {
                row.push(result.spec.constraints.feasible(cell).to_string());
            }
            if precise {
                row.push(cell_runs(cell).to_string());
                row.push(format!("{duration:e}"));
                let p = result.spec.precision.as_ref().expect("a precision map");
                let plan = plan.as_ref().expect("a precision map's plan");
                for (o, e) in cell.objectives.iter() {
                    row.push(format!("{:e}", plan.half_width(p, i, o, &e.per_run)));
                }
            }
            w.write_record(&row).map_err(|e| io_err(&path, e))?;
        }
    }
    w.flush().map_err(|e| io_err(&path, e))?;
    Ok("map.csv".into())
}

fn npy(path: &Path, shape: &[u64], values: impl IntoIterator<Item = f64>) -> Result<(), SimError> {
    let file = fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(BufWriter::new(file))
        .begin_nd()
        .map_err(|e| io_err(path, e))?;
    w.extend(values).map_err(|e| io_err(path, e))?;
    w.finish().map_err(|e| io_err(path, e))
}

/// One `(n_ks, n_cs)` float64 grid per law, objective and its standard error, the exact
/// passive grids, and the axes: `npy/<controller>_<objective>[_se].npy`,
/// `npy/passive_<objective>_exact.npy`, `npy/k_s.npy`, `npy/c_s.npy`; with constraints,
/// each law's feasible cells as 1.0 (else 0.0), `npy/<controller>_feasible.npy`.
fn write_npy(p: &MapProduct, dir: &Path) -> Result<Vec<String>, SimError> {
    let result = p.result;
    let sub = dir.join("npy");
    fs::create_dir_all(&sub).map_err(|e| io_err(&sub, e))?;
    let grid = result.grid();
    let shape = [grid.ks.len() as u64, grid.cs.len() as u64];
    let mut files = Vec::new();
    let mut put = |name: String, shape: &[u64], values: Vec<f64>| -> Result<(), SimError> {
        npy(&sub.join(&name), shape, values)?;
        files.push(format!("npy/{name}"));
        Ok(())
    };
    put("k_s.npy".into(), &shape[..1], grid.ks.values())?;
    put("c_s.npy".into(), &shape[1..], grid.cs.values())?;
    let set = result.objectives();
    for m in &result.maps {
        let c = m.control.name();
        if !result.spec.constraints.is_empty() {
            let f =
                m.cells.iter().map(|x| f64::from(u8::from(result.spec.constraints.feasible(x))));
            put(format!("{c}_feasible.npy"), &shape, f.collect())?;
        }
        for o in set {
            let name = o.name;
            put(
                format!("{c}_{name}.npy"),
                &shape,
                m.cells.iter().map(|x| x.get(o).value).collect(),
            )?;
            put(
                format!("{c}_{name}_se.npy"),
                &shape,
                m.cells.iter().map(|x| x.get(o).se).collect(),
            )?;
        }
    }
    for o in set {
        put(
            format!("passive_{}_exact.npy", o.name),
            &shape,
            result.exact.iter().map(|e| e[o]).collect(),
        )?;
    }
    Ok(files)
}

/// The whole map in one NetCDF-3 classic file, `map.nc`, that `xarray.open_dataset` loads
/// as a Dataset with dims `controller`, `k_s`, `c_s`: every objective `<name>` and its
/// standard error `<name>_se` over `(controller, k_s, c_s)`, the passive car's exact values
/// `<name>_exact` over `(k_s, c_s)`, each with `units`, `long_name` and, for the estimates,
/// how they are estimated; the axes with their units; and the controllers' names as a
/// character coordinate (`_Encoding = "utf-8"`, which xarray decodes to strings). With
/// constraints, `feasible` (1 or 0) over `(controller, k_s, c_s)`; with a precision target,
/// `runs` and `duration` (s).
fn write_netcdf(p: &MapProduct, dir: &Path) -> Result<String, SimError> {
    use crate::map::dataset::Attr;
    use netcdf3::{DataSet, FileWriter, Version};
    const NAME: &str = "map.nc";
    let path = dir.join(NAME);
    let err = |e: &dyn std::fmt::Debug| io_err(&path, format!("{e:?}"));
    let map = p.dataset.as_ref().ok_or_else(|| {
        SimError::Io("the map's product was made without its grids for map.nc".into())
    })?;
    let width = map.controllers.iter().map(|n| n.len()).max().unwrap_or(1);
    let mut ds = DataSet::new();
    (|| -> Result<(), netcdf3::error::InvalidDataSet> {
        ds.add_fixed_dim("controller", map.controllers.len())?;
        for (axis, _, _, values) in &map.axes {
            ds.add_fixed_dim(*axis, values.len())?;
        }
        ds.add_fixed_dim("name_length", width)?;
        ds.add_var_u8("controller", &["controller", "name_length"])?;
        ds.add_var_attr_string("controller", "_Encoding", "utf-8")?;
        ds.add_var_attr_string("controller", "long_name", "damper law")?;
        for (axis, unit, what, _) in &map.axes {
            ds.add_var_f64(axis, &[*axis])?;
            ds.add_var_attr_string(axis, "units", *unit)?;
            ds.add_var_attr_string(axis, "long_name", *what)?;
        }
        for v in &map.variables {
            ds.add_var_f64(&v.name, v.dims)?;
            ds.add_var_attr_string(&v.name, "units", &v.units)?;
            ds.add_var_attr_string(&v.name, "long_name", &v.long_name)?;
            if let Some(e) = v.estimate {
                ds.add_var_attr_string(&v.name, "estimate", e)?;
            }
        }
        for (name, value) in &map.attrs {
            match value {
                Attr::Text(t) => ds.add_global_attr_string(name, t)?,
                Attr::Int(i) => ds.add_global_attr_i32(name, vec![*i])?,
                Attr::Float(x) => ds.add_global_attr_f64(name, vec![*x])?,
            }
        }
        Ok(())
    })()
    .map_err(|e| err(&e))?;
    let chars: Vec<u8> = map
        .controllers
        .iter()
        .flat_map(|n| n.bytes().chain(std::iter::repeat(0)).take(width))
        .collect();
    let mut w = FileWriter::create_new(&path).map_err(|e| err(&e))?;
    w.set_def(&ds, Version::Classic, 0).map_err(|e| err(&e))?;
    w.write_var_u8("controller", &chars).map_err(|e| err(&e))?;
    for (axis, _, _, values) in &map.axes {
        w.write_var_f64(axis, values).map_err(|e| err(&e))?;
    }
    for v in &map.variables {
        w.write_var_f64(&v.name, &v.values).map_err(|e| err(&e))?;
    }
    w.close().map_err(|e| err(&e))?;
    Ok(NAME.into())
}

/// The text of `manifest.json` for a product whose formats wrote `wrote` (the manifest's
/// own entry among them): the report shows the same text.
pub(crate) fn manifest_text(p: &MapProduct, wrote: &[Wrote]) -> String {
    let (result, config, provenance) = (p.result, p.config, p.provenance);
    let mut units = serde_json::Map::new();
    units.insert("k_s".into(), json!("N/m"));
    units.insert("c_s".into(), json!("N·s/m"));
    for o in result.objectives() {
        units.insert(
            o.name.into(),
            json!(format!("{}: {}; estimated as {}", o.unit, o.meaning, o.estimate)),
        );
    }
    units.insert("*_se".into(), json!("standard error over runs"));
    units.insert("*_exact".into(), json!("analytic, passive"));
    if result.spec.precision.is_some() {
        units.insert(
            "*_hw".into(),
            json!("95 % half-width: t quantile over the runs' spread, plus the passive car's computed Welch bias"),
        );
        units.insert("runs".into(), json!("1: runs (roads) the cell took"));
        units.insert("duration".into(), json!("s: length of each of the cell's runs"));
    }
    if !result.spec.constraints.is_empty() {
        units.insert("feasible".into(), json!("1: meets the constraints (1) or not (0)"));
    }
    let manifest = json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "provenance": provenance.json(),
        "config": config,
        "seed": result.spec.seed,
        "threads": result.threads,
        "road": result.spec.road.name(),
        "road_description": result.spec.road.describe(),
        "constraints": (!result.spec.constraints.is_empty()).then(|| result.spec.constraints.describe()),
        "durations_s": result.spec.laws.iter().map(|r| (r.law.name().to_string(), json!(r.duration))).collect::<serde_json::Map<_, _>>(),
        "cells": result.exact.len(),
        "units": units,
        "controllers": result.maps.iter().map(|m| json!({
            "controller": m.control.name(),
            "duration_s": m.duration,
            "burn_in_s": m.burn_in,
            "max_hz": m.max_hz,
            "resolution_hz": m.resolution_hz,
            "thread_seconds": {
                "simulate": m.timing.simulate_s,
                "decimate": m.timing.decimate_s,
                "spectral": m.timing.spectral_s,
            },
            "control_variate": m.reference.is_some(),
            "start_up_bias": m.transient.map(|t| json!({
                "k_s": t.ks, "c_s": t.cs, "output": t.output, "relative_bias": t.bias,
                "settling_s": t.settling_s,
            })),
        })).collect::<Vec<_>>(),
        "seconds": result.seconds,
        "formats": wrote.iter().map(|w| (w.format.to_string(), json!(w.files))).collect::<serde_json::Map<_, _>>(),
    });
    serde_json::to_string_pretty(&manifest).expect("JSON of plain data")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The list's names are distinct, the manifest is among them and always chosen, and a
    /// choice keeps the list's order.
    #[test]
    fn the_writers_list_and_a_choice_of_formats() {
        let names: Vec<&str> = WRITERS.iter().map(|w| w.name()).collect();
        for (i, n) in names.iter().enumerate() {
            assert!(!names[..i].contains(n), "{n} twice in {names:?}");
            assert!(!WRITERS[i].describe().is_empty());
        }
        assert_eq!(names.last(), Some(&MANIFEST), "the manifest is written last");
        assert_eq!(Formats::named(None).unwrap(), Formats::all());
        assert_eq!(Formats::all().names(), &names[..]);
        let f = Formats::named(Some(&["netcdf".into(), " csv".into()])).unwrap();
        assert_eq!(f.names(), &["csv", "netcdf", MANIFEST]);
        assert!(f.reads_dataset() && !f.reads_analysis());
        let f = Formats::named(Some(&["summary".into()])).unwrap();
        assert!(f.reads_analysis() && !f.reads_dataset());
        assert_eq!(Formats::named(Some(&["manifest".into()])).unwrap().names(), &[MANIFEST]);
        let e = Formats::named(Some(&["csv".into(), "xml".into()])).unwrap_err();
        assert!(e.is_input_error());
        let e = e.to_string();
        assert!(e.contains("`formats` = xml") && e.contains(&names.join(", ")), "{e}");
        let e = Formats::named(Some(&[" ".into()])).unwrap_err().to_string();
        assert!(e.contains("`formats` = []"), "{e}");
    }
}
