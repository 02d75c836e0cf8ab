//! The three operations, each split into a validation that yields a plan and a run of the plan.
//!
//! A plan is fully resolved (every default filled in), so its canonical JSON
//! ([`crate::api::budget::Plan::canonical_key`]) identifies the answer: the service caches on it.
//!
//! One file per operation; this module holds what they share.

mod accident_speed;
mod simulate;
mod sweep;

pub use accident_speed::{AccidentSpeed, AccidentSpeedPlan, plan_accident_speed, run_accident_speed};
pub use simulate::{Simulate, SimulatePlan, plan_simulate, run_simulate};
pub use sweep::{Sweep, SweepPlan, plan_sweep, run_sweep};

use super::error::FieldError;
use super::resolve::{ModelSetup, SearchSetup};
use super::rules;

/// Checks a gust speed (m/s) named `field`.
pub(crate) fn gust(field: &str, value: f64) -> Result<f64, FieldError> {
    const _: () = assert!(rules::GUST_SPEED_MS.is_fixed());
    rules::GUST_SPEED_MS.check_fixed(field, value)
}

/// Refuses a bisection on a rough road ([`crate::model::accident::SearchMethod::suits`]), before
/// anything runs.
pub(crate) fn check_bisect(setup: &ModelSetup, search: &SearchSetup, field: &str) -> Result<(), FieldError> {
    if !search.method.suits(setup.road.is_rough()) {
        return Err(FieldError::new(
            field,
            "bisect is valid only on a smooth road: on a rough road the outcome is not monotonic in speed and a bisection can skip the lowest accident speed",
            Some("climb or auto on a rough road".into()),
        ));
    }
    Ok(())
}
