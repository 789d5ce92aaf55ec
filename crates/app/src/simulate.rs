//! `ridemap simulate`'s settings, defined once: the command's flags (clap, with the `clap`
//! feature) and the Python `ridemap.simulate` keywords (serde) read [`SimulateConfig`];
//! its defaults are the study's, as a map's. The point `(k_s, c_s)` is the command's own
//! (the Python call takes a list of them).

use ridemap_engine::control::{Bounds, Control};
use ridemap_engine::integrators::Scheme;
use ridemap_engine::{BurnIn, Parallelism, SimError, SimParams, Vehicle};
use serde::{Deserialize, Serialize};

use crate::map::{MapConfig, RoadConfig};
use crate::setting::{self, BurnInSetting};
#[cfg(feature = "clap")]
use crate::setting::{real, whole};

/// Every setting of a time-domain simulation at given points but the points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields, default)]
pub struct SimulateConfig {
    /// Damper law (`ridemap map --help` lists every law). By default, passive.
    #[serde(with = "setting::law")]
    #[cfg_attr(feature = "clap", arg(long, required = false, value_parser = setting::law_flag))]
    pub control: Control,
    /// Independent runs (roads), ≥ 2. By default, 7 (the study's).
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = whole("runs", 2)))]
    pub runs: usize,
    /// Simulated time per run after the burn-in, s. By default, 600 s.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("duration", "finite and > 0 s")))]
    pub duration: f64,
    /// Time step, s, in (0, 0.1]. By default, 1e-4 s.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("dt", "in (0, 0.1] s")))]
    pub dt: f64,
    /// Integrator, `euler` (the study's) or `rk4`. By default, `euler`.
    #[serde(with = "setting::one")]
    #[cfg_attr(feature = "clap", arg(long, required = false, value_parser = setting::flag::<Scheme>))]
    pub integrator: Scheme,
    /// Seed of the road streams, a whole number in [0, 2^64). By default, 1.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = setting::seed))]
    pub seed: u64,
    /// Burn-in before accumulating, s, or `auto` (until the start from rest has died out to
    /// 1e-3 of the stationary covariance, at most 10 % of the duration). By default, `auto`.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = BurnInSetting::flag))]
    pub burn_in: BurnInSetting,
    /// Semi-active floor, a factor of c_s. By default, 0.5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("floor", "finite and > 0 (a factor of c_s)")))]
    pub floor: f64,
    /// Semi-active ceiling, a factor of c_s, ≥ floor. By default, 1.5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("ceiling", "finite and ≥ floor (a factor of c_s)")))]
    pub ceiling: f64,
    /// The `hybrid` law's blend α in [0, 1]: α Skyhook + (1 − α) Groundhook. By default,
    /// 0.5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("alpha", "in [0, 1] (1: Skyhook, 0: Groundhook)")))]
    pub alpha: f64,
    /// Sprung mass M_s, kg. By default, 250.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("ms", "finite and > 0 (kg)")))]
    pub ms: f64,
    /// Unsprung mass M_u, kg. By default, 25.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("mu", "finite and > 0 (kg)")))]
    pub mu: f64,
    /// Tyre stiffness k_u, N/m. By default, 1e5.
    #[cfg_attr(feature = "clap", arg(long, required = false, allow_negative_numbers = true, value_parser = real("kt", "finite and > 0 (N/m)")))]
    pub kt: f64,
    /// The road, at one speed.
    #[cfg_attr(feature = "clap", command(flatten))]
    pub road: RoadConfig,
}

impl Default for SimulateConfig {
    /// The study's settings, as a map's ([`MapConfig::default`]), for the passive damper.
    fn default() -> Self {
        let m = MapConfig::default();
        Self {
            control: Control::Passive,
            runs: m.runs,
            duration: m.duration,
            dt: m.dt,
            integrator: m.integrator,
            seed: m.seed,
            burn_in: BurnInSetting(BurnIn::Auto),
            floor: m.floor,
            ceiling: m.ceiling,
            alpha: m.alpha,
            ms: m.ms,
            mu: m.mu,
            kt: m.kt,
            road: m.road,
        }
    }
}

impl SimulateConfig {
    /// These settings with `keys` (the Python keywords, as TOML keys) laid over them.
    ///
    /// # Errors
    /// serde's message naming an unknown key or a value of the wrong type.
    pub fn over(&self, keys: toml::Table) -> Result<Self, String> {
        setting::lay_over(self, keys)
    }

    /// The car without its suspension.
    pub fn vehicle(&self) -> Vehicle {
        Vehicle { ms: self.ms, mu: self.mu, kt: self.kt }
    }

    /// The engine's parameters of the simulation, checked, to run on `parallelism`.
    ///
    /// # Errors
    /// A setting out of range, named with its value and range.
    pub fn params(&self, parallelism: Parallelism) -> Result<SimParams, SimError> {
        let params = SimParams {
            control: self.control,
            bounds: Bounds::new(self.floor, self.ceiling)?.with_alpha(self.alpha)?,
            scheme: self.integrator,
            dt: self.dt,
            duration: self.duration,
            burn_in: self.burn_in.0,
            runs: self.runs,
            seed: self.seed,
            road: self.road.one()?,
            parallelism,
        };
        self.vehicle().validate()?;
        params.validate()?;
        Ok(params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The study's defaults, keys laid over them typed, and the errors named as the
    /// command line names them.
    #[test]
    fn settings_read_as_the_command_line_reads_them() {
        let d = SimulateConfig::default();
        assert_eq!((d.runs, d.duration, d.dt, d.seed), (7, 600.0, 1e-4, 1));
        let keys: toml::Table = toml::from_str(
            "control = \"skyhook\"\nburn_in = 2.5\nintegrator = \"rk4\"\n[road]\nmodel = \"iso8608:C\"\n",
        )
        .unwrap();
        let c = d.over(keys).unwrap();
        assert_eq!((c.control, c.integrator), (Control::Skyhook, Scheme::Rk4));
        assert_eq!(c.burn_in, BurnInSetting(BurnIn::Seconds(2.5)));
        assert_eq!(c.road.model, "iso8608:C");
        c.params(Parallelism::Global).unwrap();
        let bad = |text: &str| {
            let keys: toml::Table = toml::from_str(text).unwrap();
            d.over(keys).unwrap_err()
        };
        assert!(bad("control = \"sky\"").contains("`control` = sky"));
        assert!(bad("burn_in = \"soon\"").contains("`burn-in` = soon"));
        assert!(bad("runz = 3").contains("runz"));
        let e = SimulateConfig { runs: 1, ..d.clone() }.params(Parallelism::Global);
        assert!(e.unwrap_err().to_string().contains("runs"));
        let e = SimulateConfig { ms: -1.0, ..d }.params(Parallelism::Global);
        assert!(e.unwrap_err().to_string().contains("`ms` = -1"));
    }
}
