//! The exact values `simulate` gives beside its estimates, for the command line's
//! `ridemap simulate` and the Python package's `ridemap.simulate` alike.

use ridemap_engine::SimError;
use ridemap_engine::control::Control;
use ridemap_engine::exact::{ActiveSolution, PassiveSolution, active_lqr};
use ridemap_engine::model::{PeakSearch, QuarterCar};
use ridemap_engine::objectives::Objective;
use ridemap_engine::roads::RoadModel;

/// What is known exactly at one point for one law: every passive objective (Lyapunov, on
/// any road), and on a physical road the `active-lqr` car's time-domain objectives (its
/// closed loop is linear too). Other laws have none.
#[derive(Debug)]
pub struct Exact<'a> {
    passive: Option<PassiveSolution<'a>>,
    active: Option<ActiveSolution>,
}

impl<'a> Exact<'a> {
    /// `control`'s exact values for `car` on `road`, peaks found by `search`.
    ///
    /// # Errors
    /// The LQR design's Lyapunov solve failing on a physical road.
    pub fn new(
        control: Control,
        car: QuarterCar,
        road: &'a dyn RoadModel,
        search: &'a PeakSearch,
    ) -> Result<Self, SimError> {
        let passive =
            (control == Control::Passive).then(|| PassiveSolution::new(car, road, search));
        let active = (control == Control::ActiveLqr && road.physical())
            .then(|| active_lqr(&car, road))
            .transpose()?;
        Ok(Self { passive, active })
    }

    /// Whether the law has an exact value of `o` here (the passive car has every
    /// objective's, though [`Self::value`] may still leave one out).
    pub fn covers(&self, o: &Objective) -> bool {
        self.passive.is_some() || self.active_value(o).is_some()
    }

    /// The exact value of `o`, if known. A passive value outside the range where it is
    /// accurate is left out, not fatal: the simulation does not depend on it.
    pub fn value(&self, o: &Objective) -> Option<f64> {
        match &self.passive {
            Some(s) => s.value(o).ok(),
            None => self.active_value(o),
        }
    }

    fn active_value(&self, o: &Objective) -> Option<f64> {
        self.active.as_ref()?.value(o)
    }
}
