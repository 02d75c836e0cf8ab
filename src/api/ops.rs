//! The three operations, each split into a validation that yields a plan and a run of the plan.
//!
//! A plan is fully resolved (every default filled in), so its canonical JSON
//! ([`Plan::canonical_key`]) identifies the answer: the service caches on it.

use std::collections::BTreeMap;
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use super::budget::{admit, within_bound};
use super::error::{ApiError, FieldError};
use super::request::{AccidentSpeedRequest, ModelBlocks, RoadBlock, RoadClassName, SimulateRequest, SweepRequest};
use super::response::{AccidentSpeedResponse, SearchReport, SimulateResponse, SweepResponse, SweepRow};
use super::rules;
use super::setup::{self, Context, GridBlock, ModelSetup, RoadSetup, SearchSetup, check_run_length};
use crate::model::accident::{SearchMethod, accident_speed};
use crate::model::aero;
use crate::model::road::RoadProfile;
use crate::model::simulate::{Cancel, Recording};

/// A validated request: what runs and what identifies its answer.
pub trait Plan: Serialize {
    /// The canonical form of every input that changes the answer.
    fn canonical_key(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The worst-case work of running the plan ([`crate::model::cost`]; each operation's in
    /// [`super::budget`]).
    fn work(&self) -> crate::model::cost::Work;

    /// The request fields that make the work large, with their values, the most direct first.
    fn large_by(&self) -> Vec<super::budget::Dimension>;
}

/// A validated `simulate` request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulatePlan {
    pub setup: ModelSetup,
    pub vehicle_speed_kmh: f64,
    pub gust_speed_ms: f64,
    pub decimation: usize,
    pub include_run_in: bool,
}

/// A validated `accident-speed` request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccidentSpeedPlan {
    pub setup: ModelSetup,
    pub gust_speed_ms: f64,
    pub search: SearchSetup,
}

/// A validated `sweep` request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPlan {
    pub setup: ModelSetup,
    pub gust_speeds_ms: Vec<f64>,
    /// One resolved road per requested class.
    pub roads: Vec<RoadSetup>,
    pub suspension_scales: Vec<f64>,
    /// A damping scale that holds for every row; `None` lets it follow each suspension scale.
    pub fixed_damping_scale: Option<f64>,
    pub search: SearchSetup,
}

/// Checks a gust speed (m/s) named `field`.
pub(crate) fn gust(field: &str, value: f64) -> Result<f64, FieldError> {
    rules::GUST_SPEED_MS.check_as(field, value, &super::Limits::default())
}

/// Refuses a bisection on a rough road.
pub(crate) fn check_bisect(setup: &ModelSetup, search: &SearchSetup, field: &str) -> Result<(), FieldError> {
    if search.method == SearchMethod::Bisect && setup.road.roughness_coefficient_m3 > 0.0 {
        return Err(FieldError::new(
            field,
            "bisect is valid only on a smooth road: on a rough road the outcome is not monotonic in speed and a bisection can skip the lowest accident speed",
            Some("climb or auto on a rough road".into()),
        ));
    }
    Ok(())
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
    let run_in = if include_run_in && setup.road.roughness_coefficient_m3 > 0.0 {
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
        series.insert(format!("fv{}_kn", i + 1), f);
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

/// Validates an `accident-speed` request.
pub fn plan_accident_speed(req: &AccidentSpeedRequest, ctx: &Context) -> Result<AccidentSpeedPlan, ApiError> {
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let limits = &ctx.limits;
    let gust_speed_ms = gust("gust_speed_ms", req.gust_speed_ms)?;
    let search = setup::search(&req.search, GridBlock::Search, limits)?;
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

/// Validates a `sweep` request.
pub fn plan_sweep(req: &SweepRequest, ctx: &Context) -> Result<SweepPlan, ApiError> {
    let limits = &ctx.limits;
    let classes = req
        .road_classes
        .clone()
        .unwrap_or_else(|| vec![req.road.class.unwrap_or(RoadClassName::None)]);
    rules::ROAD_CLASSES.check(classes.len(), limits)?;
    // The road block holds by its own rules (a coefficient exactly with class `custom`), and a
    // coefficient is for the `custom` rows: refused when none is asked.
    setup::road(&req.road, None, limits)?;
    if req.road.roughness_coefficient_m3.is_some() && !classes.contains(&RoadClassName::Custom) {
        return Err(FieldError::new(
            "road.roughness_coefficient_m3",
            "is only used by a `custom` road class, and none is asked",
            Some("a `custom` class in road_classes, or no coefficient".into()),
        )
        .into());
    }
    // Each class resolves on its own; the custom roughness applies to `custom` only.
    let roads = classes
        .iter()
        .enumerate()
        .map(|(i, class)| {
            let mut block = req.road.clone();
            if *class != RoadClassName::Custom {
                block.roughness_coefficient_m3 = None;
            }
            setup::road(&block, Some(*class), limits).map_err(|e| FieldError {
                field: format!("{} (road_classes[{i}])", e.field),
                ..e
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    // The blocks common to every row resolve as for any request; each row has its own road.
    let common_road = RoadBlock {
        class: None,
        roughness_coefficient_m3: None,
        ..req.road.clone()
    };
    let setup = ModelSetup {
        road: roads[0].clone(),
        ..ModelSetup::resolve(
            ModelBlocks {
                road: &common_road,
                ..req.model_blocks()
            },
            ctx,
        )?
    };
    let search = setup::search(&req.search, GridBlock::Search, limits)?;
    rules::GUST_SPEEDS.check(req.gust_speeds_ms.len(), limits)?;
    let gust_speeds_ms = req
        .gust_speeds_ms
        .iter()
        .enumerate()
        .map(|(i, g)| gust(&format!("gust_speeds_ms[{i}]"), *g))
        .collect::<Result<Vec<_>, _>>()?;
    let suspension_scales = match &req.suspension_scales {
        Some(s) => rules::SUSPENSION_SCALES
            .check(s.len(), limits)
            .map(|_| s)?
            .iter()
            .enumerate()
            .map(|(i, v)| rules::SUSPENSION_SCALE.check_as(&format!("suspension_scales[{i}]"), *v, limits))
            .collect::<Result<Vec<_>, _>>()?,
        None => vec![setup.vehicle.suspension_scale],
    };
    let combinations = gust_speeds_ms.len() * roads.len() * suspension_scales.len();
    within_bound(
        "combinations (gust speeds × road classes × suspension scales)",
        "limits.max_sweep_combinations",
        limits.max_sweep_combinations,
        combinations as f64,
        vec![
            ("gust_speeds_ms", gust_speeds_ms.len() as f64),
            ("road_classes", roads.len() as f64),
            ("suspension_scales", suspension_scales.len() as f64),
        ],
    )?;
    for road in &roads {
        let row = ModelSetup {
            road: road.clone(),
            ..setup.clone()
        };
        check_bisect(&row, &search, "search.method")?;
        check_run_length(&row, search.min_speed_kmh, "search.min_speed_kmh", limits)?;
    }
    admit(
        SweepPlan {
            fixed_damping_scale: req.vehicle.damping_scale.map(|_| setup.vehicle.damping_scale),
            setup,
            gust_speeds_ms,
            roads,
            suspension_scales,
            search,
        },
        limits,
    )
}

/// Runs a `sweep` plan: every combination in parallel on all cores.
pub fn run_sweep(plan: &SweepPlan, cancel: &Cancel) -> Result<SweepResponse, ApiError> {
    // One road profile per class, one model per (class, suspension scale).
    let roads: Vec<(RoadClassName, ModelSetup, Option<Arc<RoadProfile>>)> = plan
        .roads
        .par_iter()
        .map(|road| {
            let s = ModelSetup {
                road: road.clone(),
                ..plan.setup.clone()
            };
            let profile = s.road_profile()?;
            Ok::<_, ApiError>((road.class, s, profile))
        })
        .collect::<Result<_, _>>()?;
    let mut cells = Vec::new();
    for (class, s, profile) in &roads {
        for &scale in &plan.suspension_scales {
            let mut s = s.clone();
            s.vehicle.suspension_scale = scale;
            s.vehicle.damping_scale = plan.fixed_damping_scale.unwrap_or(scale);
            cells.push((*class, s, profile.clone()));
        }
    }
    let models = cells
        .par_iter()
        .map(|(_, s, profile)| {
            s.build_with_road(profile.clone())
                .map(|m| m.with_cancel(cancel.clone()))
                .map_err(ApiError::from)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let jobs: Vec<(usize, f64)> = (0..cells.len())
        .flat_map(|c| plan.gust_speeds_ms.iter().map(move |g| (c, *g)))
        .collect();
    let rows = jobs
        .par_iter()
        .map(|&(c, g)| {
            let a = accident_speed(&models[c], g, &plan.search.grid(), plan.search.method)?;
            let (class, s, _) = &cells[c];
            Ok(SweepRow {
                gust_speed_ms: g,
                road_class: *class,
                suspension_scale: s.vehicle.suspension_scale,
                damping_scale: s.vehicle.damping_scale,
                accident_speed_kmh: a.accident_speed_kmh,
                accident_type: a.accident_type,
                last_safe_speed_kmh: a.last_safe_speed_kmh,
                mirrored_yaw_below_kmh: aero::mirrored_yaw_below_kmh(g, s.gust.direction_deg),
            })
        })
        .collect::<Result<Vec<_>, ApiError>>()?;
    Ok(SweepResponse {
        rows,
        search: plan.search,
        model: plan.setup.clone(),
    })
}
