//! Errors as `application/problem+json` (RFC 9457). Internals never reach the client.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use crate::api::error::ErrorKind;
use crate::api::{ApiError, FieldError};
use crate::model::ModelError;

/// The media type of error bodies.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// An RFC 9457 problem document.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Problem {
    /// A URN naming the kind of problem, e.g. `urn:gustlimit:problem:invalid-field`.
    #[serde(rename = "type")]
    pub kind: String,
    /// A short summary of the kind.
    pub title: String,
    /// The HTTP status.
    pub status: u16,
    /// What went wrong with this request.
    pub detail: String,
    /// The request field at fault, as a dotted path (e.g. `road.class`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// The allowed range or values of that field.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub allowed: Option<String>,
}

/// Everything a handler can answer other than success.
#[derive(Debug, Clone, PartialEq)]
pub enum AppError {
    /// The request (or the model, on these inputs) cannot be answered.
    Api(ApiError),
    /// The body exceeds the configured limit.
    PayloadTooLarge { limit_bytes: usize },
    /// The body did not arrive whole within `server.body_read_timeout_s`.
    BodyTimedOut { limit_s: f64 },
    /// Every worker is busy and the queue is full.
    Overloaded { retry_after_s: u64 },
    /// The request ran past its time limit; its run was cancelled.
    TimedOut { limit_s: f64 },
    /// A solver job failed unexpectedly (a bug); the details go to the log only.
    Internal,
    /// No such route.
    NotFound { path: String },
    /// A site route names no site of the service.
    NoSuchSite { name: String, allowed: String },
    /// The audit route names a site that states no policy.
    NoPolicy { name: String, allowed: String },
    /// The route exists but not with this method.
    MethodNotAllowed,
    /// The service is shutting down.
    ShuttingDown,
    /// The asked-for answer format is not one this route gives.
    NotAcceptable { asked: String, allowed: String },
    /// A solver request whose body is not declared `application/json`.
    UnsupportedMediaType { got: String },
    /// A route that needs a key was called without one, or with one the service does not know.
    Unauthorized { why: &'static str },
    /// This instance keeps no system of record (`store.path` is empty).
    NoStore,
    /// The key is known, but its role may not do this.
    Forbidden { key: String, needed: &'static str },
}

impl From<ApiError> for AppError {
    fn from(e: ApiError) -> Self {
        AppError::Api(e)
    }
}

fn problem(status: StatusCode, slug: &str, title: &str, detail: String, field: Option<&FieldError>) -> Problem {
    Problem {
        kind: format!("urn:gustlimit:problem:{slug}"),
        title: title.into(),
        status: status.as_u16(),
        detail,
        field: field.map(|f| f.field.clone()),
        allowed: field.and_then(|f| f.allowed.clone()),
    }
}

/// A problem with the request's body as it arrived (too large, too slow): the field is `body`.
fn body_problem(status: StatusCode, (slug, title): (&str, &str), detail: String, allowed: String) -> Problem {
    Problem {
        field: Some("body".into()),
        allowed: Some(allowed),
        ..problem(status, slug, title, detail, None)
    }
}

/// The problem document of a request the model or the api refused (the kind names the status).
fn api_problem(e: &ApiError) -> Problem {
    use StatusCode as S;
    let kind = e.kind();
    let status = match kind {
        ErrorKind::MalformedRequest => S::BAD_REQUEST,
        ErrorKind::StateConflict => S::CONFLICT,
        ErrorKind::TableNotReady | ErrorKind::StoreUnavailable => S::SERVICE_UNAVAILABLE,
        _ => S::UNPROCESSABLE_ENTITY,
    };
    // The detail repeats the field for a field error, the whole message otherwise.
    let detail = match e {
        ApiError::Malformed(f) | ApiError::Invalid(f) | ApiError::Conflict(f) | ApiError::Ahead(f) => {
            format!("{}: {}", f.field, f.message)
        }
        ApiError::NotReady { retry_after_s, .. } => {
            format!("{e}; retry after {retry_after_s} s (GET /sites says when it is ready)")
        }
        ApiError::OverBudget(o) => o.to_string(),
        ApiError::Model(m) => m.to_string(),
        ApiError::Render(m) => m.to_string(),
        ApiError::Store(_) => "the system of record failed and kept nothing of the request; the error is logged".into(),
    };
    problem(status, kind.slug(), kind.title(), detail, e.field().as_ref())
}

/// The problem document of a request refused for its key (401 or 403).
fn access_problem(e: &AppError) -> Problem {
    use StatusCode as S;
    match e {
        AppError::Unauthorized { why } => problem(
            S::UNAUTHORIZED,
            "unauthorized",
            "A key is needed",
            format!("{why}: send `Authorization: Bearer <key>` with a key of the service's auth.keys"),
            Some(&FieldError::new(
                "authorization",
                *why,
                Some("Bearer and a key the service knows".into()),
            )),
        ),
        AppError::Forbidden { key, needed } => problem(
            S::FORBIDDEN,
            "forbidden",
            "The key may not do this",
            format!("the key `{key}` may not do this: it needs the role `{needed}`"),
            Some(&FieldError::new(
                "authorization",
                "a key of another role",
                Some(format!("a key of role `{needed}`")),
            )),
        ),
        _ => AppError::Internal.to_problem(),
    }
}

impl AppError {
    /// The status and problem document of this error.
    pub fn to_problem(&self) -> Problem {
        use StatusCode as S;
        match self {
            AppError::Api(ApiError::Model(ModelError::Cancelled)) => {
                AppError::TimedOut { limit_s: f64::NAN }.to_problem()
            }
            AppError::Api(ApiError::Render(_)) => AppError::Internal.to_problem(),
            AppError::Api(e) => api_problem(e),
            AppError::PayloadTooLarge { limit_bytes } => body_problem(
                S::PAYLOAD_TOO_LARGE,
                ("payload-too-large", "Request body too large"),
                format!("the body exceeds {limit_bytes} bytes"),
                format!(
                    "at most {limit_bytes} bytes (server.body_limit_bytes), whatever the readings or rows it holds: a longer record is sent in parts, or the limit raised"
                ),
            ),
            AppError::BodyTimedOut { limit_s } => body_problem(
                S::REQUEST_TIMEOUT,
                ("body-timed-out", "Request body too slow"),
                format!("the body did not arrive whole within {limit_s} s"),
                format!("the whole body within {limit_s} s"),
            ),
            AppError::Overloaded { .. } => problem(
                S::SERVICE_UNAVAILABLE,
                "overloaded",
                "Solver queue full",
                "every solver worker is busy and the queue is full; retry after the Retry-After delay".into(),
                None,
            ),
            AppError::TimedOut { limit_s } => problem(
                S::SERVICE_UNAVAILABLE,
                "timed-out",
                "Time limit exceeded",
                if limit_s.is_finite() {
                    format!("the request did not finish within {limit_s} s; its run was cancelled")
                } else {
                    "the request ran out of time; its run was cancelled".into()
                },
                None,
            ),
            AppError::Internal => problem(
                S::INTERNAL_SERVER_ERROR,
                "internal",
                "Internal error",
                "the solver failed; the error is logged".into(),
                None,
            ),
            AppError::NotFound { path } => {
                problem(S::NOT_FOUND, "not-found", "Not found", format!("no route {path}"), None)
            }
            AppError::NoSuchSite { name, allowed } => problem(
                S::NOT_FOUND,
                "no-such-site",
                "No such site",
                format!("no site `{name}`"),
                Some(&FieldError::new(
                    "name",
                    "is not a site of this service",
                    Some(allowed.clone()),
                )),
            ),
            AppError::NoPolicy { name, allowed } => problem(
                S::NOT_FOUND,
                "no-such-policy",
                "No policy",
                format!("site `{name}` states no wind policy to audit"),
                Some(&FieldError::new(
                    "name",
                    "is not a site with a policy",
                    Some(if allowed.is_empty() {
                        "none: no site states a policy".into()
                    } else {
                        allowed.clone()
                    }),
                )),
            ),
            AppError::MethodNotAllowed => problem(
                S::METHOD_NOT_ALLOWED,
                "method-not-allowed",
                "Method not allowed",
                "this route does not take that method".into(),
                None,
            ),
            AppError::NotAcceptable { asked, allowed } => problem(
                S::NOT_ACCEPTABLE,
                "not-acceptable",
                "Format not available",
                format!("this route cannot answer as {asked}"),
                Some(&FieldError::new("format", "not available here", Some(allowed.clone()))),
            ),
            AppError::UnsupportedMediaType { got } => problem(
                S::UNSUPPORTED_MEDIA_TYPE,
                "unsupported-media-type",
                "Unsupported media type",
                format!("a solver request's body is application/json, not {got}"),
                Some(&FieldError::new(
                    "content-type",
                    format!("is {got}"),
                    Some("application/json".into()),
                )),
            ),
            AppError::Unauthorized { .. } | AppError::Forbidden { .. } => access_problem(self),
            AppError::NoStore => problem(
                S::SERVICE_UNAVAILABLE,
                "no-store",
                "No system of record",
                "this instance keeps no system of record (store.path is empty): ask an instance that does".into(),
                None,
            ),
            AppError::ShuttingDown => problem(
                S::SERVICE_UNAVAILABLE,
                "shutting-down",
                "Shutting down",
                "the service is draining; retry on another replica".into(),
                None,
            ),
        }
    }
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let p = self.to_problem();
        let status = StatusCode::from_u16(p.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
        let body = serde_json::to_vec(&p).unwrap_or_default();
        let mut response = (status, body).into_response();
        let headers = response.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        let retry = match &self {
            AppError::Overloaded { retry_after_s } => Some(*retry_after_s),
            AppError::Api(ApiError::NotReady { retry_after_s, .. }) => Some(*retry_after_s),
            AppError::TimedOut { .. }
            | AppError::ShuttingDown
            | AppError::Api(ApiError::Model(ModelError::Cancelled)) => Some(1),
            _ => None,
        };
        if let Some(s) = retry {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        if matches!(self, AppError::Unauthorized { .. }) {
            headers.insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"gustlimit\""),
            );
        }
        response
    }
}
