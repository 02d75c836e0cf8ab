//! A site's restriction table: the advisory (`/speed-limits` with the site's ladder, road,
//! margins, sampling, signage and classes, both traffic directions) over each direction sector
//! whole. A sector of acute angles `[θ₀, θ₁]` to the deck is met by one carriageway at gust
//! directions `[θ₀, θ₁]` and by the other at `[180° − θ₁, 180° − θ₀]` (the truck is its own
//! mirror image, so `−θ` is `θ`); every direction of both ranges and every gust of each band is
//! searched ([`crate::model::worst_case`]), so a sector posts the strictest limit any wind in
//! it demands.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Site, SiteFile};
use crate::api::decision::{SpeedLimitsPlan, assess_over_directions, validate_speed_limits};
use crate::api::request::{AeroBlock, RoadBlock, SearchBlock, SolverBlock, SpeedLimitsRequest};
use crate::api::{ApiError, Context};
use crate::model::advisory::Posting;
use crate::model::cost::Work;
use crate::model::operating::SiteTable;
use crate::model::simulate::Cancel;

/// The advisory's request for the site: its ladder (in m/s), classes, margins, sampling,
/// signage and road, both traffic directions (its own gust direction is not used: each sector,
/// or the audit's every direction, gives the directions).
pub(super) fn request(site: &SiteFile) -> SpeedLimitsRequest {
    SpeedLimitsRequest {
        gust_speed_ms: None,
        gust_ladder_ms: Some(site.gust_ladder_ms.clone()),
        gust_speed: None,
        gust_ladder: None,
        gust_unit: None,
        gust_direction_deg: None,
        both_directions: Some(true),
        gust_shape: site.gust.as_ref().and_then(|g| g.shape),
        gust_rise_time_s: site.gust.as_ref().and_then(|g| g.rise_time_s),
        vehicle_classes: Some(site.vehicle_classes.clone()),
        margin: site.margin.clone(),
        sampling: site.sampling.clone(),
        signage: site.signage.clone(),
        road: RoadBlock {
            class: Some(site.road_class),
            ..RoadBlock::default()
        },
        aero: AeroBlock::default(),
        criteria: site.criteria.clone(),
        search: SearchBlock::default(),
        solver: SolverBlock::default(),
    }
}

/// The advisory's plan for the site's table ([`request`]). Not admitted by a request's budget:
/// the whole table's work is bounded by its own (`limits.max_steps_per_site_table`, at
/// start-up).
pub(super) fn plan(site: &SiteFile, ctx: &Context) -> Result<SpeedLimitsPlan, ApiError> {
    validate_speed_limits(&request(site), ctx)
}

/// The gust-direction ranges of sector `s` of width `sector_deg`, one per carriageway.
pub(super) fn sector_directions(s: usize, sector_deg: f64) -> [[f64; 2]; 2] {
    let (lo, hi) = (s as f64 * sector_deg, (s + 1) as f64 * sector_deg);
    [[lo, hi], [180.0 - hi, 180.0 - lo]]
}

/// The number of direction sectors of a site.
pub(super) fn sectors(site: &SiteFile) -> usize {
    crate::model::operating::sectors_of(site.direction_sector_deg)
}

/// The worst-case work of the whole table: every sector's advisory.
pub(super) fn work(site: &SiteFile, plan: &SpeedLimitsPlan) -> Work {
    (0..sectors(site))
        .map(|s| plan.work_over(&sector_directions(s, site.direction_sector_deg)))
        .sum()
}

/// Computes the table: one advisory run per sector, each over the sector's whole range.
pub(super) fn compute(site: &SiteFile, ctx: &Context, cancel: &Cancel) -> Result<SiteTable, ApiError> {
    let plan = plan(site, ctx)?;
    let classes = site.vehicle_classes.len();
    // classes[c][s][b]
    let mut table: Vec<Vec<Vec<Posting>>> = vec![Vec::with_capacity(sectors(site)); classes];
    for s in 0..sectors(site) {
        let assessment = assess_over_directions(&plan, &sector_directions(s, site.direction_sector_deg), cancel)?;
        for (by_sector, bands) in table.iter_mut().zip(assessment.postings) {
            by_sector.push(
                bands
                    .into_iter()
                    .map(|band| Posting {
                        safe_speed_kmh: None,
                        ..band.posting
                    })
                    .collect(),
            );
        }
    }
    Ok(SiteTable {
        band_tops_ms: site.gust_ladder_ms.clone(),
        sector_deg: site.direction_sector_deg,
        classes: table,
    })
}

/// One class's postings in a site's table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ClassTable {
    pub class: String,
    /// `postings[s][b]`: the posting in direction sector `s` and gust band `b`.
    pub postings: Vec<Vec<Posting>>,
}

/// `GET /sites/{name}/table`: the restriction table the site's live calls and replays apply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TableResponse {
    pub site: String,
    /// The tops of the gust bands (m/s), ascending; above the last the road is closed.
    pub band_tops_ms: Vec<f64>,
    /// Each direction sector's acute angles between the wind and the deck (degrees), `[from,
    /// to]`: a wind at α, −α, 180° − α and 180° + α to the deck falls in the same one.
    pub sectors_deg: Vec<[f64; 2]>,
    pub classes: Vec<ClassTable>,
}

/// The site's table as `GET /sites/{name}/table` answers it (refused while not computed).
pub fn table_of(site: &Site) -> Result<TableResponse, ApiError> {
    let table = site.table()?;
    Ok(TableResponse {
        site: site.file.name.clone(),
        band_tops_ms: table.band_tops_ms.clone(),
        sectors_deg: (0..table.sectors())
            .map(|s| [s as f64 * table.sector_deg, (s + 1) as f64 * table.sector_deg])
            .collect(),
        classes: table
            .classes
            .iter()
            .enumerate()
            .map(|(c, postings)| ClassTable {
                class: site.file.class_name(c),
                postings: postings.clone(),
            })
            .collect(),
    })
}
