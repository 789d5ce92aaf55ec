//! The published study's fixed choices that more than one study here uses.

/// The study's nine test points `(k_s, c_s)`: every combination of 1e3, 1e4, 1e5, `k_s`
/// the slow index (MISSION §7–§8).
pub const NINE_POINTS: [(f64, f64); 9] = {
    let v = [1e3, 1e4, 1e5];
    let mut out = [(0.0, 0.0); 9];
    let mut i = 0;
    while i < 9 {
        out[i] = (v[i / 3], v[i % 3]);
        i += 1;
    }
    out
};
