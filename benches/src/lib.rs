//! ridemap's benchmarks: the criterion benches (`benches/`), `cargo xtask bench-report`
//! (`src/bin/bench-report.rs`) and, here, the machine's measured arithmetic peaks that the
//! report divides by.

use std::time::Instant;

/// Which arithmetic [`peak`] measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeakOp {
    /// Fused multiply-adds (`a = a · m + c`), the kernel's multiplies and multiply-adds.
    Fma,
    /// Adds (`a = a + c`), the kernel's adds and subtracts.
    Add,
    /// Both, one of each per element and step: shows whether they share units.
    Both,
}

/// Independent accumulator vectors: far more than latency × units (4 × 2 on the CPUs
/// we run on), few enough to stay in registers.
const PEAK_CHAINS: usize = 16;

struct PeakLoop {
    op: PeakOp,
    iters: u64,
}

impl pulp::WithSimd for PeakLoop {
    /// `(lane-operations done, a result to keep the loop alive)`.
    type Output = (f64, f64);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> (f64, f64) {
        let (m, c) = (simd.splat_f64s(0.999_999_9), simd.splat_f64s(1e-9));
        let one = simd.splat_f64s(1.0);
        // Sixteen named accumulators, so that they live in registers.
        let [mut a0, mut a1, mut a2, mut a3, mut a4, mut a5, mut a6, mut a7] = [one; 8];
        let [mut b0, mut b1, mut b2, mut b3, mut b4, mut b5, mut b6, mut b7] = [one; 8];
        macro_rules! each {
            ($f:expr, $($v:ident),*) => { $( $v = $f($v); )* };
        }
        let fma = |a| simd.mul_add_e_f64s(a, m, c);
        let add = |a| simd.add_f64s(a, c);
        for _ in 0..self.iters {
            match self.op {
                PeakOp::Fma => {
                    each!(fma, a0, a1, a2, a3, a4, a5, a6, a7);
                    each!(fma, b0, b1, b2, b3, b4, b5, b6, b7);
                }
                PeakOp::Add => {
                    each!(add, a0, a1, a2, a3, a4, a5, a6, a7);
                    each!(add, b0, b1, b2, b3, b4, b5, b6, b7);
                }
                PeakOp::Both => {
                    each!(fma, a0, a1, a2, a3, a4, a5, a6, a7);
                    each!(add, b0, b1, b2, b3, b4, b5, b6, b7);
                }
            }
        }
        let lanes = (size_of::<S::f64s>() / size_of::<f64>()) as f64;
        let keep: f64 = [a0, a1, a2, a3, a4, a5, a6, a7, b0, b1, b2, b3, b4, b5, b6, b7]
            .iter()
            .map(|&a| simd.reduce_sum_f64s(a))
            .sum();
        (self.iters as f64 * PEAK_CHAINS as f64 * lanes, keep)
    }
}

/// The machine's measured arithmetic peak for `op` on every rayon thread at once, in
/// double-precision lane-operations per second (an FMA counts as one operation), with
/// the best instruction set the CPU offers: the best of three timings. For the fraction-of-bound figures of
/// `cargo xtask bench-report`.
pub fn peak(op: PeakOp) -> f64 {
    let threads = rayon::current_num_threads().max(1);
    let iters = 20_000_000u64;
    // Each thread times its own loop (a thread of its own, so none waits to be
    // scheduled) and the rates add; the best of three, since a peak is what the machine
    // can do and anything else running only lowers it.
    let rate = || {
        let t0 = Instant::now();
        let (ops, keep) = pulp::Arch::new().dispatch(PeakLoop { op, iters });
        std::hint::black_box(keep);
        ops / t0.elapsed().as_secs_f64()
    };
    (0..3)
        .map(|_| {
            std::thread::scope(|s| {
                let handles: Vec<_> = (0..threads).map(|_| s.spawn(rate)).collect();
                handles.into_iter().map(|h| h.join().expect("a peak loop")).sum::<f64>()
            })
        })
        .fold(0.0, f64::max)
}
