//! The `ridemap` command line.

use std::fmt::Write as _;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use ridemap_app::format::sig;
use ridemap_app::map::{self, MapConfig, Provenance};
use ridemap_app::memory::Memory;
use ridemap_app::target::Target;
use ridemap_app::units;
use ridemap_engine::control::{Bounds, Control};
use ridemap_engine::exact::PassiveSolution;
use ridemap_engine::integrators::{OutputSet, Scheme};
use ridemap_engine::map::{MapPlan, UnitId, UnitResult};
use ridemap_engine::model::{PeakSearch, QuarterCarParams};
use ridemap_engine::objectives::ACC_W_RMS;
use ridemap_engine::{BurnIn, Parallelism, SimError, SimParams, Vehicle, invalid};
use serde_json::json;

mod bounds;
mod optimize;
mod output;

/// Response maps of a quarter-vehicle suspension (passive, Skyhook, Groundhook).
#[derive(Debug, Parser)]
#[command(name = "ridemap", version, about)]
struct Cli {
    /// Threads to spread the work over (default: every core). Results are the same bits
    /// whatever the count.
    #[arg(long, allow_negative_numbers = true, value_parser = whole("threads", 1), global = true)]
    threads: Option<usize>,
    /// Most memory a command may use, e.g. 4G or 512M (default: what the system reports
    /// available); a run estimated to need more is refused before it starts.
    #[arg(long, global = true)]
    max_memory: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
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
struct CarArgs {
    /// Suspension stiffness k_s, N/m.
    #[arg(long, value_parser = real("ks", "finite and > 0 (N/m)"), allow_negative_numbers = true)]
    ks: f64,
    /// Suspension damping c_s (nominal for semi-active laws), N·s/m.
    #[arg(long, value_parser = real("cs", "finite and > 0 (N·s/m)"), allow_negative_numbers = true)]
    cs: f64,
    /// Sprung mass M_s, kg.
    #[arg(long, value_parser = real("ms", "finite and > 0 (kg)"), default_value_t = 250.0, allow_negative_numbers = true)]
    ms: f64,
    /// Unsprung mass M_u, kg.
    #[arg(long, value_parser = real("mu", "finite and > 0 (kg)"), default_value_t = 25.0, allow_negative_numbers = true)]
    mu: f64,
    /// Tyre stiffness k_u, N/m.
    #[arg(long, value_parser = real("kt", "finite and > 0 (N/m)"), default_value_t = 1e5, allow_negative_numbers = true)]
    kt: f64,
}

impl CarArgs {
    fn params(&self) -> QuarterCarParams {
        QuarterCarParams { ms: self.ms, mu: self.mu, kt: self.kt, ks: self.ks, cs: self.cs }
    }

    fn vehicle(&self) -> Vehicle {
        Vehicle { ms: self.ms, mu: self.mu, kt: self.kt }
    }
}

/// The road of `analytic` and `simulate`.
#[derive(Debug, Args)]
struct RoadArgs {
    /// Road model: white (the study's), iso8608:A … iso8608:H (ISO 8608 classes at
    /// --speed), or iso8608 with --gd0 (a measured road).
    #[arg(long, default_value = "white")]
    road: String,
    /// Vehicle speed on an ISO 8608 road: 80km/h, 22.2m/s or a number of m/s (default
    /// 80km/h).
    #[arg(long)]
    speed: Option<String>,
    /// Low-frequency cut-off of an ISO 8608 road, cycle/m; 0 for the pure velocity-white
    /// road (default 0.011).
    #[arg(long, value_parser = real("cutoff", "finite, ≥ 0 and ≤ 1 (cycle/m)"), allow_negative_numbers = true)]
    cutoff: Option<f64>,
    /// Gd(n0) of the road iso8608 (a measured road), m³ at n0 = 0.1 cycle/m.
    #[arg(long, value_parser = real("gd0", "finite, > 0 and ≤ 1 (m³)"), allow_negative_numbers = true)]
    gd0: Option<f64>,
    /// Waviness w of an ISO 8608 road, Gd(n) ∝ n^-w: 2 (the standard's, the default), or
    /// 1 … 3.5 for a measured road (a bank of first-order states).
    #[arg(long, value_parser = real("waviness", "2 (the standard's) or 1 … 3.5"), allow_negative_numbers = true)]
    waviness: Option<f64>,
}

impl RoadArgs {
    /// The road, through the map's settings (the same names, ranges and errors).
    fn road(&self) -> Result<std::sync::Arc<dyn ridemap_engine::roads::RoadModel>, SimError> {
        let mut cfg = MapConfig::default();
        self.apply(&mut cfg.road)?;
        let road = cfg.road_at(0)?;
        if !road.physical() {
            for (field, value) in [
                ("speed", self.speed.clone()),
                ("cutoff", self.cutoff.map(|v| v.to_string())),
                ("gd0", self.gd0.map(|v| v.to_string())),
                ("waviness", self.waviness.map(|v| v.to_string())),
            ] {
                if let Some(value) = value {
                    return Err(invalid(
                        field,
                        value,
                        format!(
                            "applies to a physical road only (road = {}): choose one such as \
                             --road iso8608:C",
                            self.road
                        ),
                    ));
                }
            }
        }
        Ok(road)
    }

    fn apply(&self, road: &mut map::RoadConfig) -> Result<(), SimError> {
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
struct SimulateArgs {
    #[command(flatten)]
    car: CarArgs,
    #[command(flatten)]
    road: RoadArgs,
    /// Damper law.
    #[arg(long, default_value = "passive", help = law_help())]
    control: Control,
    /// Independent runs (roads), at least 2.
    #[arg(long, allow_negative_numbers = true, value_parser = whole("runs", 2), default_value_t = STUDY.runs)]
    runs: usize,
    /// Simulated time per run after the burn-in, s.
    #[arg(long, value_parser = real("duration", "finite and > 0 s"), default_value_t = STUDY.duration, allow_negative_numbers = true)]
    duration: f64,
    /// Time step, s.
    #[arg(long, value_parser = real("dt", "in (0, 0.1] s"), default_value_t = STUDY.dt, allow_negative_numbers = true)]
    dt: f64,
    /// Integrator: euler (the study's) or rk4.
    #[arg(long, default_value = "euler")]
    integrator: Scheme,
    /// Seed of the road streams.
    #[arg(long, allow_negative_numbers = true, value_parser = seed, default_value_t = STUDY.seed)]
    seed: u64,
    /// Burn-in before accumulating, s, or `auto` (until the start from rest has died
    /// out to 1e-3 of the stationary covariance, at most 10 % of the duration).
    #[arg(long, default_value = "auto", allow_negative_numbers = true)]
    burn_in: String,
    /// Semi-active floor, as a factor of c_s.
    #[arg(long, value_parser = real("floor", "finite and > 0 (a factor of c_s)"), default_value_t = STUDY.floor, allow_negative_numbers = true)]
    floor: f64,
    /// Semi-active ceiling, as a factor of c_s.
    #[arg(long, value_parser = real("ceiling", "finite and ≥ floor (a factor of c_s)"), default_value_t = STUDY.ceiling, allow_negative_numbers = true)]
    ceiling: f64,
    /// The hybrid law's blend α in [0, 1]: α Skyhook + (1 − α) Groundhook.
    #[arg(long, value_parser = real("alpha", "in [0, 1] (1: Skyhook, 0: Groundhook)"), default_value_t = STUDY.alpha, allow_negative_numbers = true)]
    alpha: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// `simulate`'s defaults: the study's settings, as for a map (the Python `simulate` reads
/// the same).
static STUDY: std::sync::LazyLock<MapConfig> = std::sync::LazyLock::new(MapConfig::default);

/// A parser of a whole-number flag that names the flag, the value and the range.
fn whole(field: &'static str, min: usize) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s: &str| match s.trim().parse::<usize>() {
        Ok(v) if v >= min => Ok(v),
        _ => Err(format!("`{field}` = {s} is out of range: it must be a whole number ≥ {min}")),
    }
}

/// A parser of a number flag that names the flag, the value and its range where the
/// text is not a number (the range itself is checked with the other settings, which name
/// it the same way).
fn real(field: &'static str, range: &'static str) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{field}` = {s} is out of range: it must be a number, {range}"))
    }
}

/// As [`real`], for a whole-number flag whose range is checked with the settings.
fn count(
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
fn dpi(s: &str) -> Result<u32, String> {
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
fn seed(s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| {
        format!("`seed` = {s} is out of range: it must be a whole number in [0, 2^64)")
    })
}

/// The `--control` help: every law of the registry.
fn law_help() -> String {
    format!("Damper law: {}", Control::names())
}

/// The settings of a `--config` TOML file, and the laws, for `map --help`.
fn map_settings() -> String {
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
struct MapArgs {
    /// TOML file setting any of the map's settings (see `MapConfig`); flags override it.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Grid points per axis (default 41).
    #[arg(long, allow_negative_numbers = true, value_parser = whole("points", 2))]
    points: Option<usize>,
    /// Runs (roads) per cell (default 7).
    #[arg(long, allow_negative_numbers = true, value_parser = whole("runs", 2))]
    runs: Option<usize>,
    /// Simulated time per run, s, for every law (default 600; Groundhook 1200).
    #[arg(long, value_parser = real("duration", "finite and > 0 s"), allow_negative_numbers = true)]
    duration: Option<f64>,
    /// One law's simulated time per run, LAW=SECONDS (repeatable, or comma-separated).
    #[arg(long, value_delimiter = ',')]
    law_duration: Vec<String>,
    /// Groundhook's simulated time per run, s (the same as --law-duration groundhook=S).
    #[arg(long, value_parser = real("groundhook_duration", "finite and > 0 s"), allow_negative_numbers = true)]
    groundhook_duration: Option<f64>,
    /// Comma-separated laws (default: the study's passive, skyhook, groundhook; `map --help` lists every law).
    #[arg(long, value_delimiter = ',')]
    controllers: Option<Vec<String>>,
    /// Seed of the road streams (default 1).
    #[arg(long, allow_negative_numbers = true, value_parser = seed)]
    seed: Option<u64>,
    /// Semi-active variance reduction: none or control-variate (default none).
    #[arg(long)]
    variance_reduction: Option<String>,
    /// Precision-targeted sampling: runs are added per cell until every minimised
    /// objective's 95 % half-width is within this fraction of its value, e.g. 20% or 0.05
    /// (--runs is then unused; see --min-runs, --max-runs).
    #[arg(long)]
    precision: Option<String>,
    /// With --precision: runs of every cell before its first check (default 5, ≥ 3).
    #[arg(long, value_parser = count("min_runs", "in [3, 10000]"), allow_negative_numbers = true)]
    min_runs: Option<usize>,
    /// With --precision: the most runs a cell takes (default 64).
    #[arg(long, value_parser = count("max_runs", "in [min_runs, 10000]"), allow_negative_numbers = true)]
    max_runs: Option<usize>,
    /// With --precision: the objectives it applies to, study (comfort and road holding:
    /// rms_h1 and roadhold, the study's f1 and f2, or acc_w_rms and tyre_load_rms on a
    /// physical road; the default) or all (every minimised objective).
    #[arg(long)]
    precision_objectives: Option<String>,
    /// Road model: white (the study's, the default), iso8608:A … iso8608:H (ISO 8608
    /// classes at --speed), or iso8608 with --gd0 (a measured road).
    #[arg(long)]
    road: Option<String>,
    /// Vehicle speed on an ISO 8608 road: 80km/h, 22.2m/s or a number of m/s; a
    /// comma-separated list maps each speed (a sweep) (default 80km/h).
    #[arg(long, value_delimiter = ',')]
    speed: Option<Vec<String>>,
    /// Low-frequency cut-off of an ISO 8608 road, cycle/m; 0 for the pure velocity-white
    /// road (default 0.011).
    #[arg(long, value_parser = real("cutoff", "finite, ≥ 0 and ≤ 1 (cycle/m)"), allow_negative_numbers = true)]
    cutoff: Option<f64>,
    /// Gd(n0) of the road iso8608 (a measured road), m³ at n0 = 0.1 cycle/m.
    #[arg(long, value_parser = real("gd0", "finite, > 0 and ≤ 1 (m³)"), allow_negative_numbers = true)]
    gd0: Option<f64>,
    /// Waviness w of an ISO 8608 road, Gd(n) ∝ n^-w: 2 (the standard's, the default), or
    /// 1 … 3.5 for a measured road (a bank of first-order states).
    #[arg(long, value_parser = real("waviness", "2 (the standard's) or 1 … 3.5"), allow_negative_numbers = true)]
    waviness: Option<f64>,
    /// The hybrid law's blend α in [0, 1]: α Skyhook + (1 − α) Groundhook (default 0.5).
    #[arg(long, value_parser = real("alpha", "in [0, 1] (1: Skyhook, 0: Groundhook)"), allow_negative_numbers = true)]
    alpha: Option<f64>,
    /// Most static deflection M_s g / k_s, m: constrained optima beside the others.
    #[arg(long, value_parser = real("max_sag", "finite and > 0 m"), allow_negative_numbers = true)]
    max_sag: Option<f64>,
    /// Working space, m: 3 × travel_rms must fit it (constrained optima).
    #[arg(long, value_parser = real("max_travel", "finite and > 0 m"), allow_negative_numbers = true)]
    max_travel: Option<f64>,
    /// Most Gaussian probability that the tyre lifts off (constrained optima).
    #[arg(long, value_parser = real("max_lift_off", "a probability in (0, 1)"), allow_negative_numbers = true)]
    max_lift_off: Option<f64>,
    /// Also refine each law's optimum of each minimised objective by simulation:
    /// Nelder–Mead over (ln k_s, ln c_s) from the best cell on the map's roads, then 4 ×
    /// the runs at the optimum (refined.csv, summary.md). The passive car's exact optima
    /// are refined in every map.
    #[arg(long)]
    refine: bool,
    /// Output directory (default ridemap-out); an existing one is refused without --force.
    #[arg(long)]
    out: Option<String>,
    /// The PNG figures' resolution, dots per inch, in [50, 600] (default 100: a top view
    /// 9 × 7 in, 900 × 700 pixels; 300 for print). The SVGs are the same at any.
    #[arg(long, value_parser = dpi)]
    dpi: Option<u32>,
    /// Replace an existing output directory: only an untouched ridemap output (what its
    /// files.json lists, unchanged, and nothing else); any other file in it is refused.
    #[arg(long)]
    force: bool,
    /// Continue a run into the same --out that was killed or failed (a full disk): the work
    /// units it finished are kept (in its staging directory) and only the rest computed;
    /// the output is the same bits as one uninterrupted run. A damaged checkpoint (failing
    /// its checksum) is computed again; checkpoints of other settings are refused.
    #[arg(long)]
    resume: bool,
    /// Compute only shard I of N of the work units (I from 0; `auto/N` reads I from
    /// SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX) into --out, for `ridemap merge`.
    #[arg(long)]
    shard: Option<String>,
}

#[derive(Debug, Args)]
struct MergeArgs {
    /// The shards' output directories (every shard of one split, once each).
    #[arg(required = true)]
    shards: Vec<std::path::PathBuf>,
    /// Output directory of the merged map (apart from the shards: not one, in one, or
    /// holding one).
    #[arg(long)]
    out: String,
    /// Replace an existing output directory: only an untouched ridemap output (what its
    /// files.json lists, unchanged, and nothing else).
    #[arg(long)]
    force: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let parallelism = cli.threads.map_or(Parallelism::Global, Parallelism::Threads);
    let result = parallelism.validate().and_then(|()| {
        let memory = Memory::from_flag(cli.max_memory.as_deref())?;
        match cli.command {
            Command::Analytic { car, road, json } => analytic(&car, &road, json),
            Command::Simulate(args) => simulate(&args, parallelism, memory),
            Command::Bench { control, points, steps, integrator, record, outputs, json } => {
                if points <= ridemap_engine::bench::MAX_POINTS {
                    memory.check(ridemap_engine::bench::memory_bytes(points))?;
                }
                let kernel = Kernel { control, scheme: integrator, record, outputs };
                bench(kernel, points, steps, json, parallelism)
            }
            Command::Map(args) => run_map(&args, parallelism, memory),
            Command::Merge(args) => merge(&args, parallelism),
            Command::Optimize(args) => optimize::run(&args, parallelism),
            Command::Bounds(args) => bounds::run(&args, parallelism),
        }
    });
    match result {
        Ok(text) => emit(&text),
        Err(e) => {
            ridemap_app::say!("error: {}", ridemap_app::say::readable(&e.to_string()));
            ExitCode::from(if e.is_input_error() { 2 } else { 1 })
        }
    }
}

/// Writes a command's output to stdout: a closed pipe (`| head`) ends quietly with
/// success, any other failure (`> /dev/full`) is an error with exit code 1.
fn emit(text: &str) -> ExitCode {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            ridemap_app::say!("error: could not write the output to stdout: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The map's settings: the TOML file's, then the flags over them.
fn map_config(args: &MapArgs) -> Result<MapConfig, SimError> {
    let mut cfg = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                invalid("config", path.display(), format!("a readable TOML file ({e})"))
            })?;
            MapConfig::from_toml(&text, &path.display().to_string())?
        }
        None => MapConfig::default(),
    };
    if let Some(v) = args.points {
        cfg.points = v;
    }
    if let Some(v) = args.runs {
        cfg.runs = v;
    }
    if let Some(v) = args.duration {
        cfg.set_every_duration(v);
    }
    if let Some(v) = args.groundhook_duration {
        // The older flag sets the older key (so its errors name it), over the file's table.
        cfg.durations.remove(Control::Groundhook.name());
        cfg.groundhook_duration = Some(v);
    }
    for pair in &args.law_duration {
        let bad = |why: String| invalid("law-duration", pair, why);
        let (law, seconds) = pair
            .split_once('=')
            .ok_or_else(|| bad("must be LAW=SECONDS, e.g. groundhook=1200".into()))?;
        let law: Control = law.trim().parse().map_err(bad)?;
        let seconds: f64 = match seconds.trim().parse() {
            Ok(v) if f64::is_finite(v) && v > 0.0 => v,
            _ => return Err(bad("the seconds must be a finite number > 0".into())),
        };
        cfg.durations.insert(law.name().to_string(), seconds);
    }
    if let Some(v) = &args.controllers {
        cfg.controllers = v.clone();
    }
    if let Some(v) = args.seed {
        cfg.seed = v;
    }
    if let Some(v) = &args.out {
        cfg.out = v.clone();
    }
    if let Some(v) = args.dpi {
        cfg.dpi = v;
    }
    if let Some(v) = &args.variance_reduction {
        cfg.variance_reduction = v.clone();
    }
    if let Some(v) = &args.precision {
        cfg.precision = Some(map::PrecisionText::Text(v.clone()));
    }
    if let Some(v) = args.min_runs {
        cfg.min_runs = v;
    }
    if let Some(v) = args.max_runs {
        cfg.max_runs = v;
    }
    if let Some(v) = &args.precision_objectives {
        cfg.precision_objectives = v.clone();
    }
    if let Some(v) = &args.road {
        cfg.road.model = v.clone();
    }
    if let Some(v) = &args.speed {
        let list: Vec<map::SpeedText> = v.iter().map(|s| map::SpeedText::Text(s.clone())).collect();
        cfg.road.speed = Some(if list.len() == 1 {
            map::Speeds::One(list[0].clone())
        } else {
            map::Speeds::Many(list)
        });
    }
    if let Some(v) = args.cutoff {
        cfg.road.cutoff = Some(v);
    }
    if let Some(v) = args.gd0 {
        cfg.road.gd0 = Some(v);
    }
    if let Some(v) = args.waviness {
        cfg.road.waviness = Some(v);
    }
    if let Some(v) = args.max_sag {
        cfg.max_sag = Some(v);
    }
    if let Some(v) = args.max_travel {
        cfg.max_travel = Some(v);
    }
    if let Some(v) = args.max_lift_off {
        cfg.max_lift_off = Some(v);
    }
    if args.refine {
        cfg.refine = true;
    }
    if let Some(v) = args.alpha {
        cfg.alpha = v;
    }
    Ok(cfg)
}

fn run_map(args: &MapArgs, parallelism: Parallelism, memory: Memory) -> Result<String, SimError> {
    let cfg = map_config(args)?;
    if cfg.is_sweep() {
        return run_sweep(args, &cfg, parallelism, memory);
    }
    let spec = cfg.to_spec(parallelism)?;
    memory.check(spec.memory_bytes()?)?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let out = std::path::PathBuf::from(&cfg.out);
    let target = ridemap_app::target::Target::prepare(&out, args.force, args.resume)?;
    let laws: Vec<String> =
        spec.laws.iter().map(|r| format!("{} ({} s per run)", r.law, r.duration)).collect();
    ridemap_app::say!(
        "ridemap map: {} × {} cells, {} runs, {}, {} at dt = {} s",
        cfg.points,
        cfg.points,
        cfg.runs,
        laws.join(", "),
        cfg.integrator,
        cfg.dt
    );
    let bar = progress_bar();
    let started = Provenance::now(&spec);
    let t0 = std::time::Instant::now();
    let computed = spec.parallelism.install(|| {
        let plan = MapPlan::new(&spec)?;
        let fingerprint = plan.fingerprint();
        let wanted = match shard {
            Some((i, n)) => units::shard_units(&plan, i, n),
            None => plan.units(),
        };
        let done: Vec<UnitResult> = if args.resume {
            resumed(&target.units(), &plan)?
                .into_iter()
                .filter(|u| wanted.contains(&u.id))
                .collect()
        } else {
            Vec::new()
        };
        let todo: Vec<UnitId> =
            wanted.iter().filter(|id| !done.iter().any(|d| d.id == **id)).copied().collect();
        if args.resume {
            ridemap_app::say!(
                "ridemap map: resuming, {} of {} work units already done{}",
                done.len(),
                wanted.len(),
                if done.is_empty() {
                    " (no usable checkpoints of an earlier run: starting afresh)"
                } else {
                    ""
                }
            );
        }
        bar.set_length(plan.lane_steps(&todo));
        let (dir, failed) = (target.units(), std::sync::Mutex::new(None));
        let results = plan
            .run_units(&todo, &|n| bar.inc(n), &|u| {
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
    bar.finish_and_clear();
    let (plan, mut done, results, wanted) = computed??;
    done.extend(results);
    let provenance = started.with_fingerprint(plan.fingerprint());
    let units_dir = target.units();
    if let Some((index, count)) = shard {
        return write_shard(target, &cfg, &plan, index, count, &wanted, &provenance)
            .map_err(|e| kept(e, &units_dir));
    }
    let result = spec.parallelism.install(|| plan.assemble(done, t0.elapsed().as_secs_f64()))??;
    for m in &result.maps {
        if let Some(t) = &m.transient {
            ridemap_app::say!("warning: {}: {}", m.control, transient_text(t, m.duration));
        }
    }
    let files = map::write(&result, &cfg, &provenance, target).map_err(|e| kept(e, &units_dir))?;
    let mut text =
        format!("wrote {} files to {} in {:.1} s:\n", files.len(), out.display(), result.seconds);
    for f in files {
        let _ = writeln!(text, "  {}", f.display());
    }
    Ok(text)
}

/// `ridemap map` over several speeds: one map per speed into its own directory of the
/// target, from the same seeds, and each law's optimum against speed beside them; the
/// target is put in place once, with everything.
fn run_sweep(
    args: &MapArgs,
    cfg: &MapConfig,
    parallelism: Parallelism,
    memory: Memory,
) -> Result<String, SimError> {
    if args.resume || args.shard.is_some() {
        return Err(invalid(
            if args.resume { "resume" } else { "shard" },
            args.shard.clone().unwrap_or_else(|| "true".into()),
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
    let out = std::path::PathBuf::from(&cfg.out);
    let target = Target::prepare(&out, args.force, false)?;
    let product = target.product();
    let t0 = std::time::Instant::now();
    let mut maps = Vec::with_capacity(specs.len());
    let mut files = Vec::new();
    for (spec, (mps, label)) in specs.iter().zip(&speeds) {
        ridemap_app::say!(
            "ridemap map: {} at {label} ({} m/s): {} × {} cells, {} runs, {}",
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
        );
        let started = Provenance::now(spec);
        let t = std::time::Instant::now();
        let bar = progress_bar();
        let result = spec.parallelism.install(|| {
            let plan = MapPlan::new(spec)?;
            let units = plan.units();
            bar.set_length(plan.lane_steps(&units));
            let results = plan.run_units(&units, &|n| bar.inc(n), &|_| {})?;
            let provenance = started.with_fingerprint(plan.fingerprint());
            plan.assemble(results, t.elapsed().as_secs_f64()).map(|r| (r, provenance))
        })?;
        bar.finish_and_clear();
        let (result, provenance) = result?;
        for m in &result.maps {
            if let Some(tr) = &m.transient {
                ridemap_app::say!(
                    "warning: {label}: {}: {}",
                    m.control,
                    transient_text(tr, m.duration)
                );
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
        for f in map::write_all(&result, &one, &provenance, &sub)? {
            files.push(format!("{dir}/{f}"));
        }
        maps.push(map::sweep::SpeedMap { mps: *mps, label: label.clone(), dir, result });
    }
    let provenance = Provenance::now(&specs[0]);
    files.extend(map::sweep::write_sweep(&maps, cfg, &provenance, &product)?);
    target.commit()?;
    let mut text = format!(
        "wrote {} files for {} speeds to {} in {:.1} s; each law's optimum against speed in \
         {}:\n",
        files.len(),
        maps.len(),
        out.display(),
        t0.elapsed().as_secs_f64(),
        out.join("summary.md").display()
    );
    for f in files.iter().filter(|f| !f.contains('/') || f.starts_with("figures/")) {
        let _ = writeln!(text, "  {}", out.join(f).display());
    }
    Ok(text)
}

/// The map's progress bar (on stderr), empty until its length is set.
fn progress_bar() -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {percent:>3}% lane-steps, ETA {eta}",
        )
        .expect("a valid template"),
    );
    bar
}

/// `ridemap merge`: checks that the shards are one split of one configuration, complete,
/// then writes what one run would.
fn merge(args: &MergeArgs, parallelism: Parallelism) -> Result<String, SimError> {
    let shards: Vec<units::Shard> =
        args.shards.iter().map(|d| units::read_shard(d)).collect::<Result<_, _>>()?;
    let first = &shards[0];
    for s in &shards[1..] {
        if s.fingerprint != first.fingerprint || s.config != first.config || s.count != first.count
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
    cfg.out = args.out.clone();
    let spec = cfg.to_spec(parallelism)?;
    let out = std::path::PathBuf::from(&args.out);
    apart_from_shards(&out, &shards)?;
    let target = Target::prepare(&out, args.force, false)?;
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
    let files = map::write(&result, &cfg, &provenance, target)?;
    Ok(format!("merged {n} shards into {} files in {}\n", files.len(), out.display()))
}

/// The checkpoints a `--resume` continues from: the sound ones of `plan` in `dir`. A damaged
/// one (changed, cut short) is named, removed and computed again, as if the kill had come
/// before it; checkpoints of another configuration are refused (the run that was stopped
/// had other settings: resuming with these would silently throw its work away).
fn resumed(dir: &std::path::Path, plan: &MapPlan) -> Result<Vec<UnitResult>, SimError> {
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
        ridemap_app::say!(
            "warning: checkpoint {} is damaged ({why}): it is discarded and its work unit \
             computed again",
            file.display()
        );
        let _ = std::fs::remove_file(file);
    }
    Ok(stored.units)
}

/// `e`, saying that the checkpoints in `dir` are kept for `--resume` (a run that fails
/// after some work, for want of space say, keeps them: see `Target`'s drop).
fn kept(e: SimError, dir: &std::path::Path) -> SimError {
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
fn apart_from_shards(out: &std::path::Path, shards: &[units::Shard]) -> Result<(), SimError> {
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
fn shard_units_checked(s: &units::Shard, plan: &MapPlan) -> Result<Vec<UnitResult>, SimError> {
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
fn parse_shard(text: &str) -> Result<(usize, usize), SimError> {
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
fn write_shard(
    target: Target,
    cfg: &MapConfig,
    plan: &MapPlan,
    index: usize,
    count: usize,
    units_of: &[UnitId],
    provenance: &Provenance,
) -> Result<String, SimError> {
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
    std::fs::write(product.join("manifest.json"), json_text(&manifest)).map_err(io)?;
    // The units last (should the commit fail, the target puts them back for --resume).
    std::fs::rename(target.units(), product.join(ridemap_app::target::UNITS))
        .or_else(|_| std::fs::create_dir_all(product.join(ridemap_app::target::UNITS)))
        .map_err(io)?;
    let out = target.path().to_path_buf();
    target.commit()?;
    Ok(format!(
        "wrote shard {index} of {count} ({} work units) to {}\n",
        units_of.len(),
        out.display()
    ))
}

/// What `bench` times.
#[derive(Debug, Clone, Copy)]
struct Kernel {
    control: Control,
    scheme: Scheme,
    record: Option<usize>,
    outputs: OutputSet,
}

/// A parser of `--outputs`.
fn output_set(s: &str) -> Result<OutputSet, String> {
    match s {
        "study" => Ok(OutputSet::Study),
        "physical" => Ok(OutputSet::Physical),
        _ => Err(format!("`outputs` = {s} is out of range: it must be study or physical")),
    }
}

fn bench(
    kernel: Kernel,
    points: usize,
    steps: f64,
    json: bool,
    parallelism: Parallelism,
) -> Result<String, SimError> {
    let Kernel { control, scheme, record, outputs } = kernel;
    if !(1.0..=1e13).contains(&steps) || steps.fract() != 0.0 {
        return Err(invalid("steps", steps, "must be a whole number in [1, 1e13]"));
    }
    let info = ridemap_engine::bench::run(
        control,
        scheme,
        points,
        steps.round() as u64,
        record,
        outputs,
        parallelism,
    )?;
    if json {
        let v = json!({
            "lane_steps_per_s": info.lane_steps_per_s,
            "seconds": info.seconds,
            "points": info.points,
            "steps": info.steps,
            "control": control.name(),
            "integrator": scheme.name(),
            "record_every": record,
            "outputs": if outputs == OutputSet::Study { "study" } else { "physical" },
            "threads": info.threads,
        });
        Ok(json_text(&v))
    } else {
        Ok(format!(
            "{} {}: {} points × {} steps in {:.3} s = {:.4e} lane-steps/s on {} threads\n",
            control.name(),
            scheme,
            info.points,
            info.steps,
            info.seconds,
            info.lane_steps_per_s,
            info.threads
        ))
    }
}

fn analytic(args: &CarArgs, road_args: &RoadArgs, json: bool) -> Result<String, SimError> {
    let car = args.params().build()?;
    let road = road_args.road()?;
    let search = PeakSearch::default();
    let values = PassiveSolution::new(car, &*road, &search).values()?;
    let modes = car.modes()?;
    if json {
        let modes: Vec<_> = modes
            .iter()
            .map(|m| {
                json!({
                    "natural_hz": m.natural_hz,
                    "damping_ratio": m.damping_ratio,
                    "eigenvalue_re": m.eigenvalue.re,
                    "eigenvalue_im": m.eigenvalue.im,
                })
            })
            .collect();
        let mut v = serde_json::Map::new();
        for (o, &x) in values.iter() {
            v.insert(o.name.into(), json!(x));
        }
        v.insert("modes".into(), json!(modes));
        v.insert("road".into(), json!(road.name()));
        v.insert("road_description".into(), json!(road.describe()));
        if road.physical() {
            v.insert("comfort".into(), json!(map::comfort(values[&ACC_W_RMS])));
        }
        return Ok(json_text(&v));
    }
    let mut text = format!(
        "Passive quarter car, k_s = {} N/m, c_s = {} N·s/m (M_s = {} kg, M_u = {} kg, k_u = {} N/m)\n",
        args.ks, args.cs, args.ms, args.mu, args.kt
    );
    if road.physical() {
        text.push_str(&format!(
            "Road: {}.\nExact (state space of the car, the road filter and the Wk filter + \
             Lyapunov); RMS values in SI units.\n\n",
            road.describe()
        ));
    } else {
        text.push_str(
            "Exact (state space + Lyapunov); mean squares per unit one-sided road PSD in rad/s.\n\n",
        );
    }
    let rows: Vec<Vec<String>> = values
        .iter()
        .map(|(o, &x)| {
            let mut meaning = o.meaning.to_string();
            if o.name == ACC_W_RMS.name {
                meaning = format!("{meaning}; ISO 2631-1 Annex C: {}", map::comfort(x));
            }
            output::row(o.name, x, o.unit, &meaning)
        })
        .collect();
    text.push_str(&output::table(&["quantity", "value", "unit", "meaning"], &rows));
    text.push_str("\nModes (eigenvalues of A):\n");
    let rows: Vec<Vec<String>> = modes
        .iter()
        .map(|m| {
            vec![
                format!("{:.6}", m.natural_hz),
                format!("{:.6}", m.damping_ratio),
                format!("{:.6} {:+.6}j", m.eigenvalue.re, m.eigenvalue.im),
            ]
        })
        .collect();
    text.push_str(&output::table(&["natural (Hz)", "damping ratio", "eigenvalue (1/s)"], &rows));
    Ok(text)
}

fn simulate(
    args: &SimulateArgs,
    parallelism: Parallelism,
    memory: Memory,
) -> Result<String, SimError> {
    let burn_in = if args.burn_in == "auto" {
        BurnIn::Auto
    } else {
        let v: f64 = args
            .burn_in
            .parse()
            .map_err(|_| invalid("burn-in", &args.burn_in, "a number of seconds ≥ 0, or `auto`"))?;
        BurnIn::Seconds(v)
    };
    let params = SimParams {
        control: args.control,
        bounds: Bounds::new(args.floor, args.ceiling)?.with_alpha(args.alpha)?,
        scheme: args.integrator,
        dt: args.dt,
        duration: args.duration,
        burn_in,
        runs: args.runs,
        seed: args.seed,
        road: args.road.road()?,
        parallelism,
    };
    let car = args.car.params().build()?;
    params.validate()?;
    memory.check(ridemap_engine::simulate::memory_bytes(1, &params))?;
    let info =
        ridemap_engine::simulate(args.car.vehicle(), &[(args.car.ks, args.car.cs)], &params)?;
    if let Some(t) = info.transient {
        ridemap_app::say!("warning: {}", transient_text(&t, args.duration));
    }
    if let Some(b) = info.scheme_bias {
        ridemap_app::say!("warning: {b}");
    }
    let p = &info.points[0];
    let search = PeakSearch::default();
    let known = ridemap_app::exact::Exact::new(args.control, car, &*params.road, &search)?;
    let estimates: Vec<_> =
        p.estimates.iter().filter_map(|(o, e)| e.as_ref().map(|e| (o, e))).collect();
    if args.json {
        let mut v = serde_json::Map::new();
        for &(o, e) in &estimates {
            v.insert(o.name.into(), json!(e.value));
            v.insert(format!("{}_se", o.name), json!(e.se));
            if let Some(x) = known.value(o) {
                v.insert(format!("{}_exact", o.name), json!(x));
            }
        }
        return Ok(json_text(&v));
    }
    let mut text = format!(
        "{} damper, k_s = {} N/m, c_s = {} N·s/m; {} at dt = {} s; {} runs × {} s after a {} s burn-in; seed {}\n",
        args.control.name(),
        args.car.ks,
        args.car.cs,
        args.integrator,
        args.dt,
        args.runs,
        args.duration,
        info.burn_in,
        args.seed
    );
    if params.road.physical() {
        text.push_str(&format!(
            "Road: {}.\nRMS values in SI units, ± one standard error over runs.\n\n",
            params.road.describe()
        ));
    } else {
        text.push_str(
            "Time-domain mean squares per unit one-sided road PSD in rad/s, ± one standard error over runs.\n\n",
        );
    }
    let mut rows = Vec::new();
    for &(o, e) in &estimates {
        rows.push(vec![
            o.name.to_string(),
            sig(e.value, 6),
            sig(e.se, 2),
            known.value(o).map_or("-".to_string(), |v| sig(v, 6)),
            o.unit.to_string(),
        ]);
    }
    text.push_str(&output::table(&["quantity", "estimate", "± se", "exact", "unit"], &rows));
    Ok(text)
}

/// What a start-up transient does to the estimates, for a warning.
fn transient_text(t: &ridemap_engine::exact::Transient, duration: f64) -> String {
    format!(
        "at (k_s, c_s) = ({}, {}) the car settles from rest in {:.3e} s: runs of {duration} s \
         estimate {} {:+.1} % off its long-run value (exact for the passive car); runs of at \
         least {:.3e} s let it settle within their burn-in",
        t.ks,
        t.cs,
        t.settling_s,
        t.output,
        100.0 * t.bias,
        10.0 * t.settling_s
    )
}

/// A JSON value as pretty text with a final newline.
fn json_text(v: &impl serde::Serialize) -> String {
    serde_json::to_string_pretty(v).expect("JSON of plain data") + "\n"
}
