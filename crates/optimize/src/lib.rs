//! Grids over (k_s, c_s), the search for a map's optimum, and a derivative-free
//! continuous optimiser (Nelder–Mead in a box, batched: [`NelderMead`]).
//!
//! # Conventions
//! - Axes are log-spaced: point `i` of `n` over `[lo, hi]` is `lo · (hi/lo)^(i/(n−1))`.
//! - A map is stored row-major with `k_s` as the slow index: cell `(i, j)` is
//!   `(k_s[i], c_s[j])` at index `i · n_c + j`.
//! - Optima are minima; cells whose value is not finite are never chosen.
//!
//! The crate knows nothing about suspensions beyond the two axis names.

use thiserror::Error;

mod nelder_mead;

pub use nelder_mead::{BatchProblem, NelderMead, NmInfo, Termination};

/// Why a grid or a search is invalid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GridError {
    /// An axis setting is out of range.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    InvalidAxis {
        /// The setting's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A map's length does not match its grid.
    #[error("map has {got} values but the grid has {want} cells")]
    Shape {
        /// Values given.
        got: usize,
        /// Cells in the grid.
        want: usize,
    },
}

/// A log-spaced axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogAxis {
    lo: f64,
    hi: f64,
    n: usize,
}

impl LogAxis {
    /// `n ≥ 2` points from `lo` to `hi`, `0 < lo < hi`.
    ///
    /// # Errors
    /// [`GridError::InvalidAxis`] naming `lo`, `hi` or `points`.
    pub fn new(lo: f64, hi: f64, n: usize) -> Result<Self, GridError> {
        if !(lo.is_finite() && lo > 0.0) {
            return Err(GridError::InvalidAxis {
                field: "lo",
                value: lo,
                allowed: "finite and > 0",
            });
        }
        if !(hi.is_finite() && hi > lo) {
            return Err(GridError::InvalidAxis {
                field: "hi",
                value: hi,
                allowed: "finite and > lo",
            });
        }
        if n < 2 {
            return Err(GridError::InvalidAxis {
                field: "points",
                value: n as f64,
                allowed: "≥ 2",
            });
        }
        Ok(Self { lo, hi, n })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: an axis has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Point `i`.
    pub fn at(&self, i: usize) -> f64 {
        if i + 1 == self.n {
            return self.hi;
        }
        self.lo * (self.hi / self.lo).powf(i as f64 / (self.n - 1) as f64)
    }

    /// All points.
    pub fn values(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.at(i)).collect()
    }
}

/// A (k_s, c_s) grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Stiffness axis, N/m.
    pub ks: LogAxis,
    /// Damping axis, N·s/m.
    pub cs: LogAxis,
}

/// Where a map is smallest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optimum {
    /// Index into the map.
    pub index: usize,
    /// Stiffness there, N/m.
    pub ks: f64,
    /// Damping there, N·s/m.
    pub cs: f64,
    /// The map's value there.
    pub value: f64,
}

impl Grid {
    /// The cells in map order, `(k_s, c_s)`.
    pub fn cells(&self) -> Vec<(f64, f64)> {
        let (k, c) = (self.ks.values(), self.cs.values());
        k.iter().flat_map(|&ks| c.iter().map(move |&cs| (ks, cs))).collect()
    }

    /// The minimum of `map` over the grid; the first cell wins a tie.
    ///
    /// # Errors
    /// [`GridError::Shape`] if `map` does not have one value per cell. Returns `Ok(None)`
    /// when no value is finite.
    pub fn argmin(&self, map: &[f64]) -> Result<Option<Optimum>, GridError> {
        self.argmin_where(map, |_| true)
    }

    /// The minimum of `map` over the cells `feasible(index)` admits (a constrained
    /// optimum); the first cell wins a tie.
    ///
    /// # Errors
    /// [`GridError::Shape`] if `map` does not have one value per cell. Returns `Ok(None)`
    /// when no admitted value is finite.
    pub fn argmin_where(
        &self,
        map: &[f64],
        feasible: impl Fn(usize) -> bool,
    ) -> Result<Option<Optimum>, GridError> {
        let want = self.ks.len() * self.cs.len();
        if map.len() != want {
            return Err(GridError::Shape { got: map.len(), want });
        }
        let best = map
            .iter()
            .enumerate()
            .filter(|&(i, v)| v.is_finite() && feasible(i))
            .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(&b.0)));
        Ok(best.map(|(index, &value)| {
            let (i, j) = (index / self.cs.len(), index % self.cs.len());
            Optimum { index, ks: self.ks.at(i), cs: self.cs.at(j), value }
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_axis_hits_the_decades() {
        let a = LogAxis::new(1e2, 1e5, 4).unwrap();
        let v = a.values();
        for (got, want) in v.iter().zip([1e2, 1e3, 1e4, 1e5]) {
            assert!((got / want - 1.0).abs() < 1e-14);
        }
        assert!(LogAxis::new(0.0, 1.0, 3).unwrap_err().to_string().contains("`lo` = 0"));
        assert!(LogAxis::new(1.0, 1.0, 3).unwrap_err().to_string().contains("`hi` = 1"));
    }

    /// A bowl (ln k − 1)² + (ln c − 2)² sampled on the grid is smallest at the cell nearest
    /// to (e, e²); NaN cells are skipped.
    #[test]
    fn argmin_finds_the_bowl() {
        let g = Grid {
            ks: LogAxis::new(1.0, 10.0, 11).unwrap(),
            cs: LogAxis::new(1.0, 20.0, 21).unwrap(),
        };
        let mut map: Vec<f64> = g
            .cells()
            .iter()
            .map(|&(k, c)| (k.ln() - 1.0).powi(2) + (c.ln() - 2.0).powi(2))
            .collect();
        map[0] = f64::NAN;
        let o = g.argmin(&map).unwrap().unwrap();
        let nearest = |axis: &LogAxis, t: f64| {
            axis.values()
                .into_iter()
                .min_by(|a, b| (a.ln() - t).abs().total_cmp(&(b.ln() - t).abs()))
                .unwrap()
        };
        assert_eq!(o.ks, nearest(&g.ks, 1.0));
        assert_eq!(o.cs, nearest(&g.cs, 2.0));
        assert!(g.argmin(&[1.0]).is_err());
        // Only cells with k ≥ 5 admitted: the minimum moves to the k = 5 edge (the bowl's
        // axis is separable), at the same c.
        let c = g.argmin_where(&map, |i| g.cells()[i].0 >= 5.0 - 1e-12).unwrap().unwrap();
        assert_eq!(
            (c.ks, c.cs),
            (g.ks.values()[g.ks.values().iter().position(|&k| k >= 5.0 - 1e-12).unwrap()], o.cs)
        );
        assert_eq!(g.argmin_where(&map, |_| false).unwrap(), None);
    }
}
