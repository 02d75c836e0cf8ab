//! The strictest answer over a continuous range of winds.
//!
//! A posted limit stands for a range of winds, not one: a site's posting for a direction
//! sector and a gust band must hold for every angle of the sector and every gust of the band,
//! and an advisory's row for a band of its ladder for every gust of that band. This module finds
//! the lowest accident speed over such a range, a [`Cell`]: one or more closed intervals of gust
//! direction (as [`Gust::direction_rad`], in degrees) times a closed interval of gust speed.
//!
//! # Why a search, and not the cell's edges
//!
//! The accident speed is not monotonic in the wind's angle: the relative wind's yaw angle and
//! so the aerodynamic coefficients move with the vehicle speed, and for the paper's truck the
//! lowest accident speed of a 30° sector can lie well inside it (a 15 m/s gust at 35–47° to the
//! deck overturns the truck at 70 km/h while 30° and 60° both allow 70). Nor is it always
//! monotonic in the gust: with a following wind at 20–40° to the direction of travel it rises
//! with the gust (above 150 km/h for the paper's truck). So the edges of a cell prove nothing
//! about its inside.
//!
//! # The search
//!
//! 1. **A lattice** over the cell, the corners included, no coarser than
//!    [`Resolution::direction_step_deg`] in direction and [`Resolution::gust_step_ms`] in gust.
//! 2. **One run per point.** The first point is searched as the accident speed is (bisection
//!    on the speed grid, or the climb); every other point asks only whether it lowers the lowest
//!    accident speed found so far, `v_k`: one run at the grid speed below, `v_{k−1}` (at the top
//!    of the grid while nothing has an accident). Only a point with an accident there is
//!    searched further, below `v_{k−1}`. This rests on the outcome being monotonic in speed on a
//!    smooth road, as the accident-speed search's bisection does. A cell whose lowest grid speed
//!    has an accident is closed and stops there.
//! 3. **Refinement** around the point that binds: [`Resolution::refinements`] times, the eight
//!    neighbours at half the previous spacing (within the cell) are asked the same question, and
//!    a point that lowers the speed becomes the centre. This finds the bottom of a smooth dip
//!    the lattice has bracketed.
//!
//! # Resolution, and why it suffices
//!
//! The default lattice is 1° by 0.5 m/s. Over the paper's truck with the five suspension
//! systems, both conventions and every direction, the accident speed on the 2.5 km/h grid
//! changes between neighbouring points of a lattice twice as fine (0.5° by 0.25 m/s) by at most
//! one grid step except where the accident type changes; `tests/site_postings_are_safe.rs`
//! scans every example cell at that finer lattice and finds no point with an accident at or
//! below the posted limit. The cost is close to one run per lattice point.
//!
//! # Rough roads
//!
//! On a rough road each point costs a probability estimate (thousands of gust windows), so the
//! lattice is searched on the smooth road (the same vehicle, wind and criteria, no roughness),
//! and the probability is estimated at the smooth road's binding wind and at the ends of each
//! direction range at the band's top gust: [`rough_cases`]. The road's roughness adds to the
//! wind's loading an excitation that does not depend on the wind, so the wind that brings the
//! smooth-road vehicle nearest an accident is the one that brings the rough-road vehicle to one
//! most often; the ends guard the range's edges, where a type of accident the smooth road does
//! not reach could start first. For one direction (an advisory's band) this is one case a band.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::accident::{AccidentSpeed, AccidentType, SearchMethod, SpeedGrid, bisect, climb};
use super::crossing::{GustCase, SafeSpeed, Sampling, safe_speeds};
use super::error::ModelError;
use super::simulate::{Gust, Model, RoadModels};

/// A range of winds: every direction of each interval, every gust of `gust_ms`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Closed intervals of gust direction (degrees, as [`Gust::direction_rad`]; `[a, a]` for one
    /// direction), each ascending.
    pub directions_deg: Vec<[f64; 2]>,
    /// The closed interval of gust speed (m/s), ascending; `[g, g]` for one gust. A band
    /// `(a, b]` is searched over `[a, b]`: its lower end belongs to the band below, which is
    /// only more conservative.
    pub gust_ms: [f64; 2],
    /// The gust's shape (its direction is the cell's).
    pub gust: Gust,
}

/// How finely a cell is searched.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Resolution {
    /// The largest spacing of the lattice in gust direction (degrees).
    pub direction_step_deg: f64,
    /// The largest spacing of the lattice in gust speed (m/s).
    pub gust_step_ms: f64,
    /// How many times the binding point's neighbourhood is searched at half the spacing.
    pub refinements: u32,
}

impl Default for Resolution {
    fn default() -> Self {
        RESOLUTION
    }
}

/// The default resolution (see the module docs for why it suffices).
pub const RESOLUTION: Resolution = Resolution {
    direction_step_deg: 1.0,
    gust_step_ms: 0.5,
    refinements: 2,
};

/// The lowest accident speed found in a cell, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstCase {
    /// As the accident-speed search answers it, at the binding point (`evaluations` counts every
    /// run of the cell's search).
    pub accident: AccidentSpeed,
    /// The binding point's gust direction (degrees) and gust (m/s); with no accident anywhere,
    /// the cell's first point.
    pub direction_deg: f64,
    pub gust_ms: f64,
}

/// `n + 1` points from `lo` to `hi`, no two neighbours further apart than `step`; `[lo]` when
/// the interval is a point.
pub fn lattice(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let span = hi - lo;
    // A point, or no interval at all (NaN included).
    if span.is_nan() || span <= 0.0 {
        return vec![lo];
    }
    let n = (span / step - 1e-9).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| if i == n { hi } else { lo + span * i as f64 / n as f64 })
        .collect()
}

/// How many grid speeds a point that lowers the lowest accident speed steps down one by one
/// before it searches the rest of the grid below.
const DESCENT_STEPS: usize = 3;

/// The lowest accident found so far in a cell: its grid speed's index, what and when, and where.
#[derive(Debug, Clone, Copy)]
struct Hit {
    k: usize,
    accident_type: Option<AccidentType>,
    accident_time_s: Option<f64>,
    direction_deg: f64,
    gust_ms: f64,
}

/// Where a cell's search stands: the lowest accident found so far, and the runs made.
struct Search<'a> {
    base: &'a Model,
    cell: &'a Cell,
    grid: &'a SpeedGrid,
    method: SearchMethod,
    lowest: Option<Hit>,
    evaluations: usize,
}

impl Search<'_> {
    fn model(&self, direction_deg: f64) -> Result<Model, ModelError> {
        self.base.clone().with_gust(Gust {
            direction_rad: direction_deg.to_radians(),
            ..self.cell.gust
        })
    }

    /// Whether the lowest grid speed already has an accident: nothing can bind lower.
    fn is_closed(&self) -> bool {
        matches!(self.lowest, Some(Hit { k: 0, .. }))
    }

    /// Asks whether the point lowers the lowest accident speed; returns whether it did.
    fn visit(&mut self, direction_deg: f64, gust_ms: f64) -> Result<bool, ModelError> {
        if self.is_closed() {
            return Ok(false);
        }
        let below = match &self.lowest {
            None => self.grid.len() - 1,
            Some(hit) => hit.k - 1,
        };
        let model = self.model(direction_deg)?;
        let probe = model.outcome(self.grid.speed_kmh(below), gust_ms)?;
        self.evaluations += 1;
        if probe.accident_type.is_none() {
            return Ok(false);
        }
        // An accident at `below`: the lowest speed with one is usually a step or two down, so
        // step down a few grid speeds, then search the grid below the last of them.
        let mut hit = (below, probe.accident_type, probe.accident_time_s);
        for _ in 0..DESCENT_STEPS {
            if hit.0 == 0 {
                break;
            }
            let s = model.outcome(self.grid.speed_kmh(hit.0 - 1), gust_ms)?;
            self.evaluations += 1;
            if s.accident_type.is_none() {
                self.lowest = Some(Hit {
                    k: hit.0,
                    accident_type: hit.1,
                    accident_time_s: hit.2,
                    direction_deg,
                    gust_ms,
                });
                return Ok(true);
            }
            hit = (hit.0 - 1, s.accident_type, s.accident_time_s);
        }
        let below = hit.0;
        let (k, accident_type, accident_time_s) = if below == 0 {
            hit
        } else {
            let sub = SpeedGrid {
                max_speed_kmh: self.grid.speed_kmh(below),
                ..*self.grid
            };
            let eval = |j: usize| model.outcome(sub.speed_kmh(j), gust_ms);
            let found = match self.method {
                SearchMethod::Climb => climb(&sub, eval)?,
                SearchMethod::Bisect | SearchMethod::Auto => bisect(&sub, eval)?,
            };
            self.evaluations += found.evaluations;
            let speed = found
                .accident_speed_kmh
                .expect("the sub-grid's top has an accident, so the search finds one");
            let k = ((speed - self.grid.min_speed_kmh) / self.grid.step_kmh).round() as usize;
            (k, found.accident_type, found.accident_time_s)
        };
        self.lowest = Some(Hit {
            k,
            accident_type,
            accident_time_s,
            direction_deg,
            gust_ms,
        });
        Ok(true)
    }

    /// The interval of the cell's directions that holds `direction_deg`.
    fn interval_of(&self, direction_deg: f64) -> [f64; 2] {
        self.cell
            .directions_deg
            .iter()
            .copied()
            .find(|[lo, hi]| (*lo - 1e-9..=*hi + 1e-9).contains(&direction_deg))
            .unwrap_or([direction_deg, direction_deg])
    }
}

/// The lowest accident speed over `cell` on a smooth road (`base`: the model, whose own gust
/// direction is replaced by the cell's), searched at `resolution` (module docs).
pub fn smooth_worst_case(
    base: &Model,
    grid: &SpeedGrid,
    cell: &Cell,
    method: SearchMethod,
    resolution: &Resolution,
) -> Result<WorstCase, ModelError> {
    grid.validate()?;
    let mut search = Search {
        base,
        cell,
        grid,
        method,
        lowest: None,
        evaluations: 0,
    };
    // The strongest gusts first: they bind most often, and a low speed found early makes
    // every later point one run.
    let mut gusts = lattice(cell.gust_ms[0], cell.gust_ms[1], resolution.gust_step_ms);
    gusts.reverse();
    let directions: Vec<f64> = cell
        .directions_deg
        .iter()
        .flat_map(|[lo, hi]| lattice(*lo, *hi, resolution.direction_step_deg))
        .collect();
    'lattice: for &g in &gusts {
        for &d in &directions {
            search.visit(d, g)?;
            if search.is_closed() {
                break 'lattice;
            }
        }
    }
    let (mut step_d, mut step_g) = (
        resolution
            .direction_step_deg
            .min(span(cell.directions_deg.iter().map(|[lo, hi]| hi - lo))),
        resolution.gust_step_ms.min(cell.gust_ms[1] - cell.gust_ms[0]),
    );
    for _ in 0..resolution.refinements {
        let Some(Hit {
            direction_deg: d0,
            gust_ms: g0,
            ..
        }) = search.lowest
        else {
            break;
        };
        step_d /= 2.0;
        step_g /= 2.0;
        let [dlo, dhi] = search.interval_of(d0);
        for (i, j) in [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)] {
            let d = (d0 + f64::from(i) * step_d).clamp(dlo, dhi);
            let g = (g0 + f64::from(j) * step_g).clamp(cell.gust_ms[0], cell.gust_ms[1]);
            if (d, g) != (d0, g0) {
                search.visit(d, g)?;
            }
        }
    }
    let evaluations = search.evaluations;
    let hit = search.lowest;
    Ok(WorstCase {
        accident: AccidentSpeed::on_grid(
            grid,
            method,
            evaluations,
            hit.map(|h| (h.k, h.accident_type, h.accident_time_s)),
        ),
        direction_deg: hit.map_or(directions[0], |h| h.direction_deg),
        gust_ms: hit.map_or(gusts[0], |h| h.gust_ms),
    })
}

/// The cell itself, or (on a mirror-symmetric vehicle) its mirror image when every direction of
/// it lies in (180°, 360°): gusts toward `360° − β` instead of `β`, and whether it was turned.
pub fn mirrored(cell: &Cell, mirror_symmetric: bool) -> (Cell, bool) {
    let turnable = mirror_symmetric
        && cell.directions_deg.iter().all(|[lo, hi]| {
            let (lo, hi) = (lo.rem_euclid(360.0), hi.rem_euclid(360.0));
            lo > 180.0 && hi > 180.0 && lo <= hi
        });
    if !turnable {
        return (cell.clone(), false);
    }
    let directions_deg = cell
        .directions_deg
        .iter()
        .map(|[lo, hi]| [360.0 - hi.rem_euclid(360.0), 360.0 - lo.rem_euclid(360.0)])
        .collect();
    (
        Cell {
            directions_deg,
            ..cell.clone()
        },
        true,
    )
}

/// The widest of some spans (0 for none).
fn span(spans: impl Iterator<Item = f64>) -> f64 {
    spans.fold(0.0, f64::max)
}

/// The most runs [`smooth_worst_case`] makes on a cell: every lattice point once, the
/// refinements' eight points each, and each time the lowest speed falls (at most once per grid
/// speed) a descent of a few speeds and a search of at most `search_runs` runs below it.
pub fn worst_case_runs(cell: &Cell, resolution: &Resolution, grid_len: usize, search_runs: usize) -> usize {
    let gusts = lattice(cell.gust_ms[0], cell.gust_ms[1], resolution.gust_step_ms).len();
    let directions: usize = cell
        .directions_deg
        .iter()
        .map(|[lo, hi]| lattice(*lo, *hi, resolution.direction_step_deg).len())
        .sum();
    gusts * directions + 8 * resolution.refinements as usize + grid_len * (search_runs + DESCENT_STEPS)
}

/// The most points [`rough_cases`] gives for a cell.
pub fn rough_case_count(cell: &Cell) -> usize {
    cell.directions_deg
        .iter()
        .map(|[lo, hi]| if lo == hi { 0 } else { 2 })
        .sum::<usize>()
        + 1
}

/// The points of a cell a rough road's probability is estimated at (module docs): the smooth
/// road's binding wind (the top of the gust range at the first direction when nothing has an
/// accident there), and the ends of each direction range wider than a point at the top of the
/// gust range, without repeats. Directions in degrees, gusts in m/s.
pub fn rough_cases(cell: &Cell, smooth: &WorstCase) -> Vec<(f64, f64)> {
    let top = cell.gust_ms[1];
    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut add = |p: (f64, f64)| {
        if !points.contains(&p) {
            points.push(p);
        }
    };
    if smooth.accident.accident_speed_kmh.is_some() {
        add((smooth.direction_deg, smooth.gust_ms));
    } else {
        add((cell.directions_deg[0][0], top));
    }
    for [lo, hi] in &cell.directions_deg {
        if lo != hi {
            add((*lo, top));
            add((*hi, top));
        }
    }
    points
}

/// A cell's safe speed under the rule of [`crate::model::crossing`], and the point that binds.
#[derive(Debug, Clone, PartialEq)]
pub struct CellSafeSpeed {
    pub safe: SafeSpeed,
    /// The binding point's gust direction (degrees) and gust (m/s).
    pub direction_deg: f64,
    pub gust_ms: f64,
}

/// The safe speed of every cell on the model's road (`road(r)` as in
/// [`crate::model::crossing::estimate_at_speed`]): on a smooth road the lowest accident speed
/// over the cell ([`smooth_worst_case`]); on a rough road the probability rule at the cell's
/// [`rough_cases`], the lowest of them, the smooth road's search choosing the inner point.
pub fn safe_speeds_over<F: RoadModels>(
    road: &F,
    grid: &SpeedGrid,
    cells: &[Cell],
    sampling: &Sampling,
    smooth_method: SearchMethod,
    resolution: &Resolution,
) -> Result<Vec<CellSafeSpeed>, ModelError> {
    sampling.validate()?;
    let first = road(0)?;
    let (rough, mirror_symmetric) = (first.is_rough(), first.is_mirror_symmetric());
    let smooth = first.without_road();
    // On a mirror-symmetric vehicle a cell and its mirror image (gusts toward −β) are searched
    // once: the default advisory's two traffic directions of a crosswind, 90° and 270°, are one.
    let folded: Vec<(Cell, bool)> = cells.iter().map(|c| mirrored(c, mirror_symmetric)).collect();
    let mut distinct: Vec<&Cell> = Vec::new();
    let of_cell: Vec<usize> = folded
        .iter()
        .map(|(c, _)| match distinct.iter().position(|d| *d == c) {
            Some(i) => i,
            None => {
                distinct.push(c);
                distinct.len() - 1
            }
        })
        .collect();
    let searched: Vec<WorstCase> = distinct
        .par_iter()
        .map(|cell| smooth_worst_case(&smooth, grid, cell, smooth_method, resolution))
        .collect::<Result<_, _>>()?;
    let worst: Vec<WorstCase> = folded
        .iter()
        .zip(&of_cell)
        .map(|((_, flipped), &i)| {
            let mut w = searched[i].clone();
            if *flipped {
                w.direction_deg = 360.0 - w.direction_deg;
            }
            w
        })
        .collect();
    if !rough {
        return Ok(worst
            .into_iter()
            .map(|w| CellSafeSpeed {
                safe: SafeSpeed::of_smooth_road(&w.accident, sampling.acceptable_probability),
                direction_deg: w.direction_deg,
                gust_ms: w.gust_ms,
            })
            .collect());
    }
    // Every cell's points in one list, so that each speed's roads are shared by all of them.
    let mut owner: Vec<usize> = Vec::new();
    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut cases: Vec<GustCase> = Vec::new();
    for (c, (cell, w)) in cells.iter().zip(&worst).enumerate() {
        for (d, g) in rough_cases(cell, w) {
            owner.push(c);
            points.push((d, g));
            cases.push(GustCase {
                gust_ms: g,
                gust: Gust {
                    direction_rad: d.to_radians(),
                    ..cell.gust
                },
            });
        }
    }
    let answers = safe_speeds(road, grid, &cases, sampling, SearchMethod::Climb)?;
    let mut lowest: Vec<Option<CellSafeSpeed>> = vec![None; cells.len()];
    for ((c, (d, g)), safe) in owner.into_iter().zip(points).zip(answers) {
        if lowest[c].as_ref().is_none_or(|l| safe.is_below(&l.safe)) {
            lowest[c] = Some(CellSafeSpeed {
                safe,
                direction_deg: d,
                gust_ms: g,
            });
        }
    }
    Ok(lowest
        .into_iter()
        .map(|l| l.expect("every cell has at least its range's ends"))
        .collect())
}

#[cfg(test)]
mod tests;
