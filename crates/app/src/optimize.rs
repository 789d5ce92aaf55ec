//! `optimize` as a library call, run and shown: the search of [`crate::optimum::search`]
//! run and timed, its result as `ridemap optimize` prints it — one JSON object
//! ([`Optimized::json`]) or a table ([`Optimized::table`]).

use std::fmt::Write as _;

use ridemap_engine::optimize::Termination;
use ridemap_engine::refine::{RefineSpec, Refined, refine};
use ridemap_engine::{MapSpec, SimError};
use serde_json::json;

use crate::optimum::{describe, map_cost};

/// A search's result: the start map's spec, the refined optimum and the search's wall
/// time, s.
#[derive(Debug, Clone)]
pub struct Optimized {
    pub spec: MapSpec,
    pub refined: Refined,
    pub seconds: f64,
}

/// Runs the search `search` set up over `spec` (see [`crate::optimum::search`]).
///
/// # Errors
/// The engine's errors.
pub fn run(spec: MapSpec, search: &RefineSpec) -> Result<Optimized, SimError> {
    let t0 = std::time::Instant::now();
    let refined = refine(search)?;
    Ok(Optimized { spec, refined, seconds: t0.elapsed().as_secs_f64() })
}

impl Optimized {
    /// The result as one pretty JSON object ([`describe`] with the wall time), with a
    /// final newline.
    pub fn json(&self) -> String {
        let mut v = describe(&self.refined, &self.spec);
        v["seconds"] = json!(self.seconds);
        let mut text = serde_json::to_string_pretty(&v).expect("a JSON value");
        text.push('\n');
        text
    }

    /// The result as a table with the search's account.
    pub fn table(&self) -> String {
        table(&self.refined, &self.spec, self.seconds, map_cost(&self.spec, &self.refined))
    }
}

fn table(r: &Refined, spec: &MapSpec, seconds: f64, map_cost: f64) -> String {
    let o = r.objective;
    let mut t = String::new();
    let what = if r.exact {
        "exact".to_string()
    } else {
        format!("{} runs × {} s", spec.runs, spec.laws[0].duration)
    };
    let _ = writeln!(
        t,
        "Continuous optimum of {} ({}, {}) for {}: Nelder–Mead over (ln k_s, ln c_s) inside the start map's box, from its best cell ({what}).",
        o.name, o.unit, o.meaning, r.law
    );
    let _ = writeln!(t, "Road: {}.", spec.road.describe());
    if !spec.constraints.is_empty() {
        let _ = writeln!(t, "Constraints: {}.", spec.constraints.describe());
    }
    let se = |v: f64| if r.exact { "-".to_string() } else { format!("{v:.3e}") };
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "{:<26} {:>12} {:>14} {:>14} {:>10}",
        "", "k_s (N/m)", "c_s (N·s/m)", o.name, "± se"
    );
    let _ = writeln!(
        t,
        "{:<26} {:>12.5e} {:>14.5e} {:>14.6e} {:>10}",
        format!("best of {} cells", r.start_cells),
        r.start.ks,
        r.start.cs,
        r.start.value,
        se(r.start.se)
    );
    let label =
        if r.exact { "refined".to_string() } else { format!("refined ({} roads)", r.final_runs) };
    let _ = writeln!(
        t,
        "{:<26} {:>12.5e} {:>14.5e} {:>14.6e} {:>10}",
        label,
        r.optimum.ks,
        r.optimum.cs,
        r.optimum.value,
        se(r.optimum.se)
    );
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "Search: {} points in {} batches ({} iterations, {} restarts), {}{}.",
        r.evaluations,
        r.batches,
        r.iterations,
        r.restarts,
        if r.termination == Termination::Converged {
            "converged"
        } else {
            "stopped at the evaluation budget"
        },
        if r.on_boundary {
            "; the optimum is on the box's edge (widen the grid to look beyond it)"
        } else {
            ""
        }
    );
    if !r.exact {
        let total: f64 = r.simulated_s.iter().sum();
        let _ = writeln!(
            t,
            "Simulated time (points × runs × (burn-in {} s + duration)): start map {:.3e} s, search {:.3e} s, final {:.3e} s; total {:.3e} s against {:.3e} s for a 41 × 41 map of this law at these settings.",
            r.burn_in, r.simulated_s[0], r.simulated_s[1], r.simulated_s[2], total, map_cost
        );
        let _ = writeln!(
            t,
            "The search's own value there over the map's {} roads: {:.6e}.",
            spec.runs, r.search_value
        );
    }
    let _ = writeln!(t, "Wall time {seconds:.1} s.");
    t
}
