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
    // The automatic burn-in is at most 10 % of a run.
    let total: f64 = controls.iter().map(|&l| 1.1 * duration_of(l)).sum::<f64>() / cfg.dt
        * (cells.len() * cfg.runs) as f64;
    start(total as u64);
    let mut maps = Vec::with_capacity(controls.len());
    for &control in &controls {
        let t = Instant::now();
        let params = SimParams {
            control,
            bounds,
            scheme,
            dt: cfg.dt,
            duration: duration_of(control),
            burn_in: BurnIn::Auto,
            runs: cfg.runs,
            seed: cfg.seed,
            ..SimParams::default()
        };
        let info = estimate_cells_with_progress(
            car,
            &cells,
            &params,
            &SpectralSettings::default(),
            progress,
        )?;
        maps.push(ControllerMap {
            control,
            duration: params.duration,
            burn_in: info.burn_in,
            cells: info.cells,
            max_hz: info.max_hz,
            resolution_hz: info.resolution_hz,
            seconds: t.elapsed().as_secs_f64(),
        });
    }
    Ok(MapResult { config: cfg.clone(), grid, exact, maps, seconds: t0.elapsed().as_secs_f64() })
}
