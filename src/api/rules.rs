//! The rules of the request fields, stated once (issue 12): each numeric field's range, unit
//! and default, and each list's length. Validation checks values against them
//! ([`Rule::check`], [`Count::check`]); the OpenAPI document is stamped with them ([`stamp`]),
//! from the running configuration where a bound is a configurable limit, so that the document
//! `/openapi.json` serves says what this service accepts; the committed `openapi/openapi.json`
//! is the same stamped with the default limits. Defaults are the model's own `Default`s.
//!
//! A rule that spans fields is stated in the schema where JSON Schema can say it
//! ([`cross_field`]: a coefficient exactly with class `custom`, a rise time exactly with a rising
//! gust, bisection only on a smooth road, a gust reading within 80 m/s in its unit); the
//! request is shaped so that no other is needed (a grid is a bottom, a step and a count, or a
//! bottom and a span). What remains is the cost budget, one documented refusal.

use serde_json::{Map, Value, json};

use super::FieldError;
use super::resolve::Limits;
use crate::model::accident::{Criteria, SpeedGrid};
use crate::model::aero::Aero;
use crate::model::crossing::Sampling;
use crate::model::integrator::WilsonSettings;
use crate::model::risk::GustGrid;
use crate::model::road::RoadSpec;
use crate::model::simulate::DEFAULT_RUN_IN_M;

/// An upper bound: a number, or a configurable limit.
#[derive(Debug, Clone, Copy)]
pub enum Max {
    Fixed(f64),
    Limit(fn(&Limits) -> f64),
}

impl Max {
    fn value(self, limits: &Limits) -> f64 {
        match self {
            Max::Fixed(v) => v,
            Max::Limit(f) => f(limits),
        }
    }
}

/// A numeric field's rule.
#[derive(Debug, Clone, Copy)]
pub struct Rule {
    /// The field as errors name it (dotted from the request's root).
    pub field: &'static str,
    /// Where the document states it: (schema, property), or (schema, "") for a schema of its own.
    pub at: &'static [(&'static str, &'static str)],
    pub min: f64,
    /// Whether `min` itself is refused.
    pub min_exclusive: bool,
    pub max: Max,
    pub unit: &'static str,
    /// A count: whole numbers only.
    pub integer: bool,
    /// The default when the field is left out (the model's own), if it has one.
    pub default: Option<fn() -> f64>,
}

impl Rule {
    /// The allowed range as errors state it, e.g. `(0, 10] s`.
    pub fn allowed(&self, limits: &Limits) -> String {
        let open = if self.min_exclusive { "(" } else { "[" };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{open}{}, {}]{unit}", self.min, self.max.value(limits))
    }

    /// `value` if it is finite and within the rule, else the error naming `self.field`.
    pub fn check(&self, value: f64, limits: &Limits) -> Result<f64, FieldError> {
        self.check_as(self.field, value, limits)
    }

    /// As [`Rule::check`], naming `field` (an item of a list, or the field under another name).
    pub fn check_as(&self, field: &str, value: f64, limits: &Limits) -> Result<f64, FieldError> {
        let above = if self.min_exclusive {
            value > self.min
        } else {
            value >= self.min
        };
        if value.is_finite() && above && value <= self.max.value(limits) {
            Ok(value)
        } else {
            Err(FieldError::range(field, value, self.allowed(limits)))
        }
    }

    /// The upper bound in force.
    pub fn max_value(&self, limits: &Limits) -> f64 {
        self.max.value(limits)
    }

    /// The value given, or the default, checked.
    /// A field without a default must be given.
    pub fn resolve(&self, value: Option<f64>, limits: &Limits) -> Result<f64, FieldError> {
        self.resolve_as(self.field, value, limits)
    }

    /// As [`Rule::resolve`], naming `field` (the field under another block's name).
    pub fn resolve_as(&self, field: &str, value: Option<f64>, limits: &Limits) -> Result<f64, FieldError> {
        match value.or_else(|| self.default.map(|d| d())) {
            Some(v) => self.check_as(field, v, limits),
            None => Err(FieldError::new(field, "is required", Some(self.allowed(limits)))),
        }
    }

    /// A count given, or the default, checked.
    pub fn resolve_count(&self, value: Option<usize>, limits: &Limits) -> Result<usize, FieldError> {
        self.resolve(value.map(|v| v as f64), limits).map(|v| v as usize)
    }
}

/// A list's length rule.
#[derive(Debug, Clone, Copy)]
pub struct Count {
    pub field: &'static str,
    pub at: &'static [(&'static str, &'static str)],
    pub min: usize,
    /// `None`: no bound of its own (a product of lists is bounded by the cost budget).
    pub max: Option<Max>,
}

impl Count {
    /// `n` if within the rule, else the error naming the list.
    pub fn check(&self, n: usize, limits: &Limits) -> Result<usize, FieldError> {
        let max = self.max.map(|m| m.value(limits));
        if n >= self.min && max.is_none_or(|m| n as f64 <= m) {
            return Ok(n);
        }
        let allowed = match max {
            Some(m) => format!("{} to {m} items", self.min),
            None => format!("at least {} item", self.min),
        };
        Err(FieldError::range(self.field, n as f64, allowed))
    }
}

macro_rules! rule {
    ($name:ident, $field:literal, [$(($s:literal, $p:literal)),+], $min:expr, $max:expr, $unit:literal $(, default = $default:expr)? $(, [$($flag:ident)*])?) => {
        #[doc = concat!("The rule of `", $field, "`.")]
        pub const $name: Rule = Rule {
            field: $field,
            at: &[$(($s, $p)),+],
            min: $min,
            min_exclusive: rule!(@excl $($($flag)*)?),
            max: $max,
            unit: $unit,
            integer: rule!(@int $($($flag)*)?),
            default: rule!(@default $($default)?),
        };
    };
    (@excl exclusive $($rest:ident)*) => { true };
    (@excl $first:ident $($rest:ident)*) => { rule!(@excl $($rest)*) };
    (@excl) => { false };
    (@int integer $($rest:ident)*) => { true };
    (@int $first:ident $($rest:ident)*) => { rule!(@int $($rest)*) };
    (@int) => { false };
    (@default $d:expr) => { Some($d) };
    (@default) => { None };
}

const fn fixed(v: f64) -> Max {
    Max::Fixed(v)
}

// The gust and vehicle speeds.
rule!(
    GUST_SPEED_MS,
    "gust_speed_ms",
    [
        ("SimulateRequest", "gust_speed_ms"),
        ("AccidentSpeedRequest", "gust_speed_ms"),
        ("AccidentProbabilityRequest", "gust_speed_ms"),
        ("CrossingProbabilityRequest", "gust_speed_ms"),
        ("GustSpeed", "")
    ],
    0.0,
    fixed(80.0),
    "m/s"
);
rule!(
    VEHICLE_SPEED_KMH,
    "vehicle_speed_kmh",
    [("SimulateRequest", "vehicle_speed_kmh"), ("VehicleSpeed", "")],
    0.1,
    fixed(300.0),
    "km/h"
);
// A site's wind readings (issue 14): a gust or a mean speed, and where the wind blows from.
rule!(
    READING_SPEED_MS,
    "readings[].gust_ms",
    [("ReadingBlock", "gust_ms"), ("ReadingBlock", "mean_ms")],
    0.0,
    fixed(100.0),
    "m/s"
);
rule!(
    DIRECTION_FROM_DEG,
    "readings[].direction_from_deg",
    [
        ("ReadingBlock", "direction_from_deg"),
        ("ClimateSector", "direction_from_deg")
    ],
    0.0,
    fixed(360.0),
    "degrees from north"
);
// A site's wind climate (issue 14): per direction sector, its share of the hours and the Weibull
// distribution of its hourly mean.
rule!(
    CLIMATE_SHARE,
    "sectors[].share",
    [("ClimateSector", "share")],
    0.0,
    fixed(1.0),
    "",
    [exclusive]
);
rule!(
    WEIBULL_K,
    "sectors[].weibull_k",
    [("ClimateSector", "weibull_k")],
    0.5,
    fixed(10.0),
    ""
);
rule!(
    WEIBULL_C_MS,
    "sectors[].weibull_c_ms",
    [("ClimateSector", "weibull_c_ms")],
    0.0,
    fixed(50.0),
    "m/s",
    [exclusive]
);
// The most a gust reading of an advisory can be in any unit (80 m/s is 288 km/h); the reading
// is checked against 80 m/s in its own unit where the unit is known.
rule!(
    GUST_READING,
    "gust_speed",
    [("SpeedLimitsRequest", "gust_speed"), ("GustReading", "")],
    0.0,
    fixed(300.0),
    ""
);

// The vehicle.
rule!(
    SUSPENSION_SCALE,
    "vehicle.suspension_scale",
    [
        ("VehicleBlock", "suspension_scale"),
        ("VehicleClassBlock", "suspension_scale"),
        ("SuspensionScale", "")
    ],
    0.01,
    fixed(1000.0),
    ""
);
rule!(
    DAMPING_SCALE,
    "vehicle.damping_scale",
    [
        ("VehicleBlock", "damping_scale"),
        ("VehicleClassBlock", "damping_scale")
    ],
    0.0,
    fixed(1000.0),
    ""
);

// The road (SPEC §6).
rule!(
    ROUGHNESS_COEFFICIENT,
    "road.roughness_coefficient_m3",
    [("RoadBlock", "roughness_coefficient_m3")],
    0.0,
    fixed(0.01),
    "m³"
);
// Seeds up to 2^53 − 1, the largest whole number every JSON client (JavaScript's included)
// holds exactly.
rule!(
    ROAD_SEED,
    "road.seed",
    [("RoadBlock", "seed")],
    0.0,
    fixed(9_007_199_254_740_991.0),
    "",
    default = || RoadSpec::default().seed as f64,
    [integer]
);
rule!(
    ROAD_POINTS,
    "road.points",
    [("RoadBlock", "points")],
    16.0,
    Max::Limit(|l| l.max_road_points as f64),
    "",
    default = || RoadSpec::default().points as f64,
    [integer]
);
rule!(
    ROAD_LENGTH_M,
    "road.length_m",
    [("RoadBlock", "length_m")],
    10.0,
    fixed(100_000.0),
    "m",
    default = || RoadSpec::default().length_m
);
rule!(
    ROAD_START_M,
    "road.start_m",
    [("RoadBlock", "start_m")],
    -100_000.0,
    fixed(100_000.0),
    "m",
    default = || RoadSpec::default().start_m
);
rule!(
    RUN_IN_M,
    "road.run_in_m",
    [("RoadBlock", "run_in_m")],
    1.0,
    fixed(10_000.0),
    "m",
    default = || DEFAULT_RUN_IN_M
);

// The wind (SPEC §5).
rule!(
    AIR_DENSITY,
    "aero.air_density_kgm3",
    [("AeroBlock", "air_density_kgm3")],
    0.5,
    fixed(1.5),
    "kg/m³",
    default = || Aero::default().air_density_kgm3
);
rule!(
    GUST_DIRECTION_DEG,
    "gust.direction_deg",
    [
        ("GustBlock", "direction_deg"),
        ("SpeedLimitsRequest", "gust_direction_deg")
    ],
    -360.0,
    fixed(360.0),
    "°",
    default = || 90.0
);
rule!(
    RISE_TIME_S,
    "gust.rise_time_s",
    [("GustBlock", "rise_time_s"), ("SpeedLimitsRequest", "gust_rise_time_s")],
    0.0,
    fixed(10.0),
    "s",
    [exclusive]
);

// The accident criteria (SPEC §1).
rule!(
    WINDOW_S,
    "criteria.window_s",
    [("CriteriaBlock", "window_s")],
    0.0,
    Max::Limit(|l| l.max_window_s),
    "s",
    default = || Criteria::default().window_s,
    [exclusive]
);
rule!(
    OVERTURNING_KN,
    "criteria.overturning_kn",
    [("CriteriaBlock", "overturning_kn")],
    -1000.0,
    fixed(1000.0),
    "kN",
    default = || Criteria::default().overturning_kn
);
rule!(
    MIN_LIFT_S,
    "criteria.min_lift_s",
    [("CriteriaBlock", "min_lift_s")],
    0.0,
    fixed(10.0),
    "s",
    default = || Criteria::default().min_lift_s
);
rule!(
    SIDESLIP_M,
    "criteria.sideslip_m",
    [("CriteriaBlock", "sideslip_m")],
    0.0,
    fixed(100.0),
    "m",
    default = || Criteria::default().sideslip_m,
    [exclusive]
);
rule!(
    ROTATION_RAD,
    "criteria.rotation_rad",
    [("CriteriaBlock", "rotation_rad")],
    0.0,
    fixed(std::f64::consts::PI),
    "rad",
    default = || Criteria::default().rotation_rad,
    [exclusive]
);

// The search grid (SPEC §1).
rule!(
    MIN_SPEED_KMH,
    "search.min_speed_kmh",
    [("SearchBlock", "min_speed_kmh"), ("SpeedGridBlock", "min_speed_kmh")],
    0.1,
    fixed(300.0),
    "km/h",
    default = || SpeedGrid::default().min_speed_kmh
);
rule!(
    GRID_SPEEDS,
    "search.count",
    [("SearchBlock", "count"), ("SpeedGridBlock", "count")],
    1.0,
    Max::Limit(|l| l.max_grid_points as f64),
    "",
    [integer]
);
rule!(
    STEP_KMH,
    "search.step_kmh",
    [("SearchBlock", "step_kmh"), ("SpeedGridBlock", "step_kmh")],
    0.01,
    fixed(300.0),
    "km/h",
    default = || SpeedGrid::default().step_kmh
);

// A coefficient table's values: about ten times the largest of Coleman & Baker's (CR reaches 8.3 at
// 90°), so that any real vehicle's curves fit and no load is absurd.
rule!(
    TABLE_COEFFICIENT,
    "aero.coefficients.rows",
    [
        ("CoefficientRow", "side"),
        ("CoefficientRow", "lift"),
        ("CoefficientRow", "roll"),
        ("CoefficientRow", "pitch"),
        ("CoefficientRow", "yaw")
    ],
    -100.0,
    fixed(100.0),
    ""
);

// The integrator (SPEC §7).
rule!(
    DT_S,
    "solver.dt_s",
    [("SolverBlock", "dt_s")],
    1e-5,
    fixed(0.05),
    "s",
    default = || WilsonSettings::default().dt_s
);
rule!(
    THETA,
    "solver.theta",
    [("SolverBlock", "theta")],
    1.37,
    fixed(3.0),
    "",
    default = || WilsonSettings::default().theta
);
rule!(
    TOLERANCE_N,
    "solver.tolerance_n",
    [("SolverBlock", "tolerance_n")],
    1e-9,
    fixed(1e3),
    "N",
    default = || WilsonSettings::default().tolerance
);
rule!(
    MAX_ITERATIONS,
    "solver.max_iterations",
    [("SolverBlock", "max_iterations")],
    1.0,
    fixed(1000.0),
    "",
    default = || WilsonSettings::default().max_iterations as f64,
    [integer]
);

// What a simulation returns.
rule!(
    DECIMATION,
    "output.decimation",
    [("OutputBlock", "decimation")],
    1.0,
    fixed(100_000.0),
    "",
    default = || 1.0,
    [integer]
);

// Road uncertainty and the characteristic wind.
rule!(
    SEEDS,
    "seeds",
    [("AccidentProbabilityRequest", "seeds")],
    1.0,
    Max::Limit(|l| l.max_seeds as f64),
    "",
    default = || 20.0,
    [integer]
);
rule!(QUANTILE, "quantiles", [("Share", "")], 0.0, fixed(1.0), "", [exclusive]);
rule!(
    GUSTS_MIN_MS,
    "gusts.min_ms",
    [("GustGridBlock", "min_ms")],
    0.0,
    fixed(80.0),
    "m/s",
    default = || GustGrid::default().min_ms
);
rule!(
    GUSTS_SPAN_MS,
    "gusts.span_ms",
    [("GustGridBlock", "span_ms")],
    0.0,
    fixed(80.0),
    "m/s",
    default = || GustGrid::default().max_ms - GustGrid::default().min_ms
);
rule!(
    GUSTS_RESOLUTION_MS,
    "gusts.resolution_ms",
    [("GustGridBlock", "resolution_ms")],
    0.01,
    fixed(80.0),
    "m/s",
    default = || GustGrid::default().resolution_ms
);
rule!(
    GUSTS_COARSE_STEP_MS,
    "gusts.coarse_step_ms",
    [("GustGridBlock", "coarse_step_ms")],
    0.01,
    fixed(80.0),
    "m/s",
    default = || GustGrid::default().coarse_step_ms
);

// The advisory's margins, sampling and signs.
rule!(
    GUST_FACTOR,
    "margin.gust_factor",
    [("MarginBlock", "gust_factor")],
    1.0,
    fixed(3.0),
    "",
    default = || 1.0
);
rule!(
    SPEED_MARGIN_KMH,
    "margin.speed_margin_kmh",
    [("MarginBlock", "speed_margin_kmh")],
    0.0,
    fixed(100.0),
    "km/h",
    default = || 0.0
);
rule!(
    ACCEPTABLE_PROBABILITY,
    "margin.acceptable_probability",
    [
        ("MarginBlock", "acceptable_probability"),
        ("CrossingProbabilityRequest", "acceptable_probability")
    ],
    1e-4,
    fixed(0.5),
    "",
    default = || Sampling::default().acceptable_probability
);
rule!(
    ENTRY_SPACING_S,
    "sampling.entry_spacing_s",
    [("SamplingBlock", "entry_spacing_s")],
    0.5,
    fixed(60.0),
    "s",
    default = || Sampling::default().entry_spacing_s
);
rule!(
    ENTRIES_PER_ROAD,
    "sampling.entries_per_road",
    [("SamplingBlock", "entries_per_road")],
    1.0,
    fixed(10_000.0),
    "",
    default = || Sampling::default().entries_per_road as f64,
    [integer]
);
rule!(
    MAX_ENTRIES,
    "sampling.max_entries",
    [("SamplingBlock", "max_entries")],
    1.0,
    Max::Limit(|l| l.max_entries_per_speed as f64),
    "",
    default = || Sampling::default().max_entries as f64,
    [integer]
);
rule!(
    SIGN_STEP,
    "signage.step",
    [("SignageBlock", "step")],
    0.0,
    fixed(50.0),
    "",
    [exclusive]
);
rule!(
    SIGN_MAX,
    "signage.max",
    [("SignageBlock", "max")],
    0.0,
    fixed(200.0),
    "",
    [exclusive]
);

/// Every numeric rule, for the document.
pub const RULES: &[Rule] = &[
    GUST_SPEED_MS,
    READING_SPEED_MS,
    DIRECTION_FROM_DEG,
    CLIMATE_SHARE,
    WEIBULL_K,
    WEIBULL_C_MS,
    VEHICLE_SPEED_KMH,
    GUST_READING,
    SUSPENSION_SCALE,
    DAMPING_SCALE,
    ROUGHNESS_COEFFICIENT,
    ROAD_SEED,
    ROAD_POINTS,
    ROAD_LENGTH_M,
    ROAD_START_M,
    RUN_IN_M,
    AIR_DENSITY,
    TABLE_COEFFICIENT,
    GUST_DIRECTION_DEG,
    RISE_TIME_S,
    WINDOW_S,
    OVERTURNING_KN,
    MIN_LIFT_S,
    SIDESLIP_M,
    ROTATION_RAD,
    MIN_SPEED_KMH,
    STEP_KMH,
    GRID_SPEEDS,
    DT_S,
    THETA,
    TOLERANCE_N,
    MAX_ITERATIONS,
    DECIMATION,
    SEEDS,
    QUANTILE,
    GUSTS_MIN_MS,
    GUSTS_SPAN_MS,
    GUSTS_RESOLUTION_MS,
    GUSTS_COARSE_STEP_MS,
    GUST_FACTOR,
    SPEED_MARGIN_KMH,
    ACCEPTABLE_PROBABILITY,
    ENTRY_SPACING_S,
    ENTRIES_PER_ROAD,
    MAX_ENTRIES,
    SIGN_STEP,
    SIGN_MAX,
];

/// `gust_speeds_ms` of a sweep.
pub const GUST_SPEEDS: Count = Count {
    field: "gust_speeds_ms",
    at: &[("SweepRequest", "gust_speeds_ms")],
    min: 1,
    max: None,
};
/// `road_classes` of a sweep.
pub const ROAD_CLASSES: Count = Count {
    field: "road_classes",
    at: &[("SweepRequest", "road_classes")],
    min: 1,
    max: None,
};
/// `suspension_scales` of a sweep.
pub const SUSPENSION_SCALES: Count = Count {
    field: "suspension_scales",
    at: &[("SweepRequest", "suspension_scales")],
    min: 1,
    max: None,
};
/// `quantiles` of a Monte Carlo.
pub const QUANTILES: Count = Count {
    field: "quantiles",
    at: &[("AccidentProbabilityRequest", "quantiles")],
    min: 1,
    max: Some(Max::Fixed(100.0)),
};
/// `vehicle_speeds_kmh` of a characteristic wind curve.
pub const VEHICLE_SPEEDS: Count = Count {
    field: "vehicle_speeds_kmh",
    at: &[("CharacteristicWindRequest", "vehicle_speeds_kmh")],
    min: 1,
    max: Some(Max::Limit(|l| l.max_grid_points as f64)),
};
/// `gust_ladder` of an advisory.
pub const GUST_LADDER: Count = Count {
    field: "gust_ladder",
    at: &[("SpeedLimitsRequest", "gust_ladder")],
    min: 1,
    max: Some(Max::Fixed(50.0)),
};
/// `vehicle_classes` of an advisory.
pub const VEHICLE_CLASSES: Count = Count {
    field: "vehicle_classes",
    at: &[("SpeedLimitsRequest", "vehicle_classes")],
    min: 1,
    max: Some(Max::Fixed(20.0)),
};

/// The rows of a coefficient table.
pub const TABLE_ROWS: Count = Count {
    field: "aero.coefficients.rows",
    at: &[("CoefficientRows", "rows")],
    min: 2,
    max: Some(Max::Limit(|l| l.max_table_rows as f64)),
};

/// The readings of a site request (a replay needs at least one).
pub const READINGS: Count = Count {
    field: "readings",
    at: &[("PostingsRequest", "readings")],
    min: 0,
    max: Some(Max::Limit(|l| l.max_readings_per_request as f64)),
};
/// The readings of a replay given as JSON.
pub const REPLAY_READINGS: Count = Count {
    field: "readings",
    at: &[("ReplayRequest", "readings")],
    min: 1,
    max: Some(Max::Limit(|l| l.max_readings_per_request as f64)),
};

/// The direction sectors of a wind climate.
pub const CLIMATE_SECTORS: Count = Count {
    field: "sectors",
    at: &[("ClimateRequest", "sectors")],
    min: 1,
    max: Some(Max::Fixed(36.0)),
};

/// Every list rule, for the document.
pub const COUNTS: &[Count] = &[
    TABLE_ROWS,
    GUST_SPEEDS,
    ROAD_CLASSES,
    SUSPENSION_SCALES,
    QUANTILES,
    VEHICLE_SPEEDS,
    GUST_LADDER,
    VEHICLE_CLASSES,
    READINGS,
    REPLAY_READINGS,
    CLIMATE_SECTORS,
];

/// The schema object of `(schema, property)` in an OpenAPI document (`property` empty: the
/// schema itself).
fn target<'a>(doc: &'a mut Value, schema: &str, property: &str) -> Option<&'a mut Map<String, Value>> {
    let s = doc.pointer_mut(&format!("/components/schemas/{schema}"))?;
    let s = if property.is_empty() {
        s
    } else {
        s.get_mut("properties")?.get_mut(property)?
    };
    s.as_object_mut()
}

/// The longest vehicle class name of an advisory (characters).
pub const CLASS_NAME_MAX_CHARS: usize = 100;

/// Writes every rule's bounds, and every field's default, into `doc` (an OpenAPI document as
/// JSON) for `limits`, and the fleet's class names (`presets`) as the values a preset may take.
/// Returns the places that were not found (none, for this crate's document).
pub fn stamp(doc: &mut Value, limits: &Limits, presets: &[&str]) -> Vec<String> {
    let mut missing = Vec::new();
    let mut names: Vec<Value> = presets.iter().map(|p| json!(p)).collect();
    names.push(Value::Null);
    for schema in ["VehicleBlock", "VehicleClassBlock"] {
        match target(doc, schema, "preset") {
            Some(t) => {
                t.insert("enum".into(), Value::Array(names.clone()));
            }
            None => missing.push(format!("{schema}.preset")),
        }
    }
    match target(doc, "ReadingBlock", "time") {
        Some(t) => {
            t.insert("pattern".into(), json!(READING_TIME_PATTERN));
        }
        None => missing.push("ReadingBlock.time".into()),
    }
    match target(doc, "PostingsRequest", "as_of") {
        Some(t) => {
            t.insert("pattern".into(), json!(READING_TIME_PATTERN));
        }
        None => missing.push("PostingsRequest.as_of".into()),
    }
    match target(doc, "PostingsRequest", "state") {
        Some(t) => {
            let prefix = crate::api::sites::STATE_PREFIX.replace('.', "\\.");
            t.insert("pattern".into(), json!(format!("^{prefix}(?:[0-9a-f]{{2}})*$")));
            t.insert("maxLength".into(), json!(crate::api::sites::STATE_MAX_CHARS));
        }
        None => missing.push("PostingsRequest.state".into()),
    }
    match target(doc, "VehicleClassBlock", "name") {
        Some(t) => {
            t.insert("minLength".into(), json!(1));
            t.insert("maxLength".into(), json!(CLASS_NAME_MAX_CHARS));
        }
        None => missing.push("VehicleClassBlock.name".into()),
    }
    match target(doc, "SpeedLimitsRequest", "gust_ladder") {
        Some(t) => {
            t.insert("uniqueItems".into(), json!(true));
        }
        None => missing.push("SpeedLimitsRequest.gust_ladder".into()),
    }
    for r in RULES {
        for (schema, property) in r.at {
            let Some(t) = target(doc, schema, property) else {
                missing.push(format!("{schema}.{property}"));
                continue;
            };
            for key in ["minimum", "exclusiveMinimum", "maximum", "default"] {
                t.remove(key);
            }
            t.insert(
                if r.min_exclusive { "exclusiveMinimum" } else { "minimum" }.into(),
                number(r.min, r.integer),
            );
            t.insert("maximum".into(), number(r.max.value(limits), r.integer));
            if let Some(d) = r.default {
                t.insert("default".into(), number(d(), r.integer));
            }
        }
    }
    cross_field(doc);
    for c in COUNTS {
        for (schema, property) in c.at {
            let Some(t) = target(doc, schema, property) else {
                missing.push(format!("{schema}.{property}"));
                continue;
            };
            t.insert("minItems".into(), json!(c.min));
            match c.max {
                Some(m) => {
                    t.insert("maxItems".into(), json!(m.value(limits) as u64));
                }
                None => {
                    t.remove("maxItems");
                }
            }
        }
    }
    missing
}

/// The rules that span fields and that JSON Schema can state, written into the document's
/// request schemas: a road's coefficient exactly with class `custom`, a gust's rise time
/// exactly with a rising shape, an advisory's gust now or its ladder (one of the two).
fn cross_field(doc: &mut Value) {
    // A field is given when it is present and not null (serde reads a null as left out).
    let given = |field: &str| json!({"required": [field], "properties": {field: {"not": {"type": "null"}}}});
    let is = |field: &str, values: &[&str]| json!({"required": [field], "properties": {field: {"enum": values}}});
    // Exactly both or neither: `when` holds and `then` is given, or neither holds.
    let together = |when: Value, then: Value| {
        json!({"oneOf": [
            {"allOf": [when.clone(), then.clone()]},
            {"not": {"anyOf": [when, then]}}
        ]})
    };
    let road = together(is("class", &["custom"]), given("roughness_coefficient_m3"));
    let gust = together(is("shape", &["ramp", "one_minus_cos"]), given("rise_time_s"));
    let advisory_gust = together(is("gust_shape", &["ramp", "one_minus_cos"]), given("gust_rise_time_s"));
    let reading = json!({"oneOf": [given("gust_speed"), given("gust_ladder")]});
    let mut add = |schema: &str, rule: Value| {
        if let Some(t) = target(doc, schema, "") {
            let all = t.entry("allOf").or_insert_with(|| json!([]));
            if let Some(a) = all.as_array_mut() {
                a.push(rule);
            }
        }
    };
    // A road's coefficient exactly with class `custom` (the rule inside the block: code
    // generators cannot merge a rule on a property with the property's own schema) ...
    add("RoadBlock", road);
    // ... and in a sweep whose `road_classes` are given, a coefficient exactly when one of them
    // is `custom`.
    let custom_row = json!({"required": ["road_classes"], "properties": {"road_classes": {"type": "array", "contains": {"const": "custom"}}}});
    let coefficient = json!({"required": ["road"], "properties": {"road": given("roughness_coefficient_m3")}});
    add(
        "SweepRequest",
        json!({"oneOf": [
            {"allOf": [given("road_classes"), together(custom_row.clone(), coefficient)]},
            {"not": given("road_classes")}
        ]}),
    );
    // Bisection only on a smooth road (`ops::check_bisect`): the road's class left out or
    // `none`, or `custom` with a zero coefficient; in a sweep, every row's class.
    let bisect = json!({"required": ["search"], "properties": {"search": is("method", &["bisect"])}});
    let zero = json!({"properties": {"roughness_coefficient_m3": {"const": 0}}});
    let smooth_block = json!({"anyOf": [
        {"not": given("class")},
        is("class", &["none"]),
        {"allOf": [is("class", &["custom"]), zero.clone()]}
    ]});
    let smooth = json!({"properties": {"road": smooth_block}});
    let smooth_rows = json!({"anyOf": [
        {"allOf": [{"not": given("road_classes")}, smooth.clone()]},
        {"allOf": [
            given("road_classes"),
            {"properties": {"road_classes": {"items": {"enum": ["none", "custom"]}}}},
            {"anyOf": [{"not": custom_row.clone()}, {"properties": {"road": zero}}]}
        ]}
    ]});
    for schema in [
        "AccidentSpeedRequest",
        "AccidentProbabilityRequest",
        "SpeedLimitsRequest",
    ] {
        add(schema, json!({"anyOf": [{"not": bisect.clone()}, smooth.clone()]}));
    }
    add("SweepRequest", json!({"anyOf": [{"not": bisect}, smooth_rows]}));
    add("GustBlock", gust);
    add("SpeedLimitsRequest", gust_in_its_unit());
    add("SpeedLimitsRequest", advisory_gust);
    add("SpeedLimitsRequest", reading);
    add("ReadingBlock", json!({"oneOf": [given("gust_ms"), given("mean_ms")]}));
}

/// The times a reading may carry: RFC 3339 with a date that exists (February 29 only in leap
/// years), ASCII digits only, as `api::sites::parse_time` reads them.
pub const READING_TIME_PATTERN: &str = concat!(
    "^(?:",
    "[0-9]{4}-(?:0[1-9]|1[0-2])-(?:0[1-9]|1[0-9]|2[0-8])",
    "|[0-9]{4}-(?:0[13-9]|1[0-2])-(?:29|30)",
    "|[0-9]{4}-(?:0[13578]|1[02])-31",
    "|(?:[0-9]{2}(?:0[48]|[2468][048]|[13579][26])|(?:[02468][048]|[13579][26])00)-02-29",
    ")[Tt ](?:[01][0-9]|2[0-3]):[0-5][0-9]:(?:[0-5][0-9]|60)(?:\\.[0-9]{1,9})?",
    "(?:[Zz]|[+-](?:[01][0-9]|2[0-3]):[0-5][0-9])$"
);

/// An advisory's gust readings within [`GUST_SPEED_MS`]'s top in the request's unit (m/s when
/// `gust_unit` is left out).
fn gust_in_its_unit() -> Value {
    use crate::model::advisory::GustUnit;
    let top_ms = GUST_SPEED_MS.max_value(&Limits::default());
    let within = |unit: GustUnit| {
        let top = top_ms / unit.ms_per_unit();
        json!({"properties": {
            "gust_speed": {"maximum": top},
            "gust_ladder": {"items": {"maximum": top}}
        }})
    };
    let mut branches = vec![json!({"allOf": [
        {"not": {"required": ["gust_unit"], "properties": {"gust_unit": {"not": {"type": "null"}}}}},
        within(GustUnit::MetresPerSecond)
    ]})];
    for unit in [
        GustUnit::MetresPerSecond,
        GustUnit::KilometresPerHour,
        GustUnit::MilesPerHour,
        GustUnit::Knots,
    ] {
        branches.push(json!({"allOf": [
            {"required": ["gust_unit"], "properties": {"gust_unit": {"enum": [unit.symbol()]}}},
            within(unit)
        ]}));
    }
    json!({"anyOf": branches})
}

fn number(v: f64, integer: bool) -> Value {
    if integer { json!(v as u64) } else { json!(v) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_inclusive_or_exclusive_as_stated() {
        let l = Limits::default();
        assert_eq!(GUST_SPEED_MS.check(80.0, &l), Ok(80.0));
        assert!(GUST_SPEED_MS.check(80.000001, &l).is_err());
        assert!(GUST_SPEED_MS.check(f64::NAN, &l).is_err());
        assert!(RISE_TIME_S.check(0.0, &l).is_err(), "(0, 10]");
        assert_eq!(RISE_TIME_S.allowed(&l), "(0, 10] s");
        let e = WINDOW_S.check(11.0, &l).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.allowed.as_deref()),
            ("criteria.window_s", Some("(0, 10] s"))
        );
    }

    #[test]
    fn a_configured_limit_moves_the_bound() {
        let l = Limits {
            max_seeds: 7,
            ..Limits::default()
        };
        assert_eq!(SEEDS.check(7.0, &l), Ok(7.0));
        assert!(SEEDS.check(8.0, &l).is_err());
        assert_eq!(SEEDS.allowed(&l), "[1, 7]");
    }

    #[test]
    fn defaults_are_the_models_own() {
        let l = Limits::default();
        assert_eq!(DT_S.resolve(None, &l), Ok(WilsonSettings::default().dt_s));
        assert_eq!(WINDOW_S.resolve(None, &l), Ok(Criteria::default().window_s));
        assert_eq!(MIN_SPEED_KMH.resolve(None, &l), Ok(SpeedGrid::default().min_speed_kmh));
    }
}
