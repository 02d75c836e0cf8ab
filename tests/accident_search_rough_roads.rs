//! On a rough road the outcome is not monotonic in speed (docs/model.md §1): `auto` must still return
//! the paper's climb answer, seed after seed, and `bisect` is refused.

use std::sync::Arc;

use gustlimit::model::ModelError;
use gustlimit::model::accident::{Criteria, SearchMethod, SpeedGrid, accident_speed};
use gustlimit::model::aero::Aero;
use gustlimit::model::integrator::WilsonSettings;
use gustlimit::model::road::{RoadClass, RoadSpec, generate};
use gustlimit::model::simulate::{DEFAULT_RUN_IN_M, Model};
use gustlimit::model::vehicle::TruckBuilder;

fn rough_model(class: RoadClass, seed: u64) -> Model {
    custom_model(class.roughness_coefficient_m3(), seed)
}

fn custom_model(roughness_coefficient_m3: f64, seed: u64) -> Model {
    let road = generate(&RoadSpec {
        roughness_coefficient_m3,
        seed,
        ..RoadSpec::default()
    })
    .unwrap();
    let vehicle = TruckBuilder::new().build().unwrap();
    Model::new(
        &vehicle,
        Aero::default(),
        Some(Arc::new(road)),
        Criteria::default(),
        WilsonSettings::default(),
        DEFAULT_RUN_IN_M,
    )
    .unwrap()
}

#[test]
fn auto_equals_climb_on_rough_roads_for_many_seeds() {
    let grid = SpeedGrid::default();
    let mut non_monotonic = 0;
    for class in [RoadClass::Good, RoadClass::Average] {
        for seed in 1..=12 {
            let m = rough_model(class, seed);
            for gust in [15.0, 22.5] {
                let climb = accident_speed(&m, gust, &grid, SearchMethod::Climb).unwrap();
                let auto = accident_speed(&m, gust, &grid, SearchMethod::Auto).unwrap();
                assert_eq!(
                    auto.accident_speed_kmh, climb.accident_speed_kmh,
                    "{class:?} seed {seed} gust {gust}"
                );
                assert_eq!(
                    auto.accident_type, climb.accident_type,
                    "{class:?} seed {seed} gust {gust}"
                );
                assert_eq!(auto.last_safe_speed_kmh, climb.last_safe_speed_kmh);
                // Count cases where a speed above the accident speed is safe: the reason a
                // bisection is not allowed here.
                if let Some(v) = climb.accident_speed_kmh {
                    let above = (1..=6)
                        .map(|k| v + 2.5 * k as f64)
                        .any(|s| m.outcome(s, gust).unwrap().accident_type.is_none());
                    non_monotonic += usize::from(above);
                }
            }
        }
    }
    assert!(
        non_monotonic > 0,
        "the sample should contain non-monotonic outcomes, or this test shows nothing"
    );
}

#[test]
fn bisect_is_refused_on_a_rough_road() {
    let m = rough_model(RoadClass::Good, 1);
    let e = accident_speed(&m, 20.0, &SpeedGrid::default(), SearchMethod::Bisect).unwrap_err();
    // The error names the coefficient used: the good road's printed 20e-6 m³ read as the
    // paper computed it, 2π weaker (docs/model.md §6).
    assert_eq!(
        e,
        ModelError::BisectOnRoughRoad {
            roughness_coefficient_m3: 20e-6 / (2.0 * std::f64::consts::PI)
        }
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

#[test]
fn the_average_road_lowers_the_median_accident_speed_as_spec_section_6_says() {
    // docs/model.md §6 (revision 2): over seeds 1–20 the median accident speed on the average road
    // lies 2.5–11 km/h below the smooth road under the paper's reading, and 34–51 km/h below
    // it with the printed coefficient read literally. The smooth road gives 80 km/h at 20 m/s.
    let grid = SpeedGrid::default();
    let median_drop = |ar: f64| {
        let speeds: Vec<f64> = (1..=20)
            .map(|seed| {
                accident_speed(&custom_model(ar, seed), 20.0, &grid, SearchMethod::Auto)
                    .unwrap()
                    .accident_speed_kmh
                    .unwrap()
            })
            .collect();
        80.0 - median(speeds)
    };
    let paper = median_drop(RoadClass::Average.roughness_coefficient_m3());
    let literal = median_drop(RoadClass::Average.printed_coefficient_m3());
    eprintln!("median drop: paper reading {paper} km/h, literal {literal} km/h");
    // Our seeds are not the reference's roads (docs/model.md §6 draws phases from our own generator),
    // so each range is widened by one grid step; the two stay far apart.
    assert!((0.0..=11.0 + 2.5).contains(&paper), "paper reading: {paper} km/h");
    assert!(
        (34.0 - 2.5..=51.0 + 2.5).contains(&literal),
        "literal reading: {literal} km/h"
    );
}
