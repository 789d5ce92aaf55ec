//! Typed specifications: what to simulate, validated before any work. The CLI turns its
//! flags and TOML files into these; past it, no setting is a string.

use std::f64::consts::PI;
use std::sync::Arc;

use ridemap_control::{Bounds, Control};
use ridemap_integrators::{Plant, Scheme};
use ridemap_model::QuarterCarParams;
use ridemap_optimize::{Grid, LogAxis};
use ridemap_roads::{RoadModel, WhiteRoad};
use ridemap_spectral::{DecimatorDesign, MAX_FACTOR};

use crate::constraints::Constraints;
use crate::error::{SimError, invalid};
use crate::parallel::Parallelism;

/// The parts of the car a map does not sweep: masses and tyre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Sprung mass M_s, kg. By default, 250 kg (the study's).
    pub ms: f64,
    /// Unsprung mass M_u, kg. By default, 25 kg.
    pub mu: f64,
    /// Tyre stiffness k_u, N/m. By default, 1e5 N/m.
    pub kt: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        let p = QuarterCarParams::default();
        Self { ms: p.ms, mu: p.mu, kt: p.kt }
    }
}

impl Vehicle {
    /// The car at one grid point, before validation.
    pub fn at(&self, ks: f64, cs: f64) -> QuarterCarParams {
        QuarterCarParams { ms: self.ms, mu: self.mu, kt: self.kt, ks, cs }
    }

    /// What the kernel's lanes share.
    pub fn plant(&self) -> Plant {
        Plant { ms: self.ms, mu: self.mu, kt: self.kt }
    }

    /// Checks the masses and the tyre.
    ///
    /// # Errors
    /// [`SimError::Model`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        self.at(1.0, 1.0).build()?;
        Ok(())
    }
}

/// How long to let the start from rest die out before accumulating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BurnIn {
    /// Until the passive state covariance of every point is within 1e-3 of stationary
    /// under a white road (the car's own modes; a road model with states of its own is not
    /// waited for), at most 10 % of the duration.
    Auto,
    /// A fixed time, s.
    Seconds(f64),
}

/// Settings of a time-domain simulation of some points.
#[derive(Debug, Clone)]
pub struct SimParams {
    /// Damper law. By default, passive.
    pub control: Control,
    /// Semi-active floor and ceiling. By default, 0.5 and 1.5.
    pub bounds: Bounds,
    /// Integrator. By default, forward Euler (the study's).
    pub scheme: Scheme,
    /// Time step, s. By default, 1e-4 s (the study's).
    pub dt: f64,
    /// Simulated time per run after the burn-in, s. By default, 600 s.
    pub duration: f64,
    /// Burn-in before accumulating. By default, [`BurnIn::Auto`].
    pub burn_in: BurnIn,
    /// Independent runs (roads). By default, 7 (the study's).
    pub runs: usize,
    /// Seed of the road streams. By default, 1.
    pub seed: u64,
    /// The road. By default, the study's white road of 0.01 m per sample (results are
    /// normalised by its PSD, so the amplitude only matters for a law that is not
    /// scale-invariant: none here).
    pub road: Arc<dyn RoadModel>,
    /// Threads. By default, rayon's global pool.
    pub parallelism: Parallelism,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            control: Control::Passive,
            bounds: Bounds::default(),
            scheme: Scheme::Euler,
            dt: 1e-4,
            duration: STUDY_DURATION,
            burn_in: BurnIn::Auto,
            runs: 7,
            seed: 1,
            road: study_road(),
            parallelism: Parallelism::Global,
        }
    }
}

/// The most runs a simulation takes: a standard error over a million runs is plenty, and
/// every run's values are kept.
pub const MAX_RUNS: usize = 1_000_000;

/// The most time steps of a run (or of its burn-in).
pub const MAX_STEPS: f64 = 1e12;

/// The study's road: white, 0.01 m per sample.
pub fn study_road() -> Arc<dyn RoadModel> {
    Arc::new(WhiteRoad::new(0.01).expect("a positive sigma"))
}

impl SimParams {
    /// Checks every setting, naming the first bad one.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] or the road's own error.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return Err(invalid("dt", self.dt, "must be in (0, 0.1] s"));
        }
        if !(self.duration.is_finite() && self.duration >= 100.0 * self.dt) {
            return Err(invalid("duration", self.duration, "must be finite and ≥ 100 dt"));
        }
        if let BurnIn::Seconds(b) = self.burn_in
            && !(b.is_finite() && b >= 0.0)
        {
            return Err(invalid("burn-in", b, "must be finite and ≥ 0 s (or `auto`)"));
        }
        if !(2..=MAX_RUNS).contains(&self.runs) {
            return Err(invalid(
                "runs",
                self.runs,
                format!("must be in [2, {MAX_RUNS}] (a standard error needs two runs)"),
            ));
        }
        let steps = (self.duration / self.dt).round();
        let cap = |field: &str, v: f64| {
            invalid(
                field,
                v,
                format!(
                    "must be at most {:e} s ({MAX_STEPS:e} steps of dt = {} s)",
                    MAX_STEPS * self.dt,
                    self.dt
                ),
            )
        };
        if steps > MAX_STEPS {
            return Err(cap("duration", self.duration));
        }
        if let BurnIn::Seconds(b) = self.burn_in
            && (b / self.dt).round() > MAX_STEPS
        {
            return Err(cap("burn-in", b));
        }
        self.parallelism.validate()?;
        self.road.check(self.dt)?;
        Ok(())
    }
}

/// How transfer functions are estimated, in physical units: the records are decimated
/// to about `record_hz` (the simulation step divided by a whole factor) and the spectral
/// objectives use `[0, band_hz]`, whatever the time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralSpec {
    /// Rate of the decimated records, Hz: the decimation factor is the largest whole
    /// number that keeps the rate at least this. By default, 50 Hz (dt = 1e-4 s → 200).
    pub record_hz: f64,
    /// Highest frequency of the spectral objectives, Hz: the decimator's passband. By
    /// default, 20 Hz (80 % of the records' Nyquist frequency at 50 Hz).
    pub band_hz: f64,
    /// Longest Welch segment in decimated samples; the segment used is the largest power
    /// of two within 2/3 of a run's record (so each run gives at least two
    /// half-overlapping segments), up to this. Resolution matters more than averaging
    /// here: for a passive car the coherence is ~1, so even few segments give a precise
    /// `H`, while a resonance narrower than a few bins is smoothed by the window. By
    /// default, 32768 (655 s at 50 Hz: 0.0015 Hz bins); a 600 s run uses 16384 (0.0031 Hz
    /// bins, 40 for the 0.1 Hz body mode of k_s = 100 N/m).
    pub max_segment: usize,
}

impl Default for SpectralSpec {
    fn default() -> Self {
        Self { record_hz: 50.0, band_hz: 20.0, max_segment: 32768 }
    }
}

/// Fewest decimated samples in a Welch segment.
pub const MIN_SEGMENT: usize = 256;

/// A [`SpectralSpec`] resolved at one time step.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralPlan {
    /// Decimation factor from the simulation step to the records.
    pub decimation: usize,
    /// The band as a fraction of the records' Nyquist frequency.
    pub passband: f64,
    /// Record interval, s.
    pub dt_d: f64,
    /// Longest Welch segment, samples.
    pub max_segment: usize,
    /// The road's anti-alias decimator.
    pub design: DecimatorDesign,
}

impl SpectralSpec {
    /// The decimation and band at time step `dt`.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `record_hz`, `band_hz`, `max_segment` or `dt`
    /// when the records cannot hold the band at this `dt`.
    pub fn plan(&self, dt: f64) -> Result<SpectralPlan, SimError> {
        if !(self.record_hz.is_finite() && self.record_hz > 0.0) {
            return Err(invalid("record_hz", self.record_hz, "must be finite and > 0 Hz"));
        }
        let nyquist = 0.5 * self.record_hz;
        if !(self.band_hz.is_finite() && self.band_hz > 0.0 && self.band_hz < nyquist) {
            return Err(invalid(
                "band_hz",
                self.band_hz,
                format!("must be in (0, {nyquist}) Hz, below the records' Nyquist frequency"),
            ));
        }
        if self.max_segment < MIN_SEGMENT {
            return Err(invalid(
                "max_segment",
                self.max_segment,
                format!("must be ≥ {MIN_SEGMENT} samples"),
            ));
        }
        let exact = 1.0 / (dt * self.record_hz);
        let d = if (exact - exact.round()).abs() <= 1e-9 * exact {
            exact.round()
        } else {
            exact.floor()
        };
        if d.is_nan() || d < 1.0 {
            return Err(invalid(
                "dt",
                dt,
                format!(
                    "must be at most {} s, so that records at {} Hz can hold the {} Hz spectral band",
                    1.0 / self.record_hz,
                    self.record_hz,
                    self.band_hz
                ),
            ));
        }
        if d > MAX_FACTOR as f64 {
            return Err(invalid(
                "dt",
                dt,
                format!(
                    "must be at least {:e} s: records at {} Hz would need a decimation factor above {MAX_FACTOR}",
                    1.0 / (MAX_FACTOR as f64 * self.record_hz),
                    self.record_hz
                ),
            ));
        }
        let decimation = d as usize;
        let dt_d = dt * decimation as f64;
        let passband = self.band_hz / (0.5 / dt_d);
        let design = DecimatorDesign::new(decimation, passband).map_err(|_| {
            invalid(
                "band_hz",
                self.band_hz,
                "must leave the decimator a transition band below the records' Nyquist frequency",
            )
        })?;
        Ok(SpectralPlan { decimation, passband, dt_d, max_segment: self.max_segment, design })
    }
}

impl SpectralPlan {
    /// Highest frequency of the spectral objectives, rad/s.
    pub fn w_max(&self) -> f64 {
        self.passband * PI / self.dt_d
    }

    /// Highest frequency of the spectral objectives, Hz.
    pub fn max_hz(&self) -> f64 {
        self.passband * 0.5 / self.dt_d
    }

    /// The Welch segment for records of `samples` samples: the largest power of two within
    /// 2/3 of them, at most [`SpectralPlan::max_segment`].
    pub fn segment_len(&self, samples: usize) -> usize {
        (1usize << (samples * 2 / 3).max(1).ilog2()).min(self.max_segment)
    }

    /// A burn-in of `seconds` in steps of `dt`, rounded up to whole decimation blocks so
    /// that the road's decimator and the records stay aligned.
    pub fn burn_steps(&self, seconds: f64, dt: f64) -> u64 {
        let d = self.decimation as u64;
        ((seconds / dt).round() as u64).div_ceil(d) * d
    }

    /// The records of a run of `duration` s at `dt`: `(recorded steps, record samples,
    /// Welch segment)`, the steps in whole decimation blocks, the samples one fewer than
    /// the blocks (the triangular average needs two blocks for its first output).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `field` when a run is too short for a Welch
    /// segment of [`MIN_SEGMENT`] samples.
    pub fn records(
        &self,
        duration: f64,
        dt: f64,
        field: &str,
    ) -> Result<(u64, usize, usize), SimError> {
        let d = self.decimation as u64;
        let steps = ((duration / dt).round() as u64) / d * d;
        // The shortest run whose 2/3 holds a segment: 3/2 · MIN_SEGMENT samples, one more
        // block.
        let min_blocks = (MIN_SEGMENT * 3).div_ceil(2) + 1;
        if steps / d < min_blocks as u64 {
            return Err(invalid(
                field,
                duration,
                format!(
                    "must be ≥ {} s so that each run holds spectral segments of {MIN_SEGMENT} samples",
                    min_blocks as f64 * self.dt_d
                ),
            ));
        }
        let samples = (steps / d) as usize - 1;
        Ok((steps, samples, self.segment_len(samples)))
    }
}

/// Variance reduction of the semi-active maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VarianceReduction {
    /// None.
    #[default]
    None,
    /// Each semi-active time-domain mean square corrected by the passive car on the same
    /// roads, `semi − β (passive − exact passive)`, β fitted per cell over its runs
    /// ([`crate::variance`]).
    ControlVariate,
}

/// One law of a map and how long each of its runs is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawRun {
    /// The law.
    pub law: Control,
    /// Simulated time per run after the burn-in, s.
    pub duration: f64,
}

/// Every setting of a response map, typed. [`MapSpec::default`] is the study's
/// configuration (MISSION §7).
#[derive(Debug, Clone)]
pub struct MapSpec {
    /// The `(k_s, c_s)` grid. By default, 41 × 41 log-spaced over `[1e2, 1e5]²`.
    pub grid: Grid,
    /// Masses and tyre. By default, the study's.
    pub vehicle: Vehicle,
    /// The laws mapped, in report order, each with its run duration. By default, the
    /// study's three (passive, Skyhook, Groundhook), 600 s per run unless the law's study duration says otherwise
    /// (Groundhook 1200 s).
    pub laws: Vec<LawRun>,
    /// Independent runs (roads) per cell, shared by every law. By default, 7.
    pub runs: usize,
    /// Integrator. By default, forward Euler.
    pub scheme: Scheme,
    /// Time step, s. By default, 1e-4 s.
    pub dt: f64,
    /// Semi-active floor and ceiling. By default, 0.5 and 1.5.
    pub bounds: Bounds,
    /// The road. By default, the study's white road.
    pub road: Arc<dyn RoadModel>,
    /// Spectral estimation. By default, 50 Hz records, a 20 Hz band.
    pub spectral: SpectralSpec,
    /// Seed of the road streams. By default, 1.
    pub seed: u64,
    /// Variance reduction of the semi-active maps. By default, none.
    pub variance_reduction: VarianceReduction,
    /// Design constraints of the constrained optima (a physical road's). By default, none.
    pub constraints: Constraints,
    /// Threads. By default, rayon's global pool.
    pub parallelism: Parallelism,
    /// Precision-targeted sampling (`--precision`): runs added per cell until every
    /// minimised objective's 95 % half-width is within the target; `runs` is then unused.
    /// By default, none (every cell runs `runs` roads).
    pub precision: Option<Precision>,
}

/// Which objectives a precision target applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Targets {
    /// The comfort and road-holding pair: on the white road the study's `rms_h1` (f1) and
    /// `roadhold` (f2), the objectives its 20 % target was set for; on a physical road
    /// `acc_w_rms` and `tyre_load_rms`.
    #[default]
    Study,
    /// Every minimised objective of the road's family.
    Minimised,
}

impl Targets {
    /// Whether the target applies to `o`.
    pub fn covers(self, o: &crate::objectives::Objective) -> bool {
        use crate::objectives::{ACC_W_RMS, RMS_H1, ROADHOLD, TYRE_LOAD_RMS};
        let pair = [&RMS_H1, &ROADHOLD, &ACC_W_RMS, &TYRE_LOAD_RMS];
        o.minimised && (self == Targets::Minimised || pair.iter().any(|p| p.name == o.name))
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Targets::Study => "study",
            Targets::Minimised => "all",
        }
    }
}

/// Sequential sampling per cell (MISSION §11, `map --precision`), Stein's two-stage
/// procedure: a cell runs `min_runs` roads, whose spread `s₀` fixes the runs it needs,
/// `n = (t₀.₉₇₅,ₙ₀₋₁ s₀ / (target |value|))²` for its worst targeted objective, then that
/// many (one road at a time over every cell still short, lanes regrouped so that chunks
/// stay full), checked again with the value then (`s₀` stays), up to `max_runs`. The
/// reported half-width is [`Precision::half_width_of`], plus, for the passive car's
/// spectral estimates on the white road, their computed bias, which the target then leaves
/// Stein's less room for ([`crate::precision::Plan::half_width`],
/// [`crate::precision::room`]). The decision reads the cell's own
/// runs only, so its result is the same bits whatever its batch, the threads or the
/// shards.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Precision {
    /// The relative 95 % half-width, in (0, 1]. By default, 0.2 (the study's target).
    pub target: f64,
    /// Runs before the first check, ≥ 3. By default, 5.
    pub min_runs: usize,
    /// The most runs a cell takes. By default, 64.
    pub max_runs: usize,
    /// The objectives the target applies to. By default, the study's two.
    pub objectives: Targets,
}

impl Default for Precision {
    fn default() -> Self {
        Self { target: 0.2, min_runs: 5, max_runs: 64, objectives: Targets::Study }
    }
}

impl Precision {
    /// A target with the default run counts.
    pub fn new(target: f64) -> Self {
        Self { target, ..Self::default() }
    }

    /// The same with `min_runs` and `max_runs`.
    pub fn with_runs(self, min_runs: usize, max_runs: usize) -> Self {
        Self { min_runs, max_runs, ..self }
    }

    /// The same for `objectives`.
    pub fn with_objectives(self, objectives: Targets) -> Self {
        Self { objectives, ..self }
    }

    /// Checks the target and the run counts.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `precision`, `min_runs` or `max_runs`.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.target.is_finite() && self.target > 0.0 && self.target <= 1.0) {
            return Err(invalid(
                "precision",
                self.target,
                "must be a relative half-width in (0, 1], e.g. 20% or 0.2",
            ));
        }
        if !(3..=10_000).contains(&self.min_runs) {
            return Err(invalid("min_runs", self.min_runs, "must be a whole number in [3, 10000]"));
        }
        if !(self.min_runs..=10_000).contains(&self.max_runs) {
            return Err(invalid(
                "max_runs",
                self.max_runs,
                format!("must be a whole number in [min_runs ({}), 10000]", self.min_runs),
            ));
        }
        Ok(())
    }

    /// The 95 % half-width of a mean of the values `per_run` (Stein's two-stage interval;
    /// a precision map reports it plus any computed bias, `precision::Plan::half_width`): `t₀.₉₇₅,ₙ₀₋₁ · s₀ / √n`, `s₀` the standard deviation
    /// of the first `n₀ = min_runs` runs, on which alone the run count depends. For normal
    /// runs its coverage is exactly 95 % whatever the stopping (the count reads `s₀`, which
    /// is independent of the mean); an interval from all `n` runs' spread would undercover,
    /// since the rule stops where the spread happens to be small.
    pub fn half_width_of(&self, per_run: &[f64]) -> f64 {
        let n0 = self.min_runs.min(per_run.len());
        if n0 < 2 {
            return f64::INFINITY;
        }
        let first = &per_run[..n0];
        let mean = first.iter().sum::<f64>() / n0 as f64;
        let s0 = (first.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n0 - 1) as f64).sqrt();
        t_975(n0 - 1) * s0 / (per_run.len() as f64).sqrt()
    }

    /// The largest `half-width / (target · |value|)` over the targeted objectives among
    /// `estimates` (each an objective, its value and its per-run values): at most 1 when
    /// every one is within the target.
    pub fn worst_ratio<'a>(
        &self,
        estimates: impl IntoIterator<Item = (&'a crate::objectives::Objective, f64, &'a [f64])>,
    ) -> f64 {
        estimates
            .into_iter()
            .filter(|(o, _, _)| self.objectives.covers(o))
            .map(|(_, value, per_run)| self.half_width_of(per_run) / (self.target * value.abs()))
            .fold(0.0, f64::max)
    }
}

/// Student's t quantile 0.975 at `dof ≥ 1` degrees of freedom.
fn t_975(dof: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, dof as f64).expect("dof ≥ 1").inverse_cdf(0.975)
}

/// The map's default duration per run, s (the study's, for laws without a duration of
/// their own).
pub const STUDY_DURATION: f64 = 600.0;

impl Default for MapSpec {
    fn default() -> Self {
        let axis = LogAxis::new(1e2, 1e5, 41).expect("the study's axis");
        Self {
            grid: Grid { ks: axis, cs: axis },
            vehicle: Vehicle::default(),
            laws: Control::STUDY
                .iter()
                .map(|&law| LawRun {
                    law,
                    duration: law.study_duration().unwrap_or(STUDY_DURATION),
                })
                .collect(),
            runs: 7,
            scheme: Scheme::Euler,
            dt: 1e-4,
            bounds: Bounds::default(),
            road: study_road(),
            spectral: SpectralSpec::default(),
            seed: 1,
            variance_reduction: VarianceReduction::None,
            constraints: Constraints::default(),
            parallelism: Parallelism::Global,
            precision: None,
        }
    }
}

impl MapSpec {
    /// The time-domain settings of one law's runs.
    pub fn sim_params(&self, run: LawRun) -> SimParams {
        SimParams {
            control: run.law,
            bounds: self.bounds,
            scheme: self.scheme,
            dt: self.dt,
            duration: run.duration,
            burn_in: BurnIn::Auto,
            runs: self.precision.map_or(self.runs, |p| p.max_runs),
            seed: self.seed,
            road: self.road.clone(),
            parallelism: self.parallelism,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At the study's settings the plan is the old fixed one, bit for bit: factor 200,
    /// passband 0.8, band 20 Hz; at other steps the band stays 20 Hz.
    #[test]
    fn the_band_is_set_in_hertz() {
        let s = SpectralSpec::default();
        let p = s.plan(1e-4).unwrap();
        assert_eq!((p.decimation, p.passband), (200, 0.8));
        assert_eq!(p.w_max(), 0.8 * PI / (1e-4 * 200.0));
        assert_eq!(p.max_hz(), 20.0);
        for (dt, d) in [(2e-4, 100), (1e-3, 20), (5e-5, 400), (3e-4, 66)] {
            let p = s.plan(dt).unwrap();
            assert_eq!(p.decimation, d, "dt = {dt}");
            assert!((p.max_hz() - 20.0).abs() < 1e-12, "dt = {dt}: {} Hz", p.max_hz());
            assert!(p.passband <= 0.8 + 1e-15);
        }
        let e = s.plan(0.05).unwrap_err().to_string();
        assert!(e.contains("`dt` = 0.05") && e.contains("20 Hz"), "{e}");
        let e = s.plan(1e-7).unwrap_err().to_string();
        assert!(e.contains("`dt` = 0.0000001") && e.contains("at least"), "{e}");
        let e = SpectralSpec { band_hz: 25.0, ..s }.plan(1e-4).unwrap_err().to_string();
        assert!(e.contains("`band_hz` = 25 ") && e.contains("Nyquist"), "{e}");
        assert_eq!(p.segment_len(30_000), 16384);
        assert_eq!(p.segment_len(1_000_000), 32768);
        // The map's 600 s runs: 29 999 samples, segments of 16 384; the shortest run holds
        // 385 blocks (384 samples, 2/3 of which is 256).
        let p = s.plan(1e-4).unwrap();
        assert_eq!(p.records(600.0, 1e-4, "duration").unwrap(), (6_000_000, 29_999, 16384));
        assert_eq!(p.records(7.7, 1e-4, "duration").unwrap().2, 256);
        let e = p.records(7.68, 1e-4, "duration").unwrap_err().to_string();
        assert!(e.contains("must be ≥ 7.7 s"), "{e}");
        assert_eq!((p.burn_steps(6.0, 1e-4), p.burn_steps(6.01, 1e-4)), (60_000, 60_200));
    }

    #[test]
    fn defaults_are_the_study_and_bad_laws_are_named() {
        let m = MapSpec::default();
        m.validate().unwrap();
        let d: Vec<(Control, f64)> = m.laws.iter().map(|r| (r.law, r.duration)).collect();
        assert_eq!(
            d,
            [(Control::Passive, 600.0), (Control::Skyhook, 600.0), (Control::Groundhook, 1200.0)]
        );
        let twice = MapSpec {
            laws: vec![LawRun { law: Control::Passive, duration: 60.0 }; 2],
            ..MapSpec::default()
        };
        assert!(twice.validate().unwrap_err().to_string().contains("at most once"));
        let bad = MapSpec {
            laws: vec![LawRun { law: Control::Groundhook, duration: -1.0 }],
            ..MapSpec::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("`duration of groundhook` = -1"));
        let short = MapSpec {
            laws: vec![LawRun { law: Control::Skyhook, duration: 0.015 }],
            ..MapSpec::default()
        };
        let e = short.validate().unwrap_err().to_string();
        assert!(e.contains("`duration of skyhook` = 0.015") && e.contains("≥ 7.7 s"), "{e}");
        let cv = MapSpec {
            runs: 2,
            variance_reduction: VarianceReduction::ControlVariate,
            ..MapSpec::default()
        };
        assert!(cv.validate().unwrap_err().to_string().contains("`runs` = 2"));
    }
}
