//! `POST /sites/{name}/readings`: a batch of readings into the system of record. The service
//! keeps the site's rule ([`crate::model::operating::window`]): a retry adds nothing, a reading
//! a little late is put in its place, the postings in force and the log are written before the
//! answer is given.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::in_force::{InForceResponse, LogChange, in_force_of};
use super::postings::RefusedReading;
use super::readings::ReadingNames;
use super::replay::operating_error;
use super::{ReadingBlock, Site, WindRecord};
use crate::api::error::short_number;
use crate::api::{ApiError, Context};
use crate::model::operating::{Arrival, Change, ChangeRule, Refold, State, Window, arrival, refold};
use crate::store::{ChangeEntry, Entry, LogRow, SiteRecord, SiteWriter, Store, StoreError, StoredReading};

/// What the system-of-record operations need beside the site: the store, how late a reading
/// may arrive, and the service's clock.
#[derive(Debug, Clone, Copy)]
pub struct Keeping<'a> {
    pub store: &'a dyn Store,
    pub window: Window,
    /// Now (s since the Unix epoch).
    pub now_s: f64,
}

/// A batch of readings from a logger or a gateway.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReadingsRequest {
    /// The readings, in any order. One reading per instant: a reading at the time of one kept
    /// with the same values is a duplicate (a retry adds nothing); with other values it is
    /// refused naming the one kept. A reading more than `store.late_window_s` behind the latest
    /// kept, or more than `limits.max_reading_ahead_s` ahead of the service's clock, is refused
    /// naming itself; the others are taken.
    pub readings: Vec<ReadingBlock>,
}

/// What a batch did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ReadingsResponse {
    /// How many readings were kept.
    pub taken: usize,
    /// How many repeated a reading kept (same time and values): nothing added.
    pub duplicates: usize,
    /// The readings left out, each naming itself and why; the others were taken.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub refused: Vec<RefusedReading>,
    /// The log rows the batch wrote: changes, and retractions of changes a late reading undid.
    pub logged: Vec<LogChange>,
    /// The postings in force once the batch was taken in (as `GET /sites/{name}/postings`).
    pub in_force: InForceResponse,
}

fn store_error(e: StoreError) -> ApiError {
    ApiError::Store(e.to_string())
}

/// Takes a batch in (module docs); the log rows written, for the live stream, beside the answer.
pub fn ingest(
    site: &Site,
    keeping: Keeping,
    req: &ReadingsRequest,
    ctx: &Context,
) -> Result<(ReadingsResponse, Vec<LogRow>), ApiError> {
    crate::api::rules::READINGS
        .check(req.readings.len(), &ctx.limits)
        .map_err(ApiError::Invalid)?;
    let given = WindRecord::from_blocks(&site.file, &req.readings, ReadingNames::Json("readings"))
        .map_err(ApiError::Invalid)?;
    let table = site.table()?;
    let mut writer = keeping.store.writer(&site.file.name).map_err(store_error)?;
    let mut record = match writer.record().map_err(store_error)? {
        Some(r) if r.table_id == site.table_id => r,
        // A new table (another site file or build): its steps are not the old table's, so the
        // rule starts afresh, strict, from the readings the old checkpoint had not made final.
        Some(old) => SiteRecord {
            table_id: site.table_id.clone(),
            checkpoint: State::default(),
            through_s: old.through_s,
            state: State::default(),
            latest_s: old.latest_s,
        },
        None => SiteRecord {
            table_id: site.table_id.clone(),
            checkpoint: State::default(),
            through_s: None,
            state: State::default(),
            latest_s: None,
        },
    };
    let ahead = ctx.limits.max_reading_ahead_s;
    let (mut taken, mut duplicates, mut refused) = (0, 0, Vec::new());
    for (i, r) in given.readings.iter().enumerate() {
        if r.time_s > keeping.now_s + ahead {
            refused.push(RefusedReading {
                field: format!("readings[{i}].time"),
                message: format!(
                    "is {} s ahead of the service's clock; at most {ahead} s ahead (limits.max_reading_ahead_s): left out",
                    short_number(r.time_s - keeping.now_s)
                ),
            });
            continue;
        }
        let kept = writer.reading_at(r.time_s).map_err(store_error)?;
        let floor_s = keeping.window.floor_s(record.through_s, record.latest_s);
        match arrival(r, kept.as_ref().map(|k| &k.reading), floor_s) {
            Arrival::Take => {
                writer
                    .insert_reading(&StoredReading {
                        reading: *r,
                        time: given.times[i].clone(),
                        direction_from_deg: given.directions_from_deg[i],
                    })
                    .map_err(store_error)?;
                taken += 1;
            }
            Arrival::Duplicate => duplicates += 1,
            Arrival::Conflict { kept: k } => refused.push(RefusedReading {
                field: format!("readings[{i}]"),
                message: format!(
                    "is at the time of a reading kept with other values (gust {} m/s, {}° to the deck): left out; one reading per instant",
                    short_number(k.gust_ms),
                    short_number(k.deck_angle_deg)
                ),
            }),
            Arrival::BehindWindow { floor_s } => refused.push(RefusedReading {
                field: format!("readings[{i}].time"),
                message: format!(
                    "is {} s behind the latest reading kept ({}); a reading must be later than {} (at most store.late_window_s = {} s behind, and after the last reading the rule has made final): left out",
                    short_number(record.latest_s.unwrap_or(floor_s) - r.time_s),
                    record.latest_s.map_or_else(String::new, super::in_force::rfc3339),
                    super::in_force::rfc3339(floor_s),
                    short_number(keeping.window.late_s)
                ),
            }),
        }
    }
    let mut written = Vec::new();
    if taken > 0 {
        written = fold_and_log(site, &table, keeping, &mut *writer, &mut record)?;
        writer.set_record(&record).map_err(store_error)?;
        writer.commit().map_err(store_error)?;
    } else {
        // Nothing to keep: the write is dropped, and with it the lock.
        drop(writer);
    }
    let in_force = in_force_of(site, &table, Some(&record), keeping)?;
    Ok((
        ReadingsResponse {
            taken,
            duplicates,
            refused,
            logged: written.iter().map(|r| LogChange::of(site, r)).collect(),
            in_force,
        },
        written,
    ))
}

/// Folds the rule again from the checkpoint over the open readings, writes the log's difference
/// (retractions of the changes the fold no longer makes, then the new ones in time order) and
/// moves `record` on; the rows written.
fn fold_and_log(
    site: &Site,
    table: &crate::model::operating::SiteTable,
    keeping: Keeping,
    writer: &mut dyn SiteWriter,
    record: &mut SiteRecord,
) -> Result<Vec<LogRow>, ApiError> {
    let open = writer.readings_after(record.through_s).map_err(store_error)?;
    let readings: Vec<_> = open.iter().map(|r| r.reading).collect();
    let rule = site.file.hysteresis;
    let Refold {
        checkpoint,
        state,
        in_force,
        changes,
        ..
    } = refold(table, &rule, &record.checkpoint, &readings, keeping.window)
        .map_err(|e| operating_error(e, ReadingNames::Json("readings")))?;
    let made: Vec<ChangeEntry> = changes
        .iter()
        .map(|c: &Change| ChangeEntry {
            class: c.class,
            from: c.from,
            to: c.to,
            rule: c.rule,
            reading: open[c.reading].clone(),
            table_id: site.table_id.clone(),
        })
        .collect();
    let standing = writer.open_changes(record.through_s).map_err(store_error)?;
    let mut rows = Vec::new();
    let mut append = |writer: &mut dyn SiteWriter, entry: Entry| -> Result<(), ApiError> {
        let id = writer.append(&entry, &in_force, keeping.now_s).map_err(store_error)?;
        rows.push(LogRow {
            id,
            site: site.file.name.clone(),
            recorded_s: keeping.now_s,
            in_force: in_force.clone(),
            entry,
        });
        Ok(())
    };
    for row in &standing {
        if let Entry::Change(c) = &row.entry
            && !made.contains(c)
        {
            append(
                writer,
                Entry::Retraction {
                    retracts: row.id,
                    class: c.class,
                },
            )?;
        }
    }
    for c in made {
        if !standing.iter().any(|row| row.entry == Entry::Change(c.clone())) {
            append(writer, Entry::Change(c))?;
        }
    }
    record.through_s = match (checkpoint.last_time_s(), record.through_s) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    record.checkpoint = checkpoint;
    record.state = state;
    record.latest_s = open.last().map(|r| r.reading.time_s).or(record.latest_s);
    Ok(rows)
}

/// The rule a change of the log names, for the CSV.
pub fn rule_name(rule: Option<ChangeRule>) -> &'static str {
    rule.map_or("", ChangeRule::name)
}
