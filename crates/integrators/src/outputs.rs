//! What the kernel accumulates, declared as data: the squares of linear forms of the step's
//! variables. A new quadratic objective is one more [`QuadraticOutput`] in [`OUTPUTS`] (and
//! in the [`OutputSet`]s that accumulate it); the kernel evaluates every form of its set
//! with its weights known at compile time (zero weights cost nothing, unit weights no
//! multiply), so the study's two outputs compile to the same instructions as hand-written
//! sums, and the forms a set leaves out cost nothing.

use ridemap_model::StateSpace;

/// The step variables, in the kernel's scaled units, at the *start* of a step.
pub const VARIABLES: [&str; 6] = ["x_s", "x_u", "dt·v_s", "dt·v_u", "dt²·F/M_s", "z"];

/// A linear output `y = Σ wᵢ varᵢ` of the kernel's scaled step variables
/// ([`VARIABLES`]: `x_s`, `x_u`, `w_s = dt v_s`, `w_u = dt v_u`, `g = dt² F / M_s = −dt² a_s`
/// with `F` the suspension force on the wheel, and the road sample `z`) whose square the
/// kernel sums over the accumulated steps. A form mixes variables of one power of `dt`
/// only (its order: 0 for `x_s`, `x_u`, `z`; 1 for `w`; 2 for `g`), so the sum in physical
/// units is the scaled sum over `dt^(2·order)`. Built by [`QuadraticOutput::new`], which
/// refuses a mixed form at compile time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadraticOutput {
    name: &'static str,
    weights: [f64; 6],
    order: i32,
}

/// Body displacement `x_s`, m.
pub const BODY_DISPLACEMENT: QuadraticOutput =
    QuadraticOutput::new("x_s", [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);

/// Body acceleration `a_s = −g / dt²`, m/s².
pub const BODY_ACCELERATION: QuadraticOutput =
    QuadraticOutput::new("a_s", [0.0, 0.0, 0.0, 0.0, -1.0, 0.0]);

/// Suspension travel `x_s − x_u`, m.
pub const TRAVEL: QuadraticOutput =
    QuadraticOutput::new("x_s - x_u", [1.0, -1.0, 0.0, 0.0, 0.0, 0.0]);

/// Tyre deflection `x_u − z`, m (the dynamic tyre force is `k_t` times it).
pub const TYRE_DEFLECTION: QuadraticOutput =
    QuadraticOutput::new("x_u - z", [0.0, 1.0, 0.0, 0.0, 0.0, -1.0]);

/// Every output the kernel can accumulate, in the order of [`crate::LaneBatch::sums`].
pub const OUTPUTS: [QuadraticOutput; 4] =
    [BODY_DISPLACEMENT, BODY_ACCELERATION, TRAVEL, TYRE_DEFLECTION];

/// How many outputs the kernel can accumulate.
pub const N_OUTPUTS: usize = OUTPUTS.len();

/// Which of the [`OUTPUTS`] a batch accumulates: each set is its own compiled kernel, so a
/// set pays only for its own forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutputSet {
    /// The study's: `x_s` and `a_s` (white displacement road).
    #[default]
    Study,
    /// The physical ride study's: `a_s`, travel and tyre deflection (every output that is
    /// stationary on a velocity-white road, where `x_s` itself wanders).
    Physical,
}

impl OutputSet {
    /// The bit mask of the outputs accumulated (bit `k` for `OUTPUTS[k]`).
    pub const fn mask(self) -> u8 {
        match self {
            OutputSet::Study => 0b0011,
            OutputSet::Physical => 0b1110,
        }
    }

    /// Whether the set accumulates `OUTPUTS[k]`.
    pub const fn has(self, k: usize) -> bool {
        self.mask() & (1 << k) != 0
    }

    /// Whether the set accumulates `out`.
    pub fn contains(self, out: &QuadraticOutput) -> bool {
        out.index().is_some_and(|k| self.has(k))
    }
}

impl QuadraticOutput {
    /// The form `Σ wᵢ varᵢ` called `name`, its order derived from the weights.
    ///
    /// # Panics
    /// When the weights mix powers of `dt` (a compile-time error in a `const`).
    pub const fn new(name: &'static str, weights: [f64; 6]) -> Self {
        let order_of = [0, 0, 1, 1, 2, 0];
        let mut order = -1;
        let mut i = 0;
        while i < 6 {
            if weights[i] != 0.0 {
                assert!(order < 0 || order == order_of[i], "an output mixes powers of dt");
                order = order_of[i];
            }
            i += 1;
        }
        Self { name, weights, order: if order < 0 { 0 } else { order } }
    }

    /// A short name, such as `x_s`.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The weights on [`VARIABLES`].
    pub fn weights(&self) -> [f64; 6] {
        self.weights
    }

    /// The power of `dt` the form carries.
    pub fn order(&self) -> i32 {
        self.order
    }

    /// The index of the output in [`OUTPUTS`], if it is accumulated.
    pub fn index(&self) -> Option<usize> {
        OUTPUTS.iter().position(|o| o == self)
    }

    /// The same output in physical units on the state `[x_s, x_u, v_s, v_u]` of the
    /// **passive** car `ss` describes: `y = c · x + d z`, with the weights on `w` as the
    /// velocity weights and the force variable entering through `g / dt² = −a_s =
    /// −c_acc · x` (its weight `w_g` adds `−w_g c_acc` to `c`). The same row serves the
    /// discretised scheme's state, whose `g` is the force at the start of the step.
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
/// a zero weight costs nothing, `±1` an add or subtract (a first term of `+1` nothing, of
/// `−1` a negation, which the square that follows absorbs), any other weight a multiply or
/// multiply-add.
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
        // Travel and tyre deflection are differences of the state and the road.
        assert_eq!(TRAVEL.physical(&ss), ([1.0, -1.0, 0.0, 0.0], 0.0));
        assert_eq!(TYRE_DEFLECTION.physical(&ss), ([0.0, 1.0, 0.0, 0.0], -1.0));
        assert!(OutputSet::Study.contains(&BODY_DISPLACEMENT));
        assert!(!OutputSet::Study.contains(&TRAVEL));
        assert!(OutputSet::Physical.contains(&TYRE_DEFLECTION));
        assert!(!OutputSet::Physical.contains(&BODY_DISPLACEMENT));
    }

    #[test]
    fn forms_evaluate_their_weights() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let travel = TRAVEL;
        assert_eq!(eval::<crate::isa::Separate>(travel.weights, v), -1.0);
        assert_eq!(eval::<crate::isa::Separate>(BODY_ACCELERATION.weights, v), -5.0);
        let scaled = QuadraticOutput::new("dv", [0.0, 0.0, 2.0, 0.5, 0.0, 0.0]);
        assert_eq!(eval::<crate::isa::Separate>(scaled.weights, v), 8.0);
        assert_eq!(weights_of(N_OUTPUTS), [0.0; 6]);
        assert_eq!((travel.order(), scaled.order(), BODY_ACCELERATION.order()), (0, 1, 2));
    }
}
