//! `/crossing-probability`: the accident probability per crossing at each grid speed
//! ([`crate::model::crossing`]).

use serde::Serialize;

use super::roads::Roads;
use crate::api::budget::{self, Plan, admit, runs_per_request};
use crate::api::error::{ApiError, Dimension};
use crate::api::limits::Context;
use crate::api::operation::Operation;
use crate::api::ops::gust;
use crate::api::render::Renderers;
use crate::api::request::{CrossingProbabilityRequest, SearchBlock};
use crate::api::resolve::{self, GridBlock, ModelSetup, SearchSetup, check_run_length};
use crate::api::response::{CrossingPoint, CrossingProbabilityResponse};
use crate::model::cost::Work;
use crate::model::crossing::{self, GustCase, Sampling};
use crate::model::simulate::Cancel;

/// A validated crossing-probability request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossingProbabilityPlan {
    pub setup: ModelSetup,
    pub gust_speed_ms: f64,
    pub sampling: Sampling,
    pub speeds: SearchSetup,
}

/// Validates a crossing-probability request.
pub fn plan_crossing_probability(
    req: &CrossingProbabilityRequest,
    ctx: &Context,
) -> Result<CrossingProbabilityPlan, ApiError> {
    let limits = &ctx.limits;
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let gust_speed_ms = gust("gust_speed_ms", req.gust_speed_ms)?;
    let sampling = resolve::sampling(
        &req.sampling,
        req.acceptable_probability,
        "acceptable_probability",
        limits,
    )?;
    let block = SearchBlock {
        min_speed_kmh: req.speeds.min_speed_kmh,
        step_kmh: req.speeds.step_kmh,
        count: req.speeds.count,
        method: None,
    };
    let speeds = resolve::search(&block, GridBlock::Speeds, limits)?;
    check_run_length(&setup, speeds.min_speed_kmh, "speeds.min_speed_kmh", limits)?;
    resolve::check_trajectory_length(&setup, &sampling, speeds.min_speed_kmh, "speeds.min_speed_kmh", limits)?;
    // The windows of a sampler that runs every entry are bounded here; a sequential one is
    // held to the step budget as it runs (`budget::admit`), and a smooth road runs one window
    // a speed.
    if setup.road.is_rough() && !sampling.sequential {
        runs_per_request(
            speeds.grid().len() * sampling.max_entries,
            limits,
            vec![
                ("sampling.max_entries", sampling.max_entries as f64),
                ("speeds.count", speeds.count as f64),
            ],
        )?;
    }
    admit(
        CrossingProbabilityPlan {
            setup,
            gust_speed_ms,
            sampling,
            speeds,
        },
        limits,
    )
}

/// Runs a crossing-probability plan: every grid speed in parallel.
pub fn run_crossing_probability(
    plan: &CrossingProbabilityPlan,
    cancel: &Cancel,
) -> Result<CrossingProbabilityResponse, ApiError> {
    let roads = Roads::new(&plan.setup);
    let grid = plan.speeds.grid();
    let case = GustCase {
        gust_ms: plan.gust_speed_ms,
        gust: plan.setup.gust.model(),
    };
    let estimates =
        crossing::probability_over_grid(&|r| roads.model(&plan.setup, r, cancel), &grid, case, &plan.sampling)?;
    let rule = crossing::safe_speed_of_curve(&estimates);
    Ok(CrossingProbabilityResponse {
        gust_speed_ms: plan.gust_speed_ms,
        sampling: plan.sampling,
        windows: estimates.iter().map(|e| e.entries).sum(),
        safe_speed_kmh: rule.0,
        binding_speed_kmh: rule.1,
        probability: estimates
            .into_iter()
            .map(|estimate| CrossingPoint {
                first_accident: roads.example(estimate.first_accident),
                estimate,
            })
            .collect(),
        speeds: plan.speeds,
        model: plan.setup.clone(),
    })
}

/// `/crossing-probability` as an [`Operation`].
pub struct CrossingProbability;

impl Operation for CrossingProbability {
    const NAME: &'static str = "crossing-probability";
    const ABOUT: &'static str = "The accident probability per crossing at each grid speed, with its 95 % interval.";
    const LABEL: &'static str = "crossing_probability";
    const CACHED: bool = true;
    type Request = crate::api::request::CrossingProbabilityRequest;
    type Plan = crate::api::decision::CrossingProbabilityPlan;
    type Answer = crate::api::response::CrossingProbabilityResponse;

    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError> {
        plan_crossing_probability(request, ctx)
    }

    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError> {
        run_crossing_probability(plan, cancel)
    }

    fn renderers() -> Option<Renderers<Self::Answer>> {
        Some(Renderers {
            svg: crate::api::render::crossing_probability_svg,
            csv: crate::api::render::crossing_probability_csv,
        })
    }
}

impl Plan for CrossingProbabilityPlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        if s.road.is_rough() {
            budget::sampling(s, &self.sampling, &self.speeds, 1)
        } else {
            // A smooth road: one run per grid speed.
            let every = SearchSetup {
                method: crate::model::accident::SearchMethod::Climb,
                ..self.speeds
            };
            budget::search(s, &every)
        }
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("sampling.max_entries", self.sampling.max_entries as f64),
            ("speeds.count", budget::grid_speeds(&self.speeds)),
        ];
        d.extend(budget::run_dimensions(&self.setup));
        d.push(("road.points", self.setup.road.points as f64));
        d
    }
    fn metered(&self) -> bool {
        self.setup.road.is_rough() && self.sampling.sequential
    }
}
