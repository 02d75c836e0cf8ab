use super::*;

/// The first road after which some count of accidents among the entries added would
/// settle a verdict, by trying every count (no monotonicity assumed).
fn first_road_a_verdict_is_possible(accidents: usize, entries: usize, per_road: usize, left: usize, p0: f64) -> usize {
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
