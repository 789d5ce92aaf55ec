//! Settings of `ridemap map`: defaults are the study's configuration (MISSION §7).

use serde::{Deserialize, Serialize};

use crate::engine::SimError;

/// Every setting of a response map. A TOML file may set any of them (unknown keys are
/// errors); command-line flags override the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Grid points per axis. By default, 41.
    pub points: usize,
    /// Lowest suspension stiffness, N/m. By default, 1e2.
    pub ks_min: f64,
    /// Highest suspension stiffness, N/m. By default, 1e5.
    pub ks_max: f64,
    /// Lowest nominal damping, N·s/m. By default, 1e2.
    pub cs_min: f64,
    /// Highest nominal damping, N·s/m. By default, 1e5.
    pub cs_max: f64,
    /// Independent runs (roads) per cell. By default, 7 (the study's).
    pub runs: usize,
    /// Simulated time per run for passive and Skyhook, s. By default, 600 s.
    pub duration: f64,
    /// Simulated time per run for Groundhook, s. By default, 1200 s (the study's).
    pub groundhook_duration: f64,
    /// Time step, s. By default, 1e-4 s.
    pub dt: f64,
    /// Integrator, `euler` or `rk4`. By default, `euler` (the study's).
    pub integrator: String,
    /// Controllers to map. By default, all three.
    pub controllers: Vec<String>,
    /// Semi-active floor, factor of c_s. By default, 0.5.
    pub floor: f64,
    /// Semi-active ceiling, factor of c_s. By default, 1.5.
    pub ceiling: f64,
    /// Seed of the road streams. By default, 1.
    pub seed: u64,
    /// Sprung mass, kg. By default, 250.
    pub ms: f64,
    /// Unsprung mass, kg. By default, 25.
    pub mu: f64,
    /// Tyre stiffness, N/m. By default, 1e5.
    pub kt: f64,
    /// Variance reduction of the semi-active maps: `none`, or `control-variate` — each
    /// semi-active `ms_disp` and `ms_acc` corrected by the passive car on the same roads,
    /// `semi − β (passive − exact passive)`, with β fitted per cell over its runs and the
    /// passive scheme's exact answers (measured against the paired ratio in
    /// validation/README.md). By default, `none`.
    pub variance_reduction: String,
    /// Output directory. By default, `ridemap-out`.
    pub out: String,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            points: 41,
            ks_min: 1e2,
            ks_max: 1e5,
            cs_min: 1e2,
            cs_max: 1e5,
            runs: 7,
            duration: 600.0,
            groundhook_duration: 1200.0,
            dt: 1e-4,
            integrator: "euler".into(),
            controllers: vec!["passive".into(), "skyhook".into(), "groundhook".into()],
            floor: 0.5,
            ceiling: 1.5,
            seed: 1,
            ms: 250.0,
            mu: 25.0,
            kt: 1e5,
            variance_reduction: "none".into(),
            out: "ridemap-out".into(),
        }
    }
}

impl MapConfig {
    /// Parses a TOML file's text. A setting out of range is reported with the line it is
    /// on.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] (syntax, unknown key, wrong type, or out of range).
    pub fn from_toml(text: &str, file: &str) -> Result<Self, SimError> {
        let cfg: MapConfig = toml::from_str(text).map_err(|e| SimError::InvalidSetting {
            field: "config",
            value: file.to_string(),
            allowed: format!("a valid ridemap map TOML file: {}", e.to_string().trim_end()),
        })?;
        cfg.validate().map_err(|e| match e {
            SimError::InvalidSetting { field, value, allowed } => {
                let line = text
                    .lines()
                    .position(|l| {
                        l.split('=').next().is_some_and(|k| k.trim() == field.replace('-', "_"))
                    })
                    .map(|i| format!(" ({file}, line {})", i + 1))
                    .unwrap_or_default();
                SimError::InvalidSetting { field, value, allowed: format!("{allowed}{line}") }
            }
            other => other,
        })?;
        Ok(cfg)
    }

    /// Checks every setting, naming the first bad one with its value and allowed range.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`].
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &'static str, value: String, allowed: &str| {
            Err(SimError::InvalidSetting { field, value, allowed: allowed.into() })
        };
        if !(2..=501).contains(&self.points) {
            return bad("points", self.points.to_string(), "must be in [2, 501] per axis");
        }
        for (field, v) in [
            ("ks_min", self.ks_min),
            ("ks_max", self.ks_max),
            ("cs_min", self.cs_min),
            ("cs_max", self.cs_max),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v.to_string(), "must be finite and > 0");
            }
        }
        if self.ks_max <= self.ks_min {
            return bad("ks_max", self.ks_max.to_string(), "must be > ks_min");
        }
        if self.cs_max <= self.cs_min {
            return bad("cs_max", self.cs_max.to_string(), "must be > cs_min");
        }
        if self.runs < 2 {
            return bad(
                "runs",
                self.runs.to_string(),
                "must be ≥ 2 (a standard error needs two runs)",
            );
        }
        for (field, v) in
            [("duration", self.duration), ("groundhook_duration", self.groundhook_duration)]
        {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v.to_string(), "must be finite and > 0 s");
            }
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return bad("dt", self.dt.to_string(), "must be in (0, 0.1] s");
        }
        if self.integrator.parse::<ridemap_integrators::Scheme>().is_err() {
            return bad("integrator", self.integrator.clone(), "must be `euler` or `rk4`");
        }
        if self.controllers.is_empty() {
            return bad(
                "controllers",
                "[]".into(),
                "must name at least one of passive, skyhook, groundhook",
            );
        }
        for c in &self.controllers {
            if c.parse::<ridemap_control::Control>().is_err() {
                return bad(
                    "controllers",
                    c.clone(),
                    "each must be passive, skyhook or groundhook",
                );
            }
        }
        if !matches!(self.variance_reduction.as_str(), "none" | "control-variate") {
            return bad(
                "variance_reduction",
                self.variance_reduction.clone(),
                "must be `none` or `control-variate`",
            );
        }
        ridemap_control::Bounds::new(self.floor, self.ceiling)?;
        ridemap_model::QuarterCarParams {
            ms: self.ms,
            mu: self.mu,
            kt: self.kt,
            ..Default::default()
        }
        .build()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_study() {
        let c = MapConfig::default();
        assert_eq!((c.points, c.runs, c.duration, c.groundhook_duration), (41, 7, 600.0, 1200.0));
        assert_eq!((c.dt, c.floor, c.ceiling), (1e-4, 0.5, 1.5));
        c.validate().unwrap();
        assert_eq!(MapConfig::from_toml("", "x.toml").unwrap(), c);
    }

    #[test]
    fn toml_errors_name_the_key_and_line() {
        let e = MapConfig::from_toml("runs = 3\npoints = 1\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`points` = 1") && e.contains("m.toml, line 2"), "{e}");
        let e = MapConfig::from_toml("pionts = 9\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("unknown field") && e.contains("pionts") && e.contains("line 1"), "{e}");
        let e =
            MapConfig::from_toml("controllers = [\"sky\"]\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("`controllers` = sky"), "{e}");
    }
}
