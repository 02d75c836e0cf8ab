//! `/sweep`: accident speeds over gust speeds × road classes × suspension scales.

use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use super::{check_bisect, gust};
use crate::api::budget::{self, Plan, admit};
use crate::api::error::{ApiError, Dimension, FieldError, within_bound};
use crate::api::limits::Context;
use crate::api::operation::Operation;
use crate::api::render::Renderers;
use crate::api::request::{ModelBlocks, RoadBlock, RoadClassName, SweepRequest};
use crate::api::resolve::{self, GridBlock, ModelSetup, RoadSetup, SearchSetup, check_run_length};
use crate::api::response::{SweepResponse, SweepRow};
use crate::api::rules;
use crate::model::accident::accident_speed;
use crate::model::aero;
use crate::model::cost::Work;
use crate::model::road::RoadProfile;
use crate::model::simulate::Cancel;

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

/// Validates a `sweep` request.
pub fn plan_sweep(req: &SweepRequest, ctx: &Context) -> Result<SweepPlan, ApiError> {
    let limits = &ctx.limits;
    let classes = req
        .road_classes
        .clone()
        .unwrap_or_else(|| vec![req.road.class.unwrap_or(RoadClassName::NONE)]);
    rules::ROAD_CLASSES.check(classes.len(), limits)?;
    // The road block holds by its own rules (a coefficient exactly with class `custom`), and a
    // coefficient is for the `custom` rows: refused when none is asked.
    resolve::road(&req.road, None, limits)?;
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
            // The field is the road block's; the message says which row asked for it.
            resolve::road(&block, Some(*class), limits).map_err(|e| FieldError {
                message: format!("{} (the row of road_classes[{i}], `{}`)", e.message, class.name()),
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
    let search = resolve::search(&req.search, GridBlock::Search, limits)?;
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

/// `/sweep` as an [`Operation`].
pub struct Sweep;

impl Operation for Sweep {
    const NAME: &'static str = "sweep";
    const ABOUT: &'static str = "Accident speeds over gust speeds × road classes × suspension scales.";
    const LABEL: &'static str = "sweep";
    const CACHED: bool = true;
    type Request = crate::api::request::SweepRequest;
    type Plan = crate::api::ops::SweepPlan;
    type Answer = crate::api::response::SweepResponse;

    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError> {
        plan_sweep(request, ctx)
    }

    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError> {
        run_sweep(plan, cancel)
    }

    fn renderers() -> Option<Renderers<Self::Answer>> {
        Some(Renderers {
            svg: crate::api::render::sweep_svg,
            csv: crate::api::render::sweep_csv,
        })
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
                budget::road(&s) + budget::search(&s, &self.search).times(rows_per_road)
            })
            .sum()
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("gust_speeds_ms", self.gust_speeds_ms.len() as f64),
            ("road_classes", self.roads.len() as f64),
            ("suspension_scales", self.suspension_scales.len() as f64),
            ("search.count", budget::grid_speeds(&self.search)),
        ];
        d.extend(budget::run_dimensions(&self.setup));
        d
    }
}
