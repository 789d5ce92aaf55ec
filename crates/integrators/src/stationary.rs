//! Exact answers of a *discretised* passive car: its long-run mean squares under the held
//! white road (the discrete Lyapunov equation `P = Φ P Φᵀ + σ² Γ Γᵀ`), the mean state
//! covariance over an estimator's window from rest for any white-driven linear recursion
//! (a road model's shaping filter composed with the scheme is one), and its frequency
//! response. Compared with the continuous values of `ridemap-model` this is the
//! integrator's bias, predicted exactly.

use std::f64::consts::PI;

use faer::Mat;
use ridemap_model::{Complex64, ModelError, QuarterCar, linalg};

use crate::Scheme;

/// Long-run `E[x_s²] / S` and `E[a_s²] / S` of `scheme` at `dt`, with `S = σ² dt / π` the
/// road's one-sided PSD: the same normalisation as `rms_h1` and `ms_acc`.
pub fn mean_squares(car: &QuarterCar, scheme: Scheme, dt: f64) -> Result<(f64, f64), ModelError> {
    let (phi, gamma) = scheme.step_matrices(car, dt);
    let q = Mat::from_fn(4, 4, |i, j| gamma[i] * gamma[j]);
    let p = linalg::discrete(&phi, &q)?;
    let ss = car.state_space();
    let norm = PI / dt;
    Ok((
        norm * linalg::quadratic_form(&ss.c_disp, &p),
        norm * linalg::quadratic_form(&ss.c_acc, &p),
    ))
}

/// The mean over a window of the state covariance of `x_{n+1} = Φ x_n + w_n`,
/// `Cov(w_n) = Q`, started from rest: `(1/N) Σ_{n=N₀}^{N₀+N−1} P_n` with `N₀ = burn_steps`
/// and `N = steps`. The start-up transient is included: with `P_n = P_∞ − Φⁿ P_∞ Φⁿᵀ`, the
/// sum of the transient terms is `X − Φᴺ X Φᴺᵀ` where `X = Φ X Φᵀ + Φ^{N₀} P_∞ Φ^{N₀ᵀ}`. The
/// exact expectation of a time-domain mean square `(1/N) Σ (c x_n)²` is `c M cᵀ`.
///
/// # Errors
/// When a Stein equation cannot be solved (an unstable `Φ`), or for an empty window.
pub fn window_mean_covariance(
    phi: &Mat<f64>,
    q: &Mat<f64>,
    burn_steps: u64,
    steps: u64,
) -> Result<Mat<f64>, ModelError> {
    if steps == 0 {
        return Err(ModelError::InvalidParameter { field: "steps", value: 0.0, unit: "steps" });
    }
    let p_inf = linalg::discrete(phi, q)?;
    let phi_n0 = power(phi, burn_steps);
    let y = &phi_n0 * &p_inf * phi_n0.transpose();
    let x = linalg::discrete(phi, &y)?;
    let phi_n = power(phi, steps);
    let transient = &x - &phi_n * &x * phi_n.transpose();
    Ok(&p_inf - transient * (1.0 / steps as f64))
}

/// Frequency response of the discretised passive scheme from the held road to the state,
/// `C (e^{jw dt} I − Φ)⁻¹ Γ · e^{jw dt/2}`: the `e^{jw dt/2}` puts the held sample at the
/// middle of its step, as a spectral estimate that aligns records in continuous time
/// sees it. Returns the responses of `[x_s, x_u, v_s, v_u]` at `w` (rad/s). Compared with
/// the model's `H1`, `H2` this is the integrator's bias on the transfer functions.
pub fn frequency_response(car: &QuarterCar, scheme: Scheme, dt: f64, w: f64) -> [Complex64; 4] {
    SchemeResponse::new(car, scheme, dt).at(w)
}

/// [`frequency_response`] with the step matrices built once, for evaluating many
/// frequencies.
#[derive(Debug, Clone)]
pub struct SchemeResponse {
    phi: Mat<f64>,
    gamma: [f64; 4],
    dt: f64,
}

impl SchemeResponse {
    /// The response of `scheme` at `dt` for `car`.
    pub fn new(car: &QuarterCar, scheme: Scheme, dt: f64) -> Self {
        let (phi, gamma) = scheme.step_matrices(car, dt);
        Self { phi, gamma, dt }
    }

    /// The responses of `[x_s, x_u, v_s, v_u]` at `w` (rad/s).
    pub fn at(&self, w: f64) -> [Complex64; 4] {
        use faer::linalg::solvers::Solve;
        let zeta = Complex64::from_polar(1.0, w * self.dt);
        let m = Mat::<Complex64>::from_fn(4, 4, |i, j| {
            let d = if i == j { zeta } else { Complex64::new(0.0, 0.0) };
            d - self.phi[(i, j)]
        });
        let g = Mat::<Complex64>::from_fn(4, 1, |i, _| self.gamma[i].into());
        let x = m.partial_piv_lu().solve(&g);
        let half = Complex64::from_polar(1.0, 0.5 * w * self.dt);
        std::array::from_fn(|i| x[(i, 0)] * half)
    }
}

/// `∫₀^{w_max} |H1|² dw` of `scheme` at `dt` (rad/s, per unit one-sided PSD): its
/// stationary mean square less the tail above `w_max` up to the held road's band edge
/// `π/dt`. The tail is smooth there (no resonance above 20 Hz for a car), so Simpson's
/// rule in ln w with 512 intervals integrates it to far below the simulation's noise.
///
/// # Errors
/// When the scheme's Lyapunov equation cannot be solved.
pub fn band_mean_square(
    car: &QuarterCar,
    scheme: Scheme,
    dt: f64,
    w_max: f64,
) -> Result<f64, ModelError> {
    let (total, _) = mean_squares(car, scheme, dt)?;
    let top = PI / dt;
    if w_max >= top {
        return Ok(total);
    }
    let r = SchemeResponse::new(car, scheme, dt);
    let (a, b) = (w_max.ln(), top.ln());
    let n = 512;
    let h = (b - a) / n as f64;
    let f = |u: f64| {
        let w = u.exp();
        r.at(w)[0].norm_sqr() * w
    };
    let inner: f64 = (1..n).map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
    Ok(total - (f(a) + f(b) + inner) * h / 3.0)
}

/// `Φⁿ` by repeated squaring.
fn power(phi: &Mat<f64>, mut n: u64) -> Mat<f64> {
    let mut result = Mat::<f64>::identity(phi.nrows(), phi.ncols());
    let mut base = phi.clone();
    while n > 0 {
        if n & 1 == 1 {
            result = &result * &base;
        }
        base = &base * &base;
        n >>= 1;
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct recursion `P_{n+1} = Φ P_n Φᵀ + Q` from rest, averaged over the window,
    /// equals the closed form.
    #[test]
    fn window_mean_matches_direct_recursion() {
        let car = QuarterCar::new(1e5, 100.0).unwrap();
        let (dt, n0, n) = (1e-3, 300u64, 2000u64);
        let (phi, gamma) = Scheme::Rk4.step_matrices(&car, dt);
        let q = Mat::from_fn(4, 4, |i, j| gamma[i] * gamma[j]);
        let mut p = Mat::<f64>::zeros(4, 4);
        let mut sum = Mat::<f64>::zeros(4, 4);
        for k in 0..n0 + n {
            if k >= n0 {
                sum += &p;
            }
            p = &phi * &p * phi.transpose() + &q;
        }
        let ss = car.state_space();
        let want = linalg::quadratic_form(&ss.c_disp, &sum) / n as f64;
        let m = window_mean_covariance(&phi, &q, n0, n).unwrap();
        let got = linalg::quadratic_form(&ss.c_disp, &m);
        assert!((got / want - 1.0).abs() < 1e-9, "{got} vs {want}");
        // The transient matters here: the stationary value is clearly different.
        let (stat, _) = mean_squares(&car, Scheme::Rk4, dt).unwrap();
        assert!((stat / (PI / dt * want) - 1.0).abs() > 1e-2);
    }

    /// The band integral agrees with Simpson's rule applied directly to the scheme's
    /// |H1|² over [0, w_max] (an independent quadrature of the same response), and with
    /// the whole band equals the Lyapunov mean square.
    #[test]
    fn band_mean_square_equals_direct_quadrature() {
        for (ks, cs) in [(1e3, 1e3), (2e4, 1500.0), (1e5, 1e2)] {
            let car = QuarterCar::new(ks, cs).unwrap();
            let dt = 1e-4;
            let w_max = 2.0 * PI * 20.0;
            let band = band_mean_square(&car, Scheme::Euler, dt, w_max).unwrap();
            let r = SchemeResponse::new(&car, Scheme::Euler, dt);
            let n = 200_000;
            let h = w_max / n as f64;
            let f = |w: f64| r.at(w)[0].norm_sqr();
            let inner: f64 =
                (1..n).map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
            let direct = (f(0.0) + f(w_max) + inner) * h / 3.0;
            assert!((band / direct - 1.0).abs() < 1e-7, "({ks}, {cs}): {band} vs {direct}");
            let total = mean_squares(&car, Scheme::Euler, dt).unwrap().0;
            assert_eq!(band_mean_square(&car, Scheme::Euler, dt, PI / dt).unwrap(), total);
        }
    }

    /// The scheme's response tends to the closed-form H1, H2 as dt → 0.
    #[test]
    fn frequency_response_converges_to_the_closed_form() {
        let car = QuarterCar::new(1e4, 500.0).unwrap();
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let err = |dt: f64| {
                [2.0, 20.0, 70.0]
                    .iter()
                    .map(|&w| {
                        let r = frequency_response(&car, scheme, dt, w);
                        (r[0] - car.h1(w)).norm() / car.h1(w).norm()
                            + (r[1] - car.h2(w)).norm() / car.h2(w).norm()
                    })
                    .fold(0.0, f64::max)
            };
            let (e1, e2) = (err(1e-3), err(5e-4));
            // The held road itself differs from a continuous input by sinc(w dt / 2) =
            // 1 − (w dt)²/24 + …, so no scheme agrees better than second order.
            let want = scheme.order().min(2) as f64;
            assert!((e1 / e2).log2() > want - 0.2, "{scheme}: {e1:e} {e2:e}");
        }
    }

    /// As dt → 0 both schemes' stationary mean squares converge to the continuous exact
    /// values; RK4 is much closer at the same dt.
    #[test]
    fn converges_to_the_continuous_solution() {
        let car = QuarterCar::new(1e4, 1e3).unwrap();
        let (d, a) = car.mean_squares().unwrap();
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            let e = |dt| {
                let (dd, aa) = mean_squares(&car, scheme, dt).unwrap();
                ((dd / d - 1.0).abs(), (aa / a - 1.0).abs())
            };
            let (e1, e2) = (e(1e-4), e(1e-5));
            assert!(e2.0 < e1.0 && e2.1 < e1.1, "{scheme}: {e1:?} {e2:?}");
            assert!(e2.0 < 1e-3 && e2.1 < 1e-2, "{scheme}: {e2:?}");
        }
    }
}
