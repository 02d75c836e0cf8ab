//! Response bodies, shared by the command line and the HTTP service.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::request::RoadClassName;
use super::setup::{ModelSetup, SearchSetup};
use crate::model::accident::{AccidentType, SearchMethod};
use crate::model::simulate::Summary;

/// Time histories and summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SimulateResponse {
    pub vehicle_speed_kmh: f64,
    pub gust_speed_ms: f64,
    /// Sample times from the gust entry (s); negative during the run-in.
    pub time_s: Vec<f64>,
    /// One array per DOF (`z_v_m`, `y_v_m`, `theta_v_rad`, `phi_v_rad`, `psi_v_rad`, `z_s1_m` …,
    /// `y_s_front_m`, `y_s_rear_m`, `y_c1_m` …) and per vertical contact force (`fv1_kn` … `fv4_kn`),
    /// aligned with `time_s`. Tyres 1, 2 are windward (front, rear), 3, 4 leeward.
    pub series: BTreeMap<String, Vec<f64>>,
    /// Static share of the weight on each tyre, FG (kN).
    pub static_contact_force_kn: Vec<f64>,
    pub summary: Summary,
    pub model: ModelSetup,
}

/// The accident vehicle speed of one gust.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AccidentSpeedResponse {
    /// Whether the answer came from the service's cache (the service only; absent from the CLI).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cached: Option<bool>,
    pub gust_speed_ms: f64,
    /// The lowest grid speed with an accident (km/h); null when none occurs up to the maximum.
    pub accident_speed_kmh: Option<f64>,
    /// `overturning`, `sideslip` or `rotation`; null with no accident.
    pub accident_type: Option<AccidentType>,
    /// When the accident occurs at that speed (s after gust entry).
    pub accident_time_s: Option<f64>,
    /// The grid speed just below the accident speed; the top of the grid when no accident
    /// occurs; null when even the lowest grid speed has one.
    pub last_safe_speed_kmh: Option<f64>,
    /// Below this vehicle speed a gust with a tailwind component overtakes the vehicle: the
    /// relative wind comes from behind and the coefficients are taken at the mirrored yaw angle
    /// (null when the gust has no tailwind component).
    pub mirrored_yaw_below_kmh: Option<f64>,
    pub search: SearchReport,
    pub model: ModelSetup,
}

/// How the search ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SearchReport {
    /// The grid and the method asked for.
    pub requested: SearchSetup,
    /// The method that ran (`auto` resolves to `bisect` on a smooth road, `climb` on a rough one).
    pub method_used: SearchMethod,
    /// Simulation runs made.
    pub evaluations: usize,
}

/// One combination of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepRow {
    pub gust_speed_ms: f64,
    pub road_class: RoadClassName,
    pub suspension_scale: f64,
    pub damping_scale: f64,
    pub accident_speed_kmh: Option<f64>,
    pub accident_type: Option<AccidentType>,
    pub last_safe_speed_kmh: Option<f64>,
}

/// A sweep's table: one row per combination (road class, then suspension scale, then gust).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepResponse {
    /// Whether the answer came from the service's cache (the service only; absent from the CLI).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cached: Option<bool>,
    pub rows: Vec<SweepRow>,
    pub search: SearchSetup,
    /// The setup common to all rows (its road class and suspension scale are the request's
    /// defaults; each row names its own).
    pub model: ModelSetup,
}
