//! Decision support beyond one accident speed: road uncertainty and the characteristic wind
//! curve.
//!
//! # Road uncertainty (Monte Carlo over road seeds)
//!
//! The paper's accident speed is that of *one* realisation of the random road (docs/model.md §6). Over
//! `N` realisations (seeds `s₀, s₀+1, …`) the accident speed `v_a(s)` is a random variable. Two
//! views of it:
//!
//! * its empirical distribution, `F(v) = #{s : v_a(s) ≤ v} / N`: the share of roads on which
//!   an accident happens at `v` or at a lower grid speed. Its quantiles are the limits a
//!   designer can state with a confidence: at the 5th percentile `v₀.₀₅`, at most 5 % of the
//!   roads have an accident speed at or below it. The quantile is the lower empirical one, the
//!   `k`-th smallest accident speed with `k = ⌈qN⌉`; a seed with no accident on the grid counts
//!   as +∞, and a quantile that falls on one is "above the grid".
//! * the probability of an accident *at* a speed, `P(v) = #{s : accident at v} / N`. On a rough
//!   road the outcome is not monotonic in speed (docs/model.md §1), so `P` is not `F`; it needs every
//!   grid speed run on every road and is computed only when asked.
//!
//! With one seed the answer is exactly [`accident_speed`] on that road.
//!
//! # The characteristic wind curve
//!
//! The inverse query: for each vehicle speed, the lowest gust speed on a grid
//! `g_j = g_min + j Δg` that causes an accident, with its type (the "characteristic wind
//! curve" of rail and road authorities). The search climbs a coarse sub-grid (every
//! `coarse_step` m/s) until the first accident, then bisects the last coarse interval down to
//! `Δg`. The bisection assumes the outcome is monotonic in the gust speed *within* one coarse
//! interval; the climb itself makes no such assumption.
//!
//! The two queries agree where the curves cross: if `v_a(g)` is the accident speed of gust `g`
//! (a point of the gust grid) and `v_s` the grid speed below it, the curve gives a critical
//! gust ≤ `g` at `v_a(g)` and > `g` at `v_s`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::accident::{AccidentSpeed, AccidentType, SearchMethod, SpeedGrid, accident_speed};
use super::error::ModelError;
use super::simulate::{Model, RoadModels, StraightRun, run_outcomes};

/// The accident speed of one road realisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SeedAccident {
    pub seed: u64,
    /// The lowest grid speed with an accident on this road (km/h); null when none occurs.
    pub accident_speed_kmh: Option<f64>,
    pub accident_type: Option<AccidentType>,
}

/// One grid speed of the Monte Carlo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ProbabilityPoint {
    pub vehicle_speed_kmh: f64,
    /// F(v): the share of roads whose accident speed is at or below this speed.
    pub share_accident_at_or_below: f64,
    /// P(v): the share of roads with an accident at exactly this speed; null unless asked for.
    pub share_accident_at: Option<f64>,
}

/// The result of a Monte Carlo over road seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarlo {
    /// One accident speed per seed, in seed order.
    pub seeds: Vec<SeedAccident>,
    /// F(v) (and P(v) when asked) at every grid speed.
    pub probability: Vec<ProbabilityPoint>,
    /// Simulation runs made in all.
    pub evaluations: usize,
    /// The search that ran (`auto` resolved).
    pub method: SearchMethod,
}

/// The paper's climb on every road of `seeds` at once: at each grid speed, the roads still
/// climbing run together as one set of batches ([`run_outcomes`]), and a road leaves at its
/// first accident. Each road's answer is its own climb's ([`accident_speed`] with
/// [`SearchMethod::Climb`]). Roads are taken [`CLIMBING_TOGETHER`] at a time, so the models
/// (and their road profiles) held at once stay bounded whatever the number of seeds.
fn climb_together<F: RoadModels>(
    seeds: &[u64],
    make_model: &F,
    gust_ms: f64,
    grid: &SpeedGrid,
) -> Result<Vec<(u64, AccidentSpeed)>, ModelError> {
    let mut answers = Vec::with_capacity(seeds.len());
    for chunk in seeds.chunks(CLIMBING_TOGETHER) {
        let models: Vec<Model> = chunk.par_iter().map(|&s| make_model(s)).collect::<Result<_, _>>()?;
        let mut found: Vec<Option<AccidentSpeed>> = vec![None; chunk.len()];
        let mut climbing: Vec<usize> = (0..chunk.len()).collect();
        for k in 0..grid.len() {
            if climbing.is_empty() {
                break;
            }
            let speed_kmh = grid.speed_kmh(k);
            let runs: Vec<StraightRun<'_>> = climbing
                .iter()
                .map(|&i| StraightRun {
                    model: &models[i],
                    speed_kmh,
                    gust_ms,
                    entry: models[i].gust_entry_sample(speed_kmh),
                })
                .collect();
            for (&i, s) in climbing.iter().zip(run_outcomes(&runs)?) {
                if s.accident_type.is_some() {
                    let hit = Some((k, s.accident_type, s.accident_time_s));
                    found[i] = Some(AccidentSpeed::on_grid(grid, SearchMethod::Climb, k + 1, hit));
                }
            }
            climbing.retain(|&i| found[i].is_none());
        }
        for (i, &seed) in chunk.iter().enumerate() {
            let a = found[i]
                .take()
                .unwrap_or_else(|| AccidentSpeed::on_grid(grid, SearchMethod::Climb, grid.len(), None));
            answers.push((seed, a));
        }
    }
    Ok(answers)
}

/// The most roads a Monte Carlo climbs together ([`climb_together`]).
pub const CLIMBING_TOGETHER: usize = 64;

/// The lower empirical `q`-quantile of accident speeds (`None` counts as +∞): the `k`-th
/// smallest, `k = ⌈qN⌉` (at least 1). `None` when that one is +∞ or there are no values.
pub fn quantile(accident_speeds_kmh: &[Option<f64>], q: f64) -> Option<f64> {
    if accident_speeds_kmh.is_empty() || !(q > 0.0 && q <= 1.0) {
        return None;
    }
    let mut v: Vec<f64> = accident_speeds_kmh.iter().map(|a| a.unwrap_or(f64::INFINITY)).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    // ⌈qN⌉ with a guard against q·N landing a hair above a whole number.
    let k = ((q * n as f64) - 1e-9).ceil().clamp(1.0, n as f64) as usize;
    Some(v[k - 1]).filter(|x| x.is_finite())
}

/// Runs the accident-speed search on every road `make_model(seed)`, seeds in parallel.
///
/// With `outcomes_at_each_speed`, every grid speed is run on every road (to give P(v)) and
/// each road's accident speed is read off those runs; otherwise each road's search stops at
/// its first accident with `method`. One seed runs [`accident_speed`] itself; several run
/// `auto` as the plain climb, since the seeds already keep every core busy (the answer is the
/// same).
pub fn monte_carlo<F: RoadModels>(
    seeds: &[u64],
    make_model: F,
    gust_ms: f64,
    grid: &SpeedGrid,
    method: SearchMethod,
    outcomes_at_each_speed: bool,
) -> Result<MonteCarlo, ModelError> {
    grid.validate()?;
    // On a smooth road every seed is the same road: run the first and give each seed its answer.
    let all = seeds;
    let smooth = all.len() > 1 && !make_model(all[0])?.is_rough();
    let seeds = if smooth { &all[..1] } else { all };
    let n = seeds.len();
    let len = grid.len();
    let (per_seed, at_speed, evaluations, method_used): (Vec<SeedAccident>, Option<Vec<usize>>, usize, SearchMethod) =
        if outcomes_at_each_speed {
            // Every grid speed on every road, the runs of up to CLIMBING_TOGETHER roads advanced
            // together; only those roads' models are held at once.
            let mut rows: Vec<Vec<Option<AccidentType>>> = Vec::with_capacity(n);
            for chunk in seeds.chunks(CLIMBING_TOGETHER) {
                let models: Vec<Model> = chunk.par_iter().map(|&s| make_model(s)).collect::<Result<_, _>>()?;
                let runs: Vec<StraightRun<'_>> = models
                    .iter()
                    .flat_map(|model| {
                        (0..len).map(move |k| StraightRun {
                            model,
                            speed_kmh: grid.speed_kmh(k),
                            gust_ms,
                            entry: model.gust_entry_sample(grid.speed_kmh(k)),
                        })
                    })
                    .collect();
                let outcomes = run_outcomes(&runs)?;
                rows.extend(
                    outcomes
                        .chunks(len)
                        .map(|row| row.iter().map(|o| o.accident_type).collect()),
                );
            }
            let mut counts = vec![0usize; len];
            let per_seed = (0..n)
                .map(|i| {
                    let row = &rows[i];
                    for (k, t) in row.iter().enumerate() {
                        counts[k] += usize::from(t.is_some());
                    }
                    let first = row.iter().position(Option::is_some);
                    SeedAccident {
                        seed: seeds[i],
                        accident_speed_kmh: first.map(|k| grid.speed_kmh(k)),
                        accident_type: first.and_then(|k| row[k]),
                    }
                })
                .collect();
            // Every speed run: that is the climb's grid, without stopping.
            (per_seed, Some(counts), n * len, SearchMethod::Climb)
        } else {
            let method = match method {
                SearchMethod::Auto if n > 1 => SearchMethod::Climb,
                m => m,
            };
            let answers: Vec<(u64, AccidentSpeed)> = if method == SearchMethod::Climb && n > 1 {
                climb_together(seeds, &make_model, gust_ms, grid)?
            } else {
                seeds
                    .par_iter()
                    .map(|&s| {
                        let model = make_model(s)?;
                        accident_speed(&model, gust_ms, grid, method).map(|a| (s, a))
                    })
                    .collect::<Result<_, _>>()?
            };
            let evaluations = answers.iter().map(|(_, a)| a.evaluations).sum();
            let method_used = answers.first().map_or(method, |(_, a)| a.method);
            let per_seed = answers
                .into_iter()
                .map(|(seed, a)| SeedAccident {
                    seed,
                    accident_speed_kmh: a.accident_speed_kmh,
                    accident_type: a.accident_type,
                })
                .collect();
            (per_seed, None, evaluations, method_used)
        };
    let probability = (0..len)
        .map(|k| {
            let v = grid.speed_kmh(k);
            let below = per_seed
                .iter()
                .filter(|s| s.accident_speed_kmh.is_some_and(|a| a <= v + 1e-9))
                .count();
            ProbabilityPoint {
                vehicle_speed_kmh: v,
                share_accident_at_or_below: below as f64 / n.max(1) as f64,
                share_accident_at: at_speed.as_ref().map(|c| c[k] as f64 / n.max(1) as f64),
            }
        })
        .collect();
    let per_seed = if smooth {
        all.iter()
            .map(|&seed| SeedAccident {
                seed,
                ..per_seed[0].clone()
            })
            .collect()
    } else {
        per_seed
    };
    Ok(MonteCarlo {
        seeds: per_seed,
        probability,
        evaluations,
        method: method_used,
    })
}

/// The gust grid of the characteristic wind curve: `g_j = min + j·resolution ≤ max`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct GustGrid {
    pub min_ms: f64,
    pub max_ms: f64,
    /// The resolution of the answer, Δg (m/s).
    pub resolution_ms: f64,
    /// The step of the first, coarse climb (m/s); rounded to a whole number of Δg.
    pub coarse_step_ms: f64,
}

impl Default for GustGrid {
    fn default() -> Self {
        Self {
            min_ms: 0.0,
            max_ms: 60.0,
            resolution_ms: 0.1,
            coarse_step_ms: 2.0,
        }
    }
}

impl GustGrid {
    /// The number of grid gusts.
    pub fn len(&self) -> usize {
        ((self.max_ms - self.min_ms) / self.resolution_ms + 1e-9).floor() as usize + 1
    }

    /// Whether the grid is empty (never, for a valid grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Gust `j`, computed from `j` and rounded to 1e-9 m/s so that 28.7 reads 28.7.
    pub fn gust_ms(&self, j: usize) -> f64 {
        ((self.min_ms + j as f64 * self.resolution_ms) * 1e9).round() / 1e9
    }

    fn stride(&self) -> usize {
        ((self.coarse_step_ms / self.resolution_ms).round() as usize).max(1)
    }

    fn validate(&self) -> Result<(), ModelError> {
        let checks = [
            ("gusts.min_ms", self.min_ms, self.min_ms >= 0.0, "[0, ∞) m/s"),
            (
                "gusts.resolution_ms",
                self.resolution_ms,
                self.resolution_ms > 0.0,
                "(0, ∞) m/s",
            ),
            (
                "gusts.max_ms",
                self.max_ms,
                self.max_ms >= self.min_ms,
                "at least gusts.min_ms",
            ),
            (
                "gusts.coarse_step_ms",
                self.coarse_step_ms,
                self.coarse_step_ms > 0.0,
                "(0, ∞) m/s",
            ),
        ];
        for (name, value, ok, allowed) in checks {
            if !(value.is_finite() && ok) {
                return Err(ModelError::OutOfRange { name, value, allowed });
            }
        }
        Ok(())
    }
}

/// One point of the characteristic wind curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CriticalGust {
    pub vehicle_speed_kmh: f64,
    /// The lowest grid gust with an accident (m/s); null when none occurs up to the maximum.
    pub critical_gust_ms: Option<f64>,
    pub accident_type: Option<AccidentType>,
    /// The grid gust just below the critical one (the top of the grid with no accident); null
    /// when even the lowest grid gust causes one.
    pub last_safe_gust_ms: Option<f64>,
    /// Simulation runs made for this speed.
    pub evaluations: usize,
}

/// The characteristic wind curve: the critical gust at each vehicle speed, speeds in parallel.
pub fn characteristic_wind(
    model: &Model,
    speeds_kmh: &[f64],
    gusts: &GustGrid,
) -> Result<Vec<CriticalGust>, ModelError> {
    gusts.validate()?;
    speeds_kmh
        .par_iter()
        .map(|&v| critical_gust(gusts, v, |g| model.outcome(v, g).map(|s| s.accident_type)))
        .collect()
}

/// The critical gust at one speed, given the outcome of a gust speed.
fn critical_gust<F>(gusts: &GustGrid, speed_kmh: f64, eval: F) -> Result<CriticalGust, ModelError>
where
    F: Fn(f64) -> Result<Option<AccidentType>, ModelError>,
{
    let top = gusts.len() - 1;
    let stride = gusts.stride();
    let mut evaluations = 0;
    let mut below: Option<usize> = None;
    let mut hit: Option<(usize, AccidentType)> = None;
    let mut j = 0;
    // The coarse climb, ending on the top of the grid.
    loop {
        evaluations += 1;
        if let Some(t) = eval(gusts.gust_ms(j))? {
            hit = Some((j, t));
            break;
        }
        below = Some(j);
        if j == top {
            break;
        }
        j = (j + stride).min(top);
    }
    let Some((mut hi, mut at_hi)) = hit else {
        return Ok(CriticalGust {
            vehicle_speed_kmh: speed_kmh,
            critical_gust_ms: None,
            accident_type: None,
            last_safe_gust_ms: Some(gusts.gust_ms(top)),
            evaluations,
        });
    };
    if let Some(mut lo) = below {
        // Bisection of (lo, hi]: lo safe, hi an accident.
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            evaluations += 1;
            match eval(gusts.gust_ms(mid))? {
                Some(t) => {
                    hi = mid;
                    at_hi = t;
                }
                None => lo = mid,
            }
        }
    }
    Ok(CriticalGust {
        vehicle_speed_kmh: speed_kmh,
        critical_gust_ms: Some(gusts.gust_ms(hi)),
        accident_type: Some(at_hi),
        last_safe_gust_ms: hi.checked_sub(1).map(|j| gusts.gust_ms(j)),
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quantile_is_the_lower_empirical_one_with_no_accident_as_infinity() {
        let v = [Some(50.0), Some(40.0), None, Some(60.0), Some(45.0)];
        assert_eq!(quantile(&v, 0.05), Some(40.0)); // k = 1
        assert_eq!(quantile(&v, 0.2), Some(40.0)); // k = 1 exactly
        assert_eq!(quantile(&v, 0.21), Some(45.0)); // k = 2
        assert_eq!(quantile(&v, 0.5), Some(50.0)); // k = 3
        assert_eq!(quantile(&v, 0.8), Some(60.0)); // k = 4
        assert_eq!(quantile(&v, 0.95), None); // the road with no accident
        assert_eq!(quantile(&[Some(7.5)], 0.05), Some(7.5));
        assert_eq!(quantile(&[], 0.5), None);
    }

    fn grid() -> GustGrid {
        GustGrid {
            min_ms: 0.0,
            max_ms: 30.0,
            resolution_ms: 0.1,
            coarse_step_ms: 2.0,
        }
    }

    #[test]
    fn the_critical_gust_is_the_lowest_grid_gust_of_a_monotonic_outcome() {
        for threshold in [0.0, 0.05, 0.1, 7.3, 8.0, 29.95, 30.0] {
            let eval = |g: f64| Ok((g >= threshold - 1e-9).then_some(AccidentType::Overturning));
            let c = critical_gust(&grid(), 50.0, eval).unwrap();
            let expected = (threshold / 0.1 - 1e-9).ceil() * 0.1;
            assert!(
                (c.critical_gust_ms.unwrap() - expected).abs() < 1e-9,
                "{threshold}: {c:?}"
            );
            assert!(c.evaluations <= 16 + 5, "{c:?}");
        }
        let none = critical_gust(&grid(), 50.0, |_| Ok(None)).unwrap();
        assert_eq!((none.critical_gust_ms, none.last_safe_gust_ms), (None, Some(30.0)));
    }

    #[test]
    fn the_coarse_climb_finds_an_accident_the_bisection_alone_could_miss() {
        // An accident window at 4.0–4.5 m/s and from 20 m/s on: the climb stops at 4.
        let eval = |g: f64| Ok(((4.0 - 1e-9..4.5).contains(&g) || g >= 20.0).then_some(AccidentType::Sideslip));
        let c = critical_gust(&grid(), 50.0, eval).unwrap();
        assert!((c.critical_gust_ms.unwrap() - 4.0).abs() < 1e-9, "{c:?}");
    }
}
