//! The passive damper.

use crate::{Coefficients, DamperLaw, LawInfo};

/// Linear damper: `f = c_nom (v_s − v_u)`.
#[derive(Debug, Clone, Copy)]
pub struct Passive;

impl DamperLaw for Passive {
    const INFO: LawInfo = LawInfo {
        name: "passive",
        description: "linear damper at c_s",
        semi_active: false,
        study_duration: None,
        feedback: false,
    };

    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        c.nominal * (vs - vu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_is_linear_in_the_relative_velocity() {
        let c = crate::laws::study_coefficients();
        assert_eq!(Passive::force(&c, 1.0, 0.25), 750.0);
        assert_eq!(Passive::force(&c, 0.0, 0.0), 0.0);
    }
}
