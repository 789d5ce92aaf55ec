//! Damper laws (MISSION §5) and their registry.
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
//! # The registry
//! A law is a zero-sized type implementing [`DamperLaw`] (its [`LawInfo`] — name,
//! description, whether it is semi-active, its study duration — and its force), one file
//! under `laws/` with a `mod`/`pub use` line in `laws/mod.rs`, plus one line in the
//! `registry!` invocation below, which generates the value enum [`Control`] with
//! [`Control::ALL`], parsing, names, and the one dispatch from a value to the law's type,
//! [`Control::dispatch`]: kernels are monomorphised over the law, so the hot loop has no
//! branch on it.
//!
//! The crate knows nothing about integrators or roads.

use thiserror::Error;

mod laws;
mod registry;

use registry::registry;

pub use laws::*;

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

/// Floor and ceiling of a semi-active damper as factors of the nominal coefficient, and
/// the `hybrid` law's blend `α` (the other laws ignore it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    floor: f64,
    ceiling: f64,
    alpha: f64,
}

impl Default for Bounds {
    /// The study's bounds, 0.5 and 1.5; `α` = 0.5.
    fn default() -> Self {
        Self { floor: 0.5, ceiling: 1.5, alpha: 0.5 }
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
        Ok(Self { floor, ceiling, alpha: 0.5 })
    }

    /// The same bounds with the `hybrid` law's blend `α` in `[0, 1]` (1: Skyhook, 0:
    /// Groundhook).
    ///
    /// # Errors
    /// [`ControlError::InvalidBound`] naming `alpha`.
    pub fn with_alpha(self, alpha: f64) -> Result<Self, ControlError> {
        if !(0.0..=1.0).contains(&alpha) {
            return Err(ControlError::InvalidBound {
                field: "alpha",
                value: alpha,
                allowed: "must be in [0, 1] (1: Skyhook, 0: Groundhook)".into(),
            });
        }
        Ok(Self { alpha, ..self })
    }

    /// The `hybrid` law's blend `α`.
    pub fn alpha(&self) -> f64 {
        self.alpha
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

/// Coefficients of one damper (N·s/m): nominal, floor and ceiling values; and what the laws
/// that read more than the velocities need: the spring's stiffness and the feedback gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// Nominal coefficient `c_nom` (also `C_sky` and `C_ground`).
    pub nominal: f64,
    /// `floor · c_nom`.
    pub low: f64,
    /// `ceiling · c_nom`.
    pub high: f64,
    /// The `hybrid` law's blend `α` (dimensionless: the kernel's scaling leaves it).
    pub alpha: f64,
    /// The spring's stiffness `k_s`, N/m (0 unless set with [`Coefficients::with_spring`]).
    pub spring: f64,
    /// Full-state feedback gains for the laws with [`LawInfo::feedback`]: the active force
    /// `u = −(g₀ d + g₁ t + g₂ v_s + g₃ v_u + g₄ z)` over the [`Sensed`] travel `d`, tyre
    /// deflection `t`, velocities and road height `z`; N/m for the positions, N·s/m for the
    /// velocities. Zero unless set with [`Coefficients::with_gains`].
    pub gains: [f64; 5],
}

impl Coefficients {
    /// Coefficients for nominal `c_nom` and `bounds`.
    pub fn new(c_nom: f64, bounds: Bounds) -> Self {
        Self {
            nominal: c_nom,
            low: bounds.floor * c_nom,
            high: bounds.ceiling * c_nom,
            alpha: bounds.alpha,
            spring: 0.0,
            gains: [0.0; 5],
        }
    }

    /// The same coefficients with the spring's stiffness `k_s` (N/m).
    pub fn with_spring(self, ks: f64) -> Self {
        Self { spring: ks, ..self }
    }

    /// The same coefficients with feedback gains (see [`Coefficients::gains`]).
    pub fn with_gains(self, gains: [f64; 5]) -> Self {
        Self { gains, ..self }
    }

    /// The feedback force `u = −(g₀ d + g₁ t + g₂ v_s + g₃ v_u + g₄ z)` of the gains.
    #[inline(always)]
    pub fn feedback(&self, s: &Sensed) -> f64 {
        let g = &self.gains;
        -(g[0] * s.travel + g[1] * s.tyre + g[2] * s.vs + g[3] * s.vu + g[4] * s.road)
    }
}

/// What a law may read of the car and the road at an instant besides the velocities: the
/// spring's deflection, the tyre's and the road height, m (the kernel's positions are not
/// scaled).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sensed {
    /// Body velocity `v_s` (in the kernel's units, `dt v_s`).
    pub vs: f64,
    /// Wheel velocity `v_u` (in the kernel's units, `dt v_u`).
    pub vu: f64,
    /// Suspension travel `d = x_s − x_u`.
    pub travel: f64,
    /// Tyre deflection `t = x_u − z`.
    pub tyre: f64,
    /// Road height `z` under the wheel.
    pub road: f64,
}

impl Sensed {
    /// The velocities alone (deflections and road zero), for one-off evaluations.
    pub fn velocities(vs: f64, vu: f64) -> Self {
        Self { vs, vu, ..Self::default() }
    }
}

/// What the registry knows of a law besides its force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawInfo {
    /// The name on the command line and in output files.
    pub name: &'static str,
    /// One line saying what the law does, for help texts.
    pub description: &'static str,
    /// Whether the law varies the damping coefficient (and so visits floor and ceiling).
    pub semi_active: bool,
    /// Simulated time per run the study used for this law when it differs from the
    /// map's duration (the study ran Groundhook 1200 s against 600 s for the others), s.
    pub study_duration: Option<f64>,
    /// Whether the law reads the feedback [`Coefficients::gains`], which the engine designs
    /// at every point (the LQR of the active car).
    pub feedback: bool,
}

/// A damper law as a type, for monomorphised kernels. Implement it in a file of its own
/// under `laws/` and add the type to the registry in `lib.rs`.
pub trait DamperLaw: Copy + Send + Sync + 'static {
    /// Name, description, semi-active or not, study duration.
    const INFO: LawInfo;

    /// Damper force on the wheel (N), see the crate docs.
    ///
    /// The kernel calls it in scaled units — coefficients as `dt c / M_s`, velocities as
    /// `dt v` — so the force must be **homogeneous of degree one in each**:
    /// `force(α c, β v) = α β force(c, v)` for `α, β > 0`. Products of a coefficient and a
    /// velocity, and clamps between such products, are; a deadband, a velocity threshold,
    /// `c v |v|` or a constant offset are not (tested for every registered law).
    fn force(c: &Coefficients, vs: f64, vu: f64) -> f64;

    /// The force when the law reads more than the velocities: the spring's deflection, the
    /// tyre's, the road, and the coefficients' spring and gains. By default,
    /// [`DamperLaw::force`], which ignores them. In the kernel's units the spring and the
    /// position gains are `dt² k / M_s` against the damping's `dt c / M_s` (so that `k d` is
    /// a force like the damper's), the positions unscaled: the force must be homogeneous of
    /// degree one in the damping coefficients (with the spring and every gain) and in the
    /// velocities (with the spring and the position gains), `force_with(α c, β v; α β k,
    /// α β g_x, α g_v) = α β force_with(c, v; k, g)` (tested for every law).
    #[inline(always)]
    fn force_with(c: &Coefficients, s: &Sensed) -> f64 {
        Self::force(c, s.vs, s.vu)
    }

    /// The damping coefficients the law can select: `[c_nom]` for a passive damper, the
    /// floor and ceiling coefficients for a semi-active one (where stability is checked).
    fn extreme_coefficients(c_nom: f64, bounds: Bounds) -> Vec<f64> {
        if Self::INFO.semi_active {
            vec![bounds.floor * c_nom, bounds.ceiling * c_nom]
        } else {
            vec![c_nom]
        }
    }
}

/// Something to do with a law's type, for [`Control::dispatch`]: the one place where a
/// law value becomes its type.
pub trait WithLaw {
    /// What it returns.
    type Output;
    /// Runs with the law `L`.
    fn run<L: DamperLaw>(self) -> Self::Output;
}

impl Control {
    /// The study's three laws, in report order: what a map runs by default.
    pub const STUDY: [Control; 3] = [Control::Passive, Control::Skyhook, Control::Groundhook];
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

registry! {
    Passive => laws::Passive,
    Skyhook => laws::Skyhook,
    Groundhook => laws::Groundhook,
    SkyhookOnOff => laws::SkyhookOnOff,
    GroundhookOnOff => laws::GroundhookOnOff,
    Hybrid => laws::Hybrid,
    Add => laws::Add,
    ClippedLqr => laws::ClippedLqr,
    ActiveLqr => laws::ActiveLqr,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_names_parse_and_dispatch() {
        for law in Control::ALL {
            assert_eq!(law.name().parse::<Control>().unwrap(), law);
            assert!(Control::names().contains(law.name()));
        }
        let c = Coefficients::new(1000.0, Bounds::default());
        assert_eq!(Control::Skyhook.force(&c, 1.0, 0.5), 750.0);
        let e = "sky".parse::<Control>().unwrap_err();
        assert_eq!(e, format!("unknown controller `sky`: expected {}", Control::names()));
        assert!(
            Control::names().starts_with("passive, skyhook") && Control::names().contains(" or ")
        );
        assert_eq!(
            Control::Skyhook.extreme_coefficients(1000.0, Bounds::default()),
            vec![500.0, 1500.0]
        );
        assert_eq!(Control::Passive.extreme_coefficients(1000.0, Bounds::default()), [1000.0]);
        assert!(!Control::Passive.is_semi_active() && Control::Groundhook.is_semi_active());
        assert_eq!(Control::Groundhook.study_duration(), Some(1200.0));
        assert_eq!(Control::Skyhook.study_duration(), None);
    }

    /// Every registered law's force is homogeneous of degree one in the coefficients and
    /// in the velocities, as the kernel's scaled units need: exactly, for power-of-two
    /// scalings (which are exact in floating point).
    #[test]
    fn every_law_is_homogeneous_in_coefficients_and_velocities() {
        let vals = [-2.0, -1.0, -0.3, 0.0, 0.2, 0.9, 1.7];
        for law in Control::ALL {
            for (a, b) in [(0.25, 8.0), (1024.0, 1.0 / 64.0), (2.0f64.powi(-30), 2.0f64.powi(-12))]
            {
                let c = Coefficients::new(1000.0, Bounds::default())
                    .with_spring(2e4)
                    .with_gains([1.5e4, -3e3, 2e3, -700.0, 4e2]);
                let g = c.gains;
                let scaled = Coefficients {
                    nominal: a * c.nominal,
                    low: a * c.low,
                    high: a * c.high,
                    spring: a * b * c.spring,
                    gains: [a * b * g[0], a * b * g[1], a * g[2], a * g[3], a * b * g[4]],
                    ..c
                };
                for &vs in &vals {
                    for &vu in &vals {
                        for (travel, tyre, road) in
                            [(0.01, -0.002, 0.03), (-0.03, 0.004, -0.5), (0.0, 0.0, 0.0)]
                        {
                            let s = Sensed { vs, vu, travel, tyre, road };
                            let want = a * b * law.force_with(&c, &s);
                            let s = Sensed { vs: b * vs, vu: b * vu, ..s };
                            assert_eq!(
                                law.force_with(&scaled, &s),
                                want,
                                "{law} at ({vs}, {vu}, {travel}, {tyre}, {road})"
                            );
                        }
                        let want = a * b * law.force(&c, vs, vu);
                        assert_eq!(
                            law.force(&scaled, b * vs, b * vu),
                            want,
                            "{law} at ({vs}, {vu})"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn bounds_are_checked() {
        assert!(Bounds::new(0.0, 1.0).unwrap_err().to_string().contains("`floor` = 0"));
        assert!(Bounds::new(0.8, 0.5).unwrap_err().to_string().contains("`ceiling` = 0.5"));
        assert_eq!(Bounds::new(0.5, 1.5).unwrap(), Bounds::default());
        assert!(
            Bounds::default().with_alpha(1.5).unwrap_err().to_string().contains("`alpha` = 1.5")
        );
        assert!(Bounds::default().with_alpha(f64::NAN).is_err());
        assert_eq!(Bounds::default().with_alpha(0.25).unwrap().alpha(), 0.25);
    }
}
