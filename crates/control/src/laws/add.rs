//! Acceleration-driven damping (ADD, Savaresi et al. 2005; MISSION §11): the damper at its
//! ceiling when the body's acceleration and the relative velocity have the same sign, at
//! its floor otherwise.

use crate::{Coefficients, DamperLaw, LawInfo, Sensed};

/// ADD: `c = c_high` when `a_s (v_s − v_u) > 0`, else `c_low`; `f = c (v_s − v_u)`. The
/// body's acceleration depends on the damper's own force, `M_s a_s = −(k_s (x_s − x_u) +
/// f)`: the law judges it with the ceiling's force, choosing the ceiling only when the
/// condition holds with it (where it would hold with the floor's force only, the floor).
#[derive(Debug, Clone, Copy)]
pub struct Add;

impl DamperLaw for Add {
    const INFO: LawInfo = LawInfo {
        name: "add",
        description: "semi-active, acceleration-driven damping: ceiling when a_s (v_s − v_u) > 0, else floor",
        semi_active: true,
        study_duration: None,
        feedback: false,
    };

    /// Without the spring the acceleration is unknown: the spring-free judgement (the
    /// damper's force alone), for one-off evaluations. The kernel calls
    /// [`DamperLaw::force_with`].
    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        Self::force_with(&Coefficients { spring: 0.0, ..*c }, &Sensed::velocities(vs, vu))
    }

    #[inline(always)]
    fn force_with(c: &Coefficients, s: &Sensed) -> f64 {
        let rel = s.vs - s.vu;
        let high = c.high * rel;
        // M_s a_s ∝ −(spring + f): the ceiling when −(spring + f_high) · rel > 0.
        if -(c.spring * s.travel + high) * rel > 0.0 { high } else { c.low * rel }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked with floor 500, ceiling 1500 N·s/m and a spring of 2e4 N/m.
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients().with_spring(2e4);
        let at = |vs, vu, travel| Sensed { travel, ..Sensed::velocities(vs, vu) };
        // Deflection −0.1 m (spring force −2000 N on the wheel), rel = 1: with the ceiling
        // M_s a_s = −(−2000 + 1500) = 500 > 0 and rel > 0 → ceiling: 1500.
        assert_eq!(Add::force_with(&c, &at(1.0, 0.0, -0.1)), 1500.0);
        // Deflection +0.1 m: M_s a_s = −(2000 + 1500) < 0 with rel > 0 → floor: 500.
        assert_eq!(Add::force_with(&c, &at(1.0, 0.0, 0.1)), 500.0);
        // rel = −1, deflection +0.1: −(2000 − 1500) = −500 < 0, rel < 0 → product > 0 →
        // ceiling: −1500.
        assert_eq!(Add::force_with(&c, &at(0.0, 1.0, 0.1)), -1500.0);
        // rel = −1, deflection 0.05 (1000 N): −(1000 − 1500) = 500 > 0 with rel < 0 → floor;
        // with the floor's force −(1000 − 500) = −500, the condition would hold: the
        // ambiguity resolves to the floor: −500.
        assert_eq!(Add::force_with(&c, &at(0.0, 1.0, 0.05)), -500.0);
        // No relative velocity: no force.
        assert_eq!(Add::force_with(&c, &at(0.4, 0.4, 0.1)), 0.0);
        // Without a spring, −f_high · rel = −1500 rel² < 0: always the floor.
        assert_eq!(Add::force(&c, 1.0, 0.0), 500.0);
    }
}
