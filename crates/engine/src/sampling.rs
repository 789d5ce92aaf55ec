//! Stein's sequential sampling of a batch's cells (see [`Precision`]): the runs each cell
//! takes, decided from its own runs only, and what a computed bias leaves the target.
//! The cell estimators run it; [`crate::precision`] plans the run lengths.

use crate::error::SimError;
use crate::spec::Precision;

/// What the target leaves Stein's half-width of an estimate `value` whose computed bias is
/// `bias` (≥ 0): `target · |value| − bias`, but at least half the target (where the bias
/// takes more — a law's duration too short to resolve the car — the reported half-width
/// exceeds the target by the excess, as a cell that took the most runs may).
pub fn room(precision: &Precision, value: f64, bias: f64) -> f64 {
    let full = precision.target * value.abs();
    (full - bias).max(0.5 * full)
}

/// Stein's rule over a batch's `cells` (see [`Precision`]): every cell runs
/// `precision.min_runs` roads, then, while its worst ratio `worst(ctx, i)` — the largest
/// half-width over `target · |value|` of its targeted objectives — exceeds 1, the runs that
/// bring it to 1 at that spread (the half-width goes as `1/√n` with `s₀` fixed) and a
/// check again, up to `max`. `run(ctx, r, active)` adds run `r` to the cells `active`
/// (indices, in order), all those still short of their count.
///
/// # Errors
/// The first error of `run` or `worst`.
pub(crate) fn sample<C>(
    ctx: &mut C,
    cells: usize,
    precision: &Precision,
    max: usize,
    mut run: impl FnMut(&mut C, usize, &[usize]) -> Result<(), SimError>,
    mut worst: impl FnMut(&mut C, usize) -> Result<f64, SimError>,
) -> Result<(), SimError> {
    let mut check = vec![precision.min_runs; cells];
    let mut active: Vec<usize> = (0..cells).collect();
    for r in 0..max {
        if active.is_empty() {
            break;
        }
        run(ctx, r, &active)?;
        let n = r + 1;
        let mut still = Vec::with_capacity(active.len());
        for i in active {
            if n < check[i] {
                still.push(i);
                continue;
            }
            let w = worst(ctx, i)?;
            if w <= 1.0 || n >= max {
                continue;
            }
            check[i] = ((n as f64 * w * w).ceil() as usize).max(n + 1).min(max);
            still.push(i);
        }
        active = still;
    }
    Ok(())
}
