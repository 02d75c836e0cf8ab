//! `POST /sites/{name}/postings`: the live call. Stateless: the client passes back the state
//! the last call returned (opaque, versioned) with its new readings, so any replica can answer.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::replay::{ChangeRow, change_rows, operating_error};
use super::{ReadingBlock, Site, WindRecord};
use crate::api::{ApiError, Context, FieldError};
use crate::model::advisory::Posting;
use crate::model::operating::{State, advance, in_force};

/// The version of [`SiteState`] this build writes and reads.
pub const STATE_VERSION: u32 = 1;

/// The state between live calls: opaque to clients, who pass it back unchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SiteState {
    /// The state's format; a state of another version is refused.
    pub version: u32,
    /// The site it belongs to.
    pub site: String,
    /// The rule's memory (its form may change with `version`).
    #[schema(value_type = Object)]
    pub memory: State,
}

/// A live call: the previous state (none for the first call) and the readings since.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PostingsRequest {
    pub state: Option<SiteState>,
    /// New readings, oldest first, none older than the state's last.
    pub readings: Vec<ReadingBlock>,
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
    /// Pass this back with the next readings.
    pub state: SiteState,
    /// The posting in force per class after the readings.
    pub postings: Vec<ClassPosting>,
    /// Every change the readings caused, in order.
    pub changes: Vec<ChangeRow>,
    /// Whether a gap longer than `hysteresis.stale_after_s` preceded any of the readings (the
    /// posting in force was held across it).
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
        Some(s) if s.version != STATE_VERSION => {
            return Err(ApiError::Invalid(FieldError::new(
                "state.version",
                format!("{} is not this service's state version", s.version),
                Some(format!("{STATE_VERSION}")),
            )));
        }
        Some(s) if s.site != site.file.name => {
            return Err(ApiError::Invalid(FieldError::new(
                "state.site",
                "the state belongs to another site",
                Some(site.file.name.clone()),
            )));
        }
        Some(s) => s.memory.clone(),
    };
    let record = WindRecord::from_blocks(&site.file, &req.readings, "readings").map_err(ApiError::Invalid)?;
    let table = site.table(ctx)?;
    let rule = site.file.hysteresis;
    let a = advance(&table, &rule, &memory, &record.readings).map_err(|e| operating_error(e, "readings"))?;
    let classes = &site.file.vehicle_classes;
    Ok(PostingsResponse {
        site: site.file.name.clone(),
        postings: (0..classes.len())
            .map(|c| ClassPosting {
                class: super::replay::class_name(site, c),
                posting: in_force(&table, &a.state, c),
            })
            .collect(),
        changes: change_rows(site, &record, &a.changes),
        stale: a.stale.iter().any(|s| *s),
        state: SiteState {
            version: STATE_VERSION,
            site: site.file.name.clone(),
            memory: a.state,
        },
    })
}
