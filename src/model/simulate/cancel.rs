//! Stopping runs from outside: a cancellation flag and a step allowance shared by runs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::model::error::ModelError;

/// A flag that stops runs in progress, shared between the caller and the runs, and the
/// integration steps they may take between them.
///
/// A run checks both every 64 steps: it ends with [`ModelError::Cancelled`] once the flag is
/// set (this is how a service frees a worker whose request has run out of time), and with
/// [`ModelError::StepAllowanceSpent`] once the runs sharing it have taken more steps than
/// [`Cancel::allow_steps`] allows (this is how a request whose worst case is far above what it
/// does, a sequential sampler's, is held to its budget). Steps are counted 64 at a time per
/// run in progress, so the count never exceeds the steps really taken.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<CancelState>);

#[derive(Debug)]
struct CancelState {
    cancelled: AtomicBool,
    /// Steps counted so far, and the most allowed (`u64::MAX`: no bound).
    steps: AtomicU64,
    allowed_steps: AtomicU64,
}

impl Default for CancelState {
    fn default() -> Self {
        Self {
            cancelled: AtomicBool::new(false),
            steps: AtomicU64::new(0),
            allowed_steps: AtomicU64::new(u64::MAX),
        }
    }
}

impl Cancel {
    /// A flag that is not set, with no bound on the steps.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every run that shares this flag to stop.
    pub fn cancel(&self) {
        self.0.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether the flag is set.
    pub fn is_cancelled(&self) -> bool {
        self.0.cancelled.load(Ordering::Relaxed)
    }

    /// Allows the runs sharing this flag `steps` integration steps from now on, counted from
    /// zero (rounded down to a whole step; a negative or NaN allowance allows none).
    pub fn allow_steps(&self, steps: f64) {
        // `as` saturates: past `u64::MAX` is no bound, below zero and NaN none.
        self.0.allowed_steps.store(steps as u64, Ordering::Relaxed);
        self.0.steps.store(0, Ordering::Relaxed);
    }

    /// The integration steps counted so far.
    pub fn steps_taken(&self) -> u64 {
        self.0.steps.load(Ordering::Relaxed)
    }

    /// Counts `steps` more; `Err` with the allowance once the count is over it.
    fn take_steps(&self, steps: u64) -> Result<(), ModelError> {
        let allowed = self.0.allowed_steps.load(Ordering::Relaxed);
        let taken = self.0.steps.fetch_add(steps, Ordering::Relaxed).saturating_add(steps);
        if taken > allowed {
            return Err(ModelError::StepAllowanceSpent {
                allowed_steps: allowed as f64,
            });
        }
        Ok(())
    }

    /// Ends a run: `Cancelled` once the flag is set, else counts `steps` more.
    pub(in crate::model) fn check(&self, steps: u64) -> Result<(), ModelError> {
        if self.is_cancelled() {
            return Err(ModelError::Cancelled);
        }
        self.take_steps(steps)
    }
}
