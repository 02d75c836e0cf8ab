//! `/simulate`: one run at one vehicle speed and gust speed, its time histories and summary.

use std::collections::BTreeMap;

use serde::Serialize;

use super::gust;
use crate::api::budget::{self, Plan, admit};
use crate::api::error::{ApiError, Dimension, within_bound};
use crate::api::limits::Context;
use crate::api::operation::Operation;
use crate::api::render::Renderers;
use crate::api::request::SimulateRequest;
use crate::api::resolve::{ModelSetup, check_run_length};
use crate::api::response::SimulateResponse;
use crate::api::rules;
use crate::model::cost::{self, Work};
use crate::model::simulate::{Cancel, Recording};
use crate::model::vehicle::contact_force_label;

/// A validated `simulate` request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulatePlan {
    pub setup: ModelSetup,
    pub vehicle_speed_kmh: f64,
    pub gust_speed_ms: f64,
    pub decimation: usize,
    pub include_run_in: bool,
}

/// Validates a `simulate` request.
pub fn plan_simulate(req: &SimulateRequest, ctx: &Context) -> Result<SimulatePlan, ApiError> {
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let limits = &ctx.limits;
    let vehicle_speed_kmh = rules::VEHICLE_SPEED_KMH.check(req.vehicle_speed_kmh, limits)?;
    let gust_speed_ms = gust("gust_speed_ms", req.gust_speed_ms)?;
    check_run_length(&setup, vehicle_speed_kmh, "vehicle_speed_kmh", limits)?;
    let decimation = rules::DECIMATION.resolve_count(req.output.decimation, limits)?;
    let include_run_in = req.output.include_run_in.unwrap_or(false);
    let window = setup.criteria.window_samples(setup.solver.dt_s);
    let run_in = if include_run_in && setup.road.is_rough() {
        (setup.road.run_in_m / (vehicle_speed_kmh / 3.6 * setup.solver.dt_s)).ceil() as usize
    } else {
        0
    };
    let samples = (run_in + window) / decimation + 2;
    within_bound(
        "samples in the answer",
        "limits.max_output_samples",
        limits.max_output_samples,
        samples as f64,
        vec![
            ("output.decimation", decimation as f64),
            ("criteria.window_s", setup.criteria.window_s),
            ("solver.dt_s", setup.solver.dt_s),
            ("output.include_run_in", f64::from(u8::from(include_run_in))),
        ],
    )?;
    admit(
        SimulatePlan {
            setup,
            vehicle_speed_kmh,
            gust_speed_ms,
            decimation,
            include_run_in,
        },
        limits,
    )
}

/// Runs a `simulate` plan.
pub fn run_simulate(plan: &SimulatePlan, cancel: &Cancel) -> Result<SimulateResponse, ApiError> {
    let model = plan.setup.build()?.with_cancel(cancel.clone());
    let sim = model.simulate(
        plan.vehicle_speed_kmh,
        plan.gust_speed_ms,
        Recording {
            decimation: plan.decimation,
            include_run_in: plan.include_run_in,
        },
    )?;
    let h = sim.histories;
    let mut series: BTreeMap<String, Vec<f64>> = h.dof_names.into_iter().zip(h.dofs).collect();
    for (i, f) in h.contact_forces_kn.into_iter().enumerate() {
        series.insert(contact_force_label(i), f);
    }
    Ok(SimulateResponse {
        vehicle_speed_kmh: plan.vehicle_speed_kmh,
        gust_speed_ms: plan.gust_speed_ms,
        time_s: h.time_s,
        series,
        static_contact_force_kn: model
            .system()
            .contacts
            .iter()
            .map(|c| c.static_load_n / 1000.0)
            .collect(),
        summary: sim.summary,
        model: plan.setup.clone(),
    })
}

/// `/simulate` as an [`Operation`].
pub struct Simulate;

impl Operation for Simulate {
    const NAME: &'static str = "simulate";
    const ABOUT: &'static str = "One run: time histories and summary (JSON request from FILE or standard input).";
    const LABEL: &'static str = "simulate";
    const CACHED: bool = false;
    type Request = crate::api::request::SimulateRequest;
    type Plan = crate::api::ops::SimulatePlan;
    type Answer = crate::api::response::SimulateResponse;

    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError> {
        plan_simulate(request, ctx)
    }

    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError> {
        run_simulate(plan, cancel)
    }

    fn renderers() -> Option<Renderers<Self::Answer>> {
        Some(Renderers {
            svg: crate::api::render::simulate_svg,
            csv: crate::api::render::simulate_csv,
        })
    }
}

impl Plan for SimulatePlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        budget::road(s)
            + Work::steps(cost::run_steps(
                budget::run_in_m(s),
                self.vehicle_speed_kmh,
                s.solver.dt_s,
                budget::window(s),
            ))
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = budget::run_dimensions(&self.setup).to_vec();
        d.extend([
            ("vehicle_speed_kmh", self.vehicle_speed_kmh),
            ("road.points", self.setup.road.points as f64),
        ]);
        d
    }
}
