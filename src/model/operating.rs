//! Operating a bridge over time: from a stream of wind readings to the postings in
//! force, with hysteresis, as one pure function of (site table, previous state, readings).
//!
//! A site's restriction table ([`SiteTable`]) gives, for each vehicle class, the posting of each
//! gust band (the ladder's bands, `(previous top, top]`, ascending; a gust above the top closes
//! the road) and each *direction sector*: the acute angle between the wind and the deck, folded
//! into [0°, 90°] (the truck is its own mirror image and both carriageways are posted, so a
//! wind at α, −α, 180° − α and 180° + α to the deck are one case) and cut into sectors of equal
//! width. The table is computed elsewhere (by the advisory over every wind of each sector and
//! band, [`super::worst_case`]); this module
//! only applies the rule of time:
//!
//! * **tighten at once**: a reading that demands a stricter posting than the one in force puts
//!   it in force at that reading;
//! * **relax one step at a time**: the posting in force steps down to the next less strict
//!   posting of the class (its *steps*: the distinct postings of its table, least strict first;
//!   with a table that is the same in every sector this is one band at a time) only when every
//!   reading for `hold_s` has demanded no more than that lower step *with its gust raised by
//!   `margin_ms`* — that is, stayed below the lower band's top by the margin;
//! * **stale feed**: when no reading arrived for `stale_after_s`, the gap counts for nothing
//!   toward a relaxation (the hold starts again at the next reading) and the posting in force,
//!   which is at least the strictest the hold window demanded, is held and reported as stale.
//!
//! [`advance`] is the whole rule; a replay and a sequence of live calls are the same fold of it
//! over the readings, so they agree exactly.

use serde::{Deserialize, Serialize};

use super::advisory::{LimitStatus, Posting};

/// One reading reduced to what the rule needs: when, the gust (m/s, already multiplied by a
/// gust factor if it was a mean speed), and the wind's angle to the deck (degrees, any value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reading {
    /// Seconds from any fixed origin (the API uses the Unix epoch).
    pub time_s: f64,
    pub gust_ms: f64,
    pub deck_angle_deg: f64,
}

/// The rule of time of a site.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Hysteresis {
    /// How long every reading must stay clear before a posting relaxes one step (s).
    pub hold_s: f64,
    /// How far below the lower band's top a gust must stay to count as clear (m/s).
    pub margin_ms: f64,
    /// A gap between readings longer than this makes the feed stale (s).
    pub stale_after_s: f64,
}

/// The postings of one site: per class, per direction sector, per band.
#[derive(Debug, Clone, PartialEq)]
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

/// How long each reading of a record stands (s): until the next one; the last for the record's
/// median spacing, which is returned too.
pub fn durations_s(times_s: &[f64]) -> (Vec<f64>, f64) {
    let mut gaps: Vec<f64> = times_s.windows(2).map(|w| w[1] - w[0]).collect();
    let median = if gaps.is_empty() {
        0.0
    } else {
        let mut sorted = gaps.clone();
        sorted.sort_by(f64::total_cmp);
        sorted[sorted.len() / 2]
    };
    gaps.push(median);
    (gaps, median)
}

/// The rule for replaying a record of spacing `median_spacing_s`: its own spacing is not a
/// stale feed (an hourly record is not stale between its hours), so a gap is stale only when
/// longer than the site's `stale_after_s` and than 1.5 × the spacing.
pub fn for_a_record(rule: Hysteresis, median_spacing_s: f64) -> Hysteresis {
    Hysteresis {
        stale_after_s: rule.stale_after_s.max(1.5 * median_spacing_s),
        ..rule
    }
}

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
    let exceed = |u: f64, s: &WeibullSector| {
        if u.is_infinite() {
            0.0
        } else {
            (-(u / s.c_ms).powf(s.k)).exp()
        }
    };
    let total: f64 = sectors.iter().map(|s| s.share).sum();
    let width = 360.0 / sectors.len().max(1) as f64;
    let mut hours: Vec<Vec<(Posting, f64)>> = vec![Vec::new(); table.classes.len()];
    for s in sectors {
        let share = if total > 0.0 { s.share / total } else { 0.0 };
        // Every degree and both ends: a table sector is at least 10° wide, so each one the
        // climate sector touches is met.
        let directions = super::worst_case::lattice(
            s.direction_from_deg - width / 2.0,
            s.direction_from_deg + width / 2.0,
            1.0,
        );
        let mut lower = 0.0;
        for band in 0..=table.band_tops_ms.len() {
            let upper = table.band_tops_ms.get(band).copied().unwrap_or(f64::INFINITY);
            let h = 8760.0 * share * (exceed(lower / gust_factor, s) - exceed(upper / gust_factor, s));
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

/// The posting for a gust above the ladder's top: the road is closed to the class.
pub const CLOSED: Posting = Posting {
    status: LimitStatus::Closed,
    limit: None,
    limit_kmh: None,
    safe_speed_kmh: None,
};

impl SiteTable {
    /// The band of a gust: the first whose top is at or above it; `band_tops_ms.len()` above
    /// the ladder.
    pub fn band(&self, gust_ms: f64) -> usize {
        self.band_tops_ms
            .iter()
            .position(|top| gust_ms <= *top)
            .unwrap_or(self.band_tops_ms.len())
    }

    /// The number of direction sectors.
    pub fn sectors(&self) -> usize {
        (90.0 / self.sector_deg).round().max(1.0) as usize
    }

    /// The sector of a wind at `angle_deg` to the deck: its acute angle to the deck axis, cut
    /// into sectors; an edge belongs to the sector below it (0° to the first).
    pub fn sector(&self, angle_deg: f64) -> usize {
        let a = angle_deg.rem_euclid(180.0);
        let acute = if a > 90.0 { 180.0 - a } else { a };
        let s = (acute / self.sector_deg - 1e-9).ceil().max(1.0) as usize - 1;
        s.min(self.sectors() - 1)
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
    fn step_of(steps: &[Posting], posting: &Posting) -> usize {
        steps
            .iter()
            .position(|s| s.strictness() == posting.strictness())
            .unwrap_or(steps.len() - 1)
    }
}

/// What the rule remembers between readings: per class, the step in force and since when every
/// reading has been clear of it; and the last reading's time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct State {
    /// The time of the last reading taken in (s); none before the first.
    pub last_time_s: Option<f64>,
    pub classes: Vec<ClassState>,
}

/// One class's memory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ClassState {
    /// The step in force (index into the class's steps; 0 is the least strict).
    pub step: usize,
    /// The time of the first of the unbroken run of readings clear of the step below (with the
    /// margin), if the last reading was clear of it.
    pub clear_since_s: Option<f64>,
}

/// A change of posting of one class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    pub class: usize,
    /// The reading that caused it (its index among those given to [`advance`]).
    pub reading: usize,
    pub from: Posting,
    pub to: Posting,
}

/// Why a reading could not be taken in.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum OperatingError {
    /// A reading is older than the one before it (or than the state's last).
    #[error("reading {index} at {time_s} s is older than the previous reading at {previous_s} s")]
    OutOfOrder { index: usize, time_s: f64, previous_s: f64 },
    /// The state does not belong to this table (its class count differs).
    #[error("the state holds {got} classes; the site posts for {expected}")]
    StateMismatch { got: usize, expected: usize },
    /// The state names a step the class does not have.
    #[error("the state puts class {class} at step {step}; it has {steps}")]
    UnknownStep { class: usize, step: usize, steps: usize },
}

/// The outcome of [`advance`]: the new state, the posting it puts in force per class, the
/// changes in order, and whether each reading followed a stale gap.
#[derive(Debug, Clone, PartialEq)]
pub struct Advance {
    pub state: State,
    /// Per class, the posting in force in `state`.
    pub in_force: Vec<Posting>,
    pub changes: Vec<Change>,
    /// For each reading, whether the gap before it was longer than `stale_after_s`.
    pub stale: Vec<bool>,
}

/// Takes `readings` in, in order, from `state`: the whole rule of the module docs.
pub fn advance(
    table: &SiteTable,
    rule: &Hysteresis,
    state: &State,
    readings: &[Reading],
) -> Result<Advance, OperatingError> {
    advance_with(table, rule, state, readings, |_, _| {})
}

/// [`advance`], calling `after(index, in_force)` once each reading is taken in, with the posting
/// then in force per class (a replay counts the time at each posting from it).
pub fn advance_with(
    table: &SiteTable,
    rule: &Hysteresis,
    state: &State,
    readings: &[Reading],
    mut after: impl FnMut(usize, &[Posting]),
) -> Result<Advance, OperatingError> {
    let n = table.classes.len();
    let mut state = state.clone();
    if state.last_time_s.is_none() && state.classes.is_empty() {
        state.classes = vec![ClassState::default(); n];
    }
    if state.classes.len() != n {
        return Err(OperatingError::StateMismatch {
            got: state.classes.len(),
            expected: n,
        });
    }
    let steps: Vec<Vec<Posting>> = (0..n).map(|c| table.steps(c)).collect();
    for (class, cs) in state.classes.iter().enumerate() {
        if cs.step >= steps[class].len() {
            return Err(OperatingError::UnknownStep {
                class,
                step: cs.step,
                steps: steps[class].len(),
            });
        }
    }
    let mut in_force: Vec<Posting> = state.classes.iter().zip(&steps).map(|(cs, s)| s[cs.step]).collect();
    let mut changes = Vec::new();
    let mut stale = Vec::with_capacity(readings.len());
    for (index, r) in readings.iter().enumerate() {
        if let Some(previous_s) = state.last_time_s
            && r.time_s < previous_s
        {
            return Err(OperatingError::OutOfOrder {
                index,
                time_s: r.time_s,
                previous_s,
            });
        }
        let gap_stale = state.last_time_s.is_some_and(|t| r.time_s - t > rule.stale_after_s);
        stale.push(gap_stale);
        for (c, cs) in state.classes.iter_mut().enumerate() {
            let steps = &steps[c];
            let demanded = SiteTable::step_of(steps, &table.demanded(c, r.gust_ms, r.deck_angle_deg));
            let from = steps[cs.step];
            if demanded > cs.step {
                // Tighten at once.
                cs.step = demanded;
                cs.clear_since_s = None;
                changes.push(Change {
                    class: c,
                    reading: index,
                    from,
                    to: steps[cs.step],
                });
                continue;
            }
            if cs.step == 0 {
                continue;
            }
            // Clear of the step below, with the margin?
            let with_margin =
                SiteTable::step_of(steps, &table.demanded(c, r.gust_ms + rule.margin_ms, r.deck_angle_deg));
            if with_margin >= cs.step {
                cs.clear_since_s = None;
                continue;
            }
            // A stale gap breaks the run: the hold starts again here.
            let since = match cs.clear_since_s {
                Some(t) if !gap_stale => t,
                _ => r.time_s,
            };
            if r.time_s - since >= rule.hold_s {
                cs.step -= 1;
                changes.push(Change {
                    class: c,
                    reading: index,
                    from,
                    to: steps[cs.step],
                });
                // The next step down needs a hold of its own, from this reading if it is clear of it.
                cs.clear_since_s = (cs.step > 0 && with_margin < cs.step).then_some(r.time_s);
            } else {
                cs.clear_since_s = Some(since);
            }
        }
        for ((p, cs), s) in in_force.iter_mut().zip(&state.classes).zip(&steps) {
            *p = s[cs.step];
        }
        state.last_time_s = Some(r.time_s);
        after(index, &in_force);
    }
    Ok(Advance {
        state,
        in_force,
        changes,
        stale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limit(kmh: f64) -> Posting {
        Posting {
            status: LimitStatus::Restricted,
            limit: Some(kmh),
            limit_kmh: Some(kmh),
            safe_speed_kmh: Some(kmh),
        }
    }

    const OPEN: Posting = Posting {
        status: LimitStatus::Open,
        limit: None,
        limit_kmh: None,
        safe_speed_kmh: None,
    };

    /// Bands up to 10, 15, 20 m/s: open, 60, 40; one sector.
    fn table() -> SiteTable {
        SiteTable {
            band_tops_ms: vec![10.0, 15.0, 20.0],
            sector_deg: 90.0,
            classes: vec![vec![vec![OPEN, limit(60.0), limit(40.0)]]],
        }
    }

    const RULE: Hysteresis = Hysteresis {
        hold_s: 1200.0,
        margin_ms: 2.0,
        stale_after_s: 600.0,
    };

    fn at(time_s: f64, gust_ms: f64) -> Reading {
        Reading {
            time_s,
            gust_ms,
            deck_angle_deg: 90.0,
        }
    }

    #[test]
    fn bands_and_sectors_are_cut_as_documented() {
        let mut t = table();
        assert_eq!(t.band(10.0), 0);
        assert_eq!(t.band(10.01), 1);
        assert_eq!(t.band(25.0), 3);
        assert_eq!(t.demanded(0, 25.0, 90.0), CLOSED);
        t.sector_deg = 30.0;
        assert_eq!(t.sectors(), 3);
        for (angle, sector) in [
            (0.0, 0),
            (30.0, 0),
            (31.0, 1),
            (90.0, 2),
            (100.0, 2),
            (179.0, 0),
            (-45.0, 1),
            (250.0, 2),
        ] {
            assert_eq!(t.sector(angle), sector, "{angle}°");
        }
    }

    #[test]
    fn steps_run_from_the_least_strict_to_closed() {
        let steps = table().steps(0);
        assert_eq!(steps, vec![OPEN, limit(60.0), limit(40.0), CLOSED]);
    }

    #[test]
    fn a_gust_tightens_at_once_and_relaxes_after_the_hold() {
        let t = table();
        let mut readings = vec![at(0.0, 5.0), at(60.0, 18.0)];
        readings.extend([120.0, 420.0, 720.0, 1020.0, 1320.0].map(|t| at(t, 12.0)));
        readings.push(at(1380.0, 7.0));
        let a = advance(&t, &RULE, &State::default(), &readings).unwrap();
        // 18 m/s at 60 s: open → 40 at once. 12 m/s (+2 = 14, band 60) is clear of 40's band from
        // 120 s; after 1200 s (at 1320 s) it relaxes to 60. 7 m/s (+2 = 9, open) starts the next hold.
        let got: Vec<(usize, Posting, Posting)> = a.changes.iter().map(|c| (c.reading, c.from, c.to)).collect();
        assert_eq!(got, vec![(1, OPEN, limit(40.0)), (6, limit(40.0), limit(60.0))]);
        assert_eq!(a.in_force[0], limit(60.0));
        assert_eq!(a.state.classes[0].clear_since_s, Some(1380.0));
    }

    #[test]
    fn a_gust_within_the_margin_of_the_band_is_not_clear() {
        let t = table();
        // 14 m/s + 2 = 16 m/s: still the 40 band; no relaxation however long.
        let readings: Vec<Reading> = (0..40)
            .map(|i| at(i as f64 * 60.0, if i == 0 { 19.0 } else { 14.0 }))
            .collect();
        let a = advance(&t, &RULE, &State::default(), &readings).unwrap();
        assert_eq!(a.changes.len(), 1);
        assert_eq!(a.in_force[0], limit(40.0));
    }

    #[test]
    fn a_stale_gap_restarts_the_hold() {
        let t = table();
        // Clear from 60 s, then nothing for 1000 s (> 600 s stale): the hold restarts at 1060 s.
        let readings = [
            at(0.0, 18.0),
            at(60.0, 5.0),
            at(1060.0, 5.0),
            at(2200.0, 5.0),
            at(2260.0, 5.0),
        ];
        let a = advance(&t, &RULE, &State::default(), &readings).unwrap();
        assert_eq!(a.stale, vec![false, false, true, true, false]);
        // 1060 s stale → hold starts at 1060; 2200 also follows a stale gap (1140 s) → restarts;
        // 2260 − 2200 < 1200: still 40.
        assert_eq!(a.changes.len(), 1);
        assert_eq!(a.in_force[0], limit(40.0));
    }

    #[test]
    fn a_record_s_readings_stand_until_the_next_and_its_spacing_is_not_stale() {
        let (d, median) = durations_s(&[0.0, 3600.0, 7200.0, 18000.0]);
        assert_eq!(median, 3600.0);
        assert_eq!(d, vec![3600.0, 3600.0, 10800.0, 3600.0]);
        assert_eq!(for_a_record(RULE, 3600.0).stale_after_s, 5400.0);
        assert_eq!(for_a_record(RULE, 60.0).stale_after_s, RULE.stale_after_s);
        assert_eq!(deck_angle_deg(330.0, 60.0), 90.0);
        assert_eq!(deck_angle_deg(150.0, 60.0), 270.0);
    }

    #[test]
    fn a_weibull_climate_puts_its_closed_form_hours_in_each_band() {
        // One sector, k = 1 (exponential), c = 10 m/s, G = 1: P(U in (a, b]) = e^(−a/10) − e^(−b/10).
        let t = table();
        let sector = WeibullSector {
            direction_from_deg: 330.0,
            share: 3.0,
            k: 1.0,
            c_ms: 10.0,
        };
        let hours = climate_hours(&t, 60.0, 1.0, &[sector]);
        let e = |u: f64| (-u / 10.0f64).exp();
        let expected = [
            (OPEN, 8760.0 * (1.0 - e(10.0))),
            (limit(60.0), 8760.0 * (e(10.0) - e(15.0))),
            (limit(40.0), 8760.0 * (e(15.0) - e(20.0))),
            (CLOSED, 8760.0 * e(20.0)),
        ];
        assert_eq!(hours[0].len(), 4);
        for ((p, h), (q, g)) in hours[0].iter().zip(expected) {
            assert_eq!(*p, q);
            assert!((h - g).abs() < 1e-9, "{p:?}: {h} vs {g}");
        }
    }

    #[test]
    fn readings_out_of_order_are_refused() {
        let t = table();
        let e = advance(&t, &RULE, &State::default(), &[at(10.0, 5.0), at(5.0, 5.0)]).unwrap_err();
        assert_eq!(
            e,
            OperatingError::OutOfOrder {
                index: 1,
                time_s: 5.0,
                previous_s: 10.0
            }
        );
    }

    #[test]
    fn feeding_in_pieces_equals_feeding_at_once() {
        let t = table();
        let readings: Vec<Reading> = (0..200)
            .map(|i| at(i as f64 * 90.0, 5.0 + 15.0 * ((i as f64) * 0.13).sin().abs()))
            .collect();
        let whole = advance(&t, &RULE, &State::default(), &readings).unwrap();
        let mut state = State::default();
        let mut changes = 0;
        for chunk in readings.chunks(7) {
            let a = advance(&t, &RULE, &state, chunk).unwrap();
            changes += a.changes.len();
            state = a.state;
        }
        assert_eq!(state, whole.state);
        assert_eq!(changes, whole.changes.len());
    }
}
