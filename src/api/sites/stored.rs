//! A site's computed results kept in the store ([`crate::store::Computed`]): its table, its
//! exposure and its policy's audit, under an identity that names everything they were computed
//! from, so that a restart or another replica loads them instead of computing them again
//! (docs/operations.md, "Tables computed once").
//!
//! The identity is the site's [`Site::table_id`] (its file, the advisory's plan with the classes
//! as resolved from the fleet, the method and the version) and the digest of the executable that
//! computes: two builds of one version whose code differs (a fix to the physics without a new
//! version number) never load each other's tables. A value that does not decode, or whose shape
//! is not the site's, is not loaded: the site computes it as if the store held nothing.

use std::sync::OnceLock;

use sha2::Digest;

use super::{AuditResponse, Site};
use crate::api::{ApiError, Context};
use crate::model::exposure::Exposure;
use crate::model::operating::SiteTable;
use crate::store::{Computed, ComputedKind, Store};

/// The SHA-256 of the running executable (hex), read once; none where it cannot be read (the
/// file was replaced or removed under the running process): nothing is then loaded or kept.
pub fn build_digest() -> Option<&'static str> {
    static DIGEST: OnceLock<Option<String>> = OnceLock::new();
    DIGEST
        .get_or_init(|| {
            let exe = std::env::current_exe().ok()?;
            let bytes = std::fs::read(exe).ok()?;
            Some(
                sha2::Sha256::digest(&bytes)
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect(),
            )
        })
        .as_deref()
}

/// What a site found in the store and what it computed ([`Site::prepare`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Prepared {
    /// The kinds loaded from the store.
    pub loaded: usize,
    /// The kinds computed here (and kept in the store, where there is one).
    pub computed: usize,
    /// Why what was computed could not be kept, if it could not.
    pub not_kept: Option<String>,
}

impl Site {
    /// The identity its computed results are kept under: none where the executable cannot be
    /// read ([`build_digest`]).
    pub fn stored_identity(&self) -> Option<String> {
        let build = build_digest()?;
        let mut digest = sha2::Sha256::new();
        digest.update(self.table_id.as_bytes());
        digest.update(b"/");
        digest.update(build.as_bytes());
        Some(digest.finalize()[..16].iter().map(|b| format!("{b:02x}")).collect())
    }

    /// Loads from `store` what it keeps of this site under [`Self::stored_identity`] and is not
    /// computed yet; returns how many kinds were loaded. A value that does not decode, or is not
    /// of this site's shape, is left for the site to compute.
    pub fn load_stored(&self, store: &dyn Store) -> Result<usize, crate::store::StoreError> {
        let Some(identity) = self.stored_identity() else {
            return Ok(0);
        };
        let mut loaded = 0;
        for kind in ComputedKind::ALL {
            if self.is_kept(kind) {
                continue;
            }
            let Some(text) = store.computed(&identity, kind)? else {
                continue;
            };
            let kept = match kind {
                ComputedKind::Table => serde_json::from_str::<SiteTable>(&text)
                    .ok()
                    .filter(|t| self.fits_table(t))
                    .map(|t| self.table.keep(t)),
                ComputedKind::Exposure => serde_json::from_str::<Exposure>(&text)
                    .ok()
                    .filter(|e| self.fits_exposure(e))
                    .map(|e| self.exposure.keep(e)),
                ComputedKind::Audit => serde_json::from_str::<AuditResponse>(&text)
                    .ok()
                    .filter(|a| self.file.policy.is_some() && a.site == self.file.name)
                    .map(|a| self.audit.keep(a)),
            };
            if kept.is_some() {
                loaded += 1;
            } else {
                tracing::warn!(site = %self.file.name, kind = kind.name(), "a kept value does not decode as this site's: computing it");
            }
        }
        Ok(loaded)
    }

    /// Keeps in `store` every result computed so far (one the store already holds stays).
    pub fn keep_stored(&self, store: &dyn Store) -> Result<(), ApiError> {
        let Some(identity) = self.stored_identity() else {
            return Ok(());
        };
        let recorded_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        for kind in ComputedKind::ALL {
            let value = match kind {
                ComputedKind::Table => self.table.value().map(|t| serde_json::to_string(&*t)),
                ComputedKind::Exposure => self.exposure.value().map(|e| serde_json::to_string(&*e)),
                ComputedKind::Audit => self.audit.value().map(|a| serde_json::to_string(&*a)),
            };
            let Some(value) = value else { continue };
            let value = value.map_err(|e| ApiError::Store(format!("{} of {}: {e}", kind.name(), self.file.name)))?;
            store
                .keep_computed(&Computed {
                    identity: identity.clone(),
                    kind,
                    site: self.file.name.clone(),
                    value,
                    recorded_s,
                })
                .map_err(|e| ApiError::Store(e.to_string()))?;
        }
        Ok(())
    }

    /// Loads what `store` keeps, then [`Self::compute_and_keep`]: how `gustlimit tables` gets a
    /// site ready (the service loads every site before it listens, then computes the rest).
    pub fn prepare(&self, ctx: &Context, store: Option<&dyn Store>) -> Result<Prepared, ApiError> {
        let loaded = match store {
            Some(s) => self.load_stored(s).map_err(|e| ApiError::Store(e.to_string()))?,
            None => 0,
        };
        Ok(Prepared {
            loaded,
            ..self.compute_and_keep(ctx, store)?
        })
    }

    /// Computes what is not kept yet (the table, then the exposure and the audit) and keeps in
    /// `store` what each step computed. A store that fails to keep leaves the site ready all the
    /// same: the failure is in [`Prepared::not_kept`], for the caller to report.
    pub fn compute_and_keep(&self, ctx: &Context, store: Option<&dyn Store>) -> Result<Prepared, ApiError> {
        let before = self.kinds_kept();
        let mut not_kept = None;
        let mut keep_new = |since: usize| {
            let Some(s) = store.filter(|_| self.kinds_kept() > since) else {
                return;
            };
            match self.keep_stored(s) {
                Ok(()) => tracing::debug!(site = %self.file.name, "kept in the store"),
                Err(e) => not_kept = Some(e.to_string()),
            }
        };
        self.compute(ctx)?;
        keep_new(before);
        let after_table = self.kinds_kept();
        self.compute_after_table(ctx)?;
        keep_new(after_table);
        Ok(Prepared {
            loaded: 0,
            computed: self.kinds_kept() - before,
            not_kept,
        })
    }

    /// How many of the kinds this site has are kept.
    fn kinds_kept(&self) -> usize {
        ComputedKind::ALL.into_iter().filter(|k| self.is_kept(*k)).count()
    }

    /// Whether `kind` is kept (a kind the site has no use for counts as not kept).
    fn is_kept(&self, kind: ComputedKind) -> bool {
        match kind {
            ComputedKind::Table => self.table.is_kept(),
            ComputedKind::Exposure => self.exposure.is_kept(),
            ComputedKind::Audit => self.audit.is_kept(),
        }
    }

    /// Whether a table has this site's classes, sectors and bands.
    fn fits_table(&self, t: &SiteTable) -> bool {
        let sectors = super::table::sectors(&self.file);
        t.band_tops_ms == self.file.gust_ladder_ms
            && t.sector_deg == self.file.direction_sector_deg
            && t.classes.len() == self.file.vehicle_classes.len()
            && t.classes
                .iter()
                .all(|c| c.len() == sectors && c.iter().all(|s| s.len() == self.file.gust_ladder_ms.len()))
    }

    /// Whether an exposure has this site's classes and the exposure's sectors and bands.
    fn fits_exposure(&self, e: &Exposure) -> bool {
        let (tops, sector_deg) = (
            super::exposure::band_tops_ms(&self.file),
            super::exposure::EXPOSURE_SECTOR_DEG,
        );
        let sectors = crate::model::operating::sectors_of(sector_deg);
        e.band_tops_ms == tops
            && e.sector_deg == sector_deg
            && e.cells.len() == self.file.vehicle_classes.len()
            && e.open_speed_kmh.len() == self.file.vehicle_classes.len()
            && e.cells
                .iter()
                .all(|c| c.len() == sectors && c.iter().all(|s| s.len() == tops.len()))
    }
}
