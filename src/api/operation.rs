//! One definition per operation (issue 13): its names, its request, plan and answer, how it
//! validates and runs, and how its answer is drawn. The command line ([`crate::cli`]) and the
//! service's handlers run any [`Operation`] the same way; each operation's file implements it
//! beside its plan and run.

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::ops::Plan;
use super::render::Renderers;
use super::{ApiError, Context};
use crate::model::simulate::Cancel;

/// An operation of the service and the command line.
pub trait Operation: 'static {
    /// The route without its slash (`accident-speed`), which is also the CLI subcommand.
    const NAME: &'static str;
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

/// Parses, validates and runs `body` as operation `O`.
pub fn answer<O: Operation>(body: &[u8], ctx: &Context, cancel: &Cancel) -> Result<O::Answer, ApiError> {
    let request: O::Request = super::error::parse(body)?;
    O::run(&O::plan(&request, ctx)?, cancel)
}

/// Implements [`Operation`] for a unit struct from its plan and run functions.
macro_rules! operation {
    (
        $(#[$doc:meta])*
        $name:ident, $route:literal, $label:literal, cached = $cached:literal,
        $request:ty => $plan:ty => $answer:ty,
        plan = $plan_fn:path, run = $run_fn:path,
        renderers = $renderers:expr
    ) => {
        $(#[$doc])*
        pub struct $name;

        impl $crate::api::operation::Operation for $name {
            const NAME: &'static str = $route;
            const LABEL: &'static str = $label;
            const CACHED: bool = $cached;
            type Request = $request;
            type Plan = $plan;
            type Answer = $answer;

            fn plan(request: &$request, ctx: &$crate::api::Context) -> Result<$plan, $crate::api::ApiError> {
                $plan_fn(request, ctx)
            }

            fn run(plan: &$plan, cancel: &$crate::model::simulate::Cancel) -> Result<$answer, $crate::api::ApiError> {
                $run_fn(plan, cancel)
            }

            fn renderers() -> Option<$crate::api::render::Renderers<$answer>> {
                $renderers
            }
        }
    };
}
pub(crate) use operation;
