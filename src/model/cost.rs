//! The work a computation will take, known before it runs.
//!
//! A run of the model (docs/model.md §7) integrates the run-in on a rough road, `run_in_m / (v Δt)`
//! steps, then the accident window, `window_s / Δt` steps; it may stop earlier (at an
//! accident), never later. Generating a road (docs/model.md §6) costs one FFT of its points. So the
//! worst case of every procedure built on runs is a sum of run lengths, and of road points,
//! that can be computed from the request alone: each search evaluates at most a known number
//! of grid speeds ([`search_evaluations`]), each critical-gust search a known number of grid
//! gusts ([`critical_gust_evaluations`]), and each crossing estimate a known number of windows
//! ([`crate::model::crossing::worst_case_steps`]).
//!
//! The service refuses a request whose [`Work`] exceeds a [`Budget`] before it runs, so that
//! every admitted request finishes inside the time limit however busy the machine, and admits
//! requests by their cost (the solver pool weighs them in steps).

use std::ops::{Add, AddAssign};

use serde::Serialize;

use super::accident::{SearchMethod, SpeedGrid};
use super::risk::GustGrid;

/// Worst-case work: integration steps over all runs and road-profile points generated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Work {
    /// Integration steps (each one Wilson-θ step of the full model).
    pub steps: f64,
    /// Road-profile points generated (each road one FFT).
    pub road_points: f64,
}

impl Work {
    /// `steps` integration steps and no road.
    pub fn steps(steps: f64) -> Self {
        Self {
            steps,
            road_points: 0.0,
        }
    }

    /// `points` road points generated and no run.
    pub fn road(points: f64) -> Self {
        Self {
            steps: 0.0,
            road_points: points,
        }
    }

    /// This work done `n` times.
    pub fn times(self, n: f64) -> Self {
        Self {
            steps: self.steps * n,
            road_points: self.road_points * n,
        }
    }
}

impl Add for Work {
    type Output = Work;
    fn add(self, other: Work) -> Work {
        Work {
            steps: self.steps + other.steps,
            road_points: self.road_points + other.road_points,
        }
    }
}

impl AddAssign for Work {
    fn add_assign(&mut self, other: Work) {
        *self = *self + other;
    }
}

impl std::iter::Sum for Work {
    fn sum<I: Iterator<Item = Work>>(iter: I) -> Work {
        iter.fold(Work::default(), Add::add)
    }
}

/// The most work one request may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    pub max_steps: f64,
    pub max_road_points: f64,
}

/// Which bound of a [`Budget`] a [`Work`] exceeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exceeded {
    Steps,
    RoadPoints,
}

impl Budget {
    /// The first bound `work` exceeds, if any.
    pub fn exceeded_by(&self, work: &Work) -> Option<Exceeded> {
        if work.steps > self.max_steps {
            Some(Exceeded::Steps)
        } else if work.road_points > self.max_road_points {
            Some(Exceeded::RoadPoints)
        } else {
            None
        }
    }
}

/// Steps of one run at `speed_kmh`: the run-in (`run_in_m`, 0 on a smooth road, where a run
/// starts at the gust) and the window.
pub fn run_steps(run_in_m: f64, speed_kmh: f64, dt_s: f64, window: usize) -> f64 {
    let run_in = if run_in_m > 0.0 {
        (run_in_m / (speed_kmh / 3.6 * dt_s)).ceil()
    } else {
        0.0
    };
    run_in + window as f64
}

/// The most grid speeds a search of `grid_len` speeds evaluates: all of them for a climb (on
/// a rough road `auto` climbs), `⌈log₂ n⌉ + 2` for a bisection (both ends, then halving).
pub fn search_evaluations(grid_len: usize, method: SearchMethod, rough: bool) -> usize {
    let bisects = match method {
        SearchMethod::Bisect => true,
        SearchMethod::Climb => false,
        SearchMethod::Auto => !rough,
    };
    if bisects {
        (grid_len.max(1) as f64).log2().ceil() as usize + 2
    } else {
        grid_len
    }
}

/// Worst-case steps of one accident-speed search over `grid`: every grid speed run for a
/// climb; for a bisection, its evaluations each at the lowest (longest-running) speed.
pub fn search_steps(grid: &SpeedGrid, method: SearchMethod, run_in_m: f64, dt_s: f64, window: usize) -> f64 {
    let rough = run_in_m > 0.0;
    let n = grid.len();
    let evaluations = search_evaluations(n, method, rough);
    if evaluations >= n {
        (0..n)
            .map(|k| run_steps(run_in_m, grid.speed_kmh(k), dt_s, window))
            .sum()
    } else {
        evaluations as f64 * run_steps(run_in_m, grid.min_speed_kmh, dt_s, window)
    }
}

/// The most grid gusts a critical-gust search evaluates ([`crate::model::risk`]): the coarse
/// climb (every `stride`-th gust and the top), then a bisection of one stride.
pub fn critical_gust_evaluations(gusts: &GustGrid) -> usize {
    let n = gusts.len().max(1);
    let stride = ((gusts.coarse_step_ms / gusts.resolution_ms).round() as usize).max(1);
    let coarse = (n - 1).div_ceil(stride) + 1;
    coarse + (stride as f64).log2().ceil() as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Evaluations of a plain bisection of (lo, hi] whose first accident is at `answer`.
    fn halvings(mut lo: usize, mut hi: usize, answer: usize) -> usize {
        let mut evals = 0;
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            evals += 1;
            if mid >= answer {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        evals
    }

    #[test]
    fn a_bisection_evaluates_at_most_log2_plus_two_and_a_climb_everything() {
        // Counted by a plain bisection of every possible answer position.
        for n in [1usize, 2, 3, 7, 8, 9, 100, 1000] {
            let mut most = 0;
            for answer in 0..=n {
                // lo = -1 safe, hi = n accident; evaluate the ends first as the search does.
                let evals = if answer == 0 || answer == n {
                    2
                } else {
                    2 + halvings(0, n - 1, answer)
                };
                most = most.max(evals);
            }
            assert!(most <= search_evaluations(n, SearchMethod::Bisect, false), "n = {n}");
        }
        assert_eq!(search_evaluations(40, SearchMethod::Climb, false), 40);
        assert_eq!(search_evaluations(40, SearchMethod::Auto, true), 40);
    }

    #[test]
    fn run_steps_count_the_run_in_at_the_speed_and_the_window() {
        // 100 m at 36 km/h = 10 s = 2000 steps of 5 ms, plus a 600-step window.
        assert_eq!(run_steps(100.0, 36.0, 0.005, 600), 2600.0);
        assert_eq!(run_steps(0.0, 36.0, 0.005, 600), 600.0);
    }

    #[test]
    fn the_critical_gust_bound_holds_for_every_position_of_the_answer() {
        let gusts = GustGrid {
            min_ms: 0.0,
            max_ms: 40.0,
            resolution_ms: 0.1,
            coarse_step_ms: 2.0,
        };
        let bound = critical_gust_evaluations(&gusts);
        let n = gusts.len();
        let stride = 20;
        for answer in 0..=n {
            // The coarse climb then a bisection of (lo, hi], counted plainly.
            let mut evals = 0;
            let mut j = 0;
            let mut below = None;
            let mut hit = None;
            loop {
                evals += 1;
                if j >= answer {
                    hit = Some(j);
                    break;
                }
                below = Some(j);
                if j == n - 1 {
                    break;
                }
                j = (j + stride).min(n - 1);
            }
            if let (Some(lo), Some(hi)) = (below, hit) {
                evals += halvings(lo, hi, answer);
            }
            assert!(evals <= bound, "answer {answer}: {evals} > {bound}");
        }
    }
}
