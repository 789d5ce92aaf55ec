//! Classical RK4 in the kernel's scaled units, the road held over the step.

use std::marker::PhantomData;

use ridemap_control::DamperLaw;

use crate::isa::Madd;
use crate::kernel::{Chunk, LaneStep, Scaled, suspension};

/// Classical RK4 as a [`LaneStep`]: with `w = dt v` the stages' increments are `Δx = w` and
/// `Δw = dt² a`, so the step is the textbook one with unit step.
#[derive(Clone, Copy)]
pub(crate) struct Rk4<L, M>(pub(crate) Scaled, pub(crate) PhantomData<(L, M)>);

impl<L: DamperLaw, M: Madd> LaneStep for Rk4<L, M> {
    const PAIRS: bool = false;

    #[inline(always)]
    fn step(self, ch: &Chunk, l: usize, z: f64, y0: [f64; 4]) -> ([f64; 4], f64) {
        rk4_step::<L, M>(self.0, ch, l, z, y0)
    }
}

/// `(Δw_s, Δw_u, g)` over a unit step at a state (the road sample held).
#[inline(always)]
fn stage<L: DamperLaw, M: Madd>(
    p: Scaled,
    ch: &Chunk,
    l: usize,
    z: f64,
    [xs, xu, ws, wu]: [f64; 4],
) -> (f64, f64, f64) {
    let g = suspension::<L, M>(ch, l, z, [xs, xu, ws, wu]);
    (-g, M::madd(p.r, g, p.t2 * (z - xu)), g)
}

/// `y0 + ½ Δ`, written out (no closure: see [`rk4_step`]).
#[inline(always)]
fn half<M: Madd>(y0: [f64; 4], d: [f64; 4]) -> [f64; 4] {
    [
        M::madd(0.5, d[0], y0[0]),
        M::madd(0.5, d[1], y0[1]),
        M::madd(0.5, d[2], y0[2]),
        M::madd(0.5, d[3], y0[3]),
    ]
}

/// One RK4 step in scaled units. Named functions, not closures, throughout: a closure
/// that is not inlined is compiled without the kernel's target features, and its fused
/// multiply-adds become library calls.
#[inline(always)]
fn rk4_step<L: DamperLaw, M: Madd>(
    p: Scaled,
    ch: &Chunk,
    l: usize,
    z: f64,
    y0: [f64; 4],
) -> ([f64; 4], f64) {
    let [x0, u0, v0, w0] = y0;
    let (a1, b1, g1) = stage::<L, M>(p, ch, l, z, y0);
    let [x1, u1, v1, w1] = half::<M>(y0, [v0, w0, a1, b1]);
    let (a2, b2, _) = stage::<L, M>(p, ch, l, z, [x1, u1, v1, w1]);
    let [x2, u2, v2, w2] = half::<M>(y0, [v1, w1, a2, b2]);
    let (a3, b3, _) = stage::<L, M>(p, ch, l, z, [x2, u2, v2, w2]);
    let y3 = [x0 + v2, u0 + w2, v0 + a3, w0 + b3];
    let (a4, b4, _) = stage::<L, M>(p, ch, l, z, y3);
    let [_, _, v3, w3] = y3;
    let h6 = 1.0 / 6.0;
    let next = [
        M::madd(h6, v0 + 2.0 * (v1 + v2) + v3, x0),
        M::madd(h6, w0 + 2.0 * (w1 + w2) + w3, u0),
        M::madd(h6, a1 + 2.0 * (a2 + a3) + a4, v0),
        M::madd(h6, b1 + 2.0 * (b2 + b3) + b4, w0),
    ];
    (next, g1)
}
