//! What validation needs besides the request: the configured size limits and the fleet.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::fleet::Fleet;

/// Size limits of requests; the service reads them from its configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Longest accident window / simulated time after the gust (s).
    pub max_window_s: f64,
    /// Most time steps one run may take (run-in included).
    pub max_steps_per_run: usize,
    /// Most samples a simulation may return.
    pub max_output_samples: usize,
    /// Most combinations in one sweep.
    pub max_sweep_combinations: usize,
    /// Most speeds on a search grid.
    pub max_grid_points: usize,
    /// Most road-profile points.
    pub max_road_points: usize,
    /// Most rows of a coefficient table.
    pub max_table_rows: usize,
    /// Most road seeds in one Monte Carlo or rough-road advisory.
    pub max_seeds: usize,
    /// Most runs a Monte Carlo that runs every grid speed on every road may make, and most
    /// gust windows of a `/crossing-probability` request that samples every entry
    /// (`sampling.sequential: false`; grid speeds × `sampling.max_entries`).
    pub max_runs_per_request: usize,
    /// Most gust entry points at one speed (`sampling.max_entries`).
    pub max_entries_per_speed: usize,
    /// Most integration steps any solver request may need in the worst case (every search
    /// evaluating all it may, every window run to its end; [`crate::model::cost`]).
    pub max_steps_per_request: f64,
    /// Most road-profile points any solver request may generate in the worst case.
    pub max_road_points_per_request: f64,
    /// Most wind readings in one site request (`/sites/{name}/postings`, `/sites/{name}/replay`).
    pub max_readings_per_request: usize,
    /// Most integration steps a site's whole restriction table may need in the worst case
    /// (every sector, band and class): a site over it is refused at start-up.
    pub max_steps_per_site_table: f64,
    /// How far ahead of the service's clock a live call's reading (or `as_of`) may be dated (s):
    /// a clock skew of seconds, not minutes, so that a reading from the future cannot hold the
    /// state ahead of the real readings after it.
    pub max_reading_ahead_s: f64,
    /// The oldest state token a live call takes (s since the service issued it); an older one
    /// is not taken, and the call starts strict.
    pub max_state_age_s: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_window_s: 10.0,
            max_steps_per_run: 400_000,
            max_output_samples: 50_000,
            max_sweep_combinations: 500,
            max_grid_points: 2_000,
            max_road_points: 1 << 20,
            max_table_rows: 1_000,
            max_seeds: 1_000,
            max_runs_per_request: 100_000,
            max_entries_per_speed: 2_000,
            max_steps_per_request: 45e6,
            max_road_points_per_request: 64e6,
            max_readings_per_request: 100_000,
            max_steps_per_site_table: 450e6,
            max_reading_ahead_s: 10.0,
            max_state_age_s: 86_400.0,
        }
    }
}

/// What validation needs besides the request: the size limits and the fleet.
#[derive(Debug, Clone, Default)]
pub struct Context {
    pub limits: Limits,
    pub fleet: Arc<Fleet>,
}

impl Context {
    /// The embedded fleet with these limits.
    pub fn with_limits(limits: Limits) -> Self {
        Self {
            limits,
            ..Self::default()
        }
    }
}
