//! Groundhook (MISSION §5).

use crate::{Coefficients, DamperLaw, LawInfo, clamp_between};

/// Groundhook: `c = C_ground v_u / (v_u − v_s)` clipped to the bounds, evaluated without
/// dividing as the desired force `−C_ground v_u` clamped between the floor and ceiling
/// forces.
#[derive(Debug, Clone, Copy)]
pub struct Groundhook;

impl DamperLaw for Groundhook {
    /// The study's estimates converged more slowly for Groundhook; it ran 1200 s.
    const INFO: LawInfo = LawInfo {
        name: "groundhook",
        description: "semi-active, emulates a damper from wheel to ground",
        semi_active: true,
        study_duration: Some(1200.0),
        feedback: false,
    };

    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        clamp_between(-c.nominal * vu, c.low * rel, c.high * rel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-worked: c = C vu/(vu − vs) clipped to [500, 1500].
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients();
        // vs = 0, vu = 1: c = 1000, rel = -1 → f = -1000.
        assert_eq!(Groundhook::force(&c, 0.0, 1.0), -1000.0);
        // vs = 0.5, vu = 1: c = 2000 → 1500, rel = -0.5 → f = -750.
        assert_eq!(Groundhook::force(&c, 0.5, 1.0), -750.0);
        // vs = 3, vu = 1: c = -500 → floor 500, rel = 2 → f = 1000.
        assert_eq!(Groundhook::force(&c, 3.0, 1.0), 1000.0);
        // vs = -1, vu = 1: c = 500, rel = -2 → f = -1000.
        assert_eq!(Groundhook::force(&c, -1.0, 1.0), -1000.0);
        assert_eq!(Groundhook::force(&c, -0.5, -1.0), 750.0);
        assert_eq!(Groundhook::force(&c, 2.0, 2.0), 0.0);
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
                    let want = (c.nominal * vu / (vu - vs)).clamp(c.low, c.high) * rel;
                    assert!((Groundhook::force(&c, vs, vu) - want).abs() < 1e-12);
                }
            }
        }
    }
}
