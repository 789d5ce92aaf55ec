//! Damper laws: passive, Skyhook and Groundhook (MISSION §5).
//!
//! # Conventions
//! - The damper force `f` is the force the damper puts on the **wheel**, positive up;
//!   the body receives `−f`. A linear damper gives `f = c (v_s − v_u)`.
//! - A semi-active damper can only dissipate, with a coefficient between
//!   `floor · c_nom` and `ceiling · c_nom`. Its force is the *desired* force clamped
//!   between the two forces those coefficients would give at the current relative
//!   velocity. No division happens, so zero relative velocity is well defined (force 0).
//! - Skyhook's desired force emulates a damper from body to sky: `−C_sky v_s` on the
//!   body, i.e. `f = C_sky v_s`. Groundhook's emulates one from wheel to ground:
//!   `−C_ground v_u` on the wheel, i.e. `f = −C_ground v_u`. Here `C_sky = C_ground =
//!   c_nom`, the map's damping value.
//!
//! The crate knows nothing about integrators or roads; laws are zero-sized types so that
//! a kernel monomorphised over a law has no branch in its hot loop.

use thiserror::Error;

/// Why damper bounds are invalid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// Floor or ceiling out of range.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    InvalidBound {
        /// `floor` or `ceiling`.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
}

/// Floor and ceiling of a semi-active damper as factors of the nominal coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    floor: f64,
    ceiling: f64,
}

impl Default for Bounds {
    /// The study's bounds, 0.5 and 1.5.
    fn default() -> Self {
        Self { floor: 0.5, ceiling: 1.5 }
    }
}

impl Bounds {
    /// Bounds with `0 < floor ≤ ceiling`, both finite.
    ///
    /// # Errors
    /// [`ControlError::InvalidBound`] naming the offending factor.
    pub fn new(floor: f64, ceiling: f64) -> Result<Self, ControlError> {
        if !(floor.is_finite() && floor > 0.0) {
            return Err(ControlError::InvalidBound {
                field: "floor",
                value: floor,
                allowed: "must be finite and > 0".into(),
            });
        }
        if !(ceiling.is_finite() && ceiling >= floor) {
            return Err(ControlError::InvalidBound {
                field: "ceiling",
                value: ceiling,
                allowed: format!("must be finite and ≥ floor ({floor})"),
            });
        }
        Ok(Self { floor, ceiling })
    }
    /// Floor factor (of `c_nom`).
    pub fn floor(&self) -> f64 {
        self.floor
    }
    /// Ceiling factor (of `c_nom`).
    pub fn ceiling(&self) -> f64 {
        self.ceiling
    }
}

/// Which damper law, as a plain value (for configuration and dispatch).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Control {
    /// Linear damper at `c_nom`.
    Passive,
    /// Skyhook: a damper from body to sky.
    Skyhook,
    /// Groundhook: a damper from wheel to ground.
    Groundhook,
}

impl Control {
    /// All laws, in report order.
    pub const ALL: [Control; 3] = [Control::Passive, Control::Skyhook, Control::Groundhook];

    /// The name used on the command line and in output files.
    pub fn name(self) -> &'static str {
        match self {
            Control::Passive => "passive",
            Control::Skyhook => "skyhook",
            Control::Groundhook => "groundhook",
        }
    }

    /// Whether the law varies the damping coefficient (and so visits floor and ceiling).
    pub fn is_semi_active(self) -> bool {
        self != Control::Passive
    }

    /// The damping coefficients the law can select: `[c_nom]` for passive, the floor and
    /// ceiling coefficients otherwise.
    pub fn extreme_coefficients(self, c_nom: f64, bounds: Bounds) -> Vec<f64> {
        match self {
            Control::Passive => vec![c_nom],
            _ => vec![bounds.floor * c_nom, bounds.ceiling * c_nom],
        }
    }

    /// Damper force on the wheel (N), see the crate docs.
    pub fn force(self, c: &Coefficients, vs: f64, vu: f64) -> f64 {
        match self {
            Control::Passive => Passive::force(c, vs, vu),
            Control::Skyhook => Skyhook::force(c, vs, vu),
            Control::Groundhook => Groundhook::force(c, vs, vu),
        }
    }
}

impl std::str::FromStr for Control {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Control::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| {
            format!("unknown controller `{s}`: expected passive, skyhook or groundhook")
        })
    }
}

/// Coefficients of one damper (N·s/m): nominal, floor and ceiling values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// Nominal coefficient `c_nom` (also `C_sky` and `C_ground`).
    pub nominal: f64,
    /// `floor · c_nom`.
    pub low: f64,
    /// `ceiling · c_nom`.
    pub high: f64,
}

impl Coefficients {
    /// Coefficients for nominal `c_nom` and `bounds`.
    pub fn new(c_nom: f64, bounds: Bounds) -> Self {
        Self { nominal: c_nom, low: bounds.floor * c_nom, high: bounds.ceiling * c_nom }
    }
}

/// A damper law as a type, for monomorphised kernels.
pub trait DamperLaw: Copy + Send + Sync + 'static {
    /// The value form of the law.
    const CONTROL: Control;
    /// Damper force on the wheel (N).
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64;
}

/// `desired` clamped between `a` and `b`, whichever order they come in.
///
/// Written with comparisons rather than `f64::max`/`min`: those must return the non-NaN
/// operand, which costs a compare and a blend per call on x86; a select compiles to one
/// `maxpd`/`minpd`. The inputs are finite here (a NaN state is caught as a blow-up).
#[inline(always)]
pub fn clamp_between(desired: f64, a: f64, b: f64) -> f64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    let up = if desired > lo { desired } else { lo };
    if up < hi { up } else { hi }
}

/// Linear damper.
#[derive(Debug, Clone, Copy)]
pub struct Passive;
/// Skyhook law.
#[derive(Debug, Clone, Copy)]
pub struct Skyhook;
/// Groundhook law.
#[derive(Debug, Clone, Copy)]
pub struct Groundhook;

impl DamperLaw for Passive {
    const CONTROL: Control = Control::Passive;
    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        c.nominal * (vs - vu)
    }
}

impl DamperLaw for Skyhook {
    const CONTROL: Control = Control::Skyhook;
    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        clamp_between(c.nominal * vs, c.low * rel, c.high * rel)
    }
}

impl DamperLaw for Groundhook {
    const CONTROL: Control = Control::Groundhook;
    #[inline(always)]
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64 {
        let rel = vs - vu;
        clamp_between(-c.nominal * vu, c.low * rel, c.high * rel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coef() -> Coefficients {
        Coefficients::new(1000.0, Bounds::default())
    }

    /// Hand-worked: c = C vs/(vs − vu) clipped to [500, 1500], force = c (vs − vu).
    #[test]
    fn skyhook_hand_cases() {
        let c = coef();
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

    /// Hand-worked: c = C vu/(vu − vs) clipped to [500, 1500].
    #[test]
    fn groundhook_hand_cases() {
        let c = coef();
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
        let c = coef();
        let vals = [-2.0, -1.0, -0.3, 0.0, 0.2, 0.9, 1.7];
        for &vs in &vals {
            for &vu in &vals {
                let rel = vs - vu;
                if rel == 0.0 {
                    continue;
                }
                let sky = (c.nominal * vs / rel).clamp(c.low, c.high) * rel;
                let gnd = (c.nominal * vu / (vu - vs)).clamp(c.low, c.high) * rel;
                assert!((Skyhook::force(&c, vs, vu) - sky).abs() < 1e-12);
                assert!((Groundhook::force(&c, vs, vu) - gnd).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn passive_and_dispatch() {
        let c = coef();
        assert_eq!(Passive::force(&c, 1.0, 0.25), 750.0);
        for law in Control::ALL {
            assert_eq!(law.name().parse::<Control>().unwrap(), law);
        }
        assert_eq!(Control::Skyhook.force(&c, 1.0, 0.5), 750.0);
        assert!("sky".parse::<Control>().is_err());
        assert_eq!(
            Control::Skyhook.extreme_coefficients(1000.0, Bounds::default()),
            vec![500.0, 1500.0]
        );
    }

    #[test]
    fn bounds_are_checked() {
        assert!(Bounds::new(0.0, 1.0).unwrap_err().to_string().contains("`floor` = 0"));
        assert!(Bounds::new(0.8, 0.5).unwrap_err().to_string().contains("`ceiling` = 0.5"));
        assert_eq!(Bounds::new(0.5, 1.5).unwrap(), Bounds::default());
    }
}
