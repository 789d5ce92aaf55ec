//! `cargo xtask bench-report`: the kernel's lane-steps per second per law, scheme and
//! mode (median of three), beside the machine's arithmetic bound for the kernel's
//! operation counts (`benches/README.md`) and the NumPy baseline measured in the same run.

use std::path::PathBuf;
use std::process::Command;

use ridemap_benches::{PeakOp, peak};
use ridemap_engine::Parallelism;
use ridemap_engine::bench::run;
use ridemap_engine::control::Control;
use ridemap_engine::integrators::{OutputSet, Scheme};

/// Operations per lane-step on the fused path, counted from the kernel's generated code
/// (`benches/README.md`) with the kernel's two outputs (`x_s²`, `a_s²`):
/// `(FMA-unit ops, add-unit ops)`; multiplies and multiply-adds on the FMA units, adds,
/// subtracts, min/max on the add units. `None` for a law nobody has counted yet: its bound
/// is not printed rather than guessed.
fn ops(control: Control, scheme: Scheme, record: bool) -> Option<(f64, f64)> {
    let (f, a) = match (scheme, control) {
        (Scheme::Euler, Control::Passive) => (6.0, 6.0),
        (Scheme::Euler, Control::Skyhook | Control::Groundhook) => (8.0, 10.0),
        (Scheme::Rk4, Control::Passive) => (30.0, 32.0),
        (Scheme::Rk4, Control::Skyhook | Control::Groundhook) => (38.0, 48.0),
        #[allow(unreachable_patterns)]
        _ => return None,
    };
    Some(if record { (f + 2.0, a + 2.0) } else { (f, a) })
}

/// The lane-steps/s bound of a kernel of `f` FMA-unit and `a` add-unit operations per
/// lane-step at the measured peaks: `1 / max(F / FMA, A / add, (F + A) / both)`. On a CPU
/// whose units are separate, "both at once" is about the sum of the two peaks and the
/// last term never binds; where they share ports ("both" no faster than one), it does: the
/// operations' total over the one throughput.
fn bound_of(f: f64, a: f64, fma: f64, add: f64, both: f64) -> f64 {
    1.0 / (f / fma).max(a / add).max((f + a) / both)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The NumPy baseline's lane-steps/s for `control`, or why there is none.
fn numpy(script: &PathBuf, control: Control) -> Result<f64, String> {
    let out = Command::new("python3")
        .arg(script)
        .args([control.name(), "2500", "20000"])
        .env_remove("OPENBLAS_CORETYPE")
        .env_remove("OPENBLAS_L2_SIZE")
        .output()
        .map_err(|e| format!("python3 not runnable: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace()
        .find_map(|w| w.strip_prefix("lane_steps_per_s=").and_then(|v| v.parse().ok()))
        .ok_or_else(|| format!("baseline failed: {}", String::from_utf8_lossy(&out.stderr).trim()))
}

/// Makes sure `import numpy` works, installing it with pip if python3 is there without it.
fn ensure_numpy() -> Result<(), String> {
    let has = |cmd: &mut Command| cmd.status().map(|s| s.success()).unwrap_or(false);
    if has(Command::new("python3").args(["-c", "import numpy"])) {
        return Ok(());
    }
    if !has(Command::new("python3").arg("--version")) {
        return Err("no python3".into());
    }
    eprintln!("bench-report: installing numpy for the baseline (pip install --user numpy)");
    if has(Command::new("python3").args(["-m", "pip", "install", "--quiet", "--user", "numpy"]))
        || has(Command::new("python3").args(["-m", "pip", "install", "--quiet", "numpy"]))
    {
        Ok(())
    } else {
        Err("pip could not install numpy".into())
    }
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let script = std::env::var_os("RIDEMAP_NUMPY_BASELINE")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../shared/baselines/numpy_euler.py"));
    let threads = rayon::current_num_threads();
    let (fma, add) = (peak(PeakOp::Fma), peak(PeakOp::Add));
    let both = peak(PeakOp::Both);
    println!("bench-report: {threads} threads, 4096 lanes, best instruction set the CPU offers");
    println!(
        "measured arithmetic peak: FMA {fma:.3e}, add {add:.3e}, both at once {both:.3e} lane-ops/s \
         ({} units)",
        if both > 1.3 * fma.max(add) { "separate" } else { "shared" }
    );
    let baseline = if script.exists() {
        ensure_numpy()
    } else {
        Err(format!("{} not found", script.display()))
    };
    println!();
    println!(
        "{:<10} {:<6} {:<9} {:>14} {:>9} {:>12} {:>9} {:>14} {:>9}",
        "law", "scheme", "mode", "lane-steps/s", "ops F+A", "bound", "of bound", "NumPy", "×NumPy"
    );
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        for control in Control::ALL {
            for record in [false, true] {
                if record && scheme == Scheme::Rk4 {
                    continue;
                }
                let steps = if scheme == Scheme::Euler { 1_000_000 } else { 200_000 };
                let rate = median(
                    (0..3)
                        .map(|_| {
                            run(
                                control,
                                scheme,
                                4096,
                                steps,
                                record.then_some(200),
                                OutputSet::Study,
                                Parallelism::Global,
                            )
                            .expect("valid bench settings")
                            .lane_steps_per_s
                        })
                        .collect(),
                );
                let counts = ops(control, scheme, record);
                let bound = counts.map(|(f, a)| bound_of(f, a, fma, add, both));
                let np = match (&baseline, scheme, record) {
                    (Ok(()), Scheme::Euler, false) => numpy(&script, control),
                    (Err(e), Scheme::Euler, false) => Err(e.clone()),
                    _ => Err(String::new()),
                };
                let (np_s, ratio) = match &np {
                    Ok(v) => (format!("{v:.3e}"), format!("{:.0}×", rate / v)),
                    Err(e) if e.is_empty() => ("—".into(), "—".into()),
                    Err(_) => ("n/a".into(), "—".into()),
                };
                let na = || "n/a".to_string();
                println!(
                    "{:<10} {:<6} {:<9} {:>14.3e} {:>9} {:>12} {:>9} {:>14} {:>9}",
                    control.name(),
                    scheme.name(),
                    if record { "recording" } else { "plain" },
                    rate,
                    counts.map_or_else(na, |(f, a)| format!("{f:.0}+{a:.0}")),
                    bound.map_or_else(na, |b| format!("{b:.3e}")),
                    bound.map_or_else(na, |b| format!("{:.0}%", 100.0 * rate / b)),
                    np_s,
                    ratio
                );
                if let Err(e) = &np
                    && !e.is_empty()
                    && control == Control::Passive
                {
                    println!("  (NumPy baseline: {e})");
                }
            }
        }
    }
    println!(
        "\nbound = 1 / max(F / FMA peak, A / add peak, (F + A) / both-at-once peak): the \
         kernel's FMA-unit and add-unit operations per lane-step (benches/README.md) at the \
         measured peaks, both units busy at once (on shared units the operations' total at the \
         one throughput). NumPy: ../shared/baselines/numpy_euler.py, 2500 lanes × 20 000 steps, one \
         thread, this run."
    );
}

#[cfg(test)]
mod tests {
    use super::bound_of;

    /// Hand-worked: passive Euler (6 + 6) with separate units of 5e10 each (both 1e11) is
    /// bound by either unit, 5e10 / 6; with shared units (both 5e10) by the total, 5e10 / 12.
    #[test]
    fn bound_on_separate_and_shared_units() {
        assert_eq!(bound_of(6.0, 6.0, 5e10, 5e10, 1e11), 5e10 / 6.0);
        assert_eq!(bound_of(6.0, 6.0, 5e10, 5e10, 5e10), 5e10 / 12.0);
        // Skyhook (8 + 10): the add units bind on separate units.
        assert_eq!(bound_of(8.0, 10.0, 5e10, 5e10, 1e11), 5e9);
    }
}
