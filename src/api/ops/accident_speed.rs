//! `/accident-speed`: the accident vehicle speed of one gust (docs/model.md §1).

use serde::Serialize;

use super::{check_bisect, gust};
use crate::api::budget::{self, Plan, admit};
use crate::api::error::{ApiError, Dimension};
use crate::api::limits::Context;
use crate::api::operation::Operation;
use crate::api::render::Renderers;
use crate::api::request::AccidentSpeedRequest;
use crate::api::resolve::{self, GridBlock, ModelSetup, SearchSetup, check_run_length};
use crate::api::response::{AccidentSpeedResponse, SearchReport};
use crate::model::accident::accident_speed;
use crate::model::aero;
use crate::model::cost::Work;
use crate::model::simulate::Cancel;

/// A validated `accident-speed` request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccidentSpeedPlan {
    pub setup: ModelSetup,
    pub gust_speed_ms: f64,
    pub search: SearchSetup,
}

/// Validates an `accident-speed` request.
pub fn plan_accident_speed(req: &AccidentSpeedRequest, ctx: &Context) -> Result<AccidentSpeedPlan, ApiError> {
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let limits = &ctx.limits;
    let gust_speed_ms = gust("gust_speed_ms", req.gust_speed_ms)?;
    let search = resolve::search(&req.search, GridBlock::Search, limits)?;
    check_bisect(&setup, &search, "search.method")?;
    check_run_length(&setup, search.min_speed_kmh, "search.min_speed_kmh", limits)?;
    admit(
        AccidentSpeedPlan {
            setup,
            gust_speed_ms,
            search,
        },
        limits,
    )
}

/// Runs an `accident-speed` plan.
pub fn run_accident_speed(plan: &AccidentSpeedPlan, cancel: &Cancel) -> Result<AccidentSpeedResponse, ApiError> {
    let model = plan.setup.build()?.with_cancel(cancel.clone());
    let a = accident_speed(&model, plan.gust_speed_ms, &plan.search.grid(), plan.search.method)?;
    Ok(AccidentSpeedResponse {
        gust_speed_ms: plan.gust_speed_ms,
        accident_speed_kmh: a.accident_speed_kmh,
        accident_type: a.accident_type,
        accident_time_s: a.accident_time_s,
        last_safe_speed_kmh: a.last_safe_speed_kmh,
        mirrored_yaw_below_kmh: aero::mirrored_yaw_below_kmh(plan.gust_speed_ms, plan.setup.gust.direction_deg),
        search: SearchReport {
            requested: plan.search,
            method_used: a.method,
            evaluations: a.evaluations,
        },
        model: plan.setup.clone(),
    })
}

/// `/accident-speed` as an [`Operation`].
pub struct AccidentSpeed;

impl Operation for AccidentSpeed {
    const NAME: &'static str = "accident-speed";
    const ABOUT: &'static str = "The accident vehicle speed of one gust speed.";
    const LABEL: &'static str = "accident_speed";
    const CACHED: bool = true;
    type Request = crate::api::request::AccidentSpeedRequest;
    type Plan = crate::api::ops::AccidentSpeedPlan;
    type Answer = crate::api::response::AccidentSpeedResponse;

    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError> {
        plan_accident_speed(request, ctx)
    }

    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError> {
        run_accident_speed(plan, cancel)
    }

    fn renderers() -> Option<Renderers<Self::Answer>> {
        None
    }
}

impl Plan for AccidentSpeedPlan {
    fn work(&self) -> Work {
        budget::road(&self.setup) + budget::search(&self.setup, &self.search)
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![("search.count", budget::grid_speeds(&self.search))];
        d.extend(budget::run_dimensions(&self.setup));
        d.push(("road.points", self.setup.road.points as f64));
        d
    }
}
