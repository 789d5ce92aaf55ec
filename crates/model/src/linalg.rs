//! Small dense linear algebra the model needs: Lyapunov equations, solved directly
//! (Kronecker form + LU with partial pivoting, refined), and the matrix exponential.
//!
//! The systems here are 4×4, so the 16×16 Kronecker system is the simplest exact
//! method; it has no truncation, only round-off.

use faer::Mat;
use faer::linalg::solvers::Solve;

use crate::ModelError;

/// Solves the continuous Lyapunov equation `A P + P Aᵀ + Q = 0` for `P`.
///
/// For a stable `A` and `dx = A x dt + B dW` with unit-intensity white noise `W`,
/// `P` with `Q = B Bᵀ` is the stationary state covariance, and for an output `y = C x`
/// `∫₀^∞ |H(w)|² dw = π · C P Cᵀ` (rad/s).
///
/// # Errors
/// [`ModelError::SingularLyapunov`] if `A` has eigenvalues `λᵢ + λⱼ = 0`.
pub fn continuous(a: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>, ModelError> {
    let k = kronecker_sum(a);
    solve_vec(&k, q, -1.0)
}

/// Solves the discrete Lyapunov (Stein) equation `P = Φ P Φᵀ + Q` for `P`.
///
/// For `x_{n+1} = Φ x_n + Γ w_n` with independent unit-variance `w_n`, `P` with
/// `Q = Γ Γᵀ` is the stationary covariance of `x_n`.
///
/// # Errors
/// [`ModelError::SingularLyapunov`] if `Φ` has eigenvalues with `λᵢ λⱼ = 1`.
pub fn discrete(phi: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>, ModelError> {
    let n = phi.nrows();
    // vec(P - Φ P Φᵀ) = (I - Φ ⊗ Φ) vec(P).
    let k = Mat::<f64>::from_fn(n * n, n * n, |r, c| {
        let (i, j) = (r % n, r / n);
        let (k, l) = (c % n, c / n);
        let id = if r == c { 1.0 } else { 0.0 };
        id - phi[(j, l)] * phi[(i, k)]
    });
    solve_vec(&k, q, 1.0)
}

fn solve_vec(k: &Mat<f64>, q: &Mat<f64>, sign: f64) -> Result<Mat<f64>, ModelError> {
    let n = q.nrows();
    let rhs = Mat::<f64>::from_fn(n * n, 1, |r, _| sign * q[(r % n, r / n)]);
    let lu = k.partial_piv_lu();
    let mut sol = lu.solve(&rhs);
    // The 16×16 system is ill-conditioned when the poles spread over decades (the soft,
    // heavily damped corner has poles from 1e-3 to 4e3 1/s): iterative refinement
    // recovers the digits that one LU solve loses.
    for _ in 0..3 {
        let residual = &rhs - k * &sol;
        sol += lu.solve(&residual);
    }
    let p = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (sol[(i + j * n, 0)] + sol[(j + i * n, 0)]));
    if (0..n).all(|j| (0..n).all(|i| p[(i, j)].is_finite())) {
        Ok(p)
    } else {
        Err(ModelError::SingularLyapunov)
    }
}

/// The largest estimated relative error an exact value may carry: 1e-4, four correct
/// digits at the least (the bound is a worst case; the errors seen are far smaller).
pub const ACCURACY: f64 = 1e-4;

/// A Lyapunov solution with what it takes to bound the error of a quadratic form of it.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The solution.
    pub p: Mat<f64>,
    /// The 2-norm condition number of the Kronecker system that was solved (the original
    /// one, or its balanced form).
    pub kappa: f64,
}

impl Solution {
    /// An upper estimate of the relative error of `c P cᵀ`: `κ ε Σ|cᵢ Pᵢⱼ cⱼ| / |c P cᵀ|`
    /// (the condition number bounds the solution's normwise error, the sum of absolute terms
    /// what cancellation makes of it in the form; the sum is the same in balanced
    /// coordinates); infinite for a form that is not positive.
    pub fn error_bound(&self, c: &[f64]) -> f64 {
        let n = c.len();
        let (mut abs, mut value) = (0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                let t = c[i] * self.p[(i, j)] * c[j];
                abs += t.abs();
                value += t;
            }
        }
        if abs == 0.0 {
            return 0.0;
        }
        if value.is_nan() || value <= 0.0 || value.is_infinite() {
            return f64::INFINITY;
        }
        self.kappa * f64::EPSILON * abs / value
    }
}

/// `A P + P Aᵀ + Q = 0` as [`continuous`], with the system's condition number, and — where
/// the largest [`Solution::error_bound`] of the forms `outputs` exceeds [`ACCURACY`] — the
/// system balanced by a diagonal scaling of powers of two (exact), whichever bound is
/// smaller. A well-conditioned system is solved exactly as [`continuous`] solves it.
///
/// # Errors
/// As [`continuous`].
pub fn continuous_guarded(
    a: &Mat<f64>,
    q: &Mat<f64>,
    outputs: &[&[f64]],
) -> Result<Solution, ModelError> {
    let n = a.nrows();
    let worst = |s: &Solution| outputs.iter().map(|c| s.error_bound(c)).fold(0.0, f64::max);
    // First with a cheap upper bound of the condition number: where the bound already
    // meets the accuracy, so does the condition number itself — the decision the singular
    // values would give, without them (they cost ten times the solve on a physical road's
    // larger systems).
    let bounded = Solution { p: continuous(a, q)?, kappa: kronecker_condition_bound(a) };
    if worst(&bounded) <= ACCURACY {
        return Ok(bounded);
    }
    let plain = Solution { p: bounded.p, kappa: kronecker_condition(a) };
    if worst(&plain) <= ACCURACY {
        return Ok(plain);
    }
    let d = balancing(a);
    let ab = Mat::from_fn(n, n, |i, j| a[(i, j)] * d[j] / d[i]);
    let qb = Mat::from_fn(n, n, |i, j| q[(i, j)] / (d[i] * d[j]));
    let Ok(pb) = continuous(&ab, &qb) else { return Ok(plain) };
    let balanced = Solution {
        p: Mat::from_fn(n, n, |i, j| pb[(i, j)] * d[i] * d[j]),
        kappa: kronecker_condition(&ab),
    };
    Ok(if worst(&balanced) < worst(&plain) { balanced } else { plain })
}

/// `I ⊗ A + A ⊗ I`: `vec(A P + P Aᵀ) = (I ⊗ A + A ⊗ I) vec(P)`, column-major `vec`.
fn kronecker_sum(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    Mat::<f64>::from_fn(n * n, n * n, |r, c| {
        let (i, j) = (r % n, r / n);
        let (k, l) = (c % n, c / n);
        let mut v = 0.0;
        if j == l {
            v += a[(i, k)];
        }
        if i == k {
            v += a[(j, l)];
        }
        v
    })
}

/// An upper bound of the 2-norm condition number of `K = I ⊗ A + A ⊗ I`: `‖K‖_F ‖K⁻¹‖_F`
/// (a Frobenius norm bounds the 2-norm), from one LU, at most `n²` times the condition
/// number; infinite where `K` is singular.
fn kronecker_condition_bound(a: &Mat<f64>) -> f64 {
    let k = kronecker_sum(a);
    let n = k.nrows();
    let inverse = k.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    let bound = k.norm_l2() * inverse.norm_l2();
    if bound.is_finite() { bound } else { f64::INFINITY }
}

/// The 2-norm condition number of `I ⊗ A + A ⊗ I`, from its singular values.
fn kronecker_condition(a: &Mat<f64>) -> f64 {
    let k = kronecker_sum(a);
    match k.singular_values() {
        Ok(s) if !s.is_empty() && s[s.len() - 1] > 0.0 => s[0] / s[s.len() - 1],
        _ => f64::INFINITY,
    }
}

/// Diagonal scaling `d` (powers of two) balancing `A`: `D⁻¹ A D` with rows and columns of
/// comparable norms (Parlett and Reinsch's iteration, as LAPACK's `gebal` without
/// permutations).
fn balancing(a: &Mat<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0; n];
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&j| j != i).map(|j| b[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| b[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let (mut cc, mut rr, mut f) = (c, r, 1.0);
            while cc < rr / 2.0 {
                (cc, rr, f) = (cc * 2.0, rr / 2.0, f * 2.0);
            }
            while cc >= rr * 2.0 {
                (cc, rr, f) = (cc / 2.0, rr * 2.0, f / 2.0);
            }
            if cc + rr < 0.95 * (c + r) {
                done = false;
                d[i] *= f;
                for j in 0..n {
                    b[(i, j)] /= f;
                    b[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    d
}

/// `c M cᵀ` for a row vector `c` given as a slice.
pub fn quadratic_form(c: &[f64], m: &Mat<f64>) -> f64 {
    let n = c.len();
    let mut s = 0.0;
    for i in 0..n {
        for j in 0..n {
            s += c[i] * m[(i, j)] * c[j];
        }
    }
    s
}

/// `e^{A t}` by scaling and squaring of a degree-18 Taylor series on `A t / 2^s` with
/// `‖A t / 2^s‖₁ ≤ 1/2`: accurate to round-off for the small, stable systems here.
pub fn expm(a: &Mat<f64>, t: f64) -> Mat<f64> {
    let n = a.nrows();
    let norm =
        (0..n).map(|i| (0..n).map(|j| (a[(i, j)] * t).abs()).sum::<f64>()).fold(0.0, f64::max);
    let squarings = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
    let x = Mat::from_fn(n, n, |i, j| a[(i, j)] * t / 2f64.powi(squarings));
    let mut sum = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..=18 {
        term = &term * &x * (1.0 / k as f64);
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cheap bound of the condition number lies between the singular values' condition
    /// number and `n²` times it (the norms' equivalence), on matrices from well to badly
    /// conditioned (poles spread over up to eight decades); for the scalar `a`, `K = 2a`
    /// and both are 1.
    #[test]
    fn the_condition_bound_bounds_the_condition_number() {
        let one = Mat::from_fn(1, 1, |_, _| -3.0);
        assert_eq!((kronecker_condition(&one), kronecker_condition_bound(&one)), (1.0, 1.0));
        for (n, spread) in [(2, 1e1_f64), (4, 1e3), (6, 1e6), (8, 1e8)] {
            // Lower triangular, poles −spread^(i/(n−1)), couplings of mixed signs.
            let a = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
                std::cmp::Ordering::Equal => -spread.powf(i as f64 / (n - 1) as f64),
                std::cmp::Ordering::Greater => 0.3 * (((i * 7 + j * 3) % 5) as f64 - 2.0),
                std::cmp::Ordering::Less => 0.0,
            });
            let (kappa, bound) = (kronecker_condition(&a), kronecker_condition_bound(&a));
            let dim = (n * n) as f64;
            assert!(
                bound >= kappa * (1.0 - 1e-12) && bound <= dim * kappa * (1.0 + 1e-12),
                "n = {n}: κ = {kappa:e}, bound {bound:e}"
            );
        }
    }

    /// Scalar case: `2 a p + q = 0` ⇒ `p = -q / (2a)`; discrete `p = q / (1 - φ²)`.
    #[test]
    fn scalar_cases_by_hand() {
        let a = Mat::from_fn(1, 1, |_, _| -3.0);
        let q = Mat::from_fn(1, 1, |_, _| 2.0);
        assert!((continuous(&a, &q).unwrap()[(0, 0)] - 1.0 / 3.0).abs() < 1e-15);
        let phi = Mat::from_fn(1, 1, |_, _| 0.5);
        assert!((discrete(&phi, &q).unwrap()[(0, 0)] - 2.0 / 0.75).abs() < 1e-14);
    }

    /// Damped oscillator x'' + 2ζω x' + ω² x = w: var(x) = 1 / (4 ζ ω³).
    #[test]
    fn oscillator_variance_matches_closed_form() {
        let (zeta, w) = (0.2, 3.0);
        let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => 1.0,
            (1, 0) => -w * w,
            (1, 1) => -2.0 * zeta * w,
            _ => 0.0,
        });
        let q = Mat::from_fn(2, 2, |i, j| if i == 1 && j == 1 { 1.0 } else { 0.0 });
        let p = continuous(&a, &q).unwrap();
        let want = 1.0 / (4.0 * zeta * w.powi(3));
        assert!((p[(0, 0)] - want).abs() < 1e-14 * want.max(1.0));
        assert!(p[(0, 1)].abs() < 1e-14);
    }

    /// Damped oscillator from x = 1, v = 0: x(t) = e^{-ζωt}(cos ω_d t + ζω/ω_d sin ω_d t).
    #[test]
    fn expm_matches_damped_oscillator() {
        let (zeta, w): (f64, f64) = (0.1, 20.0);
        let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => 1.0,
            (1, 0) => -w * w,
            (1, 1) => -2.0 * zeta * w,
            _ => 0.0,
        });
        let wd = w * (1.0 - zeta * zeta).sqrt();
        for t in [0.01, 0.3, 2.0] {
            let e = expm(&a, t);
            let want = (-zeta * w * t).exp() * ((wd * t).cos() + zeta * w / wd * (wd * t).sin());
            assert!((e[(0, 0)] - want).abs() < 1e-12, "t={t}: {} vs {want}", e[(0, 0)]);
        }
    }
}
