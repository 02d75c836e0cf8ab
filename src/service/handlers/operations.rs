//! The seven operations' handlers. Each is its OpenAPI description (a `#[utoipa::path]`
//! attribute, which must sit on a function: the route, tag, request and answer, and the
//! description of its 200 answer) and a body that hands the request to [`super::serve`]. What
//! the operation's definition already says — whether it is cached (the `cached` flag and the
//! `x-cache` header) and whether it draws SVG and CSV — `router::openapi_for` adds from
//! [`crate::api::catalog::all`].

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::http::HeaderMap;
use axum::response::Response;

use super::{AppError, AppState, FormatQuery, Incoming, SolverErrors, serve};
use crate::api::request::{
    AccidentProbabilityRequest, AccidentSpeedRequest, CharacteristicWindRequest, CrossingProbabilityRequest,
    SimulateRequest, SpeedLimitsRequest, SweepRequest,
};
use crate::api::response::{
    AccidentProbabilityResponse, AccidentSpeedResponse, CharacteristicWindResponse, CrossingProbabilityResponse,
    SimulateResponse, SpeedLimitsResponse, SweepResponse,
};
use crate::api::{decision, ops};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// The accident vehicle speed of one gust speed (docs/model.md §1; Xu & Guo 2003).
#[utoipa::path(post, path = "/accident-speed", tag = "solver", params(FormatQuery),
    request_body(content = AccidentSpeedRequest, content_type = "application/json"),
    responses((status = 200, description = "The lowest grid speed with an accident, its type, and every constant used. `cached` and the `x-cache` header say whether it came from the cache.", body = AccidentSpeedResponse), SolverErrors))]
pub async fn accident_speed(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<ops::AccidentSpeed>(&state, Incoming { query, headers, body }).await
}

/// Accident speeds over gust speeds × road classes × suspension scales (like the paper's Figs. 9–10).
#[utoipa::path(post, path = "/sweep", tag = "solver", params(FormatQuery),
    request_body(content = SweepRequest, content_type = "application/json"),
    responses((status = 200, description = "One row per combination: road class, then suspension scale, then gust speed.", body = SweepResponse), SolverErrors))]
pub async fn sweep(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<ops::Sweep>(&state, Incoming { query, headers, body }).await
}

/// Monte Carlo over road seeds: quantiles and distribution of the accident speed of one gust.
#[utoipa::path(post, path = "/accident-probability", tag = "decision", params(FormatQuery),
    request_body(content = AccidentProbabilityRequest, content_type = "application/json"),
    responses((status = 200, description = "The accident speed of every road seed, its quantiles, and the share of roads with an accident at or below each grid speed.", body = AccidentProbabilityResponse), SolverErrors))]
pub async fn accident_probability(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<decision::AccidentProbability>(&state, Incoming { query, headers, body }).await
}

/// The accident probability per crossing: at each grid speed, over road realisations and gust
/// entry points along each, the share of crossings with an accident in the window.
#[utoipa::path(post, path = "/crossing-probability", tag = "decision", params(FormatQuery),
    request_body(content = CrossingProbabilityRequest, content_type = "application/json"),
    responses((status = 200, description = "P(v) at every grid speed with its 95 % Wilson interval, the count of each accident type, the sample size, an entry to rerun, and the safe speed under the acceptable probability.", body = CrossingProbabilityResponse), SolverErrors))]
pub async fn crossing_probability(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<decision::CrossingProbability>(&state, Incoming { query, headers, body }).await
}

/// The characteristic wind curve: the lowest gust speed with an accident at each vehicle speed.
#[utoipa::path(post, path = "/characteristic-wind", tag = "decision", params(FormatQuery),
    request_body(content = CharacteristicWindRequest, content_type = "application/json"),
    responses((status = 200, description = "One critical gust per vehicle speed, with its accident type.", body = CharacteristicWindResponse), SolverErrors))]
pub async fn characteristic_wind(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<decision::CharacteristicWind>(&state, Incoming { query, headers, body }).await
}

/// The speed limit per vehicle class for the gust now, or a bridge's restriction table for a
/// ladder of gust bands.
#[utoipa::path(post, path = "/speed-limits", tag = "decision", params(FormatQuery),
    request_body(content = SpeedLimitsRequest, content_type = "application/json"),
    responses((status = 200, description = "Per gust band and class: the posted limit (rounded down to the signage step) or `closed`, the accident that binds, and each traffic direction's answer.", body = SpeedLimitsResponse), SolverErrors))]
pub async fn speed_limits(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<decision::SpeedLimits>(&state, Incoming { query, headers, body }).await
}

/// Time histories of every DOF and contact force at one vehicle speed, with a summary.
#[utoipa::path(post, path = "/simulate", tag = "solver", params(FormatQuery),
    request_body(content = SimulateRequest, content_type = "application/json"),
    responses((status = 200, description = "Time histories (from gust entry) and summary; `output.decimation` keeps it small.", body = SimulateResponse), SolverErrors))]
pub async fn simulate(
    State(state): State<AppState>,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    serve::<ops::Simulate>(&state, Incoming { query, headers, body }).await
}

/// `router` with every operation's route.
pub fn operation_routes(router: OpenApiRouter<AppState>) -> OpenApiRouter<AppState> {
    router
        .routes(routes!(accident_speed))
        .routes(routes!(sweep))
        .routes(routes!(accident_probability))
        .routes(routes!(crossing_probability))
        .routes(routes!(characteristic_wind))
        .routes(routes!(speed_limits))
        .routes(routes!(simulate))
}
