//! The system of record: each site's readings, the rule's checkpoint and the postings in force,
//! and the log of changes, in a real database (docs/operations.md, "The system of record").
//!
//! [`Store`] is what the operations see; [`sqlite::SqliteStore`] keeps it in an embedded SQLite
//! database (WAL), the default. A write goes through a [`SiteWriter`], which holds the site's
//! lock from [`Store::writer`] until [`SiteWriter::commit`]: two writers of one site serialise,
//! so any interleaving of their batches is some order of whole batches, and a writer dropped
//! without committing (an error, a panic, a kill) leaves nothing of its batch.
//!
//! The log is append-only. A change the rule made on readings still open to a late one
//! (`model::operating::window`) may be undone by a late reading; it is then *retracted* by a
//! row of its own, never deleted, so that the log says what was in force when, as announced.
//! The store knows nothing of the rule: it keeps what the operation gives it.

pub mod postgres;
pub mod sqlite;

use serde::{Deserialize, Serialize};

use crate::model::advisory::Posting;
use crate::model::operating::{ChangeRule, Reading, State};

/// A failure of the database (I/O, a corrupt file, a lock held too long).
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database refused or failed an operation.
    #[error("the store failed: {0}")]
    Database(String),
    /// A value read back does not decode (a file written by another program or version).
    #[error("the store holds a value this build cannot read: {0}")]
    Decode(String),
}

/// A reading as kept: the rule's reading and what the client sent beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredReading {
    pub reading: Reading,
    /// Its time as the client wrote it (RFC 3339).
    pub time: String,
    /// Where the wind blew from (degrees from north), as sent.
    pub direction_from_deg: f64,
}

/// What the store keeps of a site beside its readings and its log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiteRecord {
    /// The identity of the table the states below were folded with.
    pub table_id: String,
    /// The rule's state after every reading up to its last one: final.
    pub checkpoint: State,
    /// A reading at or before this time is behind the window (s since the Unix epoch): the
    /// checkpoint's last reading, or, after a new table started the rule afresh, the last
    /// reading the old table's rule took in.
    pub through_s: Option<f64>,
    /// The rule's state after every reading kept: the postings in force.
    pub state: State,
    /// The time of the latest reading kept (s since the Unix epoch).
    pub latest_s: Option<f64>,
}

/// What a log row says.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// A change of posting.
    Change(ChangeEntry),
    /// A change written before was undone by a late reading (the rule in time order no longer
    /// makes it).
    Retraction {
        /// The id of the change undone.
        retracts: i64,
        /// Its class's index.
        class: usize,
    },
}

/// A change of posting as the log keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChangeEntry {
    /// The class's index among the site's classes.
    pub class: usize,
    pub from: Posting,
    pub to: Posting,
    pub rule: ChangeRule,
    /// The reading that caused it.
    pub reading: StoredReading,
    /// The identity of the table the rule used.
    pub table_id: String,
}

/// A row of the log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    /// Ascending in the order rows were written, across every site of the store.
    pub id: i64,
    pub site: String,
    /// When it was written (s since the Unix epoch, the service's clock).
    pub recorded_s: f64,
    /// Per class, the posting in force once the batch that wrote this row was taken in.
    pub in_force: Vec<Posting>,
    pub entry: Entry,
}

/// The system of record (module docs).
pub trait Store: Send + Sync + std::fmt::Debug {
    /// Opens `site` for writing: its lock is held until the writer commits or is dropped.
    fn writer(&self, site: &str) -> Result<Box<dyn SiteWriter + '_>, StoreError>;
    /// What is kept of `site`, if any reading was ever taken.
    fn site(&self, site: &str) -> Result<Option<SiteRecord>, StoreError>;
    /// The log of `site` after row `after_id`, oldest first, at most `limit` rows.
    fn log(&self, site: &str, after_id: i64, limit: usize) -> Result<Vec<LogRow>, StoreError>;
    /// The changes of `site` not retracted, caused by readings at or after `since_s`, oldest
    /// reading first (then class), at most `limit`.
    fn changes(&self, site: &str, since_s: f64, limit: usize) -> Result<Vec<LogRow>, StoreError>;
    /// The `limit` changes of `site` not retracted caused by the latest readings at or after
    /// `since_s`, oldest reading first (then class).
    fn latest_changes(&self, site: &str, since_s: f64, limit: usize) -> Result<Vec<LogRow>, StoreError>;
    /// The last change not retracted of each of the `classes` classes of `site` that has one:
    /// from the end of the class's log, so its cost does not grow with the log.
    fn last_changes(&self, site: &str, classes: usize) -> Result<Vec<LogRow>, StoreError>;
    /// The value of `kind` kept under `identity`, if any ([`Computed`]).
    fn computed(&self, identity: &str, kind: ComputedKind) -> Result<Option<String>, StoreError>;
    /// Keeps a computed value; one already kept under its identity and kind stays as it is (two
    /// replicas computing the same table at once both succeed). The site's values kept under
    /// other identities more than [`COMPUTED_KEPT_S`] before this one go: what the store keeps of
    /// old builds and old files stays bounded.
    fn keep_computed(&self, computed: &Computed) -> Result<(), StoreError>;
}

/// How long the store keeps a site's computed values of another identity (an older build or
/// file) after a newer one is kept (s): 30 days, for a rollback to find its tables.
pub const COMPUTED_KEPT_S: f64 = 30.0 * 86_400.0;

/// What a site's file computes, and the store keeps so that a restart or another replica loads
/// it rather than computing it again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComputedKind {
    /// The restriction table.
    Table,
    /// The evidence for the costs of a policy with traffic.
    Exposure,
    /// The audit of the site's published policy.
    Audit,
}

impl ComputedKind {
    /// Every kind, in the order a site computes them.
    pub const ALL: [ComputedKind; 3] = [ComputedKind::Table, ComputedKind::Exposure, ComputedKind::Audit];

    /// The kind as the `computed` table's `kind` column holds it.
    pub fn name(self) -> &'static str {
        match self {
            ComputedKind::Table => "table",
            ComputedKind::Exposure => "exposure",
            ComputedKind::Audit => "audit",
        }
    }
}

/// A computed value as kept. The store does not read `value`: the operation encodes it and
/// decodes it, and `identity` names everything it was computed from, so that a value is only
/// ever loaded by a build computing it from the same inputs in the same way.
#[derive(Debug, Clone, PartialEq)]
pub struct Computed {
    pub identity: String,
    pub kind: ComputedKind,
    /// The site it was computed for (for an operator reading the table).
    pub site: String,
    /// The value, encoded by the operation (JSON).
    pub value: String,
    /// When it was kept (s since the Unix epoch).
    pub recorded_s: f64,
}

/// One site's write (module docs): read what is kept, add readings and log rows, commit.
pub trait SiteWriter {
    /// What is kept of the site, if any reading was ever taken.
    fn record(&mut self) -> Result<Option<SiteRecord>, StoreError>;
    /// The reading kept at `time_s`, if any.
    fn reading_at(&mut self, time_s: f64) -> Result<Option<StoredReading>, StoreError>;
    /// The readings kept after `after_s` (every one for none), in time order.
    fn readings_after(&mut self, after_s: Option<f64>) -> Result<Vec<StoredReading>, StoreError>;
    /// Keeps a reading (its time is not kept yet).
    fn insert_reading(&mut self, reading: &StoredReading) -> Result<(), StoreError>;
    /// The changes not retracted caused by readings after `after_s` (every one for none).
    fn open_changes(&mut self, after_s: Option<f64>) -> Result<Vec<LogRow>, StoreError>;
    /// Appends a log row (its id and time are the store's); returns its id.
    fn append(&mut self, entry: &Entry, in_force: &[Posting], recorded_s: f64) -> Result<i64, StoreError>;
    /// Replaces what is kept of the site.
    fn set_record(&mut self, record: &SiteRecord) -> Result<(), StoreError>;
    /// Makes the write durable; until then nothing of it is seen by anyone else.
    fn commit(self: Box<Self>) -> Result<(), StoreError>;
}

/// The columns of a log row, in the order [`LogColumns`] holds them (both databases' tables).
pub(crate) const LOG_COLUMNS: &str = "id, site, recorded_s, in_force, kind, class, retracts, from_posting, \
                                      to_posting, rule, table_id, time_s, time, gust_ms, deck_angle_deg, \
                                      direction_from_deg";

/// A log row is a change not retracted (SQL both databases read alike).
pub(crate) const STANDING: &str = "kind = 'change' AND NOT EXISTS (SELECT 1 FROM log AS r WHERE r.retracts = log.id)";

/// A log row's columns as read ([`LOG_COLUMNS`]), before they are decoded.
pub(crate) struct LogColumns {
    pub id: i64,
    pub site: String,
    pub recorded_s: f64,
    pub in_force: String,
    pub kind: String,
    pub class: i64,
    pub retracts: Option<i64>,
    pub from: Option<String>,
    pub to: Option<String>,
    pub rule: Option<String>,
    pub table_id: Option<String>,
    pub time_s: Option<f64>,
    pub time: Option<String>,
    pub gust_ms: Option<f64>,
    pub deck_angle_deg: Option<f64>,
    pub direction_from_deg: Option<f64>,
}

fn json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, StoreError> {
    serde_json::from_str(text).map_err(|e| StoreError::Decode(e.to_string()))
}

impl LogColumns {
    /// The row these columns hold.
    pub fn decode(self) -> Result<LogRow, StoreError> {
        let class = usize::try_from(self.class).map_err(|_| StoreError::Decode(format!("class {}", self.class)))?;
        let missing = |what: &str| StoreError::Decode(format!("log row {} has no {what}", self.id));
        let entry = if self.kind == "retraction" {
            Entry::Retraction {
                retracts: self.retracts.ok_or_else(|| missing("retracts"))?,
                class,
            }
        } else {
            Entry::Change(ChangeEntry {
                class,
                from: json(self.from.as_deref().ok_or_else(|| missing("from_posting"))?)?,
                to: json(self.to.as_deref().ok_or_else(|| missing("to_posting"))?)?,
                rule: json(&format!("\"{}\"", self.rule.as_deref().ok_or_else(|| missing("rule"))?))?,
                reading: StoredReading {
                    reading: Reading {
                        time_s: self.time_s.ok_or_else(|| missing("time_s"))?,
                        gust_ms: self.gust_ms.ok_or_else(|| missing("gust_ms"))?,
                        deck_angle_deg: self.deck_angle_deg.ok_or_else(|| missing("deck_angle_deg"))?,
                    },
                    time: self.time.ok_or_else(|| missing("time"))?,
                    direction_from_deg: self.direction_from_deg.ok_or_else(|| missing("direction_from_deg"))?,
                },
                table_id: self.table_id.ok_or_else(|| missing("table_id"))?,
            })
        };
        Ok(LogRow {
            id: self.id,
            site: self.site,
            recorded_s: self.recorded_s,
            in_force: json(&self.in_force)?,
            entry,
        })
    }
}

/// The columns of a log row to write, in [`LOG_COLUMNS`]' order after `id` (both databases).
pub(crate) struct NewLogColumns {
    pub kind: &'static str,
    pub class: i64,
    pub retracts: Option<i64>,
    pub from: Option<String>,
    pub to: Option<String>,
    pub rule: Option<&'static str>,
    pub table_id: Option<String>,
    pub time_s: Option<f64>,
    pub time: Option<String>,
    pub gust_ms: Option<f64>,
    pub deck_angle_deg: Option<f64>,
    pub direction_from_deg: Option<f64>,
}

impl NewLogColumns {
    /// The columns of `entry`.
    pub fn of(entry: &Entry) -> Result<Self, StoreError> {
        let text = |p: &Posting| serde_json::to_string(p).map_err(|e| StoreError::Decode(e.to_string()));
        Ok(match entry {
            Entry::Retraction { retracts, class } => NewLogColumns {
                kind: "retraction",
                class: *class as i64,
                retracts: Some(*retracts),
                from: None,
                to: None,
                rule: None,
                table_id: None,
                time_s: None,
                time: None,
                gust_ms: None,
                deck_angle_deg: None,
                direction_from_deg: None,
            },
            Entry::Change(c) => NewLogColumns {
                kind: "change",
                class: c.class as i64,
                retracts: None,
                from: Some(text(&c.from)?),
                to: Some(text(&c.to)?),
                rule: Some(c.rule.name()),
                table_id: Some(c.table_id.clone()),
                time_s: Some(c.reading.reading.time_s),
                time: Some(c.reading.time.clone()),
                gust_ms: Some(c.reading.reading.gust_ms),
                deck_angle_deg: Some(c.reading.reading.deck_angle_deg),
                direction_from_deg: Some(c.reading.direction_from_deg),
            },
        })
    }
}
