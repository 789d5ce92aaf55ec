//! Prints the measured arithmetic peaks (what `bench-report` divides by).
fn main() {
    use ridemap_benches::{PeakOp, peak};
    for op in [PeakOp::Fma, PeakOp::Add, PeakOp::Both] {
        println!("{op:?}: {:.3e} lane-ops/s", peak(op));
    }
}
