//! `POST /sites/{name}/postings`: the live call. Stateless: the client passes back the state
//! the last call returned (opaque, versioned) with its new readings, so any replica can answer.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::replay::{ChangeRow, change_rows, operating_error};
use super::state::{SiteState, decode, encode};
use super::{ReadingBlock, Site, WindRecord, parse_time};
use crate::api::{ApiError, Context, FieldError};
use crate::model::advisory::Posting;
use crate::model::operating::{State, advance};

/// A live call: the previous state (none for the first call) and the readings since.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PostingsRequest {
    /// The `state` of the last answer, unchanged; none for the first call. A state this
    /// service did not issue for this site and its current table (or altered in any way) is
    /// refused (409, `state-conflict`).
    #[schema(example = json!(null))]
    pub state: Option<String>,
    /// New readings, oldest first, none older than the state's last, and none dated more than
    /// `limits.max_reading_ahead_s` ahead of the service's clock (422, `time-ahead`).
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
    let memory = match &req.state {
        None => State::default(),
        Some(token) => {
            decode(token, &site.key, &site.file.name, &site.table_id)
                .map_err(|e| {
                    ApiError::Conflict(FieldError::new(
                        "state",
                        e.to_string(),
                        Some("the `state` of this site's last answer, unchanged".into()),
                    ))
                })?
                .memory
        }
    };
    let record = WindRecord::from_blocks(&site.file, &req.readings, "readings").map_err(ApiError::Invalid)?;
    let ahead = ctx.limits.max_reading_ahead_s;
    let too_far_ahead = |field: String, time_s: f64| {
        ApiError::Ahead(FieldError::new(
            field,
            format!("is {:.0} s ahead of the service's clock", time_s - now_s),
            Some(format!(
                "at most {ahead} s ahead (limits.max_reading_ahead_s); replay a historical or planned record with /sites/{{name}}/replay"
            )),
        ))
    };
    if let Some(i) = record.readings.iter().position(|r| r.time_s > now_s + ahead) {
        return Err(too_far_ahead(format!("readings[{i}].time"), record.readings[i].time_s));
    }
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
                return Err(too_far_ahead("as_of".into(), as_of_s));
            }
            Some(as_of_s)
        }
    };
    let table = site.table()?;
    let rule = site.file.hysteresis;
    let a = advance(&table, &rule, &memory, &record.readings).map_err(|e| operating_error(e, "readings"))?;
    // A feed that has gone quiet: no reading for longer than the hold of staleness up to now.
    let quiet = match (as_of_s, a.state.last_time_s) {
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
        state: encode(
            &SiteState {
                site: site.file.name.clone(),
                table: site.table_id.clone(),
                memory: a.state,
            },
            &site.key,
        ),
    })
}
