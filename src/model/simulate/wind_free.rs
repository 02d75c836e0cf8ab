//! Wind-free trajectories on the DOFs the road moves.
//!
//! Without wind, a vehicle whose two wheel tracks see one road profile (the road model has one
//! profile for both) moves only in the DOFs its road inputs reach. For the paper's truck these
//! are the body's heave and pitch and the four axle bodies' heave, 6 of its 15 DOFs: the roll
//! the corner springs would put on the body cancels between the two sides, nothing pushes
//! sideways, and the sideslip damping, the model's one nonlinear term, acts on tyres that do not
//! move sideways. The equations of the other DOFs hold with them at zero, so a trajectory is the
//! same Wilson-θ integration ([`WilsonTheta`]) of the system restricted to the moving DOFs:
//! linear, one solve a step, no low-rank correction. That is what the samplers' wind-free
//! trajectories are made of (400 steps for every entry point, against at most 100 steps of the
//! entry's window), and it costs a fraction of a step of the whole system.
//!
//! Which DOFs move is not assumed but found when the model is built: the smallest subspace of
//! states that a step from rest with the road's loads reaches and that a step keeps (the Krylov
//! space of the step, [`moving_dofs`]), and the DOFs it touches. For a vehicle that is not its
//! own mirror image that is every DOF, and its trajectories run on the whole system as every
//! other run does. The restricted run equals the whole system's to round-off: the moving DOFs
//! and the contact forces within 10⁻¹⁰ of their size, while the whole system's other DOFs wander
//! off zero by its own round-off (about 10⁻¹¹ m after 70,000 steps, a sideways drift with no
//! spring to hold it); the tests below compare the two at every kept state.

// The lane loops `for q in 0..W` index several arrays by the same lane (see the integrator).
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use super::run::{check_cancel, check_run_inputs, lanes_per_batch, road_coupling, road_inputs, start_heights};
use super::*;
use crate::model::integrator::{GROUP, Lanes, StepFailure};

/// The system restricted to the DOFs a wind-free run moves, with its integrator.
#[derive(Debug, Clone)]
pub(super) struct MovingPart {
    /// The moving DOFs, ascending: row `r` of the restricted system is DOF `dofs[r]`.
    dofs: Vec<usize>,
    integrator: WilsonTheta,
    /// The road coupling's non-zero entries on the restricted rows: (row, contact, per metre,
    /// per m/s).
    coupling: Vec<(usize, usize, f64, f64)>,
}

impl MovingPart {
    /// The moving part of `system`, or `None` when every DOF moves (nothing to gain).
    pub(super) fn of(system: &AssembledSystem, whole: &WilsonTheta) -> Result<Option<Self>, ModelError> {
        let Some(dofs) = moving_dofs(system, whole) else {
            return Ok(None);
        };
        if dofs.len() == system.dofs() {
            return Ok(None);
        }
        let restrict = |a: &DMatrix<f64>| DMatrix::from_fn(dofs.len(), dofs.len(), |r, c| a[(dofs[r], dofs[c])]);
        let integrator = WilsonTheta::new(
            &restrict(&system.mass),
            &restrict(&system.damping),
            &restrict(&system.stiffness),
            &[],
            whole.settings(),
        )?;
        // The whole system's road coupling on the restricted rows (its loads on the other DOFs
        // cancel between the two ends of an axle, or those DOFs would move).
        let coupling = road_coupling(system)
            .into_iter()
            .filter_map(|(dof, i, k, c)| dofs.iter().position(|&d| d == dof).map(|r| (r, i, k, c)))
            .collect();
        Ok(Some(Self {
            dofs,
            integrator,
            coupling,
        }))
    }

    /// Whether `other` is the same restricted system: trajectories of the two may share a
    /// batch.
    pub(super) fn same_as(&self, other: &MovingPart) -> bool {
        self.dofs == other.dofs && self.coupling == other.coupling && self.integrator.same_system(&other.integrator)
    }

    /// The moving DOFs.
    #[cfg(test)]
    pub(super) fn dofs(&self) -> &[usize] {
        &self.dofs
    }
}

/// A DOF moves when a unit vector of the moving subspace has a component above this on it.
/// For the paper's truck (all five suspension systems) the moving DOFs' largest components
/// are 0.60 and more, the others' round-off at most 2·10⁻⁷ (a step's round-off through
/// `K̂⁻¹`'s coupling entries, grown by the Gram–Schmidt of nearly dependent directions).
const MOVING: f64 = 1e-4;

/// A direction left with less than this share of its length after Gram–Schmidt is taken to
/// lie in the subspace already found.
const DEPENDENT: f64 = 1e-8;

/// The DOFs a wind-free run can move when the contacts at one distance along the vehicle (the
/// two ends of an axle) see one road input: those touched by the smallest subspace of states
/// `(u, u̇, ü)` that holds what one step does from rest with the road's loads at either end,
/// and that a step without loads keeps (the Krylov space of the step, built by Arnoldi's
/// process with Gram–Schmidt done twice; a step is linear in the state and the loads).
///
/// The steps are taken with no sideslip damping. When the subspace leaves the tyres' sideways
/// DOFs at zero, that damping's force `c_i·u̇_i` is zero on it whatever `c_i`, so a step with any
/// coefficients is the same step there: the subspace is where every wind-free run stays.
/// `None` when it touches those DOFs (or a step fails): then the whole system runs.
fn moving_dofs(system: &AssembledSystem, integrator: &WilsonTheta) -> Option<Vec<usize>> {
    let n = system.dofs();
    let no_slip = vec![0.0; integrator.variable_dofs().len()];
    // One lane and one state, reused by every step: the search runs for every rough-road
    // model built, so its allocations would cost more than its arithmetic.
    let mut lanes = Lanes::<1>::new(integrator, 1);
    let mut state = State::zeros(n);
    let mut step = |from: &DVector<f64>, load_t: &[f64], load_t1: &[f64]| -> Option<DVector<f64>> {
        state.u.copy_from_slice(from.rows(0, n).as_slice());
        state.v.copy_from_slice(from.rows(n, n).as_slice());
        state.a.copy_from_slice(from.rows(2 * n, n).as_slice());
        lanes.push(&state, &no_slip);
        let (t, t1, q) = lanes.loads_mut(0);
        for i in 0..n {
            t[i][q] = load_t[i];
            t1[i][q] = load_t1[i];
        }
        let stepped = integrator.step(&mut lanes, |_, _, _, _| {});
        let s = lanes.state(0);
        lanes.swap_remove(0);
        stepped.ok()?;
        Some(DVector::from_iterator(3 * n, s.u.into_iter().chain(s.v).chain(s.a)))
    };
    // One road input per distance along the vehicle, its contacts' columns summed; its load
    // at the start or at the end of a step.
    let mut positions: Vec<f64> = Vec::new();
    for c in &system.contacts {
        if !positions.contains(&c.x_m) {
            positions.push(c.x_m);
        }
    }
    let rest = DVector::zeros(3 * n);
    let none = vec![0.0; n];
    let mut pending: Vec<DVector<f64>> = Vec::new();
    for x in &positions {
        for coupling in [&system.road_stiffness, &system.road_damping] {
            let mut load = vec![0.0; n];
            for (i, c) in system.contacts.iter().enumerate() {
                if c.x_m == *x {
                    for (r, l) in load.iter_mut().enumerate() {
                        *l += coupling[(r, i)];
                    }
                }
            }
            pending.push(step(&rest, &load, &none)?);
            pending.push(step(&rest, &none, &load)?);
        }
    }
    let mut basis: Vec<DVector<f64>> = Vec::new();
    while let Some(mut w) = pending.pop() {
        let before = w.norm();
        if !before.is_finite() {
            return None;
        }
        if before == 0.0 {
            continue;
        }
        for _ in 0..2 {
            for q in &basis {
                let along = q.dot(&w);
                w.axpy(-along, q, 1.0);
            }
        }
        let after = w.norm();
        if after <= DEPENDENT * before {
            continue;
        }
        let q = w / after;
        // What a step changes (the step less the identity) spans the same subspaces as the
        // step, and without the part each state keeps (nearly all of it, over one short
        // step) its directions are far from parallel.
        pending.push(step(&q, &none, &none)? - &q);
        basis.push(q);
        if basis.len() == 3 * n {
            break;
        }
    }
    let moves = |i: usize| basis.iter().any(|q| (0..3).any(|k| q[k * n + i].abs() > MOVING));
    if integrator.variable_dofs().iter().any(|&i| moves(i)) {
        return None;
    }
    Some((0..n).filter(|&i| moves(i)).collect())
}

/// The wind-free trajectories of one vehicle on the moving part of its system, in batches
/// spread over rayon's threads as the whole system's runs are: each trajectory's states at its samples,
/// in their order, the other DOFs at zero. Every trajectory's model must have `part` as its
/// moving part (one vehicle, one integrator).
pub(super) fn run_on_moving_part(
    part: &MovingPart,
    trajectories: &[Trajectory<'_>],
) -> Result<Vec<Vec<Snapshot>>, ModelError> {
    use rayon::prelude::*;
    let per_batch = lanes_per_batch(trajectories.len());
    let batches: Vec<Vec<Vec<Snapshot>>> = trajectories
        .par_chunks(per_batch)
        .map(|chunk| run_batch(part, chunk))
        .collect::<Result<_, ModelError>>()?;
    Ok(batches.into_iter().flatten().collect())
}

/// [`run_lanes`] in groups of [`GROUP`] lanes, with AVX2 where the processor has it (as the
/// whole system's runs: no fused multiply-add, the same roundings).
fn run_batch(part: &MovingPart, trajectories: &[Trajectory<'_>]) -> Result<Vec<Vec<Snapshot>>, ModelError> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has just been seen to support AVX2, the only feature the
        // function is compiled for beyond the baseline.
        return unsafe { run_lanes_avx2(part, trajectories) };
    }
    run_lanes::<GROUP>(part, trajectories)
}

/// [`run_lanes`] compiled for AVX2 ([`run_batch`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_lanes_avx2(part: &MovingPart, trajectories: &[Trajectory<'_>]) -> Result<Vec<Vec<Snapshot>>, ModelError> {
    run_lanes::<GROUP>(part, trajectories)
}

/// One trajectory of a batch: where it is and what it has kept.
struct TrajectoryLane<'a> {
    index: usize,
    model: &'a Model,
    uv: f64,
    start_heights: [f64; MAX_VARIABLE],
    samples: &'a [usize],
    last: usize,
    sample: usize,
    /// The road inputs at the end of the coming step.
    zc: [f64; MAX_VARIABLE],
    rate: [f64; MAX_VARIABLE],
    kept: Vec<Snapshot>,
}

impl TrajectoryLane<'_> {
    /// Keeps the state in `slot` of `lanes` if the lane's sample is one of its samples: the
    /// whole system's state (the DOFs that do not move at zero) and its contact forces on the
    /// road inputs `self.zc`, `self.rate` of that sample.
    fn keep<const W: usize>(&mut self, part: &MovingPart, lanes: &Lanes<W>, slot: usize) {
        while self.kept.len() < self.samples.len() && self.samples[self.kept.len()] == self.sample {
            let system = &self.model.system;
            let restricted = lanes.state(slot);
            let mut state = State::zeros(system.dofs());
            for (r, &dof) in part.dofs.iter().enumerate() {
                state.u[dof] = restricted.u[r];
                state.v[dof] = restricted.v[r];
                state.a[dof] = restricted.a[r];
            }
            let forces_n = system
                .contacts
                .iter()
                .enumerate()
                .map(|(i, c)| c.force_n(&state.u, &state.v, self.zc[i], self.rate[i]))
                .collect();
            self.kept.push(Snapshot {
                sample: self.sample,
                state,
                forces_n,
            });
        }
    }
}

/// The road's force on the restricted rows from the tyres' road inputs `zc`, `rate`, as the
/// load at the end of the coming step of the lane in `slot`; the load at its start is the one
/// that was at the end of the step before (a lane's loads move with it between slots).
fn set_road_load<const W: usize>(
    lanes: &mut Lanes<W>,
    slot: usize,
    coupling: &[(usize, usize, f64, f64)],
    zc: &[f64],
    rate: &[f64],
) {
    let (load_t, load_t1, q) = lanes.loads_mut(slot);
    for (t, t1) in load_t.iter_mut().zip(load_t1.iter_mut()) {
        t[q] = t1[q];
        t1[q] = 0.0;
    }
    for &(r, i, k, c) in coupling {
        load_t1[r][q] += k * zc[i] + c * rate[i];
    }
}

/// The time-stepping loop of a batch of wind-free trajectories on the moving part, from rest
/// at sample 0 (every displacement zero, static equilibrium) to each one's last sample. Steps
/// are counted against each model's [`Cancel`] as a whole run's are.
#[inline(always)]
fn run_lanes<const W: usize>(
    part: &MovingPart,
    trajectories: &[Trajectory<'_>],
) -> Result<Vec<Vec<Snapshot>>, ModelError> {
    let integrator = &part.integrator;
    let (n, dt) = (part.dofs.len(), integrator.settings().dt_s);
    let capacity = trajectories.len();
    let mut lanes = Lanes::<W>::new(integrator, capacity);
    let mut runs: Vec<TrajectoryLane<'_>> = Vec::with_capacity(capacity);
    let mut results: Vec<Option<Vec<Snapshot>>> = vec![None; capacity];
    for (index, t) in trajectories.iter().enumerate() {
        check_run_inputs(t.speed_kmh, 0.0)?;
        let model = t.model;
        let mut lane = TrajectoryLane {
            index,
            model,
            uv: t.speed_kmh / 3.6,
            start_heights: start_heights(model),
            samples: t.samples,
            last: t.samples.last().copied().unwrap_or(0),
            sample: 0,
            zc: [0.0; MAX_VARIABLE],
            rate: [0.0; MAX_VARIABLE],
            kept: Vec::with_capacity(t.samples.len()),
        };
        let nc = model.system.contacts.len();
        road_inputs(model, lane.uv, &lane.start_heights, 0, dt, &mut lane.zc, &mut lane.rate);
        let slot = lanes.push(&State::zeros(n), &[]);
        set_road_load(&mut lanes, slot, &part.coupling, &lane.zc[..nc], &lane.rate[..nc]);
        lane.keep(part, &lanes, slot);
        runs.push(lane);
    }
    let mut step_count = 0usize;
    loop {
        let mut slot = lanes.len();
        while slot > 0 {
            slot -= 1;
            if runs[slot].sample >= runs[slot].last {
                lanes.swap_remove(slot);
                let run = runs.swap_remove(slot);
                results[run.index] = Some(run.kept);
            }
        }
        if lanes.is_empty() {
            break;
        }
        check_cancel(step_count, runs.iter().map(|run| run.model))?;
        step_count += 1;
        for (slot, run) in runs.iter_mut().enumerate() {
            let nc = run.model.system.contacts.len();
            road_inputs(
                run.model,
                run.uv,
                &run.start_heights,
                run.sample + 1,
                dt,
                &mut run.zc,
                &mut run.rate,
            );
            set_road_load(&mut lanes, slot, &part.coupling, &run.zc[..nc], &run.rate[..nc]);
        }
        // Without variable damping the first solve is the step: nothing to refresh.
        integrator
            .step(&mut lanes, |_, _, _, _| {})
            .map_err(|failure| match failure {
                StepFailure::Singular { .. } => ModelError::SingularSystem {
                    dt_s: dt,
                    theta: integrator.settings().theta,
                },
                StepFailure::NonFinite { lane } => ModelError::NonFinite {
                    time_s: (runs[lane].sample + 1) as f64 * dt,
                },
            })?;
        for (slot, run) in runs.iter_mut().enumerate() {
            run.sample += 1;
            run.keep(part, &lanes, slot);
        }
    }
    Ok(results.into_iter().map(|r| r.expect("every trajectory ends")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::road::{RoadClass, RoadSpec, generate};
    use crate::model::vehicle::TruckBuilder;

    fn truck(scale: f64, class: RoadClass, seed: u64) -> Model {
        let road = generate(&RoadSpec {
            roughness_coefficient_m3: class.roughness_coefficient_m3(),
            seed,
            ..RoadSpec::default()
        })
        .unwrap();
        Model::new(
            &TruckBuilder::new().suspension_scale(scale).build().unwrap(),
            Aero::default(),
            Some(Arc::new(road)),
            Criteria::default(),
            WilsonSettings::default(),
            DEFAULT_RUN_IN_M,
        )
        .unwrap()
    }

    #[test]
    fn the_trucks_wind_free_runs_move_its_heave_and_pitch_dofs() {
        for scale in [100.0, 10.0, 2.0, 1.0, 0.5] {
            let m = truck(scale, RoadClass::Good, 1);
            let system = m.system();
            // The vertical family (heave and pitch), from the DOFs' own motions.
            let vertical: Vec<usize> = (0..system.dofs()).filter(|&i| system.dof_vertical[i]).collect();
            assert_eq!(vertical.len(), 6);
            assert_eq!(
                m.moving.as_ref().unwrap().dofs(),
                &vertical[..],
                "suspension scale {scale}"
            );
        }
    }

    #[test]
    fn a_truck_that_is_not_its_own_mirror_image_moves_every_dof() {
        // One corner's upper vertical spring stiffer: the road now rolls the body.
        let mut v = TruckBuilder::new().build().unwrap();
        v.elements[0].stiffness_n_per_m *= 2.0;
        let system = v.assemble().unwrap();
        let sideslip: Vec<usize> = system.contacts.iter().map(|c| c.sideslip_dof).collect();
        let whole = WilsonTheta::new(
            &system.mass,
            &system.damping,
            &system.stiffness,
            &sideslip,
            WilsonSettings::default(),
        )
        .unwrap();
        assert_eq!(moving_dofs(&system, &whole), None);
        assert!(MovingPart::of(&system, &whole).unwrap().is_none());
    }

    /// The largest magnitude among `x`'s entries at `rows`.
    fn largest(x: &[f64], rows: impl Iterator<Item = usize>) -> f64 {
        rows.map(|i| x[i].abs()).fold(0.0, f64::max)
    }

    #[test]
    fn the_moving_part_keeps_the_whole_systems_states() {
        // Every suspension system, three roads, slow to fast, trajectories of different
        // lengths in one batch: each kept state against the whole system's run (every DOF
        // integrated, the contact forces iterated as in a window).
        let (mut moving_error, mut still_whole) = (0.0f64, 0.0f64);
        let mut checked = 0;
        for (k, scale) in [100.0, 10.0, 2.0, 1.0, 0.5].into_iter().enumerate() {
            for class in [RoadClass::VeryGood, RoadClass::Average, RoadClass::IsoB] {
                let models: Vec<Model> = (0..3).map(|s| truck(scale, class, 10 * k as u64 + s)).collect();
                for speed in [20.0, 60.0, 110.0] {
                    let n_e = models[0].gust_entry_sample(speed);
                    let last = models[0].last_entry_sample(speed);
                    let samples: Vec<usize> = [n_e, n_e + 1, n_e + 400, n_e + 1237, last]
                        .into_iter()
                        .filter(|&s| s <= last)
                        .collect();
                    let trajectories: Vec<Trajectory<'_>> = models
                        .iter()
                        .enumerate()
                        .map(|(r, model)| Trajectory {
                            model,
                            speed_kmh: speed,
                            samples: &samples[..samples.len() - r.min(2)],
                        })
                        .collect();
                    let part = models[0].moving.as_ref().unwrap();
                    let dofs = part.dofs();
                    let n = models[0].system().dofs();
                    let still: Vec<usize> = (0..n).filter(|i| !dofs.contains(i)).collect();
                    let restricted = run_on_moving_part(part, &trajectories).unwrap();
                    let whole = run_whole_trajectories(&trajectories).unwrap();
                    for ((r, w), t) in restricted.iter().zip(&whole).zip(&trajectories) {
                        assert_eq!(r.len(), t.samples.len());
                        assert_eq!(w.len(), t.samples.len());
                        for (a, b) in r.iter().zip(w) {
                            assert_eq!(a.sample, b.sample);
                            for (x, y) in [
                                (&a.state.u, &b.state.u),
                                (&a.state.v, &b.state.v),
                                (&a.state.a, &b.state.a),
                            ] {
                                let size = largest(y, dofs.iter().copied());
                                assert!(size > 0.0);
                                for &i in dofs {
                                    moving_error = moving_error.max((x[i] - y[i]).abs() / size);
                                }
                                for &i in &still {
                                    assert_eq!(x[i], 0.0);
                                    still_whole = still_whole.max(y[i].abs() / size);
                                }
                            }
                            let size = largest(&b.forces_n, 0..b.forces_n.len());
                            for (x, y) in a.forces_n.iter().zip(&b.forces_n) {
                                moving_error = moving_error.max((x - y).abs() / size);
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 500, "{checked}");
        // The moving DOFs and the forces agree to round-off; the whole system's other DOFs
        // wander off zero by its own round-off only (at most a few 10⁻⁹ of the moving ones'
        // size after 70,000 steps: a sideways drift with no spring to hold it).
        assert!(moving_error <= 1e-10, "{moving_error:e}");
        assert!(still_whole <= 1e-8, "{still_whole:e}");
    }

    #[test]
    fn a_trajectory_in_a_batch_is_the_trajectory_alone() {
        let models: Vec<Model> = (0..9).map(|s| truck(1.0, RoadClass::Good, s)).collect();
        let samples: Vec<Vec<usize>> = (0..9).map(|r| (0..=r).map(|j| 900 + 137 * j * j).collect()).collect();
        let trajectories: Vec<Trajectory<'_>> = models
            .iter()
            .zip(&samples)
            .map(|(model, samples)| Trajectory {
                model,
                speed_kmh: 40.0 + 5.0 * samples.len() as f64,
                samples,
            })
            .collect();
        let part = models[0].moving.as_ref().unwrap();
        let together = run_on_moving_part(part, &trajectories).unwrap();
        for (t, kept) in trajectories.iter().zip(&together) {
            assert_eq!(&run_on_moving_part(part, std::slice::from_ref(t)).unwrap()[0], kept);
        }
    }
}
