//! The HTTP handlers: thin shells over [`crate::api::operation`].
//!
//! Each solver endpoint runs parse → validate → canonical key → cache → pool → solve →
//! serialise, each step in one place (this file: `serve` and the steps it calls). The
//! handlers themselves are grouped by what they serve: the seven operations (`operations`),
//! the bridge sites (`sites`), and the fleet, health and metrics (`reference`).

mod operations;
mod record;
mod reference;
mod sites;

pub use operations::*;
pub use record::*;
pub use reference::*;
pub use sites::*;

use std::time::Instant;

use axum::body::Bytes;
use axum::extract::Query;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::AppState;
use super::cache::Lookup;
use super::error::{AppError, Problem};
use super::format::{self, FormatQuery, OutputFormat, Renderers};
use super::pool::{PoolError, Work};
use crate::api::budget::Plan;
use crate::api::error::parse;
use crate::api::operation::{self, Operation};
use crate::api::{ApiError, budget};
use crate::model::simulate::Cancel;

/// Whether reading the body failed on `server.body_read_timeout_s`.
fn is_body_timeout(rejection: &BytesRejection) -> bool {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(rejection);
    while let Some(e) = source {
        if e.is::<tower_http::timeout::TimeoutError>() {
            return true;
        }
        source = e.source();
    }
    false
}

fn body_error(state: &AppState) -> impl Fn(BytesRejection) -> AppError + '_ {
    move |rejection| {
        if is_body_timeout(&rejection) {
            AppError::BodyTimedOut {
                limit_s: state.config.server.body_read_timeout_s,
            }
        } else if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
            AppError::PayloadTooLarge {
                limit_bytes: state.config.server.body_limit_bytes,
            }
        } else {
            AppError::Api(ApiError::Malformed(crate::api::FieldError::new(
                "body",
                rejection.body_text(),
                None,
            )))
        }
    }
}

/// The opening of an answer that came from the cache, and of one that went into it: spliced
/// in front of the stored object's fields.
const CACHED_HIT: &[u8] = b"{\"cached\":true,";
const CACHED_MISS: &[u8] = b"{\"cached\":false,";

fn json_response(body: Bytes, cache: Option<Lookup>) -> Response {
    let mut response = match cache {
        Some(lookup) if body.first() == CACHED_HIT.first() => {
            let flag = if lookup == Lookup::Hit { CACHED_HIT } else { CACHED_MISS };
            let mut out = Vec::with_capacity(body.len() + flag.len());
            out.extend_from_slice(flag);
            out.extend_from_slice(&body[1..]);
            out.into_response()
        }
        _ => body.into_response(),
    };
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    with_cache_header(response, cache)
}

/// Adds `x-cache: hit|miss` when the answer went through the cache.
fn with_cache_header(mut response: Response, cache: Option<Lookup>) -> Response {
    if let Some(lookup) = cache {
        response.headers_mut().insert(
            "x-cache",
            HeaderValue::from_static(if lookup == Lookup::Hit { "hit" } else { "miss" }),
        );
    }
    response
}

/// The moment a request arriving now must be answered by: `server.request_timeout_s` on.
fn deadline_of(state: &AppState) -> Instant {
    Instant::now() + std::time::Duration::from_secs_f64(state.config.server.request_timeout_s)
}

fn timed_out(state: &AppState) -> AppError {
    state.metrics.timed_out();
    AppError::TimedOut {
        limit_s: state.config.server.request_timeout_s,
    }
}

/// Runs `job`, of worst-case `cost_steps`, in the bounded pool by the request's `deadline`:
/// solver runs and the drawing of charts and tables (cost 0) alike, so that no request's work
/// escapes the pool's bound.
async fn pooled<R, F>(
    state: &AppState,
    what: &'static str,
    deadline: Instant,
    work: Work,
    job: F,
) -> Result<R, AppError>
where
    R: Send + 'static,
    F: FnOnce(Cancel) -> R + Send + 'static,
{
    let timeout = deadline.saturating_duration_since(Instant::now());
    match state.pool.run_on(work, timeout, job).await {
        Ok(value) => Ok(value),
        Err(PoolError::Full) => {
            state.metrics.rejected();
            Err(AppError::Overloaded { retry_after_s: 1 })
        }
        Err(PoolError::TimedOut) => Err(timed_out(state)),
        Err(PoolError::Panicked) => {
            state.metrics.panicked();
            tracing::error!(operation = what, "a pool job panicked");
            Err(AppError::Internal)
        }
    }
}

/// Runs a job on the lane `work` takes (solver work of its worst-case steps, or a live call) by
/// the request's `deadline` and serialises its answer, counting what happened.
async fn solve<T, F>(
    state: &AppState,
    operation: &'static str,
    deadline: Instant,
    work: Work,
    job: F,
) -> Result<Bytes, AppError>
where
    T: Serialize,
    F: FnOnce(&Cancel) -> Result<T, ApiError> + Send + 'static,
{
    let fault = state.fault.clone();
    let (answer, solve) = pooled(state, operation, deadline, work, move |cancel| {
        fault.fire(operation);
        let started = std::time::Instant::now();
        let answer = job(&cancel);
        let solve = started.elapsed();
        (answer.map(|r| serde_json::to_vec(&r).unwrap_or_default()), solve)
    })
    .await?;
    state.metrics.solver_run(operation, solve);
    Ok(Bytes::from(answer?))
}

/// The cached path of every solver endpoint but `/simulate`: the JSON answer and whether it
/// was a hit. A request that waits for an identical one's run keeps its own `deadline`: if the
/// other's client leaves and this request takes the run over, the time it already waited counts.
async fn cached<P, T, F>(
    state: &AppState,
    operation: &'static str,
    deadline: Instant,
    plan: P,
    run: F,
) -> Result<(Bytes, Lookup), AppError>
where
    P: Plan + Send + 'static,
    T: Serialize,
    F: FnOnce(&P, &Cancel) -> Result<T, ApiError> + Send + 'static,
{
    let key = format!("{operation}:{}", plan.canonical_key());
    let cost = budget::allowance(&plan, &state.ctx.limits);
    let lookup = state.cache.get_or_compute(
        key,
        solve(state, operation, deadline, Work::Solver(cost), move |cancel| {
            run(&plan, cancel)
        }),
    );
    let (body, lookup) = tokio::time::timeout_at(deadline.into(), lookup)
        .await
        .map_err(|_| timed_out(state))?
        .map_err(|e| (*e).clone())?;
    match lookup {
        Lookup::Hit => state.metrics.cache_hit(operation),
        Lookup::Miss => state.metrics.cache_miss(operation),
    }
    Ok((body, lookup))
}

/// Every format: JSON, SVG and CSV.
const ALL_FORMATS: &[OutputFormat] = &[OutputFormat::Json, OutputFormat::Svg, OutputFormat::Csv];

/// The formats of an operation with no renderers: JSON (e.g. `/accident-speed`: one number has
/// no chart; `/sweep` draws them). The document narrows such a route's `format` parameter to
/// these (`router::openapi_for`).
pub const JSON_ONLY: &[OutputFormat] = &[OutputFormat::Json];

/// The answer format of a request (the query parameter, then `Accept`).
fn format_of(
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: &HeaderMap,
    allowed: &[OutputFormat],
) -> Result<OutputFormat, AppError> {
    let query = query.map_err(|r| {
        AppError::Api(ApiError::Malformed(crate::api::FieldError::new(
            "format",
            r.body_text(),
            Some("json, svg, csv".into()),
        )))
    })?;
    format::negotiate(query.format, headers, allowed)
}

/// The answer as JSON (with the `cached` flag) or drawn as SVG or CSV in the pool.
async fn answer<T>(
    state: &AppState,
    deadline: Instant,
    json: Bytes,
    cache: Option<Lookup>,
    format: OutputFormat,
    renderers: Option<Renderers<T>>,
) -> Result<Response, AppError>
where
    T: serde::de::DeserializeOwned + Send + 'static,
{
    // Formats other than JSON were negotiated only for an operation that draws its answers.
    let (OutputFormat::Svg | OutputFormat::Csv, Some(renderers)) = (format, renderers) else {
        return Ok(json_response(json, cache));
    };
    let drawn = pooled(state, "render", deadline, Work::Solver(0.0), move |_| {
        format::draw(&json, format, &renderers)
    })
    .await?;
    let text = drawn.map_err(|e| {
        tracing::error!(error = %e, "rendering an answer failed");
        AppError::Internal
    })?;
    Ok(with_cache_header(format::drawn_response(text, format), cache))
}

/// A request as it arrived.
pub struct Incoming {
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
}

/// negotiate → (the answer of these very bytes →) parse → validate → (cache →) pool → solve →
/// render, for every operation
/// ([`Operation`]): the one path a request takes.
async fn serve<O: Operation>(state: &AppState, incoming: Incoming) -> Result<Response, AppError>
where
    O::Answer: Serialize,
{
    let deadline = deadline_of(state);
    let renderers = O::renderers();
    let allowed = if renderers.is_some() { ALL_FORMATS } else { JSON_ONLY };
    let format = format_of(incoming.query, &incoming.headers, allowed)?;
    let body = incoming.body.map_err(body_error(state))?;
    if O::CACHED
        && let Some(json) = state.cache.answer_of_request(O::LABEL, &body).await
    {
        // A body answered before, byte for byte: its answer, without parsing it again.
        state.metrics.cache_hit(O::LABEL);
        return answer(state, deadline, json, Some(Lookup::Hit), format, renderers).await;
    }
    let request: O::Request = parse(&body)?;
    let plan = O::plan(&request, &state.ctx)?;
    let limits = state.ctx.limits;
    if O::CACHED {
        let run = move |plan: &O::Plan, cancel: &Cancel| operation::run_within::<O>(plan, &limits, cancel);
        let (json, lookup) = cached(state, O::LABEL, deadline, plan, run).await?;
        state.cache.remember_request(O::LABEL, body, json.clone()).await;
        answer(state, deadline, json, Some(lookup), format, renderers).await
    } else {
        let cost = budget::allowance(&plan, &limits);
        let run = move |cancel: &Cancel| operation::run_within::<O>(&plan, &limits, cancel);
        let json = solve(state, O::LABEL, deadline, Work::Solver(cost), run).await?;
        answer(state, deadline, json, None, format, renderers).await
    }
}

/// The error answers every solver endpoint documents.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a description for the OpenAPI document, never constructed
enum SolverErrors {
    /// The body is not JSON or does not fit the request's shape.
    #[response(status = 400, content_type = "application/problem+json")]
    Malformed(Problem),
    /// The `format` (or the `Accept` header) asks for a format this route does not give.
    #[response(status = 406, content_type = "application/problem+json")]
    NotAcceptable(Problem),
    /// The body did not arrive whole within `server.body_read_timeout_s`.
    #[response(status = 408, content_type = "application/problem+json")]
    BodyTimedOut(Problem),
    /// The body is larger than the configured limit.
    #[response(status = 413, content_type = "application/problem+json")]
    TooLarge(Problem),
    /// The body is not declared `application/json`.
    #[response(status = 415, content_type = "application/problem+json")]
    UnsupportedMediaType(Problem),
    /// A field is out of range, the model cannot answer these inputs, or the request's
    /// worst-case work is over the configured budget (`urn:gustlimit:problem:over-budget`,
    /// naming the field that makes it large; `limits.max_steps_per_request`,
    /// `limits.max_road_points_per_request`).
    #[response(status = 422, content_type = "application/problem+json")]
    Invalid(Problem),
    /// The solver queue is full, the answer budget is taken, or the request ran out of time.
    #[response(status = 503, content_type = "application/problem+json",
        headers(("retry-after" = u64, description = "Seconds to wait before retrying")))]
    Unavailable(Problem),
    /// The solver failed; the error is logged.
    #[response(status = 500, content_type = "application/problem+json")]
    Internal(Problem),
}
