//! `GET /sites/{name}/postings` and `GET /sites/{name}/changes`: the postings in force as the
//! system of record keeps them, and its log. When readings stop, a posting holds and the site
//! says it is stale: nothing here relaxes for want of readings.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::Site;
use super::ingest::{Keeping, rule_name};
use crate::api::error::short_number;
use crate::api::{ApiError, FieldError};
use crate::model::advisory::Posting;
use crate::model::operating::{ChangeRule, SiteTable, State};
use crate::store::{Entry, LogRow, SiteRecord};

/// The most changes one `GET /sites/{name}/changes` answers.
pub const MAX_CHANGES_PER_ANSWER: usize = 10_000;

/// A time (s since the Unix epoch) in RFC 3339, UTC, to the millisecond.
pub fn rfc3339(time_s: f64) -> String {
    let ns = (time_s * 1e9).round() as i128;
    jiff::Timestamp::from_nanosecond(ns).map_or_else(|_| short_number(time_s), |t| format!("{t:.3}"))
}

/// What a row of the log says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum LogKind {
    /// A change of posting.
    Change,
    /// A change written before, undone by a late reading: the rule in time order no longer
    /// makes it.
    Retraction,
}

/// A row of the log, as answers and the live stream give it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct LogChange {
    /// The row's id: ascending in the order rows were written (the live stream's event id).
    pub id: i64,
    pub class: String,
    pub kind: LogKind,
    /// For a retraction, the id of the change it undoes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retracts: Option<i64>,
    /// For a change: the posting before and after.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<Posting>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<Posting>,
    /// For a change: the part of the rule that made it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rule: Option<ChangeRule>,
    /// For a change: the reading that caused it, its time as sent and as seconds since the Unix
    /// epoch, its gust (m/s, after the gust factor for a mean) and direction (from north).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gust_ms: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction_from_deg: Option<f64>,
    /// For a change: the identity of the site table the rule used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table_id: Option<String>,
    /// When the service wrote the row (RFC 3339, its clock).
    pub recorded: String,
    /// The class's posting in force once the batch that wrote the row was taken in.
    pub in_force: Posting,
}

impl LogChange {
    /// The answer's form of a stored row.
    pub fn of(site: &Site, row: &LogRow) -> Self {
        let (class, change) = match &row.entry {
            Entry::Change(c) => (c.class, Some(c)),
            Entry::Retraction { class, .. } => (*class, None),
        };
        LogChange {
            id: row.id,
            class: site.file.class_name(class),
            kind: if change.is_some() {
                LogKind::Change
            } else {
                LogKind::Retraction
            },
            retracts: match row.entry {
                Entry::Retraction { retracts, .. } => Some(retracts),
                Entry::Change(_) => None,
            },
            from: change.map(|c| c.from),
            to: change.map(|c| c.to),
            rule: change.map(|c| c.rule),
            time: change.map(|c| c.reading.time.clone()),
            time_s: change.map(|c| c.reading.reading.time_s),
            gust_ms: change.map(|c| c.reading.reading.gust_ms),
            direction_from_deg: change.map(|c| c.reading.direction_from_deg),
            table_id: change.map(|c| c.table_id.clone()),
            recorded: rfc3339(row.recorded_s),
            in_force: row
                .in_force
                .get(class)
                .copied()
                .unwrap_or(crate::model::operating::CLOSED),
        }
    }
}

/// One class's posting in force.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ClassInForce {
    pub class: String,
    pub posting: Posting,
    /// The change that put it in force (its reading, its rule, its table); none while the site
    /// has taken no reading, or since a new table started the rule afresh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub since: Option<LogChange>,
}

/// The postings in force of a site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct InForceResponse {
    pub site: String,
    /// The identity of the site table the postings are read from.
    pub table_id: String,
    /// The time of the latest reading kept (RFC 3339), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latest_reading: Option<String>,
    /// Whether no reading has been kept for longer than `hysteresis.stale_after_s` (or none
    /// ever): the postings hold, and the next reading starts strict.
    pub stale: bool,
    /// Whether the rule is still settling after a strict start (the strictest posting is held).
    pub settling: bool,
    pub postings: Vec<ClassInForce>,
}

/// The postings in force of `site` from what is kept of it (`record`: none before its first
/// reading, when every class is at its strictest step).
pub fn in_force_of(
    site: &Site,
    table: &SiteTable,
    record: Option<&SiteRecord>,
    keeping: Keeping,
) -> Result<InForceResponse, ApiError> {
    // A record of another table is read as the next batch will take it: a new rule, strict.
    let current = record.filter(|r| r.table_id == site.table_id);
    let state = current.map_or_else(State::default, |r| r.state.clone());
    let classes = site.file.vehicle_classes.len();
    let posting = |c: usize| {
        let steps = table.steps(c);
        state
            .classes
            .get(c)
            .and_then(|cs| steps.get(cs.step).copied())
            .unwrap_or(steps[steps.len() - 1])
    };
    let last = if current.is_some() {
        keeping
            .store
            .last_changes(&site.file.name, classes)
            .map_err(|e| ApiError::Store(e.to_string()))?
    } else {
        Vec::new()
    };
    let latest_s = record.and_then(|r| r.latest_s);
    Ok(InForceResponse {
        site: site.file.name.clone(),
        table_id: site.table_id.clone(),
        latest_reading: latest_s.map(rfc3339),
        stale: latest_s.is_none_or(|t| keeping.now_s - t > site.file.hysteresis.stale_after_s),
        settling: state.settling(),
        postings: (0..classes)
            .map(|c| ClassInForce {
                class: site.file.class_name(c),
                posting: posting(c),
                // The change that put this posting in force under this table (a class the new
                // table's strict start left where it was has none).
                since: last
                    .iter()
                    .find(|row| {
                        matches!(&row.entry, Entry::Change(ch)
                            if ch.class == c && ch.table_id == site.table_id && ch.to == posting(c))
                    })
                    .map(|row| LogChange::of(site, row)),
            })
            .collect(),
    })
}

/// `GET /sites/{name}/postings`.
pub fn postings_in_force(site: &Site, keeping: Keeping) -> Result<InForceResponse, ApiError> {
    let table = site.table()?;
    let record = keeping
        .store
        .site(&site.file.name)
        .map_err(|e| ApiError::Store(e.to_string()))?;
    in_force_of(site, &table, record.as_ref(), keeping)
}

/// The log of a site: the changes standing (not retracted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ChangesResponse {
    pub site: String,
    /// The changes caused by readings at or after `since` (or the `last` latest), oldest
    /// reading first.
    pub changes: Vec<LogChange>,
    /// Whether there are more than `limit`: ask again from the last one's time (never with
    /// `last`).
    pub truncated: bool,
}

/// Which changes `GET /sites/{name}/changes` answers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChangesWanted {
    /// Those caused by readings at or after this RFC 3339 time: 24 hours before now when absent,
    /// any time with `last`.
    pub since: Option<String>,
    /// The oldest this many, 1 to [`MAX_CHANGES_PER_ANSWER`] (1,000 when absent).
    pub limit: Option<usize>,
    /// The latest this many instead, 1 to [`MAX_CHANGES_PER_ANSWER`] (a board's recent changes;
    /// `limit` then does not apply).
    pub last: Option<usize>,
}

/// Checks a count of changes named `field`.
fn count_of(field: &str, n: usize) -> Result<usize, ApiError> {
    if (1..=MAX_CHANGES_PER_ANSWER).contains(&n) {
        Ok(n)
    } else {
        Err(ApiError::Invalid(FieldError::new(
            field,
            format!("is {n}"),
            Some(format!("1 to {MAX_CHANGES_PER_ANSWER}")),
        )))
    }
}

/// `GET /sites/{name}/changes` ([`ChangesWanted`]).
pub fn changes(site: &Site, keeping: Keeping, wanted: &ChangesWanted) -> Result<ChangesResponse, ApiError> {
    let store_error = |e: crate::store::StoreError| ApiError::Store(e.to_string());
    let since_s = match wanted.since.as_deref() {
        None if wanted.last.is_some() => f64::NEG_INFINITY,
        None => keeping.now_s - 86_400.0,
        Some(t) => {
            super::parse_time(t)
                .ok_or_else(|| {
                    ApiError::Invalid(FieldError::new(
                        "since",
                        "is not an RFC 3339 time",
                        Some("e.g. 2026-12-15T14:00:00Z".into()),
                    ))
                })?
                .0
        }
    };
    // Each count is checked when given, `limit` even beside `last` (where it does not apply).
    let limit = count_of("limit", wanted.limit.unwrap_or(1000))?;
    if let Some(last) = wanted.last {
        let rows = keeping
            .store
            .latest_changes(&site.file.name, since_s, count_of("last", last)?)
            .map_err(store_error)?;
        return Ok(ChangesResponse {
            site: site.file.name.clone(),
            changes: rows.iter().map(|r| LogChange::of(site, r)).collect(),
            truncated: false,
        });
    }
    let mut rows = keeping
        .store
        .changes(&site.file.name, since_s, limit + 1)
        .map_err(store_error)?;
    let truncated = rows.len() > limit;
    rows.truncate(limit);
    Ok(ChangesResponse {
        site: site.file.name.clone(),
        changes: rows.iter().map(|r| LogChange::of(site, r)).collect(),
        truncated,
    })
}

/// The log as CSV: a row per change, the postings as their labels.
pub fn changes_csv(answer: &ChangesResponse) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record([
        "id",
        "class",
        "time",
        "time_s",
        "from_kmh",
        "to_kmh",
        "rule",
        "gust_ms",
        "direction_from_deg",
        "table_id",
        "recorded",
    ]);
    let label = |p: Option<Posting>| p.as_ref().map_or(String::new(), super::chart::posting_cell);
    let number = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
    for c in &answer.changes {
        let _ = w.write_record([
            c.id.to_string(),
            c.class.clone(),
            c.time.clone().unwrap_or_default(),
            number(c.time_s),
            label(c.from),
            label(c.to),
            rule_name(c.rule).to_string(),
            number(c.gust_ms),
            number(c.direction_from_deg),
            c.table_id.clone().unwrap_or_default(),
            c.recorded.clone(),
        ]);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}
