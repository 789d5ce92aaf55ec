//! The command line's arguments (clap): the commands, their flags and the parsers that
//! name the flag, the value and the allowed range.

use clap::{Args, Parser, Subcommand};
use ridemap_app::map::{self, MapConfig};
use ridemap_engine::control::Control;
use ridemap_engine::integrators::{OutputSet, Scheme};
use ridemap_engine::model::QuarterCarParams;
use ridemap_engine::plan::Planner;
use ridemap_engine::{SimError, Vehicle, invalid};

use crate::{bounds, optimize};

/// Response maps of a quarter-vehicle suspension (passive, Skyhook, Groundhook).
#[derive(Debug, Parser)]
#[command(name = "ridemap", version, about)]
pub(crate) struct Cli {
    /// Threads to spread the work over (default: every core). Results are the same bits
    /// whatever the count.
    #[arg(long, allow_negative_numbers = true, value_parser = whole("threads", 1), global = true)]
    pub(crate) threads: Option<usize>,
    /// Most memory a command may use, e.g. 4G or 512M (default: what the system reports
    /// available); a run estimated to need more is refused before it starts.
    #[arg(long, global = true)]
    pub(crate) max_memory: Option<String>,
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Exact analytic objectives of the passive car at one (k_s, c_s).
    Analytic {
        #[command(flatten)]
        car: CarArgs,
        #[command(flatten)]
        road: RoadArgs,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Time-domain simulation at one (k_s, c_s): mean squares with standard errors.
    Simulate(SimulateArgs),
    /// Response maps over a (k_s, c_s) grid. With no arguments, the study's configuration:
    /// 41 × 41 log grid over [1e2, 1e5]², Euler at dt = 1e-4 s, 7 runs × 600 s (Groundhook
    /// 1200 s), bounds 0.5 / 1.5, the study's three laws (passive, skyhook, groundhook).
    #[command(after_long_help = map_settings())]
    Map(MapArgs),
    /// Puts the shards of one map (`map --shard I/N`) together: the same products as one
    /// run of the map, bit for bit.
    Merge(MergeArgs),
    /// The continuous optimum of one objective for one law: Nelder–Mead over (ln k_s,
    /// ln c_s) inside the grid's box from the best cell of a start map (default 9 × 9),
    /// on the map's roads (common random numbers) and then a final evaluation with more
    /// roads; or on the exact values of the passive car (--exact).
    Optimize(optimize::OptimizeArgs),
    /// The bounds study: a semi-active law's floor and ceiling factors swept at one design
    /// point (or at the law's refined comfort optimum), every objective as a percentage of
    /// the passive car on the same roads; bounds.csv, summary.md and figures in --out.
    Bounds(bounds::BoundsArgs),
    /// The kernel alone over one shared road: lane-steps per second.
    Bench {
        /// Damper law.
        #[arg(long, default_value = "passive", help = law_help())]
        control: Control,
        /// Grid points (lanes).
        #[arg(long, allow_negative_numbers = true, value_parser = whole("points", 1), default_value_t = 4096)]
        points: usize,
        /// Steps per lane, timed after an untimed warm-up of a quarter of them (at most
        /// 250 000).
        #[arg(long, value_parser = real("steps", "a whole number in [1, 1e13]"), default_value_t = 1e5)]
        steps: f64,
        /// Integrator: euler or rk4.
        #[arg(long, default_value = "euler")]
        integrator: Scheme,
        /// Also record triangular averages every this many steps, as a map does (200 at
        /// the default dt; 10 on a physical road); by default, the plain kernel.
        #[arg(long, allow_negative_numbers = true, value_parser = whole("record", 1))]
        record: Option<usize>,
        /// The outputs accumulated: study (x_s, a_s; the white road's) or physical (a_s,
        /// travel, tyre deflection; an ISO 8608 road's).
        #[arg(long, default_value = "study", value_parser = output_set)]
        outputs: OutputSet,
        /// Print one JSON object instead of a line.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub(crate) struct CarArgs {
    /// Suspension stiffness k_s, N/m.
    #[arg(long, value_parser = real("ks", "finite and > 0 (N/m)"), allow_negative_numbers = true)]
    pub(crate) ks: f64,
    /// Suspension damping c_s (nominal for semi-active laws), N·s/m.
    #[arg(long, value_parser = real("cs", "finite and > 0 (N·s/m)"), allow_negative_numbers = true)]
    pub(crate) cs: f64,
    /// Sprung mass M_s, kg.
    #[arg(long, value_parser = real("ms", "finite and > 0 (kg)"), default_value_t = 250.0, allow_negative_numbers = true)]
    pub(crate) ms: f64,
    /// Unsprung mass M_u, kg.
    #[arg(long, value_parser = real("mu", "finite and > 0 (kg)"), default_value_t = 25.0, allow_negative_numbers = true)]
    pub(crate) mu: f64,
    /// Tyre stiffness k_u, N/m.
    #[arg(long, value_parser = real("kt", "finite and > 0 (N/m)"), default_value_t = 1e5, allow_negative_numbers = true)]
    pub(crate) kt: f64,
}

impl CarArgs {
    pub(crate) fn params(&self) -> QuarterCarParams {
        QuarterCarParams { ms: self.ms, mu: self.mu, kt: self.kt, ks: self.ks, cs: self.cs }
    }

    pub(crate) fn vehicle(&self) -> Vehicle {
        Vehicle { ms: self.ms, mu: self.mu, kt: self.kt }
    }
}

/// The road of `analytic` and `simulate`.
#[derive(Debug, Args)]
pub(crate) struct RoadArgs {
    /// Road model: white (the study's), iso8608:A … iso8608:H (ISO 8608 classes at
    /// --speed), or iso8608 with --gd0 (a measured road).
    #[arg(long, default_value = "white")]
    pub(crate) road: String,
    /// Vehicle speed on an ISO 8608 road: 80km/h, 22.2m/s or a number of m/s (default
    /// 80km/h).
    #[arg(long)]
    pub(crate) speed: Option<String>,
    /// Low-frequency cut-off of an ISO 8608 road, cycle/m; 0 for the pure velocity-white
    /// road (default 0.011).
    #[arg(long, value_parser = real("cutoff", "finite, ≥ 0 and ≤ 1 (cycle/m)"), allow_negative_numbers = true)]
    pub(crate) cutoff: Option<f64>,
    /// Gd(n0) of the road iso8608 (a measured road), m³ at n0 = 0.1 cycle/m.
    #[arg(long, value_parser = real("gd0", "finite, > 0 and ≤ 1 (m³)"), allow_negative_numbers = true)]
    pub(crate) gd0: Option<f64>,
    /// Waviness w of an ISO 8608 road, Gd(n) ∝ n^-w: 2 (the standard's, the default), or
    /// 1 … 3.5 for a measured road (a bank of first-order states).
    #[arg(long, value_parser = real("waviness", "2 (the standard's) or 1 … 3.5"), allow_negative_numbers = true)]
    pub(crate) waviness: Option<f64>,
}

impl RoadArgs {
    /// The road, through the map's settings (the same names, ranges and errors).
    pub(crate) fn road(
        &self,
    ) -> Result<std::sync::Arc<dyn ridemap_engine::roads::RoadModel>, SimError> {
        let mut cfg = MapConfig::default();
        self.apply(&mut cfg.road)?;
        let road = cfg.road_at(0)?;
        let given: Vec<(&str, String)> = [
            ("speed", self.speed.clone()),
            ("cutoff", self.cutoff.map(|v| v.to_string())),
            ("gd0", self.gd0.map(|v| v.to_string())),
            ("waviness", self.waviness.map(|v| v.to_string())),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect();
        Planner::new(&*road).estimator().check_applies(&given, &self.road, "")?;
        Ok(road)
    }

    pub(crate) fn apply(&self, road: &mut map::RoadConfig) -> Result<(), SimError> {
        road.model = self.road.clone();
        if let Some(s) = &self.speed {
            if s.contains(',') {
                return Err(invalid("speed", s, "must be one speed here (a sweep is for `map`)"));
            }
            road.speed = Some(map::Speeds::One(map::SpeedText::Text(s.clone())));
        }
        road.cutoff = self.cutoff.or(road.cutoff);
        road.gd0 = self.gd0.or(road.gd0);
        road.waviness = self.waviness.or(road.waviness);
        Ok(())
    }
}

#[derive(Debug, Args)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    pub(crate) car: CarArgs,
    #[command(flatten)]
    pub(crate) road: RoadArgs,
    /// Damper law.
    #[arg(long, default_value = "passive", help = law_help())]
    pub(crate) control: Control,
    /// Independent runs (roads), at least 2.
    #[arg(long, allow_negative_numbers = true, value_parser = whole("runs", 2), default_value_t = STUDY.runs)]
    pub(crate) runs: usize,
    /// Simulated time per run after the burn-in, s.
    #[arg(long, value_parser = real("duration", "finite and > 0 s"), default_value_t = STUDY.duration, allow_negative_numbers = true)]
    pub(crate) duration: f64,
    /// Time step, s.
    #[arg(long, value_parser = real("dt", "in (0, 0.1] s"), default_value_t = STUDY.dt, allow_negative_numbers = true)]
    pub(crate) dt: f64,
    /// Integrator: euler (the study's) or rk4.
    #[arg(long, default_value = "euler")]
    pub(crate) integrator: Scheme,
    /// Seed of the road streams.
    #[arg(long, allow_negative_numbers = true, value_parser = seed, default_value_t = STUDY.seed)]
    pub(crate) seed: u64,
    /// Burn-in before accumulating, s, or `auto` (until the start from rest has died
    /// out to 1e-3 of the stationary covariance, at most 10 % of the duration).
    #[arg(long, default_value = "auto", allow_negative_numbers = true)]
    pub(crate) burn_in: String,
    /// Semi-active floor, as a factor of c_s.
    #[arg(long, value_parser = real("floor", "finite and > 0 (a factor of c_s)"), default_value_t = STUDY.floor, allow_negative_numbers = true)]
    pub(crate) floor: f64,
    /// Semi-active ceiling, as a factor of c_s.
    #[arg(long, value_parser = real("ceiling", "finite and ≥ floor (a factor of c_s)"), default_value_t = STUDY.ceiling, allow_negative_numbers = true)]
    pub(crate) ceiling: f64,
    /// The hybrid law's blend α in [0, 1]: α Skyhook + (1 − α) Groundhook.
    #[arg(long, value_parser = real("alpha", "in [0, 1] (1: Skyhook, 0: Groundhook)"), default_value_t = STUDY.alpha, allow_negative_numbers = true)]
    pub(crate) alpha: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

/// `simulate`'s defaults: the study's settings, as for a map (the Python `simulate` reads
/// the same).
pub(crate) static STUDY: std::sync::LazyLock<MapConfig> =
    std::sync::LazyLock::new(MapConfig::default);

/// A parser of a whole-number flag that names the flag, the value and the range.
pub(crate) fn whole(
    field: &'static str,
    min: usize,
) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s: &str| match s.trim().parse::<usize>() {
        Ok(v) if v >= min => Ok(v),
        _ => Err(format!("`{field}` = {s} is out of range: it must be a whole number ≥ {min}")),
    }
}

/// A parser of a number flag that names the flag, the value and its range where the
/// text is not a number (the range itself is checked with the other settings, which name
/// it the same way).
pub(crate) fn real(
    field: &'static str,
    range: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{field}` = {s} is out of range: it must be a number, {range}"))
    }
}

/// As [`real`], for a whole-number flag whose range is checked with the settings.
pub(crate) fn count(
    field: &'static str,
    range: &'static str,
) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s: &str| {
        s.trim().parse::<usize>().map_err(|_| {
            format!("`{field}` = {s} is out of range: it must be a whole number {range}")
        })
    }
}

/// A parser of `--dpi`: a whole number in the figures' range, as a TOML file's `dpi`.
pub(crate) fn dpi(s: &str) -> Result<u32, String> {
    let range = ridemap_app::map::figures::DPI_RANGE;
    match s.trim().parse::<u32>() {
        Ok(v) if range.contains(&v) => Ok(v),
        _ => Err(format!(
            "`dpi` = {s} is out of range: must be in [{}, {}] dots per inch",
            range.start(),
            range.end()
        )),
    }
}

/// A parser of `--seed`: a whole number in [0, 2^64).
pub(crate) fn seed(s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| {
        format!("`seed` = {s} is out of range: it must be a whole number in [0, 2^64)")
    })
}

/// The `--control` help: every law of the registry.
pub(crate) fn law_help() -> String {
    format!("Damper law: {}", Control::names())
}

/// The settings of a `--config` TOML file, and the laws, for `map --help`.
pub(crate) fn map_settings() -> String {
    let laws: String =
        Control::ALL.iter().map(|l| format!("\n  {:<27} {}", l.name(), l.description())).collect();
    let corrected: Vec<&str> = ridemap_engine::objectives::OBJECTIVES
        .iter()
        .filter(|o| o.control_variate())
        .map(|o| o.name)
        .collect();
    format!(
        "Settings of a --config TOML file (flags override them), with defaults:
  points = 41                 grid points per axis, 2..=501
  ks_min = 1e2, ks_max = 1e5  suspension stiffness range, N/m (log-spaced)
  cs_min = 1e2, cs_max = 1e5  damping range, N·s/m (log-spaced)
  runs = 7                    independent roads per cell, ≥ 2 (≥ 3 with the control variate)
  duration = 600              s per run, for every law without a duration of its own
  [durations]                 s per run per law, e.g. groundhook = 1200 (the study's
                              Groundhook duration, used unless set); the older key
                              groundhook_duration = 1200 is still accepted
  dt = 1e-4                   time step, s, in (0, 0.02] (records of ≥ 50 Hz hold the
                              20 Hz spectral band at any dt); on a physical road at
                              most 2.5e-3 (Wk-weighted records of ≥ 400 Hz)
  integrator = \"euler\"        euler or rk4
  controllers = [{}]
  floor = 0.5, ceiling = 1.5  semi-active bounds, factors of c_s
  alpha = 0.5                 the hybrid law's blend: α Skyhook + (1 − α) Groundhook
  seed = 1                    road streams
  ms = 250, mu = 25, kt = 1e5 masses (kg) and tyre stiffness (N/m)
  variance_reduction = \"none\" none or control-variate: semi-active {}
                              corrected by the passive car on the same roads
  max_sag, max_travel         constraints on a physical road: static deflection (m),
  max_lift_off                working space for 3 × travel_rms (m), lift-off probability
  refine = false              also refine every law's optima by simulation (the passive
                              exact optima are refined in every map)
  precision = \"20%\"          precision-targeted sampling (runs unused): every cell runs
  min_runs = 5, max_runs = 64 min_runs roads, then more until each targeted objective's
  precision_objectives =      95 % half-width is within the target, or max_runs;
    \"study\"                   targeted: study (rms_h1, roadhold; on a physical road
                              acc_w_rms, tyre_load_rms) or all (every minimised)
  out = \"ridemap-out\"         output directory
  formats = [\"csv\", \"netcdf\"] output formats: csv, npy, netcdf, summary, figures,
                              report (default every one; manifest.json always)
  [road]                      the road, by default the study's white one:
  model = \"white\"             white, iso8608:A … iso8608:H, or iso8608 (with gd0)
  speed = \"80km/h\"            on an ISO 8608 road; 22.2m/s or a number of m/s; a list
                              [\"30km/h\", \"60km/h\"] maps each speed
  cutoff = 0.011              first-order low-frequency cut-off, cycle/m (0: none)
  gd0                         Gd(n0) of the road iso8608, m³ at n0 = 0.1 cycle/m
  waviness = 2                w in Gd(n) ∝ n^-w: 2, or 1 … 3.5 (not 2 … 2.05) for a
                              measured road, then a bank of first-order states
An unknown key or an out-of-range value is an error naming the key, the value, the
allowed range and its line in the file.

Laws:{laws}",
        Control::STUDY.iter().map(|l| format!("\"{l}\"")).collect::<Vec<_>>().join(", "),
        corrected.join(", ")
    )
}

#[derive(Debug, Args)]
pub(crate) struct MapArgs {
    /// TOML file setting any of the map's settings (see `MapConfig`); flags override it.
    #[arg(long)]
    pub(crate) config: Option<std::path::PathBuf>,
    /// Grid points per axis (default 41).
    #[arg(long, allow_negative_numbers = true, value_parser = whole("points", 2))]
    pub(crate) points: Option<usize>,
    /// Runs (roads) per cell (default 7).
    #[arg(long, allow_negative_numbers = true, value_parser = whole("runs", 2))]
    pub(crate) runs: Option<usize>,
    /// Simulated time per run, s, for every law (default 600; Groundhook 1200).
    #[arg(long, value_parser = real("duration", "finite and > 0 s"), allow_negative_numbers = true)]
    pub(crate) duration: Option<f64>,
    /// One law's simulated time per run, LAW=SECONDS (repeatable, or comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub(crate) law_duration: Vec<String>,
    /// Groundhook's simulated time per run, s (the same as --law-duration groundhook=S).
    #[arg(long, value_parser = real("groundhook_duration", "finite and > 0 s"), allow_negative_numbers = true)]
    pub(crate) groundhook_duration: Option<f64>,
    /// Comma-separated laws (default: the study's passive, skyhook, groundhook; `map --help` lists every law).
    #[arg(long, value_delimiter = ',')]
    pub(crate) controllers: Option<Vec<String>>,
    /// Seed of the road streams (default 1).
    #[arg(long, allow_negative_numbers = true, value_parser = seed)]
    pub(crate) seed: Option<u64>,
    /// Semi-active variance reduction: none or control-variate (default none).
    #[arg(long)]
    pub(crate) variance_reduction: Option<String>,
    /// Precision-targeted sampling: runs are added per cell until every minimised
    /// objective's 95 % half-width is within this fraction of its value, e.g. 20% or 0.05
    /// (--runs is then unused; see --min-runs, --max-runs).
    #[arg(long)]
    pub(crate) precision: Option<String>,
    /// With --precision: runs of every cell before its first check (default 5, ≥ 3).
    #[arg(long, value_parser = count("min_runs", "in [3, 10000]"), allow_negative_numbers = true)]
    pub(crate) min_runs: Option<usize>,
    /// With --precision: the most runs a cell takes (default 64).
    #[arg(long, value_parser = count("max_runs", "in [min_runs, 10000]"), allow_negative_numbers = true)]
    pub(crate) max_runs: Option<usize>,
    /// With --precision: the objectives it applies to, study (comfort and road holding:
    /// rms_h1 and roadhold, the study's f1 and f2, or acc_w_rms and tyre_load_rms on a
    /// physical road; the default) or all (every minimised objective).
    #[arg(long)]
    pub(crate) precision_objectives: Option<String>,
    /// Road model: white (the study's, the default), iso8608:A … iso8608:H (ISO 8608
    /// classes at --speed), or iso8608 with --gd0 (a measured road).
    #[arg(long)]
    pub(crate) road: Option<String>,
    /// Vehicle speed on an ISO 8608 road: 80km/h, 22.2m/s or a number of m/s; a
    /// comma-separated list maps each speed (a sweep) (default 80km/h).
    #[arg(long, value_delimiter = ',')]
    pub(crate) speed: Option<Vec<String>>,
    /// Low-frequency cut-off of an ISO 8608 road, cycle/m; 0 for the pure velocity-white
    /// road (default 0.011).
    #[arg(long, value_parser = real("cutoff", "finite, ≥ 0 and ≤ 1 (cycle/m)"), allow_negative_numbers = true)]
    pub(crate) cutoff: Option<f64>,
    /// Gd(n0) of the road iso8608 (a measured road), m³ at n0 = 0.1 cycle/m.
    #[arg(long, value_parser = real("gd0", "finite, > 0 and ≤ 1 (m³)"), allow_negative_numbers = true)]
    pub(crate) gd0: Option<f64>,
    /// Waviness w of an ISO 8608 road, Gd(n) ∝ n^-w: 2 (the standard's, the default), or
    /// 1 … 3.5 for a measured road (a bank of first-order states).
    #[arg(long, value_parser = real("waviness", "2 (the standard's) or 1 … 3.5"), allow_negative_numbers = true)]
    pub(crate) waviness: Option<f64>,
    /// The hybrid law's blend α in [0, 1]: α Skyhook + (1 − α) Groundhook (default 0.5).
    #[arg(long, value_parser = real("alpha", "in [0, 1] (1: Skyhook, 0: Groundhook)"), allow_negative_numbers = true)]
    pub(crate) alpha: Option<f64>,
    /// Most static deflection M_s g / k_s, m: constrained optima beside the others.
    #[arg(long, value_parser = real("max_sag", "finite and > 0 m"), allow_negative_numbers = true)]
    pub(crate) max_sag: Option<f64>,
    /// Working space, m: 3 × travel_rms must fit it (constrained optima).
    #[arg(long, value_parser = real("max_travel", "finite and > 0 m"), allow_negative_numbers = true)]
    pub(crate) max_travel: Option<f64>,
    /// Most Gaussian probability that the tyre lifts off (constrained optima).
    #[arg(long, value_parser = real("max_lift_off", "a probability in (0, 1)"), allow_negative_numbers = true)]
    pub(crate) max_lift_off: Option<f64>,
    /// Also refine each law's optimum of each minimised objective by simulation:
    /// Nelder–Mead over (ln k_s, ln c_s) from the best cell on the map's roads, then 4 ×
    /// the runs at the optimum (refined.csv, summary.md). The passive car's exact optima
    /// are refined in every map.
    #[arg(long)]
    pub(crate) refine: bool,
    /// Output directory (default ridemap-out); an existing one is refused without --force.
    #[arg(long)]
    pub(crate) out: Option<String>,
    /// The PNG figures' resolution, dots per inch, in [50, 600] (default 100: a top view
    /// 9 × 7 in, 900 × 700 pixels; 300 for print). The SVGs are the same at any.
    #[arg(long, value_parser = dpi)]
    pub(crate) dpi: Option<u32>,
    /// Comma-separated output formats to write: csv, npy, netcdf, summary, figures, report
    /// (default: every one; manifest.json is always written).
    #[arg(long, value_delimiter = ',')]
    pub(crate) formats: Option<Vec<String>>,
    /// Replace an existing output directory: only an untouched ridemap output (what its
    /// files.json lists, unchanged, and nothing else); any other file in it is refused.
    #[arg(long)]
    pub(crate) force: bool,
    /// Continue a run into the same --out that was killed or failed (a full disk): the work
    /// units it finished are kept (in its staging directory) and only the rest computed;
    /// the output is the same bits as one uninterrupted run. A damaged checkpoint (failing
    /// its checksum) is computed again; checkpoints of other settings are refused.
    #[arg(long)]
    pub(crate) resume: bool,
    /// Compute only shard I of N of the work units (I from 0; `auto/N` reads I from
    /// SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX) into --out, for `ridemap merge`.
    #[arg(long)]
    pub(crate) shard: Option<String>,
}

#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// The shards' output directories (every shard of one split, once each).
    #[arg(required = true)]
    pub(crate) shards: Vec<std::path::PathBuf>,
    /// Output directory of the merged map (apart from the shards: not one, in one, or
    /// holding one).
    #[arg(long)]
    pub(crate) out: String,
    /// Replace an existing output directory: only an untouched ridemap output (what its
    /// files.json lists, unchanged, and nothing else).
    #[arg(long)]
    pub(crate) force: bool,
    /// Comma-separated output formats to write (as `map --formats`); by default those the
    /// shards were run with.
    #[arg(long, value_delimiter = ',')]
    pub(crate) formats: Option<Vec<String>>,
}

/// What `bench` times.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kernel {
    pub(crate) control: Control,
    pub(crate) scheme: Scheme,
    pub(crate) record: Option<usize>,
    pub(crate) outputs: OutputSet,
}

/// A parser of `--outputs`.
pub(crate) fn output_set(s: &str) -> Result<OutputSet, String> {
    match s {
        "study" => Ok(OutputSet::Study),
        "physical" => Ok(OutputSet::Physical),
        _ => Err(format!("`outputs` = {s} is out of range: it must be study or physical")),
    }
}
