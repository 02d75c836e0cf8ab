//! `/characteristic-wind`: the lowest gust with an accident at each vehicle speed
//! ([`crate::model::risk`]).

use serde::Serialize;

use crate::api::budget::{self, Plan, admit};
use crate::api::error::{ApiError, Dimension};
use crate::api::limits::Context;
use crate::api::operation::Operation;
use crate::api::render::Renderers;
use crate::api::request::CharacteristicWindRequest;
use crate::api::resolve::{ModelSetup, check_run_length};
use crate::api::response::CharacteristicWindResponse;
use crate::api::rules;
use crate::model::cost::{self, Work};
use crate::model::risk::{self, GustGrid};
use crate::model::simulate::Cancel;

/// A validated characteristic-wind request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CharacteristicWindPlan {
    pub setup: ModelSetup,
    pub vehicle_speeds_kmh: Vec<f64>,
    pub gusts: GustGrid,
}

/// Validates a characteristic-wind request.
pub fn plan_characteristic_wind(
    req: &CharacteristicWindRequest,
    ctx: &Context,
) -> Result<CharacteristicWindPlan, ApiError> {
    let limits = &ctx.limits;
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let speeds = req
        .vehicle_speeds_kmh
        .clone()
        .unwrap_or_else(|| (1..=15).map(|k| 10.0 * k as f64).collect());
    rules::VEHICLE_SPEEDS.check(speeds.len(), limits)?;
    for (i, v) in speeds.iter().enumerate() {
        let field = format!("vehicle_speeds_kmh[{i}]");
        rules::VEHICLE_SPEED_KMH.check_as(&field, *v, limits)?;
        check_run_length(&setup, *v, "vehicle_speeds_kmh", limits)?;
    }
    let b = &req.gusts;
    let min_ms = rules::GUSTS_MIN_MS.resolve(b.min_ms, limits)?;
    let gusts = GustGrid {
        min_ms,
        max_ms: min_ms + rules::GUSTS_SPAN_MS.resolve(b.span_ms, limits)?,
        resolution_ms: rules::GUSTS_RESOLUTION_MS.resolve(b.resolution_ms, limits)?,
        coarse_step_ms: rules::GUSTS_COARSE_STEP_MS.resolve(b.coarse_step_ms, limits)?,
    };
    admit(
        CharacteristicWindPlan {
            setup,
            vehicle_speeds_kmh: speeds,
            gusts,
        },
        limits,
    )
}

/// Runs a characteristic-wind plan.
pub fn run_characteristic_wind(
    plan: &CharacteristicWindPlan,
    cancel: &Cancel,
) -> Result<CharacteristicWindResponse, ApiError> {
    let model = plan.setup.build()?.with_cancel(cancel.clone());
    let curve = risk::characteristic_wind(&model, &plan.vehicle_speeds_kmh, &plan.gusts)?;
    Ok(CharacteristicWindResponse {
        gusts: plan.gusts,
        curve,
        model: plan.setup.clone(),
    })
}

/// `/characteristic-wind` as an [`Operation`].
pub struct CharacteristicWind;

impl Operation for CharacteristicWind {
    const NAME: &'static str = "characteristic-wind";
    const ABOUT: &'static str =
        "The characteristic wind curve: the lowest gust with an accident at each vehicle speed.";
    const LABEL: &'static str = "characteristic_wind";
    const CACHED: bool = true;
    type Request = crate::api::request::CharacteristicWindRequest;
    type Plan = crate::api::decision::CharacteristicWindPlan;
    type Answer = crate::api::response::CharacteristicWindResponse;

    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError> {
        plan_characteristic_wind(request, ctx)
    }

    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError> {
        run_characteristic_wind(plan, cancel)
    }

    fn renderers() -> Option<Renderers<Self::Answer>> {
        Some(Renderers {
            svg: crate::api::render::characteristic_wind_svg,
            csv: crate::api::render::characteristic_wind_csv,
        })
    }
}

impl Plan for CharacteristicWindPlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        let evaluations = cost::critical_gust_evaluations(&self.gusts) as f64;
        let steps = self
            .vehicle_speeds_kmh
            .iter()
            .map(|&v| evaluations * cost::run_steps(budget::run_in_m(s), v, s.solver.dt_s, budget::window(s)))
            .sum();
        budget::road(s) + Work::steps(steps)
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("vehicle_speeds_kmh", self.vehicle_speeds_kmh.len() as f64),
            ("gusts.resolution_ms", self.gusts.resolution_ms),
        ];
        d.extend(budget::run_dimensions(&self.setup));
        d
    }
}
