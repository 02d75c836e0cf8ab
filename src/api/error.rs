//! Errors of the request layer.

use serde::{Deserialize, Serialize};
use thiserror::Error;
use utoipa::ToSchema;

use crate::model::ModelError;
use crate::plot::DrawError;

/// A request field that is malformed or out of range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema, Error)]
#[error("{field}: {message}{}", allowed.as_ref().map(|a| format!(" (allowed: {a})")).unwrap_or_default())]
pub struct FieldError {
    /// Dotted path of the offending field, e.g. `road.class` or `gust_speeds_ms[2]`.
    pub field: String,
    /// What is wrong.
    pub message: String,
    /// The allowed range or values.
    pub allowed: Option<String>,
}

/// The longest field path and message an error repeats (characters): an error echoes what the
/// client sent (a preset name, a map key, a parser's view of the body), and a stranger's
/// 200 kB name must not come back, or go into the log, whole.
pub const MAX_ECHO_CHARS: usize = 160;

/// The longest allowed range an error states (ours, but it may list the fleet's names).
pub const MAX_ALLOWED_CHARS: usize = 640;

/// `s` cut to `max` characters, with `…` where it was cut.
fn shorten(s: String, max: usize) -> String {
    match s.char_indices().nth(max) {
        Some((at, _)) => format!("{}…", &s[..at]),
        None => s,
    }
}

impl FieldError {
    /// A new field error; the field and message are cut to [`MAX_ECHO_CHARS`] characters, the
    /// allowed range to [`MAX_ALLOWED_CHARS`].
    pub fn new(field: impl Into<String>, message: impl Into<String>, allowed: Option<String>) -> Self {
        Self {
            field: shorten(field.into(), MAX_ECHO_CHARS),
            message: shorten(message.into(), MAX_ECHO_CHARS),
            allowed: allowed.map(|a| shorten(a, MAX_ALLOWED_CHARS)),
        }
    }

    /// A value outside its range.
    pub fn range(field: &str, value: f64, allowed: String) -> Self {
        Self::new(field, format!("{} is out of range", short_number(value)), Some(allowed))
    }

    /// The same error, naming `field` instead.
    pub fn renamed(self, field: String) -> Self {
        Self {
            field: shorten(field, MAX_ECHO_CHARS),
            ..self
        }
    }
}

/// A number as an error writes it: the shortest digits that read back to it, in exponent form
/// when it is very large or very small (so `1e308` is 5 characters, not 309).
pub fn short_number(x: f64) -> String {
    if x.is_finite() && x != 0.0 && !(1e-6..1e9).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl ApiError {
    /// The same error, its field named `field` (an error of a field; any other unchanged).
    pub fn renamed(self, field: String) -> Self {
        match self {
            ApiError::Malformed(f) => ApiError::Malformed(f.renamed(field)),
            ApiError::Invalid(f) => ApiError::Invalid(f.renamed(field)),
            ApiError::Conflict(f) => ApiError::Conflict(f.renamed(field)),
            ApiError::Ahead(f) => ApiError::Ahead(f.renamed(field)),
            other => other,
        }
    }
}

/// Everything that can go wrong answering a request.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ApiError {
    /// The body is not valid JSON or does not fit the request's shape.
    #[error("malformed request: {0}")]
    Malformed(FieldError),
    /// A field is out of its allowed range.
    #[error("invalid request: {0}")]
    Invalid(FieldError),
    /// The request conflicts with the state it carries: a reading older than the state's last
    /// (`/sites/{name}/postings`), or two readings of one instant with other values in a record.
    #[error("conflicts with the state: {0}")]
    Conflict(FieldError),
    /// The model refused the inputs or could not complete the run.
    #[error("the model could not answer: {0}")]
    Model(ModelError),
    /// The request's worst-case work exceeds the configured budget: refused before it runs.
    #[error("over budget: {0}")]
    OverBudget(Box<OverBudget>),
    /// An answer could not be drawn as a chart (a bug).
    #[error("the answer could not be drawn: {0}")]
    Render(RenderError),
    /// A reading of a live call is dated further ahead of the service's clock than
    /// `limits.max_reading_ahead_s` allows (a schema cannot say what the time is now).
    #[error("ahead of the clock: {0}")]
    Ahead(FieldError),
    /// A site's table (or its policy's audit) is not computed (yet): the call can be made again
    /// after `retry_after_s`.
    #[error("the {what} of site `{site}` is {status}")]
    NotReady {
        site: String,
        /// `table` or `policy audit`.
        what: &'static str,
        /// `computing`, `failed` or `cancelled`.
        status: &'static str,
        retry_after_s: u64,
    },
    /// The system of record failed (I/O, a lock held too long): nothing of the request was kept.
    /// The message is for the log, not the client.
    #[error("the system of record failed: {0}")]
    Store(String),
}

/// What kind of failure an [`ApiError`] is, named once for every transport: the HTTP problem
/// type is `urn:gustlimit:problem:` + [`ErrorKind::slug`], and the command line writes the same
/// slug as its `error`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Not JSON, or not the request's shape.
    MalformedRequest,
    /// A field outside what the schema allows.
    InvalidField,
    /// Over a cost bound.
    OverBudget,
    /// In conflict with the state the request carries (a site's postings).
    StateConflict,
    /// The model refused the inputs.
    ModelCannotAnswer,
    /// A bug (an answer that could not be drawn).
    Internal,
    /// A live reading dated ahead of the service's clock.
    TimeAhead,
    /// A site's table is not computed yet.
    TableNotReady,
    /// The system of record failed; nothing of the request was kept.
    StoreUnavailable,
}

impl ErrorKind {
    /// The name: `malformed-request`, `invalid-field`, `over-budget`, `state-conflict`,
    /// `model-cannot-answer`, `internal`, `time-ahead`, `table-not-ready`, `store-unavailable`.
    pub fn slug(self) -> &'static str {
        match self {
            ErrorKind::MalformedRequest => "malformed-request",
            ErrorKind::InvalidField => "invalid-field",
            ErrorKind::OverBudget => "over-budget",
            ErrorKind::StateConflict => "state-conflict",
            ErrorKind::ModelCannotAnswer => "model-cannot-answer",
            ErrorKind::Internal => "internal",
            ErrorKind::TimeAhead => "time-ahead",
            ErrorKind::TableNotReady => "table-not-ready",
            ErrorKind::StoreUnavailable => "store-unavailable",
        }
    }

    /// A short human title.
    pub fn title(self) -> &'static str {
        match self {
            ErrorKind::MalformedRequest => "Malformed request",
            ErrorKind::InvalidField => "Invalid field",
            ErrorKind::OverBudget => "Request too large to run",
            ErrorKind::StateConflict => "Conflicts with the state passed",
            ErrorKind::ModelCannotAnswer => "The model cannot answer these inputs",
            ErrorKind::Internal => "Internal error",
            ErrorKind::TimeAhead => "A reading is dated ahead of the clock",
            ErrorKind::TableNotReady => "The site's table, audit or exposure is not ready",
            ErrorKind::StoreUnavailable => "The system of record is unavailable",
        }
    }
}

impl ApiError {
    /// The kind of failure.
    pub fn kind(&self) -> ErrorKind {
        match self {
            ApiError::Malformed(_) => ErrorKind::MalformedRequest,
            ApiError::Invalid(_) => ErrorKind::InvalidField,
            ApiError::Conflict(_) => ErrorKind::StateConflict,
            ApiError::OverBudget(_) => ErrorKind::OverBudget,
            ApiError::Model(_) => ErrorKind::ModelCannotAnswer,
            ApiError::Render(_) => ErrorKind::Internal,
            ApiError::Ahead(_) => ErrorKind::TimeAhead,
            ApiError::NotReady { .. } => ErrorKind::TableNotReady,
            ApiError::Store(_) => ErrorKind::StoreUnavailable,
        }
    }

    /// The request field to change and what is allowed, as both transports report them.
    pub fn field(&self) -> Option<FieldError> {
        match self {
            ApiError::Malformed(f) | ApiError::Invalid(f) | ApiError::Conflict(f) | ApiError::Ahead(f) => {
                Some(f.clone())
            }
            ApiError::OverBudget(o) => Some(FieldError::new(o.field(), "makes the request large", Some(o.allowed()))),
            ApiError::Model(m) => model_error_field(m).map(|f| {
                let allowed = match m {
                    ModelError::OutOfRange { allowed, .. } => Some(allowed.to_string()),
                    _ => None,
                };
                FieldError::new(f, m.to_string(), allowed)
            }),
            ApiError::Render(_) | ApiError::NotReady { .. } | ApiError::Store(_) => None,
        }
    }
}

/// A request refused because its worst-case work ([`crate::model::cost::Work`]) exceeds the
/// budget of `limits.max_steps_per_request` or `limits.max_road_points_per_request`, or its
/// size another cost limit ([`OverBudget::size`]): the one refusal a schema-valid body can get.
#[derive(Debug, Clone, PartialEq, Error)]
#[error(
    "this request {} {needed:.0} {what}; the bound is {limit:.0} ({limit_name}). It is large by {}",
    if *stopped { "was stopped after" } else { "needs up to" },
    dimensions_text(dimensions)
)]
pub struct OverBudget {
    /// What is counted: `integration steps in the worst case`, `samples in the answer`, …
    pub what: &'static str,
    /// The configuration key of the bound.
    pub limit_name: &'static str,
    pub limit: f64,
    pub needed: f64,
    /// The request fields that make it large, with their values (a count for a list or a
    /// grid, else the field's value), the first the most direct to change.
    pub dimensions: Vec<(&'static str, f64)>,
    /// Whether the request ran and was stopped after `needed` (a metered run past its budget)
    /// rather than refused before it ran.
    pub stopped: bool,
}

fn dimensions_text(d: &[(&'static str, f64)]) -> String {
    d.iter()
        .map(|(f, v)| format!("{f} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl OverBudget {
    /// The refusal of `work` for the bound it exceeds.
    pub fn new(
        exceeded: crate::model::cost::Exceeded,
        work: crate::model::cost::Work,
        budget: crate::model::cost::Budget,
        dimensions: Vec<(&'static str, f64)>,
    ) -> Self {
        use crate::model::cost::Exceeded;
        let (what, limit_name, limit, needed) = match exceeded {
            Exceeded::Steps => (
                "integration steps in the worst case",
                "limits.max_steps_per_request",
                budget.max_steps,
                work.steps,
            ),
            Exceeded::RoadPoints => (
                "road points in the worst case",
                "limits.max_road_points_per_request",
                budget.max_road_points,
                work.road_points,
            ),
        };
        Self::size(what, limit_name, limit, needed, dimensions)
    }

    /// The refusal of a request whose size exceeds a limit other than the step and road-point
    /// budget (the steps of one run, the samples of an answer, the runs or combinations of
    /// one request): `needed` of `what` where `limit_name` allows `limit`. Every such size is
    /// a cost bound, refused with the same problem type as the budget.
    pub fn size(
        what: &'static str,
        limit_name: &'static str,
        limit: f64,
        needed: f64,
        dimensions: Vec<(&'static str, f64)>,
    ) -> Self {
        Self {
            what,
            limit_name,
            limit,
            needed,
            dimensions,
            stopped: false,
        }
    }

    /// The field to change first.
    pub fn field(&self) -> &'static str {
        self.dimensions.first().map(|d| d.0).unwrap_or("body")
    }

    /// The allowed amount, as an error states it.
    pub fn allowed(&self) -> String {
        format!(
            "a request of at most {:.0} {} ({})",
            self.limit, self.what, self.limit_name
        )
    }
}

/// The request field a model error is about, in the request's dotted names: what a client
/// must change for the model to answer (`None` for a cancelled run).
pub fn model_error_field(e: &ModelError) -> Option<String> {
    let field = match e {
        ModelError::OutOfRange { name, .. } => name,
        ModelError::InvalidVehicle(_) | ModelError::MassNotPositiveDefinite => "vehicle.parameters",
        ModelError::SingularSystem { .. } | ModelError::InvalidTimeStep { .. } | ModelError::NonFinite { .. } => {
            "solver.dt_s"
        }
        ModelError::UnstableTheta { .. } => "solver.theta",
        ModelError::CoefficientTableRange { .. } => "aero.coefficients",
        ModelError::BisectOnRoughRoad { .. } => "search.method",
        ModelError::Cancelled | ModelError::StepAllowanceSpent { .. } => return None,
    };
    Some(field.to_string())
}

impl From<FieldError> for ApiError {
    fn from(e: FieldError) -> Self {
        ApiError::Invalid(e)
    }
}

impl From<ModelError> for ApiError {
    fn from(e: ModelError) -> Self {
        ApiError::Model(e)
    }
}

/// Parses a request body, naming the path of a field that does not fit.
///
/// The body must be a JSON object (serde would otherwise read a struct from a positional array).
pub fn parse<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, ApiError> {
    if body.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return Err(ApiError::Malformed(FieldError::new(
            "body",
            "must be a JSON object",
            None,
        )));
    }
    let mut de = serde_json::Deserializer::from_slice(body);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let message = e.into_inner().to_string();
        let top = path == "." || path == "?";
        // A missing or repeated key is named by serde's message, not by the path (which stops
        // at the object holding it): name it in the field.
        let key = ["missing field `", "duplicate field `"]
            .iter()
            .find_map(|p| message.strip_prefix(p))
            .and_then(|rest| rest.split('`').next());
        let field = match (key, top) {
            (Some(k), true) => k.to_string(),
            (Some(k), false) => format!("{path}.{k}"),
            (None, true) => "body".to_string(),
            (None, false) => path,
        };
        ApiError::Malformed(FieldError::new(field, message, None))
    })?;
    de.end()
        .map_err(|e| ApiError::Malformed(FieldError::new("body", e.to_string(), None)))?;
    Ok(value)
}

/// An answer that could not be drawn or tabulated (a bug: every answer can be).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The stored JSON is not the answer type it should be.
    #[error("the answer to draw is not its type's JSON: {0}")]
    NotTheAnswer(String),
    /// A chart names a series the answer does not have.
    #[error("the answer has no series `{0}` to draw")]
    NoSeries(String),
    #[error(transparent)]
    Draw(#[from] DrawError),
}

/// Checks that a number is finite and within `[lo, hi]`.
pub fn within(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, FieldError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(FieldError::range(
            field,
            value,
            format!("[{lo}, {hi}]{}{unit}", if unit.is_empty() { "" } else { " " }),
        ))
    }
}

/// A request field and its value, as a dimension of a request's size.
pub type Dimension = (&'static str, f64);

/// Refuses a size over a cost bound other than the step and road-point budget, with the
/// budget's problem type ([`OverBudget::size`]): `needed` of `what` where the configuration's
/// `limit_name` allows `limit`; `dimensions` name the fields that make it large, the most
/// direct first.
pub fn within_bound(
    what: &'static str,
    limit_name: &'static str,
    limit: usize,
    needed: f64,
    dimensions: Vec<Dimension>,
) -> Result<(), ApiError> {
    if needed <= limit as f64 {
        return Ok(());
    }
    Err(ApiError::OverBudget(Box::new(OverBudget::size(
        what,
        limit_name,
        limit as f64,
        needed,
        dimensions,
    ))))
}
