//! What a run gives: which samples it keeps, its time histories, the summary of its accident
//! window (first crossing of each criterion, docs/model.md §1) and the tyres' dynamic load coefficients.

use serde::{Deserialize, Serialize};

use crate::model::accident::AccidentType;
use crate::model::aero::WindLoads;
use crate::model::integrator::State;
use crate::model::vehicle::Dof;

/// Which samples of a run to keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Recording {
    /// Keep every `decimation`-th sample (1 keeps all); the last sample is always kept.
    pub decimation: usize,
    /// Keep the run-in before the gust too (negative times).
    pub include_run_in: bool,
}

impl Default for Recording {
    fn default() -> Self {
        Self {
            decimation: 1,
            include_run_in: false,
        }
    }
}

/// Time histories of a run: every DOF and every contact force.
#[derive(Debug, Clone, PartialEq)]
pub struct Histories {
    /// Times from the gust entry (s).
    pub time_s: Vec<f64>,
    /// Each history's DOF, in the order of `dofs`.
    pub dof_ids: Vec<Dof>,
    /// Each history's output label (`y_v_m`, `phi_v_rad`, …; [`crate::model::vehicle::AssembledSystem::dof_names`]).
    pub dof_names: Vec<String>,
    /// `dofs[j][k]` is DOF `j` at `time_s[k]`.
    pub dofs: Vec<Vec<f64>>,
    /// `contact_forces_kn[i][k]` is the vertical contact force of tyre `i + 1` (kN).
    pub contact_forces_kn: Vec<Vec<f64>>,
}

impl Histories {
    /// The history of one DOF, if the run's system has it.
    pub fn dof(&self, id: Dof) -> Option<&[f64]> {
        let j = self.dof_ids.iter().position(|d| *d == id)?;
        self.dofs.get(j).map(Vec::as_slice)
    }
}

/// The time of first crossing of each accident criterion in the window (s from gust entry).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Crossings {
    pub overturning_s: Option<f64>,
    pub sideslip_s: Option<f64>,
    pub rotation_s: Option<f64>,
}

/// What happened in the accident window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Summary {
    /// Lowest vertical contact force of each tyre over the window (kN).
    pub min_contact_force_kn: Vec<f64>,
    /// Largest |Yv| over the window (m).
    pub max_abs_yv_m: f64,
    /// Largest |ψv| over the window (rad).
    pub max_abs_yaw_rad: f64,
    /// Largest |Zv| over the window (m).
    pub peak_abs_zv_m: f64,
    /// First crossing of each criterion.
    pub first_crossing: Crossings,
    /// The accident, if any: the earliest criterion met (o, s, r at the same sample).
    pub accident_type: Option<AccidentType>,
    /// When the accident occurred (s from gust entry).
    pub accident_time_s: Option<f64>,
    /// The gust-entry sample `n_e`.
    pub gust_entry_sample: usize,
    /// Steps integrated.
    pub steps: usize,
    /// The most iterations any step needed for the contact forces to converge.
    pub max_iterations_per_step: usize,
    /// Steps that reached `solver.max_iterations` with a contact force still changing by more
    /// than `solver.tolerance_n`, accepted with their last iterate (0 at the defaults on every
    /// reference run).
    pub unconverged_steps: usize,
    /// The relative wind of the full gust at this vehicle speed (m/s).
    pub relative_wind_speed_ms: f64,
    /// Its yaw angle from the vehicle's nose (degrees, signed: positive from the windward side).
    pub yaw_angle_deg: f64,
    /// The relative wind came from behind (|yaw angle| > 90°): the coefficients were taken at
    /// the mirrored angle 180° − |yaw angle|.
    pub yaw_angle_mirrored: bool,
    /// Each tyre's dynamic load coefficient: the standard deviation of its vertical contact
    /// force over its static share.
    pub dynamic_load_coefficient: DynamicLoad,
}

/// Dynamic load coefficients per tyre (tyre 1 first): `σ(Fv_i) / FG_i` over the samples of
/// a stretch of the run, the figure road-vehicle engineers check first (docs/model.md §6 quotes
/// 0.04 / 0.075 / 0.15 for the paper's three roads at 60 km/h).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, utoipa::ToSchema)]
pub struct DynamicLoad {
    /// Over the wind-free run-in, samples 0 … n_e (null on a smooth road, which has none, and
    /// for a window branched from a trajectory, whose run-in is the trajectory's).
    pub run_in: Option<Vec<f64>>,
    /// Over the accident window's samples that were run (a search run stops at the accident).
    pub window: Vec<f64>,
}

/// Running sums of each tyre's force deviation from its static share, for
/// [`DynamicLoad`]: deviations keep the sums small, so `E[d²] − E[d]²` loses no digits.
#[derive(Debug, Clone)]
pub(super) struct LoadStatistics {
    samples: usize,
    sum: Vec<f64>,
    sum_squares: Vec<f64>,
}

impl LoadStatistics {
    pub(super) fn new(tyres: usize) -> Self {
        Self {
            samples: 0,
            sum: vec![0.0; tyres],
            sum_squares: vec![0.0; tyres],
        }
    }

    pub(super) fn add(&mut self, forces_n: &[f64], static_n: &[f64]) {
        self.samples += 1;
        for (i, (f, fg)) in forces_n.iter().zip(static_n).enumerate() {
            let d = f - fg;
            self.sum[i] += d;
            self.sum_squares[i] += d * d;
        }
    }

    /// `σ / FG` per tyre (population standard deviation); `None` with no samples.
    pub(super) fn coefficients(&self, static_n: &[f64]) -> Option<Vec<f64>> {
        (self.samples > 0).then(|| {
            let n = self.samples as f64;
            self.sum
                .iter()
                .zip(&self.sum_squares)
                .zip(static_n)
                .map(|((s, q), fg)| ((q / n - (s / n) * (s / n)).max(0.0)).sqrt() / fg)
                .collect()
        })
    }
}

/// The state of a wind-free trajectory at one sample: where a gust window branches off.
/// The road inputs at that sample follow from the sample itself, and the sideslip
/// damping from the contact forces, so this is all a run needs to go on exactly as a straight
/// run would.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The sample `n` the state belongs to.
    pub sample: usize,
    pub state: State,
    /// The contact forces at that sample (N).
    pub forces_n: Vec<f64>,
}

/// A full run: histories and summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    pub histories: Histories,
    pub summary: Summary,
}

impl Summary {
    /// The summary before a run's first step: nothing seen yet.
    pub(super) fn before_the_run(contacts: usize, entry: usize, wind: &WindLoads) -> Self {
        Summary {
            min_contact_force_kn: vec![f64::INFINITY; contacts],
            max_abs_yv_m: 0.0,
            max_abs_yaw_rad: 0.0,
            peak_abs_zv_m: 0.0,
            first_crossing: Crossings::default(),
            accident_type: None,
            accident_time_s: None,
            gust_entry_sample: entry,
            steps: 0,
            max_iterations_per_step: 0,
            unconverged_steps: 0,
            relative_wind_speed_ms: wind.relative.speed_ms,
            yaw_angle_deg: wind.relative.yaw_angle_rad.to_degrees(),
            yaw_angle_mirrored: wind.mirrored,
            dynamic_load_coefficient: DynamicLoad::default(),
        }
    }
}
