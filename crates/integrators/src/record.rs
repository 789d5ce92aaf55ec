//! The on-the-fly recorder: triangular-window averages of `x_s` and `x_u`, one every `D`
//! steps.
//!
//! Output `m` weighs the states at the start of steps `mD … (m+2)D − 1` by
//! `1, 2, …, D, D, …, 2, 1` (over `D (D+1)`), i.e. a boxcar of `D` convolved with one of
//! `D + 1`, response `B_D(f) B_{D+1}(f)` with `B_N(f) = sin(π f N dt) / (N sin(π f dt))`,
//! centred on step `(m+1) D − ½`. Twice a boxcar's attenuation of what aliases into the
//! band, for two multiply-adds and two adds per step and lane: how records are decimated
//! for spectral estimation.

use crate::batch::{LANES, V};
use crate::isa::Madd;

/// A chunk's recorder: the running sums of the current block and the records so far.
#[derive(Debug, Clone, Default)]
pub(crate) struct ChunkRecord {
    pub(crate) sums: BlockSums,
    blocks: usize,
    prev_rise_xs: V,
    prev_rise_xu: V,
    pub(crate) xs: Vec<V>,
    pub(crate) xu: Vec<V>,
}

impl ChunkRecord {
    /// Empties the records and the sums, keeping the records' memory.
    pub(crate) fn reset(&mut self) {
        self.xs.clear();
        self.xu.clear();
        let (xs, xu) = (std::mem::take(&mut self.xs), std::mem::take(&mut self.xu));
        *self = ChunkRecord { xs, xu, ..ChunkRecord::default() };
    }
}

/// The running sums of the current block, copied into the kernel's locals for a block of
/// steps so that they can live in registers.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BlockSums {
    count: usize,
    sum_xs: V,
    sum_xu: V,
    /// The block's rising-weight sums `Σ (k+1) x_k`, one multiply-add per step: with the
    /// plain sums' adds that balances the FMA and add units.
    rise_xs: V,
    rise_xu: V,
}

/// Adds the step's starting state to the block's plain and rising-weight sums; at a block's
/// end emits `(rise_prev + (D+1) sum − rise) / (D (D+1))`, the triangular average over this
/// block and the one before.
#[inline(always)]
pub(crate) fn record<M: Madd, const REC: bool>(
    sums: &mut BlockSums,
    rec: &mut ChunkRecord,
    weights: &[f64],
    xs: &V,
    xu: &V,
) {
    if REC {
        // `count + 1` read from a table rather than converted, so that no conversion or
        // broadcast takes a slot of the arithmetic units: a load broadcasts it.
        let k = weights[sums.count];
        for l in 0..LANES {
            sums.sum_xs[l] += xs[l];
            sums.sum_xu[l] += xu[l];
            sums.rise_xs[l] = M::madd(k, xs[l], sums.rise_xs[l]);
            sums.rise_xu[l] = M::madd(k, xu[l], sums.rise_xu[l]);
        }
        sums.count += 1;
        if sums.count == weights.len() {
            // A copy, so that the sums' address never escapes the hot loop and they can
            // stay in registers between block ends: `black_box` makes the copy its own
            // memory, where LLVM would otherwise hand `emit` (which only reads it) the
            // locals' own slot and keep the sums there (benches/README).
            emit(std::hint::black_box(*sums), rec, weights.len());
            *sums = BlockSums::default();
        }
    }
}

/// Ends a block: pushes the triangular average over it and the block before. The
/// block's falling-weight sum `Σ (D − k) x_k` is `(D+1) S − R`; the output is
/// `R_prev + (D+1) S − R` over `D (D+1)`.
#[inline(never)]
fn emit(sums: BlockSums, rec: &mut ChunkRecord, every: usize) {
    let d = every as f64;
    let norm = 1.0 / (d * (d + 1.0));
    if rec.blocks > 0 {
        // Plain loops rather than `array::from_fn` over a closure, which stayed a call.
        let (mut xs, mut xu) = ([0.0; LANES], [0.0; LANES]);
        for l in 0..LANES {
            xs[l] = (rec.prev_rise_xs[l] + ((d + 1.0) * sums.sum_xs[l] - sums.rise_xs[l])) * norm;
            xu[l] = (rec.prev_rise_xu[l] + ((d + 1.0) * sums.sum_xu[l] - sums.rise_xu[l])) * norm;
        }
        rec.xs.push(xs);
        rec.xu.push(xu);
    }
    rec.prev_rise_xs = sums.rise_xs;
    rec.prev_rise_xu = sums.rise_xu;
    rec.blocks += 1;
}
