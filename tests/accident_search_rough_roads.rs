//! On a rough road the outcome is not monotonic in speed (SPEC §1): `auto` must still return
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
    let road = generate(&RoadSpec {
        roughness_coefficient_m3: class.roughness_coefficient_m3(),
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
    assert_eq!(
        e,
        ModelError::BisectOnRoughRoad {
            roughness_coefficient_m3: 20e-6
        }
    );
}

#[test]
fn roughness_lowers_the_mean_accident_speed() {
    // SPEC §9's trend, judged over seeds: the average road's mean accident speed at 20 m/s lies
    // well below the smooth road's 80 km/h.
    let grid = SpeedGrid::default();
    let speeds: Vec<f64> = (1..=10)
        .map(|seed| {
            accident_speed(&rough_model(RoadClass::Average, seed), 20.0, &grid, SearchMethod::Auto)
                .unwrap()
                .accident_speed_kmh
                .unwrap()
        })
        .collect();
    let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
    assert!(mean < 70.0, "mean accident speed on the average road {mean} km/h");
}
