//! The bridge sites' handlers: the list, and the three routes that run a site's restriction
//! table ([`serve_site`]).

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::http::HeaderMap;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use super::{
    ALL_FORMATS, ApiError, AppError, AppState, FormatQuery, Incoming, JSON_ONLY, OutputFormat, Problem, Renderers,
    SolverErrors, answer, body_error, deadline_of, format_of, solve,
};
use crate::api::error::parse;
use crate::api::sites::{self, Record};
use crate::service::pool::Work;

/// The sites (`GET /sites`).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SitesResponse {
    pub sites: Vec<sites::SiteInfo>,
}

/// The bridges of the service (files under `config/sites/`, or the folder `sites.dir`).
#[utoipa::path(get, path = "/sites", tag = "sites", responses((status = 200, description = "Every site: its file as loaded, and whether its restriction table is computed yet.", body = SitesResponse)))]
pub async fn list_sites(State(state): State<AppState>) -> axum::Json<SitesResponse> {
    axum::Json(SitesResponse {
        sites: sites::list(&state.sites),
    })
}

/// The error answers the site routes add to the solver routes'.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a description for the OpenAPI document, never constructed
pub(super) enum SiteErrors {
    /// No site of that name (`urn:gustlimit:problem:no-such-site`), or, for the audit, a site
    /// that states no policy (`urn:gustlimit:problem:no-such-policy`).
    #[response(status = 404, content_type = "application/problem+json")]
    NoSuchSite(Problem),
    /// The request conflicts with the state it carries (`urn:gustlimit:problem:state-conflict`):
    /// a reading older than the one before it, or, in a replay, two readings of one instant
    /// with other values. (A state this service did not issue is not a conflict: the live call
    /// starts strict and says so in `state_refused`.)
    #[response(status = 409, content_type = "application/problem+json")]
    Conflict(Problem),
}

/// The site a path names, or 404.
pub(super) fn site_of(state: &AppState, name: SiteName) -> Result<std::sync::Arc<sites::Site>, AppError> {
    let name = name.map(|p| p.0).unwrap_or_default();
    state.sites.get(&name).cloned().ok_or_else(|| AppError::NoSuchSite {
        name: crate::service::router::echo(&name.chars().take(64).collect::<String>()),
        allowed: state
            .sites
            .iter()
            .map(|s| s.file.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// The worst-case work of a site request: its readings for every class. (The table is never
/// computed in a request: the service computes it in the background at start-up, and a call
/// before then is refused.)
fn site_cost(site: &sites::Site, readings: usize) -> f64 {
    readings as f64 * site.file.vehicle_classes.len() as f64
}

/// The most readings × classes a live call may hold and still take the live lane (about a
/// millisecond of the rule): a day of minute readings for ten classes. A larger batch is solver
/// work, queued with the replays.
const LIVE_MAX_READING_CLASSES: f64 = 14_400.0;

/// A site route's `{name}` as it arrived.
pub(super) type SiteName = Result<axum::extract::Path<String>, axum::extract::rejection::PathRejection>;

/// What a site route does with a request: how it reads the body, how many readings (or sectors)
/// it holds for the cost, the operation it runs, and the formats it answers in.
struct SiteRoute<R, A> {
    operation: &'static str,
    /// A live call (the live lane, while its readings are at most [`LIVE_MAX_READING_CLASSES`]).
    live: bool,
    formats: &'static [OutputFormat],
    renderers: Option<Renderers<A>>,
    read: fn(&Bytes, &HeaderMap) -> Result<R, ApiError>,
    readings: fn(&R) -> usize,
    run: fn(&sites::Site, &R, &crate::api::Context) -> Result<A, ApiError>,
}

/// A route that reads a JSON body and answers JSON only.
fn json_route<R: serde::de::DeserializeOwned, A>(
    operation: &'static str,
    readings: fn(&R) -> usize,
    run: fn(&sites::Site, &R, &crate::api::Context) -> Result<A, ApiError>,
) -> SiteRoute<R, A> {
    SiteRoute {
        operation,
        live: false,
        formats: JSON_ONLY,
        renderers: None,
        read: |body, _| parse(body),
        readings,
        run,
    }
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
    let cost = site_cost(&site, (route.readings)(&request));
    // A live call of a control room's size takes the live lane; a batch as large as a record's
    // is solver work like a replay.
    let work = if route.live && cost <= LIVE_MAX_READING_CLASSES {
        Work::Live
    } else {
        Work::Solver(cost)
    };
    let (ctx, run) = (state.ctx.clone(), route.run);
    let json = solve(state, route.operation, deadline, work, move |_| {
        run(&site, &request, &ctx)
    })
    .await?;
    answer(state, deadline, json, None, format, route.renderers).await
}

// Each site route's handler is its OpenAPI description (a `#[utoipa::path]` attribute, which
// must sit on a function) and a body that hands the request to [`serve_site`] with its
// [`SiteRoute`].

/// The postings in force after new readings: the live call of a bridge's control room. Stateless:
/// pass back the `state` of the last answer with the readings since.
#[utoipa::path(post, path = "/sites/{name}/postings", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    request_body(content = sites::PostingsRequest, content_type = "application/json"),
    responses((status = 200, description = "The posting in force per class, every change the readings caused, whether the feed was stale, and the state to pass back.", body = sites::PostingsResponse), SiteErrors, SolverErrors))]
pub async fn site_postings(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    let route = SiteRoute {
        live: true,
        ..json_route(
            "site_postings",
            |r: &sites::PostingsRequest| r.readings.len(),
            sites::postings,
        )
    };
    serve_site(&state, name, Incoming { query, headers, body }, route).await
}

/// A wind record replayed for a site: every change of posting per class, the hours at each
/// posting in all, per month and per year, and the gust trace; as JSON, an SVG chart or a CSV of
/// the changes. The record is JSON readings or a CSV file (`text/csv`: `time,gust_ms,
/// direction_from_deg`, `mean_ms` for a mean speed, or NREL's TMY3 columns).
#[utoipa::path(post, path = "/sites/{name}/replay", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`)."), FormatQuery),
    // The CSV form is stated in words: client generators (openapi-python-client) take no
    // `text/csv` body, and a CSV is a string to a schema anyway.
    request_body(
        content = sites::ReplayRequest,
        content_type = "application/json",
        description = "The readings as JSON; or the CSV file itself, sent as `text/csv`: a header `time,gust_ms,direction_from_deg` (or `mean_ms` for mean speeds), or NREL's TMY3 columns `date_mm_dd_yyyy,hour_ending_lst,wind_speed_ms,wind_direction_deg` (hourly means, local standard time: the standard offset of the site's `time_zone`). A bad header or row is a 422 naming the line."
    ),
    responses((status = 200, description = "Every change of posting per class, the hours at each posting (in all, per month, per year), the band tops and the gust trace.", content((sites::ReplayResponse = "application/json"), (String = "image/svg+xml"), (String = "text/csv"))), SiteErrors, SolverErrors))]
pub async fn site_replay(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    let route = SiteRoute {
        operation: "site_replay",
        live: false,
        formats: ALL_FORMATS,
        renderers: Some(sites::replay_renderers()),
        read: |body, headers| {
            Ok(if crate::service::router::declares_csv(headers) {
                (Record::Csv(String::from_utf8_lossy(body).into_owned()), None, None)
            } else {
                let request = parse::<sites::ReplayRequest>(body)?;
                (Record::Readings(request.readings), request.traffic, request.gust_met)
            })
        },
        // A CSV row is at least `t,g,d\n`: its lines bound its readings. With traffic each
        // reading is taken in once more (the published policy's fold) and costed.
        readings: |(record, traffic, _)| {
            let n = match record {
                Record::Readings(r) => r.len(),
                Record::Csv(text) => text.lines().count(),
            };
            if traffic.is_some() { 2 * n } else { n }
        },
        run: |site, (record, traffic, met), ctx| {
            sites::replay_costed(site, record, (traffic.as_deref(), met.unwrap_or_default()), ctx)
        },
    };
    serve_site(&state, name, Incoming { query, headers, body }, route).await
}

/// The expected hours per year at each posting per class from a wind climate: per direction
/// sector, its share of the hours and the Weibull distribution of its hourly mean. No
/// hysteresis (a statistical climate has no persistence): the stricter postings' hours are a
/// lower bound.
#[utoipa::path(post, path = "/sites/{name}/climate", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    request_body(content = sites::ClimateRequest, content_type = "application/json"),
    responses((status = 200, description = "Per class, the expected hours per year at each posting, least strict first, with the gust factor used.", body = sites::ClimateResponse), SiteErrors, SolverErrors))]
pub async fn site_climate(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    let route = json_route(
        "site_climate",
        |r: &sites::ClimateRequest| r.sectors.len(),
        sites::climate,
    );
    serve_site(&state, name, Incoming { query, headers, body }, route).await
}

/// The audit of a site's published wind policy: per band of the policy and per class, the
/// model's verdict at the posted speed over every gust of the band and every wind direction
/// (unsafe, safe or stricter than the model needs), the accident probability per crossing there,
/// and the margin to the model's safe speed; as JSON, an SVG matrix or CSV. Computed once after
/// the site's table and kept.
#[utoipa::path(get, path = "/sites/{name}/audit", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`): one whose file states a `policy`."), FormatQuery),
    responses((status = 200, description = "Every cell of the policy (band × class) with its verdict, the probability at the posted speed, the model's safe and accident speeds over the band, the margin, and the model's own posting.", content((sites::AuditResponse = "application/json"), (String = "image/svg+xml"), (String = "text/csv"))), SiteErrors, SolverErrors))]
pub async fn site_audit(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    let deadline = deadline_of(&state);
    let site = site_of(&state, name)?;
    let format = format_of(query, &headers, ALL_FORMATS)?;
    let audit = site.audit().ok_or_else(|| AppError::NoPolicy {
        name: site.file.name.clone(),
        allowed: state
            .sites
            .iter()
            .filter(|s| s.file.policy.is_some())
            .map(|s| s.file.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    })??;
    let json = Bytes::from(serde_json::to_vec(&*audit).unwrap_or_default());
    answer(&state, deadline, json, None, format, Some(sites::audit_renderers())).await
}

/// A site's restriction table: per class, the posting of each direction sector and gust band,
/// as live calls and replays apply it (every wind of a cell searched). For a dashboard's matrix.
#[utoipa::path(get, path = "/sites/{name}/table", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    responses((status = 200, description = "The band tops, the sectors' acute angles to the deck, and per class the posting of each sector and band (JSON only: a `format` or `Accept` of another is a 406).", body = sites::TableResponse), SiteErrors, SolverErrors))]
pub async fn site_table(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<FormatQuery>, QueryRejection>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    let site = site_of(&state, name)?;
    format_of(query, &headers, JSON_ONLY)?;
    let table = sites::table_of(&site)?;
    Ok(axum::Json(table).into_response())
}
