//! The planner: the road's family asked **once** for the cell estimator that runs it
//! (rustfft's shape: plan once, then run). Every part of the engine that depends on the
//! kind of estimation — a map's validation, rounding, memory and jobs
//! ([`crate::map`]), time-domain estimates at points ([`crate::simulate`]), the
//! refinement and the fronts ([`crate::refine`], [`crate::pareto`], [`crate::bounds`]),
//! precision classes ([`crate::precision`]) — asks the estimator it gives, never the road.
//!
//! ```
//! use ridemap_engine::plan::Planner;
//! use ridemap_engine::spec::study_road;
//!
//! let road = study_road();
//! let estimator = Planner::new(&*road).estimator();
//! assert_eq!(estimator.objectives()[0].name, "rms_h1");
//! ```

use ridemap_roads::RoadModel;

use crate::cells::SpectralEstimator;
pub use crate::estimator::{CellEstimator, CellJob};
use crate::objectives::Family;
use crate::physical::PhysicalEstimator;

/// Picks a road's cell estimator: see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Planner {
    family: Family,
}

impl Planner {
    /// The planner of `road`: its family, asked once (the registry's choice of objective
    /// set, [`Family::of`], is the one place that reads the road's kind).
    pub fn new(road: &dyn RoadModel) -> Self {
        Self { family: Family::of(road) }
    }

    /// The estimator of the road's family: the white road's spectral one or the physical
    /// road's time-domain one.
    pub fn estimator(self) -> &'static dyn CellEstimator {
        match self.family {
            Family::Study => &SpectralEstimator,
            Family::Physical => &PhysicalEstimator,
        }
    }
}
