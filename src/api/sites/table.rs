//! A site's restriction table: the advisory (`/speed-limits` with the site's ladder, road,
//! signage and classes, both traffic directions) at each edge of the direction sectors; a
//! sector posts the stricter of its two edges.

use super::SiteFile;
use crate::api::decision::{SpeedLimitsPlan, plan_speed_limits, run_speed_limits};
use crate::api::request::SpeedLimitsRequest;
use crate::api::{ApiError, Context};
use crate::model::advisory::Posting;
use crate::model::operating::{SiteTable, table_from_edges};
use crate::model::simulate::Cancel;

/// The advisory's plan for the site with the wind at `angle_deg` to the deck.
pub(super) fn plan(site: &SiteFile, angle_deg: f64, ctx: &Context) -> Result<SpeedLimitsPlan, ApiError> {
    let request = serde_json::json!({
        "gust_ladder": site.gust_ladder_ms,
        "gust_unit": "m/s",
        "gust_direction_deg": angle_deg,
        "both_directions": true,
        "vehicle_classes": site.vehicle_classes,
        "signage": site.signage,
        "road": { "class": site.road_class },
    });
    let request: SpeedLimitsRequest = serde_json::from_value(request)
        .map_err(|e| ApiError::Malformed(crate::api::FieldError::new("site", e.to_string(), None)))?;
    plan_speed_limits(&request, ctx)
}

/// Computes the table: one advisory run per sector edge (0°, w, 2w, …, 90°).
pub(super) fn compute(site: &SiteFile, ctx: &Context) -> Result<SiteTable, ApiError> {
    let sectors = (90.0 / site.direction_sector_deg).round() as usize;
    let cancel = Cancel::new();
    // edges[e][class][band]
    let mut edges: Vec<Vec<Vec<Posting>>> = Vec::with_capacity(sectors + 1);
    for e in 0..=sectors {
        let answer = run_speed_limits(&plan(site, e as f64 * site.direction_sector_deg, ctx)?, &cancel)?;
        let classes = site.vehicle_classes.len();
        let mut by_class = vec![Vec::with_capacity(answer.table.len()); classes];
        for row in &answer.table {
            for (c, limit) in row.limits.iter().enumerate().take(classes) {
                by_class[c].push(Posting {
                    status: limit.status,
                    limit: limit.limit,
                    limit_kmh: limit.limit_kmh,
                    safe_speed_kmh: None,
                });
            }
        }
        edges.push(by_class);
    }
    Ok(table_from_edges(
        site.gust_ladder_ms.clone(),
        site.direction_sector_deg,
        &edges,
    ))
}
