//! The decision-support operations: Monte Carlo over road seeds, the characteristic wind
//! curve, the accident probability per crossing and the speed-limit advisory, each a
//! validation that yields a plan and a run of it.
//!
//! The physics and the decision rules are in [`crate::model::risk`] and
//! [`crate::model::advisory`]; this module resolves requests into them.
//!
//! One file per operation; `roads` holds the road realisations two of them share.

mod accident_probability;
mod characteristic_wind;
mod crossing_probability;
mod exposure_evidence;
mod policy_audit;
mod roads;
mod speed_limits;

pub use accident_probability::{
    AccidentProbability, AccidentProbabilityPlan, plan_accident_probability, run_accident_probability,
};
pub use characteristic_wind::{
    CharacteristicWind, CharacteristicWindPlan, plan_characteristic_wind, run_characteristic_wind,
};
pub use crossing_probability::{
    CrossingProbability, CrossingProbabilityPlan, plan_crossing_probability, run_crossing_probability,
};
pub use exposure_evidence::{evidence_over, evidence_work};
pub use policy_audit::{CellAudit, EVERY_DIRECTION, accident_at, audit_policy, audit_work, lowest};
pub use speed_limits::{
    Assessment, SpeedLimits, SpeedLimitsPlan, assess_over_directions, plan_speed_limits, run_over_directions,
    run_speed_limits, validate_speed_limits,
};
