//! The cost budget: a plan's worst-case work ([`crate::model::cost`]), and the refusal of a
//! request whose work exceeds `limits.max_steps_per_request` or
//! `limits.max_road_points_per_request` before it runs.
//!
//! Each operation states its work in its own file (its `impl Plan`), composed from the
//! procedure costs here, next to the request fields that make it large, so that a refusal
//! names what to change.

use serde::Serialize;

use super::error::{ApiError, Dimension, OverBudget, within_bound};
use super::limits::Limits;
use super::resolve::{ModelSetup, SearchSetup};
use crate::model::cost::{self, Budget, Work};
use crate::model::crossing::{self, Sampling};

/// A validated request: what runs and what identifies its answer.
pub trait Plan: Serialize {
    /// The canonical form of every input that changes the answer.
    fn canonical_key(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The worst-case work of running the plan ([`crate::model::cost`]; each operation's in
    /// its own file).
    fn work(&self) -> crate::model::cost::Work;

    /// The request fields that make the work large, with their values, the most direct first.
    fn large_by(&self) -> Vec<Dimension>;

    /// Whether the plan's run does far less than its worst case as a rule: a sampler that
    /// stops each speed at its verdict. Such a plan is not refused for its worst-case steps;
    /// its run is held to the budget instead ([`admit`]).
    fn metered(&self) -> bool {
        false
    }
}

/// The budget of the configured limits.
pub fn budget(limits: &Limits) -> Budget {
    Budget {
        max_steps: limits.max_steps_per_request,
        max_road_points: limits.max_road_points_per_request,
    }
}

/// `plan` if its worst-case work is within the budget, else the refusal naming the fields
/// that make it large.
///
/// A [`Plan::metered`] plan (sequential sampling) is admitted whatever its worst-case steps:
/// its sampler stops each speed at its verdict, so it does far less as a rule (the README's
/// worked example at 2,000 entries takes less than a tenth of its worst case), and its run is held
/// to the budget instead ([`allowance`], [`spent`]). Its road points are checked as any plan's.
pub fn admit<P: Plan>(plan: P, limits: &Limits) -> Result<P, ApiError> {
    let mut work = plan.work();
    if plan.metered() {
        work.steps = work.steps.min(limits.max_steps_per_request);
    }
    match budget(limits).exceeded_by(&work) {
        None => Ok(plan),
        Some(exceeded) => Err(ApiError::OverBudget(Box::new(OverBudget::new(
            exceeded,
            work,
            budget(limits),
            plan.large_by(),
        )))),
    }
}

/// The weight the solver pool gives a run of `plan`, in integration steps: its worst case, or
/// the budget a [`Plan::metered`] plan is held to if that is smaller.
pub fn allowance<P: Plan>(plan: &P, limits: &Limits) -> f64 {
    plan.work().steps.min(limits.max_steps_per_request)
}

/// The refusal of a metered run stopped after `taken` steps, past its budget.
pub fn spent<P: Plan>(plan: &P, limits: &Limits, taken: u64) -> ApiError {
    ApiError::OverBudget(Box::new(OverBudget {
        stopped: true,
        ..OverBudget::size(
            "integration steps",
            "limits.max_steps_per_request",
            limits.max_steps_per_request,
            taken as f64,
            plan.large_by(),
        )
    }))
}

/// Refuses more than `limits.max_runs_per_request` runs (a cost bound: the budget's refusal).
pub fn runs_per_request(runs: usize, limits: &Limits, dimensions: Vec<(&'static str, f64)>) -> Result<(), ApiError> {
    within_bound(
        "runs",
        "limits.max_runs_per_request",
        limits.max_runs_per_request,
        runs as f64,
        dimensions,
    )
}

/// The samples of one accident window.
pub fn window(setup: &ModelSetup) -> usize {
    setup.criteria.window_samples(setup.solver.dt_s)
}

/// The run-in of the model's runs (0 on a smooth road, where a run starts at the gust).
pub fn run_in_m(setup: &ModelSetup) -> f64 {
    if setup.road.is_rough() {
        setup.road.run_in_m
    } else {
        0.0
    }
}

/// One road profile, or none on a smooth road.
pub fn road(setup: &ModelSetup) -> Work {
    if setup.road.is_rough() {
        Work::road(setup.road.points as f64)
    } else {
        Work::default()
    }
}

/// One accident-speed search on the setup's road (its profile generated once).
pub fn search(setup: &ModelSetup, search: &SearchSetup) -> Work {
    Work::steps(cost::search_steps(
        &search.grid(),
        search.method,
        run_in_m(setup),
        setup.solver.dt_s,
        window(setup),
    ))
}

/// Sampling gust entries at every grid speed for `cases` distinct gusts, its roads included
/// (roads are shared between speeds: the most any speed needs).
pub fn sampling(setup: &ModelSetup, sampling: &Sampling, speeds: &SearchSetup, cases: usize) -> Work {
    let r = &setup.road;
    // Entries stop where the road would repeat (`Model::last_entry_sample`): the front tyres
    // at a window's end within one period of the rear ones at the start.
    let p = &setup.vehicle.parameters;
    let usable_m = r.length_m - r.run_in_m - (p.front_axle_to_cg_m + p.rear_axle_to_cg_m);
    let (dt_s, window) = (setup.solver.dt_s, window(setup));
    let grid = speeds.grid();
    let speeds = (0..grid.len()).map(|k| grid.speed_kmh(k));
    let steps = speeds
        .clone()
        .map(|v| crossing::worst_case_steps(sampling, v, cases, r.run_in_m, usable_m, window, dt_s))
        .sum();
    let roads = speeds
        .map(|v| crossing::worst_case_roads(sampling, v, usable_m, window, dt_s))
        .fold(0.0, f64::max);
    Work::steps(steps) + Work::road(roads * r.points as f64)
}

/// The dimensions every run shares: the time step and the window.
pub fn run_dimensions(setup: &ModelSetup) -> [Dimension; 2] {
    [
        ("solver.dt_s", setup.solver.dt_s),
        ("criteria.window_s", setup.criteria.window_s),
    ]
}

/// The speeds on a search grid, as a dimension of a request's size.
pub fn grid_speeds(search: &SearchSetup) -> f64 {
    search.grid().len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::Context;
    use crate::api::ops::AccidentSpeedPlan;
    use crate::api::request::AccidentSpeedRequest;

    fn plan(json: &str) -> AccidentSpeedPlan {
        let req: AccidentSpeedRequest = serde_json::from_str(json).unwrap();
        crate::api::ops::plan_accident_speed(&req, &Context::default()).unwrap()
    }

    #[test]
    fn a_smooth_bisection_costs_its_evaluations_times_one_window() {
        // 10–150 km/h by 1: 141 speeds, ⌈log₂ 141⌉ + 2 = 10 evaluations of a 3 s window at 5 ms.
        let p = plan(
            r#"{"gust_speed_ms": 20, "criteria": {"window_s": 3}, "solver": {"dt_s": 0.005},
                "search": {"min_speed_kmh": 10, "step_kmh": 1, "count": 141, "method": "bisect"}}"#,
        );
        assert_eq!(p.work(), Work::steps(10.0 * 600.0));
    }

    #[test]
    fn a_request_over_budget_is_refused_naming_its_dimensions() {
        let p = plan(r#"{"gust_speed_ms": 20, "search": {"method": "climb", "step_kmh": 0.1}}"#);
        let limits = Limits {
            max_steps_per_request: p.work().steps - 1.0,
            ..Limits::default()
        };
        match admit(p.clone(), &limits) {
            Err(ApiError::OverBudget(o)) => {
                assert_eq!(o.field(), "search.count");
                assert_eq!(o.needed, p.work().steps);
            }
            other => panic!("{other:?}"),
        }
        let limits = Limits {
            max_steps_per_request: p.work().steps,
            ..Limits::default()
        };
        assert!(admit(p, &limits).is_ok(), "at the budget exactly it is admitted");
    }
}
