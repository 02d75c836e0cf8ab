//! The cost budget: every plan's worst-case work ([`crate::model::cost`]), and the refusal of a
//! request whose work exceeds `limits.max_steps_per_request` or
//! `limits.max_road_points_per_request` before it runs (issue 11).
//!
//! Each operation's work is composed here from the model's procedure costs, next to the
//! request fields that make it large, so that a refusal names what to change.

use super::decision::{AccidentProbabilityPlan, CharacteristicWindPlan, CrossingProbabilityPlan, SpeedLimitsPlan};
use super::error::{ApiError, OverBudget};
use super::ops::{AccidentSpeedPlan, Plan, SimulatePlan, SweepPlan};
use super::resolve::{Limits, ModelSetup, SearchSetup};
use crate::model::cost::{self, Budget, Work};
use crate::model::crossing::{self, Sampling};
use crate::model::worst_case;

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

/// Refuses a size over a cost bound other than the step and road-point budget, with the
/// budget's problem type ([`OverBudget::size`]): `needed` of `what` where the configuration's
/// `limit_name` allows `limit`; `dimensions` name the fields that make it large, the most
/// direct first.
pub fn within_bound(
    what: &'static str,
    limit_name: &'static str,
    limit: usize,
    needed: f64,
    dimensions: Vec<Dimension>,
) -> Result<(), ApiError> {
    if needed <= limit as f64 {
        return Ok(());
    }
    Err(ApiError::OverBudget(Box::new(OverBudget::size(
        what,
        limit_name,
        limit as f64,
        needed,
        dimensions,
    ))))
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

/// A request field and its value, as a dimension of a request's size.
pub type Dimension = (&'static str, f64);

fn window(setup: &ModelSetup) -> usize {
    setup.criteria.window_samples(setup.solver.dt_s)
}

/// The run-in of the model's runs (0 on a smooth road, where a run starts at the gust).
fn run_in_m(setup: &ModelSetup) -> f64 {
    if setup.road.roughness_coefficient_m3 > 0.0 {
        setup.road.run_in_m
    } else {
        0.0
    }
}

/// One road profile, or none on a smooth road.
fn road(setup: &ModelSetup) -> Work {
    if setup.road.roughness_coefficient_m3 > 0.0 {
        Work::road(setup.road.points as f64)
    } else {
        Work::default()
    }
}

/// One accident-speed search on the setup's road (its profile generated once).
fn search(setup: &ModelSetup, search: &SearchSetup) -> Work {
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
fn sampling(setup: &ModelSetup, sampling: &Sampling, speeds: &SearchSetup, cases: usize) -> Work {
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
fn run_dimensions(setup: &ModelSetup) -> [Dimension; 2] {
    [
        ("solver.dt_s", setup.solver.dt_s),
        ("criteria.window_s", setup.criteria.window_s),
    ]
}

fn grid_speeds(search: &SearchSetup) -> f64 {
    search.grid().len() as f64
}

impl Plan for SimulatePlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        road(s)
            + Work::steps(cost::run_steps(
                run_in_m(s),
                self.vehicle_speed_kmh,
                s.solver.dt_s,
                window(s),
            ))
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = run_dimensions(&self.setup).to_vec();
        d.extend([
            ("vehicle_speed_kmh", self.vehicle_speed_kmh),
            ("road.points", self.setup.road.points as f64),
        ]);
        d
    }
}

impl Plan for AccidentSpeedPlan {
    fn work(&self) -> Work {
        road(&self.setup) + search(&self.setup, &self.search)
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![("search.count", grid_speeds(&self.search))];
        d.extend(run_dimensions(&self.setup));
        d.push(("road.points", self.setup.road.points as f64));
        d
    }
}

impl Plan for SweepPlan {
    fn work(&self) -> Work {
        let rows_per_road = (self.gust_speeds_ms.len() * self.suspension_scales.len()) as f64;
        self.roads
            .iter()
            .map(|r| {
                let s = ModelSetup {
                    road: r.clone(),
                    ..self.setup.clone()
                };
                road(&s) + search(&s, &self.search).times(rows_per_road)
            })
            .sum()
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("gust_speeds_ms", self.gust_speeds_ms.len() as f64),
            ("road_classes", self.roads.len() as f64),
            ("suspension_scales", self.suspension_scales.len() as f64),
            ("search.count", grid_speeds(&self.search)),
        ];
        d.extend(run_dimensions(&self.setup));
        d
    }
}

impl Plan for CharacteristicWindPlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        let evaluations = cost::critical_gust_evaluations(&self.gusts) as f64;
        let steps = self
            .vehicle_speeds_kmh
            .iter()
            .map(|&v| evaluations * cost::run_steps(run_in_m(s), v, s.solver.dt_s, window(s)))
            .sum();
        road(s) + Work::steps(steps)
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("vehicle_speeds_kmh", self.vehicle_speeds_kmh.len() as f64),
            ("gusts.resolution_ms", self.gusts.resolution_ms),
        ];
        d.extend(run_dimensions(&self.setup));
        d
    }
}

impl Plan for AccidentProbabilityPlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        // A smooth road is one road whatever the seeds (the run is made once).
        let roads = if s.road.roughness_coefficient_m3 > 0.0 {
            self.seeds as f64
        } else {
            1.0
        };
        let mut per_road = search(s, &self.search);
        if self.outcomes_at_each_speed {
            let every = SearchSetup {
                method: crate::model::accident::SearchMethod::Climb,
                ..self.search
            };
            per_road += search(s, &every);
        }
        (road(s) + per_road).times(roads)
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("seeds", self.seeds as f64),
            ("search.count", grid_speeds(&self.search)),
        ];
        d.extend(run_dimensions(&self.setup));
        d.push(("road.points", self.setup.road.points as f64));
        d
    }
}

impl Plan for CrossingProbabilityPlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        if s.road.roughness_coefficient_m3 > 0.0 {
            sampling(s, &self.sampling, &self.speeds, 1)
        } else {
            // A smooth road: one run per grid speed.
            let every = SearchSetup {
                method: crate::model::accident::SearchMethod::Climb,
                ..self.speeds
            };
            search(s, &every)
        }
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("sampling.max_entries", self.sampling.max_entries as f64),
            ("speeds.count", grid_speeds(&self.speeds)),
        ];
        d.extend(run_dimensions(&self.setup));
        d.push(("road.points", self.setup.road.points as f64));
        d
    }
    fn metered(&self) -> bool {
        self.setup.road.roughness_coefficient_m3 > 0.0 && self.sampling.sequential
    }
}

impl SpeedLimitsPlan {
    /// The worst-case work of the advisory with its traffic directions the ranges `directions`
    /// (as [`super::decision::run_over_directions`] takes them): every band and range a cell
    /// searched on the smooth road ([`worst_case::worst_case_runs`] runs of one window each);
    /// on a rough road, also the probability at each cell's [`worst_case::rough_cases`], on
    /// roads one seed makes for every class.
    pub fn work_over(&self, directions: &[[f64; 2]]) -> Work {
        let first = &self.classes[0].1;
        let classes = self.classes.len() as f64;
        let grid = self.search.grid();
        let search_runs = cost::search_evaluations(grid.len(), self.search.method, false);
        let cells = self.cells(directions, first.gust.model());
        let runs: usize = cells
            .iter()
            .map(|c| worst_case::worst_case_runs(c, &self.resolution, grid.len(), search_runs))
            .sum();
        let scan =
            Work::steps(runs as f64 * cost::run_steps(0.0, grid.min_speed_kmh, first.solver.dt_s, window(first)));
        if first.road.roughness_coefficient_m3 > 0.0 {
            // A gust toward −β is the mirror image of one toward β (every class of the fleet is
            // symmetric): the search and the sampler run a cell and its mirror image once.
            let mut distinct: Vec<worst_case::Cell> = Vec::new();
            for cell in &cells {
                let (folded, _) = worst_case::mirrored(cell, true);
                if !distinct.contains(&folded) {
                    distinct.push(folded);
                }
            }
            let cases: usize = distinct.iter().map(worst_case::rough_case_count).sum();
            (scan + sampling(first, &self.sampling, &self.search, cases)).times(classes)
        } else {
            scan.times(classes)
        }
    }
}

impl Plan for SpeedLimitsPlan {
    fn work(&self) -> Work {
        self.work_over(&self.traffic_directions())
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("gust_ladder", self.readings.len() as f64),
            ("vehicle_classes", self.classes.len() as f64),
            ("sampling.max_entries", self.sampling.max_entries as f64),
            ("search.count", grid_speeds(&self.search)),
        ];
        d.extend(run_dimensions(&self.classes[0].1));
        d
    }
    fn metered(&self) -> bool {
        self.classes[0].1.road.roughness_coefficient_m3 > 0.0 && self.sampling.sequential
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::Context;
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
