//! `/accident-probability`: Monte Carlo over road seeds, the distribution of the accident
//! speed of one gust ([`crate::model::risk::monte_carlo`]).

use serde::Serialize;

use crate::api::budget::{self, Plan, admit, runs_per_request};
use crate::api::error::{ApiError, Dimension, FieldError};
use crate::api::limits::{Context, Limits};
use crate::api::operation::Operation;
use crate::api::ops::{check_bisect, gust};
use crate::api::render::Renderers;
use crate::api::request::AccidentProbabilityRequest;
use crate::api::resolve::{self, GridBlock, ModelSetup, SearchSetup, check_run_length};
use crate::api::response::{AccidentProbabilityResponse, QuantilePoint, SearchReport};
use crate::api::rules;
use crate::model::cost::Work;
use crate::model::simulate::{Cancel, Model};
use crate::model::{ModelError, risk};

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

/// A number of road seeds: 20 by default, at most `limits.max_seeds`.
fn seeds(value: Option<usize>, limits: &Limits) -> Result<usize, FieldError> {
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
    let search = resolve::search(&req.search, GridBlock::Search, limits)?;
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
    let grid = plan.search.grid();
    let mc = risk::monte_carlo(
        &seed_list(base, plan.seeds),
        |s| seeded(&plan.setup, s, cancel),
        plan.gust_speed_ms,
        &grid,
        plan.search.method,
        plan.outcomes_at_each_speed,
    )?;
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

/// `/accident-probability` as an [`Operation`].
pub struct AccidentProbability;

impl Operation for AccidentProbability {
    const NAME: &'static str = "accident-probability";
    const ABOUT: &'static str = "Monte Carlo over road seeds: quantiles and distribution of the accident speed.";
    const LABEL: &'static str = "accident_probability";
    const CACHED: bool = true;
    type Request = crate::api::request::AccidentProbabilityRequest;
    type Plan = crate::api::decision::AccidentProbabilityPlan;
    type Answer = crate::api::response::AccidentProbabilityResponse;

    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError> {
        plan_accident_probability(request, ctx)
    }

    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError> {
        run_accident_probability(plan, cancel)
    }

    fn renderers() -> Option<Renderers<Self::Answer>> {
        Some(Renderers {
            svg: crate::api::render::accident_probability_svg,
            csv: crate::api::render::accident_probability_csv,
        })
    }
}

impl Plan for AccidentProbabilityPlan {
    fn work(&self) -> Work {
        let s = &self.setup;
        // A smooth road is one road whatever the seeds (the run is made once).
        let roads = if s.road.is_rough() { self.seeds as f64 } else { 1.0 };
        let mut per_road = budget::search(s, &self.search);
        if self.outcomes_at_each_speed {
            let every = SearchSetup {
                method: crate::model::accident::SearchMethod::Climb,
                ..self.search
            };
            per_road += budget::search(s, &every);
        }
        (budget::road(s) + per_road).times(roads)
    }
    fn large_by(&self) -> Vec<Dimension> {
        let mut d = vec![
            ("seeds", self.seeds as f64),
            ("search.count", budget::grid_speeds(&self.search)),
        ];
        d.extend(budget::run_dimensions(&self.setup));
        d.push(("road.points", self.setup.road.points as f64));
        d
    }
}
