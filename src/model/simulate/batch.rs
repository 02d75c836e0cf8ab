//! The time-stepping loop of a batch of runs (docs/model.md §7): from rest (or from a
//! wind-free trajectory's state), Wilson-θ steps with the contact forces iterated to
//! convergence each step, the gust's load from its entry sample on, and the accident criteria
//! checked at each window sample (docs/model.md §1). The runs of a batch share the vehicle and
//! the integrator and advance together, so that the integrator's algebra runs across them.

// The lane loops `for q in 0..W` index several arrays by the same lane (see the integrator).
#![allow(clippy::needless_range_loop)]

use super::gust::gust_share;
use super::outcome::LoadStatistics;
use super::run::{LaneSpec, Sample, check_cancel, check_run_inputs, road_coupling, road_inputs, start_heights};
use super::*;
use crate::model::integrator::{GroupTrial, Lane, LaneArray, Lanes, StepFailure};
use crate::model::vehicle::AssembledContact;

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

/// The time-stepping loop for a batch of runs of one vehicle (every spec's model the same
/// vehicle and integrator, on its own road, at its own speeds, gust and window);
/// `observe(lane, n, t, sample)` sees every sample of every run. Returns the summaries in the
/// specs' order. A run's answer is the same in any batch: this is also the single run.
/// Inlined into its callers, so that an AVX2 caller compiles all of it for AVX2.
#[inline(always)]
pub(super) fn run_lanes<const W: usize, F>(specs: &[LaneSpec<'_>], mut observe: F) -> Result<Vec<Summary>, ModelError>
where
    F: FnMut(usize, usize, f64, &Sample<'_, W>),
{
    let Some(first) = specs.first() else {
        return Ok(Vec::new());
    };
    check_batch(specs, first.model)?;
    let mut batch = Batch::<W>::new(first.model, specs.len());
    for (index, spec) in specs.iter().enumerate() {
        batch.start(index, spec, &mut observe)?;
    }
    let mut step_count = 0usize;
    loop {
        batch.retire_ended();
        if batch.lanes.is_empty() {
            break;
        }
        check_cancel(step_count, batch.runs.iter().map(|run| run.model))?;
        step_count += 1;
        batch.load_step()?;
        batch.step()?;
        batch.record_step(&mut observe);
    }
    Ok(batch.results.into_iter().map(|s| s.expect("every run ends")).collect())
}

/// Refuses a batch whose runs do not share the vehicle and the integrator of `model0`, or
/// whose speeds are out of range.
fn check_batch(specs: &[LaneSpec<'_>], model0: &Model) -> Result<(), ModelError> {
    for spec in specs {
        check_run_inputs(spec.speed_kmh, spec.gust_ms)?;
        let m = spec.model;
        let shared = std::ptr::eq(m, model0)
            || (m.integrator.same_system(&model0.integrator) && m.system.contacts == model0.system.contacts);
        if !shared {
            return Err(ModelError::InvalidVehicle(
                "the runs of one batch must share the vehicle and the integrator".into(),
            ));
        }
    }
    Ok(())
}

/// What the loop works on: the integrator's lanes, and per lane the road inputs at the end of
/// the coming step, the contact forces (trial ones while a step iterates) and the sideslip
/// damping per newton of contact force, beside each run's own state.
struct Batch<'m, const W: usize> {
    sys: &'m AssembledSystem,
    integrator: &'m WilsonTheta,
    /// The road coupling's non-zero entries ([`road_coupling`]).
    coupling: Vec<(usize, usize, f64, f64)>,
    dt: f64,
    lanes: Lanes<W>,
    zc1: LaneArray<W>,
    rate1: LaneArray<W>,
    forces: LaneArray<W>,
    slip_per_n: LaneArray<W>,
    /// The runs still going, in their lanes' order.
    runs: Vec<LaneRun<'m>>,
    /// The summaries of the runs that have ended, in the specs' order.
    results: Vec<Option<Summary>>,
    /// Scratch: one run's road inputs and contact forces.
    zc: [f64; MAX_VARIABLE],
    rate: [f64; MAX_VARIABLE],
    lane_forces: [f64; MAX_VARIABLE],
}

impl<'m, const W: usize> Batch<'m, W> {
    #[inline(always)]
    fn new(model0: &'m Model, capacity: usize) -> Self {
        let sys = &model0.system;
        let nc = sys.contacts.len();
        Batch {
            sys,
            integrator: &model0.integrator,
            coupling: road_coupling(sys),
            dt: model0.integrator.settings().dt_s,
            lanes: Lanes::<W>::new(&model0.integrator, capacity),
            zc1: LaneArray::<W>::new(nc, capacity),
            rate1: LaneArray::<W>::new(nc, capacity),
            forces: LaneArray::<W>::new(nc, capacity),
            slip_per_n: LaneArray::<W>::new(1, capacity),
            runs: Vec::with_capacity(capacity),
            results: vec![None; capacity],
            zc: [0.0; MAX_VARIABLE],
            rate: [0.0; MAX_VARIABLE],
            lane_forces: [0.0; MAX_VARIABLE],
        }
    }

    /// Puts run `index` of the batch in a lane at its first sample, and shows that sample.
    #[inline(always)]
    fn start<F>(&mut self, index: usize, spec: &LaneSpec<'m>, observe: &mut F) -> Result<(), ModelError>
    where
        F: FnMut(usize, usize, f64, &Sample<'_, W>),
    {
        let (n, nc, dt) = (self.sys.dofs(), self.sys.contacts.len(), self.dt);
        let model = spec.model;
        let uv = spec.speed_kmh / 3.6;
        let gust = spec.run.gust;
        // No entry: a wind-free trajectory, whose "entry" lies beyond its last sample.
        let entry = spec.run.entry.unwrap_or(usize::MAX);
        let first_sample = spec.run.start.map_or(0, |s| s.sample);
        // Wind: the generalised force vector once the gust acts (the aerodynamic loads on the body's DOFs).
        let (wind, relative) = model.wind_vector(uv, spec.gust_ms, gust.direction_rad)?;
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
            start_heights: start_heights(model),
            road_t: vec![0.0; n],
            road_t1: vec![0.0; n],
            summary: Summary::before_the_run(nc, entry, &relative),
            run_in_loads: LoadStatistics::new(nc),
            window_loads: LoadStatistics::new(nc),
            count_run_in,
            lifted_samples: 0,
            done: first_sample >= spec.run.last,
        };
        let (zc, rate) = (&mut self.zc, &mut self.rate);
        run.road_inputs(first_sample, dt, zc, rate);
        // From rest in static equilibrium (docs/model.md §7), or from a trajectory's state.
        let (state, start_forces) = match spec.run.start {
            Some(s) => (s.state.clone(), s.forces_n.clone()),
            None => at_rest(self.sys, &zc[..nc], &rate[..nc]),
        };
        let slip = model.sideslip_coefficient / uv;
        let coeffs: Vec<f64> = start_forces.iter().map(|f| slip * f.max(0.0)).collect();
        road_force(&self.coupling, &zc[..nc], &rate[..nc], &mut run.road_t);
        let slot = self.lanes.push(&state, &coeffs);
        self.slip_per_n.set(slot, 0, slip);
        for (c, f) in start_forces.iter().enumerate() {
            self.forces.set(slot, c, *f);
        }
        if run.count_run_in {
            run.run_in_loads.add(&start_forces, &model.static_loads_n);
        }
        let sample = Sample {
            lanes: &self.lanes,
            slot,
            forces: &self.forces,
            contacts: nc,
        };
        observe(index, first_sample, run.time_s(first_sample, dt), &sample);
        self.runs.push(run);
        Ok(())
    }

    /// Runs that have ended leave the batch: the last lane moves into their slot.
    #[inline(always)]
    fn retire_ended(&mut self) {
        let mut slot = self.lanes.len();
        while slot > 0 {
            slot -= 1;
            if self.runs[slot].done {
                let last = self.lanes.len() - 1;
                for array in [&mut self.zc1, &mut self.rate1, &mut self.forces, &mut self.slip_per_n] {
                    array.move_lane(last, slot);
                }
                self.lanes.swap_remove(slot);
                let mut run = self.runs.swap_remove(slot);
                run.summary.dynamic_load_coefficient =
                    run.model
                        .dynamic_load(&run.run_in_loads, &run.window_loads, run.count_run_in);
                self.results[run.index] = Some(run.summary);
            }
        }
    }

    /// Each lane's loads at both ends of the coming step: the road's, and the gust's share.
    #[inline(always)]
    fn load_step(&mut self) -> Result<(), ModelError> {
        let (n, nc, dt) = (self.sys.dofs(), self.sys.contacts.len(), self.dt);
        for (slot, run) in self.runs.iter_mut().enumerate() {
            let step = run.sample;
            run.road_inputs(step + 1, dt, &mut self.zc, &mut self.rate);
            for c in 0..nc {
                self.zc1.set(slot, c, self.zc[c]);
                self.rate1.set(slot, c, self.rate[c]);
            }
            road_force(&self.coupling, &self.zc[..nc], &self.rate[..nc], &mut run.road_t1);
            // The gust's share at a sample: the gust's load is full from the entry sample n_e on, with
            // the state at n_e the one reached before the gust, so a step n → n+1 has it at
            // both ends when n ≥ n_e; a rising gust follows its shape sample by sample.
            let (f_t, f_t1) = gust_share(run.gust.shape, run.entry, dt, step);
            let (load_t, load_t1, q) = self.lanes.loads_mut(slot);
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
            self.lanes.set_accept_unmoved(slot, f_t == 0.0 && f_t1 == 0.0);
        }
        Ok(())
    }

    /// One Wilson-θ step of every lane, the contact forces iterated within it.
    #[inline(always)]
    fn step(&mut self) -> Result<(), ModelError> {
        let (sys, dt) = (self.sys, self.dt);
        let (zc1, rate1, slip_per_n, forces) = (&self.zc1, &self.rate1, &self.slip_per_n, &mut self.forces);
        let runs = &self.runs;
        self.integrator
            .step(&mut self.lanes, |group, trial, new_coeffs, change| {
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
                    theta: self.integrator.settings().theta,
                },
                StepFailure::NonFinite { lane } => ModelError::NonFinite {
                    time_s: runs[lane].time_s(runs[lane].sample + 1, dt),
                },
            })
    }

    /// Each run's new sample: its summary's step counts, its loads, its accident criteria
    /// in the window, and whether it has ended; `observe` sees the sample.
    #[inline(always)]
    fn record_step<F>(&mut self, observe: &mut F)
    where
        F: FnMut(usize, usize, f64, &Sample<'_, W>),
    {
        let (nc, dt) = (self.sys.contacts.len(), self.dt);
        for (slot, run) in self.runs.iter_mut().enumerate() {
            let iterations = self.lanes.iterations(slot);
            let s = &mut run.summary;
            s.steps += 1;
            s.max_iterations_per_step = s.max_iterations_per_step.max(iterations.count);
            s.unconverged_steps += usize::from(!iterations.converged);
            std::mem::swap(&mut run.road_t, &mut run.road_t1);
            run.sample += 1;
            let sample = run.sample;
            let lane_forces = &mut self.lane_forces[..nc];
            for (c, f) in lane_forces.iter_mut().enumerate() {
                *f = self.forces.get(slot, c);
            }
            let view = Sample {
                lanes: &self.lanes,
                slot,
                forces: &self.forces,
                contacts: nc,
            };
            observe(run.index, sample, run.time_s(sample, dt), &view);
            let static_loads = &run.model.static_loads_n;
            if sample <= run.entry {
                if run.count_run_in {
                    run.run_in_loads.add(lane_forces, static_loads);
                }
            } else {
                run.window_loads.add(lane_forces, static_loads);
                let t = run.time_s(sample, dt);
                let accident = run.model.check(
                    &self.lanes,
                    slot,
                    lane_forces,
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

/// The road's generalised force from the tyres' road inputs (`coupling`: [`road_coupling`]).
fn road_force(coupling: &[(usize, usize, f64, f64)], zc: &[f64], rate: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for &(r, i, k, c) in coupling {
        out[r] += k * zc[i] + c * rate[i];
    }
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
