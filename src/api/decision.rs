//! The decision-support operations: Monte Carlo over road seeds, the characteristic wind
//! curve, the accident probability per crossing and the speed-limit advisory, each a
//! validation that yields a plan and a run of it.
//!
//! The physics and the decision rules are in [`crate::model::risk`] and
//! [`crate::model::advisory`]; this module resolves requests into them.

use std::sync::{Arc, OnceLock};

use rayon::prelude::*;
use serde::Serialize;

use super::budget::{admit, within_bound};
use super::error::{ApiError, FieldError};
use super::ops::{check_bisect, gust};
use super::request::{
    AccidentProbabilityRequest, CharacteristicWindRequest, CrossingProbabilityRequest, GustBlock, ModelBlocks,
    SearchBlock, SpeedLimitsRequest, VehicleBlock,
};
use super::response::{
    AccidentExample, AccidentProbabilityResponse, CharacteristicWindResponse, ClassLimit, ClassSetup, CrossingPoint,
    CrossingProbabilityResponse, DirectionAssessment, GustBandRow, MarginSetup, QuantilePoint, SearchReport,
    SpeedLimitsResponse,
};
use super::rules;
use super::setup::{self, Context, GridBlock, GustSetup, Limits, ModelSetup, SearchSetup, check_run_length, within};
use crate::model::ModelError;
use crate::model::advisory::{
    GustUnit, Posting, SignUnit, Signage, binding_direction, never_above_the_band_below, post_limit, traffic_directions,
};
use crate::model::crossing::{self, CrossingEstimate, EntryPoint, GustCase, SafeSpeed, Sampling};
use crate::model::risk::{self, GustGrid, SeedAccident};
use crate::model::road::RoadProfile;
use crate::model::simulate::{Cancel, Gust, Model};

/// A validated Monte Carlo request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccidentProbabilityPlan {
    pub setup: ModelSetup,
    pub gust_speed_ms: f64,
    pub seeds: usize,
    pub quantiles: Vec<f64>,
    pub outcomes_at_each_speed: bool,
    pub search: SearchSetup,
}

/// A validated characteristic-wind request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CharacteristicWindPlan {
    pub setup: ModelSetup,
    pub vehicle_speeds_kmh: Vec<f64>,
    pub gusts: GustGrid,
}

/// A validated speed-limit request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedLimitsPlan {
    /// One model per class; their gust direction is the deck's.
    pub classes: Vec<(String, ModelSetup)>,
    /// The gust readings (one, or the band tops), in `gust_unit`.
    pub readings: Vec<f64>,
    pub gust_unit: GustUnit,
    pub gust_direction_deg: f64,
    pub both_directions: bool,
    pub margin: MarginSetup,
    /// The sampling of gust entries on a rough road (its threshold is the margin's).
    pub sampling: Sampling,
    pub signage: Signage,
    pub search: SearchSetup,
}

/// A validated crossing-probability request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossingProbabilityPlan {
    pub setup: ModelSetup,
    pub gust_speed_ms: f64,
    pub sampling: Sampling,
    pub speeds: SearchSetup,
}

/// A number of road seeds: 20 by default, at most `limits.max_seeds`.
fn seeds(value: Option<usize>, limits: &setup::Limits) -> Result<usize, FieldError> {
    rules::SEEDS.resolve_count(value, limits)
}

/// Validates a Monte Carlo request.
pub fn plan_accident_probability(
    req: &AccidentProbabilityRequest,
    ctx: &Context,
) -> Result<AccidentProbabilityPlan, ApiError> {
    let limits = &ctx.limits;
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let gust_speed_ms = gust("gust_speed_ms", req.gust_speed_ms)?;
    let seeds = seeds(req.seeds, limits)?;
    let quantiles = req.quantiles.clone().unwrap_or_else(|| vec![0.05, 0.5, 0.95]);
    rules::QUANTILES.check(quantiles.len(), limits)?;
    for (i, q) in quantiles.iter().enumerate() {
        rules::QUANTILE.check_as(&format!("quantiles[{i}]"), *q, limits)?;
    }
    let search = setup::search(&req.search, GridBlock::Search, limits)?;
    check_bisect(&setup, &search, "search.method")?;
    check_run_length(&setup, search.min_speed_kmh, "search.min_speed_kmh", limits)?;
    let outcomes_at_each_speed = req.outcomes_at_each_speed.unwrap_or(false);
    if outcomes_at_each_speed {
        runs_per_request(
            seeds * search.grid().len(),
            limits,
            vec![("seeds", seeds as f64), ("search.count", search.count as f64)],
        )?;
    }
    admit(
        AccidentProbabilityPlan {
            setup,
            gust_speed_ms,
            seeds,
            quantiles,
            outcomes_at_each_speed,
            search,
        },
        limits,
    )
}

/// Builds the model of one road seed.
fn seeded(setup: &ModelSetup, seed: u64, cancel: &Cancel) -> Result<Model, ModelError> {
    let mut s = setup.clone();
    s.road.seed = seed;
    Ok(s.build()?.with_cancel(cancel.clone()))
}

/// The seeds of a Monte Carlo: `base, base + 1, …` (wrapping).
fn seed_list(base: u64, n: usize) -> Vec<u64> {
    (0..n as u64).map(|i| base.wrapping_add(i)).collect()
}

/// Runs a Monte Carlo plan.
pub fn run_accident_probability(
    plan: &AccidentProbabilityPlan,
    cancel: &Cancel,
) -> Result<AccidentProbabilityResponse, ApiError> {
    let base = plan.setup.road.seed;
    let all = seed_list(base, plan.seeds);
    let grid = plan.search.grid();
    // On a smooth road every seed is the same road: run it once.
    let smooth = plan.setup.road.roughness_coefficient_m3 == 0.0;
    let run_seeds = if smooth { &all[..1] } else { &all[..] };
    let mut mc = risk::monte_carlo(
        run_seeds,
        |s| seeded(&plan.setup, s, cancel),
        plan.gust_speed_ms,
        &grid,
        plan.search.method,
        plan.outcomes_at_each_speed,
    )?;
    if smooth {
        let one = mc.seeds[0].clone();
        mc.seeds = all.iter().map(|&seed| SeedAccident { seed, ..one.clone() }).collect();
    }
    let speeds: Vec<Option<f64>> = mc.seeds.iter().map(|s| s.accident_speed_kmh).collect();
    Ok(AccidentProbabilityResponse {
        gust_speed_ms: plan.gust_speed_ms,
        seeds: plan.seeds,
        base_seed: base,
        quantiles: plan
            .quantiles
            .iter()
            .map(|&q| QuantilePoint {
                quantile: q,
                accident_speed_kmh: risk::quantile(&speeds, q),
            })
            .collect(),
        seeds_with_no_accident: speeds.iter().filter(|s| s.is_none()).count(),
        accident_speeds: mc.seeds,
        probability: mc.probability,
        search: SearchReport {
            requested: plan.search,
            method_used: mc.method,
            evaluations: mc.evaluations,
        },
        model: plan.setup.clone(),
    })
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

/// Renames the gust block's fields to the advisory's own.
fn advisory_field(e: FieldError) -> FieldError {
    let field = match e.field.as_str() {
        "gust.direction_deg" => "gust_direction_deg".to_string(),
        "gust.rise_time_s" => "gust_rise_time_s".to_string(),
        f => f.to_string(),
    };
    FieldError { field, ..e }
}

/// Validates a speed-limit request.
pub fn plan_speed_limits(req: &SpeedLimitsRequest, ctx: &Context) -> Result<SpeedLimitsPlan, ApiError> {
    let limits = &ctx.limits;
    let gust_unit = req.gust_unit.unwrap_or_default();
    let top_allowed = 80.0 / gust_unit.ms_per_unit();
    let (readings, ladder) = match (&req.gust_speed, &req.gust_ladder) {
        (Some(g), None) => (vec![*g], false),
        (None, Some(l)) => (l.clone(), true),
        _ => {
            return Err(FieldError::new(
                "gust_speed",
                "give exactly one of gust_speed (the gust now) and gust_ladder (band tops)",
                None,
            )
            .into());
        }
    };
    rules::GUST_LADDER.check(readings.len(), limits)?;
    for (i, g) in readings.iter().enumerate() {
        let field = if ladder {
            format!("gust_ladder[{i}]")
        } else {
            "gust_speed".into()
        };
        within(&field, *g, 0.0, top_allowed, gust_unit.symbol())?;
    }
    // The ladder is a set of band tops (the schema says `uniqueItems`): the table lists them
    // ascending, whatever order they came in.
    let mut readings = readings;
    readings.sort_by(f64::total_cmp);
    if let Some(w) = readings.windows(2).find(|w| w[0] == w[1]) {
        return Err(FieldError::new(
            "gust_ladder",
            format!("{} appears twice", w[0]),
            Some("distinct band tops".into()),
        )
        .into());
    }
    // The design gust (factor × reading) is assessed as it is, above 80 m/s too: the readings
    // are bounded in their unit, the factor by its rule.
    let gust_factor = rules::GUST_FACTOR.resolve(req.margin.gust_factor, limits)?;
    let speed_margin_kmh = rules::SPEED_MARGIN_KMH.resolve(req.margin.speed_margin_kmh, limits)?;
    let unit = req.signage.unit.unwrap_or_default();
    let step_default = match unit {
        SignUnit::KilometresPerHour => 10.0,
        SignUnit::MilesPerHour => 5.0,
    };
    let step = rules::SIGN_STEP.check(req.signage.step.unwrap_or(step_default), limits)?;
    let max = req.signage.max.map(|m| rules::SIGN_MAX.check(m, limits)).transpose()?;
    let signage = Signage { step, unit, max };
    let gust_direction_deg = req.gust_direction_deg.unwrap_or(90.0);
    let gust_block = GustBlock {
        direction_deg: Some(gust_direction_deg),
        shape: req.gust_shape,
        rise_time_s: req.gust_rise_time_s,
    };
    let vehicle_classes = match &req.vehicle_classes {
        Some(c) => rules::VEHICLE_CLASSES.check(c.len(), limits).map(|_| c.clone())?,
        None => ctx
            .fleet
            .names()
            .into_iter()
            .map(|n| super::request::VehicleClassBlock {
                preset: Some(n.to_string()),
                ..Default::default()
            })
            .collect(),
    };
    rules::VEHICLE_CLASSES.check(vehicle_classes.len(), limits)?;
    // The search starts at one sign step unless asked otherwise: the lowest grid speed is the
    // lowest limit there is a sign for.
    let mut search_block = req.search.clone();
    search_block.min_speed_kmh = search_block.min_speed_kmh.or(Some(signage.step_kmh().max(0.1)));
    let search = setup::search(&search_block, GridBlock::Search, limits)?;
    let mut classes: Vec<(String, ModelSetup)> = Vec::new();
    for (i, c) in vehicle_classes.iter().enumerate() {
        let block = VehicleBlock {
            preset: c.preset.clone(),
            suspension_scale: c.suspension_scale,
            damping_scale: c.damping_scale,
            parameters: c.parameters.clone(),
        };
        let prefix = |e: FieldError| FieldError {
            field: format!("vehicle_classes[{i}].{}", e.field.trim_start_matches("vehicle.")),
            ..e
        };
        let blocks = ModelBlocks {
            vehicle: &block,
            road: &req.road,
            aero: &req.aero,
            gust: &gust_block,
            criteria: &req.criteria,
            solver: &req.solver,
        };
        let setup = ModelSetup::resolve(blocks, ctx).map_err(|e| {
            if e.field.starts_with("vehicle.") {
                prefix(e)
            } else {
                advisory_field(e)
            }
        })?;
        let name = c.name.clone().unwrap_or_else(|| match c.suspension_scale {
            Some(s) => format!("{} ×{s}", setup.vehicle.preset),
            None => setup.vehicle.preset.clone(),
        });
        // Characters, as the schema's minLength and maxLength count them. A name is a label:
        // two classes may share one (the table keeps their order).
        if !(1..=rules::CLASS_NAME_MAX_CHARS).contains(&name.chars().count()) {
            return Err(FieldError::new(
                format!("vehicle_classes[{i}].name"),
                format!("must be 1 to {} characters", rules::CLASS_NAME_MAX_CHARS),
                None,
            )
            .into());
        }
        classes.push((name, setup));
    }
    check_bisect(&classes[0].1, &search, "search.method")?;
    check_run_length(&classes[0].1, search.min_speed_kmh, "search.min_speed_kmh", limits)?;
    let sampling = setup::sampling(
        &req.sampling,
        req.margin.acceptable_probability,
        "margin.acceptable_probability",
        limits,
    )?;
    setup::check_trajectory_length(
        &classes[0].1,
        &sampling,
        search.min_speed_kmh,
        "search.min_speed_kmh",
        limits,
    )?;
    let both_directions = req.both_directions.unwrap_or(true);
    let directions = traffic_directions(gust_direction_deg, both_directions);
    let searches = readings.len() * classes.len() * directions.len();
    within_bound(
        "searches (bands × classes × directions)",
        "limits.max_sweep_combinations",
        limits.max_sweep_combinations,
        searches as f64,
        vec![
            (if ladder { "gust_ladder" } else { "gust_speed" }, readings.len() as f64),
            ("vehicle_classes", classes.len() as f64),
            ("both_directions", directions.len() as f64),
        ],
    )?;
    admit(
        SpeedLimitsPlan {
            classes,
            readings,
            gust_unit,
            gust_direction_deg,
            both_directions,
            margin: MarginSetup {
                gust_factor,
                speed_margin_kmh,
                acceptable_probability: sampling.acceptable_probability,
            },
            sampling,
            signage,
            search,
        },
        limits,
    )
}

/// The gust cases of one class of an advisory, band-major: each gust toward each direction.
fn gust_cases(class: &ModelSetup, gusts_ms: &[f64], directions: &[f64]) -> Vec<GustCase> {
    gusts_ms
        .iter()
        .flat_map(|&gust_ms| {
            directions.iter().map(move |&d| GustCase {
                gust_ms,
                gust: gust_toward(class, d),
            })
        })
        .collect()
}

/// How many gust cases one class of an advisory runs: bands × directions, a mirror image once
/// (every class of the fleet is the truck builder's, symmetric about its centre plane).
pub(crate) fn distinct_cases(plan: &SpeedLimitsPlan) -> usize {
    let directions = traffic_directions(plan.gust_direction_deg, plan.both_directions);
    crossing::distinct_case_count(&gust_cases(&plan.classes[0].1, &plan.readings, &directions), true)
}

/// The road realisations `road.seed + r`, each profile generated once and shared by every
/// speed, class and gust that runs on it.
struct Roads<'a> {
    setup: &'a ModelSetup,
    profiles: Vec<OnceLock<Result<Option<Arc<RoadProfile>>, ModelError>>>,
}

impl<'a> Roads<'a> {
    /// Keeps at most this many bytes of profiles (heights and slopes, 16 bytes a point) and at
    /// most [`Self::MAX_KEPT`] of them; further roads are generated on each use. At the default
    /// 16,384 points that is 64 profiles (16 MiB); at `road.points` = 2²⁰, 4.
    const KEPT_BYTES: usize = 64 << 20;
    const MAX_KEPT: usize = 64;

    fn new(setup: &'a ModelSetup) -> Self {
        Self {
            setup,
            profiles: (0..Self::kept(setup.road.points)).map(|_| OnceLock::new()).collect(),
        }
    }

    /// How many profiles of `points` points are kept.
    fn kept(points: usize) -> usize {
        (Self::KEPT_BYTES / (16 * points.max(1))).clamp(1, Self::MAX_KEPT)
    }

    fn seed(&self, r: u64) -> u64 {
        self.setup.road.seed.wrapping_add(r)
    }

    fn generate(&self, r: u64) -> Result<Option<Arc<RoadProfile>>, ModelError> {
        let mut s = self.setup.clone();
        s.road.seed = self.seed(r);
        s.road_profile()
    }

    /// The profile of road `r`.
    fn profile(&self, r: u64) -> Result<Option<Arc<RoadProfile>>, ModelError> {
        match self.profiles.get(r as usize) {
            Some(cell) => cell.get_or_init(|| self.generate(r)).clone(),
            None => self.generate(r),
        }
    }

    /// The model of `class` (the same road block as the first) on road `r`.
    fn model(&self, class: &ModelSetup, r: u64, cancel: &Cancel) -> Result<Model, ModelError> {
        let mut s = class.clone();
        s.road.seed = self.seed(r);
        Ok(s.build_with_road(self.profile(r)?)?.with_cancel(cancel.clone()))
    }

    /// The `/simulate` settings that rerun an entry point.
    fn example(&self, at: Option<EntryPoint>) -> Option<AccidentExample> {
        at.map(|e| AccidentExample {
            road_seed: self.seed(e.road),
            entry_distance_m: e.distance_m,
            road_start_m: self.setup.road.start_m - e.distance_m,
            road_run_in_m: self.setup.road.run_in_m + e.distance_m,
        })
    }
}

/// The gust of a model setup, turned to `direction_deg`.
fn gust_toward(setup: &ModelSetup, direction_deg: f64) -> Gust {
    GustSetup {
        direction_deg,
        ..setup.gust
    }
    .model()
}

/// Runs a speed-limit plan: per class, every (band, direction) climbs the grid together on
/// shared road trajectories ([`crossing::safe_speeds`]), classes in parallel.
pub fn run_speed_limits(plan: &SpeedLimitsPlan, cancel: &Cancel) -> Result<SpeedLimitsResponse, ApiError> {
    let grid = plan.search.grid();
    let roads = Roads::new(&plan.classes[0].1);
    let rough = plan.classes[0].1.road.roughness_coefficient_m3 > 0.0;
    let directions = traffic_directions(plan.gust_direction_deg, plan.both_directions);
    let design: Vec<f64> = plan
        .readings
        .iter()
        .map(|r| plan.gust_unit.to_ms(*r) * plan.margin.gust_factor)
        .collect();
    let n_dirs = directions.len();
    // Per class: one safe speed per (band, direction), band-major.
    let safe: Vec<Vec<SafeSpeed>> = plan
        .classes
        .par_iter()
        .map(|(_, class)| {
            let cases = gust_cases(class, &design, &directions);
            crossing::safe_speeds(
                &|r| roads.model(class, r, cancel),
                &grid,
                &cases,
                &plan.sampling,
                plan.search.method,
            )
        })
        .collect::<Result<_, _>>()?;
    let top = grid.speed_kmh(grid.len() - 1);
    let mut table: Vec<GustBandRow> = Vec::with_capacity(design.len());
    // Each class's posting in the band below, as shown: a limit never rises with the gust
    // (`model::advisory::never_above_the_band_below`).
    let mut shown: Vec<Option<Posting>> = vec![None; plan.classes.len()];
    for (b, &design_gust_ms) in design.iter().enumerate() {
        let mut limits = Vec::with_capacity(plan.classes.len());
        for (c, (name, _)) in plan.classes.iter().enumerate() {
            let assessed: Vec<DirectionAssessment> = directions
                .iter()
                .enumerate()
                .map(|(d, &dir)| {
                    let a = &safe[c][b * n_dirs + d];
                    let binding_speed_kmh = a.binding.as_ref().map(|e| e.vehicle_speed_kmh);
                    DirectionAssessment {
                        gust_direction_deg: dir,
                        binding_speed_kmh,
                        accident_type: a.binding.as_ref().and_then(CrossingEstimate::dominant_type),
                        safe_speed_kmh: a.safe_speed_kmh,
                        example: roads.example(a.binding.as_ref().and_then(|e| e.first_accident)),
                        crossings: a.binding.clone(),
                        posting: post_limit(
                            binding_speed_kmh,
                            a.safe_speed_kmh,
                            top,
                            plan.margin.speed_margin_kmh,
                            &plan.signage,
                        ),
                    }
                })
                .collect();
            let postings: Vec<Posting> = assessed.iter().map(|a| a.posting).collect();
            let binding = assessed[binding_direction(&postings).unwrap_or(0)].clone();
            let below = shown[c];
            let (posting, tightened_by_lower_band) = never_above_the_band_below(binding.posting, below.as_ref());
            shown[c] = Some(posting);
            limits.push(ClassLimit {
                class: name.clone(),
                status: posting.status,
                limit: posting.limit,
                limit_kmh: posting.limit_kmh,
                binding_accident_type: binding.accident_type,
                binding_speed_kmh: binding.binding_speed_kmh,
                binding_gust_direction_deg: binding.gust_direction_deg,
                binding_crossings: binding.crossings,
                binding_example: binding.example,
                tightened_by_lower_band,
                directions: assessed,
            });
        }
        table.push(GustBandRow {
            gust_above: (b > 0).then(|| plan.readings[b - 1]),
            gust_up_to: plan.readings[b],
            design_gust_ms,
            limits,
        });
    }
    Ok(SpeedLimitsResponse {
        gust_unit: plan.gust_unit,
        gust_direction_deg: plan.gust_direction_deg,
        both_directions: plan.both_directions,
        margin: plan.margin,
        sampling: rough.then_some(plan.sampling),
        signage: plan.signage,
        table,
        classes: plan
            .classes
            .iter()
            .map(|(name, model)| ClassSetup {
                name: name.clone(),
                model: model.clone(),
            })
            .collect(),
        search: plan.search,
    })
}

/// Validates a crossing-probability request.
pub fn plan_crossing_probability(
    req: &CrossingProbabilityRequest,
    ctx: &Context,
) -> Result<CrossingProbabilityPlan, ApiError> {
    let limits = &ctx.limits;
    let setup = ModelSetup::resolve(req.model_blocks(), ctx)?;
    let gust_speed_ms = gust("gust_speed_ms", req.gust_speed_ms)?;
    let sampling = setup::sampling(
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
    let speeds = setup::search(&block, GridBlock::Speeds, limits)?;
    check_run_length(&setup, speeds.min_speed_kmh, "speeds.min_speed_kmh", limits)?;
    setup::check_trajectory_length(&setup, &sampling, speeds.min_speed_kmh, "speeds.min_speed_kmh", limits)?;
    let windows = speeds.grid().len() * sampling.max_entries;
    runs_per_request(
        windows,
        limits,
        vec![
            ("sampling.max_entries", sampling.max_entries as f64),
            ("speeds.count", speeds.count as f64),
        ],
    )?;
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

/// Refuses more than `limits.max_runs_per_request` runs (a cost bound: the budget's refusal).
fn runs_per_request(runs: usize, limits: &Limits, dimensions: Vec<(&'static str, f64)>) -> Result<(), ApiError> {
    within_bound(
        "runs",
        "limits.max_runs_per_request",
        limits.max_runs_per_request,
        runs as f64,
        dimensions,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_road_memo_is_bounded_by_bytes() {
        assert_eq!(Roads::kept(16_384), 64);
        assert_eq!(Roads::kept(1 << 20), 4);
        assert_eq!(Roads::kept(1 << 22), 1);
        for points in [16, 16_384, 100_000, 1 << 20, 1 << 22] {
            assert!(Roads::kept(points) * 16 * points <= (64 << 20).max(16 * points));
        }
    }
}
