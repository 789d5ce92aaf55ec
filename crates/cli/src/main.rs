//! The `ridemap` command line.

use std::process::ExitCode;

use clap::Parser as _;
use ridemap_app::memory::Memory;
use ridemap_engine::Parallelism;

use crate::args::{Cli, Command, Kernel};

mod args;
mod bounds;
mod commands;
mod output;
mod say;
mod terminal;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let parallelism = cli.threads.map_or(Parallelism::Global, Parallelism::Threads);
    let result = parallelism.validate().and_then(|()| {
        let memory = Memory::from_flag(cli.max_memory.as_deref())?;
        match cli.command {
            Command::Analytic { car, road, json } => commands::analytic(&car, &road, json),
            Command::Simulate(args) => commands::simulate(&args, parallelism, memory),
            Command::Bench { control, points, steps, integrator, record, outputs, json } => {
                if points <= ridemap_engine::bench::MAX_POINTS {
                    memory.check(ridemap_engine::bench::memory_bytes(points))?;
                }
                let kernel = Kernel { control, scheme: integrator, record, outputs };
                commands::bench(kernel, points, steps, json, parallelism)
            }
            Command::Map(args) => commands::run_map(&args, parallelism, memory),
            Command::Merge(args) => commands::merge(&args, parallelism),
            Command::Optimize(args) => commands::optimize(&args, parallelism),
            Command::Bounds(args) => bounds::run(&args, parallelism),
        }
    });
    match result {
        Ok(text) => emit(&text),
        Err(e) => {
            say!("error: {}", ridemap_app::say::readable(&e.to_string()));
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
            say!("error: could not write the output to stdout: {e}");
            ExitCode::FAILURE
        }
    }
}
