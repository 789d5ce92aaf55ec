//! The damper laws, one file each.

mod active_lqr;
mod add;
mod clipped_lqr;
mod groundhook;
mod hybrid;
mod onoff;
mod passive;
mod skyhook;

pub use active_lqr::ActiveLqr;
pub use add::Add;
pub use clipped_lqr::ClippedLqr;
pub use groundhook::Groundhook;
pub use hybrid::Hybrid;
pub use onoff::{GroundhookOnOff, SkyhookOnOff};
pub use passive::Passive;
pub use skyhook::Skyhook;

#[cfg(test)]
pub(crate) fn study_coefficients() -> crate::Coefficients {
    crate::Coefficients::new(1000.0, crate::Bounds::default())
}
