//! One definition per operation (issue 13): its names, its request, plan and answer, how it
//! validates and runs, and how its answer is drawn. The command line ([`crate::cli`]) and the
//! service's handlers run any [`Operation`] the same way. Each operation's file (under `ops/` or
//! `decision/`) holds its plan and run; the list at the end of this file registers them all.

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::ops::Plan;
use super::render::{self, Renderers};
use super::{ApiError, Context, Limits, budget, decision, ops, request, response};
use crate::model::ModelError;
use crate::model::simulate::Cancel;

/// An operation of the service and the command line.
pub trait Operation: 'static {
    /// The route without its slash (`accident-speed`), which is also the CLI subcommand.
    const NAME: &'static str;
    /// One line on what it answers, the command line's help (the list's doc comment for it, as
    /// written: [`OperationInfo::about`] is it trimmed).
    const ABOUT: &'static str;
    /// The label of its metrics, logs and cache keys (`accident_speed`).
    const LABEL: &'static str;
    /// Whether the service caches its answers (by the plan's canonical key).
    const CACHED: bool;
    /// The request body.
    type Request: DeserializeOwned;
    /// The validated request, every default resolved.
    type Plan: Plan + Send + 'static;
    /// The answer.
    type Answer: Serialize + DeserializeOwned + Send + 'static;

    /// Validates a request into a plan, or refuses it naming the field.
    fn plan(request: &Self::Request, ctx: &Context) -> Result<Self::Plan, ApiError>;
    /// Runs a plan; `cancel` stops it early.
    fn run(plan: &Self::Plan, cancel: &Cancel) -> Result<Self::Answer, ApiError>;
    /// How the answer is drawn (SVG) and tabulated (CSV); `None` for an answer given as JSON only.
    fn renderers() -> Option<Renderers<Self::Answer>>;
}

/// Something done with an operation's type once its name is known only at run time: the
/// command line runs the subcommand the user named through one ([`visit`]), so that the list
/// below is the only place the operations are named.
pub trait Visitor {
    /// What the visit gives back.
    type Output;
    /// Does it for operation `O`.
    fn visit<O: Operation>(self) -> Self::Output;
}

/// What the service's document and the command line say of an operation beyond its handler:
/// its help, whether its answers carry the cache flag and the `x-cache` header, and the formats
/// it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct OperationInfo {
    /// [`Operation::NAME`].
    pub name: &'static str,
    /// [`Operation::ABOUT`], trimmed.
    pub about: &'static str,
    /// [`Operation::CACHED`].
    pub cached: bool,
    /// Whether it draws SVG and tabulates CSV ([`Operation::renderers`] is `Some`).
    pub renders: bool,
    /// The schema name of its answer in the document.
    pub answer_schema: String,
}

impl OperationInfo {
    fn of<O: Operation>() -> Self
    where
        O::Answer: utoipa::ToSchema,
    {
        OperationInfo {
            name: O::NAME,
            about: O::ABOUT.trim(),
            cached: O::CACHED,
            renders: O::renderers().is_some(),
            answer_schema: <O::Answer as utoipa::ToSchema>::name().into_owned(),
        }
    }
}

/// Parses, validates and runs `body` as operation `O` ([`run_within`]).
pub fn answer<O: Operation>(body: &[u8], ctx: &Context, cancel: &Cancel) -> Result<O::Answer, ApiError> {
    let request: O::Request = super::error::parse(body)?;
    run_within::<O>(&O::plan(&request, ctx)?, &ctx.limits, cancel)
}

/// Runs `plan`, a [`Plan::metered`] one held to `limits.max_steps_per_request` as it runs: past
/// it, the run stops with the budget's refusal ([`budget::spent`]). Any other plan was admitted
/// for its worst case and runs unmetered. The command line and the service run every plan
/// through here.
pub fn run_within<O: Operation>(plan: &O::Plan, limits: &Limits, cancel: &Cancel) -> Result<O::Answer, ApiError> {
    if plan.metered() {
        cancel.allow_steps(limits.max_steps_per_request);
    }
    O::run(plan, cancel).map_err(|e| match e {
        ApiError::Model(ModelError::StepAllowanceSpent { .. }) => budget::spent(plan, limits, cancel.steps_taken()),
        e => e,
    })
}

/// Defines each operation as a unit struct implementing [`Operation`] from its plan and run
/// functions: the route (also the CLI subcommand), the label, whether the service caches it, its
/// request, plan and answer types, and its SVG and CSV renderers (`[]`: JSON only).
macro_rules! operations {
    (@renderers) => { None };
    (@renderers $svg:path, $csv:path) => { Some(Renderers { svg: $svg, csv: $csv }) };
    ($(
        $(#[doc = $about:literal])*
        $name:ident $route:literal $label:literal, cached $cached:literal,
        $request:ty => $plan:ty => $answer:ty, $plan_fn:path, $run_fn:path, [$($render:path),*];
    )*) => {$(
        #[doc = concat!("`/", $route, "` as an [`Operation`].")]
        pub struct $name;

        impl Operation for $name {
            const NAME: &'static str = $route;
            const ABOUT: &'static str = concat!($($about),*);
            const LABEL: &'static str = $label;
            const CACHED: bool = $cached;
            type Request = $request;
            type Plan = $plan;
            type Answer = $answer;

            fn plan(request: &$request, ctx: &Context) -> Result<$plan, ApiError> {
                $plan_fn(request, ctx)
            }

            fn run(plan: &$plan, cancel: &Cancel) -> Result<$answer, ApiError> {
                $run_fn(plan, cancel)
            }

            fn renderers() -> Option<Renderers<$answer>> {
                operations!(@renderers $($render),*)
            }
        }
    )*

        /// Every operation, in the order of the list.
        pub fn all() -> Vec<OperationInfo> {
            vec![$(OperationInfo::of::<$name>()),*]
        }

        /// What `visitor` does with the operation named `name` ([`Operation::NAME`]); `None`
        /// for a name that is no operation's.
        pub fn visit<V: Visitor>(name: &str, visitor: V) -> Option<V::Output> {
            match name {
                $($route => Some(visitor.visit::<$name>()),)*
                _ => None,
            }
        }
    };
}

// Every operation, registered once. Adding one: its file under `ops/` or `decision/` (plan and
// run), a line here, its handler and route in the service, its CLI subcommand.
operations! {
    /// One run: time histories and summary (JSON request from FILE or standard input).
    Simulate "simulate" "simulate", cached false, request::SimulateRequest => ops::SimulatePlan => response::SimulateResponse, ops::plan_simulate, ops::run_simulate, [render::simulate_svg, render::simulate_csv];
    /// The accident vehicle speed of one gust speed.
    AccidentSpeed "accident-speed" "accident_speed", cached true, request::AccidentSpeedRequest => ops::AccidentSpeedPlan => response::AccidentSpeedResponse, ops::plan_accident_speed, ops::run_accident_speed, [];
    /// Accident speeds over gust speeds × road classes × suspension scales.
    Sweep "sweep" "sweep", cached true, request::SweepRequest => ops::SweepPlan => response::SweepResponse, ops::plan_sweep, ops::run_sweep, [render::sweep_svg, render::sweep_csv];
    /// Monte Carlo over road seeds: quantiles and distribution of the accident speed.
    AccidentProbability "accident-probability" "accident_probability", cached true, request::AccidentProbabilityRequest => decision::AccidentProbabilityPlan => response::AccidentProbabilityResponse, decision::plan_accident_probability, decision::run_accident_probability, [render::accident_probability_svg, render::accident_probability_csv];
    /// The accident probability per crossing at each grid speed, with its 95 % interval.
    CrossingProbability "crossing-probability" "crossing_probability", cached true, request::CrossingProbabilityRequest => decision::CrossingProbabilityPlan => response::CrossingProbabilityResponse, decision::plan_crossing_probability, decision::run_crossing_probability, [render::crossing_probability_svg, render::crossing_probability_csv];
    /// The characteristic wind curve: the lowest gust with an accident at each vehicle speed.
    CharacteristicWind "characteristic-wind" "characteristic_wind", cached true, request::CharacteristicWindRequest => decision::CharacteristicWindPlan => response::CharacteristicWindResponse, decision::plan_characteristic_wind, decision::run_characteristic_wind, [render::characteristic_wind_svg, render::characteristic_wind_csv];
    /// The speed limit per vehicle class for a gust, or the restriction table of a gust ladder.
    SpeedLimits "speed-limits" "speed_limits", cached true, request::SpeedLimitsRequest => decision::SpeedLimitsPlan => response::SpeedLimitsResponse, decision::plan_speed_limits, decision::run_speed_limits, [render::speed_limits_svg, render::speed_limits_csv];
}
