//! A result a site computes once and keeps: its table, and after it the audit of its policy and
//! its exposure. Where it stands is a [`TableStatus`]; a call before it is ready is refused with
//! [`ApiError::NotReady`] naming what it waits for.

use std::sync::{Arc, Mutex, OnceLock};

use super::{TABLE_RETRY_AFTER_S, TableStatus};
use crate::api::ApiError;

/// One kept result and where it stands.
#[derive(Debug)]
pub(super) struct Kept<T> {
    /// What it is, as the refusal names it (`table`, `policy audit`, `exposure`).
    what: &'static str,
    value: OnceLock<Arc<T>>,
    status: Mutex<TableStatus>,
}

impl<T> Kept<T> {
    pub(super) fn new(what: &'static str) -> Self {
        Kept {
            what,
            value: OnceLock::new(),
            status: Mutex::new(TableStatus::Computing),
        }
    }

    /// The result, or the refusal of site `site` while it is not computed.
    pub(super) fn get(&self, site: &str) -> Result<Arc<T>, ApiError> {
        self.value.get().cloned().ok_or_else(|| ApiError::NotReady {
            site: site.to_string(),
            what: self.what,
            status: self.status().name(),
            retry_after_s: TABLE_RETRY_AFTER_S,
        })
    }

    pub(super) fn status(&self) -> TableStatus {
        *self.status.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn set_status(&self, status: TableStatus) {
        *self.status.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = status;
    }

    /// The result, if it is kept.
    pub(super) fn value(&self) -> Option<Arc<T>> {
        self.value.get().cloned()
    }

    /// Keeps a result loaded from the store (one computed meanwhile stays).
    pub(super) fn keep(&self, value: T) {
        let _ = self.value.set(Arc::new(value));
        self.set_status(TableStatus::Ready);
    }

    /// Whether the result is kept.
    pub(super) fn is_kept(&self) -> bool {
        self.value.get().is_some()
    }

    /// The kept result, or computes it with `compute` (the caller holds the site's computing
    /// lock) and keeps it. A failure leaves it for the next call, a cancellation marks it
    /// cancelled.
    pub(super) fn compute(&self, compute: impl FnOnce() -> Result<T, ApiError>) -> Result<Arc<T>, ApiError> {
        if let Some(v) = self.value.get() {
            return Ok(v.clone());
        }
        self.set_status(TableStatus::Computing);
        match compute() {
            Ok(v) => {
                let v = self.value.get_or_init(|| Arc::new(v)).clone();
                self.set_status(TableStatus::Ready);
                Ok(v)
            }
            Err(e) => {
                let cancelled = matches!(e, ApiError::Model(crate::model::ModelError::Cancelled));
                self.set_status(if cancelled {
                    TableStatus::Cancelled
                } else {
                    TableStatus::Failed
                });
                Err(e)
            }
        }
    }
}
