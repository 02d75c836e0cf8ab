//! Request parsing and validation on arbitrary bytes: every body is parsed and validated or
//! refused with a field error, never a panic; a body that validates has a canonical key that a
//! re-parse of its own canonical form reproduces.
#![no_main]

use gustlimit::api::error::parse;
use gustlimit::api::ops::{self, Plan};
use gustlimit::api::request::{
    AccidentProbabilityRequest, AccidentSpeedRequest, CharacteristicWindRequest, SimulateRequest, SpeedLimitsRequest,
    SweepRequest,
};
use gustlimit::api::{decision, Context};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = Context::default();
    if let Ok(req) = parse::<AccidentSpeedRequest>(data) {
        if let Ok(plan) = ops::plan_accident_speed(&req, &limits) {
            // Validation is idempotent: the request re-serialised validates to the same plan.
            let again: AccidentSpeedRequest = parse(&serde_json::to_vec(&req).unwrap()).expect("re-parse");
            let plan2 = ops::plan_accident_speed(&again, &limits).expect("re-validate");
            assert_eq!(plan.canonical_key(), plan2.canonical_key());
        }
    }
    if let Ok(req) = parse::<SimulateRequest>(data) {
        let _ = ops::plan_simulate(&req, &limits);
    }
    if let Ok(req) = parse::<SweepRequest>(data) {
        let _ = ops::plan_sweep(&req, &limits);
    }
    if let Ok(req) = parse::<AccidentProbabilityRequest>(data) {
        let _ = decision::plan_accident_probability(&req, &limits);
    }
    if let Ok(req) = parse::<CharacteristicWindRequest>(data) {
        let _ = decision::plan_characteristic_wind(&req, &limits);
    }
    if let Ok(req) = parse::<SpeedLimitsRequest>(data) {
        let _ = decision::plan_speed_limits(&req, &limits);
    }
});
