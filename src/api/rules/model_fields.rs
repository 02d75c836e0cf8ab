//! The rules of the model blocks' fields (vehicle, road, aero and gust, criteria, search,
//! solver, output): each one's range, unit and default (the model's own `Default`s).

use super::*;

// The vehicle.
/// The rule of `vehicle.suspension_scale`.
pub const SUSPENSION_SCALE: Rule = Rule {
    field: "vehicle.suspension_scale",
    at: &[
        ("VehicleBlock", "suspension_scale"),
        ("VehicleClassBlock", "suspension_scale"),
        ("SuspensionScale", ""),
    ],
    min: 0.01,
    min_exclusive: false,
    max: fixed(1000.0),
    unit: "",
    integer: false,
    default: None,
};

/// The rule of `vehicle.damping_scale`.
pub const DAMPING_SCALE: Rule = Rule {
    field: "vehicle.damping_scale",
    at: &[
        ("VehicleBlock", "damping_scale"),
        ("VehicleClassBlock", "damping_scale"),
    ],
    min: 0.0,
    min_exclusive: false,
    max: fixed(1000.0),
    unit: "",
    integer: false,
    default: None,
};

// The road (docs/model.md §6).
/// The rule of `road.roughness_coefficient_m3`.
pub const ROUGHNESS_COEFFICIENT: Rule = Rule {
    field: "road.roughness_coefficient_m3",
    at: &[("RoadBlock", "roughness_coefficient_m3")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(0.01),
    unit: "m³",
    integer: false,
    default: None,
};

// Seeds up to 2^53 − 1, the largest whole number every JSON client (JavaScript's included)
// holds exactly.
/// The rule of `road.seed`.
pub const ROAD_SEED: Rule = Rule {
    field: "road.seed",
    at: &[("RoadBlock", "seed")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(9_007_199_254_740_991.0),
    unit: "",
    integer: true,
    default: Some(|| RoadSpec::default().seed as f64),
};

/// The rule of `road.points`.
pub const ROAD_POINTS: Rule = Rule {
    field: "road.points",
    at: &[("RoadBlock", "points")],
    min: 16.0,
    min_exclusive: false,
    max: Max::Limit(|l| l.max_road_points as f64),
    unit: "",
    integer: true,
    default: Some(|| RoadSpec::default().points as f64),
};

/// The rule of `road.length_m`.
pub const ROAD_LENGTH_M: Rule = Rule {
    field: "road.length_m",
    at: &[("RoadBlock", "length_m")],
    min: 10.0,
    min_exclusive: false,
    max: fixed(100_000.0),
    unit: "m",
    integer: false,
    default: Some(|| RoadSpec::default().length_m),
};

/// The rule of `road.start_m`.
pub const ROAD_START_M: Rule = Rule {
    field: "road.start_m",
    at: &[("RoadBlock", "start_m")],
    min: -100_000.0,
    min_exclusive: false,
    max: fixed(100_000.0),
    unit: "m",
    integer: false,
    default: Some(|| RoadSpec::default().start_m),
};

/// The rule of `road.run_in_m`.
pub const RUN_IN_M: Rule = Rule {
    field: "road.run_in_m",
    at: &[("RoadBlock", "run_in_m")],
    min: 1.0,
    min_exclusive: false,
    max: fixed(10_000.0),
    unit: "m",
    integer: false,
    default: Some(|| DEFAULT_RUN_IN_M),
};

// The wind (docs/model.md §5).
/// The rule of `aero.air_density_kgm3`.
pub const AIR_DENSITY: Rule = Rule {
    field: "aero.air_density_kgm3",
    at: &[("AeroBlock", "air_density_kgm3")],
    min: 0.5,
    min_exclusive: false,
    max: fixed(1.5),
    unit: "kg/m³",
    integer: false,
    default: Some(|| Aero::default().air_density_kgm3),
};

/// The rule of `gust.direction_deg`.
pub const GUST_DIRECTION_DEG: Rule = Rule {
    field: "gust.direction_deg",
    at: &[
        ("GustBlock", "direction_deg"),
        ("SpeedLimitsRequest", "gust_direction_deg"),
    ],
    min: -360.0,
    min_exclusive: false,
    max: fixed(360.0),
    unit: "°",
    integer: false,
    default: Some(|| 90.0),
};

/// The rule of `gust.rise_time_s`.
pub const RISE_TIME_S: Rule = Rule {
    field: "gust.rise_time_s",
    at: &[("GustBlock", "rise_time_s"), ("SpeedLimitsRequest", "gust_rise_time_s")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(10.0),
    unit: "s",
    integer: false,
    default: None,
};

// The accident criteria (docs/model.md §1).
/// The rule of `criteria.window_s`.
pub const WINDOW_S: Rule = Rule {
    field: "criteria.window_s",
    at: &[("CriteriaBlock", "window_s")],
    min: 0.0,
    min_exclusive: true,
    max: Max::Limit(|l| l.max_window_s),
    unit: "s",
    integer: false,
    default: Some(|| Criteria::default().window_s),
};

/// The rule of `criteria.overturning_kn`.
pub const OVERTURNING_KN: Rule = Rule {
    field: "criteria.overturning_kn",
    at: &[("CriteriaBlock", "overturning_kn")],
    min: -1000.0,
    min_exclusive: false,
    max: fixed(1000.0),
    unit: "kN",
    integer: false,
    default: Some(|| Criteria::default().overturning_kn),
};

/// The rule of `criteria.min_lift_s`.
pub const MIN_LIFT_S: Rule = Rule {
    field: "criteria.min_lift_s",
    at: &[("CriteriaBlock", "min_lift_s")],
    min: 0.0,
    min_exclusive: false,
    max: fixed(10.0),
    unit: "s",
    integer: false,
    default: Some(|| Criteria::default().min_lift_s),
};

/// The rule of `criteria.sideslip_m`.
pub const SIDESLIP_M: Rule = Rule {
    field: "criteria.sideslip_m",
    at: &[("CriteriaBlock", "sideslip_m")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(100.0),
    unit: "m",
    integer: false,
    default: Some(|| Criteria::default().sideslip_m),
};

/// The rule of `criteria.rotation_rad`.
pub const ROTATION_RAD: Rule = Rule {
    field: "criteria.rotation_rad",
    at: &[("CriteriaBlock", "rotation_rad")],
    min: 0.0,
    min_exclusive: true,
    max: fixed(std::f64::consts::PI),
    unit: "rad",
    integer: false,
    default: Some(|| Criteria::default().rotation_rad),
};

// The search grid (docs/model.md §1).
/// The rule of `search.min_speed_kmh`.
pub const MIN_SPEED_KMH: Rule = Rule {
    field: "search.min_speed_kmh",
    at: &[("SearchBlock", "min_speed_kmh"), ("SpeedGridBlock", "min_speed_kmh")],
    min: 0.1,
    min_exclusive: false,
    max: fixed(300.0),
    unit: "km/h",
    integer: false,
    default: Some(|| SpeedGrid::default().min_speed_kmh),
};

/// The rule of `search.count`.
pub const GRID_SPEEDS: Rule = Rule {
    field: "search.count",
    at: &[("SearchBlock", "count"), ("SpeedGridBlock", "count")],
    min: 1.0,
    min_exclusive: false,
    max: Max::Limit(|l| l.max_grid_points as f64),
    unit: "",
    integer: true,
    default: None,
};

/// The rule of `search.step_kmh`.
pub const STEP_KMH: Rule = Rule {
    field: "search.step_kmh",
    at: &[("SearchBlock", "step_kmh"), ("SpeedGridBlock", "step_kmh")],
    min: 0.01,
    min_exclusive: false,
    max: fixed(300.0),
    unit: "km/h",
    integer: false,
    default: Some(|| SpeedGrid::default().step_kmh),
};

// A coefficient table's values: about ten times the largest of Coleman & Baker's (CR reaches 8.3 at
// 90°), so that any real vehicle's curves fit and no load is absurd.
/// The rule of `aero.coefficients.rows`.
pub const TABLE_COEFFICIENT: Rule = Rule {
    field: "aero.coefficients.rows",
    at: &[
        ("CoefficientRow", "side"),
        ("CoefficientRow", "lift"),
        ("CoefficientRow", "roll"),
        ("CoefficientRow", "pitch"),
        ("CoefficientRow", "yaw"),
    ],
    min: -100.0,
    min_exclusive: false,
    max: fixed(100.0),
    unit: "",
    integer: false,
    default: None,
};

// The integrator (docs/model.md §7).
/// The rule of `solver.dt_s`.
pub const DT_S: Rule = Rule {
    field: "solver.dt_s",
    at: &[("SolverBlock", "dt_s")],
    min: 1e-5,
    min_exclusive: false,
    max: fixed(0.05),
    unit: "s",
    integer: false,
    default: Some(|| WilsonSettings::default().dt_s),
};

/// The rule of `solver.theta`.
pub const THETA: Rule = Rule {
    field: "solver.theta",
    at: &[("SolverBlock", "theta")],
    min: 1.37,
    min_exclusive: false,
    max: fixed(3.0),
    unit: "",
    integer: false,
    default: Some(|| WilsonSettings::default().theta),
};

/// The rule of `solver.tolerance_n`.
pub const TOLERANCE_N: Rule = Rule {
    field: "solver.tolerance_n",
    at: &[("SolverBlock", "tolerance_n")],
    min: 1e-9,
    min_exclusive: false,
    max: fixed(1e3),
    unit: "N",
    integer: false,
    default: Some(|| WilsonSettings::default().tolerance),
};

/// The rule of `solver.max_iterations`.
pub const MAX_ITERATIONS: Rule = Rule {
    field: "solver.max_iterations",
    at: &[("SolverBlock", "max_iterations")],
    min: 1.0,
    min_exclusive: false,
    max: fixed(1000.0),
    unit: "",
    integer: true,
    default: Some(|| WilsonSettings::default().max_iterations as f64),
};

// What a simulation returns.
/// The rule of `output.decimation`.
pub const DECIMATION: Rule = Rule {
    field: "output.decimation",
    at: &[("OutputBlock", "decimation")],
    min: 1.0,
    min_exclusive: false,
    max: fixed(100_000.0),
    unit: "",
    integer: true,
    default: Some(|| 1.0),
};
