//! A site's restriction table: its postings per class, direction sector and gust band, and how
//! a reading finds its band and sector (the module docs of [`super`]).

use super::super::advisory::{LimitStatus, Posting};

/// The postings of one site: per class, per direction sector, per band.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SiteTable {
    /// The tops of the gust bands (m/s), ascending.
    pub band_tops_ms: Vec<f64>,
    /// The width of a direction sector (degrees; 90 / width sectors).
    pub sector_deg: f64,
    /// `classes[c][s][b]`: class `c`'s posting in sector `s` and band `b`.
    pub classes: Vec<Vec<Vec<Posting>>>,
}

/// The wind's angle to the deck as the advisory reads it (the direction it blows toward, from
/// the deck's axis, degrees in [0, 360)): a wind from `from_deg` (meteorological) blows toward
/// `from_deg + 180°`, and the deck's carriageway runs at `deck_bearing_deg`.
pub fn deck_angle_deg(from_deg: f64, deck_bearing_deg: f64) -> f64 {
    (from_deg + 180.0 - deck_bearing_deg).rem_euclid(360.0)
}

/// The posting for a gust above the ladder's top: the road is closed to the class.
pub const CLOSED: Posting = Posting {
    status: LimitStatus::Closed,
    limit: None,
    limit_kmh: None,
    safe_speed_kmh: None,
};

/// The band of a gust among bands of tops `band_tops_ms` (ascending, each band `(previous top,
/// top]`): the first whose top is at or above it; `band_tops_ms.len()` above the last.
pub fn band_of(band_tops_ms: &[f64], gust_ms: f64) -> usize {
    band_tops_ms
        .iter()
        .position(|top| gust_ms <= *top)
        .unwrap_or(band_tops_ms.len())
}

/// The number of direction sectors of width `sector_deg` in [0°, 90°].
pub fn sectors_of(sector_deg: f64) -> usize {
    (90.0 / sector_deg).round().max(1.0) as usize
}

/// The sector (of width `sector_deg`) of a wind at `angle_deg` to the deck: its acute angle to
/// the deck axis, cut into sectors; an edge belongs to the sector below it (0° to the first).
pub fn sector_of(sector_deg: f64, angle_deg: f64) -> usize {
    let a = angle_deg.rem_euclid(180.0);
    let acute = if a > 90.0 { 180.0 - a } else { a };
    let s = (acute / sector_deg - 1e-9).ceil().max(1.0) as usize - 1;
    s.min(sectors_of(sector_deg) - 1)
}

impl SiteTable {
    /// The band of a gust: the first whose top is at or above it; `band_tops_ms.len()` above
    /// the ladder.
    pub fn band(&self, gust_ms: f64) -> usize {
        band_of(&self.band_tops_ms, gust_ms)
    }

    /// The number of direction sectors.
    pub fn sectors(&self) -> usize {
        sectors_of(self.sector_deg)
    }

    /// The sector of a wind at `angle_deg` to the deck ([`sector_of`]).
    pub fn sector(&self, angle_deg: f64) -> usize {
        sector_of(self.sector_deg, angle_deg)
    }

    /// The posting a gust at an angle demands of class `class`.
    pub fn demanded(&self, class: usize, gust_ms: f64, angle_deg: f64) -> Posting {
        self.posting(class, self.band(gust_ms), angle_deg)
    }

    /// Class `class`'s posting in gust band `band` for a wind at `angle_deg` to the deck; above
    /// the ladder (`band == band_tops_ms.len()`) the road is closed to it.
    pub fn posting(&self, class: usize, band: usize, angle_deg: f64) -> Posting {
        self.classes[class][self.sector(angle_deg)]
            .get(band)
            .copied()
            .unwrap_or(CLOSED)
    }

    /// Class `class`'s steps: its distinct postings, least strict first, closed last.
    pub fn steps(&self, class: usize) -> Vec<Posting> {
        let mut steps: Vec<Posting> = self.classes[class].iter().flatten().copied().collect();
        steps.push(CLOSED);
        steps.sort_by(Posting::least_strict_first);
        steps.dedup_by(|a, b| a.strictness() == b.strictness());
        steps
    }

    /// The step index of a posting of class `class` (its position among [`Self::steps`]).
    pub(super) fn step_of(steps: &[Posting], posting: &Posting) -> usize {
        steps
            .iter()
            .position(|s| s.strictness() == posting.strictness())
            .unwrap_or(steps.len() - 1)
    }
}
