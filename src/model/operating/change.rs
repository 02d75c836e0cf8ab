//! A change of posting, and the part of the rule of time that made it.

use serde::{Deserialize, Serialize};

use crate::model::advisory::Posting;

/// A change of posting of one class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    pub class: usize,
    /// The reading that caused it (its index among those given to [`super::advance`]).
    pub reading: usize,
    pub from: Posting,
    pub to: Posting,
    /// The part of the rule that made it.
    pub rule: ChangeRule,
}

/// The part of the rule of time that changed a posting (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ChangeRule {
    /// A strict start (a new state, or a reading after a stale gap) put the strictest posting
    /// in force.
    StrictStart,
    /// A strict start's run covered the hold: the strictest posting any of its readings
    /// demanded is in force.
    Settled,
    /// A reading demanded a stricter posting: in force at once.
    Tightened,
    /// The count trigger's `count` exceedances within its window demanded a stricter posting.
    CountTrigger,
    /// Every reading for `hold_s` stayed clear of the step below, with the margin: one step down.
    SteppedDown,
    /// The relax rule's clear run lasted its hold: lifted to the strictest posting it demanded.
    Lifted,
}

impl ChangeRule {
    /// The rule as answers write it (`strict_start`, `tightened`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ChangeRule::StrictStart => "strict_start",
            ChangeRule::Settled => "settled",
            ChangeRule::Tightened => "tightened",
            ChangeRule::CountTrigger => "count_trigger",
            ChangeRule::SteppedDown => "stepped_down",
            ChangeRule::Lifted => "lifted",
        }
    }
}
