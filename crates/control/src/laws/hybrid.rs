//! Hybrid Skyhook–Groundhook (MISSION §11): the desired force `α` Skyhook's plus `1 − α`
//! Groundhook's, clamped between the floor and ceiling forces.

use crate::{Coefficients, DamperLaw, LawInfo, clamp_between};

/// Hybrid: the desired force `C (α v_s − (1 − α) v_u)` clamped between `c_low (v_s − v_u)`
/// and `c_high (v_s − v_u)`. `α = 1` is Skyhook and `α = 0` Groundhook, bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct Hybrid;

impl DamperLaw for Hybrid {
    const INFO: LawInfo = LawInfo {
        name: "hybrid",
        description: "semi-active, α Skyhook + (1 − α) Groundhook (alpha, default 0.5)",
        semi_active: true,
        study_duration: None,
        feedback: false,
    };

    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        let desired = c.nominal * (c.alpha * vs - (1.0 - c.alpha) * vu);
        clamp_between(desired, c.low * rel, c.high * rel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Bounds;
    use crate::laws::{Groundhook, Skyhook};

    /// Hand-worked at α = 0.5 (C = 1000, floor 500, ceiling 1500).
    #[test]
    fn hand_cases() {
        let c = crate::laws::study_coefficients();
        // vs = 1, vu = −1: desired 1000 (0.5 + 0.5) = 1000; rel = 2: [1000, 3000] → 1000.
        assert_eq!(Hybrid::force(&c, 1.0, -1.0), 1000.0);
        // vs = 1, vu = 0: desired 500; rel = 1: [500, 1500] → 500.
        assert_eq!(Hybrid::force(&c, 1.0, 0.0), 500.0);
        // vs = 2, vu = 1: desired 1000 (1 − 0.5) = 500; rel = 1 → 500.
        assert_eq!(Hybrid::force(&c, 2.0, 1.0), 500.0);
        // vs = 0, vu = −1: desired 500; rel = 1 → 500.
        assert_eq!(Hybrid::force(&c, 0.0, -1.0), 500.0);
        // vs = 1, vu = 3: desired 1000 (0.5 − 1.5) = −1000; rel = −2: [−3000, −1000] → −1000.
        assert_eq!(Hybrid::force(&c, 1.0, 3.0), -1000.0);
        // vs = 3, vu = 1: desired 1000 (1.5 − 0.5) = 1000; rel = 2: [1000, 3000] → 1000.
        assert_eq!(Hybrid::force(&c, 3.0, 1.0), 1000.0);
        // vs = 4, vu = 0: desired 2000; rel = 4: [2000, 6000] → 2000.
        assert_eq!(Hybrid::force(&c, 4.0, 0.0), 2000.0);
    }

    /// α = 1 is Skyhook and α = 0 Groundhook, bit for bit.
    #[test]
    fn alpha_one_and_zero_are_skyhook_and_groundhook() {
        let vals = [-2.0, -1.0, -0.3, 0.0, 0.2, 0.9, 1.7, 1e-300, 3e7];
        let sky = Coefficients::new(1000.0, Bounds::default().with_alpha(1.0).unwrap());
        let ground = Coefficients::new(1000.0, Bounds::default().with_alpha(0.0).unwrap());
        for &vs in &vals {
            for &vu in &vals {
                assert_eq!(
                    Hybrid::force(&sky, vs, vu).to_bits(),
                    Skyhook::force(&sky, vs, vu).to_bits()
                );
                assert_eq!(
                    Hybrid::force(&ground, vs, vu).to_bits(),
                    Groundhook::force(&ground, vs, vu).to_bits(),
                    "({vs}, {vu})"
                );
            }
        }
    }
}
