//! The kernel loop both schemes share: a chunk's lanes in the kernel's scaled units, the
//! road rows they read, one step of every lane, and the loop over a block of steps.

use std::marker::PhantomData;

use ridemap_control::{Coefficients, DamperLaw, Sensed};

use crate::Scheme;
use crate::batch::{LANES, V};
use crate::euler::Euler;
use crate::isa::{KernelOp, Madd};
use crate::outputs::{N_OUTPUTS, eval, weights_of};
use crate::record::{ChunkRecord, record};
use crate::rk4::Rk4;

/// A chunk's lanes in the kernel's scaled units: velocities carried as `w = dt · v` (the
/// step's displacement) and forces as `dt² F / M_s` (the step's change of `w_s`), so that
/// one passive Euler step, with its two time-domain sums, is six multiplies or
/// multiply-adds and six adds per lane. The scaling is exact algebra, not an
/// approximation; only the rounding differs from the textbook form.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Chunk {
    /// `dt² k_s / M_s`.
    pub(crate) ke: V,
    /// Damper coefficients as `dt c / M_s` (nominal, floor, ceiling): times a `w`
    /// difference they give `dt² F / M_s`.
    pub(crate) nominal: V,
    pub(crate) low: V,
    pub(crate) high: V,
    /// The `hybrid` law's blend `α` (dimensionless), the same in every lane.
    pub(crate) alpha: f64,
    /// Feedback gains (see [`Coefficients::gains`]), the position gains as `dt² g / M_s`
    /// and the velocity gains as `dt g / M_s`; read only by the laws that use them.
    pub(crate) gains: [V; 5],
    pub(crate) xs: V,
    pub(crate) xu: V,
    /// `dt · v_s`.
    pub(crate) ws: V,
    /// `dt · v_u`.
    pub(crate) wu: V,
    /// `Σ y²` of every [`OUTPUTS`] form, in scaled units.
    pub(crate) sums: [V; N_OUTPUTS],
}

/// Plant constants of the scaled step: `M_s / M_u` and `dt² k_t / M_u`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scaled {
    pub(crate) r: f64,
    pub(crate) t2: f64,
}

/// A road row: what one step gives every lane of a chunk. One sample shared by all lanes
/// (`f64`), or one per lane column (`[f64; LANES]`).
pub trait RoadRow: Copy + private::Sealed {
    /// Lane `l`'s sample.
    fn lane(&self, l: usize) -> f64;
}

impl RoadRow for f64 {
    #[inline(always)]
    fn lane(&self, _: usize) -> f64 {
        *self
    }
}

impl RoadRow for [f64; LANES] {
    #[inline(always)]
    fn lane(&self, l: usize) -> f64 {
        self[l]
    }
}

mod private {
    pub trait Sealed {}
    impl Sealed for f64 {}
    impl Sealed for [f64; super::LANES] {}
}

/// `dt² / M_s` times the suspension force on the wheel (damper + spring), i.e. the step's
/// change of `w_s` with its sign flipped, from the scaled state and the road sample `z`.
#[inline(always)]
pub(crate) fn suspension<L: DamperLaw, M: Madd>(
    ch: &Chunk,
    l: usize,
    z: f64,
    [xs, xu, ws, wu]: [f64; 4],
) -> f64 {
    let g = &ch.gains;
    let co = Coefficients {
        nominal: ch.nominal[l],
        low: ch.low[l],
        high: ch.high[l],
        alpha: ch.alpha,
        spring: ch.ke[l],
        gains: [g[0][l], g[1][l], g[2][l], g[3][l], g[4][l]],
    };
    let travel = xs - xu;
    let sensed = Sensed { vs: ws, vu: wu, travel, tyre: xu - z, road: z };
    // The laws' forces are products of a coefficient and a velocity (clamped between
    // such products), so `dt / M_s` coefficients times `dt`-scaled velocities give
    // `dt² F / M_s`: both factors are positive. The laws that read positions do so through
    // the spring and position gains, scaled `dt² / M_s`.
    M::madd(ch.ke[l], travel, L::force_with(&co, &sensed))
}

/// One lane's step: from the lane's scaled state `[x_s, x_u, w_s, w_u]` and the road sample
/// to the next state and `g = dt² F / M_s` (`−dt² a_s`) at the start of the step. A trait
/// with an `#[inline(always)]` method rather than a closure: a closure the optimiser
/// declines to inline is compiled without the kernel's target features, and its fused
/// multiply-adds become library calls (measured: 30× slower).
pub(crate) trait LaneStep: Copy {
    /// Whether the plain (non-recording) loop runs two chunks at a time: worth it for a
    /// short step whose latency chain one chunk's lanes cannot hide.
    const PAIRS: bool;
    fn step(self, ch: &Chunk, l: usize, z: f64, state: [f64; 4]) -> ([f64; 4], f64);
}

/// A chunk's state and sums as the kernel's locals.
type Locals = ([V; 4], [V; N_OUTPUTS]);

#[inline(always)]
fn load(ch: &Chunk) -> Locals {
    ([ch.xs, ch.xu, ch.ws, ch.wu], ch.sums)
}

#[inline(always)]
pub(crate) fn store(ch: &mut Chunk, ([xs, xu, ws, wu], sums): Locals) {
    (ch.xs, ch.xu, ch.ws, ch.wu, ch.sums) = (xs, xu, ws, wu, sums);
}

/// One step of every lane of a chunk with `step`, accumulating the squares of the
/// [`OUTPUTS`] forms of the set `MASK` (see `OutputSet::mask`) at the step's start.
#[inline(always)]
fn lanes<M: Madd, R: RoadRow, S: LaneStep, const ACC: bool, const MASK: u8>(
    ch: &Chunk,
    z: &R,
    st: &mut Locals,
    step: S,
) {
    let ([xs, xu, ws, wu], sums) = st;
    for l in 0..LANES {
        let zl = z.lane(l);
        let ([x, u, v, w], g) = step.step(ch, l, zl, [xs[l], xu[l], ws[l], wu[l]]);
        if ACC {
            let vars = [xs[l], xu[l], ws[l], wu[l], g, zl];
            // One slot per possible output, each a compile-time constant: the unused ones
            // fold away, the used ones compile to their weights' arithmetic. The list must
            // cover every output (checked at compile time).
            macro_rules! slots {
                ($($k:literal)*) => {
                    const _: () = assert!(N_OUTPUTS <= [$($k),*].len(), "add output slots");
                    $(if MASK & (1 << $k) != 0 && let Some(sum) = sums.get_mut($k) {
                        const W: [f64; 6] = weights_of($k);
                        let y = eval::<M>(W, vars);
                        sum[l] = M::madd(y, y, sum[l]);
                    })*
                };
            }
            slots!(0 1 2 3 4 5 6 7);
        }
        (xs[l], xu[l], ws[l], wu[l]) = (x, u, v, w);
    }
}

/// The chunk's state and sums live in locals for the block; each step records, then
/// advances every lane.
#[inline(always)]
fn kernel<M: Madd, R: RoadRow, S: LaneStep, const ACC: bool, const REC: bool, const MASK: u8>(
    ch: &mut Chunk,
    rec: &mut ChunkRecord,
    weights: &[f64],
    road: &[R],
    step: S,
) {
    let mut st = load(ch);
    let mut sums = rec.sums;
    for z in road {
        record::<M, REC>(&mut sums, rec, weights, &st.0[0], &st.0[1]);
        lanes::<M, R, S, ACC, MASK>(ch, z, &mut st, step);
    }
    store(ch, st);
    rec.sums = sums;
}

/// [`kernel`] over two chunks at once, without recording.
#[inline(always)]
fn kernel_pair<M: Madd, R: RoadRow, S: LaneStep, const ACC: bool, const MASK: u8>(
    a: &mut Chunk,
    b: &mut Chunk,
    road: &[R],
    step: S,
) {
    let (mut sa, mut sb) = (load(a), load(b));
    for z in road {
        lanes::<M, R, S, ACC, MASK>(a, z, &mut sa, step);
        lanes::<M, R, S, ACC, MASK>(b, z, &mut sb, step);
    }
    store(a, sa);
    store(b, sb);
}

/// One call of the kernel over every chunk of a batch, compiled once per instruction set
/// (see [`crate::isa::dispatch`]).
pub(crate) struct Step<'a, L, R, const REC: bool, const MASK: u8> {
    pub(crate) chunks: &'a mut [Chunk],
    pub(crate) records: &'a mut [ChunkRecord],
    /// The recorder's rising weights, one per step of a block.
    pub(crate) weights: &'a [f64],
    pub(crate) scaled: Scaled,
    pub(crate) road: &'a [R],
    pub(crate) scheme: Scheme,
    pub(crate) accumulate: bool,
    pub(crate) law: PhantomData<L>,
}

impl<L: DamperLaw, R: RoadRow, const REC: bool, const MASK: u8> KernelOp
    for Step<'_, L, R, REC, MASK>
{
    #[inline(always)]
    fn run<M: Madd>(self) {
        let p = self.scaled;
        match self.scheme {
            Scheme::Euler => self.with::<M, _>(Euler::<L, M>(p, PhantomData)),
            Scheme::Rk4 => self.with::<M, _>(Rk4::<L, M>(p, PhantomData)),
        }
    }
}

impl<L: DamperLaw, R: RoadRow, const REC: bool, const MASK: u8> Step<'_, L, R, REC, MASK> {
    #[inline(always)]
    fn with<M: Madd, S: LaneStep>(self, step: S) {
        let (weights, road) = (self.weights, self.road);
        if S::PAIRS && !REC {
            // Two chunks at a time: 32 lanes of independent work hide the step's latency
            // chain, and without a recorder's sums they still fit in the registers.
            let mut pairs = self.chunks.chunks_exact_mut(2);
            for pair in &mut pairs {
                let [a, b] = pair else { unreachable!("pairs") };
                match self.accumulate {
                    true => kernel_pair::<M, R, S, true, MASK>(a, b, road, step),
                    false => kernel_pair::<M, R, S, false, MASK>(a, b, road, step),
                }
            }
            if let ([ch], Some(rec)) = (pairs.into_remainder(), self.records.last_mut()) {
                match self.accumulate {
                    true => kernel::<M, R, S, true, false, MASK>(ch, rec, weights, road, step),
                    false => kernel::<M, R, S, false, false, MASK>(ch, rec, weights, road, step),
                }
            }
            return;
        }
        for (ch, rec) in self.chunks.iter_mut().zip(self.records.iter_mut()) {
            match self.accumulate {
                true => kernel::<M, R, S, true, REC, MASK>(ch, rec, weights, road, step),
                false => kernel::<M, R, S, false, REC, MASK>(ch, rec, weights, road, step),
            }
        }
    }
}
