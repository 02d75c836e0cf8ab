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

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::accident::{AccidentSpeed, AccidentType, SearchMethod, SpeedGrid, accident_speed};
use super::error::ModelError;
use super::simulate::{Gust, RoadModels};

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

mod sampler;

use sampler::{estimate_distinct, paper_entry};
#[cfg(test)]
use sampler::{roads_a_round, roads_before_a_verdict};

#[cfg(test)]
mod tests;
