//! The command line's arguments (clap): the commands, their flags and the parsers that
//! name the flag, the value and the allowed range.

use clap::{Args, Parser, Subcommand};
use ridemap_app::map::{self, DurationFlags, MapConfig};
pub(crate) use ridemap_app::setting::{real, whole};
use ridemap_app::simulate::SimulateConfig;
use ridemap_engine::control::Control;
use ridemap_engine::integrators::{OutputSet, Scheme};
use ridemap_engine::model::QuarterCarParams;
use ridemap_engine::refine::OctaveLimit;
use ridemap_engine::{SimError, Vehicle, invalid};

use crate::bounds;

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
        road: Given<map::RoadConfig>,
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
    Optimize(OptimizeArgs),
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

/// The design point of `analytic` and `simulate`.
#[derive(Debug, Args)]
pub(crate) struct PointArgs {
    /// Suspension stiffness k_s, N/m.
    #[arg(long, value_parser = real("ks", "finite and > 0 (N/m)"), allow_negative_numbers = true)]
    pub(crate) ks: f64,
    /// Suspension damping c_s (nominal for semi-active laws), N·s/m.
    #[arg(long, value_parser = real("cs", "finite and > 0 (N·s/m)"), allow_negative_numbers = true)]
    pub(crate) cs: f64,
}

/// The car of `analytic`: the point and the masses.
#[derive(Debug, Args)]
pub(crate) struct CarArgs {
    #[command(flatten)]
    pub(crate) point: PointArgs,
    /// Sprung mass M_s, kg.
    #[arg(long, value_parser = real("ms", "finite and > 0 (kg)"), default_value_t = Vehicle::default().ms, allow_negative_numbers = true)]
    pub(crate) ms: f64,
    /// Unsprung mass M_u, kg.
    #[arg(long, value_parser = real("mu", "finite and > 0 (kg)"), default_value_t = Vehicle::default().mu, allow_negative_numbers = true)]
    pub(crate) mu: f64,
    /// Tyre stiffness k_u, N/m.
    #[arg(long, value_parser = real("kt", "finite and > 0 (N/m)"), default_value_t = Vehicle::default().kt, allow_negative_numbers = true)]
    pub(crate) kt: f64,
}

impl CarArgs {
    pub(crate) fn params(&self) -> QuarterCarParams {
        let PointArgs { ks, cs } = self.point;
        QuarterCarParams { ms: self.ms, mu: self.mu, kt: self.kt, ks, cs }
    }
}

/// `simulate`'s arguments: the point, and the app's settings of a simulation
/// ([`SimulateConfig`]) as flags over its defaults.
#[derive(Debug, Args)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    pub(crate) point: PointArgs,
    #[command(flatten)]
    pub(crate) settings: Given<SimulateConfig>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

/// The `--control` help: every law of the registry.
pub(crate) fn law_help() -> String {
    format!("Damper law: {}", Control::names())
}

/// The settings of a `--config` TOML file, and the laws, for `map --help`: every key with
/// its doc (unit, range, default), from the settings' own definition ([`MapConfig`]).
pub(crate) fn map_settings() -> String {
    use clap::Args as _;
    let road_keys: Vec<String> = map::RoadConfig::augment_args(clap::Command::new("road"))
        .get_arguments()
        .map(|a| a.get_id().to_string())
        .collect();
    let line = |key: &str, help: &str| wrap(&format!("{key:<20}"), help);
    let mut top = String::new();
    let mut road = String::new();
    for a in MapConfig::augment_args(clap::Command::new("map")).get_arguments() {
        let id = a.get_id().as_str();
        let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
        if road_keys.iter().any(|k| k == id) {
            let key = if id == "road" { "model" } else { id };
            road += &line(key, &help);
        } else {
            top += &line(id, &help);
            if id == "runs" {
                // The run lengths a file sets as keys (the flags are --duration,
                // --law-duration and --groundhook-duration).
                top += &line(
                    "duration",
                    "Simulated time per run, s, for every law without a duration of its \
                     own. By default, 600 s.",
                );
                top += &line(
                    "[durations]",
                    "Simulated time per run per law, s, e.g. groundhook = 1200 (the study's \
                     Groundhook duration, used unless set); the older key \
                     groundhook_duration = 1200 is still accepted.",
                );
            }
        }
    }
    let laws: String =
        Control::ALL.iter().map(|l| format!("\n  {:<27} {}", l.name(), l.description())).collect();
    format!(
        "Settings of a --config TOML file (each is also a flag, `_` written `-`; flags \
         override the file):\n{top}  [road]\n{road}An unknown key or an \
         out-of-range value is an error naming the key, the value, the allowed range and \
         its line in the file.\n\nLaws:{laws}"
    )
}

/// `head` then `text` wrapped at 92 columns, its later lines under its first.
fn wrap(head: &str, text: &str) -> String {
    let indent = 2 + head.chars().count() + 1;
    let mut out = format!("  {head} ");
    let mut col = indent;
    for word in text.split_whitespace() {
        let n = word.chars().count();
        if col > indent && col + n > 92 {
            out += &format!("\n{:indent$}", "");
            col = indent;
        } else if col > indent {
            out.push(' ');
            col += 1;
        }
        out += word;
        col += n;
    }
    out + "\n"
}

#[derive(Debug, Args)]
pub(crate) struct MapArgs {
    /// TOML file setting any of the map's settings (its keys, listed in `map --help`, are
    /// the flags' names with `_` for `-`); flags override it.
    #[arg(long)]
    pub(crate) config: Option<std::path::PathBuf>,
    /// The map's settings, each a flag ([`MapConfig`]).
    #[command(flatten)]
    pub(crate) settings: Given<MapConfig>,
    /// The run lengths' own flags.
    #[command(flatten)]
    pub(crate) durations: DurationFlags,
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

impl MapArgs {
    /// The settings: `base` (the command's defaults), the `--config` file's keys over them,
    /// then the flags over those.
    pub(crate) fn config(&self, base: MapConfig) -> Result<MapConfig, SimError> {
        let mut cfg = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    invalid("config", path.display(), format!("a readable TOML file ({e})"))
                })?;
                MapConfig::from_toml_over(&base, &text, &path.display().to_string())?
            }
            None => base,
        };
        self.settings.lay_over(&mut cfg)?;
        self.durations.apply(&mut cfg);
        Ok(cfg)
    }

    /// Refuses the settings given that apply to `map` only, naming the first.
    pub(crate) fn refuse(&self, fields: &[&str], why: &str) -> Result<(), SimError> {
        for field in fields {
            let given = match *field {
                "force" => self.force,
                "resume" => self.resume,
                "shard" => self.shard.is_some(),
                id => self.settings.given(id),
            };
            if given {
                return Err(invalid(field.replace('_', "-"), "given", why));
            }
        }
        Ok(())
    }
}

/// A settings struct's flags as given on the command line, laid over a file's settings
/// afterwards ([`Given::lay_over`]): a flag not given leaves the file's value (or the
/// default) as it is.
#[derive(Debug, Clone)]
pub(crate) struct Given<T> {
    matches: clap::ArgMatches,
    settings: std::marker::PhantomData<T>,
}

impl<T: Args> Args for Given<T> {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        T::augment_args(cmd)
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        T::augment_args_for_update(cmd)
    }
}

impl<T> clap::FromArgMatches for Given<T> {
    fn from_arg_matches(matches: &clap::ArgMatches) -> Result<Self, clap::Error> {
        Ok(Self { matches: matches.clone(), settings: std::marker::PhantomData })
    }
    fn update_from_arg_matches(&mut self, matches: &clap::ArgMatches) -> Result<(), clap::Error> {
        self.matches = matches.clone();
        Ok(())
    }
}

impl<T: clap::FromArgMatches> Given<T> {
    /// Sets in `settings` every field whose flag was given.
    pub(crate) fn lay_over(&self, settings: &mut T) -> Result<(), SimError> {
        settings
            .update_from_arg_matches(&self.matches)
            .map_err(|e| invalid("flags", "given", e.to_string()))
    }

    /// Whether the flag of field `id` was given.
    pub(crate) fn given(&self, id: &str) -> bool {
        self.matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
    }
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

/// `ridemap optimize`'s own flags, and the start map's.
#[derive(Debug, Args)]
pub(crate) struct OptimizeArgs {
    /// Damper law.
    #[arg(long, default_value = "passive", help = law_help())]
    pub(crate) control: Control,
    /// The objective to minimise (one of the road's: rms_h1, roadhold, ms_disp, ms_acc on
    /// the white road; acc_rms, acc_w_rms, tyre_load_rms, lift_off on a physical one).
    #[arg(long)]
    pub(crate) objective: String,
    /// Exact values of the passive car instead of simulation.
    #[arg(long)]
    pub(crate) exact: bool,
    /// Roads of the final evaluation at the optimum (default 4 × --runs).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) final_runs: Option<i64>,
    /// Octave-band limits on the body's transmissibility |x_s / z| with --exact, as
    /// CENTRE_HZ=GAIN pairs, e.g. 1=1.5,2=1.2 (max |H1| over [f_c/√2, f_c √2] ≤ GAIN).
    #[arg(long, value_delimiter = ',', value_parser = octave_limit)]
    pub(crate) octave_limits: Vec<OctaveLimit>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// The map's settings: the start map (its grid, default 9 × 9, is the search's box),
    /// roads, durations, road model and constraints.
    #[command(flatten)]
    pub(crate) map: MapArgs,
}

/// A parser of `CENTRE_HZ=GAIN`.
fn octave_limit(pair: &str) -> Result<OctaveLimit, String> {
    let bad = || invalid("octave-limits", pair, "must be CENTRE_HZ=GAIN, e.g. 2=1.2").to_string();
    let (f, g) = pair.split_once('=').ok_or_else(bad)?;
    match (f.trim().parse::<f64>(), g.trim().parse::<f64>()) {
        (Ok(centre_hz), Ok(max_gain)) => Ok(OctaveLimit { centre_hz, max_gain }),
        _ => Err(bad()),
    }
}
