//! Bridges as configuration (issue 14): a site is a file under `config/sites/` (or `sites.dir`)
//! naming a deck bearing, a road class, the classes it posts for, a gust ladder, signage and the
//! hysteresis of [`crate::model::operating`]. Loaded and validated at start-up like the fleet.
//!
//! A site's restriction table is the advisory's (`/speed-limits` with the site's ladder) at each
//! edge of its direction sectors, computed once on first use and kept; [`postings`] and
//! [`replay`] apply the rule of time to readings.

mod climate;
mod postings;
mod readings;
mod replay;
mod table;

pub use climate::{ClimateHours, ClimateRequest, ClimateResponse, ClimateSector, climate};
pub use postings::{ClassPosting, PostingsRequest, PostingsResponse, STATE_MAX_CHARS, STATE_PREFIX, postings};
pub use readings::{ReadingBlock, WindRecord, parse_csv, parse_time};
pub use replay::{
    ChangeRow, HoursRow, MAX_TRACE_POINTS, MonthRow, Record, ReplayRequest, ReplayResponse, TracePoint, replay,
    replay_renderers,
};

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::request::{RoadClassName, SignageBlock, VehicleClassBlock};
use super::{ApiError, Context, FieldError};
use crate::model::operating::{Hysteresis, SiteTable};

/// The sites shipped in the binary: a copy of `config/sites/`.
pub const EMBEDDED_FILES: &[(&str, &str)] = &[(
    "config/sites/example-bridge.toml",
    include_str!("../../../config/sites/example-bridge.toml"),
)];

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
    /// The deck's road class, as in requests' `road.class`.
    pub road_class: RoadClassName,
    /// The tops of the gust bands (m/s), ascending, 1 to 20 of them, each in (0, 80].
    pub gust_ladder_ms: Vec<f64>,
    /// Multiplies a reading of a mean speed into a gust, [1, 3].
    pub mean_to_gust_factor: f64,
    /// The width of a direction sector (degrees), dividing 90 into 1 to 9 sectors.
    pub direction_sector_deg: f64,
    #[serde(default)]
    pub signage: SignageBlock,
    pub hysteresis: Hysteresis,
    /// The classes posted for, 1 to 10.
    pub vehicle_classes: Vec<VehicleClassBlock>,
}

/// Why a site file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SiteError {
    pub file: String,
    pub message: String,
}

/// A site and, once computed, its restriction table.
#[derive(Debug)]
pub struct Site {
    pub file: SiteFile,
    table: OnceLock<Arc<SiteTable>>,
    /// Held while the table is computed: calls that find it cold meanwhile wait for that one
    /// computation rather than each running the advisory again.
    computing: Mutex<()>,
    /// How many times the table was computed (once, however many calls arrive cold together).
    #[cfg(test)]
    computed: std::sync::atomic::AtomicUsize,
}

impl Site {
    fn new(file: SiteFile) -> Self {
        Site {
            file,
            table: OnceLock::new(),
            computing: Mutex::new(()),
            #[cfg(test)]
            computed: Default::default(),
        }
    }

    /// The site's restriction table, computed on first use (the advisory at each sector edge).
    pub fn table(&self, ctx: &Context) -> Result<Arc<SiteTable>, ApiError> {
        if let Some(t) = self.table.get() {
            return Ok(t.clone());
        }
        // A computation that failed (or panicked) leaves the table cold for the next to try.
        let _computing = self.computing.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(t) = self.table.get() {
            return Ok(t.clone());
        }
        let t = Arc::new(table::compute(&self.file, ctx)?);
        #[cfg(test)]
        self.computed.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        Ok(self.table.get_or_init(|| t).clone())
    }

    /// Whether the table has been computed.
    pub fn is_warm(&self) -> bool {
        self.table.get().is_some()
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
        Self::from_files(EMBEDDED_FILES.iter().map(|(f, t)| (f.to_string(), t.to_string())), ctx)
    }

    /// Parses and validates site files given as (file name, TOML text).
    pub fn from_files(files: impl IntoIterator<Item = (String, String)>, ctx: &Context) -> Result<Self, SiteError> {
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
            validate(&site, ctx).map_err(|e| err(e.to_string()))?;
            if sites.contains_key(&site.name) {
                return Err(err(format!("the name `{}` is already used by another file", site.name)));
            }
            sites.insert(site.name.clone(), Arc::new(Site::new(site)));
        }
        Ok(Self { sites })
    }

    /// Loads every `*.toml` file of a folder.
    pub fn load_dir(dir: &Path, ctx: &Context) -> Result<Self, SiteError> {
        let files = super::files::toml_files(dir).map_err(|(file, e)| SiteError {
            file,
            message: e.to_string(),
        })?;
        Self::from_files(files, ctx)
    }

    /// A site by name.
    pub fn get(&self, name: &str) -> Option<&Arc<Site>> {
        self.sites.get(name)
    }

    /// Every site, by name.
    pub fn iter(&self) -> impl Iterator<Item = &Arc<Site>> {
        self.sites.values()
    }
}

/// Why a site file's values were refused: a key out of its range, or a class, signage or road
/// the advisory refuses (as it would a request's).
#[derive(Debug, thiserror::Error)]
enum Invalid {
    #[error(transparent)]
    Key(#[from] FieldError),
    #[error(transparent)]
    Advisory(#[from] ApiError),
}

/// The checks of a site file that its types do not make, naming the key.
fn validate(site: &SiteFile, ctx: &Context) -> Result<(), Invalid> {
    if !super::files::is_config_name(&site.name) {
        return Err(FieldError::new(
            "name",
            format!("`{}` is not a site name", site.name),
            Some(super::files::NAME_ALLOWED.into()),
        )
        .into());
    }
    let within = |key: &str, v: f64, lo: f64, hi: f64, hi_open: bool| {
        let ok = v.is_finite() && v >= lo && if hi_open { v < hi } else { v <= hi };
        if ok {
            Ok(())
        } else {
            Err(FieldError::range(
                key,
                v,
                format!("[{lo}, {hi}{}", if hi_open { ")" } else { "]" }),
            ))
        }
    };
    within("deck_bearing_deg", site.deck_bearing_deg, 0.0, 360.0, true)?;
    within("mean_to_gust_factor", site.mean_to_gust_factor, 1.0, 3.0, false)?;
    within("hysteresis.hold_s", site.hysteresis.hold_s, 0.0, 86_400.0, false)?;
    within("hysteresis.margin_ms", site.hysteresis.margin_ms, 0.0, 20.0, false)?;
    within(
        "hysteresis.stale_after_s",
        site.hysteresis.stale_after_s,
        1.0,
        86_400.0,
        false,
    )?;
    let sectors = 90.0 / site.direction_sector_deg;
    if !(sectors.is_finite() && (sectors - sectors.round()).abs() < 1e-9 && (1.0..=9.0).contains(&sectors.round())) {
        return Err(FieldError::range(
            "direction_sector_deg",
            site.direction_sector_deg,
            "a divisor of 90° into 1 to 9 sectors (90, 45, 30, 22.5, 18, 15, …, 10)".into(),
        )
        .into());
    }
    let ladder = &site.gust_ladder_ms;
    if ladder.is_empty() || ladder.len() > 20 {
        return Err(FieldError::range("gust_ladder_ms", ladder.len() as f64, "1 to 20 band tops".into()).into());
    }
    for (i, top) in ladder.iter().enumerate() {
        let key = format!("gust_ladder_ms[{i}]");
        within(&key, *top, 0.1, 80.0, false)?;
        if i > 0 && *top <= ladder[i - 1] {
            return Err(FieldError::new(
                key,
                format!("{top} is not above the band below"),
                Some("ascending tops".into()),
            )
            .into());
        }
    }
    if site.vehicle_classes.is_empty() || site.vehicle_classes.len() > 10 {
        return Err(FieldError::range(
            "vehicle_classes",
            site.vehicle_classes.len() as f64,
            "1 to 10 classes".into(),
        )
        .into());
    }
    // The rest (classes, signage, road) as the advisory checks it.
    table::plan(site, 90.0, ctx)?;
    Ok(())
}

/// The worst-case work (integration steps) of computing a site's table: one advisory per
/// sector edge.
pub fn table_work(site: &SiteFile, ctx: &Context) -> f64 {
    use crate::api::ops::Plan;
    let edges = (90.0 / site.direction_sector_deg).round() + 1.0;
    table::plan(site, 90.0, ctx).map_or(0.0, |p| p.work().steps * edges)
}

/// A site as `GET /sites` lists it.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SiteInfo {
    /// The site's file, as loaded.
    pub site: SiteFile,
    /// Whether its restriction table is computed (the first call computes it).
    pub table_ready: bool,
}

/// `GET /sites`.
pub fn list(sites: &Sites) -> Vec<SiteInfo> {
    sites
        .iter()
        .map(|s| SiteInfo {
            site: s.file.clone(),
            table_ready: s.is_warm(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The example site's file with one line replaced.
    fn example_with(line: &str, replacement: &str) -> Result<Sites, SiteError> {
        let text = EMBEDDED_FILES[0].1;
        assert!(text.contains(line), "{line}");
        let edited = text.replacen(line, replacement, 1);
        Sites::from_files([("edited.toml".to_string(), edited)], &Context::default())
    }

    #[test]
    fn a_site_file_out_of_range_is_refused_naming_its_file_and_key() {
        for (line, replacement, names) in [
            (
                "deck_bearing_deg = 60.0",
                "deck_bearing_deg = 400.0",
                &["deck_bearing_deg", "[0, 360)"][..],
            ),
            (
                "direction_sector_deg = 30.0",
                "direction_sector_deg = 7.0",
                &["direction_sector_deg"],
            ),
            (
                "gust_ladder_ms = [10.0, 15.0, 20.0, 25.0, 30.0]",
                "gust_ladder_ms = [10.0, 25.0, 20.0]",
                &["gust_ladder_ms[2]", "ascending"],
            ),
            (
                "name = \"example-bridge\"",
                "name = \"Example Bridge\"",
                &["name", "lower case"],
            ),
            ("hold_s = 1200.0", "hold_s = -1.0", &["hysteresis.hold_s"]),
            (
                "preset = \"xu-guo-truck\"",
                "preset = \"no-such-lorry\"",
                &["preset", "no-such-lorry"],
            ),
        ] {
            let e = example_with(line, replacement).unwrap_err().to_string();
            assert!(e.starts_with("edited.toml: "), "{e}");
            for name in names {
                assert!(e.contains(name), "{replacement}: {e}");
            }
        }
        assert!(example_with("deck_bearing_deg = 60.0", "deck_bearing_deg = 359.0").is_ok());
    }

    #[test]
    fn calls_that_find_the_table_cold_together_compute_it_once() {
        let ctx = Context::default();
        let sites = Sites::embedded(&ctx).unwrap();
        let site = sites.iter().next().unwrap().clone();
        let start = std::sync::Barrier::new(4);
        let tables: Vec<Arc<SiteTable>> = std::thread::scope(|s| {
            let calls: Vec<_> = (0..4)
                .map(|_| {
                    s.spawn(|| {
                        start.wait();
                        site.table(&ctx).unwrap()
                    })
                })
                .collect();
            calls.into_iter().map(|c| c.join().unwrap()).collect()
        });
        assert_eq!(site.computed.load(std::sync::atomic::Ordering::SeqCst), 1);
        assert!(tables.iter().all(|t| Arc::ptr_eq(t, &tables[0])));
        assert!(site.is_warm());
    }
}
