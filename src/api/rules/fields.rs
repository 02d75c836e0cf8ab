//! Every request field's rule outside the model blocks (those are in `model_fields`): its
//! range, unit and default, and every list's length; and the lists of all rules.

use super::*;

// Every numeric rule, each once, and `RULES`, the list of them all, these and those of
// `model_fields` (the test `every_rule_is_in_the_list` checks that none is defined and left
// out of the document).

// The gust and vehicle speeds.
/// The rule of `gust_speed_ms`.
pub const GUST_SPEED_MS: Rule = Rule {
    field: "gust_speed_ms",
    at: &[
        ("SimulateRequest", "gust_speed_ms"),
        ("AccidentSpeedRequest", "gust_speed_ms"),
        ("AccidentProbabilityRequest", "gust_speed_ms"),
        ("CrossingProbabilityRequest", "gust_speed_ms"),
        ("SpeedLimitsRequest", "gust_speed_ms"),
        ("GustSpeed", ""),
    ],
    min: 0.0,
    min_exclusive: false,
    max: fixed(80.0),
    unit: "m/s",
    integer: false,
    default: None,
};

/// The rule of `vehicle_speed_kmh`.
pub const VEHICLE_SPEED_KMH: Rule = Rule {
    field: "vehicle_speed_kmh",
    at: &[("SimulateRequest", "vehicle_speed_kmh"), ("VehicleSpeed", "")],
    min: 0.1,
    min_exclusive: false,
    max: fixed(300.0),
    unit: "km/h",
    integer: false,
    default: None,
};

// A site's wind readings: a gust or a mean speed, and where the wind blows from.
/// The rule of `readings[].gust_ms`.
pub const READING_SPEED_MS: Rule = Rule {
    field: "readings[].gust_ms",
    at: &[("ReadingBlock", "gust_ms"), ("ReadingBlock", "mean_ms")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(100.0),
    unit: "m/s",
    integer: false,
    default: None,
};

/// The rule of `readings[].direction_from_deg`.
pub const DIRECTION_FROM_DEG: Rule = Rule {
    field: "readings[].direction_from_deg",
    at: &[
        ("ReadingBlock", "direction_from_deg"),
        ("ClimateSector", "direction_from_deg"),
    ],
    min: 0.0,
    min_exclusive: false,
    max: fixed(360.0),
    unit: "degrees from north",
    integer: false,
    default: None,
};

// A site's wind climate: per direction sector, its share of the hours and the Weibull
// distribution of its hourly mean.
/// The rule of `sectors[].share`.
pub const CLIMATE_SHARE: Rule = Rule {
    field: "sectors[].share",
    at: &[("ClimateSector", "share")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(1.0),
    unit: "",
    integer: false,
    default: None,
};

/// The rule of a class's traffic: `traffic[].per_hour`, and each hour of `weekday` and
/// `weekend` (crossings per hour).
pub const TRAFFIC_PER_HOUR: Rule = Rule {
    field: "traffic[].per_hour",
    at: &[("ClassTraffic", "per_hour")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(20_000.0),
    unit: "crossings per hour",
    integer: false,
    default: None,
};

/// The rule of `sectors[].weibull_k`.
pub const WEIBULL_K: Rule = Rule {
    field: "sectors[].weibull_k",
    at: &[("ClimateSector", "weibull_k")],
    min: 0.5,
    min_exclusive: false,
    max: fixed(10.0),
    unit: "",
    integer: false,
    default: None,
};

/// The rule of `sectors[].weibull_c_ms`.
pub const WEIBULL_C_MS: Rule = Rule {
    field: "sectors[].weibull_c_ms",
    at: &[("ClimateSector", "weibull_c_ms")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(50.0),
    unit: "m/s",
    integer: false,
    default: None,
};

// The most a gust reading of an advisory can be in any unit (80 m/s is 288 km/h); the reading
// is checked against 80 m/s in its own unit where the unit is known.
/// The rule of `gust_speed`.
pub const GUST_READING: Rule = Rule {
    field: "gust_speed",
    at: &[("SpeedLimitsRequest", "gust_speed"), ("GustReading", "")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(300.0),
    unit: "",
    integer: false,
    default: None,
};

// Road uncertainty and the characteristic wind.
/// The rule of `seeds`.
pub const SEEDS: Rule = Rule {
    field: "seeds",
    at: &[("AccidentProbabilityRequest", "seeds")],
    min: 1.0,
    min_exclusive: false,
    max: Max::Limit(|l| l.max_seeds as f64),
    unit: "",
    integer: true,
    default: Some(|| 20.0),
};

/// The rule of `quantiles`.
pub const QUANTILE: Rule = Rule {
    field: "quantiles",
    at: &[("Share", "")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(1.0),
    unit: "",
    integer: false,
    default: None,
};

/// The rule of `gusts.min_ms`.
pub const GUSTS_MIN_MS: Rule = Rule {
    field: "gusts.min_ms",
    at: &[("GustGridBlock", "min_ms")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(80.0),
    unit: "m/s",
    integer: false,
    default: Some(|| GustGrid::default().min_ms),
};

/// The rule of `gusts.span_ms`.
pub const GUSTS_SPAN_MS: Rule = Rule {
    field: "gusts.span_ms",
    at: &[("GustGridBlock", "span_ms")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(80.0),
    unit: "m/s",
    integer: false,
    default: Some(|| GustGrid::default().max_ms - GustGrid::default().min_ms),
};

/// The rule of `gusts.resolution_ms`.
pub const GUSTS_RESOLUTION_MS: Rule = Rule {
    field: "gusts.resolution_ms",
    at: &[("GustGridBlock", "resolution_ms")],
    min: 0.01,
    min_exclusive: false,
    max: fixed(80.0),
    unit: "m/s",
    integer: false,
    default: Some(|| GustGrid::default().resolution_ms),
};

/// The rule of `gusts.coarse_step_ms`.
pub const GUSTS_COARSE_STEP_MS: Rule = Rule {
    field: "gusts.coarse_step_ms",
    at: &[("GustGridBlock", "coarse_step_ms")],
    min: 0.01,
    min_exclusive: false,
    max: fixed(80.0),
    unit: "m/s",
    integer: false,
    default: Some(|| GustGrid::default().coarse_step_ms),
};

// The advisory's margins, sampling and signs.
/// The rule of `margin.gust_factor`.
pub const GUST_FACTOR: Rule = Rule {
    field: "margin.gust_factor",
    at: &[("MarginBlock", "gust_factor")],
    min: 1.0,
    min_exclusive: false,
    max: fixed(3.0),
    unit: "",
    integer: false,
    default: Some(|| 1.0),
};

/// The rule of `margin.speed_margin_kmh`.
pub const SPEED_MARGIN_KMH: Rule = Rule {
    field: "margin.speed_margin_kmh",
    at: &[("MarginBlock", "speed_margin_kmh")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(100.0),
    unit: "km/h",
    integer: false,
    default: Some(|| 0.0),
};

/// The rule of `vehicle_classes[].top_speed_kmh`.
pub const TOP_SPEED_KMH: Rule = Rule {
    field: "vehicle_classes[].top_speed_kmh",
    at: &[("VehicleClassBlock", "top_speed_kmh")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(200.0),
    unit: "km/h",
    integer: false,
    default: None,
};

/// The rule of `margin.acceptable_probability`.
pub const ACCEPTABLE_PROBABILITY: Rule = Rule {
    field: "margin.acceptable_probability",
    at: &[
        ("MarginBlock", "acceptable_probability"),
        ("CrossingProbabilityRequest", "acceptable_probability"),
    ],
    min: 1e-4,
    min_exclusive: false,
    max: fixed(0.5),
    unit: "",
    integer: false,
    default: Some(|| Sampling::default().acceptable_probability),
};

/// The rule of `sampling.entry_spacing_s`.
pub const ENTRY_SPACING_S: Rule = Rule {
    field: "sampling.entry_spacing_s",
    at: &[("SamplingBlock", "entry_spacing_s")],
    min: 0.5,
    min_exclusive: false,
    max: fixed(60.0),
    unit: "s",
    integer: false,
    default: Some(|| Sampling::default().entry_spacing_s),
};

/// The rule of `sampling.entries_per_road`.
pub const ENTRIES_PER_ROAD: Rule = Rule {
    field: "sampling.entries_per_road",
    at: &[("SamplingBlock", "entries_per_road")],
    min: 1.0,
    min_exclusive: false,
    max: fixed(10_000.0),
    unit: "",
    integer: true,
    default: Some(|| Sampling::default().entries_per_road as f64),
};

/// The rule of `sampling.max_entries`.
pub const MAX_ENTRIES: Rule = Rule {
    field: "sampling.max_entries",
    at: &[("SamplingBlock", "max_entries")],
    min: 1.0,
    min_exclusive: false,
    max: Max::Limit(|l| l.max_entries_per_speed as f64),
    unit: "",
    integer: true,
    default: Some(|| Sampling::default().max_entries as f64),
};

/// The rule of `signage.step`.
pub const SIGN_STEP: Rule = Rule {
    field: "signage.step",
    at: &[("SignageBlock", "step")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(50.0),
    unit: "",
    integer: false,
    default: None,
};

/// The rule of `signage.max`.
pub const SIGN_MAX: Rule = Rule {
    field: "signage.max",
    at: &[("SignageBlock", "max")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(200.0),
    unit: "",
    integer: false,
    default: None,
};

/// Every numeric rule, for the document.
pub const RULES: &[Rule] = &[
    GUST_SPEED_MS,
    VEHICLE_SPEED_KMH,
    READING_SPEED_MS,
    DIRECTION_FROM_DEG,
    CLIMATE_SHARE,
    TRAFFIC_PER_HOUR,
    WEIBULL_K,
    WEIBULL_C_MS,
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
    GUST_DIRECTION_DEG,
    RISE_TIME_S,
    WINDOW_S,
    OVERTURNING_KN,
    MIN_LIFT_S,
    SIDESLIP_M,
    ROTATION_RAD,
    MIN_SPEED_KMH,
    GRID_SPEEDS,
    STEP_KMH,
    TABLE_COEFFICIENT,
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
    TOP_SPEED_KMH,
    ACCEPTABLE_PROBABILITY,
    ENTRY_SPACING_S,
    ENTRIES_PER_ROAD,
    MAX_ENTRIES,
    SIGN_STEP,
    SIGN_MAX,
];

// Every list's length rule, each once, and `COUNTS`, the list of them all (checked as
// `RULES` is).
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
    at: &[
        ("SpeedLimitsRequest", "gust_ladder"),
        ("SpeedLimitsRequest", "gust_ladder_ms"),
    ],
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
    at: &[("PostingsRequest", "readings"), ("ReadingsRequest", "readings")],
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

/// The traffic of a replay or a climate: one entry per class of a site (at most 10), or one.
pub const TRAFFIC_CLASSES: Count = Count {
    field: "traffic",
    at: &[("ReplayRequest", "traffic"), ("ClimateRequest", "traffic")],
    min: 1,
    max: Some(Max::Fixed(10.0)),
};

/// Every list rule, for the document.
pub const COUNTS: &[Count] = &[
    GUST_SPEEDS,
    ROAD_CLASSES,
    SUSPENSION_SCALES,
    QUANTILES,
    VEHICLE_SPEEDS,
    GUST_LADDER,
    VEHICLE_CLASSES,
    TABLE_ROWS,
    READINGS,
    REPLAY_READINGS,
    CLIMATE_SECTORS,
    TRAFFIC_CLASSES,
];

/// The longest vehicle class name of an advisory (characters).
pub const CLASS_NAME_MAX_CHARS: usize = 100;

/// The times a reading may carry: RFC 3339 with a date that exists (February 29 only in leap
/// years), ASCII digits only, no leap second (second 60), as `api::sites::parse_time` reads them.
pub const READING_TIME_PATTERN: &str = concat!(
    "^(?:",
    "[0-9]{4}-(?:0[1-9]|1[0-2])-(?:0[1-9]|1[0-9]|2[0-8])",
    "|[0-9]{4}-(?:0[13-9]|1[0-2])-(?:29|30)",
    "|[0-9]{4}-(?:0[13578]|1[02])-31",
    "|(?:[0-9]{2}(?:0[48]|[2468][048]|[13579][26])|(?:[02468][048]|[13579][26])00)-02-29",
    ")[Tt ](?:[01][0-9]|2[0-3]):[0-5][0-9]:[0-5][0-9](?:\\.[0-9]{1,9})?",
    "(?:[Zz]|[+-](?:[01][0-9]|2[0-3]):[0-5][0-9])$"
);
