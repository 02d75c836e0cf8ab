//! `POST /sites/{name}/postings`: the live call. Stateless: the client passes back the state
//! the last call returned (opaque, versioned) with its new readings, so any replica can answer.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::readings::ReadingNames;
use super::replay::{ChangeRow, change_rows, operating_error};
use super::state::{Issuer, STATE_MAX_CHARS, SiteState, decode, encode};
use super::{ReadingBlock, Site, WindRecord, parse_time};
use crate::api::error::short_number;
use crate::api::{ApiError, Context, FieldError};
use crate::model::advisory::Posting;
use crate::model::operating::{Refusal, State, advance};

/// A live call: the previous state (none for the first call) and the readings since.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PostingsRequest {
    /// The `state` of the last answer, unchanged; none for the first call. A state this service
    /// did not issue for this site and its current table within `limits.max_state_age_s` (or
    /// altered in any way, or of another version) is not taken: the call goes on from a new
    /// state, which starts at the strictest posting, and the answer says so in `state_refused`.
    /// Longer than the longest token (32,768 characters) is a 422.
    #[schema(example = json!(null))]
    pub state: Option<String>,
    /// New readings, oldest first, none older than the state's last (409). A reading dated more
    /// than `limits.max_reading_ahead_s` ahead of the service's clock, or at the time of one
    /// already taken but with other values, is left out and named in `refused`; the others are
    /// taken.
    pub readings: Vec<ReadingBlock>,
    /// The time of the call (RFC 3339), for a feed that has gone quiet: when it is more than
    /// `hysteresis.stale_after_s` after the last reading, the answer says `stale` (the posting
    /// in force is held). Not older than the last reading.
    #[schema(example = "2026-12-15T16:50:00Z")]
    pub as_of: Option<String>,
}

/// One class's posting in force.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ClassPosting {
    pub class: String,
    pub posting: Posting,
}

/// A reading left out of a live call, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RefusedReading {
    /// The reading, e.g. `readings[3]`.
    pub field: String,
    pub message: String,
}

/// The answer of a live call.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PostingsResponse {
    pub site: String,
    /// Pass this back with the next readings (an opaque, versioned token).
    pub state: String,
    /// The posting in force per class after the readings.
    pub postings: Vec<ClassPosting>,
    /// Every change the readings caused, in order.
    pub changes: Vec<ChangeRow>,
    /// Whether a gap longer than `hysteresis.stale_after_s` preceded any of the readings, or
    /// followed the last one up to `as_of` (the posting in force is held across it).
    pub stale: bool,
    /// Whether the state is still settling after a strict start (a new or refused state, or a
    /// stale gap): the strictest posting is held until an unbroken run of readings covers the
    /// hold (the relax rule's `hold_s`, else `hysteresis.hold_s`), then the strictest any of
    /// them demanded is put in force.
    pub settling: bool,
    /// Why the `state` sent was not taken, if it was not (the call went on from a new state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_refused: Option<String>,
    /// The readings left out (each names itself); the others were taken.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub refused: Vec<RefusedReading>,
    /// How many readings repeated the one before them (same time and values): counted once.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub duplicates: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// The live call, at the service's clock.
pub fn postings(site: &Site, req: &PostingsRequest, ctx: &Context) -> Result<PostingsResponse, ApiError> {
    let now_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    postings_at(site, req, ctx, now_s)
}

/// The live call with the clock at `now_s` (s since the Unix epoch).
pub fn postings_at(
    site: &Site,
    req: &PostingsRequest,
    ctx: &Context,
    now_s: f64,
) -> Result<PostingsResponse, ApiError> {
    let max = ctx.limits.max_readings_per_request;
    if req.readings.len() > max {
        return Err(ApiError::Invalid(FieldError::new(
            "readings",
            format!("{} readings", req.readings.len()),
            Some(format!("at most {max} (limits.max_readings_per_request)")),
        )));
    }
    if let Some(token) = &req.state
        && token.chars().count() > STATE_MAX_CHARS
    {
        return Err(ApiError::Invalid(FieldError::new(
            "state",
            format!("{} characters", token.chars().count()),
            Some(format!(
                "at most {STATE_MAX_CHARS} (the longest token this service issues)"
            )),
        )));
    }
    let (memory, state_refused) = taken_state(site, req.state.as_deref(), ctx, now_s);
    let given = WindRecord::from_blocks(&site.file, &req.readings, ReadingNames::Json("readings"))
        .map_err(ApiError::Invalid)?;
    let ahead = ctx.limits.max_reading_ahead_s;
    let ahead_message = |time_s: f64| {
        format!(
            "is {} s ahead of the service's clock; at most {ahead} s ahead (limits.max_reading_ahead_s): left out (replay a historical or planned record with /sites/{{name}}/replay)",
            short_number(time_s - now_s)
        )
    };
    // A reading from the future refuses only itself: the state never holds a time ahead of the
    // clock by more than the skew allowed, so it cannot block the real readings after it.
    let (kept, future): (Vec<usize>, Vec<usize>) =
        (0..given.readings.len()).partition(|&i| given.readings[i].time_s <= now_s + ahead);
    let mut refused: Vec<RefusedReading> = future
        .iter()
        .map(|&i| RefusedReading {
            field: format!("readings[{i}].time"),
            message: ahead_message(given.readings[i].time_s),
        })
        .collect();
    let record = given.select(&kept);
    let as_of_s = match &req.as_of {
        None => None,
        Some(t) => {
            let (as_of_s, _) = parse_time(t).ok_or_else(|| {
                ApiError::Invalid(FieldError::new(
                    "as_of",
                    "is not an RFC 3339 time",
                    Some("e.g. 2026-12-15T16:50:00Z".into()),
                ))
            })?;
            if as_of_s > now_s + ahead {
                return Err(ApiError::Ahead(FieldError::new(
                    "as_of",
                    format!("is {} s ahead of the service's clock", short_number(as_of_s - now_s)),
                    Some(format!("at most {ahead} s ahead (limits.max_reading_ahead_s)")),
                )));
            }
            Some(as_of_s)
        }
    };
    let table = site.table()?;
    let rule = site.file.hysteresis;
    let a = advance(&table, &rule, &memory, &record.readings).map_err(|e| match e {
        // Name the reading as it was sent.
        crate::model::operating::OperatingError::OutOfOrder { index, .. } => {
            operating_error(e, ReadingNames::Json("readings")).renamed(format!("readings[{}].time", kept[index]))
        }
        _ => operating_error(e, ReadingNames::Json("readings")),
    })?;
    refused.extend(a.refused.iter().map(|r| conflict(r, &kept)));
    refused.sort_by_key(|r| reading_index(&r.field));
    // A feed that has gone quiet: no reading for longer than the hold of staleness up to now.
    let quiet = match (as_of_s, a.state.last_time_s()) {
        (Some(as_of_s), Some(last)) if as_of_s < last => {
            return Err(ApiError::Conflict(FieldError::new(
                "as_of",
                "is older than the last reading",
                Some("a time at or after the last reading".into()),
            )));
        }
        (Some(as_of_s), Some(last)) => as_of_s - last > rule.stale_after_s,
        _ => false,
    };
    let classes = &site.file.vehicle_classes;
    Ok(PostingsResponse {
        site: site.file.name.clone(),
        postings: (0..classes.len())
            .map(|c| ClassPosting {
                class: site.file.class_name(c),
                posting: a.in_force[c],
            })
            .collect(),
        changes: change_rows(site, &record, &a.changes),
        stale: quiet || a.stale.iter().any(|s| *s),
        settling: a.state.settling(),
        state_refused,
        refused,
        duplicates: a.duplicates,
        state: encode(
            &SiteState {
                site: site.file.name.clone(),
                table: site.table_id.clone(),
                issued_s: now_s,
                memory: a.state,
            },
            &site.key,
        ),
    })
}

/// The state a token carries, if the service takes it. A state not taken is never an error:
/// the call goes on from a new state, which starts strict, so that losing or forging a state can
/// only make a posting stricter; the second value says why it was not taken.
fn taken_state(site: &Site, token: Option<&str>, ctx: &Context, now_s: f64) -> (State, Option<String>) {
    let issuer = Issuer {
        key: &site.key,
        site: &site.file.name,
        table: &site.table_id,
        now_s,
        max_age_s: ctx.limits.max_state_age_s,
    };
    match token.map(|token| decode(token, &issuer)) {
        None => (State::default(), None),
        Some(Ok(s)) => (s.memory, None),
        Some(Err(e)) => (State::default(), Some(e.to_string())),
    }
}

/// The refusal of a reading at the time of one already taken, with other values: `kept` maps
/// the rule's indices back to the request's.
fn conflict(r: &Refusal, kept: &[usize]) -> RefusedReading {
    let taken = match r.taken_index {
        Some(j) => format!("readings[{}]", kept[j]),
        None => "the state's last reading".to_string(),
    };
    RefusedReading {
        field: format!("readings[{}]", kept[r.index]),
        message: format!(
            "is at the time of {taken} (gust {} m/s, {}° to the deck) with other values: left out; one reading per instant",
            short_number(r.taken.gust_ms),
            short_number(r.taken.deck_angle_deg),
        ),
    }
}

/// The index of `readings[i]…` (for the order of the refusals).
fn reading_index(field: &str) -> usize {
    field
        .strip_prefix("readings[")
        .and_then(|rest| rest.split(']').next())
        .and_then(|i| i.parse().ok())
        .unwrap_or(usize::MAX)
}
