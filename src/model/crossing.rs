//! The accident probability per crossing, `P(v)`, and the safe speed it gives.
//!
//! # The question
//!
//! A lorry crosses at speed `v`; the gust strikes at a random point of the deck. How likely is
//! an accident within the driver's reaction time? On a smooth road the answer is 0 or 1 (every
//! point is the same). On a rough road it depends on the state the road has put the vehicle in
//! when the gust arrives, so it is a probability over road realisations and entry points.
//!
//! # The estimate
//!
//! On road realisation `r` (seed `s₀ + r`) the vehicle drives from rest at `x = −run_in` as in
//! docs/model.md §7, without wind. Gust entry points are the samples
//!
//! ```text
//!     n_j = n_e + j·m,   j = 0, 1, …,   m = round(spacing / Δt),
//! ```
//!
//! where `n_e` is the paper's entry (so `j = 0` is exactly the `/simulate` run of that seed),
//! as many as the road covers and at most `entries_per_road`. The spacing (2 s by default)
//! is four windows: successive windows do not overlap, and the vehicle's memory of the road
//! (its least damped mode, the rear axle hop and body bounce, decays in well under a second)
//! has gone, so successive entries are independent draws (`tests/crossing_probability.rs`
//! measures the correlation of successive windows' lowest contact forces). Roads are added
//! until `max_entries` entries have been run. With `k` accidents in `N` entries,
//!
//! ```text
//!     P̂ = k/N,   95 % Wilson score interval:  (P̂ + z²/2N ± z·sqrt(P̂(1−P̂)/N + z²/4N²)) / (1 + z²/N),
//! ```
//!
//! with `z = 1.96`. Wilson's interval keeps its coverage near 95 % down to `k = 0`, where the
//! normal approximation collapses to a point; with no accident in `N` entries its upper
//! bound is `z²/(N + z²)`, so showing `P ≤ 1 %` needs `N ≥ 381`: hence 400 entries.
//!
//! **Sequential sampling.** After each road the interval is compared with the decision
//! threshold `p₀` (the operator's acceptable probability): once it lies wholly below or wholly
//! above, that speed is decided and sampling stops. Above the accident speed of the smooth road
//! a few entries decide; a safe speed needs the full sample. (Stopping early widens the true
//! coverage of the reported interval a little; the verdict, not the interval's width, is what
//! the advisory uses.)
//!
//! **Branching.** The wind-free trajectory on one road at one speed does not depend on the gust:
//! it is run once, and each window (every entry point, every gust speed and direction) is run
//! on from its state at the entry sample ([`Model::branch`]), which gives the straight run's
//! answer to round-off at a fraction of the cost (one wind-free pass instead of one per window).
//!
//! # The safe speed
//!
//! The rule of the advisory: the safe speed is the highest grid speed `u` such that at every
//! grid speed up to `u` the upper bound of the interval is at most `p₀`; the next grid speed
//! *binds*. On a smooth road `P` is exactly 0 or 1, the outcome is monotonic in speed (docs/model.md §1)
//! and the rule is the accident-speed search: `u` is the last safe speed and the accident speed
//! binds.

use std::collections::VecDeque;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::accident::{AccidentSpeed, AccidentType, SearchMethod, SpeedGrid, accident_speed};
use super::error::ModelError;
use super::integrator::GROUP;
use super::simulate::{Gust, Model, RoadModels, Snapshot, Trajectory, Window, run_trajectories, run_windows};

/// The normal quantile of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval of `accidents` in `entries` trials (`z`: the normal quantile).
/// `(0, 1)` with no trials.
pub fn wilson_interval(accidents: usize, entries: usize, z: f64) -> (f64, f64) {
    if entries == 0 {
        return (0.0, 1.0);
    }
    let n = entries as f64;
    let p = accidents as f64 / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    // In exact arithmetic k = 0 gives a lower bound of 0 and k = N an upper bound of 1;
    // in floating point both come out a few ulps off, so they are set exactly.
    let lo = if accidents == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if accidents == entries {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (lo, hi)
}

/// How the entries are sampled, and the threshold they are judged against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Sampling {
    /// Time between successive gust entry points on one road (s).
    pub entry_spacing_s: f64,
    /// The most entry points on one road realisation.
    pub entries_per_road: usize,
    /// The most entry points at one speed (over all roads).
    pub max_entries: usize,
    /// The decision threshold `p₀`: the acceptable accident probability per crossing.
    pub acceptable_probability: f64,
    /// Stop sampling a speed once its interval lies wholly on one side of `p₀`.
    pub sequential: bool,
}

impl Default for Sampling {
    /// 2 s apart, at most 100 entries a road and 2,000 a speed (enough to tell a few per mille
    /// from 1 %: 11 accidents in 2,000 still show `P ≤ 1 %`), `p₀ = 1 %`, sequential.
    fn default() -> Self {
        Self {
            entry_spacing_s: 2.0,
            entries_per_road: 100,
            max_entries: 2000,
            acceptable_probability: 0.01,
            sequential: true,
        }
    }
}

impl Sampling {
    /// The spacing in samples, at least one window plus one sample (windows never overlap).
    pub fn spacing_samples(&self, dt_s: f64, window_samples: usize) -> usize {
        ((self.entry_spacing_s / dt_s).round() as usize).max(window_samples + 1)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), ModelError> {
        let checks = [
            (
                "sampling.entry_spacing_s",
                self.entry_spacing_s,
                self.entry_spacing_s.is_finite() && self.entry_spacing_s > 0.0,
                "(0, ∞) s",
            ),
            (
                "sampling.entries_per_road",
                self.entries_per_road as f64,
                self.entries_per_road >= 1,
                "1 or more",
            ),
            (
                "sampling.max_entries",
                self.max_entries as f64,
                self.max_entries >= 1,
                "1 or more",
            ),
            (
                "sampling.acceptable_probability",
                self.acceptable_probability,
                self.acceptable_probability > 0.0 && self.acceptable_probability < 1.0,
                "(0, 1)",
            ),
        ];
        for (name, value, ok, allowed) in checks {
            if !ok {
                return Err(ModelError::OutOfRange { name, value, allowed });
            }
        }
        Ok(())
    }
}

/// The most integration steps a sampling can take at one speed, for `cases` gusts that
/// differ: the run-in of every road it may need, the trajectory between its entries, and a
/// full window per entry and gust (the sequential stop and the stop at an accident only ever
/// make it less). `usable_m` is how far the centre of gravity may drive beyond the paper's
/// entry point (x = 0) before a window's end sees road it drove at the start (the profile's
/// period less the run-in and the wheelbase); `window` and `dt_s` are the model's. Used to
/// refuse a request before it runs.
pub fn worst_case_steps(
    sampling: &Sampling,
    speed_kmh: f64,
    cases: usize,
    run_in_m: f64,
    usable_m: f64,
    window: usize,
    dt_s: f64,
) -> f64 {
    let metres_per_step = speed_kmh / 3.6 * dt_s;
    let spacing = sampling.spacing_samples(dt_s, window) as f64;
    let run_in = (run_in_m / metres_per_step).ceil();
    let roads = worst_case_roads(sampling, speed_kmh, usable_m, window, dt_s);
    let entries = sampling.max_entries as f64;
    roads * run_in + entries * spacing + cases as f64 * entries * window as f64
}

/// The most roads (seeds) sampling at `speed_kmh` may generate: its entries, as many to a
/// road as fit on the usable length (at most `sampling.entries_per_road`).
pub fn worst_case_roads(sampling: &Sampling, speed_kmh: f64, usable_m: f64, window: usize, dt_s: f64) -> f64 {
    let metres_per_step = speed_kmh / 3.6 * dt_s;
    let spacing = sampling.spacing_samples(dt_s, window) as f64;
    // Two samples fewer than the length allows: the entry and the last sample are rounded
    // to whole samples, so the real count is never larger.
    let fit = ((usable_m / metres_per_step - window as f64 - 2.0) / spacing)
        .floor()
        .max(0.0)
        + 1.0;
    let per_road = fit.min(sampling.entries_per_road as f64);
    (sampling.max_entries as f64 / per_road).ceil()
}

/// How many of `cases` differ (mirror images count once when `mirror_symmetric`): the gusts
/// [`estimate_at_speed`] actually runs.
pub fn distinct_case_count(cases: &[GustCase], mirror_symmetric: bool) -> usize {
    distinct_cases(cases, mirror_symmetric).0.len()
}

/// How an estimate stands against the threshold `p₀`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The upper bound of the interval is at most `p₀`.
    Acceptable,
    /// The lower bound is above `p₀`.
    Unacceptable,
    /// The interval contains `p₀` (the sample ran out before it was clear).
    Undecided,
}

impl Verdict {
    /// The verdict as written in answers.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Acceptable => "acceptable",
            Verdict::Unacceptable => "unacceptable",
            Verdict::Undecided => "undecided",
        }
    }
}

/// One gust the entries are run with: a speed and a direction/shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GustCase {
    pub gust_ms: f64,
    pub gust: Gust,
}

/// The accident probability per crossing at one vehicle speed, for one gust.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CrossingEstimate {
    pub vehicle_speed_kmh: f64,
    /// Gust entry points run.
    pub entries: usize,
    /// Road realisations they lie on.
    pub roads: usize,
    /// Entries with an accident in the window.
    pub accidents: usize,
    /// Of those, by type.
    pub overturning: usize,
    pub sideslip: usize,
    pub rotation: usize,
    /// `accidents / entries`.
    pub probability: f64,
    /// The 95 % Wilson score interval of the probability (both ends equal on a smooth road).
    pub interval: [f64; 2],
    /// Against the acceptable probability.
    pub verdict: Verdict,
    /// True on a smooth road: every entry point is the same, `P` is exactly 0 or 1.
    pub deterministic: bool,
    /// The first entry (in sampling order) with an accident, to rerun it.
    #[serde(skip)]
    pub first_accident: Option<EntryPoint>,
}

/// Where one gust entry lies: on road realisation `road` (0, 1, …), `distance_m` beyond the
/// paper's entry point (the `entry`-th entry of that road). A straight run of it starts from
/// rest at the same place, 50 m before the paper's entry, and meets the gust `distance_m`
/// further on: `road.start_m − distance_m` and `road.run_in_m + distance_m` shift the frame
/// so that the gust stands at x = 0 again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntryPoint {
    pub road: u64,
    pub entry: usize,
    pub distance_m: f64,
}

impl CrossingEstimate {
    fn empty(speed_kmh: f64) -> Self {
        Self {
            vehicle_speed_kmh: speed_kmh,
            entries: 0,
            roads: 0,
            accidents: 0,
            overturning: 0,
            sideslip: 0,
            rotation: 0,
            probability: 0.0,
            interval: [0.0, 1.0],
            verdict: Verdict::Undecided,
            deterministic: false,
            first_accident: None,
        }
    }

    fn count(&mut self, accident: Option<AccidentType>, at: EntryPoint) {
        self.entries += 1;
        if let Some(t) = accident {
            self.first_accident.get_or_insert(at);
            self.accidents += 1;
            match t {
                AccidentType::Overturning => self.overturning += 1,
                AccidentType::Sideslip => self.sideslip += 1,
                AccidentType::Rotation => self.rotation += 1,
            }
        }
    }

    /// Recomputes the probability, interval and verdict from the counts.
    fn settle(&mut self, p0: f64) {
        self.probability = self.accidents as f64 / self.entries.max(1) as f64;
        self.interval = if self.deterministic {
            [self.probability, self.probability]
        } else {
            let (lo, hi) = wilson_interval(self.accidents, self.entries, Z_95);
            [lo, hi]
        };
        self.verdict = if self.interval[1] <= p0 {
            Verdict::Acceptable
        } else if self.interval[0] > p0 {
            Verdict::Unacceptable
        } else {
            Verdict::Undecided
        };
    }

    /// The most frequent accident type (o before s before r on a tie); `None` with no accident.
    pub fn dominant_type(&self) -> Option<AccidentType> {
        [
            (AccidentType::Overturning, self.overturning),
            (AccidentType::Sideslip, self.sideslip),
            (AccidentType::Rotation, self.rotation),
        ]
        .into_iter()
        .filter(|(_, n)| *n > 0)
        .fold(None, |best: Option<(AccidentType, usize)>, (t, n)| match best {
            Some((_, m)) if m >= n => best,
            _ => Some((t, n)),
        })
        .map(|(t, _)| t)
    }
}

/// Estimates `P` at one vehicle speed for every gust in `cases`, which share each road's
/// wind-free trajectory. `road(r)` builds the model on road realisation `r = 0, 1, …`
/// (the same vehicle on the seed `s₀ + r`). Deterministic: the roads run in order and the
/// sequential stop is checked after each, so the answer does not depend on the threads.
pub fn estimate_at_speed<F: RoadModels>(
    road: &F,
    speed_kmh: f64,
    cases: &[GustCase],
    sampling: &Sampling,
) -> Result<Vec<CrossingEstimate>, ModelError> {
    sampling.validate()?;
    let first = road(0)?;
    // A gust and its mirror image give the same outcomes on a symmetric vehicle: run one.
    let (distinct, of_case) = distinct_cases(cases, first.is_mirror_symmetric());
    let estimates = estimate_distinct(road, first, speed_kmh, &distinct, sampling)?;
    Ok(of_case.into_iter().map(|i| estimates[i].clone()).collect())
}

/// The cases that differ, and for each case the index of its representative: equal gusts, or
/// mirror images (directions β and −β, the same speed and shape) when `mirror_symmetric`.
fn distinct_cases(cases: &[GustCase], mirror_symmetric: bool) -> (Vec<GustCase>, Vec<usize>) {
    // Directions compared in degrees to 1e-9°, so 270° matches −90° and the mirror of 90°.
    let key = |c: &GustCase| {
        let deg = c.gust.direction_rad.to_degrees().rem_euclid(360.0);
        let folded = if mirror_symmetric { deg.min(360.0 - deg) } else { deg };
        (
            (folded * 1e9).round() as i64 % 360_000_000_000,
            c.gust_ms.to_bits(),
            c.gust.shape,
        )
    };
    let mut distinct: Vec<GustCase> = Vec::new();
    let mut of_case = Vec::with_capacity(cases.len());
    for c in cases {
        match distinct.iter().position(|d| key(d) == key(c)) {
            Some(i) => of_case.push(i),
            None => {
                of_case.push(distinct.len());
                distinct.push(*c);
            }
        }
    }
    (distinct, of_case)
}

/// [`estimate_at_speed`] for cases known to differ; `first` is road 0's model.
///
/// The roads are run in rounds: every window of a round (each road's entries × the gusts
/// still sampled) runs as batches ([`run_windows`]) from its road's wind-free trajectory. The
/// outcomes are counted road by road in order, with the sequential stop checked after each
/// road, so the answer is the road-by-road sampler's. A round holds only roads the
/// road-by-road sampler would certainly run ([`roads_before_a_verdict`]): no window is run
/// ahead and thrown away. Trajectories run as batches too, of at least a group of lanes
/// ([`GROUP`]) when that many roads may still be needed: at most three roads' trajectories are
/// run ahead and thrown away, for the cost of about one run alone.
fn estimate_distinct<F: RoadModels>(
    road: &F,
    first: Model,
    speed_kmh: f64,
    cases: &[GustCase],
    sampling: &Sampling,
) -> Result<Vec<CrossingEstimate>, ModelError> {
    let p0 = sampling.acceptable_probability;
    let mut estimates: Vec<CrossingEstimate> = cases.iter().map(|_| CrossingEstimate::empty(speed_kmh)).collect();
    let mut active: Vec<usize> = (0..cases.len()).collect();
    if !first.is_rough() {
        // Every entry point is the same: one window per gust, P exactly 0 or 1.
        let n_e = first.gust_entry_sample(speed_kmh);
        let start = first.wind_free_snapshots(speed_kmh, &[n_e])?;
        let windows: Vec<Window<'_>> = active
            .iter()
            .map(|&c| Window {
                model: &first,
                from: &start[0],
                speed_kmh,
                gust_ms: cases[c].gust_ms,
                gust: &cases[c].gust,
            })
            .collect();
        for (&c, s) in active.iter().zip(run_windows(&windows)?) {
            let e = &mut estimates[c];
            e.deterministic = true;
            e.roads = 1;
            e.count(s.accident_type, paper_entry(0));
            e.settle(p0);
        }
        return Ok(estimates);
    }
    let spacing = sampling.spacing_samples(first.solver().dt_s, first.window_samples());
    let n_e = first.gust_entry_sample(speed_kmh);
    let last = first.last_entry_sample(speed_kmh);
    let per_road = ((last - n_e) / spacing + 1).min(sampling.entries_per_road);
    let step_m = speed_kmh / 3.6 * first.solver().dt_s * spacing as f64;
    // A round's profiles are held together: no more of them than a solver job's road memo
    // keeps (docs/reliability.md, section 8).
    let most_roads = roads_a_round(first.road_bytes());
    let mut first = Some(first);
    // Roads whose trajectories have run, in order from `next_road`, with their entries'
    // snapshots. Trajectories run ahead of the roads a round certainly needs, up to a group of
    // lanes: a group advances four for about the cost of two runs alone, and a sampler that
    // goes on (near `p₀` it goes on for tens of roads, one certain road a round) finds the
    // next roads' trajectories here. Only windows of the roads a round needs are run.
    let mut ahead: VecDeque<(Model, Vec<Snapshot>)> = VecDeque::new();
    let mut next_road = 0u64;
    let mut done = 0usize;
    while !active.is_empty() && done < sampling.max_entries {
        let left = sampling.max_entries - done;
        let round = if sampling.sequential {
            let before = |c: &usize| roads_before_a_verdict(&estimates[*c], per_road, left, p0);
            active.iter().map(before).min().unwrap_or(1)
        } else {
            left.div_ceil(per_road)
        };
        let round = round.min(most_roads);
        if ahead.len() < round {
            // The roads still possible: as many as the entries left fill.
            let possible = left.div_ceil(per_road);
            let wanted = round.max(GROUP.min(possible)).min(most_roads);
            let from = next_road + ahead.len() as u64;
            let roads: Vec<u64> = (from..next_road + wanted as u64).collect();
            let models: Vec<Model> = roads
                .par_iter()
                .map(|&r| match (r, &first) {
                    (0, Some(m)) => Ok(m.clone()),
                    _ => road(r),
                })
                .collect::<Result<_, _>>()?;
            first = None;
            // Each road's entries: as many as fit, up to the entries still wanted after the
            // roads before it (each of which takes its `per_road`).
            let samples: Vec<Vec<usize>> = roads
                .iter()
                .map(|&r| {
                    let before = done + (r - next_road) as usize * per_road;
                    let count = per_road.min(sampling.max_entries - before);
                    (0..count).map(|j| n_e + j * spacing).collect()
                })
                .collect();
            let trajectories: Vec<Trajectory<'_>> = models
                .iter()
                .zip(&samples)
                .map(|(model, samples)| Trajectory {
                    model,
                    speed_kmh,
                    samples,
                })
                .collect();
            let snapshots = run_trajectories(&trajectories)?;
            ahead.extend(models.into_iter().zip(snapshots));
        }
        let taken: Vec<(Model, Vec<Snapshot>)> = ahead.drain(..round).collect();
        let roads: Vec<u64> = (next_road..next_road + round as u64).collect();
        let counts: Vec<usize> = taken.iter().map(|(_, s)| s.len()).collect();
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
        // Counted in order, road by road, as the road-by-road sampler would.
        let mut at = 0;
        let mut counting = active.clone();
        for (&r, &count) in roads.iter().zip(&counts) {
            for &c in &active {
                let road_outcomes = &outcomes[at..at + count];
                at += count;
                if !counting.contains(&c) {
                    continue;
                }
                let e = &mut estimates[c];
                e.roads += 1;
                for (j, o) in road_outcomes.iter().enumerate() {
                    let point = EntryPoint {
                        road: r,
                        entry: j,
                        distance_m: j as f64 * step_m,
                    };
                    e.count(o.accident_type, point);
                }
                e.settle(p0);
            }
            done += count;
            let full = done >= sampling.max_entries;
            let decided = |c: usize| sampling.sequential && estimates[c].verdict != Verdict::Undecided;
            counting.retain(|&c| !(full || decided(c)));
            next_road = r + 1;
            if counting.is_empty() {
                break;
            }
        }
        active = counting;
    }
    Ok(estimates)
}

/// The most roads a round holds: their models and snapshots are held together.
const MAX_ROADS_A_ROUND: usize = 32;

/// The most bytes of road profiles a round holds: 32 roads at the default 16,384 points, 4 at
/// 2²⁰.
const ROUND_PROFILE_BYTES: usize = 64 << 20;

/// The most roads a round holds when each profile holds `road_bytes`.
fn roads_a_round(road_bytes: usize) -> usize {
    (ROUND_PROFILE_BYTES / road_bytes.max(1)).clamp(1, MAX_ROADS_A_ROUND)
}

/// How many more roads of `per_road` entries (at most `left` entries in all) the road-by-road
/// sampler certainly runs for `e` before it can reach a verdict: the first road after which
/// some outcome of the entries to come would decide it. Both bounds of the Wilson interval
/// grow with the accidents counted, so no accident in the entries to come is the quickest way
/// to `Acceptable` and an accident in every one the quickest to `Unacceptable`: when neither
/// decides after a road, nothing does. At least 1; with no verdict possible before the entries
/// run out, the roads they take.
fn roads_before_a_verdict(e: &CrossingEstimate, per_road: usize, left: usize, p0: f64) -> usize {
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
fn paper_entry(r: u64) -> EntryPoint {
    EntryPoint {
        road: r,
        entry: 0,
        distance_m: 0.0,
    }
}

/// `P` at every speed of a grid, speeds in parallel.
pub fn probability_over_grid<F: RoadModels>(
    road: &F,
    grid: &SpeedGrid,
    case: GustCase,
    sampling: &Sampling,
) -> Result<Vec<CrossingEstimate>, ModelError> {
    grid.validate()?;
    (0..grid.len())
        .into_par_iter()
        .map(|k| estimate_at_speed(road, grid.speed_kmh(k), &[case], sampling).map(|mut v| v.remove(0)))
        .collect()
}

/// The rule of the module docs on a curve estimated at every grid speed (ascending):
/// (the safe speed, the binding speed).
pub fn safe_speed_of_curve(curve: &[CrossingEstimate]) -> (Option<f64>, Option<f64>) {
    match curve.iter().position(|e| e.verdict != Verdict::Acceptable) {
        Some(k) => (
            k.checked_sub(1).map(|j| curve[j].vehicle_speed_kmh),
            Some(curve[k].vehicle_speed_kmh),
        ),
        None => (curve.last().map(|e| e.vehicle_speed_kmh), None),
    }
}

/// The safe speed of one gust under the rule of the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct SafeSpeed {
    /// The highest grid speed at and below which every speed is acceptable; `None` when even
    /// the lowest grid speed is not.
    pub safe_speed_kmh: Option<f64>,
    /// The estimate at the next grid speed, which binds; `None` when every grid speed is
    /// acceptable (no restriction on the grid).
    pub binding: Option<CrossingEstimate>,
}

impl SafeSpeed {
    /// The rule's answer on a smooth road, where it is the accident-speed search's: the last
    /// safe speed, and the accident speed binding with `P` = 1 (`p0`: the threshold).
    pub fn of_smooth_road(a: &AccidentSpeed, p0: f64) -> Self {
        let binding = a.accident_speed_kmh.map(|v| {
            let mut e = CrossingEstimate::empty(v);
            e.deterministic = true;
            e.roads = 1;
            e.count(a.accident_type, paper_entry(0));
            e.settle(p0);
            e
        });
        SafeSpeed {
            safe_speed_kmh: a.last_safe_speed_kmh,
            binding,
        }
    }

    /// Whether this safe speed is lower than `other`'s (none is the lowest of all).
    pub fn is_below(&self, other: &SafeSpeed) -> bool {
        match (self.safe_speed_kmh, other.safe_speed_kmh) {
            (None, Some(_)) => true,
            (Some(a), Some(b)) => a < b,
            _ => false,
        }
    }
}

/// The safe speed of every gust in `cases` on the model's road (`road(r)` as in
/// [`estimate_at_speed`]).
///
/// On a rough road the gusts climb the grid together, a batch of speeds at a time in
/// parallel, each speed sharing its roads' trajectories between the gusts still climbing; a
/// gust stops at its first speed that is not acceptable. On a smooth road each gust is the
/// accident-speed search of docs/model.md §1 with `smooth_method` (`auto` bisects), which is the rule's
/// answer there.
pub fn safe_speeds<F: RoadModels>(
    road: &F,
    grid: &SpeedGrid,
    cases: &[GustCase],
    sampling: &Sampling,
    smooth_method: SearchMethod,
) -> Result<Vec<SafeSpeed>, ModelError> {
    grid.validate()?;
    sampling.validate()?;
    let first = road(0)?;
    if !first.is_rough() {
        return cases
            .par_iter()
            .map(|c| {
                let model = first.clone().with_gust(c.gust)?;
                let a = accident_speed(&model, c.gust_ms, grid, smooth_method)?;
                Ok(SafeSpeed::of_smooth_road(&a, sampling.acceptable_probability))
            })
            .collect();
    }
    drop(first);
    let mut answers: Vec<Option<SafeSpeed>> = vec![None; cases.len()];
    let mut climbing: Vec<usize> = (0..cases.len()).collect();
    // One speed more than there are threads: a speed spends part of its time in trajectories
    // that one thread runs, and the batch waits for its slowest speed, so the extra speed
    // keeps the threads busy (on two cores, about 9 % less time on the README's worked
    // example). The price: a gust that stops in a batch may have one speed more computed
    // past its stop.
    let batch = rayon::current_num_threads().max(2) + 1;
    let mut k = 0;
    while !climbing.is_empty() && k < grid.len() {
        let end = (k + batch).min(grid.len());
        let sub: Vec<GustCase> = climbing.iter().map(|&c| cases[c]).collect();
        let rows: Vec<Vec<CrossingEstimate>> = (k..end)
            .into_par_iter()
            .map(|j| estimate_at_speed(road, grid.speed_kmh(j), &sub, sampling))
            .collect::<Result<_, _>>()?;
        for (j, row) in (k..end).zip(rows) {
            for (i, &c) in climbing.iter().enumerate() {
                if answers[c].is_none() && row[i].verdict != Verdict::Acceptable {
                    answers[c] = Some(SafeSpeed {
                        safe_speed_kmh: j.checked_sub(1).map(|p| grid.speed_kmh(p)),
                        binding: Some(row[i].clone()),
                    });
                }
            }
        }
        climbing.retain(|&c| answers[c].is_none());
        k = end;
    }
    Ok(answers
        .into_iter()
        .map(|a| {
            a.unwrap_or(SafeSpeed {
                safe_speed_kmh: Some(grid.speed_kmh(grid.len() - 1)),
                binding: None,
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first road after which some count of accidents among the entries added would
    /// settle a verdict, by trying every count (no monotonicity assumed).
    fn first_road_a_verdict_is_possible(
        accidents: usize,
        entries: usize,
        per_road: usize,
        left: usize,
        p0: f64,
    ) -> usize {
        let mut added = 0;
        for road in 1.. {
            added += per_road.min(left - added);
            let n = entries + added;
            let possible = (accidents..=accidents + added).any(|a| {
                let mut e = CrossingEstimate::empty(50.0);
                (e.accidents, e.entries) = (a, n);
                e.settle(p0);
                e.verdict != Verdict::Undecided
            });
            if possible || added == left {
                return road;
            }
        }
        unreachable!()
    }

    #[test]
    fn a_rounds_profiles_stay_within_their_bytes() {
        use crate::model::road::{RoadSpec, generate};
        for points in [1 << 10, 16_384, 1 << 18, 1 << 20] {
            let profile = generate(&RoadSpec {
                points,
                ..RoadSpec::default()
            })
            .unwrap();
            assert_eq!(profile.bytes(), 16 * points, "a height and a slope a point");
            let roads = roads_a_round(profile.bytes());
            assert!((1..=32).contains(&roads), "{points} points: {roads} roads");
            assert!(
                roads == 1 || roads * profile.bytes() <= 64 << 20,
                "{points} points: {roads} roads"
            );
        }
        assert_eq!(roads_a_round(16 * 16_384), 32);
        assert_eq!(roads_a_round(16 << 20), 4);
    }

    #[test]
    fn a_round_holds_only_roads_the_sampler_certainly_runs() {
        for (accidents, entries) in [(0, 0), (0, 59), (1, 59), (3, 118), (2, 400), (30, 59), (5, 236)] {
            for per_road in [1, 7, 59, 100] {
                for left in [1, 60, 400, 2000 - entries] {
                    for p0 in [0.01, 0.05, 0.3] {
                        let mut e = CrossingEstimate::empty(50.0);
                        (e.accidents, e.entries) = (accidents, entries);
                        assert_eq!(
                            roads_before_a_verdict(&e, per_road, left, p0),
                            first_road_a_verdict_is_possible(accidents, entries, per_road, left, p0),
                            "{accidents}/{entries}, {per_road} a road, {left} left, p0 {p0}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn wilson_matches_its_closed_form_at_the_ends_and_in_the_middle() {
        // No accident: (0, z²/(N + z²)).
        let (lo, hi) = wilson_interval(0, 400, Z_95);
        assert_eq!(lo, 0.0);
        assert!((hi - Z_95 * Z_95 / (400.0 + Z_95 * Z_95)).abs() < 1e-15);
        // All accidents: the mirror image.
        let (lo, hi) = wilson_interval(400, 400, Z_95);
        assert!((lo - 400.0 / (400.0 + Z_95 * Z_95)).abs() < 1e-15);
        assert_eq!(hi, 1.0);
        // 10 of 100 (a textbook value: 0.0552 to 0.1744).
        let (lo, hi) = wilson_interval(10, 100, Z_95);
        assert!((lo - 0.0552).abs() < 1e-4 && (hi - 0.1744).abs() < 1e-4, "{lo} {hi}");
        // 381 accident-free entries are the fewest that show P ≤ 1 %.
        assert!(wilson_interval(0, 381, Z_95).1 <= 0.01);
        assert!(wilson_interval(0, 380, Z_95).1 > 0.01);
    }

    #[test]
    fn the_worst_case_counts_run_ins_trajectory_and_windows() {
        let s = Sampling {
            max_entries: 400,
            ..Sampling::default()
        };
        // 36 km/h = 10 m/s, Δt = 5 ms: 0.05 m a step; spacing 400 steps = 20 m; run-in
        // 50 m = 1000 steps; 1990 m of road holds (39800 − 100)/400 + 1 = 100 entries.
        let steps = worst_case_steps(&s, 36.0, 2, 50.0, 1990.0, 100, 0.005);
        // 4 roads × 1000 + 400 × 400 + 2 × 400 × 100.
        assert!((steps - (4.0 * 1000.0 + 160_000.0 + 80_000.0)).abs() < 1e-6, "{steps}");
        // At 180 km/h the same road holds 20 entries: 20 roads.
        let fast = worst_case_steps(&s, 180.0, 1, 50.0, 1990.0, 100, 0.005);
        assert!((fast - (20.0 * 200.0 + 160_000.0 + 40_000.0)).abs() < 1e-6, "{fast}");
    }

    #[test]
    fn mirror_images_count_once_on_a_symmetric_vehicle() {
        let case = |deg: f64, gust_ms: f64| GustCase {
            gust_ms,
            gust: Gust {
                direction_rad: deg.to_radians(),
                ..Gust::default()
            },
        };
        let cases = [
            case(90.0, 20.0),
            case(270.0, 20.0),
            case(-90.0, 20.0),
            case(90.0, 25.0),
            case(60.0, 20.0),
        ];
        assert_eq!(distinct_case_count(&cases, true), 3);
        // Without the symmetry only the equal directions (270° and −90°) fold.
        assert_eq!(distinct_case_count(&cases, false), 4);
    }

    #[test]
    fn the_verdict_follows_the_interval() {
        let mut e = CrossingEstimate::empty(50.0);
        for _ in 0..400 {
            e.count(None, paper_entry(0));
        }
        e.settle(0.01);
        assert_eq!(e.verdict, Verdict::Acceptable);
        let mut e = CrossingEstimate::empty(50.0);
        for i in 0..20 {
            e.count((i % 2 == 0).then_some(AccidentType::Overturning), paper_entry(0));
        }
        e.settle(0.01);
        assert_eq!((e.verdict, e.overturning), (Verdict::Unacceptable, 10));
        let mut e = CrossingEstimate::empty(50.0);
        e.count(None, paper_entry(0));
        e.settle(0.01);
        assert_eq!(e.verdict, Verdict::Undecided);
    }

    #[test]
    fn the_dominant_type_is_the_most_frequent() {
        let mut e = CrossingEstimate::empty(50.0);
        assert_eq!(e.dominant_type(), None);
        e.count(Some(AccidentType::Sideslip), paper_entry(0));
        e.count(Some(AccidentType::Sideslip), paper_entry(0));
        e.count(Some(AccidentType::Overturning), paper_entry(0));
        assert_eq!(e.dominant_type(), Some(AccidentType::Sideslip));
        e.count(Some(AccidentType::Overturning), paper_entry(0));
        assert_eq!(e.dominant_type(), Some(AccidentType::Overturning));
    }
}
