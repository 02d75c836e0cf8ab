//! One definition per operation (issue 13): its names, its request, plan and answer, how it
//! validates and runs, and how its answer is drawn. The command line ([`crate::cli`]) and the
//! service's handlers run any [`Operation`] the same way. Each operation's file (under `ops/` or
//! `decision/`) holds its plan and run and its `impl Operation`; [`all`] and [`visit`] list them.

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::ops::Plan;
use super::render::Renderers;
use super::{ApiError, Context, Limits, budget, decision, ops};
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

/// Every operation, in the order of the service's routes and the command line's subcommands:
/// the one list that names them (an operation is its file under `ops/` or `decision/`, a line
/// here and in [`visit`], its handler and route in the service).
pub fn all() -> Vec<OperationInfo> {
    vec![
        OperationInfo::of::<ops::Simulate>(),
        OperationInfo::of::<ops::AccidentSpeed>(),
        OperationInfo::of::<ops::Sweep>(),
        OperationInfo::of::<decision::AccidentProbability>(),
        OperationInfo::of::<decision::CrossingProbability>(),
        OperationInfo::of::<decision::CharacteristicWind>(),
        OperationInfo::of::<decision::SpeedLimits>(),
    ]
}

/// What `visitor` does with the operation named `name` ([`Operation::NAME`]); `None` for a
/// name that is no operation's.
pub fn visit<V: Visitor>(name: &str, visitor: V) -> Option<V::Output> {
    Some(match name {
        n if n == ops::Simulate::NAME => visitor.visit::<ops::Simulate>(),
        n if n == ops::AccidentSpeed::NAME => visitor.visit::<ops::AccidentSpeed>(),
        n if n == ops::Sweep::NAME => visitor.visit::<ops::Sweep>(),
        n if n == decision::AccidentProbability::NAME => visitor.visit::<decision::AccidentProbability>(),
        n if n == decision::CrossingProbability::NAME => visitor.visit::<decision::CrossingProbability>(),
        n if n == decision::CharacteristicWind::NAME => visitor.visit::<decision::CharacteristicWind>(),
        n if n == decision::SpeedLimits::NAME => visitor.visit::<decision::SpeedLimits>(),
        _ => return None,
    })
}
