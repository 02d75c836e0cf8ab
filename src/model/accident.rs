//! Accident criteria and the accident-speed search (docs/model.md §1).
//!
//! Within `T = 0.5 s` of entering the gust the driver does not react. An accident occurs if a
//! tyre's contact force falls to the overturning threshold (0 kN), the body's centre of gravity
//! moves sideways more than 0.5 m (sideslip), or the body yaws more than 0.2 rad (rotation).
//! The **accident vehicle speed** for a gust is the lowest speed of the grid
//! `v_k = v_min + k Δv` at which an accident occurs.
//!
//! Three searches:
//! * [`SearchMethod::Climb`], the paper's: try the grid from the bottom until an accident.
//! * [`SearchMethod::Bisect`]: binary search of the grid; valid only where the outcome is
//!   monotonic in speed, which holds on a smooth road (docs/model.md §1) and fails on a rough one,
//!   where it is refused.
//! * [`SearchMethod::Auto`], the default: bisection on a smooth road, and on a rough road a
//!   climb that evaluates one batch of grid speeds in parallel at a time and stops at the first
//!   batch with an accident, so it returns exactly the climb's answer.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::error::ModelError;
use super::simulate::{Model, Summary};

/// The kind of accident (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AccidentType {
    /// A tyre's contact force fell to the threshold: the vehicle starts to overturn.
    Overturning,
    /// The centre of gravity moved sideways beyond the limit.
    Sideslip,
    /// The body yawed beyond the limit.
    Rotation,
}

impl AccidentType {
    /// The type as written in answers: `overturning`, `sideslip`, `rotation`.
    pub fn name(self) -> &'static str {
        match self {
            AccidentType::Overturning => "overturning",
            AccidentType::Sideslip => "sideslip",
            AccidentType::Rotation => "rotation",
        }
    }

    /// The paper's one-letter code: `o`, `s`, `r`.
    pub fn code(self) -> char {
        match self {
            AccidentType::Overturning => 'o',
            AccidentType::Sideslip => 's',
            AccidentType::Rotation => 'r',
        }
    }
}

/// Which unloaded tyres make an overturning (docs/model.md §1 gives the paper's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum OverturningRule {
    /// The paper's: any one tyre's contact force at or below the threshold.
    #[default]
    AnyTyre,
    /// Every tyre of one side at or below the threshold at the same sample: the whole side
    /// lifts, the rigid-body rollover of Baker's quasi-static models. For a crosswind under the
    /// `physical` convention that side is the windward one (tyres 1 and 2).
    WindwardSide,
}

impl OverturningRule {
    /// The rule as written in requests: `any_tyre`, `windward_side`.
    pub fn name(self) -> &'static str {
        match self {
            OverturningRule::AnyTyre => "any_tyre",
            OverturningRule::WindwardSide => "windward_side",
        }
    }
}

/// Accident thresholds and the window in which they are checked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Criteria {
    /// The driver's reaction time T (s).
    pub window_s: f64,
    /// Overturning when a contact force is at or below this (kN), as `overturning` says.
    pub overturning_kn: f64,
    /// Which unloaded tyres count: `any_tyre` (the paper's) or `windward_side`.
    pub overturning: OverturningRule,
    /// How long the overturning condition must hold, without a break, to count (s): a bump that
    /// unloads a tyre for one sample is not a rollover. 0 (the paper's) counts a single sample.
    pub min_lift_s: f64,
    /// Sideslip when |Yv| exceeds this (m).
    pub sideslip_m: f64,
    /// Rotation when |ψv| exceeds this (rad).
    pub rotation_rad: f64,
}

impl Default for Criteria {
    fn default() -> Self {
        Self {
            window_s: 0.5,
            overturning_kn: 0.0,
            overturning: OverturningRule::AnyTyre,
            min_lift_s: 0.0,
            sideslip_m: 0.5,
            rotation_rad: 0.2,
        }
    }
}

/// `x` rounded to the nearest whole number, halves away from zero, with a guard of 1e-9 so
/// that a ratio meant to be a half (0.5025/0.005 = 100.49999…) rounds as a half (docs/model.md §7).
fn round_half_away(x: f64) -> f64 {
    (x.abs() + 0.5 + 1e-9).floor().copysign(x)
}

impl Criteria {
    /// Number of samples in the window, `N = round(T/Δt)` with halves rounded away from zero
    /// (docs/model.md §7), and at least one.
    pub fn window_samples(&self, dt_s: f64) -> usize {
        round_half_away(self.window_s / dt_s).max(1.0) as usize
    }

    /// Consecutive samples the overturning condition must hold: one sample spans no time, so
    /// `min_lift_s` needs `1 + ⌈min_lift_s/Δt⌉` samples (1 when it is 0).
    pub fn lift_samples(&self, dt_s: f64) -> usize {
        1 + (self.min_lift_s / dt_s - 1e-9).ceil().max(0.0) as usize
    }

    /// Checks that every threshold is finite and the window positive.
    pub fn validate(&self) -> Result<(), ModelError> {
        let checks = [
            ("criteria.window_s", self.window_s, self.window_s > 0.0, "(0, ∞) s"),
            (
                "criteria.overturning_kn",
                self.overturning_kn,
                true,
                "a finite number of kN",
            ),
            (
                "criteria.min_lift_s",
                self.min_lift_s,
                self.min_lift_s >= 0.0,
                "[0, ∞) s",
            ),
            (
                "criteria.sideslip_m",
                self.sideslip_m,
                self.sideslip_m > 0.0,
                "(0, ∞) m",
            ),
            (
                "criteria.rotation_rad",
                self.rotation_rad,
                self.rotation_rad > 0.0,
                "(0, ∞) rad",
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

/// The speed grid `v_k = v_min + k Δv`, `k = 0 … K`, with `v_K ≤ v_max`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedGrid {
    pub min_speed_kmh: f64,
    pub max_speed_kmh: f64,
    pub step_kmh: f64,
}

impl Default for SpeedGrid {
    fn default() -> Self {
        Self {
            min_speed_kmh: 2.5,
            max_speed_kmh: 200.0,
            step_kmh: 2.5,
        }
    }
}

impl SpeedGrid {
    /// The number of grid speeds.
    pub fn len(&self) -> usize {
        ((self.max_speed_kmh - self.min_speed_kmh) / self.step_kmh + 1e-9).floor() as usize + 1
    }

    /// Whether the grid is empty (never, for a valid grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Speed `k`, computed from k rather than by repeated addition (docs/model.md §1).
    pub fn speed_kmh(&self, k: usize) -> f64 {
        self.min_speed_kmh + k as f64 * self.step_kmh
    }

    /// Checks the grid.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.min_speed_kmh.is_finite() && self.min_speed_kmh > 0.0) {
            return Err(ModelError::OutOfRange {
                name: "search.min_speed_kmh",
                value: self.min_speed_kmh,
                allowed: "(0, ∞) km/h",
            });
        }
        if !(self.step_kmh.is_finite() && self.step_kmh > 0.0) {
            return Err(ModelError::OutOfRange {
                name: "search.step_kmh",
                value: self.step_kmh,
                allowed: "(0, ∞) km/h",
            });
        }
        if !(self.max_speed_kmh.is_finite() && self.max_speed_kmh >= self.min_speed_kmh) {
            return Err(ModelError::OutOfRange {
                name: "search.max_speed_kmh",
                value: self.max_speed_kmh,
                allowed: "at least search.min_speed_kmh",
            });
        }
        Ok(())
    }
}

/// How to search the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SearchMethod {
    /// The paper's ascending climb.
    Climb,
    /// Binary search; smooth roads only.
    Bisect,
    /// Bisection on a smooth road, a parallel batched climb on a rough one.
    #[default]
    Auto,
}

impl SearchMethod {
    /// Whether the method may search a road, `rough` or smooth: bisection assumes the outcome
    /// is monotonic in speed, which holds on a smooth road only (docs/model.md §1); on a rough
    /// one it can skip the lowest accident speed.
    pub fn suits(self, rough: bool) -> bool {
        !(rough && self == SearchMethod::Bisect)
    }
}

/// The answer of a search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccidentSpeed {
    /// The lowest grid speed with an accident, or `None` when none occurs up to the maximum.
    pub accident_speed_kmh: Option<f64>,
    pub accident_type: Option<AccidentType>,
    /// When the accident occurred at that speed (s from gust entry).
    pub accident_time_s: Option<f64>,
    /// The grid speed just below the accident speed (or the top of the grid when there is no
    /// accident); `None` when even the lowest grid speed has an accident.
    pub last_safe_speed_kmh: Option<f64>,
    /// The method that ran (`auto` resolves to `bisect` or `climb`).
    pub method: SearchMethod,
    /// How many runs the search made.
    pub evaluations: usize,
}

/// Finds the accident vehicle speed of a gust (docs/model.md §1).
pub fn accident_speed(
    model: &Model,
    gust_ms: f64,
    grid: &SpeedGrid,
    method: SearchMethod,
) -> Result<AccidentSpeed, ModelError> {
    grid.validate()?;
    let resolved = match method {
        SearchMethod::Auto if model.is_rough() => SearchMethod::Climb,
        SearchMethod::Auto => SearchMethod::Bisect,
        other => other,
    };
    let eval = |k: usize| model.outcome(grid.speed_kmh(k), gust_ms);
    match (method, resolved) {
        _ if !method.suits(model.is_rough()) => Err(ModelError::BisectOnRoughRoad {
            roughness_coefficient_m3: model.roughness_coefficient_m3(),
        }),
        (_, SearchMethod::Bisect) => bisect(grid, eval),
        (SearchMethod::Auto, _) => climb_parallel(grid, eval, rayon::current_num_threads().max(2)),
        _ => climb(grid, eval),
    }
}

fn answer(grid: &SpeedGrid, method: SearchMethod, evaluations: usize, hit: Option<(usize, Summary)>) -> AccidentSpeed {
    AccidentSpeed::on_grid(
        grid,
        method,
        evaluations,
        hit.map(|(k, s)| (k, s.accident_type, s.accident_time_s)),
    )
}

impl AccidentSpeed {
    /// The answer of a search of `grid` whose lowest accident is at grid speed `k` (its type and
    /// time), or that found none up to the top.
    pub fn on_grid(
        grid: &SpeedGrid,
        method: SearchMethod,
        evaluations: usize,
        hit: Option<(usize, Option<AccidentType>, Option<f64>)>,
    ) -> Self {
        match hit {
            Some((k, accident_type, accident_time_s)) => AccidentSpeed {
                accident_speed_kmh: Some(grid.speed_kmh(k)),
                accident_type,
                accident_time_s,
                last_safe_speed_kmh: k.checked_sub(1).map(|j| grid.speed_kmh(j)),
                method,
                evaluations,
            },
            None => AccidentSpeed {
                accident_speed_kmh: None,
                accident_type: None,
                accident_time_s: None,
                last_safe_speed_kmh: Some(grid.speed_kmh(grid.len() - 1)),
                method,
                evaluations,
            },
        }
    }
}

/// The paper's climb: one grid speed after another from the bottom.
pub fn climb<F>(grid: &SpeedGrid, eval: F) -> Result<AccidentSpeed, ModelError>
where
    F: Fn(usize) -> Result<Summary, ModelError>,
{
    for k in 0..grid.len() {
        let s = eval(k)?;
        if s.accident_type.is_some() {
            return Ok(answer(grid, SearchMethod::Climb, k + 1, Some((k, s))));
        }
    }
    Ok(answer(grid, SearchMethod::Climb, grid.len(), None))
}

/// The climb, `batch` grid speeds at a time in parallel; the first batch with an accident
/// gives its lowest accident speed, which is the climb's answer.
pub fn climb_parallel<F>(grid: &SpeedGrid, eval: F, batch: usize) -> Result<AccidentSpeed, ModelError>
where
    F: Fn(usize) -> Result<Summary, ModelError> + Sync,
{
    let len = grid.len();
    let mut evaluations = 0;
    let mut start = 0;
    while start < len {
        let end = (start + batch).min(len);
        let results: Vec<Result<Summary, ModelError>> = (start..end).into_par_iter().map(&eval).collect();
        evaluations += end - start;
        for (k, r) in (start..end).zip(results) {
            let s = r?;
            if s.accident_type.is_some() {
                return Ok(answer(grid, SearchMethod::Climb, evaluations, Some((k, s))));
            }
        }
        start = end;
    }
    Ok(answer(grid, SearchMethod::Climb, evaluations, None))
}

/// Binary search for the lowest accident speed, assuming the outcome is monotonic in speed.
pub fn bisect<F>(grid: &SpeedGrid, eval: F) -> Result<AccidentSpeed, ModelError>
where
    F: Fn(usize) -> Result<Summary, ModelError>,
{
    let top = grid.len() - 1;
    let s_top = eval(top)?;
    if s_top.accident_type.is_none() {
        return Ok(answer(grid, SearchMethod::Bisect, 1, None));
    }
    let s0 = eval(0)?;
    if s0.accident_type.is_some() {
        return Ok(answer(grid, SearchMethod::Bisect, 2, Some((0, s0))));
    }
    let (mut lo, mut hi, mut at_hi, mut evaluations) = (0, top, s_top, 2);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        let s = eval(mid)?;
        evaluations += 1;
        if s.accident_type.is_some() {
            hi = mid;
            at_hi = s;
        } else {
            lo = mid;
        }
    }
    Ok(answer(grid, SearchMethod::Bisect, evaluations, Some((hi, at_hi))))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(accident: bool) -> Summary {
        Summary {
            min_contact_force_kn: vec![],
            max_abs_yv_m: 0.0,
            max_abs_yaw_rad: 0.0,
            peak_abs_zv_m: 0.0,
            first_crossing: Default::default(),
            accident_type: accident.then_some(AccidentType::Sideslip),
            accident_time_s: accident.then_some(0.1),
            gust_entry_sample: 0,
            steps: 0,
            max_iterations_per_step: 0,
            unconverged_steps: 0,
            relative_wind_speed_ms: 0.0,
            yaw_angle_deg: 0.0,
            yaw_angle_mirrored: false,
            dynamic_load_coefficient: Default::default(),
        }
    }

    #[test]
    fn the_window_rounds_halves_away_from_zero() {
        // Half a step over: 100.5 → 101 even though 0.5025/0.005 is 100.49999… in binary.
        let ratio = std::hint::black_box(0.5025) / 0.005;
        assert!(ratio < 100.5);
        for (window_s, samples) in [(0.5, 100), (0.5025, 101), (0.5024, 100), (0.0025, 1), (0.001, 1)] {
            let c = Criteria {
                window_s,
                ..Criteria::default()
            };
            assert_eq!(c.window_samples(0.005), samples, "window {window_s} s");
        }
    }

    #[test]
    fn lift_samples_span_the_minimum_lift_time() {
        for (min_lift_s, samples) in [(0.0, 1), (0.005, 2), (0.006, 3), (0.05, 11)] {
            let c = Criteria {
                min_lift_s,
                ..Criteria::default()
            };
            assert_eq!(c.lift_samples(0.005), samples, "minimum lift {min_lift_s} s");
        }
    }

    #[test]
    fn the_grid_is_computed_from_k() {
        let g = SpeedGrid::default();
        assert_eq!(g.len(), 80);
        assert_eq!(g.speed_kmh(79), 200.0);
        assert_eq!(g.speed_kmh(0), 2.5);
        let odd = SpeedGrid {
            min_speed_kmh: 0.1,
            max_speed_kmh: 0.7,
            step_kmh: 0.1,
        };
        assert_eq!(odd.len(), 7);
    }

    #[test]
    fn searches_agree_on_a_monotonic_outcome() {
        let g = SpeedGrid::default();
        for first in [0usize, 1, 40, 78, 79, 80] {
            let eval = |k: usize| Ok(summary(k >= first));
            let c = climb(&g, eval).unwrap();
            let b = bisect(&g, eval).unwrap();
            let p = climb_parallel(&g, eval, 3).unwrap();
            assert_eq!(c.accident_speed_kmh, b.accident_speed_kmh, "first = {first}");
            assert_eq!(c.accident_speed_kmh, p.accident_speed_kmh);
            assert_eq!(c.last_safe_speed_kmh, b.last_safe_speed_kmh);
        }
    }

    #[test]
    fn the_parallel_climb_finds_the_lowest_accident_even_when_not_monotonic() {
        // Accidents at k = 5 and from 10 on, safe between: a bisection can miss k = 5.
        let g = SpeedGrid::default();
        let eval = |k: usize| Ok(summary(k == 5 || k >= 10));
        for batch in [1, 2, 4, 7, 16] {
            assert_eq!(
                climb_parallel(&g, eval, batch).unwrap().accident_speed_kmh,
                Some(g.speed_kmh(5))
            );
        }
    }
}
