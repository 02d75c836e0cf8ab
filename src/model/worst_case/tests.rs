use super::*;
use crate::model::accident::Criteria;
use crate::model::aero::Aero;
use crate::model::integrator::WilsonSettings;
use crate::model::simulate::DEFAULT_RUN_IN_M;
use crate::model::vehicle::TruckBuilder;

fn truck() -> Model {
    let vehicle = TruckBuilder::new().build().unwrap();
    Model::new(
        &vehicle,
        Aero::default(),
        None,
        Criteria::default(),
        WilsonSettings::default(),
        DEFAULT_RUN_IN_M,
    )
    .unwrap()
}

const GRID: SpeedGrid = SpeedGrid {
    min_speed_kmh: 10.0,
    max_speed_kmh: 200.0,
    step_kmh: 2.5,
};

#[test]
fn a_lattice_spans_its_interval_with_no_gap_wider_than_the_step() {
    assert_eq!(lattice(0.0, 30.0, 1.0).len(), 31);
    assert_eq!(lattice(10.0, 15.0, 0.5).len(), 11);
    let odd = lattice(0.0, 1.0, 0.3);
    assert_eq!((odd.len(), odd[0], *odd.last().unwrap()), (5, 0.0, 1.0));
    assert!(odd.windows(2).all(|w| w[1] - w[0] <= 0.3 + 1e-12));
    assert_eq!(lattice(5.0, 5.0, 1.0), [5.0]);
}

/// The lowest accident speed over the cell by a plain search of every point of a lattice
/// (its own full accident-speed search at each), for comparison.
fn plain_lowest(model: &Model, cell: &Cell, step_d: f64, step_g: f64) -> Option<f64> {
    let mut lowest: Option<f64> = None;
    for [lo, hi] in &cell.directions_deg {
        for d in lattice(*lo, *hi, step_d) {
            let m = model
                .clone()
                .with_gust(Gust {
                    direction_rad: d.to_radians(),
                    ..cell.gust
                })
                .unwrap();
            for g in lattice(cell.gust_ms[0], cell.gust_ms[1], step_g) {
                let a = crate::model::accident::accident_speed(&m, g, &GRID, SearchMethod::Climb).unwrap();
                if let Some(v) = a.accident_speed_kmh {
                    lowest = Some(lowest.map_or(v, |l: f64| l.min(v)));
                }
            }
        }
    }
    lowest
}

#[test]
fn the_search_finds_what_a_full_search_of_every_point_finds() {
    let model = truck();
    for cell in [
        // A sector inside of which the truck is worst off, at the top of a band.
        Cell {
            directions_deg: vec![[30.0, 60.0], [120.0, 150.0]],
            gust_ms: [14.0, 15.0],
            gust: Gust::default(),
        },
        // One direction, a band of gusts.
        Cell {
            directions_deg: vec![[90.0, 90.0]],
            gust_ms: [17.5, 20.0],
            gust: Gust::default(),
        },
    ] {
        let found = smooth_worst_case(&model, &GRID, &cell, SearchMethod::Bisect, &RESOLUTION).unwrap();
        let plain = plain_lowest(&model, &cell, RESOLUTION.direction_step_deg, RESOLUTION.gust_step_ms);
        assert!(
            found.accident.accident_speed_kmh <= plain,
            "{cell:?}: {:?} above the plain search's {plain:?}",
            found.accident.accident_speed_kmh
        );
        // And the point it names has an accident at that speed.
        if let Some(v) = found.accident.accident_speed_kmh {
            let m = model
                .clone()
                .with_gust(Gust {
                    direction_rad: found.direction_deg.to_radians(),
                    ..cell.gust
                })
                .unwrap();
            assert!(m.outcome(v, found.gust_ms).unwrap().accident_type.is_some());
        }
        // Close to one run a point, where a search at each would take about ten.
        let points = cell.directions_deg.len()
            * lattice(cell.directions_deg[0][0], cell.directions_deg[0][1], 1.0).len()
            * lattice(cell.gust_ms[0], cell.gust_ms[1], 0.5).len();
        assert!(
            found.accident.evaluations < 2 * points + 40,
            "{} runs for {points} points",
            found.accident.evaluations
        );
    }
}

#[test]
fn a_mirror_image_cell_is_searched_once_and_answers_in_its_own_directions() {
    let model = truck();
    let cell = |d: f64| Cell {
        directions_deg: vec![[d, d]],
        gust_ms: [17.5, 20.0],
        gust: Gust::default(),
    };
    let road = |_r: u64| Ok(model.clone());
    let sampling = Sampling::default();
    let both = safe_speeds_over(
        &road,
        &GRID,
        &[cell(90.0), cell(270.0)],
        &sampling,
        SearchMethod::Bisect,
        &RESOLUTION,
    )
    .unwrap();
    let alone = smooth_worst_case(&model, &GRID, &cell(270.0), SearchMethod::Bisect, &RESOLUTION).unwrap();
    assert_eq!(both[0].safe, both[1].safe);
    assert_eq!(both[1].safe.safe_speed_kmh, alone.accident.last_safe_speed_kmh);
    assert_eq!((both[0].direction_deg, both[1].direction_deg), (90.0, 270.0));
    assert_eq!(both[1].gust_ms, alone.gust_ms);
}

#[test]
fn the_run_bound_holds() {
    let model = truck();
    let cell = Cell {
        directions_deg: vec![[0.0, 30.0], [150.0, 180.0]],
        gust_ms: [10.0, 15.0],
        gust: Gust::default(),
    };
    let found = smooth_worst_case(&model, &GRID, &cell, SearchMethod::Bisect, &RESOLUTION).unwrap();
    let bound = worst_case_runs(&cell, &RESOLUTION, GRID.len(), 10);
    assert!(
        found.accident.evaluations <= bound,
        "{} > {bound}",
        found.accident.evaluations
    );
}

#[test]
fn a_rough_road_is_estimated_at_the_range_ends_and_the_smooth_binding_point() {
    let cell = Cell {
        directions_deg: vec![[30.0, 60.0], [120.0, 150.0]],
        gust_ms: [10.0, 15.0],
        gust: Gust::default(),
    };
    let smooth = WorstCase {
        accident: AccidentSpeed {
            accident_speed_kmh: Some(70.0),
            accident_type: None,
            accident_time_s: None,
            last_safe_speed_kmh: Some(67.5),
            method: SearchMethod::Bisect,
            evaluations: 0,
        },
        direction_deg: 41.0,
        gust_ms: 15.0,
    };
    let points = rough_cases(&cell, &smooth);
    assert_eq!(points.len(), rough_case_count(&cell));
    assert!(points.contains(&(41.0, 15.0)) && points.contains(&(150.0, 15.0)));
    assert!(points.iter().all(|(_, g)| *g == 15.0));
}
