//! The planner: the road's family asked **once** for the cell estimator that runs it
//! (rustfft's shape: plan once, then run). Every part of the engine that depends on the
//! kind of estimation — a map's validation, rounding, memory and jobs
//! ([`crate::map`]), time-domain estimates at points ([`crate::simulate`]), the
//! refinement and the fronts ([`crate::refine`], [`crate::pareto`], [`crate::bounds`]),
//! precision classes ([`crate::precision`]), exact values ([`crate::exact`], told the
//! estimator's family or outputs by their caller) — asks the estimator it gives, never the
//! road. *Only the planner asks a road's family*: nowhere else is `RoadModel::physical`
//! called (`.ci/run` checks it).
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
    /// The planner of `road`: its family, asked once (the one place that reads the
    /// road's kind).
    pub fn new(road: &dyn RoadModel) -> Self {
        Self { family: family_of(road) }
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

/// The family of `road`'s objectives: the planner's one question to the road.
fn family_of(road: &dyn RoadModel) -> Family {
    if road.physical() { Family::Physical } else { Family::Study }
}

#[cfg(test)]
mod tests {
    use ridemap_roads::{Iso8608Road, RoadModel, WhiteRoad};

    use super::*;
    use crate::spec::SpectralSpec;

    /// The white road gets the spectral estimator and a physical road the time-domain one,
    /// each with its settings' checks and its tables' heading.
    #[test]
    fn the_family_picks_the_estimator_and_its_checks() {
        let white = WhiteRoad::new(0.01).unwrap();
        let iso = Iso8608Road::class('C', 80.0 / 3.6, 0.011).unwrap();
        let (w, p) = (Planner::new(&white).estimator(), Planner::new(&iso).estimator());
        assert_eq!((w.pair().0.name, p.pair().0.name), ("rms_h1", "acc_w_rms"));
        assert_eq!((w.family(), p.family()), (Family::Study, Family::Physical));
        let given = [("cutoff", "0.02".to_string()), ("gd0", "1e-4".to_string())];
        let e = w.check_applies(&given, "white", " (a note)").unwrap_err().to_string();
        assert!(e.contains("`cutoff`") && e.contains("0.02"), "{e}");
        assert!(
            e.contains(
                "applies to a physical road only (road = white): choose one such as \
                 --road iso8608:C (a note)"
            ),
            "{e}"
        );
        assert!(w.check_applies(&[], "white", "").is_ok());
        assert!(p.check_applies(&given, "iso8608:C", "").is_ok());
        // The records' step: the spectral band's up to 0.02 s, the Wk filter's to 2.5e-3 s.
        let spectral = SpectralSpec::default();
        assert!(w.check_dt(0.01, &spectral).is_ok());
        assert!(p.check_dt(0.01, &spectral).unwrap_err().to_string().contains("`dt`"));
        assert!(p.check_dt(1e-3, &spectral).is_ok());
        let road = format!("Road: {}.\n", iso.describe());
        assert!(p.heading(&iso, true).starts_with(&road), "{}", p.heading(&iso, true));
        assert!(p.heading(&iso, false).contains("SI units, ± one standard error"));
        assert!(w.heading(&white, true).starts_with("Exact (state space + Lyapunov)"));
        assert!(w.heading(&white, false).contains("per unit one-sided road PSD"));
    }
}
