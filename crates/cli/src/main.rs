//! The `ridemap` command line.

use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use ridemap::control::{Bounds, Control};
use ridemap::engine::{self, BurnIn, SimError, SimParams};
use ridemap::format::sig;
use ridemap::integrators::Scheme;
use ridemap::model::{PeakSearch, QuarterCarParams};
use serde_json::json;

mod output;

/// Response maps of a quarter-vehicle suspension (passive, Skyhook, Groundhook).
#[derive(Debug, Parser)]
#[command(name = "ridemap", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Exact analytic objectives of the passive car at one (k_s, c_s).
    Analytic {
        #[command(flatten)]
        car: CarArgs,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Time-domain simulation at one (k_s, c_s): mean squares with standard errors.
    Simulate(SimulateArgs),
    /// Response maps over a (k_s, c_s) grid. With no arguments, the study's configuration:
    /// 41 × 41 log grid over [1e2, 1e5]², Euler at dt = 1e-4 s, 7 runs × 600 s (Groundhook
    /// 1200 s), bounds 0.5 / 1.5, all three controllers.
    #[command(after_long_help = MAP_SETTINGS)]
    Map(MapArgs),
    /// The kernel alone over one shared road: lane-steps per second.
    Bench {
        /// Damper law: passive, skyhook or groundhook.
        #[arg(long, default_value = "passive")]
        control: Control,
        /// Grid points (lanes).
        #[arg(long, default_value_t = 4096)]
        points: usize,
        /// Steps per lane, timed after an untimed warm-up of a quarter of them (at most
        /// 250 000).
        #[arg(long, default_value_t = 1e5)]
        steps: f64,
        /// Integrator: euler or rk4.
        #[arg(long, default_value = "euler")]
        integrator: Scheme,
        /// Also record triangular averages every this many steps, as a map does (200 at
        /// the default dt); by default, the plain kernel.
        #[arg(long)]
        record: Option<usize>,
        /// Print one JSON object instead of a line.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
struct CarArgs {
    /// Suspension stiffness k_s, N/m.
    #[arg(long, allow_negative_numbers = true)]
    ks: f64,
    /// Suspension damping c_s (nominal for semi-active laws), N·s/m.
    #[arg(long, allow_negative_numbers = true)]
    cs: f64,
    /// Sprung mass M_s, kg.
    #[arg(long, default_value_t = 250.0, allow_negative_numbers = true)]
    ms: f64,
    /// Unsprung mass M_u, kg.
    #[arg(long, default_value_t = 25.0, allow_negative_numbers = true)]
    mu: f64,
    /// Tyre stiffness k_u, N/m.
    #[arg(long, default_value_t = 1e5, allow_negative_numbers = true)]
    kt: f64,
}

impl CarArgs {
    fn params(&self) -> QuarterCarParams {
        QuarterCarParams { ms: self.ms, mu: self.mu, kt: self.kt, ks: self.ks, cs: self.cs }
    }
}

#[derive(Debug, Args)]
struct SimulateArgs {
    #[command(flatten)]
    car: CarArgs,
    /// Damper law: passive, skyhook or groundhook.
    #[arg(long, default_value = "passive")]
    control: Control,
    /// Independent runs (roads), at least 2.
    #[arg(long, default_value_t = 7)]
    runs: usize,
    /// Simulated time per run after the burn-in, s.
    #[arg(long, default_value_t = 600.0, allow_negative_numbers = true)]
    duration: f64,
    /// Time step, s.
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    dt: f64,
    /// Integrator: euler (the study's) or rk4.
    #[arg(long, default_value = "euler")]
    integrator: Scheme,
    /// Seed of the road streams.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Burn-in before accumulating, s, or `auto` (until the start from rest has died
    /// out to 1e-3 of the stationary covariance, at most 10 % of the duration).
    #[arg(long, default_value = "auto", allow_negative_numbers = true)]
    burn_in: String,
    /// Semi-active floor, as a factor of c_s.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    floor: f64,
    /// Semi-active ceiling, as a factor of c_s.
    #[arg(long, default_value_t = 1.5, allow_negative_numbers = true)]
    ceiling: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

const MAP_SETTINGS: &str = "Settings of a --config TOML file (flags override them), with defaults:
  points = 41                 grid points per axis, 2..=501
  ks_min = 1e2, ks_max = 1e5  suspension stiffness range, N/m (log-spaced)
  cs_min = 1e2, cs_max = 1e5  damping range, N·s/m (log-spaced)
  runs = 7                    independent roads per cell, ≥ 2
  duration = 600              s per run, passive and Skyhook
  groundhook_duration = 1200  s per run, Groundhook
  dt = 1e-4                   time step, s, in (0, 0.1]
  integrator = \"euler\"        euler or rk4
  controllers = [\"passive\", \"skyhook\", \"groundhook\"]
  floor = 0.5, ceiling = 1.5  semi-active bounds, factors of c_s
  seed = 1                    road streams
  ms = 250, mu = 25, kt = 1e5 masses (kg) and tyre stiffness (N/m)
  variance_reduction = \"none\" none or control-variate: semi-active ms_disp, ms_acc
                              corrected by the passive car on the same roads
  out = \"ridemap-out\"         output directory
An unknown key or an out-of-range value is an error naming the key, the value, the
allowed range and its line in the file.";

#[derive(Debug, Args)]
struct MapArgs {
    /// TOML file setting any of the map's settings (see `MapConfig`); flags override it.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Grid points per axis (default 41).
    #[arg(long)]
    points: Option<usize>,
    /// Runs (roads) per cell (default 7).
    #[arg(long)]
    runs: Option<usize>,
    /// Simulated time per run, s, for every controller (default 600; Groundhook 1200).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Groundhook's simulated time per run, s (default 1200, or --duration if given).
    #[arg(long, allow_negative_numbers = true)]
    groundhook_duration: Option<f64>,
    /// Comma-separated controllers (default passive,skyhook,groundhook).
    #[arg(long, value_delimiter = ',')]
    controllers: Option<Vec<String>>,
    /// Seed of the road streams (default 1).
    #[arg(long)]
    seed: Option<u64>,
    /// Semi-active variance reduction: none or control-variate (default none).
    #[arg(long)]
    variance_reduction: Option<String>,
    /// Output directory (default ridemap-out); an existing one is refused without --force.
    #[arg(long)]
    out: Option<String>,
    /// Replace an existing output directory.
    #[arg(long)]
    force: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analytic { car, json } => analytic(&car, json),
        Command::Simulate(args) => simulate(&args),
        Command::Bench { control, points, steps, integrator, record, json } => {
            bench(control, points, steps, integrator, record, json)
        }
        Command::Map(args) => map(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_input_error() { 2 } else { 1 })
        }
    }
}

fn map(args: &MapArgs) -> Result<(), SimError> {
    use ridemap::map::{self, MapConfig};
    let mut cfg = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| SimError::InvalidSetting {
                field: "config",
                value: path.display().to_string(),
                allowed: format!("a readable TOML file ({e})"),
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
        cfg.duration = v;
        cfg.groundhook_duration = v;
    }
    if let Some(v) = args.groundhook_duration {
        cfg.groundhook_duration = v;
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
    if let Some(v) = &args.variance_reduction {
        cfg.variance_reduction = v.clone();
    }
    cfg.validate()?;
    let out = std::path::PathBuf::from(&cfg.out);
    map::check_out(&out, args.force)?;
    eprintln!(
        "ridemap map: {} × {} cells, {} runs, controllers {}, {} at dt = {} s",
        cfg.points,
        cfg.points,
        cfg.runs,
        cfg.controllers.join(","),
        cfg.integrator,
        cfg.dt
    );
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {percent:>3}% lane-steps, ETA {eta}",
        )
        .expect("a valid template"),
    );
    let result = map::evaluate(&cfg, |total| bar.set_length(total), &|n| bar.inc(n));
    bar.finish_and_clear();
    let result = result?;
    let files = map::write(&result, &out, args.force)?;
    println!("wrote {} files to {} in {:.1} s:", files.len(), out.display(), result.seconds);
    for f in files {
        println!("  {}", f.display());
    }
    Ok(())
}

fn bench(
    control: Control,
    points: usize,
    steps: f64,
    scheme: Scheme,
    record: Option<usize>,
    json: bool,
) -> Result<(), SimError> {
    if record == Some(0) {
        return Err(SimError::InvalidSetting {
            field: "record",
            value: "0".into(),
            allowed: "≥ 1 steps per record".into(),
        });
    }
    if !(1.0..=1e13).contains(&steps) {
        return Err(SimError::InvalidSetting {
            field: "steps",
            value: steps.to_string(),
            allowed: "a whole number in [1, 1e13]".into(),
        });
    }
    let info = ridemap::bench::run(control, scheme, points, steps.round() as u64, record)?;
    if json {
        let v = json!({
            "lane_steps_per_s": info.lane_steps_per_s,
            "seconds": info.seconds,
            "points": info.points,
            "steps": info.steps,
            "control": control.name(),
            "integrator": scheme.name(),
            "record_every": record,
            "threads": rayon::current_num_threads(),
        });
        println!("{}", serde_json::to_string_pretty(&v).expect("JSON of numbers"));
    } else {
        println!(
            "{} {}: {} points × {} steps in {:.3} s = {:.4e} lane-steps/s on {} threads",
            control.name(),
            scheme,
            info.points,
            info.steps,
            info.seconds,
            info.lane_steps_per_s,
            rayon::current_num_threads()
        );
    }
    Ok(())
}

fn analytic(args: &CarArgs, json: bool) -> Result<(), SimError> {
    let car = args.params().build()?;
    let (rms_h1, ms_acc) = car.mean_squares()?;
    let search = PeakSearch::default();
    let road = car.roadhold(&search);
    let peak = car.peak_h1(&search);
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
        let v = json!({
            "rms_h1": rms_h1,
            "ms_acc": ms_acc,
            "roadhold": road.value,
            "roadhold_hz": road.hz,
            "peak_hz": peak.hz,
            "modes": modes,
        });
        println!("{}", serde_json::to_string_pretty(&v).expect("JSON of numbers"));
        return Ok(());
    }
    println!(
        "Passive quarter car, k_s = {} N/m, c_s = {} N·s/m (M_s = {} kg, M_u = {} kg, k_u = {} N/m)",
        args.ks, args.cs, args.ms, args.mu, args.kt
    );
    println!(
        "Exact (state space + Lyapunov); mean squares per unit one-sided road PSD in rad/s.\n"
    );
    let rows = vec![
        output::row("rms_h1", rms_h1, "rad/s", "∫₀^∞ |H1|² dw = E[x_s²]/S"),
        output::row("ms_acc", ms_acc, "rad/s⁵", "∫₀^∞ |w² H1|² dw = E[a_s²]/S"),
        output::row("roadhold", road.value, "-", "max_w |H2 − 1|, tyre deflection / road"),
        output::row("roadhold_hz", road.hz, "Hz", "where that peak lies"),
        output::row("peak_hz", peak.hz, "Hz", "where |H1| peaks"),
    ];
    output::print_table(&["quantity", "value", "unit", "meaning"], &rows);
    println!("\nModes (eigenvalues of A):");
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
    output::print_table(&["natural (Hz)", "damping ratio", "eigenvalue (1/s)"], &rows);
    Ok(())
}

fn simulate(args: &SimulateArgs) -> Result<(), SimError> {
    let burn_in = if args.burn_in == "auto" {
        BurnIn::Auto
    } else {
        let v: f64 = args.burn_in.parse().map_err(|_| SimError::InvalidSetting {
            field: "burn-in",
            value: args.burn_in.clone(),
            allowed: "a number of seconds ≥ 0, or `auto`".into(),
        })?;
        BurnIn::Seconds(v)
    };
    let params = SimParams {
        control: args.control,
        bounds: Bounds::new(args.floor, args.ceiling)?,
        scheme: args.integrator,
        dt: args.dt,
        duration: args.duration,
        burn_in,
        runs: args.runs,
        seed: args.seed,
        ..SimParams::default()
    };
    let car = args.car.params();
    let built = car.build()?;
    let info = engine::simulate(car, &[(args.car.ks, args.car.cs)], &params)?;
    let p = &info.points[0];
    let exact = if args.control == Control::Passive { Some(built.mean_squares()?) } else { None };
    if args.json {
        let mut v = json!({
            "ms_disp": p.ms_disp,
            "ms_disp_se": p.ms_disp_se,
            "ms_acc": p.ms_acc,
            "ms_acc_se": p.ms_acc_se,
        });
        if let Some((d, a)) = exact {
            v["ms_disp_exact"] = json!(d);
            v["ms_acc_exact"] = json!(a);
        }
        println!("{}", serde_json::to_string_pretty(&v).expect("JSON of numbers"));
        return Ok(());
    }
    println!(
        "{} damper, k_s = {} N/m, c_s = {} N·s/m; {} at dt = {} s; {} runs × {} s after a {} s burn-in; seed {}",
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
    println!(
        "Time-domain mean squares per unit one-sided road PSD in rad/s, ± one standard error over runs.\n"
    );
    let fmt_exact = |v: Option<f64>| v.map_or("-".to_string(), |v| sig(v, 6));
    let rows = vec![
        vec![
            "ms_disp".into(),
            sig(p.ms_disp, 6),
            sig(p.ms_disp_se, 2),
            fmt_exact(exact.map(|e| e.0)),
            "rad/s".into(),
        ],
        vec![
            "ms_acc".into(),
            sig(p.ms_acc, 6),
            sig(p.ms_acc_se, 2),
            fmt_exact(exact.map(|e| e.1)),
            "rad/s⁵".into(),
        ],
    ];
    output::print_table(&["quantity", "estimate", "± se", "exact", "unit"], &rows);
    Ok(())
}
