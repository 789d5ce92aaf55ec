//! Forward Euler in the kernel's scaled units.

use std::marker::PhantomData;

use ridemap_control::DamperLaw;

use crate::isa::Madd;
use crate::kernel::{Chunk, LaneStep, Scaled, suspension};

/// Forward Euler as a [`LaneStep`]: `x' = x + w`, `w_s' = w_s − g`,
/// `w_u' = w_u + (M_s/M_u) g + (dt² k_t/M_u)(z − x_u)` with `g = dt² F / M_s`.
#[derive(Clone, Copy)]
pub(crate) struct Euler<L, M>(pub(crate) Scaled, pub(crate) PhantomData<(L, M)>);

impl<L: DamperLaw, M: Madd> LaneStep for Euler<L, M> {
    const PAIRS: bool = true;

    #[inline(always)]
    fn step(self, ch: &Chunk, l: usize, z: f64, [x, u, v, w]: [f64; 4]) -> ([f64; 4], f64) {
        let p = self.0;
        let g = suspension::<L, M>(ch, l, z, [x, u, v, w]);
        let wu = M::madd(p.r, g, M::madd(p.t2, z - u, w));
        ([x + v, u + w, v - g, wu], g)
    }
}
