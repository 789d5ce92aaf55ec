//! Skyhook (MISSION §5).

use crate::{Coefficients, DamperLaw, LawInfo, clamp_between};

/// Skyhook: `c = C_sky v_s / (v_s − v_u)` clipped to the bounds, evaluated without dividing
/// as the desired force `C_sky v_s` clamped between the floor and ceiling forces.
#[derive(Debug, Clone, Copy)]
pub struct Skyhook;

impl DamperLaw for Skyhook {
    const INFO: LawInfo = LawInfo {
        name: "skyhook",
        description: "semi-active, emulates a damper from body to sky",
        semi_active: true,
        study_duration: None,
        feedback: false,
    };

    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        clamp_between(c.nominal * vs, c.low * rel, c.high * rel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked: c = C vs/(vs − vu) clipped to [500, 1500], force = c (vs − vu).
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients();
        // vs = 1, vu = 0: c = 1000 → f = 1000.
        assert_eq!(Skyhook::force(&c, 1.0, 0.0), 1000.0);
        // vs = 1, vu = 0.5: c = 2000 → ceiling 1500 → f = 750.
        assert_eq!(Skyhook::force(&c, 1.0, 0.5), 750.0);
        // vs = 1, vu = -1: c = 500 → f = 1000.
        assert_eq!(Skyhook::force(&c, 1.0, -1.0), 1000.0);
        // vs = 1, vu = -3: c = 250 → floor 500 → f = 2000.
        assert_eq!(Skyhook::force(&c, 1.0, -3.0), 2000.0);
        // vs = 1, vu = 2: c = -1000 (wants to push) → floor 500 → f = -500.
        assert_eq!(Skyhook::force(&c, 1.0, 2.0), -500.0);
        // Mirror: both velocities negated negates the force.
        assert_eq!(Skyhook::force(&c, -1.0, -2.0), 500.0);
        assert_eq!(Skyhook::force(&c, -1.0, -0.5), -750.0);
        // Zero relative velocity: no force, whatever vs.
        assert_eq!(Skyhook::force(&c, 0.7, 0.7), 0.0);
        assert_eq!(Skyhook::force(&c, 0.0, 0.0), 0.0);
    }

    /// The division-free form equals c(v) · rel with c computed by division and
    /// clipped, wherever the relative velocity is non-zero.
    #[test]
    fn division_free_equals_clipped_coefficient() {
        let c = crate::laws::study_coefficients();
        let vals = [-2.0, -1.0, -0.3, 0.0, 0.2, 0.9, 1.7];
        for &vs in &vals {
            for &vu in &vals {
                let rel = vs - vu;
                if rel != 0.0 {
                    let want = (c.nominal * vs / rel).clamp(c.low, c.high) * rel;
                    assert!((Skyhook::force(&c, vs, vu) - want).abs() < 1e-12);
                }
            }
        }
    }
}
