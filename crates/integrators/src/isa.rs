//! Run-time choice of the instruction set, and multiply-adds fused or not.

/// Which instruction set the kernel runs with.
///
/// With FMA (AVX2 + FMA and AVX-512) each multiply-add is fused, one rounding; the
/// baseline rounds the product and the sum separately. The fused paths agree bit for bit
/// with each other, and differ from the baseline by rounding alone (bounded and tested).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Isa {
    /// The best the CPU offers, detected at run time (AVX-512, AVX2 + FMA, or baseline).
    #[default]
    Detect,
    /// AVX2 + FMA even where AVX-512 is available (the baseline where it is not): for
    /// tests and diagnostics of the dispatch.
    Avx2,
    /// The baseline of the build target (SSE2 on x86-64), unfused.
    Baseline,
}

/// A multiply-add, fused or not.
pub(crate) trait Madd: Copy {
    fn madd(a: f64, b: f64, c: f64) -> f64;
}

/// One rounding (FMA): only where the instruction exists, or it would be a library call.
#[derive(Clone, Copy)]
pub(crate) struct Fused;
impl Madd for Fused {
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

/// Two roundings.
#[derive(Clone, Copy)]
pub(crate) struct Separate;
impl Madd for Separate {
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
}

/// A kernel call compiled once per instruction set: `run::<Fused>` is inlined into pulp's
/// target-feature functions, so its fused multiply-adds are instructions.
pub(crate) trait KernelOp {
    fn run<M: Madd>(self);
}

/// Runs `op` with the instruction set `isa` asks for: fused multiply-adds under AVX-512 or
/// AVX2 + FMA where the CPU has them, unfused ones otherwise (and on every other
/// architecture).
#[inline(always)]
pub(crate) fn dispatch<K: KernelOp>(isa: Isa, op: K) {
    #[cfg(target_arch = "x86_64")]
    match (isa, pulp::x86::V3::try_new()) {
        (Isa::Detect, Some(_)) => pulp::Arch::new().dispatch(Simd(op)),
        (Isa::Avx2, Some(v3)) => pulp::Simd::vectorize(v3, Simd(op)),
        (Isa::Baseline, _) | (_, None) => op.run::<Separate>(),
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = isa;
        op.run::<Separate>();
    }
}

/// A kernel operation as a `pulp` operation.
struct Simd<K>(K);

impl<K: KernelOp> pulp::WithSimd for Simd<K> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.0.run::<Fused>();
    }
}

/// The instruction set [`Isa::Detect`] runs the kernel with on this CPU, for provenance:
/// `avx512`, `avx2+fma` or `baseline`.
pub fn detected() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if pulp::x86::V4::try_new().is_some() {
            return "avx512";
        }
        if pulp::x86::V3::try_new().is_some() {
            return "avx2+fma";
        }
    }
    "baseline"
}
