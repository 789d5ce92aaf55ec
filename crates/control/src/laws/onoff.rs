//! The switch (on–off) forms of Skyhook and Groundhook (MISSION §11, the study's reference
//! [10]): the damper is at its ceiling coefficient when the continuous law's damping would
//! be positive, at its floor otherwise.

use crate::{Coefficients, DamperLaw, LawInfo};

/// On–off Skyhook: `c = c_high` when `v_s (v_s − v_u) > 0`, else `c_low`; `f = c (v_s − v_u)`.
#[derive(Debug, Clone, Copy)]
pub struct SkyhookOnOff;

impl DamperLaw for SkyhookOnOff {
    const INFO: LawInfo = LawInfo {
        name: "skyhook-onoff",
        description: "semi-active, Skyhook's switch form: ceiling when v_s (v_s − v_u) > 0, else floor",
        semi_active: true,
        study_duration: None,
        feedback: false,
    };

    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        if vs * rel > 0.0 { c.high * rel } else { c.low * rel }
    }
}

/// On–off Groundhook: `c = c_high` when `−v_u (v_s − v_u) > 0`, else `c_low`;
/// `f = c (v_s − v_u)`.
#[derive(Debug, Clone, Copy)]
pub struct GroundhookOnOff;

impl DamperLaw for GroundhookOnOff {
    /// As Groundhook, whose estimates converge more slowly: 1200 s.
    const INFO: LawInfo = LawInfo {
        name: "groundhook-onoff",
        description: "semi-active, Groundhook's switch form: ceiling when −v_u (v_s − v_u) > 0, else floor",
        semi_active: true,
        study_duration: Some(1200.0),
        feedback: false,
    };

    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        if vu * rel < 0.0 { c.high * rel } else { c.low * rel }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{Groundhook, Skyhook};

    /// Hand-worked, floor 500 and ceiling 1500 N·s/m.
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients();
        // vs = 1, vu = 0: vs·rel = 1 > 0 → ceiling: 1500.
        assert_eq!(SkyhookOnOff::force(&c, 1.0, 0.0), 1500.0);
        // vs = 1, vu = 2: rel = −1, vs·rel < 0 → floor: −500.
        assert_eq!(SkyhookOnOff::force(&c, 1.0, 2.0), -500.0);
        // vs = −1, vu = −3: rel = 2, vs·rel = −2 → floor: 1000.
        assert_eq!(SkyhookOnOff::force(&c, -1.0, -3.0), 1000.0);
        // vs = 0: floor, whatever vu: rel = −0.5 → −250.
        assert_eq!(SkyhookOnOff::force(&c, 0.0, 0.5), -250.0);
        // Groundhook's: vu = −1, vs = 1: rel = 2, −vu·rel = 2 > 0 → ceiling: 3000.
        assert_eq!(GroundhookOnOff::force(&c, 1.0, -1.0), 3000.0);
        // vu = 1, vs = 2: rel = 1, −vu·rel = −1 → floor: 500.
        assert_eq!(GroundhookOnOff::force(&c, 2.0, 1.0), 500.0);
        // vu = 0: floor: rel = 1 → 500.
        assert_eq!(GroundhookOnOff::force(&c, 1.0, 0.0), 500.0);
        // Zero relative velocity: no force.
        assert_eq!(SkyhookOnOff::force(&c, 0.3, 0.3), 0.0);
        assert_eq!(GroundhookOnOff::force(&c, 0.3, 0.3), 0.0);
    }

    /// The switch forms follow the sign of the continuous law's coefficient: where
    /// Skyhook's (Groundhook's) force is at its ceiling (a coefficient ≥ the ceiling's) the
    /// on–off law is at its ceiling, and where that coefficient is ≤ 0 both are at the floor.
    /// (Between 0 and the floor the continuous law saturates at the floor, the switch at the
    /// ceiling.)
    #[test]
    fn agree_with_the_continuous_laws_at_their_bounds() {
        let c = crate::laws::study_coefficients();
        let vals = [-2.0, -1.0, -0.3, 0.2, 0.9, 1.7];
        for &vs in &vals {
            for &vu in &vals {
                let rel = vs - vu;
                if rel == 0.0 {
                    continue;
                }
                for (cont, onoff, coefficient) in [
                    (
                        Skyhook::force(&c, vs, vu),
                        SkyhookOnOff::force(&c, vs, vu),
                        c.nominal * vs / rel,
                    ),
                    (
                        Groundhook::force(&c, vs, vu),
                        GroundhookOnOff::force(&c, vs, vu),
                        -c.nominal * vu / rel,
                    ),
                ] {
                    if coefficient >= c.high {
                        assert_eq!((cont, onoff), (c.high * rel, c.high * rel), "at ({vs}, {vu})");
                    }
                    if coefficient <= 0.0 {
                        assert_eq!((cont, onoff), (c.low * rel, c.low * rel), "at ({vs}, {vu})");
                    }
                }
            }
        }
    }
}
