//! The ideal active suspension (MISSION §11): the damper replaced by an actuator that gives
//! any force, the LQR full-state feedback.

use crate::{Coefficients, DamperLaw, LawInfo, Sensed};

/// Active LQR: the force is `u = −(g₀ d + g₁ t + g₂ v_s + g₃ v_u + g₄ z)` with the point's
/// [`Coefficients::gains`] (the engine designs them at the point's spring), whatever its
/// sign against the relative velocity: an actuator, not a damper, so the damper's nominal
/// coefficient and bounds do not enter. Linear, so its closed loop has exact values
/// (Lyapunov), which the engine's `exact::active_lqr` computes and the simulated law is
/// tested against.
#[derive(Debug, Clone, Copy)]
pub struct ActiveLqr;

impl DamperLaw for ActiveLqr {
    const INFO: LawInfo = LawInfo {
        name: "active-lqr",
        description: "active, the ideal LQR full-state feedback force (an actuator; c_s unused)",
        semi_active: false,
        study_duration: None,
        feedback: true,
    };

    /// Without the deflections and the road: the velocity feedback alone, for one-off
    /// evaluations. The kernel calls [`DamperLaw::force_with`].
    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        Self::force_with(c, &Sensed::velocities(vs, vu))
    }

    #[inline(always)]
    fn force_with(c: &Coefficients, s: &Sensed) -> f64 {
        c.feedback(s)
    }

    /// None: the actuator's stability is its closed loop's, which the engine checks with
    /// the gains.
    fn extreme_coefficients(_: f64, _: crate::Bounds) -> Vec<f64> {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked with gains (1e4, −2e4, −800, 300, 5e3): the force may push energy in.
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients().with_gains([1e4, -2e4, -800.0, 300.0, 5e3]);
        let s = |vs, vu, travel, tyre, road| Sensed { vs, vu, travel, tyre, road };
        // u = −(1e4·0.01 − 800·1) = 700.
        assert_eq!(ActiveLqr::force_with(&c, &s(1.0, 0.0, 0.01, 0.0, 0.0)), 700.0);
        // u = −(1e4·0.1 − 800) = −200 against rel = 1: an actuator gives it.
        assert_eq!(ActiveLqr::force_with(&c, &s(1.0, 0.0, 0.1, 0.0, 0.0)), -200.0);
        // u = −(−2e4·0.01 + 5e3·0.1) = −300 at rest: a force without motion.
        assert_eq!(ActiveLqr::force_with(&c, &s(0.0, 0.0, 0.0, 0.01, 0.1)), -300.0);
        // The nominal coefficient and bounds do not enter.
        let other =
            Coefficients::new(77.0, crate::Bounds::new(0.1, 9.0).unwrap()).with_gains(c.gains);
        assert_eq!(
            ActiveLqr::force_with(&other, &s(0.3, -0.2, 0.02, 0.001, 0.05)),
            ActiveLqr::force_with(&c, &s(0.3, -0.2, 0.02, 0.001, 0.05))
        );
        assert!(ActiveLqr::extreme_coefficients(1000.0, crate::Bounds::default()).is_empty());
    }
}
