//! The seven operations' handlers, one `operation_handler!` each: what varies per operation is
//! its OpenAPI description; the body is always [`super::serve`].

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

/// The operations' handlers and their routes ([`operation_routes`]). Each handler is its OpenAPI
/// description (a `#[utoipa::path]` attribute, which must sit on a function) and a body that
/// hands the request to [`serve`]. What is written here is the route's prose: its route, tag,
/// request and answer and the description of its 200 answer. What the operation's definition
/// already says — whether it is cached (the `cached` flag and the `x-cache` header) and whether
/// it draws SVG and CSV — `router::openapi_for` adds from [`crate::api::operation::all`].
macro_rules! operation_handlers {
    ($(
        $(#[$doc:meta])* $name:ident => $op:ty: POST $path:literal, tag $tag:literal, $request:ident => $answer:ident,
        $description:literal;
    )*) => {
        $(
            $(#[$doc])*
            #[utoipa::path(post, path = $path, tag = $tag, params(FormatQuery),
                request_body(content = $request, content_type = "application/json"),
                responses((status = 200, description = $description, body = $answer), SolverErrors))]
            pub async fn $name(
                State(state): State<AppState>,
                query: Result<Query<FormatQuery>, QueryRejection>,
                headers: HeaderMap,
                body: Result<Bytes, BytesRejection>,
            ) -> Result<Response, AppError> {
                serve::<$op>(&state, Incoming { query, headers, body }).await
            }
        )*

        /// `router` with every operation's route.
        pub fn operation_routes(router: OpenApiRouter<AppState>) -> OpenApiRouter<AppState> {
            router$(.routes(routes!($name)))*
        }
    };
}

operation_handlers! {
    /// The accident vehicle speed of one gust speed (docs/model.md §1; Xu & Guo 2003).
    accident_speed => ops::AccidentSpeed: POST "/accident-speed", tag "solver", AccidentSpeedRequest => AccidentSpeedResponse,
    "The lowest grid speed with an accident, its type, and every constant used. `cached` and the `x-cache` header say whether it came from the cache.";

    /// Accident speeds over gust speeds × road classes × suspension scales (like the paper's Figs. 9–10).
    sweep => ops::Sweep: POST "/sweep", tag "solver", SweepRequest => SweepResponse,
    "One row per combination: road class, then suspension scale, then gust speed.";

    /// Monte Carlo over road seeds: quantiles and distribution of the accident speed of one gust.
    accident_probability => decision::AccidentProbability: POST "/accident-probability", tag "decision", AccidentProbabilityRequest => AccidentProbabilityResponse,
    "The accident speed of every road seed, its quantiles, and the share of roads with an accident at or below each grid speed.";

    /// The accident probability per crossing: at each grid speed, over road realisations and gust
    /// entry points along each, the share of crossings with an accident in the window.
    crossing_probability => decision::CrossingProbability: POST "/crossing-probability", tag "decision", CrossingProbabilityRequest => CrossingProbabilityResponse,
    "P(v) at every grid speed with its 95 % Wilson interval, the count of each accident type, the sample size, an entry to rerun, and the safe speed under the acceptable probability.";

    /// The characteristic wind curve: the lowest gust speed with an accident at each vehicle speed.
    characteristic_wind => decision::CharacteristicWind: POST "/characteristic-wind", tag "decision", CharacteristicWindRequest => CharacteristicWindResponse,
    "One critical gust per vehicle speed, with its accident type.";

    /// The speed limit per vehicle class for the gust now, or a bridge's restriction table for a
    /// ladder of gust bands.
    speed_limits => decision::SpeedLimits: POST "/speed-limits", tag "decision", SpeedLimitsRequest => SpeedLimitsResponse,
    "Per gust band and class: the posted limit (rounded down to the signage step) or `closed`, the accident that binds, and each traffic direction's answer.";

    /// Time histories of every DOF and contact force at one vehicle speed, with a summary.
    simulate => ops::Simulate: POST "/simulate", tag "solver", SimulateRequest => SimulateResponse,
    "Time histories (from gust entry) and summary; `output.decimation` keeps it small.";
}
