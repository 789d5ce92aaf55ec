//! ISO 8608 road classes (MISSION §10): a road profile of one-sided displacement PSD
//! `Gd(n) = Gd(n0) (n/n0)^-w` in spatial frequency `n` (cycle/m), `n0 = 0.1` cycle/m,
//! `w = 2`, driven over at a speed `V` (m/s), as a first-order shaped process in time
//! (another waviness, for a measured road, is a bank of them, `bank.rs`).
//!
//! # From the spatial PSD to white road velocity
//! The profile `z(x)` at `x = V t`: a spatial frequency `n` is the temporal frequency
//! `f = n V` (Hz), and power per unit `n` spreads over `V` times as many Hz, so the
//! one-sided PSD in Hz is `G(f) = Gd(f/V) / V = Gd(n0) n0² V / f²` (for `w = 2`). The
//! road velocity `ż` has one-sided PSD `(2πf)² G(f) = 4π² n0² Gd(n0) V` in Hz, flat: the
//! velocity is white. Its two-sided PSD in Hz is half of that, `q = 2π² n0² Gd(n0) V`, and
//! a white noise of two-sided PSD `q` per Hz has `E[ż(t) ż(t+τ)] = q δ(τ)`: `q` is the
//! velocity's intensity (m²/s). Per rad/s its one-sided PSD is `q / π`.
//!
//! # The cut-off
//! The pure `w = 2` road is a random walk (its PSD grows without bound at `n → 0`). A
//! first-order low-frequency cut-off `n_c` (cycle/m) makes it stationary:
//! `ż = −α z + ε`, `α = 2π n_c V` (1/s), `ε` white of intensity `q`. Its one-sided
//! temporal PSD per rad/s is `q / (π (w² + α²))`, which in spatial frequency
//! (`w = 2π n V`, a PSD per rad/s times `2π V` per cycle/m) is `Gd(n0) n0² / (n² + n_c²)`:
//! the ISO formula above `n_c`, flat below. Its variance is `q / (2α)`. `n_c = 0` is the
//! pure velocity-white road: not stationary, but the car's relative motions are.
//!
//! # The samples
//! The stream is the continuous filter's exact discretisation at `dt`, started at rest:
//! `z_0 = 0`, `z_{n+1} = a z_n + s ε_n` with `a = exp(−α dt)` and `s² = q (1 − a²) / (2α)`
//! (the variance `q ∫₀^dt e^{−2α u} du` the filter gathers in one step; `q dt` at
//! `α = 0`), `ε_n` standard normal. So its samples are those of the continuous road at
//! `t = n dt` for any `dt`, each held over its step as the crate's convention has it.
//!
//! A physical road reports absolute quantities: its reference PSD is 1, so objectives
//! "per unit reference PSD" are absolute, in physical units ([`RoadModel::physical`]).

use std::f64::consts::PI;

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::bank::Bank;
use crate::{RoadError, RoadModel, SampleStream, ShapingFilter, substream};

/// An ISO 8608 road at a vehicle speed with a low-frequency cut-off: of waviness `w = 2`
/// a first-order shaped process, of another waviness a bank of first-order processes
/// (`bank.rs`).
#[derive(Debug, Clone, PartialEq)]
pub struct Iso8608Road {
    gd0: f64,
    speed: f64,
    cutoff: f64,
    class: Option<char>,
    waviness: f64,
    /// The bank, for `w ≠ 2`.
    bank: Option<Bank>,
}

fn out_of_range(field: &'static str, value: f64, allowed: &str) -> RoadError {
    RoadError::OutOfRange { field, value, allowed: allowed.to_string() }
}

impl Iso8608Road {
    /// The reference spatial frequency `n0`, cycle/m.
    pub const N0: f64 = 0.1;

    /// ISO 8608's waviness `w`, the first-order shaped process.
    pub const WAVINESS: f64 = 2.0;

    /// The waviness a bank road can take: `[1, 3.5]` except `(2, 2.05)`, where the
    /// velocity's spectrum `n^(2−w)` is so nearly flat that a bank of poles up to 3 kHz
    /// cannot follow it within 1 % up to 100 Hz (use `w = 2`).
    pub const WAVINESS_RANGE: &'static str =
        "must be finite, in [1, 3.5] and not in (2, 2.05) (2: the first-order road)";

    /// The spatial frequency below which the velocity of a road of `w > 2` without a
    /// cut-off is flat, cycle/m: the lower end of ISO 8608's range.
    pub const VELOCITY_FLOOR: f64 = 0.011;

    /// The classes A … H and their geometric-mean `Gd(n0)`, m³.
    pub const CLASSES: [(char, f64); 8] = [
        ('A', 16e-6),
        ('B', 64e-6),
        ('C', 256e-6),
        ('D', 1024e-6),
        ('E', 4096e-6),
        ('F', 16384e-6),
        ('G', 65536e-6),
        ('H', 262144e-6),
    ];

    /// The road of class `letter` (A … H, either case) at `speed` (m/s) with `cutoff`
    /// (cycle/m).
    ///
    /// # Errors
    /// [`RoadError::Unknown`] naming `road` for another letter (its message lists the
    /// classes); [`RoadError::OutOfRange`] naming `speed` or `cutoff`.
    pub fn class(letter: char, speed: f64, cutoff: f64) -> Result<Self, RoadError> {
        Self::build(Some(letter), None, Self::WAVINESS, speed, cutoff)
    }

    /// A road of `Gd(n0) = gd0` (m³) and waviness `waviness` at `speed` (m/s) with
    /// `cutoff` (cycle/m).
    ///
    /// # Errors
    /// [`RoadError::OutOfRange`] naming the field: `gd0` finite, > 0 and ≤ 1 m³;
    /// `waviness` as [`Iso8608Road::WAVINESS_RANGE`]; `speed` finite, > 0 and ≤ 150 m/s;
    /// `cutoff` finite, ≥ 0 and ≤ 1 cycle/m, and > 0 for `w < 2`.
    pub fn custom(gd0: f64, waviness: f64, speed: f64, cutoff: f64) -> Result<Self, RoadError> {
        Self::build(None, Some(gd0), waviness, speed, cutoff)
    }

    /// The class `letter`'s road (its `Gd(n0)`) or, without a letter, `gd0`'s; the
    /// registry's constructor, which checks the settings' `waviness` for a class too.
    pub(crate) fn build(
        class: Option<char>,
        gd0: Option<f64>,
        waviness: f64,
        speed: f64,
        cutoff: f64,
    ) -> Result<Self, RoadError> {
        let (class, gd0) = match class {
            Some(letter) => {
                let up = letter.to_ascii_uppercase();
                let (_, g) = Self::CLASSES
                    .iter()
                    .find(|(c, _)| *c == up)
                    .ok_or_else(|| RoadError::Unknown(format!("iso8608:{letter}")))?;
                (Some(up), *g)
            }
            None => (None, gd0.expect("a custom road has its gd0")),
        };
        if !(gd0.is_finite() && gd0 > 0.0 && gd0 <= 1.0) {
            return Err(out_of_range("gd0", gd0, "must be finite, > 0 and ≤ 1 (m³)"));
        }
        if !(waviness.is_finite()
            && (1.0..=3.5).contains(&waviness)
            && !(waviness > 2.0 && waviness < 2.05))
        {
            return Err(out_of_range("waviness", waviness, Self::WAVINESS_RANGE));
        }
        if !(speed.is_finite() && speed > 0.0 && speed <= 150.0) {
            return Err(out_of_range("speed", speed, "must be finite, > 0 and ≤ 150 (m/s)"));
        }
        if !(cutoff.is_finite() && (0.0..=1.0).contains(&cutoff)) {
            return Err(out_of_range("cutoff", cutoff, "must be finite, ≥ 0 and ≤ 1 (cycle/m)"));
        }
        if waviness < 2.0 && cutoff == 0.0 {
            return Err(out_of_range(
                "cutoff",
                cutoff,
                "must be > 0 for a waviness below 2 (the road's variance is infinite without one)",
            ));
        }
        let mut road = Self { gd0, speed, cutoff, class, waviness, bank: None };
        if waviness != Self::WAVINESS {
            let level = gd0 * Self::N0.powf(waviness) * (2.0 * PI * speed).powf(waviness - 1.0);
            let alpha = road.alpha();
            road.bank = Some(if waviness < 2.0 {
                Bank::fit(level, waviness, alpha, alpha, false)
            } else {
                let floor = 2.0 * PI * Self::VELOCITY_FLOOR * speed;
                let alpha_b = if alpha > 0.0 { alpha } else { floor };
                Bank::fit(level, waviness - 2.0, alpha_b, alpha, true)
            });
        }
        Ok(road)
    }

    /// The waviness `w`.
    pub fn waviness(&self) -> f64 {
        self.waviness
    }

    /// The number of first-order states of a bank road (0 for `w = 2`).
    pub fn bank_states(&self) -> usize {
        self.bank.as_ref().map_or(0, Bank::len)
    }

    /// The ISO formula with the cut-off, m³: `Gd(n0) n0^w (n² + n_c²)^(−w/2)`; for `w > 2`
    /// without a cut-off, `Gd(n0) n0^w n⁻² (n² + n_v²)^(1 − w/2)` with `n_v` the
    /// [`Iso8608Road::VELOCITY_FLOOR`]. What [`Iso8608Road::spatial_psd`] follows (equal
    /// to it at `w = 2`).
    pub fn formula_psd(&self, n: f64) -> f64 {
        let w = self.waviness;
        let n0w = self.gd0 * Self::N0.powf(w);
        if w > 2.0 && self.cutoff == 0.0 {
            let nv = Self::VELOCITY_FLOOR;
            n0w / (n * n) * (n * n + nv * nv).powf(1.0 - 0.5 * w)
        } else {
            n0w * (n * n + self.cutoff * self.cutoff).powf(-0.5 * w)
        }
    }

    /// `Gd(n0)`, m³.
    pub fn gd0(&self) -> f64 {
        self.gd0
    }

    /// Vehicle speed `V`, m/s.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Low-frequency cut-off `n_c`, cycle/m (0: none).
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// The class letter, if the road is one of [`Iso8608Road::CLASSES`].
    pub fn class_letter(&self) -> Option<char> {
        self.class
    }

    /// The road velocity's white-noise intensity `q = 2π² n0² Gd(n0) V`, m²/s.
    pub fn velocity_intensity(&self) -> f64 {
        2.0 * PI * PI * Self::N0 * Self::N0 * self.gd0 * self.speed
    }

    /// The cut-off's pole `α = 2π n_c V`, 1/s.
    pub fn alpha(&self) -> f64 {
        2.0 * PI * self.cutoff * self.speed
    }

    /// One-sided spatial PSD at `n` (cycle/m) of the road as generated (the continuous
    /// process), m³: `Gd(n0) n0² / (n² + n_c²)` at `w = 2`, the ISO formula when the
    /// cut-off is 0; the bank's rational spectrum otherwise.
    pub fn spatial_psd(&self, n: f64) -> f64 {
        match &self.bank {
            None => self.gd0 * Self::N0 * Self::N0 / (n * n + self.cutoff * self.cutoff),
            Some(b) => {
                let v = 2.0 * PI * self.speed;
                b.continuous_psd(v * n) * v
            }
        }
    }

    /// The step's `(a, s²)`: `a = exp(−α dt)`, `s² = q (1 − a²) / (2α)` with
    /// `1 − a² = −expm1(−2α dt)` (no cancellation at small `α dt`), `q dt` at `α = 0`.
    fn step(&self, dt: f64) -> (f64, f64) {
        let (alpha, q) = (self.alpha(), self.velocity_intensity());
        if alpha == 0.0 {
            (1.0, q * dt)
        } else {
            ((-alpha * dt).exp(), -q * (-2.0 * alpha * dt).exp_m1() / (2.0 * alpha))
        }
    }

    /// The sample stream of run `run` for seed `seed` at `dt`, started at rest.
    pub fn iso_stream(&self, seed: u64, run: u64, dt: f64) -> Iso8608Stream {
        let (a, s2) = self.step(dt);
        Iso8608Stream { rng: substream(seed, run), a, s: s2.sqrt(), z: 0.0 }
    }
}

impl RoadModel for Iso8608Road {
    /// `iso8608:C` for a class, `iso8608` for a custom `Gd(n0)`.
    fn name(&self) -> String {
        match self.class {
            Some(c) => format!("iso8608:{c}"),
            None => "iso8608".into(),
        }
    }

    fn describe(&self) -> String {
        let what = match self.class {
            Some(c) => format!("ISO 8608 class {c}"),
            None => "ISO 8608 road".into(),
        };
        let cut = if self.cutoff > 0.0 {
            format!("cut-off {} cycle/m", self.cutoff)
        } else {
            "no cut-off (displacement a random walk)".into()
        };
        let shape = match &self.bank {
            None => format!("road velocity white, q = {:.2e} m²/s", self.velocity_intensity()),
            Some(b) => format!(
                "a bank of {} first-order states following n^-{} within 1 % to 100 Hz",
                b.len() + usize::from(self.waviness > 2.0),
                self.waviness
            ),
        };
        format!(
            "{what}, Gd(n0) = {:.2e} m³ at n0 = {} cycle/m, w = {}, at {:.2} m/s ({:.1} km/h), \
             {cut}: {shape}",
            self.gd0,
            Self::N0,
            self.waviness,
            self.speed,
            self.speed * 3.6,
        )
    }

    /// Objectives on this road are absolute, in physical units.
    fn physical(&self) -> bool {
        true
    }

    fn check(&self, dt: f64) -> Result<(), RoadError> {
        if dt.is_finite() && dt > 0.0 {
            Ok(())
        } else {
            Err(RoadError::InvalidParameter { field: "dt", value: dt, unit: "s" })
        }
    }

    fn stream(&self, seed: u64, run: u64, dt: f64) -> Box<dyn SampleStream> {
        match &self.bank {
            None => Box::new(self.iso_stream(seed, run, dt)),
            Some(b) => Box::new(b.stream(seed, run, dt)),
        }
    }

    /// The AR(1) sample sequence's PSD: `s² dt / (π |1 − a e^{−j w dt}|²)` for
    /// `|w| < π/dt`, 0 above.
    ///
    /// The stationary sequence `z_{n+1} = a z_n + s ε_n` has autocovariance
    /// `R_k = s² a^|k| / (1 − a²)`; a sequence sampled every `dt` has two-sided PSD
    /// `(dt / 2π) Σ_k R_k e^{−j w k dt}` per rad/s over `|w| < π/dt` (white samples of
    /// variance `σ²`: `σ² dt / 2π`, the white road's convention), and the geometric sums
    /// give `(dt / 2π) s² / |1 − a e^{−j w dt}|²`; one-sided is twice that. The
    /// denominator is evaluated as `(1 − a)² + 4 a sin²(w dt / 2)` with
    /// `1 − a = −expm1(−α dt)`. It is the continuous `q / (π (w² + α²))` aliased, larger by
    /// `≈ 1 + ((w dt)² + (α dt)²) / 12`; at `α = 0` it is infinite at `w = 0` (a random
    /// walk).
    fn one_sided_psd(&self, w: f64, dt: f64) -> f64 {
        if w.abs() >= PI / dt {
            return 0.0;
        }
        if let Some(b) = &self.bank {
            return b.sample_psd(w, dt);
        }
        let (a, s2) = self.step(dt);
        let one_minus_a = -(-self.alpha() * dt).exp_m1();
        let h = (0.5 * w * dt).sin();
        s2 * dt / (PI * (one_minus_a * one_minus_a + 4.0 * a * h * h))
    }

    /// 1: a physical road reports absolute quantities, so objectives per unit reference
    /// PSD are then absolute.
    fn reference_psd(&self, _dt: f64) -> f64 {
        1.0
    }

    /// `ż = −α z + ε`, `ε` of intensity `q` (absolute: the reference PSD is 1).
    fn continuous(&self) -> ShapingFilter {
        if let Some(b) = &self.bank {
            return b.continuous();
        }
        ShapingFilter {
            a: vec![-self.alpha()],
            b: vec![1.0],
            c: vec![1.0],
            d: vec![0.0],
            noise: self.velocity_intensity(),
        }
    }

    /// `z_{n+1} = a z_n + ε_n`, `ε_n` of variance `s²`: the exact discretisation, a
    /// rank-one noise input as one noise allows.
    fn discrete(&self, dt: f64) -> ShapingFilter {
        if let Some(b) = &self.bank {
            return b.discrete(dt);
        }
        let (a, s2) = self.step(dt);
        ShapingFilter { a: vec![a], b: vec![1.0], c: vec![1.0], d: vec![0.0], noise: s2 }
    }
}

/// The samples of one ISO 8608 road realisation, in order.
#[derive(Debug, Clone)]
pub struct Iso8608Stream {
    rng: Xoshiro256PlusPlus,
    a: f64,
    s: f64,
    z: f64,
}

impl Iso8608Stream {
    /// The next sample (m): the current `z_n`, then the step to `z_{n+1}`.
    #[inline]
    pub fn next_sample(&mut self) -> f64 {
        let z = self.z;
        let e: f64 = StandardNormal.sample(&mut self.rng);
        self.z = self.a * z + self.s * e;
        z
    }
}

impl SampleStream for Iso8608Stream {
    fn fill(&mut self, out: &mut [f64]) {
        for z in out {
            *z = self.next_sample();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step's noise from `expm1` equals the textbook `q (1 − a²) / (2α)` where that
    /// has no cancellation, tends to `q dt` as `α → 0`, and is `q dt` at `α = 0`.
    #[test]
    fn step_variance_has_no_cancellation() {
        let road = Iso8608Road::class('C', 20.0, 0.05).unwrap();
        let (q, alpha, dt) = (road.velocity_intensity(), road.alpha(), 0.1);
        let (a, s2) = road.step(dt);
        assert!((s2 / (q * (1.0 - a * a) / (2.0 * alpha)) - 1.0).abs() < 1e-13);
        let tiny = Iso8608Road::class('C', 20.0, 1e-12).unwrap();
        assert!((tiny.step(1e-4).1 / (q * 1e-4) - 1.0).abs() < 1e-12);
        let none = Iso8608Road::class('C', 20.0, 0.0).unwrap();
        assert_eq!(none.step(1e-3), (1.0, q * 1e-3));
    }

    #[test]
    fn names_and_description() {
        let c = Iso8608Road::class('c', 200.0 / 9.0, 0.011).unwrap();
        assert_eq!(c.name(), "iso8608:C");
        assert_eq!(c.class_letter(), Some('C'));
        assert_eq!(
            c.describe(),
            "ISO 8608 class C, Gd(n0) = 2.56e-4 m³ at n0 = 0.1 cycle/m, w = 2, at 22.22 m/s \
             (80.0 km/h), cut-off 0.011 cycle/m: road velocity white, q = 1.12e-3 m²/s"
        );
        let g = Iso8608Road::custom(1e-4, 2.0, 10.0, 0.0).unwrap();
        assert_eq!(g.name(), "iso8608");
        assert!(g.describe().starts_with("ISO 8608 road, Gd(n0) = 1.00e-4 m³"), "{}", g.describe());
        assert!(g.describe().contains("no cut-off"));
        assert!(c.physical());
        assert_eq!(c.reference_psd(1e-3), 1.0);
    }
}
