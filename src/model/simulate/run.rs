//! The time-stepping loop of one run (SPEC §7): from rest (or from a wind-free trajectory's
//! state), Wilson-θ steps with the contact forces iterated to convergence each step, the gust's
//! load from its entry sample on, and the accident criteria checked at each window sample
//! (SPEC §1).

use super::gust::gust_share;
use super::outcome::LoadStatistics;
use super::*;

/// What one pass of the time-stepping loop covers.
#[derive(Debug, Clone, Copy)]
pub(super) struct RunSpec<'a> {
    /// The gust's direction and shape.
    pub gust: &'a Gust,
    /// The gust-entry sample `n_e`; `None` for a wind-free trajectory.
    pub entry: Option<usize>,
    /// The last sample to reach.
    pub last: usize,
    /// Start from this trajectory state instead of from rest at sample 0.
    pub start: Option<&'a Snapshot>,
    /// End the run at the first accident (a search); else run the whole window (a simulation).
    pub stop_at_accident: bool,
}

impl Model {
    /// The time-stepping loop; `observe(n, t, state, contact_forces_n)` sees every sample.
    pub(super) fn run<F>(
        &self,
        speed_kmh: f64,
        gust_ms: f64,
        spec: RunSpec<'_>,
        mut observe: F,
    ) -> Result<Summary, ModelError>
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
