//! The system of record's handlers: readings in (`POST /sites/{name}/readings`, a key of role
//! `ingest`), the postings in force (`GET /sites/{name}/postings`), the log
//! (`GET /sites/{name}/changes`) and its live stream (`GET /sites/{name}/events`, Server-Sent
//! Events resumable with `Last-Event-ID`). Every store call runs on the bounded pool's live lane.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderName, HeaderValue, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use utoipa::IntoParams;

use super::sites::{SiteErrors, SiteName, site_of};
use super::{AppError, AppState, OutputFormat, Problem, SolverErrors, body_error, deadline_of, pooled};
use crate::api::error::parse;
use crate::api::sites::{self, Keeping, LogChange};
use crate::model::operating::Window;
use crate::service::auth::authorize;
use crate::service::config::Role;
use crate::service::pool::Work;
use crate::store::{LogRow, Store};

/// The most readings the rule leaves open to a late one, however dense the feed
/// (`model::operating::window`): a batch then costs a bounded fold.
pub const MAX_OPEN_READINGS: usize = 10_000;

/// How often a live stream sends a comment when nothing happens, so that proxies keep it open
/// and a client knows the stream is alive (s).
pub const HEARTBEAT_S: u64 = 15;

/// The most log rows a resumed stream replays from the store at once (then it reads on).
const REPLAY_BATCH: usize = 500;

/// The error answers the system of record's routes add.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a description for the OpenAPI document, never constructed
enum RecordErrors {
    /// No key, or a key the service does not know (`urn:gustlimit:problem:unauthorized`).
    #[response(status = 401, content_type = "application/problem+json")]
    Unauthorized(Problem),
    /// A key whose role may not do this (`urn:gustlimit:problem:forbidden`).
    #[response(status = 403, content_type = "application/problem+json")]
    Forbidden(Problem),
}

fn store_of(state: &AppState) -> Result<Arc<dyn Store>, AppError> {
    state.store.clone().ok_or(AppError::Api(crate::api::ApiError::Store(
        "no store is attached".into(),
    )))
}

fn window_of(state: &AppState) -> Window {
    Window {
        late_s: state.config.store.late_window_s,
        max_open: MAX_OPEN_READINGS,
    }
}

fn now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Logs a store failure (the client is told only that it failed).
fn logged(e: crate::api::ApiError) -> AppError {
    if let crate::api::ApiError::Store(message) = &e {
        tracing::error!(error = %message, "the system of record failed");
    }
    AppError::Api(e)
}

/// Readings in from a logger or a gateway: kept, put in time order within `store.late_window_s`,
/// and the site's rule folded over them; the postings in force and the log are written before
/// the answer. A retry of the same readings adds nothing. Needs a key of role `ingest`.
#[utoipa::path(post, path = "/sites/{name}/readings", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    request_body(content = sites::ReadingsRequest, content_type = "application/json"),
    security(("api_key" = [])),
    responses((status = 200, description = "How many readings were taken, the duplicates, each reading refused and why, the log rows written and the postings in force.", body = sites::ReadingsResponse), RecordErrors, SiteErrors, SolverErrors))]
pub async fn site_readings(
    State(state): State<AppState>,
    name: SiteName,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, AppError> {
    let caller = authorize(&state.config.auth, &headers, Role::Ingest)?;
    let deadline = deadline_of(&state);
    let site = site_of(&state, name)?;
    let body = body.map_err(body_error(&state))?;
    let request: sites::ReadingsRequest = parse(&body)?;
    let store = store_of(&state)?;
    let (ctx, window) = (state.ctx.clone(), window_of(&state));
    let done = pooled(&state, "site_readings", deadline, Work::Live, move |_| {
        let keeping = Keeping {
            store: &*store,
            window,
            now_s: now_s(),
        };
        sites::ingest(&site, keeping, &request, &ctx)
    })
    .await?;
    let (answer, rows) = done.map_err(logged)?;
    tracing::info!(
        key = caller.key.as_deref().unwrap_or(""),
        taken = answer.taken,
        duplicates = answer.duplicates,
        refused = answer.refused.len(),
        logged = rows.len(),
        "readings in"
    );
    for row in rows {
        // No live stream listening is not an error.
        let _ = state.log_rows.send(Arc::new(row));
    }
    Ok(axum::Json(answer).into_response())
}

/// The postings in force per class, since when, on which reading and by which rule, and whether
/// the site is stale (no reading for longer than `hysteresis.stale_after_s`: the postings hold).
/// A site that has taken no reading is closed. Open to read unless `auth.reads = "keyed"`.
#[utoipa::path(get, path = "/sites/{name}/postings", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`).")),
    responses((status = 200, description = "The postings in force per class, with the change that put each in force.", body = sites::InForceResponse), RecordErrors, SiteErrors, SolverErrors))]
pub async fn site_postings_in_force(
    State(state): State<AppState>,
    name: SiteName,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    authorize(&state.config.auth, &headers, Role::Read)?;
    let deadline = deadline_of(&state);
    let site = site_of(&state, name)?;
    let store = store_of(&state)?;
    let window = window_of(&state);
    let answer = pooled(&state, "site_postings_in_force", deadline, Work::Live, move |_| {
        sites::postings_in_force(
            &site,
            Keeping {
                store: &*store,
                window,
                now_s: now_s(),
            },
        )
    })
    .await?
    .map_err(logged)?;
    Ok(axum::Json(answer).into_response())
}

/// The log's query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ChangesQuery {
    /// The changes caused by readings at or after this time (RFC 3339); 24 hours ago when absent
    /// (any time with `last`).
    pub since: Option<String>,
    /// At most this many, 1 to 10,000 (1,000 when absent).
    #[param(minimum = 1, maximum = 10000)]
    pub limit: Option<usize>,
    /// The latest this many instead (of those since `since`, any time when it is absent), 1 to
    /// 10,000: a board's recent changes; `limit` then does not apply.
    #[param(minimum = 1, maximum = 10000)]
    pub last: Option<usize>,
    /// `json` (the default) or `csv`; or the `Accept` header.
    pub format: Option<OutputFormat>,
}

/// The log: every change of posting standing (not retracted), with its reading, its rule and the
/// identity of the table it used, oldest reading first; as JSON or CSV. What the signs said at
/// 14:05, and on which readings. Open to read unless `auth.reads = "keyed"`.
#[utoipa::path(get, path = "/sites/{name}/changes", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`)."), ChangesQuery),
    responses((status = 200, description = "The changes, oldest reading first, and whether there are more.", content((sites::ChangesResponse = "application/json"), (String = "text/csv"))), RecordErrors, SiteErrors, SolverErrors))]
pub async fn site_changes(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<ChangesQuery>, QueryRejection>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    authorize(&state.config.auth, &headers, Role::Read)?;
    let deadline = deadline_of(&state);
    let site = site_of(&state, name)?;
    let Query(query) = query.map_err(|r| {
        AppError::Api(crate::api::ApiError::Malformed(crate::api::FieldError::new(
            "query",
            r.body_text(),
            Some("since (RFC 3339), limit (1 to 10,000), format (json, csv)".into()),
        )))
    })?;
    let format = crate::service::format::negotiate(query.format, &headers, &[OutputFormat::Json, OutputFormat::Csv])?;
    let store = store_of(&state)?;
    let window = window_of(&state);
    let answer = pooled(&state, "site_changes", deadline, Work::Live, move |_| {
        sites::changes(
            &site,
            Keeping {
                store: &*store,
                window,
                now_s: now_s(),
            },
            &sites::ChangesWanted {
                since: query.since,
                limit: query.limit,
                last: query.last,
            },
        )
    })
    .await?
    .map_err(logged)?;
    Ok(match format {
        OutputFormat::Csv => (
            [(
                header::CONTENT_TYPE,
                HeaderValue::from_static("text/csv; charset=utf-8"),
            )],
            sites::changes_csv(&answer),
        )
            .into_response(),
        _ => axum::Json(answer).into_response(),
    })
}

/// The live stream's query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct EventsQuery {
    /// Resume after this log row (as the `Last-Event-ID` header, which wins when both are sent);
    /// 0 replays the whole log. Absent: only what is written from now on.
    #[param(minimum = 0)]
    pub after: Option<i64>,
}

/// Every row the log of the site gets, as it is written: Server-Sent Events named `change` or
/// `retraction`, each a log row (`LogChange`) with its id as the event id. A client that
/// reconnects with `Last-Event-ID` (browsers do) gets every row after it first: none is missed.
/// A comment every 15 s keeps the stream open. Open to read unless `auth.reads = "keyed"`.
#[utoipa::path(get, path = "/sites/{name}/events", tag = "sites",
    params(("name" = String, Path, description = "The site (`GET /sites`)."), EventsQuery,
        ("last-event-id" = Option<i64>, Header, description = "Resume after this log row.")),
    responses((status = 200, description = "A stream of `text/event-stream` events, each a log row.", content_type = "text/event-stream", body = String), RecordErrors, SiteErrors))]
pub async fn site_events(
    State(state): State<AppState>,
    name: SiteName,
    query: Result<Query<EventsQuery>, QueryRejection>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    authorize(&state.config.auth, &headers, Role::Read)?;
    let site = site_of(&state, name)?;
    let store = store_of(&state)?;
    let not_an_id = |field: &str, message: String| {
        AppError::Api(crate::api::ApiError::Malformed(crate::api::FieldError::new(
            field,
            message,
            Some("a log row's id: an integer, 0 or more".into()),
        )))
    };
    let Query(query) = query.map_err(|r| not_an_id("after", r.body_text()))?;
    let query_after = match query.after {
        Some(id) if id < 0 => return Err(not_an_id("after", format!("{id} is below 0"))),
        after => after,
    };
    let header_after = match headers.get("last-event-id") {
        None => None,
        Some(v) => Some(
            v.to_str()
                .ok()
                .and_then(|t| t.trim().parse::<i64>().ok())
                .filter(|id| *id >= 0)
                .ok_or_else(|| not_an_id("last-event-id", "is not a log row's id".into()))?,
        ),
    };
    // Subscribe before reading the backlog, so that no row written in between is missed; a row
    // both read and received is sent once (by its id).
    let live = state.log_rows.subscribe();
    let after = match header_after.or(query_after) {
        Some(id) => id,
        None => {
            let deadline = deadline_of(&state);
            let (s, name) = (store.clone(), site.file.name.clone());
            pooled(&state, "site_events", deadline, Work::Live, move |_| {
                latest_id(&*s, &name)
            })
            .await?
            .map_err(logged)?
        }
    };
    let stream = Stream {
        state: state.clone(),
        site,
        store,
        live,
        after,
        backlog: std::collections::VecDeque::new(),
        caught_up: false,
    };
    let events = futures_util::stream::unfold(stream, |mut s| async move {
        let event = s.next().await?;
        Some((Ok::<Event, std::convert::Infallible>(event), s))
    });
    // A proxy that buffers answers (nginx does by default) would hold each event back until its
    // buffer fills: `X-Accel-Buffering: no` tells nginx to pass this one through as it comes.
    Ok((
        [(
            HeaderName::from_static("x-accel-buffering"),
            HeaderValue::from_static("no"),
        )],
        Sse::new(events).keep_alive(KeepAlive::new().interval(Duration::from_secs(HEARTBEAT_S))),
    )
        .into_response())
}

/// The id of the last row of a site's log (0 for none).
fn latest_id(store: &dyn Store, site: &str) -> Result<i64, crate::api::ApiError> {
    let mut after = 0;
    loop {
        let rows = store
            .log(site, after, REPLAY_BATCH)
            .map_err(|e| crate::api::ApiError::Store(e.to_string()))?;
        match rows.last() {
            Some(r) if rows.len() == REPLAY_BATCH => after = r.id,
            Some(r) => return Ok(r.id),
            None => return Ok(after),
        }
    }
}

/// One live stream: the backlog from the store, then the rows as this instance writes them,
/// and each second the store again for those another instance sharing it wrote.
struct Stream {
    state: AppState,
    site: Arc<sites::Site>,
    store: Arc<dyn Store>,
    live: tokio::sync::broadcast::Receiver<Arc<LogRow>>,
    /// The id of the last row sent.
    after: i64,
    backlog: std::collections::VecDeque<LogRow>,
    /// Whether the backlog has been read to the end since the stream (re)started reading it.
    caught_up: bool,
}

impl Stream {
    /// The next event, or none once the service is shutting down.
    async fn next(&mut self) -> Option<Event> {
        use tokio::sync::broadcast::error::RecvError;
        loop {
            if !self.state.is_ready() {
                return None;
            }
            if let Some(row) = self.backlog.pop_front() {
                if row.id > self.after {
                    self.after = row.id;
                    return Some(event_of(&self.site, &row));
                }
                continue;
            }
            if !self.caught_up {
                let (store, name, after) = (self.store.clone(), self.site.file.name.clone(), self.after);
                let rows = tokio::task::spawn_blocking(move || store.log(&name, after, REPLAY_BATCH))
                    .await
                    .ok()?
                    .ok()?;
                self.caught_up = rows.len() < REPLAY_BATCH;
                self.backlog.extend(rows);
                continue;
            }
            match tokio::time::timeout(Duration::from_secs(1), self.live.recv()).await {
                // A second without a row from this instance: read the store again, for the rows
                // another instance sharing it wrote (and check readiness).
                Err(_) => self.caught_up = false,
                Ok(Ok(row)) if row.site == self.site.file.name && row.id > self.after => {
                    self.after = row.id;
                    return Some(event_of(&self.site, &row));
                }
                Ok(Ok(_)) => continue,
                // Fell behind the channel: the rest is in the store.
                Ok(Err(RecvError::Lagged(_))) => self.caught_up = false,
                Ok(Err(RecvError::Closed)) => return None,
            }
        }
    }
}

/// A log row as an event: its id, `change` or `retraction`, the row as JSON.
fn event_of(site: &sites::Site, row: &LogRow) -> Event {
    let change = LogChange::of(site, row);
    let name = match change.kind {
        sites::LogKind::Change => "change",
        sites::LogKind::Retraction => "retraction",
    };
    Event::default()
        .id(row.id.to_string())
        .event(name)
        .data(serde_json::to_string(&change).unwrap_or_default())
}
