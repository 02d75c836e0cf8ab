//! What the service says of itself: the fleet, liveness, readiness and metrics.

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use super::{AppError, AppState, Problem};
use crate::api::fleet::{self, ParameterInfo};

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

/// Readiness: 503 until every site's table, exposure and policy audit is ready (loaded from the
/// store, or computed), and once shutdown has begun.
#[utoipa::path(get, path = "/readyz", tag = "operations", responses(
    (status = 200, description = "Ready for traffic.", body = Status),
    (status = 503, description = "A site's table, its policy's audit or its exposure is still computing, the store holding none of this build's (`table-not-ready`, with Retry-After), or shutting down.", body = Problem, content_type = "application/problem+json"),
))]
pub async fn readyz(State(state): State<AppState>) -> Result<axum::Json<Status>, AppError> {
    if !state.is_ready() {
        return Err(AppError::ShuttingDown);
    }
    // A replica takes traffic once it can answer every route: its sites' tables computed, their
    // policies' audits and their exposures.
    if let Some(waiting) = state.sites.iter().find_map(|s| s.not_ready()) {
        return Err(AppError::Api(waiting));
    }
    Ok(axum::Json(Status { status: "ready".into() }))
}

/// Prometheus metrics: requests and latencies by route and status, solver runs, cache hits
/// and misses, queue depth.
#[utoipa::path(get, path = "/metrics", tag = "operations", responses((status = 200, description = "The metrics in the OpenMetrics text format (prometheus-client), which Prometheus scrapes.", body = String, content_type = "application/openmetrics-text")))]
pub async fn metrics(State(state): State<AppState>) -> Response {
    let text = state.metrics.render(state.gauges());
    ([(header::CONTENT_TYPE, crate::service::metrics::CONTENT_TYPE)], text).into_response()
}
