//! Evaluating a map: every controller over the whole grid, common random numbers across
//! cells and controllers (run `r` of every cell sees road `(seed, r)`).

use std::time::Instant;

use ridemap_control::{Bounds, Control};
use ridemap_integrators::{Scheme, stability};
use ridemap_model::{PeakSearch, QuarterCarParams};
use ridemap_optimize::{Grid, LogAxis};

use crate::cells::{CellEstimate, SpectralSettings, estimate_cells_with_progress};
use crate::engine::{BurnIn, SimError, SimParams};
use crate::map::MapConfig;
use crate::map::variance::{self, PassiveReference};

/// Exact passive objectives of one cell (MISSION §2–§3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact {
    /// ∫₀^∞ |H1|² dw, rad/s.
    pub rms_h1: f64,
    /// ∫₀^∞ |w² H1|² dw, rad/s⁵.
    pub ms_acc: f64,
    /// max |H2 − 1|.
    pub roadhold: f64,
    /// Where that peak lies, Hz.
    pub roadhold_hz: f64,
    /// Where |H1| peaks, Hz.
    pub peak_hz: f64,
}

/// One controller's map.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerMap {
    /// The law.
    pub control: Control,
    /// Simulated time per run, s.
    pub duration: f64,
    /// Burn-in used, s.
    pub burn_in: f64,
    /// One estimate per cell, in grid order.
    pub cells: Vec<CellEstimate>,
    /// Highest frequency of the spectral objectives, Hz.
    pub max_hz: f64,
    /// Welch bin spacing, Hz.
    pub resolution_hz: f64,
    /// Wall time, s.
    pub seconds: f64,
    /// Burn-in steps and recorded steps per run.
    pub steps: (u64, u64),
    /// Where the threads' time went.
    pub timing: crate::cells::Timing,
    /// When the control variate was applied (`variance_reduction = "control-variate"`,
    /// semi-active maps): the passive scheme's exact answers it used, per cell.
    pub reference: Option<Vec<PassiveReference>>,
}

/// A whole response map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapResult {
    /// The settings it was made with.
    pub config: MapConfig,
    /// The grid.
    pub grid: Grid,
    /// Exact passive objectives per cell, in grid order.
    pub exact: Vec<Exact>,
    /// One map per requested controller, in the order requested.
    pub maps: Vec<ControllerMap>,
    /// Passive maps over the same roads at a semi-active map's duration where no
    /// requested passive map has it (run for the control variate; not written).
    pub companions: Vec<ControllerMap>,
    /// Wall time of the whole evaluation, s.
    pub seconds: f64,
}

impl MapConfig {
    /// The grid these settings describe.
    pub fn grid(&self) -> Result<Grid, SimError> {
        let axis = |lo, hi, field_lo: &'static str| {
            LogAxis::new(lo, hi, self.points).map_err(|e| SimError::InvalidSetting {
                field: field_lo,
                value: lo.to_string(),
                allowed: e.to_string(),
            })
        };
        Ok(Grid {
            ks: axis(self.ks_min, self.ks_max, "ks_min")?,
            cs: axis(self.cs_min, self.cs_max, "cs_min")?,
        })
    }

    fn controls(&self) -> Vec<Control> {
        self.controllers.iter().filter_map(|c| c.parse().ok()).collect()
    }

    fn car(&self) -> QuarterCarParams {
        QuarterCarParams { ms: self.ms, mu: self.mu, kt: self.kt, ..QuarterCarParams::default() }
    }
}

/// Evaluates every requested controller over the grid. Every cell's stability is
/// checked for every controller before any simulation starts. `start(total)` is called
/// once with the lane-steps to do (burn-in included), then `progress(done)` from the
/// worker threads as batches finish their runs.
///
/// # Errors
/// Invalid settings, an unstable cell (named), or a blow-up (named).
pub fn evaluate(
    cfg: &MapConfig,
    start: impl FnOnce(u64),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<MapResult, SimError> {
    cfg.validate()?;
    let t0 = Instant::now();
    let grid = cfg.grid()?;
    let cells = grid.cells();
    let scheme: Scheme = cfg.integrator.parse().map_err(|e: String| SimError::InvalidSetting {
        field: "integrator",
        value: cfg.integrator.clone(),
        allowed: e,
    })?;
    let bounds = Bounds::new(cfg.floor, cfg.ceiling)?;
    let controls = cfg.controls();
    let car = cfg.car();
    let search = PeakSearch::default();
    let mut exact = Vec::with_capacity(cells.len());
    for &(ks, cs) in &cells {
        let c = QuarterCarParams { ks, cs, ..car }.build()?;
        for &law in &controls {
            stability::check(&c, law, bounds, scheme, cfg.dt)?;
        }
        let (rms_h1, ms_acc) = c.mean_squares()?;
        let road = c.roadhold(&search);
        let peak = c.peak_h1(&search);
        exact.push(Exact {
            rms_h1,
            ms_acc,
            roadhold: road.value,
            roadhold_hz: road.hz,
            peak_hz: peak.hz,
        });
    }
    let duration_of = |law: Control| {
        if law == Control::Groundhook { cfg.groundhook_duration } else { cfg.duration }
    };
    let control_variate = cfg.variance_reduction == "control-variate";
    // Semi-active maps whose duration no passive map shares need a passive companion on
    // the same roads for the control variate.
    let passive_duration = controls.contains(&Control::Passive).then_some(cfg.duration);
    let mut companions: Vec<f64> = Vec::new();
    if control_variate {
        for &l in controls.iter().filter(|&&l| l != Control::Passive) {
            let d = duration_of(l);
            if passive_duration != Some(d) && !companions.contains(&d) {
                companions.push(d);
            }
        }
    }
    // The automatic burn-in is at most 10 % of a run.
    let total: f64 = (controls.iter().map(|&l| duration_of(l)).sum::<f64>()
        + companions.iter().sum::<f64>())
        * 1.1
        / cfg.dt
        * (cells.len() * cfg.runs) as f64;
    start(total as u64);
    let params_of = |control: Control, duration: f64| SimParams {
        control,
        bounds,
        scheme,
        dt: cfg.dt,
        duration,
        burn_in: BurnIn::Auto,
        runs: cfg.runs,
        seed: cfg.seed,
        ..SimParams::default()
    };
    let run_one = |control: Control, duration: f64| -> Result<ControllerMap, SimError> {
        let t = Instant::now();
        let params = params_of(control, duration);
        let info = estimate_cells_with_progress(
            car,
            &cells,
            &params,
            &SpectralSettings::default(),
            progress,
        )?;
        Ok(ControllerMap {
            control,
            duration: params.duration,
            burn_in: info.burn_in,
            cells: info.cells,
            max_hz: info.max_hz,
            resolution_hz: info.resolution_hz,
            seconds: t.elapsed().as_secs_f64(),
            steps: (info.burn_steps, info.steps),
            timing: info.timing,
            reference: None,
        })
    };
    let mut maps = Vec::with_capacity(controls.len());
    for &control in &controls {
        maps.push(run_one(control, duration_of(control))?);
    }
    let mut companion_maps = Vec::with_capacity(companions.len());
    for &d in &companions {
        companion_maps.push(run_one(Control::Passive, d)?);
    }
    if control_variate {
        // Owned, since the semi-active maps beside them in `maps` are corrected in place.
        let passive: Vec<ControllerMap> = maps
            .iter()
            .filter(|m| m.control == Control::Passive)
            .chain(&companion_maps)
            .cloned()
            .collect();
        for m in maps.iter_mut().filter(|m| m.control != Control::Passive) {
            let p = passive
                .iter()
                .find(|p| p.duration == m.duration)
                .expect("a passive map of every semi-active duration");
            let (burn_steps, steps) = m.steps;
            let refs =
                variance::passive_references(car, &cells, scheme, cfg.dt, burn_steps, steps)?;
            for ((semi, pc), r) in m.cells.iter_mut().zip(&p.cells).zip(&refs) {
                variance::apply(semi, pc, r);
            }
            m.reference = Some(refs);
        }
    }
    Ok(MapResult {
        config: cfg.clone(),
        grid,
        exact,
        maps,
        companions: companion_maps,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
