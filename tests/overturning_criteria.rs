//! The overturning criterion as a choice (issue 10): `windward_side` (a whole side unloaded at
//! once) and `min_lift_s` (unloaded for a time) can only make an accident harder to reach, so
//! they never give a lower accident speed than the paper's `any_tyre`; the default is the
//! paper's (docs/model.md §9's figures are checked under it in `xu_guo_2003_reproduction.rs`).

use crate::common;

use gustlimit::model::accident::{Criteria, OverturningRule, SearchMethod, SpeedGrid, accident_speed};
use gustlimit::model::road::RoadClass;
use gustlimit::model::simulate::{DEFAULT_RUN_IN_M, Model, Recording};

fn model(criteria: Criteria, road: Option<(RoadClass, u64)>) -> Model {
    common::truck(
        road.map(|(class, seed)| common::road(class, seed)),
        criteria,
        DEFAULT_RUN_IN_M,
    )
}

fn rules() -> Vec<Criteria> {
    let d = Criteria::default();
    vec![
        d,
        Criteria { min_lift_s: 0.02, ..d },
        Criteria { min_lift_s: 0.1, ..d },
        Criteria {
            overturning: OverturningRule::WindwardSide,
            ..d
        },
        Criteria {
            overturning: OverturningRule::WindwardSide,
            min_lift_s: 0.05,
            ..d
        },
    ]
}

/// Pairs (looser, stricter) of the rules above.
const STRICTER: [(usize, usize); 5] = [(0, 1), (1, 2), (0, 3), (3, 4), (1, 4)];

#[test]
fn a_stricter_overturning_rule_never_lowers_the_accident_speed() {
    let grid = SpeedGrid::default();
    let roads = [None, Some((RoadClass::Good, 1)), Some((RoadClass::Average, 2))];
    let mut differed = 0;
    for road in roads {
        for gust in [12.5, 20.0, 27.5] {
            let speeds: Vec<Option<f64>> = rules()
                .into_iter()
                .map(|c| {
                    accident_speed(&model(c, road), gust, &grid, SearchMethod::Climb)
                        .unwrap()
                        .accident_speed_kmh
                })
                .collect();
            for (loose, strict) in STRICTER {
                let (a, b) = (
                    speeds[loose].unwrap_or(f64::INFINITY),
                    speeds[strict].unwrap_or(f64::INFINITY),
                );
                assert!(
                    b >= a,
                    "{road:?} at {gust} m/s: rule {strict} gives {b} below rule {loose}'s {a}"
                );
                differed += usize::from(b > a);
            }
        }
    }
    assert!(
        differed > 0,
        "the stricter rules should change some answer, or this test shows nothing"
    );
}

#[test]
fn windward_side_waits_for_both_windward_tyres_and_min_lift_for_the_time() {
    // 90 km/h and 20 m/s on the smooth road: under `physical` tyre 2 (rear windward) unloads
    // first; the whole windward side later, if at all.
    let d = Criteria::default();
    let paper = model(d, None).simulate(90.0, 20.0, Recording::default()).unwrap();
    let t_any = paper.summary.first_crossing.overturning_s.unwrap();
    let h = &paper.histories;
    let k = h.time_s.iter().position(|t| *t == t_any).unwrap();
    assert!(h.contact_forces_kn[1][k] <= 0.0, "tyre 2 is the one down at {t_any} s");
    assert!(h.contact_forces_kn[0][k] > 0.0, "tyre 1 still carries load then");
    // The side rule meets its criterion at the first sample where tyres 1 and 2 are both down.
    let side = model(
        Criteria {
            overturning: OverturningRule::WindwardSide,
            ..d
        },
        None,
    )
    .simulate(90.0, 20.0, Recording::default())
    .unwrap();
    let both = h
        .time_s
        .iter()
        .enumerate()
        .skip(1)
        .find(|&(j, _)| h.contact_forces_kn[0][j] <= 0.0 && h.contact_forces_kn[1][j] <= 0.0)
        .map(|(_, t)| *t);
    assert_eq!(side.summary.first_crossing.overturning_s, both);
    assert!(both.is_none_or(|t| t > t_any));
    // min_lift_s: the first sample at which tyre 2 has been down, without a break, that long.
    let hold = 0.03;
    let lift = model(Criteria { min_lift_s: hold, ..d }, None)
        .simulate(90.0, 20.0, Recording::default())
        .unwrap();
    let dt = 0.005;
    let need = 1 + (hold / dt - 1e-9).ceil() as usize;
    let mut run = 0;
    let mut expected = None;
    for j in 1..h.time_s.len() {
        run = if h.contact_forces_kn.iter().any(|f| f[j] <= 0.0) {
            run + 1
        } else {
            0
        };
        if run >= need {
            expected = Some(h.time_s[j]);
            break;
        }
    }
    assert_eq!(lift.summary.first_crossing.overturning_s, expected);
    assert!(expected.unwrap() >= t_any + hold - 1e-12);
}
