//! The sampler of [`super::estimate_at_speed`]: road by road, the windows of each road's entry
//! points run from its wind-free trajectory, counted in order with the sequential stop.

use std::collections::VecDeque;

use rayon::prelude::*;

use super::{CrossingEstimate, EntryPoint, GustCase, Sampling, Verdict, Z_95, wilson_interval};
use crate::model::error::ModelError;
use crate::model::integrator::GROUP;
use crate::model::simulate::{Model, RoadModels, Snapshot, Trajectory, Window, run_trajectories, run_windows};

/// [`super::estimate_at_speed`] for cases known to differ; `first` is road 0's model.
pub(super) fn estimate_distinct<F: RoadModels>(
    road: &F,
    first: Model,
    speed_kmh: f64,
    cases: &[GustCase],
    sampling: &Sampling,
) -> Result<Vec<CrossingEstimate>, ModelError> {
    if first.is_rough() {
        RoughSampler::new(road, first, speed_kmh, cases, sampling).run()
    } else {
        smooth_estimates(&first, speed_kmh, cases, sampling.acceptable_probability)
    }
}

/// On a smooth road every entry point is the same: one window per gust, P exactly 0 or 1.
fn smooth_estimates(
    model: &Model,
    speed_kmh: f64,
    cases: &[GustCase],
    p0: f64,
) -> Result<Vec<CrossingEstimate>, ModelError> {
    let n_e = model.gust_entry_sample(speed_kmh);
    let start = model.wind_free_snapshots(speed_kmh, &[n_e])?;
    let windows: Vec<Window<'_>> = cases
        .iter()
        .map(|case| Window {
            model,
            from: &start[0],
            speed_kmh,
            gust_ms: case.gust_ms,
            gust: &case.gust,
        })
        .collect();
    Ok(run_windows(&windows)?
        .into_iter()
        .map(|s| {
            let mut e = CrossingEstimate::empty(speed_kmh);
            e.deterministic = true;
            e.roads = 1;
            e.count(s.accident_type, paper_entry(0));
            e.settle(p0);
            e
        })
        .collect())
}

/// The sampler on a rough road.
///
/// The roads are run in rounds: every window of a round (each road's entries × the gusts
/// still sampled) runs as batches ([`run_windows`]) from its road's wind-free trajectory. The
/// outcomes are counted road by road in order, with the sequential stop checked after each
/// road, so the answer is the road-by-road sampler's. A round holds only roads the
/// road-by-road sampler would certainly run ([`roads_before_a_verdict`]): no window is run
/// ahead and thrown away. Trajectories run as batches too, of at least a group of lanes
/// ([`GROUP`]) when that many roads may still be needed: at most three roads' trajectories are
/// run ahead and thrown away, for the cost of about one run alone.
struct RoughSampler<'a, F> {
    road: &'a F,
    speed_kmh: f64,
    cases: &'a [GustCase],
    sampling: &'a Sampling,
    /// Samples between successive entry points of a road.
    spacing: usize,
    /// The paper's entry sample, each road's first entry.
    n_e: usize,
    /// Entries on one road.
    per_road: usize,
    /// Metres between successive entries.
    step_m: f64,
    /// The most roads one round holds.
    most_roads: usize,
    /// Road 0's model, until its trajectory runs.
    first: Option<Model>,
    /// Roads whose trajectories have run, in order from `next_road`, with their entries'
    /// snapshots. Trajectories run ahead of the roads a round certainly needs, up to a group of
    /// lanes: a group advances four for about the cost of two runs alone, and a sampler that
    /// goes on (near `p₀` it goes on for tens of roads, one certain road a round) finds the
    /// next roads' trajectories here. Only windows of the roads a round needs are run.
    ahead: VecDeque<(Model, Vec<Snapshot>)>,
    next_road: u64,
    /// Entries counted so far (per case still sampled).
    done: usize,
    estimates: Vec<CrossingEstimate>,
}

impl<'a, F: RoadModels> RoughSampler<'a, F> {
    fn new(road: &'a F, first: Model, speed_kmh: f64, cases: &'a [GustCase], sampling: &'a Sampling) -> Self {
        let spacing = sampling.spacing_samples(first.solver().dt_s, first.window_samples());
        let n_e = first.gust_entry_sample(speed_kmh);
        let last = first.last_entry_sample(speed_kmh);
        RoughSampler {
            road,
            speed_kmh,
            cases,
            sampling,
            spacing,
            n_e,
            per_road: ((last - n_e) / spacing + 1).min(sampling.entries_per_road),
            step_m: speed_kmh / 3.6 * first.solver().dt_s * spacing as f64,
            // A round's profiles are held together: no more of them than a solver job's road
            // memo keeps (docs/reliability.md, section 8).
            most_roads: roads_a_round(first.road_bytes()),
            first: Some(first),
            ahead: VecDeque::new(),
            next_road: 0,
            done: 0,
            estimates: cases.iter().map(|_| CrossingEstimate::empty(speed_kmh)).collect(),
        }
    }

    fn run(mut self) -> Result<Vec<CrossingEstimate>, ModelError> {
        let mut active: Vec<usize> = (0..self.cases.len()).collect();
        while !active.is_empty() && self.done < self.sampling.max_entries {
            let round = self.round(&active);
            if self.ahead.len() < round {
                self.run_trajectories_ahead(round)?;
            }
            let taken: Vec<(Model, Vec<Snapshot>)> = self.ahead.drain(..round).collect();
            active = self.run_round(&taken, &active)?;
        }
        Ok(self.estimates)
    }

    /// The roads the next round holds: those the road-by-road sampler certainly runs for every
    /// case still sampled (all the entries left, without the sequential stop), at most
    /// `most_roads`.
    fn round(&self, active: &[usize]) -> usize {
        let left = self.sampling.max_entries - self.done;
        let round = if self.sampling.sequential {
            let p0 = self.sampling.acceptable_probability;
            let before = |c: &usize| roads_before_a_verdict(&self.estimates[*c], self.per_road, left, p0);
            active.iter().map(before).min().unwrap_or(1)
        } else {
            left.div_ceil(self.per_road)
        };
        round.min(self.most_roads)
    }

    /// Runs the wind-free trajectories of the roads after those already ahead: up to `round`,
    /// and up to a group of lanes while that many roads are still possible.
    fn run_trajectories_ahead(&mut self, round: usize) -> Result<(), ModelError> {
        let left = self.sampling.max_entries - self.done;
        // The roads still possible: as many as the entries left fill.
        let possible = left.div_ceil(self.per_road);
        let wanted = round.max(GROUP.min(possible)).min(self.most_roads);
        let from = self.next_road + self.ahead.len() as u64;
        let roads: Vec<u64> = (from..self.next_road + wanted as u64).collect();
        let first = self.first.take();
        let models: Vec<Model> = roads
            .par_iter()
            .map(|&r| match (r, &first) {
                (0, Some(m)) => Ok(m.clone()),
                _ => (self.road)(r),
            })
            .collect::<Result<_, _>>()?;
        // Each road's entries: as many as fit, up to the entries still wanted after the
        // roads before it (each of which takes its `per_road`).
        let samples: Vec<Vec<usize>> = roads
            .iter()
            .map(|&r| {
                let before = self.done + (r - self.next_road) as usize * self.per_road;
                let count = self.per_road.min(self.sampling.max_entries - before);
                (0..count).map(|j| self.n_e + j * self.spacing).collect()
            })
            .collect();
        let trajectories: Vec<Trajectory<'_>> = models
            .iter()
            .zip(&samples)
            .map(|(model, samples)| Trajectory {
                model,
                speed_kmh: self.speed_kmh,
                samples,
            })
            .collect();
        let snapshots = run_trajectories(&trajectories)?;
        self.ahead.extend(models.into_iter().zip(snapshots));
        Ok(())
    }

    /// Runs every window of the roads `taken` for the cases `active`, and counts them in order,
    /// road by road, as the road-by-road sampler would. Returns the cases still sampled.
    fn run_round(&mut self, taken: &[(Model, Vec<Snapshot>)], active: &[usize]) -> Result<Vec<usize>, ModelError> {
        let (cases, speed_kmh) = (self.cases, self.speed_kmh);
        let windows: Vec<Window<'_>> = taken
            .iter()
            .flat_map(|(model, road_snapshots)| {
                active.iter().flat_map(move |&c| {
                    road_snapshots.iter().map(move |from| Window {
                        model,
                        from,
                        speed_kmh,
                        gust_ms: cases[c].gust_ms,
                        gust: &cases[c].gust,
                    })
                })
            })
            .collect();
        let outcomes = run_windows(&windows)?;
        let p0 = self.sampling.acceptable_probability;
        let mut at = 0;
        let mut counting = active.to_vec();
        for (r, (_, road_snapshots)) in (self.next_road..).zip(taken) {
            let count = road_snapshots.len();
            for &c in active {
                let road_outcomes = &outcomes[at..at + count];
                at += count;
                if !counting.contains(&c) {
                    continue;
                }
                let e = &mut self.estimates[c];
                e.roads += 1;
                for (j, o) in road_outcomes.iter().enumerate() {
                    let point = EntryPoint {
                        road: r,
                        entry: j,
                        distance_m: j as f64 * self.step_m,
                    };
                    e.count(o.accident_type, point);
                }
                e.settle(p0);
            }
            self.done += count;
            let full = self.done >= self.sampling.max_entries;
            let estimates = &self.estimates;
            let decided = |c: usize| self.sampling.sequential && estimates[c].verdict != Verdict::Undecided;
            counting.retain(|&c| !(full || decided(c)));
            self.next_road = r + 1;
            if counting.is_empty() {
                break;
            }
        }
        Ok(counting)
    }
}

/// The most roads a round holds: their models and snapshots are held together.
const MAX_ROADS_A_ROUND: usize = 32;

/// The most bytes of road profiles a round holds: 32 roads at the default 16,384 points, 4 at
/// 2²⁰.
const ROUND_PROFILE_BYTES: usize = 64 << 20;

/// The most roads a round holds when each profile holds `road_bytes`.
pub(super) fn roads_a_round(road_bytes: usize) -> usize {
    (ROUND_PROFILE_BYTES / road_bytes.max(1)).clamp(1, MAX_ROADS_A_ROUND)
}

/// How many more roads of `per_road` entries (at most `left` entries in all) the road-by-road
/// sampler certainly runs for `e` before it can reach a verdict: the first road after which
/// some outcome of the entries to come would decide it. Both bounds of the Wilson interval
/// grow with the accidents counted, so no accident in the entries to come is the quickest way
/// to `Acceptable` and an accident in every one the quickest to `Unacceptable`: when neither
/// decides after a road, nothing does. At least 1; with no verdict possible before the entries
/// run out, the roads they take.
pub(super) fn roads_before_a_verdict(e: &CrossingEstimate, per_road: usize, left: usize, p0: f64) -> usize {
    let (accidents, entries) = (e.accidents, e.entries);
    let (mut roads, mut added) = (0, 0);
    while added < left {
        roads += 1;
        added += per_road.min(left - added);
        let (_, hi_none) = wilson_interval(accidents, entries + added, Z_95);
        let (lo_all, _) = wilson_interval(accidents + added, entries + added, Z_95);
        if hi_none <= p0 || lo_all > p0 {
            break;
        }
    }
    roads.max(1)
}

/// The paper's entry point on road `r`.
pub(super) fn paper_entry(r: u64) -> EntryPoint {
    EntryPoint {
        road: r,
        entry: 0,
        distance_m: 0.0,
    }
}
