//! Design constraints on a physical road's cells (MISSION §10: sag, working space,
//! lift-off), read from the registry's objectives. [`crate::optima`] applies them (and
//! adds [`Constraints::feasible`] for a map cell's estimates).

use crate::error::{SimError, invalid};
use crate::objectives::{LIFT_OFF, Objective, PerObjective, SAG, TRAVEL_RMS};

/// Design constraints on a physical road's cells (MISSION §10). A cell is feasible when
/// every set constraint holds for its estimates (or, for the exact passive map, its exact
/// values).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Constraints {
    /// Most static deflection `M_s g / k_s`, m.
    pub max_sag: Option<f64>,
    /// Working space, m: `3 · travel_rms` must fit it.
    pub max_travel: Option<f64>,
    /// Most Gaussian lift-off probability.
    pub max_lift_off: Option<f64>,
}

/// How many RMS values of travel the working space must hold.
pub const TRAVEL_SIGMAS: f64 = 3.0;

impl Constraints {
    /// Whether no constraint is set.
    pub fn is_empty(&self) -> bool {
        self.max_sag.is_none() && self.max_travel.is_none() && self.max_lift_off.is_none()
    }

    /// Checks the limits, naming the first bad one.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `max_sag`, `max_travel` or `max_lift_off`.
    pub fn validate(&self) -> Result<(), SimError> {
        for (field, v) in [("max_sag", self.max_sag), ("max_travel", self.max_travel)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(invalid(field, v, "must be finite and > 0 m"));
            }
        }
        if let Some(p) = self.max_lift_off
            && !(p > 0.0 && p < 1.0)
        {
            return Err(invalid("max_lift_off", p, "must be a probability in (0, 1)"));
        }
        Ok(())
    }

    /// The objectives the set constraints read.
    pub fn reads(&self) -> Vec<&'static Objective> {
        [
            (self.max_sag.is_some(), &SAG),
            (self.max_travel.is_some(), &TRAVEL_RMS),
            (self.max_lift_off.is_some(), &LIFT_OFF),
        ]
        .into_iter()
        .filter_map(|(set, o)| set.then_some(o))
        .collect()
    }

    /// Whether values (per objective of a physical set) meet every constraint.
    pub fn admits(&self, value: impl Fn(&Objective) -> f64) -> bool {
        self.max_sag.is_none_or(|m| value(&SAG) <= m)
            && self.max_travel.is_none_or(|m| TRAVEL_SIGMAS * value(&TRAVEL_RMS) <= m)
            && self.max_lift_off.is_none_or(|p| value(&LIFT_OFF) <= p)
    }

    /// Whether exact values meet every constraint.
    pub fn feasible_exact(&self, exact: &PerObjective<f64>) -> bool {
        self.admits(|o| exact[o])
    }

    /// The constraints in words, e.g. `3 × travel_rms ≤ 0.06 m, sag ≤ 0.1 m`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(m) = self.max_sag {
            parts.push(format!("sag ≤ {m} m"));
        }
        if let Some(m) = self.max_travel {
            parts.push(format!("{TRAVEL_SIGMAS} × travel_rms ≤ {m} m"));
        }
        if let Some(p) = self.max_lift_off {
            parts.push(format!("lift_off ≤ {p}"));
        }
        parts.join(", ")
    }
}
