//! Clipped LQR (clipped-optimal control, Tseng & Hedrick 1994; MISSION §11): the force of
//! the ideal active suspension, clipped to what the semi-active damper can give.

use crate::{Coefficients, DamperLaw, LawInfo, Sensed, clamp_between};

/// Clipped LQR: the desired force is the LQR active force `u = −(g₀ d + g₁ t + g₂ v_s + g₃
/// v_u + g₄ z)` with the point's [`Coefficients::gains`] (the engine designs them: the
/// `active-lqr` car's gains at the point's spring), clamped between the floor and ceiling
/// forces like Skyhook's. Where `u` would push energy in (`u` against the relative
/// velocity), the damper gives the floor's force, the one nearest to it.
#[derive(Debug, Clone, Copy)]
pub struct ClippedLqr;

impl DamperLaw for ClippedLqr {
    const INFO: LawInfo = LawInfo {
        name: "clipped-lqr",
        description: "semi-active, the active-lqr force clipped between floor and ceiling",
        semi_active: true,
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
        let rel = s.vs - s.vu;
        clamp_between(c.feedback(s), c.low * rel, c.high * rel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked with floor 500, ceiling 1500 N·s/m and gains (1e4, −2e4, −800, 300, 5e3).
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients().with_gains([1e4, -2e4, -800.0, 300.0, 5e3]);
        let s = |vs, vu, travel, tyre, road| Sensed { vs, vu, travel, tyre, road };
        // u = −(1e4·0.01 − 2e4·0 − 800·1 + 300·0 + 0) = 700; rel = 1: in [500, 1500] → 700.
        assert_eq!(ClippedLqr::force_with(&c, &s(1.0, 0.0, 0.01, 0.0, 0.0)), 700.0);
        // u = −(−800·1 + 300·(−1)) = 1100 with rel = 2: in [1000, 3000] → 1100.
        assert_eq!(ClippedLqr::force_with(&c, &s(1.0, -1.0, 0.0, 0.0, 0.0)), 1100.0);
        // u = −(1e4·0.1 − 800) = −200, rel = 1: it would push in → the floor's 500.
        assert_eq!(ClippedLqr::force_with(&c, &s(1.0, 0.0, 0.1, 0.0, 0.0)), 500.0);
        // u = −(−2e4·0.1 + 300·(−1)) = 2300 at rel = 1 → the ceiling's 1500.
        assert_eq!(ClippedLqr::force_with(&c, &s(0.0, -1.0, 0.0, 0.1, 0.0)), 1500.0);
        // The road term: u = −(5e3·0.2 + 300·(−1)) = −700 at rel = 1 → 500.
        assert_eq!(ClippedLqr::force_with(&c, &s(0.0, -1.0, 0.0, 0.0, 0.2)), 500.0);
        // No relative velocity: no force, whatever u.
        assert_eq!(ClippedLqr::force_with(&c, &s(0.3, 0.3, 0.05, 0.01, 0.1)), 0.0);
        // Gains equal to a passive damper's (g₂, g₃) = (−c, c) at c within the bounds give
        // that damper: u = c (v_s − v_u).
        let passive = crate::laws::study_coefficients().with_gains([0.0, 0.0, -900.0, 900.0, 0.0]);
        assert_eq!(ClippedLqr::force(&passive, 0.7, -0.3), 900.0);
    }
}
