//! The router and the OpenAPI document.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use axum::Router;
use axum::extract::{DefaultBodyLimit, MatchedPath, Request, State};
use axum::http::{HeaderName, HeaderValue, Method, Uri, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use tower::ServiceBuilder;
use tower_http::LatencyUnit;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer};
use tower_http::timeout::RequestBodyDeadlineLayer;
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_swagger_ui::SwaggerUi;

use super::AppState;
use super::answers;
use super::error::AppError;
use super::handlers;
use super::metrics::MethodLabel;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "gustlimit",
        description = "Accident risk of high-sided road vehicles meeting a sudden, sharp-edged crosswind gust.\n\n\
            The model is that of Y.L. Xu and W.H. Guo, \"Dynamic behaviour of high-sided road vehicles subject to a sudden \
            crosswind gust\", Wind and Structures 6(5), 325-346 (2003): a 15-DOF lorry (body, axle bodies, tyres) with a \
            contact-force-dependent tyre sideslip damping, Coleman & Baker's wind loads and a random road profile, integrated \
            by Wilson-theta. An accident within the driver's 0.5 s reaction time is overturning (a tyre unloads), sideslip \
            (0.5 m) or rotation (0.2 rad); the accident vehicle speed is the lowest speed on a 2.5 km/h grid at which one \
            occurs.\n\nBeyond the paper, for operators: any wind direction and gusts that rise over a time, the accident \
            probability per crossing on a rough road (`/crossing-probability`: the share of gust entry points with an accident, \
            with its 95 % Wilson interval), Monte Carlo over road realisations (`/accident-probability`), the characteristic \
            wind curve (`/characteristic-wind`) and speed-limit advisories with margins and signage rounding, for the gust \
            now or a ladder of gust bands (`/speed-limits`; on a rough road a speed is safe when the upper bound of its \
            accident probability per crossing is at most the acceptable probability).\n\nThe solver endpoints answer JSON, an SVG chart (`Accept: image/svg+xml` or `?format=svg`) \
            or a CSV table (`Accept: text/csv` or `?format=csv`); the operator's page is at `/`.\n\nErrors are application/problem+json (RFC 9457) with the offending `field` and its `allowed` range.",
        license(name = "MIT OR Apache-2.0"),
    ),
    // `#[utoipa::path]` registers the schemas of bodies and responses but not of parameters:
    // the `format` query parameter's enum is registered here, or its `$ref` dangles.
    components(schemas(super::format::OutputFormat)),
    modifiers(&KeySecurity),
    tags(
        (name = "solver", description = "Simulations and accident-speed searches"),
        (name = "decision", description = "Road uncertainty, the accident probability per crossing, the characteristic wind curve and speed-limit advisories"),
        (name = "reference", description = "Vehicle presets"),
        (name = "sites", description = "Bridges over time: postings with hysteresis from wind readings, and the replay of a wind record"),
        (name = "operations", description = "Health, readiness and metrics"),
    )
)]
struct ApiDoc;

/// The API keys of `auth.keys` as the document's security scheme `api_key` (HTTP bearer), which
/// the routes that need one name.
struct KeySecurity;

impl utoipa::Modify for KeySecurity {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "api_key",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "A key of `auth.keys` (`gustlimit key` makes one): `Authorization: Bearer <key>`.",
                    ))
                    .build(),
            ),
        );
    }
}

fn api_router() -> OpenApiRouter<AppState> {
    handlers::operation_routes(OpenApiRouter::with_openapi(ApiDoc::openapi()))
        .routes(routes!(handlers::list_vehicles))
        .routes(routes!(handlers::list_sites))
        .routes(routes!(handlers::site_postings, handlers::site_postings_in_force))
        .routes(routes!(handlers::site_readings))
        .routes(routes!(handlers::site_changes))
        .routes(routes!(handlers::site_events))
        .routes(routes!(handlers::site_replay))
        .routes(routes!(handlers::site_climate))
        .routes(routes!(handlers::site_audit))
        .routes(routes!(handlers::site_table))
        .routes(routes!(handlers::healthz))
        .routes(routes!(handlers::readyz))
        .routes(routes!(handlers::metrics))
}

/// The object at `part` of an operation's `POST` in the generated document. Every operation of
/// [`crate::api::catalog::all`] has its handler and route (`/` + its name), so a miss is a
/// handler written for another path: the document is not built.
fn operation_part<'a>(
    doc: &'a mut serde_json::Value,
    op: &crate::api::catalog::OperationInfo,
    part: &str,
) -> &'a mut serde_json::Map<String, serde_json::Value> {
    let pointer = format!("/paths/~1{}/post{part}", op.name);
    doc.pointer_mut(&pointer)
        .and_then(|v| v.as_object_mut())
        .unwrap_or_else(|| panic!("operation {} has no {pointer} in the document", op.name))
}

/// The OpenAPI document, as served at `/openapi.json` and committed as `openapi/openapi.json`.
pub fn openapi() -> serde_json::Value {
    let ctx = crate::api::Context::default();
    let sites = crate::api::sites::Sites::embedded(&ctx).expect("the embedded sites are valid");
    openapi_for(&ctx, &sites)
}

/// The OpenAPI document of a service with `ctx` and `sites`, as JSON: the generated one, stamped
/// with the request rules ([`crate::api::rules`], by [`super::stamp`]), whose configurable bounds follow `ctx.limits`,
/// whose presets are `ctx.fleet`'s classes and whose site names are `sites`'. (JSON rather
/// than utoipa's types, which cannot hold a schema that is an object and an `allOf` at once.)
pub fn openapi_for(ctx: &crate::api::Context, sites: &crate::api::sites::Sites) -> serde_json::Value {
    let mut doc = api_router().split_for_parts().1;
    doc.info.version = env!("CARGO_PKG_VERSION").to_string();
    let mut value = serde_json::to_value(&doc).expect("the generated document is JSON");
    let missing = super::stamp::stamp(&mut value, &ctx.limits, &ctx.fleet.names());
    assert!(
        missing.is_empty(),
        "rules for fields the document does not have: {missing:?}"
    );
    let operations = crate::api::catalog::all();
    // An operation that draws its answers gives them as SVG and CSV too.
    for op in operations.iter().filter(|op| op.renders) {
        let content = operation_part(&mut value, op, "/responses/200/content");
        for media in ["image/svg+xml", "text/csv"] {
            content.insert(media.into(), serde_json::json!({"schema": {"type": "string"}}));
        }
    }
    // The cache flag and the `x-cache` header are the service's, not the answer's: stated on the
    // operations whose answers go through the cache.
    for op in operations.iter().filter(|op| op.cached) {
        operation_part(&mut value, op, "/responses/200").insert(
            "headers".into(),
            serde_json::json!({"x-cache": {"description": "`hit` or `miss`", "schema": {"type": "string"}}}),
        );
        let answer = format!("/components/schemas/{}/properties", op.answer_schema);
        value
            .pointer_mut(&answer)
            .and_then(|p| p.as_object_mut())
            .unwrap_or_else(|| panic!("operation {} has no answer schema {answer}", op.name))
            .insert(
                "cached".into(),
                serde_json::json!({
                    "description": "Whether the answer came from the service's cache (the service only; absent from the CLI).",
                    "type": ["boolean", "null"]
                }),
            );
    }
    // Every route with a `{name}` in its path is a site's: the parameter takes the service's
    // sites, and the audit's those that state a policy.
    let names: Vec<&str> = sites.iter().map(|s| s.file.name.as_str()).collect();
    let audited: Vec<&str> = sites
        .iter()
        .filter(|s| s.file.policy.is_some())
        .map(|s| s.file.name.as_str())
        .collect();
    if let Some(paths) = value.get_mut("paths").and_then(|p| p.as_object_mut()) {
        for (path, item) in paths.iter_mut().filter(|(path, _)| path.contains("{name}")) {
            let allowed = if path.ends_with("/audit") { &audited } else { &names };
            for method in ["get", "post"] {
                let parameters = item
                    .pointer_mut(&format!("/{method}/parameters"))
                    .and_then(|p| p.as_array_mut());
                for p in parameters.into_iter().flatten().filter(|p| p["name"] == "name") {
                    p["schema"] = serde_json::json!({"type": "string", "enum": allowed});
                }
            }
        }
    }
    // `FormatQuery` is one type for every solver route; a route that gives fewer formats says so.
    let json_only: Vec<&str> = handlers::JSON_ONLY.iter().map(|f| f.name()).collect();
    for op in operations.iter().filter(|op| !op.renders) {
        let parameters = operation_part(&mut value, op, "")
            .get_mut("parameters")
            .and_then(|p| p.as_array_mut());
        for p in parameters.into_iter().flatten().filter(|p| p["name"] == "format") {
            p["schema"] = serde_json::json!({"type": "string", "enum": json_only});
            p["description"] = format!(
                "`{}` only here; takes precedence over the `Accept` header.",
                json_only.join("`, `")
            )
            .into();
        }
    }
    value
}

/// The most characters of a request's URI (or path) a log line or an error repeats: a
/// stranger's 60 kB query string is cut, with `…` where it was.
pub const MAX_URI_ECHO_CHARS: usize = 256;

/// `text` as it may be echoed to a log or a client: every character outside printable ASCII
/// escaped (`\u{202e}`, `\x1b`, …) so that it cannot reorder or colour a terminal, then cut to
/// [`MAX_URI_ECHO_CHARS`] characters.
pub fn echo(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        let piece: String = if c.is_ascii_graphic() || c == ' ' {
            c.to_string()
        } else {
            c.escape_default().collect()
        };
        if out.chars().count() + piece.chars().count() > MAX_URI_ECHO_CHARS {
            out.push('…');
            break;
        }
        out.push_str(&piece);
    }
    out
}

async fn not_found(uri: Uri) -> AppError {
    AppError::NotFound { path: echo(uri.path()) }
}

async fn method_not_allowed() -> AppError {
    AppError::MethodNotAllowed
}

/// Fresh request ids in the shape of a UUID: a random 64-bit prefix drawn once per process
/// (replicas differ) and a 64-bit counter, so that an id costs an atomic add instead of a
/// `getrandom` system call per request. Unique within an instance for 2⁶⁴ requests.
#[derive(Debug, Clone)]
struct SequentialRequestId {
    prefix: u64,
    next: Arc<AtomicU64>,
}

impl SequentialRequestId {
    fn new() -> Self {
        let mut bytes = [0u8; 8];
        // Without a random source the ids are still unique within the instance.
        let _ = getrandom::fill(&mut bytes);
        Self {
            prefix: u64::from_le_bytes(bytes),
            next: Arc::new(AtomicU64::new(0)),
        }
    }
}

impl MakeRequestId for SequentialRequestId {
    fn make_request_id<B>(&mut self, _: &Request<B>) -> Option<RequestId> {
        let (p, n) = (self.prefix, self.next.fetch_add(1, Ordering::Relaxed));
        let id = format!(
            "{:08x}-{:04x}-{:04x}-{:04x}-{:012x}",
            p >> 32,
            (p >> 16) & 0xffff,
            p & 0xffff,
            n >> 48,
            n & 0xffff_ffff_ffff
        );
        HeaderValue::from_str(&id).ok().map(RequestId::new)
    }
}

/// The longest `x-request-id` a client may set; a longer one, or one with a character outside
/// `[A-Za-z0-9._-]`, is replaced by a fresh UUID (it is echoed and logged with every line).
pub const MAX_REQUEST_ID_LEN: usize = 64;

/// Drops a client's `x-request-id` that is too long or not of the safe alphabet, so that the
/// id layer sets a fresh one: an id is echoed in the response and written into every log line.
async fn sanitize_request_id(mut request: Request) -> Request {
    let safe = |v: &[u8]| {
        !v.is_empty()
            && v.len() <= MAX_REQUEST_ID_LEN
            && v.iter().all(|b| b.is_ascii_alphanumeric() || b"._-".contains(b))
    };
    if let Some(v) = request.headers().get("x-request-id")
        && !safe(v.as_bytes())
    {
        request.headers_mut().remove("x-request-id");
    }
    request
}

/// Refuses a POST whose body is not declared `application/json` (parameters such as a
/// charset allowed) with 415. A web page on another origin can send `text/plain` or a form
/// without asking the browser's leave (a CORS "simple request"), but not `application/json`,
/// which needs a preflight the service does not grant: so no page an operator opens can fire
/// solver runs at the service.
async fn require_json(request: Request, next: Next) -> Response {
    if request.method() != Method::POST {
        return next.run(request).await;
    }
    let declared = request
        .headers()
        .get(axum::http::header::CONTENT_TYPE)
        .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned());
    let essence = declared
        .as_deref()
        .and_then(|v| v.split(';').next())
        .map(str::trim)
        .unwrap_or("");
    if essence.eq_ignore_ascii_case("application/json") {
        return next.run(request).await;
    }
    // A replay also takes a CSV file: `text/csv` is not a CORS "simple" type either.
    if essence.eq_ignore_ascii_case("text/csv") && request.uri().path().ends_with("/replay") {
        return next.run(request).await;
    }
    AppError::UnsupportedMediaType {
        got: declared.map_or_else(|| "undeclared".to_string(), |d| d.chars().take(64).collect()),
    }
    .into_response()
}

/// Whether a request's body is declared `text/csv`.
pub(super) fn declares_csv(headers: &axum::http::HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|e| e.trim().eq_ignore_ascii_case("text/csv"))
}

/// The CORS policy: pages on `origins` may call the API (their preflights get the allow
/// headers; any other origin's get none, so the browser refuses the call).
fn cors(origins: &[String]) -> CorsLayer {
    let origins: Vec<HeaderValue> = origins.iter().filter_map(|o| HeaderValue::from_str(o).ok()).collect();
    CorsLayer::new()
        .allow_origin(AllowOrigin::list(origins))
        .allow_methods([Method::GET, Method::POST])
        .allow_headers([
            header::CONTENT_TYPE,
            header::ACCEPT,
            HeaderName::from_static("x-request-id"),
        ])
        .expose_headers([
            HeaderName::from_static("x-cache"),
            HeaderName::from_static("x-request-id"),
            header::RETRY_AFTER,
        ])
        .max_age(std::time::Duration::from_secs(600))
}

/// The content security policy of an SVG answer: nothing may load or run in it.
const SVG_CSP: &str = "default-src 'none'; style-src 'unsafe-inline'";
/// The API page's (Swagger UI, served from the binary): its own files, inline styles and data
/// images, nothing from elsewhere, no framing.
const DOCS_CSP: &str = "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; img-src 'self' data:; frame-ancestors 'none'";

/// `nosniff` on every answer, and a content security policy on SVG answers and the API page
/// (the operator's page sets its own).
async fn security_headers(request: Request, next: Next) -> Response {
    let docs = request.uri().path().starts_with("/docs");
    let mut response = next.run(request).await;
    let headers = response.headers_mut();
    headers.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    let svg = headers
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"image/svg+xml"));
    if svg || docs {
        headers
            .entry(header::CONTENT_SECURITY_POLICY)
            .or_insert(HeaderValue::from_static(if svg { SVG_CSP } else { DOCS_CSP }));
    }
    response
}

/// Counts every request by matched route, method and status, and times it.
async fn track(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let started = Instant::now();
    // Both labels come from closed sets: the router's own routes (else `unmatched`) and the
    // known methods (else `other`).
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "unmatched".into());
    let method = MethodLabel::of(request.method());
    let response = next.run(request).await;
    state
        .metrics
        .record_request(&route, method, response.status().as_u16(), started.elapsed());
    response
}

/// The whole service as a router: every endpoint, the operator's page at `/`, the API page at
/// `/docs`, the OpenAPI document at `/openapi.json`, request ids, tracing, metrics and the body limit.
pub fn app(state: AppState) -> Router {
    let (router, _) = api_router().split_for_parts();
    let router = router.route_layer(middleware::from_fn(require_json));
    let body_limit = state.config.server.body_limit_bytes;
    let body_deadline = std::time::Duration::from_secs_f64(state.config.server.body_read_timeout_s);
    router
        .merge(SwaggerUi::new("/docs").external_url_unchecked("/openapi.json", openapi_for(&state.ctx, &state.sites)))
        .merge(super::ui::routes())
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(body_limit))
        // A body that has not arrived whole by then answers 408 (a half-sent body holds a
        // connection and a task otherwise).
        .layer(RequestBodyDeadlineLayer::new(body_deadline))
        .layer(middleware::from_fn_with_state(state.clone(), answers::hold))
        .layer(middleware::from_fn_with_state(state.clone(), track))
        .layer(
            ServiceBuilder::new()
                .layer(middleware::map_request(sanitize_request_id))
                .layer(SetRequestIdLayer::x_request_id(SequentialRequestId::new()))
                .layer(
                    TraceLayer::new_for_http()
                        .make_span_with(|request: &Request| {
                            let id = request
                                .extensions()
                                .get::<RequestId>()
                                .and_then(|id| id.header_value().to_str().ok())
                                .unwrap_or("-");
                            tracing::info_span!("request", method = MethodLabel::of(request.method()).as_str(), uri = %echo(&request.uri().to_string()), request_id = %id)
                        })
                        // One line per answered request, with status and latency, at info.
                        .on_response(DefaultOnResponse::new().level(Level::INFO).latency_unit(LatencyUnit::Micros))
                        // A 503 under overload is deliberate: the response line above already
                        // carries its status, so failures are not logged again as errors.
                        .on_failure(DefaultOnFailure::new().level(Level::DEBUG)),
                )
                .layer(PropagateRequestIdLayer::x_request_id())
                .layer(middleware::from_fn(security_headers))
                .layer(cors(&state.config.server.cors_allowed_origins)),
        )
        .with_state(state)
}
