//! Linear stability of a scheme: the spectral radius of its step matrix.

use faer::Mat;
use ridemap_control::{Bounds, Control};
use ridemap_model::{ModelError, QuarterCar};
use thiserror::Error;

use crate::Scheme;

/// Why a simulation was refused or failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IntegratorError {
    /// The scheme is unstable at this point and time step.
    #[error(
        "{scheme} is unstable at k_s = {ks} N/m, c_s = {cs} N·s/m (damping coefficient \
         {c} N·s/m) with dt = {dt} s: step-matrix spectral radius {radius:.6}; {}",
        limit_text(*max_dt, *dt)
    )]
    Unstable {
        /// The scheme.
        scheme: Scheme,
        /// Suspension stiffness, N/m.
        ks: f64,
        /// Nominal damping, N·s/m.
        cs: f64,
        /// The coefficient (nominal, floor or ceiling) at which it is unstable.
        c: f64,
        /// The requested time step, s.
        dt: f64,
        /// Spectral radius of the step matrix there.
        radius: f64,
        /// Largest stable time step at that coefficient, s.
        max_dt: f64,
    },
    /// The scheme is unstable on an active law's closed loop at this point and time step.
    #[error(
        "{scheme} is unstable at k_s = {ks} N/m, c_s = {cs} N·s/m with the active feedback's \
         closed loop and dt = {dt} s: step-matrix spectral radius {radius:.6}; {}",
        limit_text(*max_dt, *dt)
    )]
    UnstableFeedback {
        /// The scheme.
        scheme: Scheme,
        /// Suspension stiffness, N/m.
        ks: f64,
        /// Nominal damping, N·s/m.
        cs: f64,
        /// The requested time step, s.
        dt: f64,
        /// Spectral radius of the step matrix there.
        radius: f64,
        /// Largest stable time step, s.
        max_dt: f64,
    },
    /// The state became non-finite during a run.
    #[error("the simulation blew up (non-finite state) at k_s = {ks} N/m, c_s = {cs} N·s/m")]
    BlowUp {
        /// Suspension stiffness, N/m.
        ks: f64,
        /// Nominal damping, N·s/m.
        cs: f64,
    },
    /// The model rejected a parameter or failed.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// What to say of the largest stable step.
fn limit_text(max_dt: f64, dt: f64) -> String {
    if max_dt.is_nan() || max_dt <= 0.0 {
        "no time step is stable there (a mode without damping, or too slow to resolve)".into()
    } else if max_dt > dt {
        // Not monotone in dt: the step matrix's spectral radius is 1 to within rounding.
        format!(
            "it is marginal (spectral radius 1 to within rounding: a mode too slow or too \
             lightly damped to simulate; steps up to {max_dt:.4e} s only look stable)"
        )
    } else {
        format!("the largest stable dt there is {max_dt:.4e} s")
    }
}

/// Spectral radius of the passive step matrix Φ(dt).
pub fn spectral_radius(car: &QuarterCar, scheme: Scheme, dt: f64) -> Result<f64, ModelError> {
    radius_of(&car.state_space().a, scheme, dt)
}

/// Spectral radius of the scheme's step matrix for `x' = A x`.
fn radius_of(a: &Mat<f64>, scheme: Scheme, dt: f64) -> Result<f64, ModelError> {
    let phi = scheme.step_matrix_of(a, dt);
    let ev = phi.eigenvalues().map_err(|_| ModelError::Eigen)?;
    Ok(ev.iter().map(|l| l.norm()).fold(0.0, f64::max))
}

/// The largest `dt` with spectral radius < 1, found by a scan down from 1 s and bisection
/// to 1e-6 relative.
pub fn max_stable_dt(car: &QuarterCar, scheme: Scheme) -> Result<f64, ModelError> {
    max_stable_dt_of(&car.state_space().a, scheme)
}

/// [`max_stable_dt`] for `x' = A x`.
fn max_stable_dt_of(a: &Mat<f64>, scheme: Scheme) -> Result<f64, ModelError> {
    let stable = |dt: f64| radius_of(a, scheme, dt).map(|r| r < 1.0);
    let mut hi = 1.0;
    while stable(hi)? {
        hi *= 2.0;
        if hi > 1e6 {
            return Ok(f64::INFINITY);
        }
    }
    let mut lo = hi;
    while !stable(lo)? {
        lo /= 2.0;
        if lo < 1e-12 {
            return Ok(0.0);
        }
    }
    hi = 2.0 * lo;
    while hi - lo > 1e-6 * lo {
        let mid = 0.5 * (lo + hi);
        if stable(mid)? { lo = mid } else { hi = mid }
    }
    Ok(lo)
}

/// Checks that `scheme` at `dt` is stable for every damping coefficient `control` can
/// select at this point (the nominal one, or the floor and ceiling).
///
/// # Errors
/// [`IntegratorError::Unstable`] naming k_s, c_s, dt and the largest stable dt.
pub fn check(
    car: &QuarterCar,
    control: Control,
    bounds: Bounds,
    scheme: Scheme,
    dt: f64,
) -> Result<(), IntegratorError> {
    for c in control.extreme_coefficients(car.cs(), bounds) {
        let at = car.with_cs(c)?;
        let radius = spectral_radius(&at, scheme, dt)?;
        if radius.is_nan() || radius >= 1.0 {
            return Err(IntegratorError::Unstable {
                scheme,
                ks: car.ks(),
                cs: car.cs(),
                c,
                dt,
                radius,
                max_dt: max_stable_dt(&at, scheme)?,
            });
        }
    }
    Ok(())
}

/// Checks that `scheme` at `dt` is stable on an active law's closed loop `x' = A x` (the
/// car's four states, the road an input) at the point `(k_s, c_s)`.
///
/// # Errors
/// [`IntegratorError::UnstableFeedback`] naming k_s, c_s, dt and the largest stable dt.
pub fn check_closed_loop(
    a: &Mat<f64>,
    (ks, cs): (f64, f64),
    scheme: Scheme,
    dt: f64,
) -> Result<(), IntegratorError> {
    let radius = radius_of(a, scheme, dt)?;
    if radius.is_nan() || radius >= 1.0 {
        return Err(IntegratorError::UnstableFeedback {
            scheme,
            ks,
            cs,
            dt,
            radius,
            max_dt: max_stable_dt_of(a, scheme)?,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lightly damped wheel mode makes forward Euler unstable at large dt: for an
    /// eigenvalue λ, |1 + dt λ| < 1 ⇔ dt < −2 Re λ / |λ|², checked against the bisection.
    #[test]
    fn euler_limit_matches_eigenvalue_formula() {
        let car = QuarterCar::new(1e4, 100.0).unwrap();
        let ev = car.state_space().a.eigenvalues().unwrap();
        let want = ev.iter().map(|l| -2.0 * l.re / l.norm_sqr()).fold(f64::INFINITY, f64::min);
        let got = max_stable_dt(&car, Scheme::Euler).unwrap();
        assert!((got / want - 1.0).abs() < 1e-5, "{got} vs {want}");
        // RK4's region reaches further along the imaginary axis (2√2 vs 0).
        assert!(max_stable_dt(&car, Scheme::Rk4).unwrap() > 5.0 * got);
    }

    #[test]
    fn unstable_point_is_refused_with_the_limit() {
        let car = QuarterCar::new(1e4, 100.0).unwrap();
        let max = max_stable_dt(&car.with_cs(50.0).unwrap(), Scheme::Euler).unwrap();
        let err =
            check(&car, Control::Skyhook, Bounds::default(), Scheme::Euler, 1.5 * max).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("k_s = 10000") && msg.contains("c_s = 100 "), "{msg}");
        assert!(matches!(err, IntegratorError::Unstable { c, .. } if c == 50.0), "{msg}");
        assert!(check(&car, Control::Passive, Bounds::default(), Scheme::Euler, 0.5 * max).is_ok());
    }

    /// The study's dt = 1e-4 is stable for Euler over the whole default grid and bounds.
    #[test]
    fn study_grid_is_euler_stable_at_1e_4() {
        for ks in [1e2, 1e3, 1e4, 1e5] {
            for cs in [1e2, 1e3, 1e4, 1e5] {
                let car = QuarterCar::new(ks, cs).unwrap();
                for law in Control::ALL {
                    check(&car, law, Bounds::default(), Scheme::Euler, 1e-4).unwrap();
                }
            }
        }
    }
}
