//! The HTTP handlers: thin shells over [`crate::api::ops`].
//!
//! Each solver endpoint runs parse → validate → canonical key → cache → pool → solve →
//! serialise, each step in one place.

use std::time::Instant;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use super::AppState;
use super::cache::Lookup;
use super::error::{AppError, Problem};
use super::format::{self, FormatQuery, OutputFormat, Renderers};
use super::pool::PoolError;
use crate::api::ApiError;
use crate::api::decision;
use crate::api::error::parse;
use crate::api::fleet::{self, ParameterInfo};
use crate::api::operation::Operation;
use crate::api::ops::{self, Plan};
use crate::api::request::{
    AccidentProbabilityRequest, AccidentSpeedRequest, CharacteristicWindRequest, CrossingProbabilityRequest,
    SimulateRequest, SpeedLimitsRequest, SweepRequest,
};
use crate::api::response::{
    AccidentProbabilityResponse, AccidentSpeedResponse, CharacteristicWindResponse, CrossingProbabilityResponse,
    SimulateResponse, SpeedLimitsResponse, SweepResponse,
};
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

fn json_response(body: Bytes, cache: Option<Lookup>) -> Response {
    let mut response = match cache {
        // `{"cached":…,` spliced in front of the stored object's fields.
        Some(lookup) if body.first() == Some(&b'{') => {
            let flag: &[u8] = if lookup == Lookup::Hit {
                b"{\"cached\":true,"
            } else {
                b"{\"cached\":false,"
            };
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
    cost_steps: f64,
    job: F,
) -> Result<R, AppError>
where
    R: Send + 'static,
    F: FnOnce(Cancel) -> R + Send + 'static,
{
    let timeout = deadline.saturating_duration_since(Instant::now());
    match state.pool.run(cost_steps, timeout, job).await {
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

/// Runs a solver job of worst-case `cost_steps` in the pool by the request's `deadline` and
/// serialises its answer, counting what happened.
async fn solve<T, F>(
    state: &AppState,
    operation: &'static str,
    deadline: Instant,
    cost_steps: f64,
    job: F,
) -> Result<Bytes, AppError>
where
    T: Serialize,
    F: FnOnce(&Cancel) -> Result<T, ApiError> + Send + 'static,
{
    let fault = state.fault.clone();
    let (answer, solve) = pooled(state, operation, deadline, cost_steps, move |cancel| {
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
    let cost = plan.work().steps;
    let lookup = state.cache.get_or_compute(
        key,
        solve(state, operation, deadline, cost, move |cancel| run(&plan, cancel)),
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
/// no chart; `/sweep` draws them).
pub const JSON_ONLY: &[OutputFormat] = &[OutputFormat::Json];

/// The routes whose `format` parameter takes fewer than every format, for the document: those
/// whose operation has no renderers.
pub const NARROW_FORMATS: &[(&str, &[OutputFormat])] = &[("/accident-speed", JSON_ONLY)];

/// The answers that go through the cache, by schema: their JSON carries the service's
/// `cached` flag ([`json_response`] writes it; the document states it, `router::openapi_for`).
pub const CACHED_ANSWERS: &[&str] = &[
    "AccidentSpeedResponse",
    "SweepResponse",
    "AccidentProbabilityResponse",
    "CharacteristicWindResponse",
    "CrossingProbabilityResponse",
    "SpeedLimitsResponse",
];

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
    let drawn = pooled(state, "render", deadline, 0.0, move |_| {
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

/// negotiate → parse → validate → (cache →) pool → solve → render, for every operation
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
    let request: O::Request = parse(&body)?;
    let plan = O::plan(&request, &state.ctx)?;
    if O::CACHED {
        let (json, lookup) = cached(state, O::LABEL, deadline, plan, O::run).await?;
        answer(state, deadline, json, Some(lookup), format, renderers).await
    } else {
        let cost = plan.work().steps;
        let json = solve(state, O::LABEL, deadline, cost, move |cancel| O::run(&plan, cancel)).await?;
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

/// An operation's handler: its OpenAPI description (a `#[utoipa::path]` attribute, which must
/// sit on a function) and a body that hands the request to [`serve`]. What varies is written
/// once per operation: route, tag, request and answer, the formats it gives, whether answers are
/// cached (the `x-cache` header), and the description of its 200 answer.
macro_rules! operation_handler {
    (@handler $(#[$attr:meta])* $name:ident => $op:ty) => {
        $(#[$attr])*
        pub async fn $name(
            State(state): State<AppState>,
            query: Result<Query<FormatQuery>, QueryRejection>,
            headers: HeaderMap,
            body: Result<Bytes, BytesRejection>,
        ) -> Result<Response, AppError> {
            serve::<$op>(&state, Incoming { query, headers, body }).await
        }
    };
    ($(#[$doc:meta])* $name:ident => $op:ty: POST $path:literal, tag $tag:literal, $request:ident => $answer:ident [json] cached, $description:literal) => {
        operation_handler!(@handler $(#[$doc])*
            #[utoipa::path(post, path = $path, tag = $tag, params(FormatQuery),
                request_body(content = $request, content_type = "application/json"),
                responses(
                    (status = 200, description = $description, body = $answer,
                        headers(("x-cache" = String, description = "`hit` or `miss`"))),
                    SolverErrors,
                ))]
            $name => $op);
    };
    ($(#[$doc:meta])* $name:ident => $op:ty: POST $path:literal, tag $tag:literal, $request:ident => $answer:ident [json svg csv] cached, $description:literal) => {
        operation_handler!(@handler $(#[$doc])*
            #[utoipa::path(post, path = $path, tag = $tag, params(FormatQuery),
                request_body(content = $request, content_type = "application/json"),
                responses(
                    (status = 200, description = $description,
                        content(($answer = "application/json"), (String = "image/svg+xml"), (String = "text/csv")),
                        headers(("x-cache" = String, description = "`hit` or `miss`"))),
                    SolverErrors,
                ))]
            $name => $op);
    };
    ($(#[$doc:meta])* $name:ident => $op:ty: POST $path:literal, tag $tag:literal, $request:ident => $answer:ident [json svg csv], $description:literal) => {
        operation_handler!(@handler $(#[$doc])*
            #[utoipa::path(post, path = $path, tag = $tag, params(FormatQuery),
                request_body(content = $request, content_type = "application/json"),
                responses(
                    (status = 200, description = $description,
                        content(($answer = "application/json"), (String = "image/svg+xml"), (String = "text/csv"))),
                    SolverErrors,
                ))]
            $name => $op);
    };
}

operation_handler! {
    /// The accident vehicle speed of one gust speed (SPEC §1; Xu & Guo 2003).
    accident_speed => ops::AccidentSpeed: POST "/accident-speed", tag "solver", AccidentSpeedRequest => AccidentSpeedResponse [json] cached,
    "The lowest grid speed with an accident, its type, and every constant used. `cached` and the `x-cache` header say whether it came from the cache."
}

operation_handler! {
    /// Accident speeds over gust speeds × road classes × suspension scales (like the paper's Figs. 9–10).
    sweep => ops::Sweep: POST "/sweep", tag "solver", SweepRequest => SweepResponse [json svg csv] cached,
    "One row per combination: road class, then suspension scale, then gust speed."
}

operation_handler! {
    /// Monte Carlo over road seeds: quantiles and distribution of the accident speed of one gust.
    accident_probability => decision::AccidentProbability: POST "/accident-probability", tag "decision", AccidentProbabilityRequest => AccidentProbabilityResponse [json svg csv] cached,
    "The accident speed of every road seed, its quantiles, and the share of roads with an accident at or below each grid speed."
}

operation_handler! {
    /// The accident probability per crossing: at each grid speed, over road realisations and gust
    /// entry points along each, the share of crossings with an accident in the window.
    crossing_probability => decision::CrossingProbability: POST "/crossing-probability", tag "decision", CrossingProbabilityRequest => CrossingProbabilityResponse [json svg csv] cached,
    "P(v) at every grid speed with its 95 % Wilson interval, the count of each accident type, the sample size, an entry to rerun, and the safe speed under the acceptable probability."
}

operation_handler! {
    /// The characteristic wind curve: the lowest gust speed with an accident at each vehicle speed.
    characteristic_wind => decision::CharacteristicWind: POST "/characteristic-wind", tag "decision", CharacteristicWindRequest => CharacteristicWindResponse [json svg csv] cached,
    "One critical gust per vehicle speed, with its accident type."
}

operation_handler! {
    /// The speed limit per vehicle class for the gust now, or a bridge's restriction table for a
    /// ladder of gust bands.
    speed_limits => decision::SpeedLimits: POST "/speed-limits", tag "decision", SpeedLimitsRequest => SpeedLimitsResponse [json svg csv] cached,
    "Per gust band and class: the posted limit (rounded down to the signage step) or `closed`, the accident that binds, and each traffic direction's answer."
}

operation_handler! {
    /// Time histories of every DOF and contact force at one vehicle speed, with a summary.
    simulate => ops::Simulate: POST "/simulate", tag "solver", SimulateRequest => SimulateResponse [json svg csv],
    "Time histories (from gust entry) and summary; `output.decimation` keeps it small."
}

/// A vehicle class of the fleet and its parameters.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct VehiclePreset {
    /// The name to use in `vehicle.preset`.
    pub name: String,
    pub description: String,
    /// Where the parameters come from.
    pub source: String,
    /// The suspension scale the class uses unless a request sets one.
    pub suspension_scale: f64,
    /// Every parameter, with unit and allowed range; override any by name in `vehicle.parameters`.
    pub parameters: Vec<ParameterInfo>,
}

/// The fleet.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct VehiclesResponse {
    pub presets: Vec<VehiclePreset>,
}

/// The vehicle classes of the fleet (files under `config/vehicles/`, or the folder `fleet.dir`).
#[utoipa::path(get, path = "/vehicles", tag = "reference", responses((status = 200, description = "The vehicle classes.", body = VehiclesResponse)))]
pub async fn list_vehicles(State(state): State<AppState>) -> axum::Json<VehiclesResponse> {
    let presets = state
        .ctx
        .fleet
        .classes()
        .map(|c| VehiclePreset {
            name: c.name.clone(),
            description: c.description.clone(),
            source: c.source.clone(),
            suspension_scale: c.suspension_scale,
            parameters: fleet::parameter_info(&c.parameters),
        })
        .collect();
    axum::Json(VehiclesResponse { presets })
}

/// A health or readiness status.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Status {
    /// `ok` or `ready`.
    pub status: String,
}

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "operations", responses((status = 200, description = "Alive.", body = Status)))]
pub async fn healthz() -> axum::Json<Status> {
    axum::Json(Status { status: "ok".into() })
}

/// Readiness: 503 once shutdown has begun.
#[utoipa::path(get, path = "/readyz", tag = "operations", responses(
    (status = 200, description = "Ready for traffic.", body = Status),
    (status = 503, description = "Shutting down.", body = Problem, content_type = "application/problem+json"),
))]
pub async fn readyz(State(state): State<AppState>) -> Result<axum::Json<Status>, AppError> {
    if state.is_ready() {
        Ok(axum::Json(Status { status: "ready".into() }))
    } else {
        Err(AppError::ShuttingDown)
    }
}

/// Prometheus metrics: requests and latencies by route and status, solver runs, cache hits
/// and misses, queue depth.
#[utoipa::path(get, path = "/metrics", tag = "operations", responses((status = 200, description = "The metrics in the OpenMetrics text format (prometheus-client), which Prometheus scrapes.", body = String, content_type = "application/openmetrics-text")))]
pub async fn metrics(State(state): State<AppState>) -> Response {
    let text = state.metrics.render(state.gauges());
    ([(header::CONTENT_TYPE, super::metrics::CONTENT_TYPE)], text).into_response()
}

/// The sites (`GET /sites`).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SitesResponse {
    pub sites: Vec<crate::api::sites::SiteInfo>,
}

/// The bridges of the service (files under `config/sites/`, or the folder `sites.dir`).
#[utoipa::path(get, path = "/sites", tag = "sites", responses((status = 200, description = "Every site: its file as loaded, and whether its restriction table is computed yet.", body = SitesResponse)))]
pub async fn list_sites(State(state): State<AppState>) -> axum::Json<SitesResponse> {
    axum::Json(SitesResponse {
        sites: crate::api::sites::list(&state.sites),
    })
}

/// The error answers the site routes add to the solver routes'.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a description for the OpenAPI document, never constructed
enum SiteErrors {
    /// No site of that name.
    #[response(status = 404, content_type = "application/problem+json")]
    NoSuchSite(Problem),
    /// The request conflicts with the state it carries (`urn:gustlimit:problem:state-conflict`):
    /// a reading older than the one before it, or a state this service did not issue for this
    /// site.
    #[response(status = 409, content_type = "application/problem+json")]
    Conflict(Problem),
}

/// The site a path names, or 404.
fn site_of(state: &AppState, name: SiteName) -> Result<std::sync::Arc<crate::api::sites::Site>, AppError> {
    let name = name.map(|p| p.0).unwrap_or_default();
    state.sites.get(&name).cloned().ok_or_else(|| AppError::NoSuchSite {
        name: name.chars().take(64).collect(),
        allowed: state
            .sites
            .iter()
            .map(|s| s.file.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// The worst-case work of a site request: its readings for every class, and, while the site's
/// table is not computed yet, the advisory runs that compute it.
fn site_cost(site: &crate::api::sites::Site, readings: usize, state: &AppState) -> f64 {
    let classes = site.file.vehicle_classes.len() as f64;
    let table = if site.is_warm() {
        0.0
    } else {
        crate::api::sites::table_work(&site.file, &state.ctx)
    };
    readings as f64 * classes + table
}

/// A site route's `{name}` as it arrived.
type SiteName = Result<axum::extract::Path<String>, axum::extract::rejection::PathRejection>;

/// What a site route does with a request: how it reads the body, how many readings (or sectors)
/// it holds for the cost, the operation it runs, and the formats it answers in.
struct SiteRoute<R, A> {
    operation: &'static str,
    formats: &'static [OutputFormat],
    renderers: Option<Renderers<A>>,
    read: fn(&Bytes, &HeaderMap) -> Result<R, ApiError>,
    readings: fn(&R) -> usize,
    run: fn(&crate::api::sites::Site, &R, &crate::api::Context) -> Result<A, ApiError>,
}

/// site → negotiate → read → pool → run → answer, for every site route.
async fn serve_site<R, A>(
    state: &AppState,
    name: SiteName,
    incoming: Incoming,
    route: SiteRoute<R, A>,
) -> Result<Response, AppError>
where
    R: Send + 'static,
    A: Serialize + serde::de::DeserializeOwned + Send + 'static,
{
    let deadline = deadline_of(state);
    let site = site_of(state, name)?;
    let format = format_of(incoming.query, &incoming.headers, route.formats)?;
    let body = incoming.body.map_err(body_error(state))?;
    let request = (route.read)(&body, &incoming.headers)?;
    let cost = site_cost(&site, (route.readings)(&request), state);
    let (ctx, run) = (state.ctx.clone(), route.run);
    let json = solve(state, route.operation, deadline, cost, move |_| {
        run(&site, &request, &ctx)
    })
    .await?;
    answer(state, deadline, json, None, format, route.renderers).await
}

/// The postings in force after new readings: the live call of a bridge's control room. Stateless:
/// pass back the `state` of the last answer with the readings since.
#[utoipa::path(
    post,
    path = "/sites/{name}/postings",
    tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    request_body(content = crate::api::sites::PostingsRequest, content_type = "application/json"),
    responses(
        (status = 200, description = "The posting in force per class, every change the readings caused, whether the feed was stale, and the state to pass back.", body = crate::api::sites::PostingsResponse),
        SiteErrors,
        SolverErrors,
    )
)]
pub async fn site_postings(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    let route = SiteRoute {
        operation: "site_postings",
        formats: JSON_ONLY,
        renderers: None,
        read: |body, _| parse(body),
        readings: |r: &crate::api::sites::PostingsRequest| r.readings.len(),
        run: crate::api::sites::postings,
    };
    serve_site(&state, name, Incoming { query, headers, body }, route).await
}

/// A wind record replayed for a site: every change of posting per class, the hours at each
/// posting in all, per month and per year, and the gust trace; as JSON, an SVG chart or a CSV of
/// the changes. The record is JSON readings or a CSV file (`text/csv`: `time,gust_ms,
/// direction_from_deg`, `mean_ms` for a mean speed, or NREL's TMY3 columns).
#[utoipa::path(
    post,
    path = "/sites/{name}/replay",
    tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`)."), FormatQuery),
    // The CSV form is stated in words: client generators (openapi-python-client) take no
    // `text/csv` body, and a CSV is a string to a schema anyway.
    request_body(
        content = crate::api::sites::ReplayRequest,
        content_type = "application/json",
        description = "The readings as JSON; or the CSV file itself, sent as `text/csv`: a header `time,gust_ms,direction_from_deg` (or `mean_ms` for mean speeds), or NREL's TMY3 columns `date_mm_dd_yyyy,hour_ending_lst,wind_speed_ms,wind_direction_deg` (hourly means, local standard time). A bad header or row is a 422 naming the line."
    ),
    responses(
        (status = 200, description = "Every change of posting per class, the hours at each posting (in all, per month, per year), the band tops and the gust trace.", content((crate::api::sites::ReplayResponse = "application/json"), (String = "image/svg+xml"), (String = "text/csv"))),
        SiteErrors,
        SolverErrors,
    )
)]
pub async fn site_replay(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    use crate::api::sites::Record;
    let route = SiteRoute {
        operation: "site_replay",
        formats: ALL_FORMATS,
        renderers: Some(Renderers {
            svg: crate::api::render::replay_svg,
            csv: crate::api::render::replay_csv,
        }),
        read: |body, headers| {
            Ok(if super::router::declares_csv(headers) {
                Record::Csv(String::from_utf8_lossy(body).into_owned())
            } else {
                Record::Readings(parse::<crate::api::sites::ReplayRequest>(body)?.readings)
            })
        },
        // A CSV row is at least `t,g,d\n`: its lines bound its readings.
        readings: |record| match record {
            Record::Readings(r) => r.len(),
            Record::Csv(text) => text.lines().count(),
        },
        run: crate::api::sites::replay,
    };
    serve_site(&state, name, Incoming { query, headers, body }, route).await
}

/// The expected hours per year at each posting per class from a wind climate: per direction
/// sector, its share of the hours and the Weibull distribution of its hourly mean. No
/// hysteresis (a statistical climate has no persistence): the stricter postings' hours are a
/// lower bound.
#[utoipa::path(
    post,
    path = "/sites/{name}/climate",
    tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    request_body(content = crate::api::sites::ClimateRequest, content_type = "application/json"),
    responses(
        (status = 200, description = "Per class, the expected hours per year at each posting, least strict first, with the gust factor used.", body = crate::api::sites::ClimateResponse),
        SiteErrors,
        SolverErrors,
    )
)]
pub async fn site_climate(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    let route = SiteRoute {
        operation: "site_climate",
        formats: JSON_ONLY,
        renderers: None,
        read: |body, _| parse(body),
        readings: |r: &crate::api::sites::ClimateRequest| r.sectors.len(),
        run: crate::api::sites::climate,
    };
    serve_site(&state, name, Incoming { query, headers, body }, route).await
}
