//! What the kernel accumulates, declared as data: the squares of linear forms of the step's
//! variables. A new quadratic objective is one more [`QuadraticOutput`] in [`OUTPUTS`]; the
//! kernel evaluates every form with its weights known at compile time (zero weights cost
//! nothing, unit weights no multiply), so the study's two outputs compile to the same
//! instructions as hand-written sums.

use ridemap_model::StateSpace;

/// The step variables, in the kernel's scaled units, at the *start* of a step.
pub const VARIABLES: [&str; 6] = ["x_s", "x_u", "dt·v_s", "dt·v_u", "dt²·F/M_s", "z"];

/// A linear output `y = Σ wᵢ varᵢ` of the kernel's scaled step variables
/// ([`VARIABLES`]: `x_s`, `x_u`, `w_s = dt v_s`, `w_u = dt v_u`, `g = dt² F / M_s = −dt² a_s`
/// with `F` the suspension force on the wheel, and the road sample `z`) whose square the
/// kernel sums over the accumulated steps. A form mixes variables of one power of `dt`
/// only (`order`: 0 for `x_s`, `x_u`, `z`; 1 for `w`; 2 for `g`), so the sum in physical
/// units is the scaled sum over `dt^(2·order)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadraticOutput {
    /// A short name, such as `x_s`.
    pub name: &'static str,
    /// The output's physical unit.
    pub unit: &'static str,
    /// The weights on [`VARIABLES`].
    pub weights: [f64; 6],
    /// The power of `dt` the form carries.
    pub order: i32,
}

/// Body displacement `x_s`, m.
pub const BODY_DISPLACEMENT: QuadraticOutput =
    QuadraticOutput { name: "x_s", unit: "m", weights: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], order: 0 };

/// Body acceleration `a_s = −g / dt²`, m/s².
pub const BODY_ACCELERATION: QuadraticOutput = QuadraticOutput {
    name: "a_s",
    unit: "m/s²",
    weights: [0.0, 0.0, 0.0, 0.0, -1.0, 0.0],
    order: 2,
};

/// Every output the kernel accumulates, in the order of [`crate::LaneBatch::sums`].
pub const OUTPUTS: [QuadraticOutput; 2] = [BODY_DISPLACEMENT, BODY_ACCELERATION];

/// How many outputs the kernel accumulates.
pub const N_OUTPUTS: usize = OUTPUTS.len();

const fn homogeneous(o: &QuadraticOutput) -> bool {
    let order_of = [0, 0, 1, 1, 2, 0];
    let mut i = 0;
    while i < 6 {
        if o.weights[i] != 0.0 && order_of[i] != o.order {
            return false;
        }
        i += 1;
    }
    true
}

const _: () = {
    let mut k = 0;
    while k < N_OUTPUTS {
        assert!(homogeneous(&OUTPUTS[k]), "an output mixes powers of dt");
        k += 1;
    }
};

impl QuadraticOutput {
    /// The index of the output in [`OUTPUTS`], if it is accumulated.
    pub fn index(&self) -> Option<usize> {
        OUTPUTS.iter().position(|o| o == self)
    }

    /// The same output in physical units on the continuous state `[x_s, x_u, v_s, v_u]`
    /// of `ss`: `y = c · x + d z`. The force variable enters through
    /// `g / dt² = −a_s = −c_acc · x`, so its weight `w_g` adds `−w_g c_acc` to `c`.
    pub fn physical(&self, ss: &StateSpace) -> ([f64; 4], f64) {
        let w = self.weights;
        let c = std::array::from_fn(|i| w[i] + -w[4] * ss.c_acc[i]);
        (c, w[5])
    }
}

/// The weights of output `k`, zero beyond the last: a `const fn`, so that the kernel's slots
/// read them as compile-time constants.
pub(crate) const fn weights_of(k: usize) -> [f64; 6] {
    if k < N_OUTPUTS { OUTPUTS[k].weights } else { [0.0; 6] }
}

/// `Σ wᵢ vᵢ`, written out term by term so that with constant weights every branch folds:
/// a zero weight costs nothing, `±1` an add or subtract (or nothing for the first term), any
/// other weight a multiply-add.
#[inline(always)]
pub(crate) fn eval<M: crate::isa::Madd>(w: [f64; 6], v: [f64; 6]) -> f64 {
    #[inline(always)]
    fn term<M: crate::isa::Madd>(c: f64, v: f64, acc: Option<f64>) -> Option<f64> {
        if c == 0.0 {
            return acc;
        }
        Some(match acc {
            None if c == 1.0 => v,
            None if c == -1.0 => -v,
            None => c * v,
            Some(a) if c == 1.0 => a + v,
            Some(a) if c == -1.0 => a - v,
            Some(a) => M::madd(c, v, a),
        })
    }
    let y = term::<M>(w[0], v[0], None);
    let y = term::<M>(w[1], v[1], y);
    let y = term::<M>(w[2], v[2], y);
    let y = term::<M>(w[3], v[3], y);
    let y = term::<M>(w[4], v[4], y);
    let y = term::<M>(w[5], v[5], y);
    y.unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridemap_model::QuarterCar;

    /// The physical rows are the state space's own outputs: `c_disp` and `c_acc`.
    #[test]
    fn physical_rows_are_the_state_space_outputs() {
        let ss = QuarterCar::new(3e3, 700.0).unwrap().state_space();
        assert_eq!(BODY_DISPLACEMENT.physical(&ss), (ss.c_disp, 0.0));
        assert_eq!(BODY_ACCELERATION.physical(&ss), (ss.c_acc, 0.0));
        assert_eq!(BODY_ACCELERATION.index(), Some(1));
    }

    #[test]
    fn forms_evaluate_their_weights() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let travel = QuadraticOutput {
            name: "travel",
            unit: "m",
            weights: [1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
            order: 0,
        };
        assert_eq!(eval::<crate::isa::Separate>(travel.weights, v), -1.0);
        assert_eq!(eval::<crate::isa::Separate>(BODY_ACCELERATION.weights, v), -5.0);
        let scaled =
            QuadraticOutput { weights: [0.0, 0.0, 2.0, 0.5, 0.0, 0.0], order: 1, ..travel };
        assert_eq!(eval::<crate::isa::Separate>(scaled.weights, v), 8.0);
        assert_eq!(weights_of(N_OUTPUTS), [0.0; 6]);
        assert!(homogeneous(&scaled) && !homogeneous(&QuadraticOutput { order: 0, ..scaled }));
    }
}
