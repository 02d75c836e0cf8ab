//! The time-stepping loop of one run (docs/model.md §7): from rest (or from a wind-free trajectory's
//! state), Wilson-θ steps with the contact forces iterated to convergence each step, the gust's
//! load from its entry sample on, and the accident criteria checked at each window sample
//! (docs/model.md §1).

// The lane loops `for q in 0..W` index several arrays by the same lane (see the integrator).
#![allow(clippy::needless_range_loop)]

use super::gust::gust_share;
use super::outcome::LoadStatistics;
use super::*;
use crate::model::integrator::{GROUP, GroupTrial, Lane, LaneArray, Lanes, StepFailure};
use crate::model::vehicle::AssembledContact;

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

/// One run of a batch: the model it runs on (its road, wind and criteria: every run of a
/// batch shares the vehicle and the integrator), its speeds and what it covers.
#[derive(Debug, Clone, Copy)]
pub(super) struct LaneSpec<'a> {
    pub model: &'a Model,
    pub speed_kmh: f64,
    pub gust_ms: f64,
    pub run: RunSpec<'a>,
}

/// What an observer sees of one run at one sample.
pub(super) struct Sample<'a, const W: usize> {
    lanes: &'a Lanes<W>,
    slot: usize,
    /// The contact forces of every lane.
    forces: &'a LaneArray<W>,
    contacts: usize,
}

impl<const W: usize> Sample<'_, W> {
    /// DOF `i`'s displacement.
    pub fn u(&self, i: usize) -> f64 {
        self.lanes.u(self.slot, i)
    }

    /// The whole state.
    pub fn state(&self) -> State {
        self.lanes.state(self.slot)
    }

    /// Contact `c`'s vertical force (N).
    pub fn force_n(&self, c: usize) -> f64 {
        self.forces.get(self.slot, c)
    }

    /// Every contact force (N).
    pub fn forces_n(&self) -> Vec<f64> {
        (0..self.contacts).map(|c| self.force_n(c)).collect()
    }
}

/// The state of one run in a batch beside the integrator's lanes: where it is, its loads
/// and what its window has shown so far.
struct LaneRun<'a> {
    /// Its index among the batch's specs.
    index: usize,
    model: &'a Model,
    uv: f64,
    gust_ms: f64,
    gust: &'a Gust,
    entry: usize,
    last: usize,
    /// The sample its state belongs to.
    sample: usize,
    stop_at_accident: bool,
    /// The generalised force of the full gust.
    wind: Vec<f64>,
    /// Each tyre's road height at the start, which heights are measured from.
    start_heights: [f64; MAX_VARIABLE],
    /// The road's force at the start and at the end of the coming step.
    road_t: Vec<f64>,
    road_t1: Vec<f64>,
    summary: Summary,
    run_in_loads: LoadStatistics,
    window_loads: LoadStatistics,
    /// A run-in's loads count when the run starts from rest and has a gust: a wind-free
    /// trajectory (the sampler's hot path) keeps only its states.
    count_run_in: bool,
    lifted_samples: usize,
    done: bool,
}

impl LaneRun<'_> {
    /// Time of a sample from the gust entry (s).
    fn time_s(&self, sample: usize, dt: f64) -> f64 {
        (sample as f64 - self.entry as f64) * dt
    }

    /// Each tyre's road height relative to the start and its rate at `sample` ([`road_inputs`]).
    fn road_inputs(&self, sample: usize, dt: f64, zc: &mut [f64], rate: &mut [f64]) {
        road_inputs(self.model, self.uv, &self.start_heights, sample, dt, zc, rate);
    }
}

/// Each tyre's road height at the start of a run, which its heights are measured from.
pub(super) fn start_heights(model: &Model) -> [f64; MAX_VARIABLE] {
    let mut heights = [0.0; MAX_VARIABLE];
    if let Some(road) = &model.road {
        for (i, c) in model.system.contacts.iter().enumerate() {
            heights[i] = road.height_m(-model.run_in_m + c.x_m);
        }
    }
    heights
}

/// Each tyre's road height relative to `start` ([`start_heights`]) and its rate at `sample`
/// of a run at `uv` m/s with steps of `dt` s, docs/model.md (the road): into `zc` and `rate`,
/// one entry per contact; left as they are on a smooth road.
#[inline(always)]
pub(super) fn road_inputs(
    model: &Model,
    uv: f64,
    start: &[f64; MAX_VARIABLE],
    sample: usize,
    dt: f64,
    zc: &mut [f64],
    rate: &mut [f64],
) {
    if let Some(road) = &model.road {
        let x_cg = -model.run_in_m + uv * sample as f64 * dt;
        for (i, c) in model.system.contacts.iter().enumerate() {
            let twin = model.road_twin[i];
            if twin < i {
                // The other end of an axle: the same height and slope, and the same height at
                // the start ([`start_heights`] reads it at the same distance).
                (zc[i], rate[i]) = (zc[twin], rate[twin]);
                continue;
            }
            let (height, slope) = road.height_and_slope(x_cg + c.x_m);
            zc[i] = height - start[i];
            rate[i] = slope * uv;
        }
    }
}

/// Before step `step_count` of a batch: every 64 steps, each run in progress counts the steps
/// it took since the last check (none before the first) against its model's [`Cancel`], and
/// stops on a cancelled flag or a spent allowance ([`Cancel`] says why 64 at a time).
pub(super) fn check_cancel<'a>(step_count: usize, models: impl Iterator<Item = &'a Model>) -> Result<(), ModelError> {
    if step_count.is_multiple_of(64) {
        let per_run = if step_count == 0 { 0 } else { 64 };
        for model in models {
            model.cancel.check(per_run)?;
        }
    }
    Ok(())
}

/// The most runs advanced together in one batch: 32 lanes keep a step's arrays (about 40 kB
/// for the truck) in the first-level cache.
const MAX_LANES: usize = 32;

/// The fewest runs a batch is cut to when spreading runs over threads: below 8 the loops
/// over lanes are too short to gain from SIMD.
const MIN_LANES: usize = 8;

/// How many of `runs` runs one batch takes: the runs spread evenly over rayon's threads, but
/// at least [`MIN_LANES`] and at most [`MAX_LANES`] a batch.
pub(super) fn lanes_per_batch(runs: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    runs.div_ceil(threads).clamp(MIN_LANES, MAX_LANES)
}

/// Runs every spec, in batches of up to [`MAX_LANES`] spread over rayon's threads; returns
/// each run's summary and what `observer(index)` made of its samples, in the specs' order.
pub(super) fn run_all<O, T>(
    specs: &[LaneSpec<'_>],
    observer: impl Fn(usize) -> O + Sync,
) -> Result<Vec<(Summary, T)>, ModelError>
where
    O: Observer<Output = T>,
    T: Send,
{
    use rayon::prelude::*;
    let per_batch = lanes_per_batch(specs.len());
    let batches: Vec<Vec<(Summary, T)>> = specs
        .par_chunks(per_batch)
        .enumerate()
        .map(|(b, chunk)| {
            let mut observers: Vec<O> = (0..chunk.len()).map(|i| observer(b * per_batch + i)).collect();
            // A run alone is a group of one: it pays for no lanes it does not use.
            let summaries = if chunk.len() == 1 {
                run_alone(chunk, |lane, sample, t, s| observers[lane].observe(sample, t, s))?
            } else {
                run_group_lanes(chunk, |lane, sample, t, s| observers[lane].observe(sample, t, s))?
            };
            Ok(summaries
                .into_iter()
                .zip(observers.into_iter().map(O::finish))
                .collect())
        })
        .collect::<Result<_, ModelError>>()?;
    Ok(batches.into_iter().flatten().collect())
}

/// [`run_lanes`] in groups of [`GROUP`] lanes, with the 256-bit vector instructions of AVX2
/// where the processor has them: a group's quantity is then one register instead of two.
/// AVX2 alone adds no fused multiply-add, so every operation rounds as it does without it and
/// the answers are the same to the last bit.
fn run_group_lanes<F>(specs: &[LaneSpec<'_>], observe: F) -> Result<Vec<Summary>, ModelError>
where
    F: FnMut(usize, usize, f64, &Sample<'_, GROUP>),
{
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has just been seen to support AVX2, the only feature the
        // function is compiled for beyond the baseline.
        return unsafe { run_lanes_avx2(specs, observe) };
    }
    run_lanes::<GROUP, F>(specs, observe)
}

/// [`run_lanes`] for a run alone (a group of one), with AVX2 where the processor has it:
/// its three-operand instructions save the copies between registers that SSE2's two-operand
/// ones need (no fused multiply-add: the same roundings).
pub(super) fn run_alone<F>(specs: &[LaneSpec<'_>], observe: F) -> Result<Vec<Summary>, ModelError>
where
    F: FnMut(usize, usize, f64, &Sample<'_, 1>),
{
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: as in `run_group_lanes`.
        return unsafe { run_alone_avx2(specs, observe) };
    }
    run_lanes::<1, F>(specs, observe)
}

/// [`run_lanes`] of one lane compiled for AVX2 ([`run_alone`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_alone_avx2<F>(specs: &[LaneSpec<'_>], observe: F) -> Result<Vec<Summary>, ModelError>
where
    F: FnMut(usize, usize, f64, &Sample<'_, 1>),
{
    run_lanes::<1, F>(specs, observe)
}

/// [`run_lanes`] compiled for AVX2 ([`run_group_lanes`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_lanes_avx2<F>(specs: &[LaneSpec<'_>], observe: F) -> Result<Vec<Summary>, ModelError>
where
    F: FnMut(usize, usize, f64, &Sample<'_, GROUP>),
{
    run_lanes::<GROUP, F>(specs, observe)
}

/// What watches one run's samples and what it makes of them.
pub(super) trait Observer {
    type Output;
    fn observe<const W: usize>(&mut self, sample: usize, time_s: f64, s: &Sample<'_, W>);
    fn finish(self) -> Self::Output;
}

/// An observer that keeps nothing.
pub(super) struct Unobserved;

impl Observer for Unobserved {
    type Output = ();
    fn observe<const W: usize>(&mut self, _: usize, _: f64, _: &Sample<'_, W>) {}
    fn finish(self) {}
}

/// The time-stepping loop (Wilson-θ steps, the contact forces iterated each step) for a batch of runs of one vehicle (every spec's
/// model the same vehicle and integrator, on its own road, at its own speeds, gust and
/// window), advanced together so that the integrator's algebra runs across them;
/// `observe(lane, n, t, sample)` sees every sample of every run. Returns the summaries in the
/// specs' order. A run's answer is the same in any batch: this is also the single run.
/// Inlined into its callers, so that [`run_lanes_avx2`] compiles all of it for AVX2.
#[inline(always)]
pub(super) fn run_lanes<const W: usize, F>(specs: &[LaneSpec<'_>], mut observe: F) -> Result<Vec<Summary>, ModelError>
where
    F: FnMut(usize, usize, f64, &Sample<'_, W>),
{
    let Some(first) = specs.first() else {
        return Ok(Vec::new());
    };
    let model0 = first.model;
    let sys = &model0.system;
    let integrator = &model0.integrator;
    let (n, nc) = (sys.dofs(), sys.contacts.len());
    let settings = integrator.settings();
    let dt = settings.dt_s;
    for spec in specs {
        check_run_inputs(spec.speed_kmh, spec.gust_ms)?;
        let m = spec.model;
        let shared =
            std::ptr::eq(m, model0) || (m.integrator.same_system(integrator) && m.system.contacts == sys.contacts);
        if !shared {
            return Err(ModelError::InvalidVehicle(
                "the runs of one batch must share the vehicle and the integrator".into(),
            ));
        }
    }
    let coupling = road_coupling(sys);
    let capacity = specs.len();
    let mut lanes = Lanes::<W>::new(integrator, capacity);
    // Per lane: the road inputs at the end of the coming step, the contact forces (trial
    // ones while a step iterates), and the sideslip damping per newton of contact force.
    let mut zc1 = LaneArray::<W>::new(nc, capacity);
    let mut rate1 = LaneArray::<W>::new(nc, capacity);
    let mut forces = LaneArray::<W>::new(nc, capacity);
    let mut slip_per_n = LaneArray::<W>::new(1, capacity);
    let mut runs: Vec<LaneRun<'_>> = Vec::with_capacity(capacity);
    let mut results: Vec<Option<Summary>> = vec![None; capacity];
    let mut zc = [0.0; MAX_VARIABLE];
    let mut rate = [0.0; MAX_VARIABLE];
    for (index, spec) in specs.iter().enumerate() {
        let model = spec.model;
        let uv = spec.speed_kmh / 3.6;
        let gust = spec.run.gust;
        // No entry: a wind-free trajectory, whose "entry" lies beyond its last sample.
        let entry = spec.run.entry.unwrap_or(usize::MAX);
        let first_sample = spec.run.start.map_or(0, |s| s.sample);
        // Wind: the generalised force vector once the gust acts (the aerodynamic loads on the body's DOFs).
        let (wind, relative) = model.wind_vector(uv, spec.gust_ms, gust.direction_rad)?;
        let start_heights = start_heights(model);
        let count_run_in = spec.run.start.is_none() && spec.run.entry.is_some();
        let mut run = LaneRun {
            index,
            model,
            uv,
            gust_ms: spec.gust_ms,
            gust,
            entry,
            last: spec.run.last,
            sample: first_sample,
            stop_at_accident: spec.run.stop_at_accident,
            wind,
            start_heights,
            road_t: vec![0.0; n],
            road_t1: vec![0.0; n],
            summary: Summary::before_the_run(nc, entry, &relative),
            run_in_loads: LoadStatistics::new(nc),
            window_loads: LoadStatistics::new(nc),
            count_run_in,
            lifted_samples: 0,
            done: first_sample >= spec.run.last,
        };
        run.road_inputs(first_sample, dt, &mut zc, &mut rate);
        // From rest in static equilibrium (docs/model.md §7), or from a trajectory's state.
        let (state, start_forces) = match spec.run.start {
            Some(s) => (s.state.clone(), s.forces_n.clone()),
            None => at_rest(sys, &zc[..nc], &rate[..nc]),
        };
        let slip = model.sideslip_coefficient / uv;
        let coeffs: Vec<f64> = start_forces.iter().map(|f| slip * f.max(0.0)).collect();
        road_force(&coupling, &zc[..nc], &rate[..nc], &mut run.road_t);
        let slot = lanes.push(&state, &coeffs);
        slip_per_n.set(slot, 0, slip);
        for (c, f) in start_forces.iter().enumerate() {
            forces.set(slot, c, *f);
        }
        if run.count_run_in {
            run.run_in_loads.add(&start_forces, &model.static_loads_n);
        }
        let sample = Sample {
            lanes: &lanes,
            slot,
            forces: &forces,
            contacts: nc,
        };
        observe(index, first_sample, run.time_s(first_sample, dt), &sample);
        runs.push(run);
    }
    let mut step_count = 0usize;
    let mut lane_forces = [0.0; MAX_VARIABLE];
    loop {
        // Runs that have ended leave the batch: the last lane moves into their slot.
        let mut slot = lanes.len();
        while slot > 0 {
            slot -= 1;
            if runs[slot].done {
                let last = lanes.len() - 1;
                for array in [&mut zc1, &mut rate1, &mut forces, &mut slip_per_n] {
                    array.move_lane(last, slot);
                }
                lanes.swap_remove(slot);
                let mut run = runs.swap_remove(slot);
                run.summary.dynamic_load_coefficient =
                    run.model
                        .dynamic_load(&run.run_in_loads, &run.window_loads, run.count_run_in);
                results[run.index] = Some(run.summary);
            }
        }
        if lanes.is_empty() {
            break;
        }
        check_cancel(step_count, runs.iter().map(|run| run.model))?;
        step_count += 1;
        for (slot, run) in runs.iter_mut().enumerate() {
            let step = run.sample;
            run.road_inputs(step + 1, dt, &mut zc, &mut rate);
            for c in 0..nc {
                zc1.set(slot, c, zc[c]);
                rate1.set(slot, c, rate[c]);
            }
            road_force(&coupling, &zc[..nc], &rate[..nc], &mut run.road_t1);
            // The gust's share at a sample: the gust's load is full from the entry sample n_e on, with
            // the state at n_e the one reached before the gust, so a step n → n+1 has it at
            // both ends when n ≥ n_e; a rising gust follows its shape sample by sample.
            let (f_t, f_t1) = gust_share(run.gust.shape, run.entry, dt, step);
            let (load_t, load_t1, q) = lanes.loads_mut(slot);
            if f_t.fract() == 0.0 && f_t1.fract() == 0.0 {
                for r in 0..n {
                    load_t[r][q] = run.road_t[r] + f_t * run.wind[r];
                    load_t1[r][q] = run.road_t1[r] + f_t1 * run.wind[r];
                }
            } else {
                let (w_t, w_t1) = run
                    .model
                    .rising_loads(run.uv, run.gust_ms, run.gust.direction_rad, (f_t, f_t1))?;
                for r in 0..n {
                    load_t[r][q] = run.road_t[r] + w_t[r];
                    load_t1[r][q] = run.road_t1[r] + w_t1[r];
                }
            }
            // Without wind at either end of the step nothing moves sideways: the first solve
            // stands once the sideslip damping's force is seen not to move (the integrator's
            // `accept_unmoved`), which halves the cost of a rough road's run-in.
            lanes.set_accept_unmoved(slot, f_t == 0.0 && f_t1 == 0.0);
        }
        integrator
            .step(&mut lanes, |group, trial, new_coeffs, change| {
                let (zc, rate) = (zc1.group(group), rate1.group(group));
                let slip = slip_per_n.group(group)[0];
                let lane_f = forces.group_mut(group);
                for (c, contact) in sys.contacts.iter().enumerate() {
                    contact_forces(
                        contact,
                        trial,
                        (zc[c], rate[c]),
                        &mut lane_f[c],
                        &mut new_coeffs[c],
                        slip,
                        change,
                    );
                }
            })
            .map_err(|failure| match failure {
                StepFailure::Singular { .. } => ModelError::SingularSystem {
                    dt_s: dt,
                    theta: settings.theta,
                },
                StepFailure::NonFinite { lane } => ModelError::NonFinite {
                    time_s: runs[lane].time_s(runs[lane].sample + 1, dt),
                },
            })?;
        for (slot, run) in runs.iter_mut().enumerate() {
            let iterations = lanes.iterations(slot);
            let s = &mut run.summary;
            s.steps += 1;
            s.max_iterations_per_step = s.max_iterations_per_step.max(iterations.count);
            s.unconverged_steps += usize::from(!iterations.converged);
            std::mem::swap(&mut run.road_t, &mut run.road_t1);
            run.sample += 1;
            let sample = run.sample;
            for (c, f) in lane_forces[..nc].iter_mut().enumerate() {
                *f = forces.get(slot, c);
            }
            let view = Sample {
                lanes: &lanes,
                slot,
                forces: &forces,
                contacts: nc,
            };
            observe(run.index, sample, run.time_s(sample, dt), &view);
            let static_loads = &run.model.static_loads_n;
            if sample <= run.entry {
                if run.count_run_in {
                    run.run_in_loads.add(&lane_forces[..nc], static_loads);
                }
            } else {
                run.window_loads.add(&lane_forces[..nc], static_loads);
                let t = run.time_s(sample, dt);
                let accident = run.model.check(
                    &lanes,
                    slot,
                    &lane_forces[..nc],
                    t,
                    &mut run.lifted_samples,
                    &mut run.summary,
                );
                if accident && run.stop_at_accident {
                    run.done = true;
                }
            }
            run.done |= sample >= run.last;
        }
    }
    Ok(results.into_iter().map(|s| s.expect("every run ends")).collect())
}

/// The vertical contact force of one contact in every lane of a group's trial (the tyre's linear spring and damper on its support's deflection), its
/// change from the last trial into `change`, and the sideslip damping it implies into
/// `coeffs`; a lane's force is kept only while it is pending.
#[inline(always)]
fn contact_forces<const W: usize>(
    contact: &AssembledContact,
    trial: &GroupTrial<'_, W>,
    (zc, rate): (Lane<W>, Lane<W>),
    forces: &mut Lane<W>,
    coeffs: &mut Lane<W>,
    slip_per_n: Lane<W>,
    change: &mut Lane<W>,
) {
    let mut d = [0.0; W];
    let mut dd = [0.0; W];
    for q in 0..W {
        d[q] = contact.support_road * zc[q];
        dd[q] = contact.support_road * rate[q];
    }
    for &(i, b) in &contact.support_b {
        for q in 0..W {
            d[q] += b * trial.u[i][q];
            dd[q] += b * trial.v[i][q];
        }
    }
    for q in 0..W {
        let f = contact.static_load_n - contact.support_k * d[q] - contact.support_c * dd[q];
        change[q] = change[q].max((f - forces[q]).abs());
        if trial.pending[q] {
            forces[q] = f;
        }
        coeffs[q] = slip_per_n[q] * f.max(0.0);
    }
}

impl Model {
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

    /// The generalised force vector of a gust of `speed_ms` in the gust's direction (docs/model.md §8).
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

    /// The wind's generalised forces at both ends of a step while a gust rises: its speed,
    /// not its load, scales (the dynamic pressure and the yaw angle both change). Kept out of
    /// the stepping loop.
    #[inline(never)]
    fn rising_loads(
        &self,
        uv: f64,
        gust_ms: f64,
        direction_rad: f64,
        (f_t, f_t1): (f64, f64),
    ) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let (w_t, _) = self.wind_vector(uv, f_t * gust_ms, direction_rad)?;
        let (w_t1, _) = self.wind_vector(uv, f_t1 * gust_ms, direction_rad)?;
        Ok((w_t, w_t1))
    }

    /// Updates the summary with one window sample; returns whether an accident has occurred.
    /// `lifted_samples` counts the consecutive window samples the overturning condition has
    /// held (the `min_lift_s` rule).
    fn check<const W: usize>(
        &self,
        lanes: &Lanes<W>,
        slot: usize,
        forces: &[f64],
        t: f64,
        lifted_samples: &mut usize,
        s: &mut Summary,
    ) -> bool {
        let sys = &self.system;
        let c = &self.criteria;
        let yv = sys.body.sway.map_or(0.0, |i| lanes.u(slot, i));
        let yaw = sys.body.yaw.map_or(0.0, |i| lanes.u(slot, i));
        let zv = sys.body.heave.map_or(0.0, |i| lanes.u(slot, i));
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
        // The earliest criterion wins; at the same sample the order is o, s, r (docs/model.md §1).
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
pub(super) fn check_run_inputs(speed_kmh: f64, gust_ms: f64) -> Result<(), ModelError> {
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

/// The road's generalised force from the tyres' road inputs (`coupling`: [`road_coupling`]).
fn road_force(coupling: &[(usize, usize, f64, f64)], zc: &[f64], rate: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for &(r, i, k, c) in coupling {
        out[r] += k * zc[i] + c * rate[i];
    }
}

/// The road coupling's non-zero entries: (DOF, contact, per metre, per m/s).
pub(super) fn road_coupling(sys: &AssembledSystem) -> Vec<(usize, usize, f64, f64)> {
    let (n, nc) = (sys.dofs(), sys.contacts.len());
    (0..n)
        .flat_map(|r| (0..nc).map(move |i| (r, i)))
        .map(|(r, i)| (r, i, sys.road_stiffness[(r, i)], sys.road_damping[(r, i)]))
        .filter(|&(_, _, k, c)| k != 0.0 || c != 0.0)
        .collect()
}

/// The state at rest in static equilibrium (docs/model.md §7: every displacement zero) and its contact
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
