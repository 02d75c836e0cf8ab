//! The hours a statistical wind climate spends at each posting of a site's table.

use super::super::advisory::Posting;
use super::{CLOSED, SiteTable, deck_angle_deg};

/// One direction sector of a wind climate: its centre (degrees from north, where the wind blows
/// from), its share of the hours (a weight), and the Weibull shape `k` and scale `c` (m/s) of its
/// hourly mean, `P(U > u) = exp(−(u/c)^k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeibullSector {
    pub direction_from_deg: f64,
    pub share: f64,
    pub k: f64,
    pub c_ms: f64,
}

impl WeibullSector {
    /// The share of the sector's hours whose mean is above `mean_ms`, `exp(−(u/c)^k)` (0 at
    /// infinity).
    pub fn exceedance(&self, mean_ms: f64) -> f64 {
        if mean_ms.is_infinite() {
            0.0
        } else {
            (-(mean_ms / self.c_ms).powf(self.k)).exp()
        }
    }
}

/// The expected hours per year at each posting of each class (least strict first) for a climate
/// of equal sectors: a sector's hours in gust band `(a, b]` are
/// `8,760 × share × (exp(−(a/(G c))^k) − exp(−(b/(G c))^k))` with `G` the mean-to-gust factor, at
/// the strictest posting of every table sector the climate sector's directions touch. No
/// hysteresis: a statistical
/// climate has no persistence, so the stricter postings' hours are a lower bound.
pub fn climate_hours(
    table: &SiteTable,
    deck_bearing_deg: f64,
    gust_factor: f64,
    sectors: &[WeibullSector],
) -> Vec<Vec<(Posting, f64)>> {
    let total: f64 = sectors.iter().map(|s| s.share).sum();
    let width = 360.0 / sectors.len().max(1) as f64;
    let mut hours: Vec<Vec<(Posting, f64)>> = vec![Vec::new(); table.classes.len()];
    for s in sectors {
        let share = if total > 0.0 { s.share / total } else { 0.0 };
        // Every degree and both ends: a table sector is at least 10° wide, so each one the
        // climate sector touches is met.
        let directions = super::super::worst_case::lattice(
            s.direction_from_deg - width / 2.0,
            s.direction_from_deg + width / 2.0,
            1.0,
        );
        let mut lower = 0.0;
        for band in 0..=table.band_tops_ms.len() {
            let upper = table.band_tops_ms.get(band).copied().unwrap_or(f64::INFINITY);
            let h = 8760.0 * share * (s.exceedance(lower / gust_factor) - s.exceedance(upper / gust_factor));
            lower = upper;
            for (c, list) in hours.iter_mut().enumerate() {
                let posting = directions
                    .iter()
                    .map(|d| table.posting(c, band, deck_angle_deg(*d, deck_bearing_deg)))
                    .reduce(Posting::stricter)
                    .unwrap_or(CLOSED);
                add_hours(list, posting, h);
            }
        }
    }
    hours
}

/// Adds `hours` at `posting` to a list kept least strict first.
pub fn add_hours(list: &mut Vec<(Posting, f64)>, posting: Posting, hours: f64) {
    match list.iter_mut().find(|(p, _)| p.strictness() == posting.strictness()) {
        Some((_, h)) => *h += hours,
        None => {
            list.push((posting, hours));
            list.sort_by(|a, b| Posting::least_strict_first(&a.0, &b.0));
        }
    }
}

/// How far a climate sector's centre may lie from its place among sectors of equal width
/// (degrees): a centre written with a few decimals (e.g. 22.5°) is on its place.
pub const SECTOR_CENTRE_TOLERANCE_DEG: f64 = 1e-6;

/// Whether sectors centred at `directions_from_deg` (equal widths, `360 / n` each) cut the circle
/// into `n` pieces with no overlap and no gap: their centres, taken round the circle, are all
/// `360 / n` apart. Otherwise the two neighbours (indices into `directions_from_deg`) that are
/// not: the first of them is refused. [`climate_hours`] reads them as such a partition.
pub fn partition_the_circle(directions_from_deg: &[f64]) -> Result<(), (usize, usize)> {
    let n = directions_from_deg.len();
    if n < 2 {
        return Ok(());
    }
    let width = 360.0 / n as f64;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        directions_from_deg[a]
            .rem_euclid(360.0)
            .total_cmp(&directions_from_deg[b].rem_euclid(360.0))
    });
    for k in 0..n {
        let (a, b) = (order[k], order[(k + 1) % n]);
        let apart = (directions_from_deg[b] - directions_from_deg[a]).rem_euclid(360.0);
        // One sector alone would be 360° from itself; n ≥ 2 sectors are each `width` apart.
        if (apart - width).abs() > SECTOR_CENTRE_TOLERANCE_DEG {
            return Err((b.max(a), b.min(a)));
        }
    }
    Ok(())
}
