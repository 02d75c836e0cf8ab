//! Readings that arrive a little late, put in time order: what a system of record keeps of a
//! site's rule between batches (docs/operations.md, "The system of record").
//!
//! A logger's readings reach the service through gateways, queues and retries, so they may
//! arrive out of time order by a little, or twice. The rule of time is a fold over readings in
//! time order ([`super::advance`]); a system of record keeps it as a **checkpoint**, the rule's
//! state after every reading up to some time, which is final, and the readings after it, which
//! are still open to a late one. A reading arriving ([`arrival`]):
//!
//! * at the time of a reading already kept is a **duplicate** when its values are the same (a
//!   retry adds nothing) and is **refused** naming the kept one when they differ (one reading per
//!   instant, as [`super::advance`] holds);
//! * at or before the checkpoint's last reading, or `late_window_s` or more behind the latest
//!   reading kept, is refused as **behind the window** ([`Window::floor_s`]);
//! * otherwise is **taken**, and the rule is folded again from the checkpoint over every open
//!   reading in time order ([`refold`]). The postings in force and the changes are then those of
//!   the readings in time order, whatever order they arrived in, so a late reading tightens as
//!   the rule says it would have, and relaxes only where the rule in time order relaxes.
//!
//! After each batch the checkpoint moves up to the last reading at least `late_window_s` older
//! than the latest: a reading may arrive up to `late_window_s` behind the latest one and still
//! be put in its place. Any arrival order in which each reading comes within that window gives
//! the postings and the changes of one writer taking the readings in time order (a property
//! test drives two writers with retries through a real store to show it).

use super::{Advance, Change, Hysteresis, OperatingError, Reading, SiteTable, State, advance};
use crate::model::advisory::Posting;

/// What becomes of a reading that arrives ([`arrival`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrival {
    /// New and within the window: kept, and the rule folded again.
    Take,
    /// The same time and values as a reading already kept: adds nothing.
    Duplicate,
    /// The time of a reading already kept, with other values: left out.
    Conflict {
        /// The reading kept at that time.
        kept: Reading,
    },
    /// At or before the window's floor ([`Window::floor_s`]).
    BehindWindow {
        /// The floor (s): a reading must be later.
        floor_s: f64,
    },
}

/// What becomes of `reading`, given the reading already kept at its time (if any) and the
/// window's floor ([`Window::floor_s`]; module docs).
pub fn arrival(reading: &Reading, kept: Option<&Reading>, floor_s: Option<f64>) -> Arrival {
    match (kept, floor_s) {
        (Some(k), _) if k == reading => Arrival::Duplicate,
        (Some(k), _) => Arrival::Conflict { kept: *k },
        (None, Some(floor_s)) if reading.time_s <= floor_s => Arrival::BehindWindow { floor_s },
        (None, _) => Arrival::Take,
    }
}

/// The rule folded from a checkpoint over the open readings ([`refold`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Refold {
    /// The new checkpoint: the rule's state after every reading up to the last one at least
    /// `late_window_s` older than the latest (the old checkpoint when there is none).
    pub checkpoint: State,
    /// How many of the open readings the new checkpoint has taken in (they are final).
    pub checkpointed: usize,
    /// The rule's state after every reading: the postings in force.
    pub state: State,
    /// Per class, the posting in force in `state`.
    pub in_force: Vec<Posting>,
    /// Every change the open readings make, in time order; `reading` indexes the open readings.
    pub changes: Vec<Change>,
    /// For each open reading, whether the gap before it was longer than `stale_after_s`.
    pub stale: Vec<bool>,
}

/// How the checkpoint moves ([`refold`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// How far behind the latest reading a reading may arrive and still be put in its place (s).
    pub late_s: f64,
    /// The most readings left open: beyond them the checkpoint takes the oldest in, however
    /// recent, so that a feed of dense readings costs each batch a bounded fold.
    pub max_open: usize,
}

impl Window {
    /// The time a new reading must be later than (s): the checkpoint's last reading
    /// (`through_s`: the rule has moved past it) or `late_s` before the latest reading kept,
    /// whichever is later; none before the first reading.
    pub fn floor_s(&self, through_s: Option<f64>, latest_s: Option<f64>) -> Option<f64> {
        let late = latest_s.map(|l| l - self.late_s);
        match (through_s, late) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        }
    }
}

/// Folds the rule from `checkpoint` over `open`, the readings after it in time order, each
/// instant once (module docs), and moves the checkpoint up to the last reading at least
/// `window.late_s` older than the latest, leaving at most `window.max_open` open.
pub fn refold(
    table: &SiteTable,
    rule: &Hysteresis,
    checkpoint: &State,
    open: &[Reading],
    window: Window,
) -> Result<Refold, OperatingError> {
    let late = match open.last() {
        Some(latest) => open.partition_point(|r| r.time_s <= latest.time_s - window.late_s),
        None => 0,
    };
    let cut = late.max(open.len().saturating_sub(window.max_open));
    // The rule is a fold over its state, so folding the head and then the tail from the head's
    // state is folding the whole: the checkpoint costs no second pass.
    let head: Advance = advance(table, rule, checkpoint, &open[..cut])?;
    let tail: Advance = advance(table, rule, &head.state, &open[cut..])?;
    let changes = head
        .changes
        .iter()
        .copied()
        .chain(tail.changes.iter().map(|c| Change {
            reading: c.reading + cut,
            ..*c
        }))
        .collect();
    Ok(Refold {
        checkpoint: head.state,
        checkpointed: cut,
        state: tail.state,
        in_force: tail.in_force,
        changes,
        stale: head.stale.into_iter().chain(tail.stale).collect(),
    })
}
