//! Every request field's rule: its range, unit and default (the model's own `Default`s), and
//! every list's length, grouped by the block they belong to.

use super::*;

// Every numeric rule, each once: `rules!` defines each (see `rule!`) and lists them all in
// `RULES`, so that none can be defined and left out of the document.
rules! {
    // The gust and vehicle speeds.
    (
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
    )
    (
        VEHICLE_SPEED_KMH,
        "vehicle_speed_kmh",
        [("SimulateRequest", "vehicle_speed_kmh"), ("VehicleSpeed", "")],
        0.1,
        fixed(300.0),
        "km/h"
    )
    // A site's wind readings (issue 14): a gust or a mean speed, and where the wind blows from.
    (
        READING_SPEED_MS,
        "readings[].gust_ms",
        [("ReadingBlock", "gust_ms"), ("ReadingBlock", "mean_ms")],
        0.0,
        fixed(100.0),
        "m/s"
    )
    (
        DIRECTION_FROM_DEG,
        "readings[].direction_from_deg",
        [
            ("ReadingBlock", "direction_from_deg"),
            ("ClimateSector", "direction_from_deg")
        ],
        0.0,
        fixed(360.0),
        "degrees from north"
    )
    // A site's wind climate (issue 14): per direction sector, its share of the hours and the Weibull
    // distribution of its hourly mean.
    (
        CLIMATE_SHARE,
        "sectors[].share",
        [("ClimateSector", "share")],
        0.0,
        fixed(1.0),
        "",
        [exclusive]
    )
    (
        WEIBULL_K,
        "sectors[].weibull_k",
        [("ClimateSector", "weibull_k")],
        0.5,
        fixed(10.0),
        ""
    )
    (
        WEIBULL_C_MS,
        "sectors[].weibull_c_ms",
        [("ClimateSector", "weibull_c_ms")],
        0.0,
        fixed(50.0),
        "m/s",
        [exclusive]
    )
    // The most a gust reading of an advisory can be in any unit (80 m/s is 288 km/h); the reading
    // is checked against 80 m/s in its own unit where the unit is known.
    (
        GUST_READING,
        "gust_speed",
        [("SpeedLimitsRequest", "gust_speed"), ("GustReading", "")],
        0.0,
        fixed(300.0),
        ""
    )

    // The vehicle.
    (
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
    )
    (
        DAMPING_SCALE,
        "vehicle.damping_scale",
        [
            ("VehicleBlock", "damping_scale"),
            ("VehicleClassBlock", "damping_scale")
        ],
        0.0,
        fixed(1000.0),
        ""
    )

    // The road (docs/model.md §6).
    (
        ROUGHNESS_COEFFICIENT,
        "road.roughness_coefficient_m3",
        [("RoadBlock", "roughness_coefficient_m3")],
        0.0,
        fixed(0.01),
        "m³"
    )
    // Seeds up to 2^53 − 1, the largest whole number every JSON client (JavaScript's included)
    // holds exactly.
    (
        ROAD_SEED,
        "road.seed",
        [("RoadBlock", "seed")],
        0.0,
        fixed(9_007_199_254_740_991.0),
        "",
        default = || RoadSpec::default().seed as f64,
        [integer]
    )
    (
        ROAD_POINTS,
        "road.points",
        [("RoadBlock", "points")],
        16.0,
        Max::Limit(|l| l.max_road_points as f64),
        "",
        default = || RoadSpec::default().points as f64,
        [integer]
    )
    (
        ROAD_LENGTH_M,
        "road.length_m",
        [("RoadBlock", "length_m")],
        10.0,
        fixed(100_000.0),
        "m",
        default = || RoadSpec::default().length_m
    )
    (
        ROAD_START_M,
        "road.start_m",
        [("RoadBlock", "start_m")],
        -100_000.0,
        fixed(100_000.0),
        "m",
        default = || RoadSpec::default().start_m
    )
    (
        RUN_IN_M,
        "road.run_in_m",
        [("RoadBlock", "run_in_m")],
        1.0,
        fixed(10_000.0),
        "m",
        default = || DEFAULT_RUN_IN_M
    )

    // The wind (docs/model.md §5).
    (
        AIR_DENSITY,
        "aero.air_density_kgm3",
        [("AeroBlock", "air_density_kgm3")],
        0.5,
        fixed(1.5),
        "kg/m³",
        default = || Aero::default().air_density_kgm3
    )
    (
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
    )
    (
        RISE_TIME_S,
        "gust.rise_time_s",
        [("GustBlock", "rise_time_s"), ("SpeedLimitsRequest", "gust_rise_time_s")],
        0.0,
        fixed(10.0),
        "s",
        [exclusive]
    )

    // The accident criteria (docs/model.md §1).
    (
        WINDOW_S,
        "criteria.window_s",
        [("CriteriaBlock", "window_s")],
        0.0,
        Max::Limit(|l| l.max_window_s),
        "s",
        default = || Criteria::default().window_s,
        [exclusive]
    )
    (
        OVERTURNING_KN,
        "criteria.overturning_kn",
        [("CriteriaBlock", "overturning_kn")],
        -1000.0,
        fixed(1000.0),
        "kN",
        default = || Criteria::default().overturning_kn
    )
    (
        MIN_LIFT_S,
        "criteria.min_lift_s",
        [("CriteriaBlock", "min_lift_s")],
        0.0,
        fixed(10.0),
        "s",
        default = || Criteria::default().min_lift_s
    )
    (
        SIDESLIP_M,
        "criteria.sideslip_m",
        [("CriteriaBlock", "sideslip_m")],
        0.0,
        fixed(100.0),
        "m",
        default = || Criteria::default().sideslip_m,
        [exclusive]
    )
    (
        ROTATION_RAD,
        "criteria.rotation_rad",
        [("CriteriaBlock", "rotation_rad")],
        0.0,
        fixed(std::f64::consts::PI),
        "rad",
        default = || Criteria::default().rotation_rad,
        [exclusive]
    )

    // The search grid (docs/model.md §1).
    (
        MIN_SPEED_KMH,
        "search.min_speed_kmh",
        [("SearchBlock", "min_speed_kmh"), ("SpeedGridBlock", "min_speed_kmh")],
        0.1,
        fixed(300.0),
        "km/h",
        default = || SpeedGrid::default().min_speed_kmh
    )
    (
        GRID_SPEEDS,
        "search.count",
        [("SearchBlock", "count"), ("SpeedGridBlock", "count")],
        1.0,
        Max::Limit(|l| l.max_grid_points as f64),
        "",
        [integer]
    )
    (
        STEP_KMH,
        "search.step_kmh",
        [("SearchBlock", "step_kmh"), ("SpeedGridBlock", "step_kmh")],
        0.01,
        fixed(300.0),
        "km/h",
        default = || SpeedGrid::default().step_kmh
    )

    // A coefficient table's values: about ten times the largest of Coleman & Baker's (CR reaches 8.3 at
    // 90°), so that any real vehicle's curves fit and no load is absurd.
    (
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
    )

    // The integrator (docs/model.md §7).
    (
        DT_S,
        "solver.dt_s",
        [("SolverBlock", "dt_s")],
        1e-5,
        fixed(0.05),
        "s",
        default = || WilsonSettings::default().dt_s
    )
    (
        THETA,
        "solver.theta",
        [("SolverBlock", "theta")],
        1.37,
        fixed(3.0),
        "",
        default = || WilsonSettings::default().theta
    )
    (
        TOLERANCE_N,
        "solver.tolerance_n",
        [("SolverBlock", "tolerance_n")],
        1e-9,
        fixed(1e3),
        "N",
        default = || WilsonSettings::default().tolerance
    )
    (
        MAX_ITERATIONS,
        "solver.max_iterations",
        [("SolverBlock", "max_iterations")],
        1.0,
        fixed(1000.0),
        "",
        default = || WilsonSettings::default().max_iterations as f64,
        [integer]
    )

    // What a simulation returns.
    (
        DECIMATION,
        "output.decimation",
        [("OutputBlock", "decimation")],
        1.0,
        fixed(100_000.0),
        "",
        default = || 1.0,
        [integer]
    )

    // Road uncertainty and the characteristic wind.
    (
        SEEDS,
        "seeds",
        [("AccidentProbabilityRequest", "seeds")],
        1.0,
        Max::Limit(|l| l.max_seeds as f64),
        "",
        default = || 20.0,
        [integer]
    )
    (QUANTILE, "quantiles", [("Share", "")], 0.0, fixed(1.0), "", [exclusive])
    (
        GUSTS_MIN_MS,
        "gusts.min_ms",
        [("GustGridBlock", "min_ms")],
        0.0,
        fixed(80.0),
        "m/s",
        default = || GustGrid::default().min_ms
    )
    (
        GUSTS_SPAN_MS,
        "gusts.span_ms",
        [("GustGridBlock", "span_ms")],
        0.0,
        fixed(80.0),
        "m/s",
        default = || GustGrid::default().max_ms - GustGrid::default().min_ms
    )
    (
        GUSTS_RESOLUTION_MS,
        "gusts.resolution_ms",
        [("GustGridBlock", "resolution_ms")],
        0.01,
        fixed(80.0),
        "m/s",
        default = || GustGrid::default().resolution_ms
    )
    (
        GUSTS_COARSE_STEP_MS,
        "gusts.coarse_step_ms",
        [("GustGridBlock", "coarse_step_ms")],
        0.01,
        fixed(80.0),
        "m/s",
        default = || GustGrid::default().coarse_step_ms
    )

    // The advisory's margins, sampling and signs.
    (
        GUST_FACTOR,
        "margin.gust_factor",
        [("MarginBlock", "gust_factor")],
        1.0,
        fixed(3.0),
        "",
        default = || 1.0
    )
    (
        SPEED_MARGIN_KMH,
        "margin.speed_margin_kmh",
        [("MarginBlock", "speed_margin_kmh")],
        0.0,
        fixed(100.0),
        "km/h",
        default = || 0.0
    )
    (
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
    )
    (
        ENTRY_SPACING_S,
        "sampling.entry_spacing_s",
        [("SamplingBlock", "entry_spacing_s")],
        0.5,
        fixed(60.0),
        "s",
        default = || Sampling::default().entry_spacing_s
    )
    (
        ENTRIES_PER_ROAD,
        "sampling.entries_per_road",
        [("SamplingBlock", "entries_per_road")],
        1.0,
        fixed(10_000.0),
        "",
        default = || Sampling::default().entries_per_road as f64,
        [integer]
    )
    (
        MAX_ENTRIES,
        "sampling.max_entries",
        [("SamplingBlock", "max_entries")],
        1.0,
        Max::Limit(|l| l.max_entries_per_speed as f64),
        "",
        default = || Sampling::default().max_entries as f64,
        [integer]
    )
    (
        SIGN_STEP,
        "signage.step",
        [("SignageBlock", "step")],
        0.0,
        fixed(50.0),
        "",
        [exclusive]
    )
    (
        SIGN_MAX,
        "signage.max",
        [("SignageBlock", "max")],
        0.0,
        fixed(200.0),
        "",
        [exclusive]
    )
}

// Every list's length rule, each once, and `COUNTS`, the list of them all.
counts! {
    /// `gust_speeds_ms` of a sweep.
    GUST_SPEEDS {
        field: "gust_speeds_ms",
        at: &[("SweepRequest", "gust_speeds_ms")],
        min: 1,
        max: None,
    }
    /// `road_classes` of a sweep.
    ROAD_CLASSES {
        field: "road_classes",
        at: &[("SweepRequest", "road_classes")],
        min: 1,
        max: None,
    }
    /// `suspension_scales` of a sweep.
    SUSPENSION_SCALES {
        field: "suspension_scales",
        at: &[("SweepRequest", "suspension_scales")],
        min: 1,
        max: None,
    }
    /// `quantiles` of a Monte Carlo.
    QUANTILES {
        field: "quantiles",
        at: &[("AccidentProbabilityRequest", "quantiles")],
        min: 1,
        max: Some(Max::Fixed(100.0)),
    }
    /// `vehicle_speeds_kmh` of a characteristic wind curve.
    VEHICLE_SPEEDS {
        field: "vehicle_speeds_kmh",
        at: &[("CharacteristicWindRequest", "vehicle_speeds_kmh")],
        min: 1,
        max: Some(Max::Limit(|l| l.max_grid_points as f64)),
    }
    /// `gust_ladder` of an advisory.
    GUST_LADDER {
        field: "gust_ladder",
        at: &[("SpeedLimitsRequest", "gust_ladder")],
        min: 1,
        max: Some(Max::Fixed(50.0)),
    }
    /// `vehicle_classes` of an advisory.
    VEHICLE_CLASSES {
        field: "vehicle_classes",
        at: &[("SpeedLimitsRequest", "vehicle_classes")],
        min: 1,
        max: Some(Max::Fixed(20.0)),
    }

    /// The rows of a coefficient table.
    TABLE_ROWS {
        field: "aero.coefficients.rows",
        at: &[("CoefficientRows", "rows")],
        min: 2,
        max: Some(Max::Limit(|l| l.max_table_rows as f64)),
    }

    /// The readings of a site request (a replay needs at least one).
    READINGS {
        field: "readings",
        at: &[("PostingsRequest", "readings")],
        min: 0,
        max: Some(Max::Limit(|l| l.max_readings_per_request as f64)),
    }
    /// The readings of a replay given as JSON.
    REPLAY_READINGS {
        field: "readings",
        at: &[("ReplayRequest", "readings")],
        min: 1,
        max: Some(Max::Limit(|l| l.max_readings_per_request as f64)),
    }

    /// The direction sectors of a wind climate.
    CLIMATE_SECTORS {
        field: "sectors",
        at: &[("ClimateRequest", "sectors")],
        min: 1,
        max: Some(Max::Fixed(36.0)),
    }
}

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
