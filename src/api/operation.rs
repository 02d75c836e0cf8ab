//! What an operation is: its names, its request, plan and answer, how it validates and runs,
//! and how its answer is drawn. The command line ([`crate::cli`]) and the service's handlers
//! run any [`Operation`] the same way. Each operation's file (under `ops/` or `decision/`)
//! holds its plan and run and its `impl Operation`; [`crate::api::catalog`] lists them.

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::budget::{self, Plan};
use super::error::ApiError;
use super::limits::{Context, Limits};
use super::render::Renderers;
use crate::model::ModelError;
use crate::model::simulate::Cancel;

/// An operation of the service and the command line.
pub trait Operation: 'static {
    /// The route without its slash (`accident-speed`), which is also the CLI subcommand.
    const NAME: &'static str;
    /// One line on what it answers, the command line's help (the list's doc comment for it, as
    /// written: [`crate::api::catalog::OperationInfo::about`] is it trimmed).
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
