//! Settings of `ridemap map` as a TOML file and flags spell them: defaults are the study's
//! configuration (MISSION §7). [`MapConfig::to_spec`] turns them into the engine's typed
//! [`MapSpec`]; past it, no setting is a string.

use std::collections::BTreeMap;

use ridemap_engine::control::{Bounds, Control, ControlError};
use ridemap_engine::integrators::Scheme;
use ridemap_engine::model::ModelError;
use ridemap_engine::optima::Constraints;
use ridemap_engine::optimize::{Grid, LogAxis};
use ridemap_engine::plan::Planner;
use ridemap_engine::roads::{RoadError, RoadModel, RoadSettings, by_name};
use ridemap_engine::spec::STUDY_DURATION;
use ridemap_engine::{
    LawRun, MapSpec, Parallelism, Precision, SimError, SpectralSpec, Targets, VarianceReduction,
    Vehicle, invalid,
};
use serde::{Deserialize, Serialize};

use crate::setting::{self, Fraction};
#[cfg(feature = "clap")]
use crate::setting::{count, real, whole};

/// The PNGs' resolution by default, dots per inch (a top view 900 × 700 pixels).
pub const DEFAULT_DPI: u32 = 100;

/// The resolutions a PNG may be drawn at, dots per inch: from a screen's to a journal's
/// line art (a top view at 600 dpi is 5400 × 4200 pixels).
pub const DPI_RANGE: std::ops::RangeInclusive<u32> = 50..=600;

/// Every setting of a response map, defined once: a TOML file's keys (serde), the flags of
/// `ridemap map` (clap, with the `clap` feature: each field's doc is its `--help`) and the
/// Python package's keywords all read this struct; unknown keys are errors; flags override
/// the file, and the file the defaults ([`MapConfig::default`], the study's). Each doc
/// states the unit and the default; [`MapConfig::validate`] the ranges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Grid points per axis, in [2, 501]. By default, 41.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = whole("points", 2)))]
    pub points: usize,
    /// Lowest suspension stiffness k_s of the grid, N/m (log-spaced). By default, 1e2.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("ks_min", "finite and > 0 (N/m)")))]
    pub ks_min: f64,
    /// Highest suspension stiffness, N/m. By default, 1e5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("ks_max", "finite and > ks_min (N/m)")))]
    pub ks_max: f64,
    /// Lowest nominal damping c_s of the grid, N·s/m (log-spaced). By default, 1e2.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("cs_min", "finite and > 0 (N·s/m)")))]
    pub cs_min: f64,
    /// Highest nominal damping, N·s/m. By default, 1e5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("cs_max", "finite and > cs_min (N·s/m)")))]
    pub cs_max: f64,
    /// Independent runs (roads) per cell, ≥ 2 (≥ 3 with the control variate). By default,
    /// 7 (the study's).
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = whole("runs", 2)))]
    pub runs: usize,
    /// Simulated time per run, s, for every law without a duration of its own (in
    /// `durations`, or the study's: Groundhook 1200 s). By default, 600 s. (The flag
    /// `--duration` sets every law's: [`DurationFlags`].)
    #[cfg_attr(feature = "clap", arg(skip))]
    pub duration: f64,
    /// Simulated time per run per law, s: `durations = { groundhook = 1200 }`. A law not
    /// listed runs its study duration (Groundhook 1200 s), else `duration`.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub durations: BTreeMap<String, f64>,
    /// Groundhook's simulated time per run, s: the older spelling of
    /// `durations.groundhook`, still accepted.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub groundhook_duration: Option<f64>,
    /// Time step, s, in (0, 0.02] (records of ≥ 50 Hz hold the 20 Hz spectral band at any
    /// dt); on a physical road at most 2.5e-3 s (Wk-weighted records of ≥ 400 Hz). By
    /// default, 1e-4 s.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("dt", "in (0, 0.1] s")))]
    pub dt: f64,
    /// Integrator, `euler` or `rk4`. By default, `euler` (the study's).
    #[serde(with = "setting::one")]
    #[cfg_attr(feature = "clap", arg(long, required = false, value_parser = setting::flag::<Scheme>))]
    pub integrator: Scheme,
    /// Laws to map, in report order, comma-separated (`map --help` lists every law). By
    /// default, the study's three: passive, skyhook, groundhook.
    #[serde(with = "setting::list")]
    #[cfg_attr(feature = "clap", arg(long, required = false, value_delimiter = ',', value_parser = setting::flag::<Control>))]
    pub controllers: Vec<Control>,
    /// Semi-active floor, a factor of c_s. By default, 0.5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("floor", "finite and > 0 (a factor of c_s)")))]
    pub floor: f64,
    /// Semi-active ceiling, a factor of c_s, ≥ floor. By default, 1.5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("ceiling", "finite and ≥ floor (a factor of c_s)")))]
    pub ceiling: f64,
    /// The `hybrid` law's blend α in [0, 1]: α Skyhook + (1 − α) Groundhook. By default,
    /// 0.5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("alpha", "in [0, 1] (1: Skyhook, 0: Groundhook)")))]
    pub alpha: f64,
    /// Seed of the road streams, a whole number in [0, 2^64). By default, 1.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = setting::seed))]
    pub seed: u64,
    /// Sprung mass M_s, kg. By default, 250.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("ms", "finite and > 0 (kg)")))]
    pub ms: f64,
    /// Unsprung mass M_u, kg. By default, 25.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("mu", "finite and > 0 (kg)")))]
    pub mu: f64,
    /// Tyre stiffness k_u, N/m. By default, 1e5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("kt", "finite and > 0 (N/m)")))]
    pub kt: f64,
    /// Variance reduction of the semi-active maps: `none`, or `control-variate` — each
    /// semi-active `ms_disp` and `ms_acc` corrected by the passive car on the same roads,
    /// `semi − β (passive − exact passive)`, with β fitted per cell over its runs and the
    /// passive scheme's exact answers (measured against the paired ratio in
    /// validation/README.md). By default, `none`.
    #[serde(with = "setting::one")]
    #[cfg_attr(feature = "clap", arg(long, required = false, value_parser = setting::flag::<VarianceReduction>))]
    pub variance_reduction: VarianceReduction,
    /// The road: `[road]` with `model` (`white`, `iso8608:A` … `iso8608:H`, `iso8608`),
    /// `speed`, `cutoff`, `gd0` and `waviness`. By default, the study's white road.
    #[cfg_attr(feature = "clap", command(flatten))]
    pub road: RoadConfig,
    /// Most static deflection M_s g / k_s, m (a physical road's constraint): constrained
    /// optima beside the others. By default, none.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("max_sag", "finite and > 0 m")))]
    pub max_sag: Option<f64>,
    /// Working space, m: 3 × `travel_rms` must fit it (a physical road's constraint). By
    /// default, none.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("max_travel", "finite and > 0 m")))]
    pub max_travel: Option<f64>,
    /// Most Gaussian probability that the tyre lifts off, `lift_off` (a physical road's
    /// constraint). By default, none.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("max_lift_off", "a probability in (0, 1)")))]
    pub max_lift_off: Option<f64>,
    /// Also refine each law's optimum of each minimised objective by simulation
    /// (Nelder–Mead over (ln k_s, ln c_s) from the best cell on the map's roads, then 4 ×
    /// the runs at the optimum: refined.csv, summary.md); the passive car's exact optima
    /// are refined in every map. By default, false.
    #[cfg_attr(feature = "clap", arg(long, required = false, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL", action = clap::ArgAction::Set, value_parser = setting::yes("refine")))]
    pub refine: bool,
    /// Precision-targeted sampling: the relative 95 % half-width every targeted objective
    /// of every cell must reach, `20%` or `0.2`; `runs` is then unused (cells run
    /// `min_runs` roads, then more up to `max_runs`). By default, none.
    #[cfg_attr(feature = "clap", arg(long, value_parser = Fraction::flag))]
    pub precision: Option<Fraction>,
    /// With a precision target: runs of every cell before its first check, in [3, 10000].
    /// By default, 5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = count::<usize>("min_runs", "in [3, 10000]")))]
    pub min_runs: usize,
    /// With a precision target: the most runs a cell takes, in [min_runs, 10000]. By
    /// default, 64.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = count::<usize>("max_runs", "in [min_runs, 10000]")))]
    pub max_runs: usize,
    /// With a precision target: the objectives it applies to, `study` (comfort and road
    /// holding: rms_h1 and roadhold, the study's f1 and f2, or acc_w_rms and tyre_load_rms
    /// on a physical road) or `all` (every minimised objective). By default, `study`.
    #[serde(with = "setting::one")]
    #[cfg_attr(feature = "clap", arg(long, required = false, value_parser = setting::flag::<Targets>))]
    pub precision_objectives: Targets,
    /// Output directory; an existing one is refused without `--force`. By default,
    /// `ridemap-out`.
    #[cfg_attr(feature = "clap", arg(long, required = false))]
    pub out: String,
    /// The PNG figures' resolution, dots per inch, in [50, 600]: a top view is 9 × 7 in,
    /// 900 × 700 pixels at 100 dpi, 2700 × 2100 at 300 for print (the SVGs are the same at
    /// any). By default, 100.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = count::<u32>("dpi", "in [50, 600] dots per inch")))]
    pub dpi: u32,
    /// The output formats to write, comma-separated (TOML: `formats = ["csv", "netcdf"]`):
    /// any of csv, npy, netcdf, summary, figures, report (manifest.json is always written).
    /// By default, every one.
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ','))]
    pub formats: Option<Vec<String>>,
}

/// The `[road]` table of a map's settings (flags `--road`, `--speed`, `--cutoff`, `--gd0`,
/// `--waviness`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields, default)]
pub struct RoadConfig {
    /// Road model: `white` (the study's), `iso8608:A` … `iso8608:H` (ISO 8608 classes at
    /// the speed), or `iso8608` with `gd0` (a measured road). By default, `white`.
    #[cfg_attr(
        feature = "clap",
        arg(long = "road", id = "road", value_name = "ROAD", required = false)
    )]
    pub model: String,
    /// Vehicle speed over an ISO 8608 road: `80km/h`, `22.2m/s` or a number of m/s; a
    /// list (comma-separated) maps each speed (a speed sweep). By default, 80 km/h.
    #[cfg_attr(feature = "clap", arg(long, value_parser = Speeds::flag))]
    pub speed: Option<Speeds>,
    /// Low-frequency cut-off of an ISO 8608 road, cycle/m, in [0, 1] (0: the pure
    /// velocity-white road). By default, 0.011.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("cutoff", "finite, ≥ 0 and ≤ 1 (cycle/m)")))]
    pub cutoff: Option<f64>,
    /// Gd(n0) of the road `iso8608` (a measured road), m³ at n0 = 0.1 cycle/m, in (0, 1].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("gd0", "finite, > 0 and ≤ 1 (m³)")))]
    pub gd0: Option<f64>,
    /// ISO 8608 waviness w, Gd(n) ∝ n^-w: 2 (the standard's), or 1 … 3.5 for a measured
    /// road (a bank of first-order states). By default, 2.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("waviness", "2 (the standard's) or 1 … 3.5")))]
    pub waviness: Option<f64>,
}

impl Default for RoadConfig {
    fn default() -> Self {
        Self { model: "white".into(), speed: None, cutoff: None, gd0: None, waviness: None }
    }
}

impl RoadConfig {
    /// The road at one speed (`analytic`, `simulate`): a list of speeds is refused, and so
    /// is a setting that does not apply to the road's family (the planner's
    /// `check_applies`).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the setting, or the road model's own errors.
    pub fn one(&self) -> Result<std::sync::Arc<dyn RoadModel>, SimError> {
        if let Some(Speeds::Many(list)) = &self.speed
            && list.len() > 1
        {
            let text: Vec<String> = list
                .iter()
                .map(|s| match s {
                    SpeedText::Text(t) => t.clone(),
                    SpeedText::Mps(v) => v.to_string(),
                })
                .collect();
            return Err(invalid(
                "speed",
                text.join(","),
                "must be one speed here (a sweep is for `map`)",
            ));
        }
        let cfg = MapConfig { road: self.clone(), ..MapConfig::default() };
        let road = cfg.road_at(0)?;
        Planner::new(&*road).estimator().check_applies(&self.given(), &self.model, "")?;
        Ok(road)
    }

    /// The settings given beside the model, as written: what the planner checks apply to
    /// the road's family.
    fn given(&self) -> Vec<(&'static str, String)> {
        let number = |v: Option<f64>| v.map(|v| v.to_string());
        let speed = self.speed.as_ref().map(|s| match &s.list()[..] {
            [SpeedText::Text(t)] => t.clone(),
            [SpeedText::Mps(v)] => v.to_string(),
            list => format!("{} speeds", list.len()),
        });
        [
            ("speed", speed),
            ("cutoff", number(self.cutoff)),
            ("gd0", number(self.gd0)),
            ("waviness", number(self.waviness)),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }
}

/// One speed or a list of them, as written: text with a unit (`80km/h`, `22.2m/s`) or a
/// number of m/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Speeds {
    /// One speed.
    One(SpeedText),
    /// A sweep.
    Many(Vec<SpeedText>),
}

/// A speed as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SpeedText {
    /// With a unit, `80km/h` or `22.2m/s`.
    Text(String),
    /// m/s.
    Mps(f64),
}

/// The fastest vehicle speed a road is mapped at, m/s (540 km/h).
pub const MAX_SPEED: f64 = 150.0;

impl SpeedText {
    /// The speed in m/s and a label for file names (`80kmh`, `22.2ms`).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `speed`.
    pub fn parse(&self) -> Result<(f64, String), SimError> {
        let (text, number, scale, unit) = match self {
            SpeedText::Mps(v) => (v.to_string(), *v, 1.0, "ms"),
            SpeedText::Text(t) => {
                let t = t.trim();
                let lower = t.to_ascii_lowercase();
                let (num, scale, unit) = if let Some(n) = lower.strip_suffix("km/h") {
                    (n.to_string(), 1.0 / 3.6, "kmh")
                } else if let Some(n) = lower.strip_suffix("m/s") {
                    (n.to_string(), 1.0, "ms")
                } else {
                    (lower.clone(), 1.0, "ms")
                };
                let v = num.trim().parse::<f64>().unwrap_or(f64::NAN);
                (t.to_string(), v, scale, unit)
            }
        };
        let mps = number * scale;
        if !(mps.is_finite() && mps > 0.0 && mps <= MAX_SPEED) {
            return Err(invalid(
                "speed",
                text,
                format!(
                    "must be a speed in (0, {MAX_SPEED}] m/s, written as 80km/h, 22.2m/s or a \
                     number of m/s"
                ),
            ));
        }
        Ok((mps, format!("{number}{unit}")))
    }
}

impl Speeds {
    /// A flag's speeds: one, or a comma-separated list (a sweep). Each is checked where
    /// the road is made ([`SpeedText::parse`]), as a file's.
    ///
    /// # Errors
    /// None: the text is kept as written.
    pub fn flag(text: &str) -> Result<Speeds, String> {
        let list: Vec<SpeedText> = text.split(',').map(|s| SpeedText::Text(s.into())).collect();
        Ok(match <[SpeedText; 1]>::try_from(list) {
            Ok([one]) => Speeds::One(one),
            Err(list) => Speeds::Many(list),
        })
    }

    /// Every speed as written.
    pub fn list(&self) -> Vec<SpeedText> {
        match self {
            Speeds::One(s) => vec![s.clone()],
            Speeds::Many(v) => v.clone(),
        }
    }
}

/// The flags that set run lengths with a meaning of their own (`--duration` is every law's,
/// where a file's `duration` leaves Groundhook its study's 1200 s).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct DurationFlags {
    /// Simulated time per run, s, for every law (by default 600; Groundhook 1200).
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("duration", "finite and > 0 s")))]
    pub duration: Option<f64>,
    /// One law's simulated time per run, LAW=SECONDS (repeatable, or comma-separated).
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ',', value_parser = law_duration))]
    pub law_duration: Vec<(Control, f64)>,
    /// Groundhook's simulated time per run, s (the same as `--law-duration
    /// groundhook=S`).
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true, value_parser = real("groundhook_duration", "finite and > 0 s")))]
    pub groundhook_duration: Option<f64>,
}

/// A parser of `LAW=SECONDS`.
///
/// # Errors
/// Not a law and a finite number > 0, named as `law-duration`.
pub fn law_duration(pair: &str) -> Result<(Control, f64), String> {
    let bad = |why: String| invalid("law-duration", pair, why).to_string();
    let (law, seconds) = pair
        .split_once('=')
        .ok_or_else(|| bad("must be LAW=SECONDS, e.g. groundhook=1200".into()))?;
    let law: Control = law.trim().parse().map_err(bad)?;
    match seconds.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok((law, v)),
        _ => Err(bad("the seconds must be a finite number > 0".into())),
    }
}

impl DurationFlags {
    /// Lays the flags over `cfg`: `--duration` first (every law), then
    /// `--groundhook-duration` (the older key, over the file's table), then each
    /// `--law-duration`.
    pub fn apply(&self, cfg: &mut MapConfig) {
        if let Some(v) = self.duration {
            cfg.set_every_duration(v);
        }
        if let Some(v) = self.groundhook_duration {
            // The older flag sets the older key (so its errors name it), over the file's
            // table.
            cfg.durations.remove(Control::Groundhook.name());
            cfg.groundhook_duration = Some(v);
        }
        for &(law, seconds) in &self.law_duration {
            cfg.durations.insert(law.name().to_string(), seconds);
        }
    }
}

impl Default for MapConfig {
    fn default() -> Self {
        let spec = MapSpec::default();
        Self {
            points: 41,
            ks_min: 1e2,
            ks_max: 1e5,
            cs_min: 1e2,
            cs_max: 1e5,
            runs: spec.runs,
            duration: STUDY_DURATION,
            durations: BTreeMap::new(),
            groundhook_duration: None,
            dt: spec.dt,
            integrator: spec.scheme,
            controllers: Control::STUDY.to_vec(),
            floor: spec.bounds.floor(),
            ceiling: spec.bounds.ceiling(),
            alpha: spec.bounds.alpha(),
            seed: spec.seed,
            ms: spec.vehicle.ms,
            mu: spec.vehicle.mu,
            kt: spec.vehicle.kt,
            variance_reduction: VarianceReduction::None,
            road: RoadConfig::default(),
            max_sag: None,
            max_travel: None,
            max_lift_off: None,
            refine: false,
            precision: None,
            min_runs: Precision::default().min_runs,
            max_runs: Precision::default().max_runs,
            precision_objectives: Targets::Study,
            out: "ridemap-out".into(),
            dpi: DEFAULT_DPI,
            formats: None,
        }
    }
}

impl MapConfig {
    /// Parses a TOML file's text. A setting out of range is reported with the line it is
    /// on.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] (syntax, unknown key, wrong type, or out of range).
    pub fn from_toml(text: &str, file: &str) -> Result<Self, SimError> {
        Self::from_toml_over(&Self::default(), text, file)
    }

    /// As [`MapConfig::from_toml`], the file's keys laid over `base` (a command's own
    /// defaults: `optimize`'s 9 × 9 start map) instead of the study's.
    ///
    /// # Errors
    /// As [`MapConfig::from_toml`].
    pub fn from_toml_over(base: &MapConfig, text: &str, file: &str) -> Result<Self, SimError> {
        let syntax = |e: toml::de::Error| {
            // The parser quotes the offending line: cut it, so that a huge line does not
            // fill the terminal.
            let mut message = e.to_string().trim_end().to_string();
            if message.chars().count() > 600 {
                message = message.chars().take(600).collect::<String>() + " …";
            }
            invalid("config", file, format!("a valid ridemap map TOML file: {message}"))
        };
        // Read alone first, so that a syntax, key or type error is quoted at its line.
        toml::from_str::<MapConfig>(text).map_err(syntax)?;
        let table: toml::Table = toml::from_str(text).map_err(syntax)?;
        let cfg = base.over(table).map_err(|e| invalid("config", file, e))?;
        cfg.validate().map_err(|e| {
            // Every error that names a field gets the line that sets it.
            let (field, value, allowed) = match e {
                SimError::InvalidSetting { field, value, allowed } => (field, value, allowed),
                SimError::Control(ControlError::InvalidBound { field, value, allowed }) => {
                    (field.to_string(), value.to_string(), allowed)
                }
                SimError::Model(ModelError::InvalidParameter { field, value, unit }) => (
                    field.to_string(),
                    value.to_string(),
                    format!("it must be finite and > 0 ({unit})"),
                ),
                SimError::Road(RoadError::OutOfRange { field, value, allowed }) => {
                    (field.to_string(), value.to_string(), allowed)
                }
                SimError::Road(RoadError::Unknown(name)) => {
                    let e = RoadError::Unknown(name.clone()).to_string();
                    let allowed =
                        e.split_once(" is out of range: ").map_or(e.clone(), |p| p.1.into());
                    ("road".to_string(), name, allowed)
                }
                other => return other,
            };
            // The key that sets the field: its last part (`durations.skyhook`: `skyhook`);
            // the road's model is `model` in `[road]`.
            let key = match field.rsplit('.').next().unwrap_or(&field) {
                "road" => "model".to_string(),
                k => k.replace('-', "_"),
            };
            let line = text
                .lines()
                .position(|l| l.split('=').next().is_some_and(|k| k.trim() == key))
                .map(|i| format!(" ({file}, line {})", i + 1))
                .unwrap_or_default();
            SimError::InvalidSetting { field, value, allowed: format!("{allowed}{line}") }
        })?;
        Ok(cfg)
    }

    /// These settings with `keys` (a TOML file's, or the Python package's keywords) laid
    /// over them: a key replaces the value, a table (`[road]`, `[durations]`) is laid over
    /// key by key. Unknown keys are refused; ranges are checked by
    /// [`MapConfig::validate`].
    ///
    /// # Errors
    /// serde's message naming an unknown key or a value of the wrong type.
    pub fn over(&self, keys: toml::Table) -> Result<MapConfig, String> {
        setting::lay_over(self, keys)
    }

    /// Sets every law's duration (the `--duration` flag): `duration` and every per-law
    /// duration.
    pub fn set_every_duration(&mut self, seconds: f64) {
        self.duration = seconds;
        self.groundhook_duration = None;
        self.durations = Control::ALL.iter().map(|c| (c.name().to_string(), seconds)).collect();
    }

    /// The simulated time per run of `law`, s.
    pub fn duration_of(&self, law: Control) -> f64 {
        let legacy = (law == Control::Groundhook).then_some(self.groundhook_duration).flatten();
        self.durations
            .get(law.name())
            .copied()
            .or(legacy)
            .or(law.study_duration())
            .unwrap_or(self.duration)
    }

    /// Checks every setting, naming the first bad one with its value and allowed range.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`].
    pub fn validate(&self) -> Result<(), SimError> {
        if !(2..=501).contains(&self.points) {
            return Err(invalid("points", self.points, "must be in [2, 501] per axis"));
        }
        for (field, v) in [
            ("ks_min", self.ks_min),
            ("ks_max", self.ks_max),
            ("cs_min", self.cs_min),
            ("cs_max", self.cs_max),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, v, "must be finite and > 0"));
            }
        }
        if self.ks_max <= self.ks_min {
            return Err(invalid("ks_max", self.ks_max, "must be > ks_min"));
        }
        if self.cs_max <= self.cs_min {
            return Err(invalid("cs_max", self.cs_max, "must be > cs_min"));
        }
        if self.runs < 2 {
            return Err(invalid(
                "runs",
                self.runs,
                "must be ≥ 2 (a standard error needs two runs)",
            ));
        }
        let mut durations = vec![("duration".to_string(), self.duration)];
        if let Some(g) = self.groundhook_duration {
            durations.push(("groundhook_duration".into(), g));
        }
        for (law, &d) in &self.durations {
            if law.parse::<Control>().is_err() {
                return Err(invalid(
                    format!("durations.{law}"),
                    d,
                    format!("the key must be a law: {}", Control::names()),
                ));
            }
            durations.push((format!("durations.{law}"), d));
        }
        for (field, v) in durations {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, v, "must be finite and > 0 s"));
            }
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return Err(invalid("dt", self.dt, "must be in (0, 0.1] s"));
        }
        let road = self.road_at(0)?;
        let estimator = Planner::new(&*road).estimator();
        // The records' step: the spectral band's (dt ≤ 0.02 s) on the white road, the
        // weighted acceleration's (dt ≤ 2.5e-3 s) on a physical one.
        estimator.check_dt(self.dt, &SpectralSpec::default())?;
        if self.controllers.is_empty() {
            return Err(invalid(
                "controllers",
                "[]",
                format!("must name at least one of {}", Control::names()),
            ));
        }
        for (i, law) in self.controllers.iter().enumerate() {
            // As the engine's spec checks it, here so that a file's error gets its line.
            if self.controllers[..i].contains(law) {
                return Err(invalid("controllers", law, "must name each law at most once"));
            }
        }
        Bounds::new(self.floor, self.ceiling)?.with_alpha(self.alpha)?;
        if let Some(p) = self.precision()? {
            p.validate()?;
        }
        Vehicle { ms: self.ms, mu: self.mu, kt: self.kt }.validate()?;
        let speeds = self.speeds()?;
        for (i, (v, label)) in speeds.iter().enumerate() {
            if speeds[..i].iter().any(|(w, _)| w == v) {
                return Err(invalid("speed", label, "must name each speed at most once"));
            }
        }
        let constraints = self.constraints();
        constraints.validate()?;
        let number = |v: Option<f64>| v.map(|v| v.to_string());
        let mut set = self.road.given();
        set.extend(
            [
                ("max_sag", number(self.max_sag)),
                ("max_travel", number(self.max_travel)),
                ("max_lift_off", number(self.max_lift_off)),
            ]
            .into_iter()
            .filter_map(|(k, v)| v.map(|v| (k, v))),
        );
        estimator.check_applies(
            &set,
            &self.road.model,
            " (the white road's objectives are per unit road PSD)",
        )?;
        // Last, as the field is: with several bad settings, the first in the file's order
        // is named.
        let dpi = DPI_RANGE;
        if !dpi.contains(&self.dpi) {
            let allowed = format!("must be in [{}, {}] dots per inch", dpi.start(), dpi.end());
            return Err(invalid("dpi", self.dpi, allowed));
        }
        self.formats()?;
        Ok(())
    }

    /// The formats to write.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `formats`, a name that is not a format, and the
    /// formats there are.
    pub fn formats(&self) -> Result<crate::map::Formats, SimError> {
        crate::map::Formats::named(self.formats.as_deref())
    }

    /// The speeds mapped, m/s, with their labels: the road's `speed` (a list for a sweep),
    /// 80 km/h by default.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `speed`.
    pub fn speeds(&self) -> Result<Vec<(f64, String)>, SimError> {
        let list = match &self.road.speed {
            Some(s) => s.list(),
            None => vec![SpeedText::Text("80km/h".into())],
        };
        if list.is_empty() {
            return Err(invalid("speed", "[]", "must name at least one speed"));
        }
        list.iter().map(SpeedText::parse).collect()
    }

    /// Whether the settings map more than one speed.
    pub fn is_sweep(&self) -> bool {
        matches!(&self.road.speed, Some(Speeds::Many(v)) if v.len() > 1)
    }

    /// The road at the `i`-th speed.
    ///
    /// # Errors
    /// The road model's own errors, naming the setting.
    pub fn road_at(&self, i: usize) -> Result<std::sync::Arc<dyn RoadModel>, SimError> {
        let mut settings = RoadSettings::default();
        let speeds = self.speeds()?;
        settings.speed = speeds.get(i).map_or(settings.speed, |s| s.0);
        if let Some(c) = self.road.cutoff {
            settings.cutoff = c;
        }
        settings.gd0 = self.road.gd0;
        if let Some(w) = self.road.waviness {
            settings.waviness = w;
        }
        Ok(by_name(&self.road.model, &settings)?)
    }

    /// The design constraints.
    pub fn constraints(&self) -> Constraints {
        Constraints {
            max_sag: self.max_sag,
            max_travel: self.max_travel,
            max_lift_off: self.max_lift_off,
        }
    }

    /// The engine's typed specification of these settings, to run on `parallelism`.
    ///
    /// # Errors
    /// As [`MapConfig::validate`], and the engine's own checks.
    pub fn to_spec(&self, parallelism: Parallelism) -> Result<MapSpec, SimError> {
        self.to_spec_at(parallelism, 0)
    }

    /// The precision target with its run counts, if set.
    ///
    /// # Errors
    /// A precision that is not a fraction in (0, 1].
    pub fn precision(&self) -> Result<Option<Precision>, SimError> {
        Ok(self.precision.map(|p| {
            Precision::new(p.0)
                .with_runs(self.min_runs, self.max_runs)
                .with_objectives(self.precision_objectives)
        }))
    }

    /// The engine's typed specification at the `i`-th speed of a sweep.
    ///
    /// # Errors
    /// As [`MapConfig::to_spec`].
    pub fn to_spec_at(&self, parallelism: Parallelism, i: usize) -> Result<MapSpec, SimError> {
        self.validate()?;
        let axis = |lo: f64, hi: f64, field: &str| {
            LogAxis::new(lo, hi, self.points).map_err(|e| invalid(field, lo, e.to_string()))
        };
        let laws = self
            .controllers
            .iter()
            .map(|&law| LawRun { law, duration: self.duration_of(law) })
            .collect();
        let spec = MapSpec {
            grid: Grid {
                ks: axis(self.ks_min, self.ks_max, "ks_min")?,
                cs: axis(self.cs_min, self.cs_max, "cs_min")?,
            },
            vehicle: Vehicle { ms: self.ms, mu: self.mu, kt: self.kt },
            laws,
            runs: self.runs,
            scheme: self.integrator,
            dt: self.dt,
            bounds: Bounds::new(self.floor, self.ceiling)?.with_alpha(self.alpha)?,
            road: self.road_at(i)?,
            spectral: SpectralSpec::default(),
            seed: self.seed,
            variance_reduction: self.variance_reduction,
            constraints: self.constraints(),
            parallelism,
            precision: self.precision()?,
        };
        spec.validate()?;
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_study() {
        let c = MapConfig::default();
        assert_eq!((c.points, c.runs, c.duration), (41, 7, 600.0));
        assert_eq!(c.duration_of(Control::Groundhook), 1200.0);
        assert_eq!((c.dt, c.floor, c.ceiling), (1e-4, 0.5, 1.5));
        c.validate().unwrap();
        assert_eq!(MapConfig::from_toml("", "x.toml").unwrap(), c);
        let spec = c.to_spec(Parallelism::Global).unwrap();
        let d: Vec<(Control, f64)> = spec.laws.iter().map(|r| (r.law, r.duration)).collect();
        let want: Vec<(Control, f64)> =
            MapSpec::default().laws.iter().map(|r| (r.law, r.duration)).collect();
        assert_eq!(d, want);
    }

    /// The old key still works; the per-law table wins over it; `duration` alone leaves
    /// Groundhook at its study duration, as it always did; `--duration` sets every law.
    #[test]
    fn per_law_durations() {
        let c = MapConfig::from_toml("groundhook_duration = 900\n", "m.toml").unwrap();
        assert_eq!(c.duration_of(Control::Groundhook), 900.0);
        let c = MapConfig::from_toml(
            "duration = 300\ngroundhook_duration = 900\n[durations]\ngroundhook = 700\nskyhook = 450\n",
            "m.toml",
        )
        .unwrap();
        assert_eq!(Control::STUDY.map(|l| c.duration_of(l)), [300.0, 450.0, 700.0]);
        let c = MapConfig::from_toml("duration = 300\n", "m.toml").unwrap();
        assert_eq!(Control::STUDY.map(|l| c.duration_of(l)), [300.0, 300.0, 1200.0]);
        let mut c = c;
        c.set_every_duration(50.0);
        assert_eq!(Control::STUDY.map(|l| c.duration_of(l)), [50.0; 3]);
        let e =
            MapConfig::from_toml("[durations]\nskyhok = 10\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`durations.skyhok` = 10") && e.contains("line 2"), "{e}");
        let e =
            MapConfig::from_toml("[durations]\nskyhook = -1\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`durations.skyhook` = -1") && e.contains("line 2"), "{e}");
    }

    /// A file's keys lie over a command's own defaults (`optimize`'s 9 × 9 start map): a
    /// key the file sets wins, one it leaves keeps the base's; `[road]` is laid key by
    /// key; the typed values come out typed.
    #[test]
    fn a_file_lies_over_a_base() {
        let base = MapConfig { points: 9, runs: 4, ..MapConfig::default() };
        let c = MapConfig::from_toml_over(&base, "runs = 3\n", "m.toml").unwrap();
        assert_eq!((c.points, c.runs), (9, 3));
        let c = MapConfig::from_toml_over(&base, "points = 5\n", "m.toml").unwrap();
        assert_eq!((c.points, c.runs), (5, 4));
        let base = MapConfig {
            road: RoadConfig {
                model: "iso8608:C".into(),
                cutoff: Some(0.0),
                ..RoadConfig::default()
            },
            ..MapConfig::default()
        };
        let text = "integrator = \"rk4\"\ncontrollers = [\"skyhook\"]\nprecision = \"5%\"\n\
                    variance_reduction = \"control-variate\"\n[road]\nwaviness = 2.5\n";
        let c = MapConfig::from_toml_over(&base, text, "m.toml").unwrap();
        assert_eq!(c.integrator, Scheme::Rk4);
        assert_eq!(c.controllers, vec![Control::Skyhook]);
        assert_eq!(c.precision, Some(Fraction(0.05)));
        assert_eq!(c.variance_reduction, VarianceReduction::ControlVariate);
        assert_eq!(
            (c.road.model.as_str(), c.road.cutoff, c.road.waviness),
            ("iso8608:C", Some(0.0), Some(2.5))
        );
        // Written out and read back, the settings are the same (a manifest's settings).
        let text = toml::to_string(&c).unwrap();
        assert_eq!(MapConfig::from_toml(&text, "again.toml").unwrap(), c);
        let e = MapConfig::default()
            .over(toml::Table::from_iter([("pionts".to_string(), toml::Value::Integer(3))]));
        assert!(e.unwrap_err().contains("pionts"));
    }

    #[test]
    fn toml_errors_name_the_key_and_line() {
        let e = MapConfig::from_toml("runs = 3\npoints = 1\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`points` = 1") && e.contains("m.toml, line 2"), "{e}");
        let e = MapConfig::from_toml("pionts = 9\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("unknown field") && e.contains("pionts") && e.contains("line 1"), "{e}");
        let e =
            MapConfig::from_toml("controllers = [\"sky\"]\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`controllers` = sky"), "{e}");
        // Errors of the bounds and the vehicle name their line too (issue 11).
        let e = MapConfig::from_toml("runs = 3\nfloor = 0.9\nceiling = 0.5\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`ceiling` = 0.5") && e.contains("m.toml, line 3"), "{e}");
        let e = MapConfig::from_toml("\nms = 0\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`ms` = 0") && e.contains("m.toml, line 2"), "{e}");
        // A bad line in a huge file is quoted, not echoed whole.
        let huge = format!("points = [{}\n", "1,".repeat(2_000_000));
        let e = MapConfig::from_toml(&huge, "big.toml").unwrap_err().to_string();
        assert!(e.len() < 1000, "{} bytes", e.len());
    }
}
