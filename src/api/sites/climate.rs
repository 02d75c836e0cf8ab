//! `POST /sites/{name}/climate`: the expected hours per year at each posting per class from a
//! wind climate given the way wind engineers publish one: per direction sector, the share of the
//! hours the wind blows from it and the Weibull distribution of its hourly mean speed,
//! `P(U > u) = exp(−(u/c)^k)`.
//!
//! An hour's gust is its mean times the site's `mean_to_gust_factor`; the hours of a sector in
//! gust band `(a, b]` are `8,760 × share × (exp(−(a/(G c))^k) − exp(−(b/(G c))^k))`, at the
//! posting the site's table gives that band for the sector's direction (the stricter of the
//! postings at the sector's two edges and centre). What this leaves out, beyond what a replay
//! leaves out: a statistical climate has no persistence, so the hysteresis (which only ever
//! holds a posting longer) is not applied: the hours at the stricter postings are a lower bound,
//! the replay of a record the better figure where one exists.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Site, replay::class_name};
use crate::api::{ApiError, Context, rules};
use crate::model::advisory::Posting;
use crate::model::operating::CLOSED;

/// One direction sector of a wind climate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ClimateSector {
    /// The direction at the sector's centre (degrees from north, where the wind blows from);
    /// every sector is 360° / (number of sectors) wide.
    pub direction_from_deg: f64,
    /// The sector's share of the hours; the shares are normalised to sum to 1.
    pub share: f64,
    /// The Weibull shape `k` of the hourly mean speed.
    pub weibull_k: f64,
    /// The Weibull scale `c` of the hourly mean speed (m/s).
    pub weibull_c_ms: f64,
}

/// A wind climate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ClimateRequest {
    /// 1 to 36 sectors of equal width.
    pub sectors: Vec<ClimateSector>,
}

/// Expected hours per year at one posting of one class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ClimateHours {
    pub class: String,
    pub posting: Posting,
    pub hours_per_year: f64,
}

/// The answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ClimateResponse {
    pub site: String,
    /// The factor that made the hourly means gusts.
    pub mean_to_gust_factor: f64,
    /// Whether the hysteresis was applied (never, for a statistical climate: see the docs).
    pub hysteresis_applied: bool,
    /// Per class, least strict first.
    pub hours: Vec<ClimateHours>,
}

/// `P(a < U ≤ b)` of a Weibull hourly mean.
fn weibull_between(a: f64, b: f64, k: f64, c: f64) -> f64 {
    let exceed = |u: f64| if u.is_infinite() { 0.0 } else { (-(u / c).powf(k)).exp() };
    exceed(a) - exceed(b)
}

/// The expected hours.
pub fn climate(site: &Site, req: &ClimateRequest, ctx: &Context) -> Result<ClimateResponse, ApiError> {
    let limits = &ctx.limits;
    rules::CLIMATE_SECTORS
        .check(req.sectors.len(), limits)
        .map_err(ApiError::Invalid)?;
    for (i, s) in req.sectors.iter().enumerate() {
        let at = |name: &str| format!("sectors[{i}].{name}");
        rules::DIRECTION_FROM_DEG.check_as(&at("direction_from_deg"), s.direction_from_deg, limits)?;
        rules::CLIMATE_SHARE.check_as(&at("share"), s.share, limits)?;
        rules::WEIBULL_K.check_as(&at("weibull_k"), s.weibull_k, limits)?;
        rules::WEIBULL_C_MS.check_as(&at("weibull_c_ms"), s.weibull_c_ms, limits)?;
    }
    let total: f64 = req.sectors.iter().map(|s| s.share).sum();
    let table = site.table(ctx)?;
    let g = site.file.mean_to_gust_factor;
    let width = 360.0 / req.sectors.len() as f64;
    let deck = |from: f64| (from + 180.0 - site.file.deck_bearing_deg).rem_euclid(360.0);
    let stricter = |a: Posting, b: Posting| if b.is_stricter_than(&a) { b } else { a };
    let classes = site.file.vehicle_classes.len();
    let mut hours: Vec<Vec<(Posting, f64)>> = vec![Vec::new(); classes];
    for s in &req.sectors {
        let share = if total > 0.0 { s.share / total } else { 0.0 };
        let edges = [
            s.direction_from_deg - width / 2.0,
            s.direction_from_deg,
            s.direction_from_deg + width / 2.0,
        ];
        let mut lower = 0.0;
        for band in 0..=table.band_tops_ms.len() {
            let upper = table.band_tops_ms.get(band).copied().unwrap_or(f64::INFINITY);
            let p = weibull_between(lower / g, upper / g, s.weibull_k, s.weibull_c_ms);
            lower = upper;
            for (c, list) in hours.iter_mut().enumerate() {
                let posting = edges
                    .iter()
                    .map(|d| {
                        table.classes[c][table.sector(deck(*d))]
                            .get(band)
                            .copied()
                            .unwrap_or(CLOSED)
                    })
                    .reduce(stricter)
                    .unwrap_or(CLOSED);
                let h = 8760.0 * share * p;
                match list.iter_mut().find(|(q, _)| q.strictness() == posting.strictness()) {
                    Some((_, x)) => *x += h,
                    None => list.push((posting, h)),
                }
            }
        }
    }
    Ok(ClimateResponse {
        site: site.file.name.clone(),
        mean_to_gust_factor: g,
        hysteresis_applied: false,
        hours: hours
            .into_iter()
            .enumerate()
            .flat_map(|(c, mut list)| {
                list.sort_by(|a, b| {
                    b.0.strictness()
                        .partial_cmp(&a.0.strictness())
                        .unwrap_or(std::cmp::Ordering::Equal)
                });
                list.into_iter().map(move |(posting, h)| ClimateHours {
                    class: class_name(site, c),
                    posting,
                    hours_per_year: h,
                })
            })
            .collect(),
    })
}
