//! Bridges as configuration: a site is a file under `config/sites/` (or `sites.dir`)
//! naming a deck bearing, a road class, the classes it posts for, a gust ladder, signage and the
//! hysteresis of [`crate::model::operating`]. Loaded and validated at start-up like the fleet.
//!
//! A site's restriction table is the advisory's (`/speed-limits` with the site's ladder) over
//! every wind of each direction sector, computed once ([`Site::compute`]: by the service in the
//! background at start-up, by the command line before it replays) and kept; [`postings`] and
//! [`replay`] apply the rule of time to readings, and refuse while the table is not ready.

mod audit_chart;
mod chart;
mod climate;
mod exposure;
mod in_force;
mod ingest;
mod kept;
mod policy;
mod postings;
mod readings;
mod replay;
mod state;
mod stored;
mod table;
mod validate;

pub use audit_chart::{audit_csv, audit_renderers, audit_svg};
pub use climate::{ClimateHours, ClimateRequest, ClimateResponse, ClimateSector, climate};
pub use exposure::{ClassCost, ClassTraffic, CostAssumptions, Costs, PROFILE_HOURS, PolicyCost, PolicyKind};
pub use in_force::{
    ChangesResponse, ChangesWanted, ClassInForce, InForceResponse, LogChange, LogKind, MAX_CHANGES_PER_ANSWER, changes,
    changes_csv, postings_in_force, rfc3339,
};
pub use ingest::{Keeping, ReadingsRequest, ReadingsResponse, ingest};
pub use policy::{
    AuditCell, AuditCrossing, AuditResponse, MAX_POLICY_BANDS, MeanReading, PolicyBand, PolicyCell, PolicyFile,
    PolicyWord,
};
pub use postings::{ClassPosting, PostingsRequest, PostingsResponse, RefusedReading, postings, postings_at};
pub use readings::{ReadingBlock, WindRecord, month_in, parse_csv, parse_time, site_zone, standard_offset};
pub use replay::{
    ChangeRow, HoursRow, MAX_TRACE_POINTS, MonthRow, Record, ReplayRequest, ReplayResponse, TracePoint, replay,
    replay_costed, replay_renderers, replay_with,
};
pub use state::{STATE_KEY_MIN_BYTES, STATE_MAX_CHARS, STATE_PREFIX, ShortKey, SiteState, StateKey, worst_case_chars};
pub use stored::{Prepared, build_digest};
pub use table::{ClassTable, TableResponse, table_of};

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use sha2::Digest;
use utoipa::ToSchema;

use super::request::{
    CriteriaBlock, GustShapeName, MarginBlock, RoadClassName, SamplingBlock, SignageBlock, VehicleClassBlock,
};
use super::{ApiError, Context};
use crate::model::operating::{Hysteresis, SiteTable};
use crate::model::simulate::Cancel;

/// The sites shipped in the binary: a copy of `config/sites/`.
pub const EMBEDDED_FILES: &[(&str, &str)] = &[
    (
        "config/sites/example-bridge.toml",
        include_str!("../../../config/sites/example-bridge.toml"),
    ),
    (
        "config/sites/incheon-bridge.toml",
        include_str!("../../../config/sites/incheon-bridge.toml"),
    ),
    (
        "config/sites/queensferry-crossing.toml",
        include_str!("../../../config/sites/queensferry-crossing.toml"),
    ),
    (
        "config/sites/severn-bridge.toml",
        include_str!("../../../config/sites/severn-bridge.toml"),
    ),
];

/// A site file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SiteFile {
    /// Lower case letters, digits and `-`, 1 to 64 characters: the `{name}` of the routes.
    pub name: String,
    /// True for a site that only shows the form (the shipped one).
    #[serde(default)]
    pub example: bool,
    pub description: String,
    /// One carriageway's direction of travel, degrees clockwise from true north, [0, 360).
    pub deck_bearing_deg: f64,
    /// The site's time zone, an IANA name (e.g. `Europe/London`); UTC when absent. A TMY3
    /// record's local standard time is its standard offset, and a replay's months are its.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_zone: Option<String>,
    /// The deck's road class, as in requests' `road.class`.
    pub road_class: RoadClassName,
    /// The tops of the gust bands (m/s), ascending, 1 to 20 of them, each in (0, 80].
    #[serde(default)]
    pub gust_ladder_ms: Vec<f64>,
    /// The same in knots, for a bridge whose rule is written in knots (give one of the two): the
    /// tops are converted exactly when the site is loaded (`GustUnit::Knots`, as a policy's
    /// knots are), so a threshold of 30 knots is compared with 30 knots, not with a rounded m/s
    /// literal. Once loaded the site shows both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gust_ladder_knots: Option<Vec<f64>>,
    /// Multiplies a reading of a mean speed into a gust, [1, 3].
    pub mean_to_gust_factor: f64,
    /// The width of a direction sector (degrees), dividing 90 into 1 to 9 sectors.
    pub direction_sector_deg: f64,
    /// The length of deck a crossing is exposed over (m), (0, 50000]: a crossing at `v` meets the
    /// wind for `exposed_length_m / v` (docs/model.md §10). [`DEFAULT_EXPOSED_LENGTH_M`] where
    /// absent, which no bridge is known by: a site should state its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposed_length_m: Option<f64>,
    /// The wind's statistics at the deck, for the gust a crossing meets.
    #[serde(default)]
    pub turbulence: TurbulenceBlock,
    #[serde(default)]
    pub signage: SignageBlock,
    /// The advisory's margins (gust factor, speed margin, acceptable probability), as in
    /// `/speed-limits`' `margin`; the advisory's defaults where absent.
    #[serde(default)]
    pub margin: MarginBlock,
    /// How entry points are sampled on a rough deck, as in `/speed-limits`' `sampling`.
    #[serde(default)]
    pub sampling: SamplingBlock,
    /// The accident criteria, as in `/speed-limits`' `criteria`: a decision's by default (an
    /// overturning when every tyre of the windward side unloads, docs/model.md §1).
    #[serde(default)]
    pub criteria: CriteriaBlock,
    /// How a gust arrives in the runs of the site's table, audit and exposure: the paper's
    /// sudden step where absent (docs/model.md §5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gust: Option<SiteGustBlock>,
    pub hysteresis: Hysteresis,
    /// The classes posted for, 1 to 10.
    pub vehicle_classes: Vec<VehicleClassBlock>,
    /// The bridge's published wind rule, audited against the model (`GET /sites/{name}/audit`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PolicyFile>,
}

/// The exposed length of a site that states none (m).
pub const DEFAULT_EXPOSED_LENGTH_M: f64 = 1000.0;

/// The turbulence intensity of a site that states none: EN 1991-1-4 (4.7), `I = k_I/(c₀·ln(z/z₀))`
/// with `k_I = c₀ = 1`, at a deck 30 m up over terrain category II (`z₀` = 0.05 m): 1/ln 600.
pub const DEFAULT_TURBULENCE_INTENSITY: f64 = 0.156_325;

/// The period a reading's gust is the peak of, where a site states none (s): the 10-minute
/// period of WMO-No. 8 (Guide to Instruments and Methods of Observation, 2018, vol. I, §5.8.3).
pub const DEFAULT_READING_PERIOD_S: f64 = 600.0;

/// The averaging time of a gust, where a site states none (s): WMO-No. 8's 3-second gust.
pub const DEFAULT_GUST_DURATION_S: f64 = 3.0;

/// A site's wind statistics (docs/model.md §10): with `mean_to_gust_factor` they fix the
/// up-crossing rate of the wind ([`crate::model::peak::GustStatistics::from_gust_factor`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceBlock {
    /// σ/U of the gust-averaged wind at the deck, (0, 0.5]; [`DEFAULT_TURBULENCE_INTENSITY`]
    /// where absent.
    pub intensity: Option<f64>,
    /// The period a reading's gust is the peak of (s), [60, 86400]; 600 where absent.
    pub reading_period_s: Option<f64>,
    /// The averaging time of a gust (s), (0, 60]; 3 where absent.
    pub gust_duration_s: Option<f64>,
}

/// A site's gust shape: the shape and rise time of `/speed-limits`' `gust_shape` and
/// `gust_rise_time_s`, for every direction of the table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SiteGustBlock {
    /// `step` (default), `ramp` or `one_minus_cos`.
    pub shape: Option<GustShapeName>,
    /// Rise time of a `ramp` or `one_minus_cos` gust (s); only with those shapes.
    pub rise_time_s: Option<f64>,
}

impl SiteFile {
    /// The site's wind statistics, with the defaults where the file states none; refused naming
    /// the key where the gust factor and the intensity disagree.
    pub fn gust_statistics(&self) -> Result<crate::model::peak::GustStatistics, crate::model::ModelError> {
        let t = &self.turbulence;
        crate::model::peak::GustStatistics::from_gust_factor(
            self.mean_to_gust_factor,
            t.intensity.unwrap_or(DEFAULT_TURBULENCE_INTENSITY),
            t.reading_period_s.unwrap_or(DEFAULT_READING_PERIOD_S),
            t.gust_duration_s.unwrap_or(DEFAULT_GUST_DURATION_S),
        )
    }

    /// The exposed length (m), the default where the file states none.
    pub fn exposed_length_m(&self) -> f64 {
        self.exposed_length_m.unwrap_or(DEFAULT_EXPOSED_LENGTH_M)
    }

    /// The site with its thresholds in knots (`gust_ladder_knots`, `hysteresis.relax.below_knots`)
    /// converted exactly to the m/s the rule compares readings with; refused naming the key
    /// where both forms, or neither, are given.
    pub fn in_ms(mut self) -> Result<Self, String> {
        use crate::model::advisory::GustUnit;
        match (&self.gust_ladder_knots, self.gust_ladder_ms.is_empty()) {
            (Some(knots), true) => self.gust_ladder_ms = knots.iter().map(|k| GustUnit::Knots.to_ms(*k)).collect(),
            (Some(_), false) => return Err("give one of gust_ladder_ms and gust_ladder_knots, not both".into()),
            (None, true) => return Err("missing field `gust_ladder_ms` (or `gust_ladder_knots`)".into()),
            (None, false) => {}
        }
        if let Some(relax) = &mut self.hysteresis.relax {
            match (relax.below_knots, relax.below_ms) {
                (Some(knots), 0.0) => relax.below_ms = GustUnit::Knots.to_ms(knots),
                (Some(_), _) => {
                    return Err("hysteresis.relax: give one of below_ms and below_knots, not both".into());
                }
                (None, _) => {}
            }
        }
        Ok(self)
    }

    /// The label of class `c` (its `name`, else its preset).
    pub fn class_name(&self, c: usize) -> String {
        let block = &self.vehicle_classes[c];
        block
            .name
            .clone()
            .or_else(|| block.preset.clone())
            .unwrap_or_else(|| format!("class {}", c + 1))
    }
}

/// Why a site file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SiteError {
    pub file: String,
    pub message: String,
}

/// Where a site's table stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum TableStatus {
    /// Not computed yet (the service computes it in the background at start-up).
    Computing,
    Ready,
    /// The computation failed (the log says why); the site's live calls answer 503.
    Failed,
    /// The computation was cancelled (the service is shutting down).
    Cancelled,
}

impl TableStatus {
    /// The status as written in answers.
    pub fn name(self) -> &'static str {
        match self {
            TableStatus::Computing => "computing",
            TableStatus::Ready => "ready",
            TableStatus::Failed => "failed",
            TableStatus::Cancelled => "cancelled",
        }
    }
}

/// How long a client is told to wait for a table still computing (s).
pub const TABLE_RETRY_AFTER_S: u64 = 5;

/// The version of how a table is computed from a site file: part of every table's identity, so
/// that a state issued for a table computed another way is refused.
const TABLE_METHOD: &str = "worst-case-over-sector-and-band/1";

/// A site and, once computed, its restriction table.
#[derive(Debug)]
pub struct Site {
    pub file: SiteFile,
    /// The table's identity: a digest of the file, the advisory's plan it is computed from (the
    /// classes as resolved from the fleet, margins, sampling, signage, road, the search and its
    /// resolution), the way the table is computed and this build's version. Every state token
    /// names it, so a table changed by any of them refuses the states issued for the old one.
    pub table_id: String,
    table: kept::Kept<SiteTable>,
    /// Held while the table is computed: a second caller waits for that one computation.
    computing: Mutex<()>,
    /// Stops the computation (shutdown): every run checks it every 64 steps.
    cancel: Cancel,
    /// The key of this site's state tokens.
    pub(crate) key: StateKey,
    /// The worst-case work of computing the table (integration steps), counted at load.
    pub table_work_steps: f64,
    /// The audit of the site's policy, once computed (after the table), and where it stands.
    audit: kept::Kept<AuditResponse>,
    /// The model's evidence for the costs of a policy with traffic, computed after the table.
    exposure: kept::Kept<crate::model::exposure::Exposure>,
    /// How many times the table was computed (once, however many calls arrive together).
    #[cfg(test)]
    computed: std::sync::atomic::AtomicUsize,
}

impl Site {
    fn new(file: SiteFile, plan: &crate::api::decision::SpeedLimitsPlan, table_work_steps: f64, key: StateKey) -> Self {
        let mut digest = sha2::Sha256::new();
        digest.update(TABLE_METHOD.as_bytes());
        digest.update(env!("CARGO_PKG_VERSION").as_bytes());
        digest.update(serde_json::to_vec(&file).expect("a site file serialises"));
        digest.update(serde_json::to_vec(plan).expect("a plan serialises"));
        let table_id = digest.finalize()[..16].iter().map(|b| format!("{b:02x}")).collect();
        Site {
            file,
            table_id,
            table: kept::Kept::new("table"),
            computing: Mutex::new(()),
            cancel: Cancel::new(),
            key,
            table_work_steps,
            audit: kept::Kept::new("policy audit"),
            exposure: kept::Kept::new("exposure"),
            #[cfg(test)]
            computed: Default::default(),
        }
    }

    /// The site's restriction table, if it is computed; a live call, replay or climate before
    /// then is refused with [`ApiError::NotReady`].
    pub fn table(&self) -> Result<Arc<SiteTable>, ApiError> {
        self.table.get(&self.file.name)
    }

    /// Computes the table once (a second caller waits for the first), then keeps it: the
    /// advisory over every wind of each direction sector. A computation that failed leaves the
    /// table for the next call to try; one cancelled stays cancelled.
    pub fn compute(&self, ctx: &Context) -> Result<Arc<SiteTable>, ApiError> {
        if let Ok(t) = self.table() {
            return Ok(t);
        }
        let _computing = self.computing.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        self.table.compute(|| {
            // A rough deck sampled sequentially, whose worst case may be over the table's
            // budget, is held to it as it runs; any other table was checked for its worst case
            // at start-up.
            if table::plan(&self.file, ctx).is_ok_and(|p| crate::api::budget::Plan::metered(&p)) {
                self.cancel.allow_steps(ctx.limits.max_steps_per_site_table);
            }
            let t = table::compute(&self.file, ctx, &self.cancel)?;
            #[cfg(test)]
            self.computed.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            Ok(t)
        })
    }

    /// Stops a computation in progress (and any later one) within 64 steps of each run.
    pub fn cancel(&self) {
        self.cancel.cancel();
    }

    /// Where the table stands.
    pub fn status(&self) -> TableStatus {
        self.table.status()
    }

    /// Whether the table has been computed.
    pub fn is_warm(&self) -> bool {
        self.table.is_kept()
    }

    /// The audit of the site's policy, if the site states one and it is computed; before then
    /// refused with [`ApiError::NotReady`]. `None` for a site without a policy.
    pub fn audit(&self) -> Option<Result<Arc<AuditResponse>, ApiError>> {
        self.file.policy.as_ref()?;
        Some(self.audit.get(&self.file.name))
    }

    /// Where the audit stands (`ready` for a site without a policy: there is nothing to do).
    pub fn audit_status(&self) -> TableStatus {
        if self.file.policy.is_none() {
            return TableStatus::Ready;
        }
        self.audit.status()
    }

    /// The evidence the costs of a policy with traffic read ([`exposure`]), once computed;
    /// before then refused with [`ApiError::NotReady`]. A site on a rough deck has none
    /// ([`exposure::on_a_smooth_deck`]).
    pub fn exposure(&self) -> Result<Arc<crate::model::exposure::Exposure>, ApiError> {
        exposure::on_a_smooth_deck(&self.file)?;
        self.exposure.get(&self.file.name)
    }

    /// Where the exposure stands (`ready` on a rough deck: there is nothing to do).
    pub fn exposure_status(&self) -> TableStatus {
        if exposure::on_a_smooth_deck(&self.file).is_err() {
            return TableStatus::Ready;
        }
        self.exposure.status()
    }

    /// What the site still computes, as the refusal of a call that waits on it (its table, its
    /// exposure, its policy's audit, in that order); none once everything is ready.
    pub fn not_ready(&self) -> Option<ApiError> {
        if let Err(e) = self.table() {
            return Some(e);
        }
        if self.exposure_status() != TableStatus::Ready {
            return self.exposure().err();
        }
        if let Some(Err(e)) = self.audit() {
            return Some(e);
        }
        None
    }

    /// Computes, once each and after the table, the exposure and the audit of the site's policy
    /// ([`Self::compute_exposure`], [`Self::compute_audit`]).
    pub fn compute_after_table(&self, ctx: &Context) -> Result<(), ApiError> {
        self.compute_exposure(ctx)?;
        self.compute_audit(ctx)
    }

    /// Computes the audit of the site's policy once, after the table and the exposure (whose
    /// evidence gives each cell's probability under the crossing's gust), and keeps it (nothing
    /// without a policy): a failure leaves it for the next call, a cancelled one stays cancelled.
    pub fn compute_audit(&self, ctx: &Context) -> Result<(), ApiError> {
        let Some(policy) = &self.file.policy else {
            return Ok(());
        };
        self.compute_exposure(ctx)?;
        // A policy is on a smooth deck ([`policy::validate`]), which has an exposure.
        let exposure = self.exposure()?;
        let _computing = self.computing.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        self.audit
            .compute(|| policy::compute((&self.file, policy), &exposure, ctx, &self.cancel))
            .map(drop)
    }

    /// Computes the exposure once, after the table, and keeps it, on the same terms (nothing on
    /// a rough deck).
    pub fn compute_exposure(&self, ctx: &Context) -> Result<(), ApiError> {
        if exposure::on_a_smooth_deck(&self.file).is_err() {
            return Ok(());
        }
        let table = self.compute(ctx)?;
        let _computing = self.computing.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        self.exposure
            .compute(|| exposure::compute(&self.file, &table, ctx, &self.cancel))
            .map(drop)
    }
}

/// The sites, by name.
#[derive(Debug, Clone, Default)]
pub struct Sites {
    sites: BTreeMap<String, Arc<Site>>,
}

/// Two site lists are equal when their files are (a computed table is a cache of the file).
impl PartialEq for Sites {
    fn eq(&self, other: &Self) -> bool {
        self.sites.len() == other.sites.len()
            && self
                .sites
                .values()
                .zip(other.sites.values())
                .all(|(a, b)| a.file == b.file)
    }
}

impl Sites {
    /// The embedded copy of `config/sites/`, validated against `ctx`'s fleet and limits.
    pub fn embedded(ctx: &Context) -> Result<Self, SiteError> {
        Self::embedded_keyed(ctx, StateKey::default())
    }

    /// [`Sites::embedded`], the states keyed by `key`.
    pub fn embedded_keyed(ctx: &Context, key: StateKey) -> Result<Self, SiteError> {
        Self::from_files_keyed(
            EMBEDDED_FILES.iter().map(|(f, t)| (f.to_string(), t.to_string())),
            ctx,
            key,
        )
    }

    /// Parses and validates site files given as (file name, TOML text), their states keyed by
    /// the process's random key ([`StateKey::default`]).
    pub fn from_files(files: impl IntoIterator<Item = (String, String)>, ctx: &Context) -> Result<Self, SiteError> {
        Self::from_files_keyed(files, ctx, StateKey::default())
    }

    /// [`Sites::from_files`] with the states keyed by `key` (replicas that share a key accept
    /// each other's states).
    pub fn from_files_keyed(
        files: impl IntoIterator<Item = (String, String)>,
        ctx: &Context,
        key: StateKey,
    ) -> Result<Self, SiteError> {
        let mut sites = BTreeMap::new();
        for (file, text) in files {
            let err = |message: String| SiteError {
                file: file.clone(),
                message,
            };
            let site: SiteFile =
                figment::Figment::from(<figment::providers::Toml as figment::providers::Format>::string(&text))
                    .extract()
                    .map_err(|e| err(e.to_string()))?;
            let site = site.in_ms().map_err(err)?;
            let (plan, work) = validate::validate(&site, ctx).map_err(|e| err(e.to_string()))?;
            if sites.contains_key(&site.name) {
                return Err(err(format!("the name `{}` is already used by another file", site.name)));
            }
            sites.insert(site.name.clone(), Arc::new(Site::new(site, &plan, work, key.clone())));
        }
        Ok(Self { sites })
    }

    /// Loads every `*.toml` file of a folder, the states keyed by `key`.
    pub fn load_dir(dir: &Path, ctx: &Context, key: StateKey) -> Result<Self, SiteError> {
        let files = super::files::toml_files(dir).map_err(|(file, e)| SiteError {
            file,
            message: e.to_string(),
        })?;
        Self::from_files_keyed(files, ctx, key)
    }

    /// A site by name.
    pub fn get(&self, name: &str) -> Option<&Arc<Site>> {
        self.sites.get(name)
    }

    /// Every site, by name.
    pub fn iter(&self) -> impl Iterator<Item = &Arc<Site>> {
        self.sites.values()
    }

    /// Computes every site's table and its policy's audit, one after another (the command
    /// line, tests and benches; the service does this in the background at start-up).
    pub fn compute_all(&self, ctx: &Context) -> Result<(), ApiError> {
        for site in self.iter() {
            site.compute_after_table(ctx)?;
        }
        Ok(())
    }

    /// Stops every table computation in progress.
    pub fn cancel_all(&self) {
        for site in self.iter() {
            site.cancel();
        }
    }
}

/// The worst-case work (integration steps) of computing a site's table: the advisory over
/// every sector.
pub fn table_work(site: &SiteFile, ctx: &Context) -> f64 {
    table::plan(site, ctx).map_or(0.0, |p| table::work(site, &p).steps)
}

/// A site as `GET /sites` lists it.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SiteInfo {
    /// The site's file, as loaded.
    pub site: SiteFile,
    /// Whether its restriction table is computed: the site's routes answer 503
    /// (`table-not-ready`, with `Retry-After`) until it is.
    pub table_ready: bool,
    /// `computing`, `ready`, `failed` or `cancelled`.
    pub table_status: TableStatus,
    /// The worst-case work of computing the table (integration steps), within
    /// `limits.max_steps_per_site_table` unless the deck is rough and sampled sequentially
    /// (its computation is then held to that budget as it runs).
    pub table_work_steps: f64,
    /// Where the audit of its policy stands (`ready` for a site without one).
    pub audit_status: TableStatus,
    /// Where the evidence for the costs of a policy with traffic stands (a replay or climate
    /// with `traffic` answers 503 until it is ready).
    pub exposure_status: TableStatus,
}

/// `GET /sites`.
pub fn list(sites: &Sites) -> Vec<SiteInfo> {
    sites
        .iter()
        .map(|s| SiteInfo {
            site: s.file.clone(),
            table_ready: s.is_warm(),
            table_status: s.status(),
            table_work_steps: s.table_work_steps,
            audit_status: s.audit_status(),
            exposure_status: s.exposure_status(),
        })
        .collect()
}

#[cfg(test)]
mod tests;
