//! Project automation: `cargo xtask <task>`. Thin by design: it only runs cargo from the
//! project root; the studies themselves live in `validation/` (`ridemap-validation`).

use std::path::PathBuf;
use std::process::{Command, ExitCode};

const USAGE: &str = "usage: cargo xtask <task> [args]

tasks (the studies take --threads N, default every core, and --out DIR, default validation):
  validate-analytic [--quick]   simulation against the exact analytic solution;
                                writes validation/analytic.csv (analytic-quick.csv with --quick)
  validate-map [--quick]        every passive cell of the default map (9 × 9 with --quick)
                                against exact references; writes validation/map-accuracy.csv
  rk4-dt [--quick]              the largest RK4 dt as accurate as Euler at 1e-4 (exact, no
                                simulation); writes validation/rk4-dt.csv
  convergence [--quick]         the study's convergence protocol (60 repetitions, runs 3…20,
                                50…1200 s) for every estimator; writes validation/convergence/.
                                --quick runs the reduced protocol as the snapshot test (insta)
                                and writes validation/convergence/quick/
  bench-report                  kernel lane-steps/s per law and scheme, fraction of the
                                arithmetic bound, ratio to the NumPy baseline (same run)";

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(task) = args.next() else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    let rest: Vec<String> = args.collect();
    match task.as_str() {
        "validate-analytic" => validation("analytic", &rest),
        "validate-map" => validation("map-accuracy", &rest),
        "rk4-dt" => validation("rk4-dt", &rest),
        "convergence" if rest.iter().any(|a| a == "--quick") => {
            // The snapshot test runs on rayon's global pool: `--threads N` sets its size.
            let threads = rest.iter().position(|a| a == "--threads").and_then(|i| rest.get(i + 1));
            let env: Vec<(&str, &str)> =
                threads.map(|n| ("RAYON_NUM_THREADS", n.as_str())).into_iter().collect();
            cargo_env(
                &env,
                &[
                    "test",
                    "--release",
                    "--quiet",
                    "-p",
                    "ridemap-validation",
                    "--test",
                    "convergence",
                    "--",
                    "--nocapture",
                ],
            )
        }
        "convergence" => validation("convergence", &rest),
        "bench-report" => cargo(&[
            "run",
            "--release",
            "--quiet",
            "-p",
            "ridemap-benches",
            "--bin",
            "bench-report",
        ]),
        "-h" | "--help" | "help" => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        other => {
            eprintln!("unknown task `{other}`\n{USAGE}");
            ExitCode::from(2)
        }
    }
}

fn project_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the root")
        .to_path_buf()
}

fn validation(study: &str, rest: &[String]) -> ExitCode {
    let mut args = vec!["run", "--release", "--quiet", "-p", "ridemap-validation", "--", study];
    args.extend(rest.iter().map(String::as_str));
    cargo(&args)
}

/// Runs cargo with `args` from the project root, passing its exit code on.
fn cargo(args: &[&str]) -> ExitCode {
    cargo_env(&[], args)
}

/// [`cargo`] with environment variables set for it.
fn cargo_env(env: &[(&str, &str)], args: &[&str]) -> ExitCode {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(project_root())
        .envs(env.iter().copied())
        .args(args)
        .status();
    match status {
        Ok(s) if s.success() => ExitCode::SUCCESS,
        Ok(s) => ExitCode::from(s.code().unwrap_or(1).clamp(1, 255) as u8),
        Err(e) => {
            eprintln!("xtask: could not run cargo: {e}");
            ExitCode::FAILURE
        }
    }
}
