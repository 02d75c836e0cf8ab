//! `POST /sites/{name}/postings`: the live call. Stateless: the client passes back the state
//! the last call returned (opaque, versioned) with its new readings, so any replica can answer.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::replay::{ChangeRow, change_rows, operating_error};
use super::{ReadingBlock, Site, WindRecord, parse_time};
use crate::api::{ApiError, Context, FieldError};
use crate::model::advisory::Posting;
use crate::model::operating::{State, advance};

/// The version of the state this build writes and reads: the token's prefix.
pub const STATE_PREFIX: &str = "v1.";

/// The longest state token (characters): a state holds a few numbers per class.
pub const STATE_MAX_CHARS: usize = 8192;

/// The state between live calls as the rule keeps it, with the site it belongs to. Clients see
/// it as an opaque token (`v1.` and the hex of its JSON) and pass it back unchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SiteState {
    site: String,
    memory: State,
}

fn encode(state: &SiteState) -> String {
    let json = serde_json::to_vec(state).unwrap_or_default();
    let mut token = String::with_capacity(STATE_PREFIX.len() + 2 * json.len());
    token.push_str(STATE_PREFIX);
    for b in json {
        token.push_str(&format!("{b:02x}"));
    }
    token
}

fn decode(token: &str) -> Option<SiteState> {
    let hex = token
        .strip_prefix(STATE_PREFIX)
        .filter(|_| token.len() <= STATE_MAX_CHARS)?;
    if hex.len() % 2 != 0 {
        return None;
    }
    let bytes = (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(hex.get(i..i + 2)?, 16).ok())
        .collect::<Option<Vec<u8>>>()?;
    serde_json::from_slice(&bytes).ok()
}

/// A live call: the previous state (none for the first call) and the readings since.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PostingsRequest {
    /// The `state` of the last answer, unchanged; none for the first call. A state this
    /// service did not issue for this site is refused (409, `state-conflict`).
    #[schema(example = json!(null))]
    pub state: Option<String>,
    /// New readings, oldest first, none older than the state's last.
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

/// The live call.
pub fn postings(site: &Site, req: &PostingsRequest, ctx: &Context) -> Result<PostingsResponse, ApiError> {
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
            let conflict = |message: &str| {
                ApiError::Conflict(FieldError::new(
                    "state",
                    message,
                    Some("the `state` of this site's last answer, unchanged".into()),
                ))
            };
            let s = decode(token).ok_or_else(|| conflict("not a state this service issued (or of another version)"))?;
            if s.site != site.file.name {
                return Err(conflict("the state belongs to another site"));
            }
            s.memory
        }
    };
    let record = WindRecord::from_blocks(&site.file, &req.readings, "readings").map_err(ApiError::Invalid)?;
    let table = site.table(ctx)?;
    let rule = site.file.hysteresis;
    let a = advance(&table, &rule, &memory, &record.readings).map_err(|e| operating_error(e, "readings"))?;
    // A feed that has gone quiet: no reading for longer than the hold of staleness up to now.
    let quiet = match &req.as_of {
        None => false,
        Some(t) => {
            let (as_of_s, _) = parse_time(t).ok_or_else(|| {
                ApiError::Invalid(FieldError::new(
                    "as_of",
                    "is not an RFC 3339 time",
                    Some("e.g. 2026-12-15T16:50:00Z".into()),
                ))
            })?;
            match a.state.last_time_s {
                Some(last) if as_of_s < last => {
                    return Err(ApiError::Conflict(FieldError::new(
                        "as_of",
                        "is older than the last reading",
                        Some("a time at or after the last reading".into()),
                    )));
                }
                Some(last) => as_of_s - last > rule.stale_after_s,
                None => false,
            }
        }
    };
    let classes = &site.file.vehicle_classes;
    Ok(PostingsResponse {
        site: site.file.name.clone(),
        postings: (0..classes.len())
            .map(|c| ClassPosting {
                class: super::replay::class_name(site, c),
                posting: a.in_force[c],
            })
            .collect(),
        changes: change_rows(site, &record, &a.changes),
        stale: quiet || a.stale.iter().any(|s| *s),
        state: encode(&SiteState {
            site: site.file.name.clone(),
            memory: a.state,
        }),
    })
}
