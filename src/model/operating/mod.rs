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
//! * **a strict start**: a new state knows nothing of the wind before its first reading, and a
//!   reading after a gap longer than `stale_after_s` knows nothing of the gap. Either starts the
//!   class at its strictest step (closed) and *settles*: it holds there until an unbroken run of
//!   readings covers the rule's hold ([`Hysteresis::settle_hold_s`]), then takes the strictest
//!   posting any reading of that run demanded (with its gust raised by `margin_ms` under the step
//!   rule, as a relaxation reads it) and the rule goes on from there. So a lost, dropped or
//!   refused state, or a restart, can only make a posting stricter than the readings in front of
//!   it demand, never less strict; what it cannot know is a wind before its first reading;
//! * **stale feed**: while no reading arrives, the posting in force is held and reported as
//!   stale; it never relaxes for want of readings, and the next reading starts strict as above;
//! * **one reading per instant**: a reading at the time of the last one taken in, with the same
//!   gust and angle, is a duplicate and counts once; with other values it is refused (left out,
//!   named in [`Advance::refused`] with the reading already taken), never counted twice.
//!
//! Bridges also write their rules another way, as the Severn Bridge's does (30 knots exceeded 6
//! times in 10 minutes: 40 mph; restrictions lifted only after no gust above 30 knots for 30
//! minutes). A site may state either half:
//!
//! * a **count trigger** ([`CountTrigger`]) in place of tightening at once: a posting is put in
//!   force once `count` exceedances within `window_s` (the reading's time less the earliest's, at
//!   most `window_s`) have demanded it or a stricter one; one short, nothing tightens. A rule of
//!   time works on time, not on a count of messages, so **a reading stands for its span**: the time
//!   since the reading before it (a logger's 10-minute gust is the largest of the ten minutes
//!   before its time), at most `stale_after_s`. It counts as one exceedance for each
//!   `window_s / count` of its span, rounded up, at least one and at most `count`
//!   ([`CountTrigger::weight`]). Readings as dense as the rule's own cadence (6 in 10 minutes:
//!   one every 100 s, or denser) count one each, as the rule is written; a reading every 10
//!   minutes or every hour counts `count` and tightens at once. A demand that every reading
//!   makes from some reading on is put in force at the latest on the first reading
//!   `(count − 1) / count × window_s` after that one (no rule acts between readings), whatever
//!   the readings' spacing;
//! * a **relax rule** ([`RelaxRule`]) in place of relaxing one step at a time: once no reading's
//!   gust has been above `below_ms` for `hold_s`, the posting relaxes at once to the strictest any
//!   reading of that clear run demanded (with `below_ms` the first band's top, that is the least
//!   strict posting: the restriction is lifted). Each time a run has lasted `hold_s` a new run
//!   starts at that reading, lifted or not, so a demand older than the hold does not keep the
//!   posting for as long as the gusts stay clear. A stale gap breaks the run as above.
//!
//! [`advance`] is the whole rule; a replay and a sequence of live calls are the same fold of it
//! over the readings, so they agree exactly. docs/operations.md states the rule for operators.

use serde::{Deserialize, Serialize};

use super::advisory::Posting;

mod change;
mod climate;
mod table;
mod window;

pub use change::{Change, ChangeRule};
pub use climate::{SECTOR_CENTRE_TOLERANCE_DEG, WeibullSector, add_hours, climate_hours, partition_the_circle};
pub use table::{CLOSED, SiteTable, band_of, deck_angle_deg, sector_of, sectors_of};
pub use window::{Arrival, Refold, Window, arrival, refold};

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
    /// Tighten on the `count`-th demand within a window instead of at once (module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tighten: Option<CountTrigger>,
    /// Relax after a clear run below a stated gust instead of one step at a time (module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relax: Option<RelaxRule>,
}

/// Tighten when `count` readings within `window_s` have demanded a posting (or a stricter one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CountTrigger {
    /// How many readings, 1 to 10 (1 is tightening at once).
    pub count: u32,
    /// Within how long (s), [0, 86,400]: the last reading's time less the first's.
    pub window_s: f64,
}

/// Relax once no gust has been above `below_ms` for `hold_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RelaxRule {
    /// The gust every reading of the clear run stays at or below (m/s), (0, 80]. A site file
    /// may give `below_knots` instead, for a rule written in knots: it is converted exactly
    /// when the site is loaded (`GustUnit::Knots`), so that 30 knots is 30 knots, not a rounded
    /// m/s literal a hair below it.
    #[serde(default)]
    pub below_ms: f64,
    /// The same in knots, as the bridge's rule writes it (site files only; none once loaded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub below_knots: Option<f64>,
    /// How long the run must last (s), [0, 86,400].
    pub hold_s: f64,
}

impl Hysteresis {
    /// How long an unbroken run of readings a strict start holds the strictest posting for (s):
    /// the relax rule's hold, else `hold_s` (the time the rule asks before it relaxes at all).
    pub fn settle_hold_s(&self) -> f64 {
        self.relax.map_or(self.hold_s, |r| r.hold_s)
    }
}

impl CountTrigger {
    /// How many exceedances a reading standing for `span_s` seconds counts for: one for each
    /// `window_s / count` of its span, rounded up, at least 1 and at most `count` (a span of the
    /// whole window or more fills the count; so does any span under a window of 0).
    pub fn weight(&self, span_s: f64) -> usize {
        let n = self.count.max(1) as usize;
        if self.window_s <= 0.0 {
            return n;
        }
        let w = (span_s * n as f64 / self.window_s).ceil();
        if w >= n as f64 {
            n
        } else if w >= 1.0 {
            w as usize
        } else {
            1
        }
    }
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

/// How a reading's span of `duration_s` splits (s): the part its evidence stands for, at most
/// the rule's `stale_after_s`, and the rest, time without a fresh reading ("no evidence": the
/// posting is held, but no reading says what the wind was).
pub fn read_and_unread_s(rule: &Hysteresis, duration_s: f64) -> (f64, f64) {
    let read_s = duration_s.min(rule.stale_after_s).max(0.0);
    (read_s, duration_s - read_s)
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

/// What the rule remembers between readings: per class, the step in force and since when every
/// reading has been clear of it; and the last reading taken in. The default is a new state: no
/// reading yet, every class starting strict (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct State {
    /// The last reading taken in; none before the first.
    pub last: Option<Reading>,
    pub classes: Vec<ClassState>,
}

impl State {
    /// The time of the last reading taken in (s); none before the first.
    pub fn last_time_s(&self) -> Option<f64> {
        self.last.map(|r| r.time_s)
    }

    /// Whether the state is still settling after a strict start (module docs): no reading yet,
    /// or a class whose run does not cover the hold yet.
    pub fn settling(&self) -> bool {
        self.last.is_none() || self.classes.iter().any(|c| c.settling.is_some())
    }
}

/// A reading that counts toward a count trigger: when, the step it demanded, and how many
/// exceedances it counts for ([`CountTrigger::weight`]). Written as `[time_s, step, weight]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Exceedance(pub f64, pub usize, pub usize);

/// A class settling after a strict start: since when the unbroken run of readings has lasted,
/// and the strictest step any of them demanded (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settling {
    pub since_s: f64,
    pub strictest: usize,
}

/// One class's memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ClassState {
    /// The step in force (index into the class's steps; 0 is the least strict).
    pub step: usize,
    /// The time of the first of the unbroken run of readings clear of the step below (with the
    /// margin), if the last reading was clear of it.
    pub clear_since_s: Option<f64>,
    /// Under a count trigger: the readings within the window that demanded more than the least
    /// strict step, oldest first; only those that can still count (newer ones demanding as much
    /// count fewer than `count` exceedances), so at most `count` per step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pending: Vec<Exceedance>,
    /// Under a relax rule: the strictest step any reading of the clear run demanded.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub clear_max: usize,
    /// Settling after a strict start: the step in force is the strictest until this ends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settling: Option<Settling>,
}

/// What a reading is to the rule, beside its demand: the first of a strict start (a new state,
/// or after a stale gap), or one standing for the span since the reading before it (s).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Span {
    Fresh,
    Since(f64),
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl ClassState {
    /// Takes one reading in by the rule of the module docs: at `time_s`, standing for `span`,
    /// demanding step `demanded` with its gust `gust_ms`, and `with_margin()` with its gust raised
    /// by the margin; `closed` is the class's strictest step. The rule that changed the step in
    /// force, if it changed.
    fn take_in(
        &mut self,
        rule: &Hysteresis,
        (time_s, span): (f64, Span),
        (demanded, gust_ms): (usize, f64),
        with_margin: impl FnOnce() -> usize,
        closed: usize,
    ) -> Option<ChangeRule> {
        // What a relaxation reads of this reading: under the relax rule its demand, under the
        // step rule its demand with the margin.
        let relaxing_demand = if rule.relax.is_some() { demanded } else { with_margin() };
        let from = self.step;
        if span == Span::Fresh {
            *self = ClassState {
                step: closed,
                settling: Some(Settling {
                    since_s: time_s,
                    strictest: relaxing_demand,
                }),
                ..ClassState::default()
            };
        }
        let weight = match span {
            Span::Fresh => rule.tighten.map_or(1, |t| t.count.max(1) as usize),
            Span::Since(s) => rule.tighten.map_or(1, |t| t.weight(s)),
        };
        let tightened = self.tightened(rule.tighten, time_s, weight, demanded);
        if let Some(settling) = &mut self.settling {
            settling.strictest = settling.strictest.max(relaxing_demand);
            let why = if time_s - settling.since_s >= rule.settle_hold_s() {
                // Settled: the run's strictest demand is in force, and relaxing below it needs a
                // clear run of its own, from the next reading.
                self.step = settling.strictest;
                self.settling = None;
                ChangeRule::Settled
            } else {
                ChangeRule::StrictStart
            };
            return (self.step != from).then_some(why);
        }
        if let Some(to) = tightened {
            self.step = to;
            self.clear_since_s = None;
            self.clear_max = 0;
            return Some(if rule.tighten.is_some() {
                ChangeRule::CountTrigger
            } else {
                ChangeRule::Tightened
            });
        }
        if self.step == 0 {
            return None;
        }
        match rule.relax {
            Some(relax) => self
                .lift(relax, time_s, (demanded, gust_ms))
                .then_some(ChangeRule::Lifted),
            None => self
                .step_down(rule.hold_s, time_s, relaxing_demand)
                .then_some(ChangeRule::SteppedDown),
        }
    }

    /// The relax rule: lift to the clear run's strictest demand once it has lasted `hold_s`.
    fn lift(&mut self, relax: RelaxRule, time_s: f64, (demanded, gust_ms): (usize, f64)) -> bool {
        if gust_ms > relax.below_ms {
            self.clear_since_s = None;
            self.clear_max = 0;
            return false;
        }
        let since = match self.clear_since_s {
            Some(t) => t,
            None => {
                self.clear_max = 0;
                time_s
            }
        };
        self.clear_max = self.clear_max.max(demanded);
        self.clear_since_s = Some(since);
        if time_s - since >= relax.hold_s {
            let lifted = self.clear_max < self.step;
            if lifted {
                self.step = self.clear_max;
            }
            // Relaxing (further) needs a clear run of its own, from this reading: a demand older
            // than the hold must not hold the posting for as long as the gusts stay clear.
            self.clear_since_s = Some(time_s);
            self.clear_max = demanded;
            return lifted;
        }
        false
    }

    /// The step rule: one step down once every reading for `hold_s` demanded, with its gust
    /// raised by the margin, less than the step in force (`with_margin`: this reading's demand).
    fn step_down(&mut self, hold_s: f64, time_s: f64, with_margin: usize) -> bool {
        if with_margin >= self.step {
            self.clear_since_s = None;
            return false;
        }
        let since = self.clear_since_s.unwrap_or(time_s);
        if time_s - since >= hold_s {
            self.step -= 1;
            // The next step down needs a hold of its own, from this reading if it is clear of it.
            self.clear_since_s = (self.step > 0 && with_margin < self.step).then_some(time_s);
            true
        } else {
            self.clear_since_s = Some(since);
            false
        }
    }

    /// The step a reading at `time_s` demanding `demanded` puts in force, if stricter than the
    /// one in force: at once, or under `trigger` the strictest step demanded (or more) by
    /// `count` exceedances within the window, this reading counting `weight` of them.
    fn tightened(
        &mut self,
        trigger: Option<CountTrigger>,
        time_s: f64,
        weight: usize,
        demanded: usize,
    ) -> Option<usize> {
        let Some(t) = trigger else {
            return (demanded > self.step).then_some(demanded);
        };
        let n = t.count.max(1) as usize;
        self.pending.retain(|e| time_s - e.0 <= t.window_s);
        if demanded > 0 {
            self.pending.push(Exceedance(time_s, demanded, weight));
        }
        // An entry that newer ones demanding as much already match `n` times can never count
        // again: they leave the window after it. One pass from the newest, `at_least[s]` adding
        // the weights of the kept entries with step `s` or stricter (a dropped one never decides
        // an older one: its newer ones match that one too), so a reading costs entries × steps,
        // not entries².
        let strictest = self.pending.iter().map(|e| e.1).max()?;
        let mut at_least = vec![0usize; strictest + 1];
        let mut keep = vec![true; self.pending.len()];
        for (i, e) in self.pending.iter().enumerate().rev() {
            keep[i] = at_least[e.1] < n;
            if keep[i] {
                at_least[..=e.1].iter_mut().for_each(|c| *c += e.2);
            }
        }
        let mut k = keep.into_iter();
        self.pending.retain(|_| k.next().unwrap_or(true));
        (self.step + 1..=strictest).rev().find(|&s| at_least[s] >= n)
    }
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

/// A reading left out: one at the time of the reading already taken in then, with other values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refusal {
    /// Its index among those given to [`advance`].
    pub index: usize,
    /// The reading already taken in at that time.
    pub taken: Reading,
    /// The index of that reading among those given, if it was one of them (else the state's).
    pub taken_index: Option<usize>,
}

/// The outcome of [`advance`]: the new state, the posting it puts in force per class, the
/// changes in order, whether each reading followed a stale gap, and the readings left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Advance {
    pub state: State,
    /// Per class, the posting in force in `state`.
    pub in_force: Vec<Posting>,
    pub changes: Vec<Change>,
    /// For each reading, whether the gap before it was longer than `stale_after_s`.
    pub stale: Vec<bool>,
    /// Readings at the time of one already taken in but with other values (module docs).
    pub refused: Vec<Refusal>,
    /// How many readings were duplicates of the one before (same time and values), counted once.
    pub duplicates: usize,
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

/// [`advance`], calling `after(index, in_force)` once each reading is taken in (or left out),
/// with the posting then in force per class (a replay counts the time at each posting from it).
pub fn advance_with(
    table: &SiteTable,
    rule: &Hysteresis,
    state: &State,
    readings: &[Reading],
    mut after: impl FnMut(usize, &[Posting]),
) -> Result<Advance, OperatingError> {
    let n = table.classes.len();
    let steps: Vec<Vec<Posting>> = (0..n).map(|c| table.steps(c)).collect();
    let mut state = state.clone();
    if state.last.is_none() && state.classes.is_empty() {
        // A new state starts strict (module docs).
        state.classes = steps
            .iter()
            .map(|s| ClassState {
                step: s.len() - 1,
                ..ClassState::default()
            })
            .collect();
    }
    if state.classes.len() != n {
        return Err(OperatingError::StateMismatch {
            got: state.classes.len(),
            expected: n,
        });
    }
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
    let mut refused = Vec::new();
    let mut duplicates = 0;
    // The index among `readings` of the last reading taken in, once one is.
    let mut last_index = None;
    for (index, r) in readings.iter().enumerate() {
        let gap_s = match state.last {
            Some(last) if r.time_s < last.time_s => {
                return Err(OperatingError::OutOfOrder {
                    index,
                    time_s: r.time_s,
                    previous_s: last.time_s,
                });
            }
            Some(last) if r.time_s == last.time_s => {
                if *r == last {
                    duplicates += 1;
                } else {
                    refused.push(Refusal {
                        index,
                        taken: last,
                        taken_index: last_index,
                    });
                }
                stale.push(false);
                after(index, &in_force);
                continue;
            }
            Some(last) => Some(r.time_s - last.time_s),
            None => None,
        };
        let gap_stale = gap_s.is_some_and(|g| g > rule.stale_after_s);
        stale.push(gap_stale);
        let span = match gap_s {
            Some(g) if !gap_stale => Span::Since(g),
            _ => Span::Fresh,
        };
        for (c, cs) in state.classes.iter_mut().enumerate() {
            let steps = &steps[c];
            let demanded = SiteTable::step_of(steps, &table.demanded(c, r.gust_ms, r.deck_angle_deg));
            let with_margin =
                || SiteTable::step_of(steps, &table.demanded(c, r.gust_ms + rule.margin_ms, r.deck_angle_deg));
            let from = steps[cs.step];
            if let Some(why) = cs.take_in(
                rule,
                (r.time_s, span),
                (demanded, r.gust_ms),
                with_margin,
                steps.len() - 1,
            ) {
                changes.push(Change {
                    class: c,
                    reading: index,
                    from,
                    to: steps[cs.step],
                    rule: why,
                });
            }
        }
        for ((p, cs), s) in in_force.iter_mut().zip(&state.classes).zip(&steps) {
            *p = s[cs.step];
        }
        state.last = Some(*r);
        last_index = Some(index);
        after(index, &in_force);
    }
    Ok(Advance {
        state,
        in_force,
        changes,
        stale,
        refused,
        duplicates,
    })
}

#[cfg(test)]
mod tests;
