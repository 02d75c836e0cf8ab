//! One run of the vehicle through the gust (SPEC §7).
//!
//! The centre of gravity starts `run_in_m` (50 m) before the gust at rest in static equilibrium
//! and drives at constant speed over the road without wind; at sample
//! `n_e = ⌈run_in/(Uv Δt) − 10⁻⁹⌉` it enters the gust. On a smooth road nothing moves before
//! the gust, so the run-in is skipped (`n_e = 0`). The wind load is zero for samples `n < n_e`
//! and full from `n_e` on, and the state at `n_e` is the one reached before the gust, so the
//! step `n → n+1` carries the full load at both ends exactly when `n ≥ n_e`. The accident
//! window is the samples `n_e + 1 … n_e + N`, `N = round(T/Δt)`, reported at times
//! `(n − n_e) Δt` from the gust entry.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use super::accident::{AccidentType, Criteria, OverturningRule};
use super::aero::{Aero, WindLoads};
use super::error::ModelError;
use super::integrator::{MAX_VARIABLE, State, WilsonSettings, WilsonTheta};
use super::road::RoadProfile;
use super::vehicle::{AssembledSystem, Dof, Vehicle};

/// Distance of the centre of gravity from the gust at the start of a run on a rough road (m).
pub const DEFAULT_RUN_IN_M: f64 = 50.0;

/// The vehicle on road realisation `r = 0, 1, …` (the same vehicle on the seed `s₀ + r`): what
/// the Monte Carlo and crossing samplers run on, from any thread.
pub trait RoadModels: Fn(u64) -> Result<Model, ModelError> + Sync {}

impl<F: Fn(u64) -> Result<Model, ModelError> + Sync> RoadModels for F {}

/// A vehicle on a road in a wind, ready to be run at any speed.
///
/// Building one assembles the matrices and inverts the Wilson-θ effective stiffness once; every
/// run, at any vehicle or gust speed, reuses them.
#[derive(Debug, Clone)]
pub struct Model {
    system: AssembledSystem,
    integrator: WilsonTheta,
    sideslip_coefficient: f64,
    reference_area_m2: f64,
    reference_height_m: f64,
    aero: Aero,
    criteria: Criteria,
    road: Option<Arc<RoadProfile>>,
    run_in_m: f64,
    cancel: Cancel,
    gust: Gust,
    /// The contacts on each side (y < 0, y > 0), for the `windward_side` overturning rule.
    sides: [Vec<usize>; 2],
    /// Each contact's static share FG_i (N).
    static_loads_n: Vec<f64>,
    mirror_symmetric: bool,
}

/// A flag that stops runs in progress, shared between the caller and the runs.
///
/// A run checks it every 64 steps and ends with [`ModelError::Cancelled`]: this is how a
/// service frees a worker whose request has run out of time.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag that is not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every run that shares this flag to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether the flag is set.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// How the gust arrives. The paper's is a sharp-edged step, which it notes is conservative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum GustShape {
    /// Full at once from the gust entry (SPEC §7).
    #[default]
    Step,
    /// The gust speed rises linearly to full over `rise_s`.
    Ramp { rise_s: f64 },
    /// The gust speed rises as `½(1 − cos(π t/rise_s))` to full over `rise_s`.
    OneMinusCos { rise_s: f64 },
}

impl GustShape {
    /// The share of the full gust speed at `t_s` after the gust entry (0 before it).
    pub fn factor(&self, t_s: f64) -> f64 {
        match *self {
            GustShape::Step => f64::from(u8::from(t_s >= 0.0)),
            _ if t_s <= 0.0 => 0.0,
            GustShape::Ramp { rise_s } => (t_s / rise_s).min(1.0),
            GustShape::OneMinusCos { rise_s } if t_s < rise_s => {
                0.5 * (1.0 - (std::f64::consts::PI * t_s / rise_s).cos())
            }
            GustShape::OneMinusCos { .. } => 1.0,
        }
    }
}

/// The gust: its direction of travel (see [`crate::model::aero::relative_wind_at`]) and shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gust {
    /// From the vehicle's heading toward +y; π/2 is the paper's crosswind.
    pub direction_rad: f64,
    pub shape: GustShape,
}

impl Default for Gust {
    fn default() -> Self {
        Self {
            direction_rad: crate::model::aero::CROSSWIND_RAD,
            shape: GustShape::Step,
        }
    }
}

/// What one pass of the time-stepping loop covers.
#[derive(Debug, Clone, Copy)]
struct RunSpec<'a> {
    /// The gust's direction and shape.
    gust: &'a Gust,
    /// The gust-entry sample `n_e`; `None` for a wind-free trajectory.
    entry: Option<usize>,
    /// The last sample to reach.
    last: usize,
    /// Start from this trajectory state instead of from rest at sample 0.
    start: Option<&'a Snapshot>,
    stop_at_accident: bool,
}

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
    /// Each history's output label (`y_v_m`, `phi_v_rad`, …; [`AssembledSystem::dof_names`]).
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
/// a stretch of the run, the figure road-vehicle engineers check first (SPEC §6 quotes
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
struct LoadStatistics {
    samples: usize,
    sum: Vec<f64>,
    sum_squares: Vec<f64>,
}

impl LoadStatistics {
    fn new(tyres: usize) -> Self {
        Self {
            samples: 0,
            sum: vec![0.0; tyres],
            sum_squares: vec![0.0; tyres],
        }
    }

    fn add(&mut self, forces_n: &[f64], static_n: &[f64]) {
        self.samples += 1;
        for (i, (f, fg)) in forces_n.iter().zip(static_n).enumerate() {
            let d = f - fg;
            self.sum[i] += d;
            self.sum_squares[i] += d * d;
        }
    }

    /// `σ / FG` per tyre (population standard deviation); `None` with no samples.
    fn coefficients(&self, static_n: &[f64]) -> Option<Vec<f64>> {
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

/// The state of a wind-free trajectory at one sample: where a gust window branches off
/// (issue 10). The road inputs at that sample follow from the sample itself, and the sideslip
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

impl Model {
    /// Assembles the vehicle and prepares the integrator.
    ///
    /// `road` is `None` for a smooth road; the run-in then is skipped.
    pub fn new(
        vehicle: &Vehicle,
        aero: Aero,
        road: Option<Arc<RoadProfile>>,
        criteria: Criteria,
        solver: WilsonSettings,
        run_in_m: f64,
    ) -> Result<Self, ModelError> {
        criteria.validate()?;
        if !(aero.air_density_kgm3.is_finite() && aero.air_density_kgm3 > 0.0) {
            return Err(ModelError::OutOfRange {
                name: "aero.air_density_kgm3",
                value: aero.air_density_kgm3,
                allowed: "(0, ∞)",
            });
        }
        if !(run_in_m.is_finite() && run_in_m > 0.0) {
            return Err(ModelError::OutOfRange {
                name: "road.run_in_m",
                value: run_in_m,
                allowed: "(0, ∞) m",
            });
        }
        let system = vehicle.assemble()?;
        if system.contacts.len() > MAX_VARIABLE {
            return Err(ModelError::InvalidVehicle(format!(
                "{} contact points; at most {MAX_VARIABLE}",
                system.contacts.len()
            )));
        }
        let sideslip: Vec<usize> = system.contacts.iter().map(|c| c.sideslip_dof).collect();
        let integrator = WilsonTheta::new(&system.mass, &system.damping, &system.stiffness, &sideslip, solver)?;
        let side = |right: bool| -> Vec<usize> {
            (0..system.contacts.len())
                .filter(|&i| (system.contacts[i].y_m > 0.0) == right && system.contacts[i].y_m != 0.0)
                .collect()
        };
        let sides = [side(false), side(true)];
        let static_loads_n = system.contacts.iter().map(|c| c.static_load_n).collect();
        Ok(Self {
            sides,
            static_loads_n,
            mirror_symmetric: vehicle.mirror_symmetric,
            system,
            integrator,
            sideslip_coefficient: vehicle.sideslip_coefficient,
            reference_area_m2: vehicle.reference_area_m2,
            reference_height_m: vehicle.reference_height_m,
            aero,
            criteria,
            road: road.filter(|r| r.heights_m.iter().any(|h| *h != 0.0)),
            run_in_m,
            cancel: Cancel::new(),
            gust: Gust::default(),
        })
    }

    /// The gust's direction and shape (the paper's crosswind step by default).
    pub fn with_gust(mut self, gust: Gust) -> Result<Self, ModelError> {
        if !gust.direction_rad.is_finite() {
            return Err(ModelError::OutOfRange {
                name: "gust.direction",
                value: gust.direction_rad,
                allowed: "a finite angle",
            });
        }
        if let GustShape::Ramp { rise_s } | GustShape::OneMinusCos { rise_s } = gust.shape
            && !(rise_s.is_finite() && rise_s > 0.0)
        {
            return Err(ModelError::OutOfRange {
                name: "gust.rise_time_s",
                value: rise_s,
                allowed: "(0, ∞) s",
            });
        }
        self.gust = gust;
        Ok(self)
    }

    /// Shares a cancellation flag with this model's runs.
    pub fn with_cancel(mut self, cancel: Cancel) -> Self {
        self.cancel = cancel;
        self
    }

    /// The assembled system.
    pub fn system(&self) -> &AssembledSystem {
        &self.system
    }

    /// The accident criteria.
    pub fn criteria(&self) -> &Criteria {
        &self.criteria
    }

    /// Whether a gust toward direction β and one toward −β give mirrored motions and the same
    /// accidents: the vehicle is its own mirror image ([`Vehicle::mirror_symmetric`]), both
    /// wheel tracks see the same road (SPEC §6), and the coefficients depend on |ψ| with the
    /// side force, rolling and yawing moments taking the sign of ψ ([`Aero::coefficients_at`]).
    pub fn is_mirror_symmetric(&self) -> bool {
        self.mirror_symmetric
    }

    /// Whether the road is rough (a run-in is simulated).
    pub fn is_rough(&self) -> bool {
        self.road.is_some()
    }

    /// The road's roughness coefficient (m³/cycle; 0 for a smooth road, NaN if unknown).
    pub fn roughness_coefficient_m3(&self) -> f64 {
        self.road
            .as_ref()
            .map_or(0.0, |r| r.roughness_coefficient_m3.unwrap_or(f64::NAN))
    }

    /// The gust-entry sample at a vehicle speed (SPEC §7).
    pub fn gust_entry_sample(&self, speed_kmh: f64) -> usize {
        if self.road.is_none() {
            return 0;
        }
        let uv = speed_kmh / 3.6;
        (self.run_in_m / (uv * self.integrator.settings().dt_s) - 1e-9)
            .ceil()
            .max(0.0) as usize
    }

    /// The gust's direction and shape.
    pub fn gust(&self) -> Gust {
        self.gust
    }

    /// The integrator's settings.
    pub fn solver(&self) -> WilsonSettings {
        self.integrator.settings()
    }

    /// The samples in the accident window, `N = round(T/Δt)` (SPEC §7).
    pub fn window_samples(&self) -> usize {
        self.criteria.window_samples(self.integrator.settings().dt_s)
    }

    /// The last sample at which a gust may enter at a vehicle speed so that the run, from the
    /// start to the end of its window, drives no stretch of the road twice (the profile is
    /// periodic, [`RoadProfile`]): entries sampled up to it see different road. Unbounded
    /// (`usize::MAX`) on a smooth road; at least the paper's entry, so a road shorter than one
    /// run still gives that entry (driving the profile again).
    pub fn last_entry_sample(&self, speed_kmh: f64) -> usize {
        let Some(road) = &self.road else {
            return usize::MAX;
        };
        let uv = speed_kmh / 3.6;
        let dt = self.integrator.settings().dt_s;
        let (behind, ahead) = self
            .system
            .contacts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c.x_m), hi.max(c.x_m))
            });
        // The front tyres at the window's end at most one period ahead of the rear ones at
        // the start.
        let last_sample = ((road.period_m() - (ahead - behind)) / (uv * dt) - 1e-9).floor();
        let entry = last_sample - self.window_samples() as f64;
        let paper = self.gust_entry_sample(speed_kmh);
        if entry > paper as f64 { entry as usize } else { paper }
    }

    /// A full run with its time histories.
    pub fn simulate(&self, speed_kmh: f64, gust_ms: f64, recording: Recording) -> Result<Simulation, ModelError> {
        self.simulate_entering_at(speed_kmh, gust_ms, self.gust_entry_sample(speed_kmh), recording)
    }

    /// A full run whose gust enters at `entry` rather than at the paper's sample: the same
    /// road driven further before the gust strikes (a straight run of what
    /// [`Model::branch`] computes from a trajectory).
    pub fn simulate_entering_at(
        &self,
        speed_kmh: f64,
        gust_ms: f64,
        entry: usize,
        recording: Recording,
    ) -> Result<Simulation, ModelError> {
        let decimation = recording.decimation.max(1);
        let n_dofs = self.system.dofs();
        let nc = self.system.contacts.len();
        let mut h = Histories {
            time_s: Vec::new(),
            dof_ids: self.system.dof_ids.clone(),
            dof_names: self.system.dof_names.clone(),
            dofs: vec![Vec::new(); n_dofs],
            contact_forces_kn: vec![Vec::new(); nc],
        };
        let last = entry + self.window_samples();
        let first = if recording.include_run_in { 0 } else { entry };
        let spec = RunSpec {
            gust: &self.gust,
            entry: Some(entry),
            last,
            start: None,
            stop_at_accident: false,
        };
        let summary = self.run(speed_kmh, gust_ms, spec, |n, t, s, f| {
            if n >= first && ((n - first) % decimation == 0 || n == last) {
                h.time_s.push(t);
                for (j, series) in h.dofs.iter_mut().enumerate() {
                    series.push(s.u[j]);
                }
                for (i, series) in h.contact_forces_kn.iter_mut().enumerate() {
                    series.push(f[i] / 1000.0);
                }
            }
        })?;
        Ok(Simulation { histories: h, summary })
    }

    /// A run that stops at the first accident: what the accident-speed search needs.
    pub fn outcome(&self, speed_kmh: f64, gust_ms: f64) -> Result<Summary, ModelError> {
        self.outcome_entering_at(speed_kmh, gust_ms, self.gust_entry_sample(speed_kmh))
    }

    /// [`Model::outcome`] with the gust entering at sample `entry`.
    pub fn outcome_entering_at(&self, speed_kmh: f64, gust_ms: f64, entry: usize) -> Result<Summary, ModelError> {
        let spec = RunSpec {
            gust: &self.gust,
            entry: Some(entry),
            last: entry + self.window_samples(),
            start: None,
            stop_at_accident: true,
        };
        self.run(speed_kmh, gust_ms, spec, |_, _, _, _| {})
    }

    /// The wind-free trajectory at a vehicle speed, from rest at sample 0 to the last of
    /// `samples` (ascending), with its state at each of them: the gust windows of every entry
    /// point, gust speed and direction branch from these (issue 10).
    pub fn wind_free_snapshots(&self, speed_kmh: f64, samples: &[usize]) -> Result<Vec<Snapshot>, ModelError> {
        let Some(&last) = samples.last() else {
            return Ok(Vec::new());
        };
        let mut snapshots = Vec::with_capacity(samples.len());
        let mut next = 0;
        let spec = RunSpec {
            gust: &self.gust,
            entry: None,
            last,
            start: None,
            stop_at_accident: false,
        };
        self.run(speed_kmh, 0.0, spec, |n, _, state, forces| {
            while next < samples.len() && samples[next] == n {
                snapshots.push(Snapshot {
                    sample: n,
                    state: state.clone(),
                    forces_n: forces.to_vec(),
                });
                next += 1;
            }
        })?;
        Ok(snapshots)
    }

    /// The accident window of a gust entering at `from.sample`, run on from that state of
    /// the wind-free trajectory: equal, to round-off, to a straight run from rest with the gust
    /// entering there ([`Model::outcome_entering_at`]). `gust` gives the direction and shape
    /// (the model's own by default), so one trajectory serves every gust.
    pub fn branch(&self, from: &Snapshot, speed_kmh: f64, gust_ms: f64, gust: &Gust) -> Result<Summary, ModelError> {
        let spec = RunSpec {
            gust,
            entry: Some(from.sample),
            last: from.sample + self.window_samples(),
            start: Some(from),
            stop_at_accident: true,
        };
        self.run(speed_kmh, gust_ms, spec, |_, _, _, _| {})
    }

    /// The time-stepping loop; `observe(n, t, state, contact_forces_n)` sees every sample.
    fn run<F>(&self, speed_kmh: f64, gust_ms: f64, spec: RunSpec<'_>, mut observe: F) -> Result<Summary, ModelError>
    where
        F: FnMut(usize, f64, &State, &[f64]),
    {
        check_run_inputs(speed_kmh, gust_ms)?;
        let sys = &self.system;
        let n = sys.dofs();
        let nc = sys.contacts.len();
        let dt = self.integrator.settings().dt_s;
        let uv = speed_kmh / 3.6;
        let gust = spec.gust;
        // No entry: a wind-free trajectory, whose "entry" lies beyond its last sample.
        let entry = spec.entry.unwrap_or(usize::MAX);
        let total = spec.last;
        let first_step = spec.start.map_or(0, |s| s.sample);

        // Wind: the generalised force vector once the gust acts (SPEC §8).
        let (wind, relative) = self.wind_vector(uv, gust_ms, gust.direction_rad)?;
        // The gust's share at a sample: the step of SPEC §7 is full from n_e on, with the state
        // at n_e the one reached before the gust, so a step n → n+1 has it at both ends when
        // n ≥ n_e; a rising gust follows its shape sample by sample.
        let share = |step: usize| gust_share(gust.shape, entry, dt, step);

        // Road: each tyre's height relative to its height at the start (SPEC §6).
        let x_start = -self.run_in_m;
        let start_heights: Vec<f64> = match &self.road {
            Some(road) => sys.contacts.iter().map(|c| road.height_m(x_start + c.x_m)).collect(),
            None => vec![0.0; nc],
        };
        let road_inputs = |sample: usize, zc: &mut [f64], rate: &mut [f64]| {
            if let Some(road) = &self.road {
                let x_cg = x_start + uv * sample as f64 * dt;
                for (i, c) in sys.contacts.iter().enumerate() {
                    zc[i] = road.height_m(x_cg + c.x_m) - start_heights[i];
                    rate[i] = road.slope(x_cg + c.x_m) * uv;
                }
            }
        };
        let coupling = road_coupling(sys);
        let road_force = |zc: &[f64], rate: &[f64], out: &mut [f64]| {
            out.fill(0.0);
            for &(r, i, k, c) in &coupling {
                out[r] += k * zc[i] + c * rate[i];
            }
        };
        let sideslip = |force_n: f64| self.sideslip_coefficient * force_n.max(0.0) / uv;

        let mut integrator = self.integrator.clone();
        let mut zc = vec![0.0; nc];
        let mut rate = vec![0.0; nc];
        let mut zc1 = vec![0.0; nc];
        let mut rate1 = vec![0.0; nc];
        road_inputs(first_step, &mut zc, &mut rate);
        // From rest in static equilibrium (SPEC §7), or from a trajectory's state.
        let (mut state, mut forces) = match spec.start {
            Some(s) => (s.state.clone(), s.forces_n.clone()),
            None => at_rest(sys, &zc, &rate),
        };
        let mut trial_forces = forces.clone();
        let mut coeffs: Vec<f64> = forces.iter().map(|f| sideslip(*f)).collect();
        // Road forces at both ends of the step; the one at the end becomes the next start.
        let mut road_t = vec![0.0; n];
        let mut road_t1 = vec![0.0; n];
        road_force(&zc, &rate, &mut road_t);
        let mut load_t = vec![0.0; n];
        let mut load_t1 = vec![0.0; n];

        let mut summary = Summary::before_the_run(nc, entry, &relative);
        let mut run_in_loads = LoadStatistics::new(nc);
        let mut window_loads = LoadStatistics::new(nc);
        // A run-in's loads count when the run starts from rest and has a gust: a wind-free
        // trajectory (the sampler's hot path) keeps only its states.
        let count_run_in = spec.start.is_none() && spec.entry.is_some();
        let mut lifted_samples = 0usize;
        let time = |sample: usize| (sample as f64 - entry as f64) * dt;
        if count_run_in {
            run_in_loads.add(&forces, &self.static_loads_n);
        }
        observe(first_step, time(first_step), &state, &forces);
        for step in first_step..total {
            if step % 64 == 0 && self.cancel.is_cancelled() {
                return Err(ModelError::Cancelled);
            }
            road_inputs(step + 1, &mut zc1, &mut rate1);
            road_force(&zc1, &rate1, &mut road_t1);
            let (f_t, f_t1) = share(step);
            if f_t.fract() == 0.0 && f_t1.fract() == 0.0 {
                for r in 0..n {
                    load_t[r] = road_t[r] + f_t * wind[r];
                    load_t1[r] = road_t1[r] + f_t1 * wind[r];
                }
            } else {
                self.rising_loads(
                    uv,
                    gust_ms,
                    gust.direction_rad,
                    (f_t, f_t1),
                    (&road_t, &road_t1),
                    (&mut load_t, &mut load_t1),
                )?;
            }
            // Without wind at either end of the step nothing moves sideways: the first solve
            // stands once the sideslip damping's force is seen not to move (the integrator's
            // `accept_unmoved`), which halves the cost of a rough road's run-in.
            let wind_free = f_t == 0.0 && f_t1 == 0.0;
            let iterations = integrator.step(
                &mut state,
                &load_t,
                &load_t1,
                &mut coeffs,
                time(step + 1),
                wind_free,
                |trial, c| {
                    let mut change: f64 = 0.0;
                    for (i, contact) in sys.contacts.iter().enumerate() {
                        let f = contact.force_n(&trial.u, &trial.v, zc1[i], rate1[i]);
                        change = change.max((f - trial_forces[i]).abs());
                        trial_forces[i] = f;
                        c[i] = sideslip(f);
                    }
                    change
                },
            )?;
            summary.steps += 1;
            summary.max_iterations_per_step = summary.max_iterations_per_step.max(iterations.count);
            summary.unconverged_steps += usize::from(!iterations.converged);
            forces.copy_from_slice(&trial_forces);
            std::mem::swap(&mut zc, &mut zc1);
            std::mem::swap(&mut rate, &mut rate1);
            std::mem::swap(&mut road_t, &mut road_t1);
            let sample = step + 1;
            observe(sample, time(sample), &state, &forces);
            if sample <= entry {
                if count_run_in {
                    run_in_loads.add(&forces, &self.static_loads_n);
                }
            } else {
                window_loads.add(&forces, &self.static_loads_n);
                if self.check(&state, &forces, time(sample), &mut lifted_samples, &mut summary) && spec.stop_at_accident
                {
                    break;
                }
            }
        }
        summary.dynamic_load_coefficient = self.dynamic_load(&run_in_loads, &window_loads, count_run_in);
        Ok(summary)
    }

    /// The dynamic load coefficients of a run: of its run-in on a rough road when counted, and
    /// of its window.
    fn dynamic_load(&self, run_in: &LoadStatistics, window: &LoadStatistics, run_in_counted: bool) -> DynamicLoad {
        DynamicLoad {
            run_in: (self.road.is_some() && run_in_counted)
                .then(|| run_in.coefficients(&self.static_loads_n))
                .flatten(),
            window: window.coefficients(&self.static_loads_n).unwrap_or_default(),
        }
    }

    /// The generalised force vector of a gust of `speed_ms` in the gust's direction (SPEC §8).
    /// Also returns the loads and the relative wind they come from.
    fn wind_vector(&self, uv: f64, speed_ms: f64, direction_rad: f64) -> Result<(Vec<f64>, WindLoads), ModelError> {
        let sys = &self.system;
        let w = self.aero.wind_loads(
            uv,
            speed_ms,
            direction_rad,
            self.reference_area_m2,
            self.reference_height_m,
        )?;
        let loads = w.loads;
        let mut wind = vec![0.0; sys.dofs()];
        for (dof, value) in [
            (sys.body.sway, loads.sway_n),
            (sys.body.heave, loads.heave_n),
            (sys.body.roll, loads.roll_nm),
            (sys.body.pitch, loads.pitch_nm),
            (sys.body.yaw, loads.yaw_nm),
        ] {
            if let Some(i) = dof {
                wind[i] += value;
            } else if value != 0.0 {
                return Err(ModelError::InvalidVehicle(
                    "the main body lacks a DOF the wind loads".into(),
                ));
            }
        }
        Ok((wind, w))
    }

    /// Loads at both ends of a step while a gust rises: its speed, not its load, scales (the
    /// dynamic pressure and the yaw angle both change). Kept out of the stepping loop.
    #[inline(never)]
    fn rising_loads(
        &self,
        uv: f64,
        gust_ms: f64,
        direction_rad: f64,
        (f_t, f_t1): (f64, f64),
        (road_t, road_t1): (&[f64], &[f64]),
        (load_t, load_t1): (&mut [f64], &mut [f64]),
    ) -> Result<(), ModelError> {
        let (w_t, _) = self.wind_vector(uv, f_t * gust_ms, direction_rad)?;
        let (w_t1, _) = self.wind_vector(uv, f_t1 * gust_ms, direction_rad)?;
        for r in 0..load_t.len() {
            load_t[r] = road_t[r] + w_t[r];
            load_t1[r] = road_t1[r] + w_t1[r];
        }
        Ok(())
    }

    /// Updates the summary with one window sample; returns whether an accident has occurred.
    /// `lifted_samples` counts the consecutive window samples the overturning condition has
    /// held (the `min_lift_s` rule).
    fn check(&self, state: &State, forces: &[f64], t: f64, lifted_samples: &mut usize, s: &mut Summary) -> bool {
        let sys = &self.system;
        let c = &self.criteria;
        let yv = sys.body.sway.map_or(0.0, |i| state.u[i]);
        let yaw = sys.body.yaw.map_or(0.0, |i| state.u[i]);
        let zv = sys.body.heave.map_or(0.0, |i| state.u[i]);
        for (m, f) in s.min_contact_force_kn.iter_mut().zip(forces) {
            *m = m.min(f / 1000.0);
        }
        let unloaded = |i: &usize| forces[*i] <= c.overturning_kn * 1000.0;
        let condition = match c.overturning {
            OverturningRule::AnyTyre => (0..forces.len()).any(|i| unloaded(&i)),
            OverturningRule::WindwardSide => self
                .sides
                .iter()
                .any(|side| !side.is_empty() && side.iter().all(unloaded)),
        };
        *lifted_samples = if condition { *lifted_samples + 1 } else { 0 };
        let lifted = *lifted_samples >= c.lift_samples(self.integrator.settings().dt_s);
        s.max_abs_yv_m = s.max_abs_yv_m.max(yv.abs());
        s.max_abs_yaw_rad = s.max_abs_yaw_rad.max(yaw.abs());
        s.peak_abs_zv_m = s.peak_abs_zv_m.max(zv.abs());
        let met = [
            (AccidentType::Overturning, lifted, &mut s.first_crossing.overturning_s),
            (
                AccidentType::Sideslip,
                yv.abs() > c.sideslip_m,
                &mut s.first_crossing.sideslip_s,
            ),
            (
                AccidentType::Rotation,
                yaw.abs() > c.rotation_rad,
                &mut s.first_crossing.rotation_s,
            ),
        ];
        // The earliest criterion wins; at the same sample the order is o, s, r (SPEC §1).
        for (kind, hit, first) in met {
            if hit && first.is_none() {
                *first = Some(t);
                if s.accident_type.is_none() {
                    s.accident_type = Some(kind);
                    s.accident_time_s = Some(t);
                }
            }
        }
        s.accident_type.is_some()
    }
}

/// Refuses a vehicle speed that is not positive or a gust speed that is negative.
fn check_run_inputs(speed_kmh: f64, gust_ms: f64) -> Result<(), ModelError> {
    if !(speed_kmh.is_finite() && speed_kmh > 0.0) {
        return Err(ModelError::OutOfRange {
            name: "vehicle_speed_kmh",
            value: speed_kmh,
            allowed: "(0, ∞) km/h",
        });
    }
    if !(gust_ms.is_finite() && gust_ms >= 0.0) {
        return Err(ModelError::OutOfRange {
            name: "gust_speed_ms",
            value: gust_ms,
            allowed: "[0, ∞) m/s",
        });
    }
    Ok(())
}

/// The gust's share of its full load at both ends of the step `step → step + 1`. The step of
/// SPEC §7 is full from `entry` on, with the state at `entry` the one reached before the gust,
/// so a step n → n+1 has it at both ends when n ≥ n_e; a rising gust follows its shape sample
/// by sample.
fn gust_share(shape: GustShape, entry: usize, dt: f64, step: usize) -> (f64, f64) {
    match shape {
        GustShape::Step => {
            let on = if step >= entry { 1.0 } else { 0.0 };
            (on, on)
        }
        shape => {
            let t = |k: usize| (k as f64 - entry as f64) * dt;
            (shape.factor(t(step)), shape.factor(t(step + 1)))
        }
    }
}

/// The road coupling's non-zero entries: (DOF, contact, per metre, per m/s).
fn road_coupling(sys: &AssembledSystem) -> Vec<(usize, usize, f64, f64)> {
    let (n, nc) = (sys.dofs(), sys.contacts.len());
    (0..n)
        .flat_map(|r| (0..nc).map(move |i| (r, i)))
        .map(|(r, i)| (r, i, sys.road_stiffness[(r, i)], sys.road_damping[(r, i)]))
        .filter(|&(_, _, k, c)| k != 0.0 || c != 0.0)
        .collect()
}

/// The state at rest in static equilibrium (SPEC §7: every displacement zero) and its contact
/// forces on the road inputs `zc`, `rate`.
fn at_rest(sys: &AssembledSystem, zc: &[f64], rate: &[f64]) -> (State, Vec<f64>) {
    let state = State::zeros(sys.dofs());
    let forces = sys
        .contacts
        .iter()
        .enumerate()
        .map(|(i, c)| c.force_n(&state.u, &state.v, zc[i], rate[i]))
        .collect();
    (state, forces)
}

impl Summary {
    /// The summary before a run's first step: nothing seen yet.
    fn before_the_run(contacts: usize, entry: usize, wind: &WindLoads) -> Self {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::road::{RoadSpec, generate};
    use crate::model::vehicle::{TruckBuilder, TruckDof};

    fn model(road: Option<Arc<RoadProfile>>) -> Model {
        let v = TruckBuilder::new().build().unwrap();
        Model::new(
            &v,
            Aero::default(),
            road,
            Criteria::default(),
            WilsonSettings::default(),
            DEFAULT_RUN_IN_M,
        )
        .unwrap()
    }

    #[test]
    fn no_wind_and_no_roughness_leaves_the_vehicle_at_rest() {
        let s = model(None).simulate(60.0, 0.0, Recording::default()).unwrap();
        for series in &s.histories.dofs {
            assert!(series.iter().all(|x| *x == 0.0));
        }
        let m = model(None);
        for (i, c) in m.system().contacts.iter().enumerate() {
            assert!(
                s.histories.contact_forces_kn[i]
                    .iter()
                    .all(|f| (f - c.static_load_n / 1000.0).abs() < 1e-12)
            );
        }
        assert_eq!(s.summary.accident_type, None);
    }

    #[test]
    fn gust_entry_follows_the_run_in() {
        let road = generate(&RoadSpec {
            roughness_coefficient_m3: 20e-6,
            ..RoadSpec::default()
        })
        .unwrap();
        let m = model(Some(Arc::new(road)));
        // 50 m at 40 km/h and Δt = 5 ms: 50 / (11.11 · 0.005) = 900 exactly.
        assert_eq!(m.gust_entry_sample(40.0), 900);
        assert_eq!(m.gust_entry_sample(45.0), 800);
        assert_eq!(model(None).gust_entry_sample(40.0), 0);
        let s = m
            .simulate(
                40.0,
                20.0,
                Recording {
                    decimation: 10,
                    include_run_in: false,
                },
            )
            .unwrap();
        assert_eq!(s.histories.time_s.first(), Some(&0.0));
        assert!((s.histories.time_s.last().unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(s.summary.steps, 1000);
    }

    /// The smooth-road truck under the paper's step gust blowing toward `direction_deg`.
    fn step_gust_toward_deg(direction_deg: f64) -> Model {
        let gust = Gust {
            direction_rad: direction_deg.to_radians(),
            shape: GustShape::Step,
        };
        model(None).with_gust(gust).unwrap()
    }

    #[test]
    fn the_papers_gust_given_explicitly_changes_nothing() {
        let default = model(None).simulate(40.0, 20.0, Recording::default()).unwrap();
        let explicit = step_gust_toward_deg(90.0)
            .simulate(40.0, 20.0, Recording::default())
            .unwrap();
        for (a, b) in default
            .histories
            .dofs
            .iter()
            .flatten()
            .zip(explicit.histories.dofs.iter().flatten())
        {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-3), "{a} vs {b}");
        }
        assert_eq!(default.summary.accident_type, explicit.summary.accident_type);
    }

    #[test]
    fn a_gust_from_the_other_side_mirrors_the_response() {
        let left = model(None).simulate(60.0, 20.0, Recording::default()).unwrap();
        let right = step_gust_toward_deg(270.0)
            .simulate(60.0, 20.0, Recording::default())
            .unwrap();
        let h = &left.histories;
        let (l, r) = (h.dofs.len(), right.histories.dofs.len());
        assert_eq!(l, r);
        for dof in TruckDof::all() {
            // Lateral motions, roll and yaw change sign; tyres 1↔3 and 2↔4 swap.
            let (mirror, sign) = dof.mirror();
            let (a, b) = (h.dof(dof.dof()).unwrap(), right.histories.dof(mirror.dof()).unwrap());
            for (a, b) in a.iter().zip(b) {
                assert!((a - sign * b).abs() <= 1e-9 * a.abs().max(1e-6), "{dof:?}: {a} vs {b}");
            }
        }
        let (fl, fr) = (&left.summary.min_contact_force_kn, &right.summary.min_contact_force_kn);
        for (i, k) in [(0, 2), (1, 3), (2, 0), (3, 1)] {
            assert!((fl[i] - fr[k]).abs() < 1e-9, "tyre {} vs {}", i + 1, k + 1);
        }
    }

    #[test]
    fn a_rising_gust_is_gentler_than_the_step() {
        assert!((GustShape::OneMinusCos { rise_s: 0.4 }.factor(0.2) - 0.5).abs() < 1e-15);
        assert_eq!(GustShape::Ramp { rise_s: 0.4 }.factor(0.1), 0.25);
        assert_eq!(GustShape::Ramp { rise_s: 0.4 }.factor(-0.1), 0.0);
        assert_eq!(GustShape::OneMinusCos { rise_s: 0.4 }.factor(1.0), 1.0);
        let step = model(None).simulate(40.0, 20.0, Recording::default()).unwrap().summary;
        for shape in [GustShape::Ramp { rise_s: 0.3 }, GustShape::OneMinusCos { rise_s: 0.3 }] {
            let gust = Gust {
                shape,
                ..Gust::default()
            };
            let rising = model(None)
                .with_gust(gust)
                .unwrap()
                .simulate(40.0, 20.0, Recording::default())
                .unwrap()
                .summary;
            assert!(
                rising.min_contact_force_kn[1] > step.min_contact_force_kn[1] + 0.5,
                "{shape:?}"
            );
            assert!(rising.max_abs_yv_m < step.max_abs_yv_m);
        }
        let bad = Gust {
            shape: GustShape::Ramp { rise_s: 0.0 },
            ..Gust::default()
        };
        assert!(matches!(model(None).with_gust(bad), Err(ModelError::OutOfRange { .. })));
    }

    #[test]
    fn a_cancelled_model_stops_with_a_typed_error() {
        let cancel = Cancel::new();
        let m = model(None).with_cancel(cancel.clone());
        assert!(m.outcome(100.0, 20.0).is_ok());
        cancel.cancel();
        assert_eq!(m.outcome(100.0, 20.0).unwrap_err(), ModelError::Cancelled);
    }

    #[test]
    fn the_first_crossing_decides_the_accident_type() {
        // 20 m/s at 120 km/h overturns the paper's truck well inside the window.
        let s = model(None).outcome(120.0, 20.0).unwrap();
        assert_eq!(s.accident_type, Some(AccidentType::Overturning));
        assert_eq!(s.accident_time_s, s.first_crossing.overturning_s);
        assert!(s.steps < 100, "the search run stops at the accident");
    }
}
