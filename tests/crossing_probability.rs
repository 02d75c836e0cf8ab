//! The accident probability per crossing (issue 10): branching equals straight runs, the
//! smooth road's P is the step of the accident-speed search, the sample is reproducible,
//! successive entries are independent and the Wilson interval covers as it should.

use crate::common;

use gustlimit::model::accident::{Criteria, SearchMethod, SpeedGrid, accident_speed};
use gustlimit::model::crossing::{
    GustCase, Sampling, Verdict, Z_95, estimate_at_speed, probability_over_grid, safe_speeds, wilson_interval,
};
use gustlimit::model::road::{RoadClass, RoadSpec};
use gustlimit::model::simulate::{DEFAULT_RUN_IN_M, Gust, GustShape, Model, Recording};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn model(class: RoadClass, seed: u64) -> Model {
    common::truck_on(class, seed)
}

fn crosswind(direction_deg: f64) -> Gust {
    Gust {
        direction_rad: direction_deg.to_radians(),
        shape: GustShape::Step,
    }
}

#[test]
fn a_branched_window_equals_a_straight_run_entering_at_that_point() {
    let m = model(RoadClass::Average, 3);
    let speed = 60.0;
    let n_e = m.gust_entry_sample(speed);
    let entries = [n_e, n_e + 400, n_e + 1237, n_e + 4000];
    let snapshots = m.wind_free_snapshots(speed, &entries).unwrap();
    assert_eq!(snapshots.len(), entries.len());
    for direction in [90.0, 270.0, 60.0] {
        let gust = crosswind(direction);
        let turned = m.clone().with_gust(gust).unwrap();
        for (s, &n) in snapshots.iter().zip(&entries) {
            assert_eq!(s.sample, n);
            let branched = m.branch(s, speed, 22.0, &gust).unwrap();
            // The straight run: from rest at x = −50 m, the gust entering at sample n.
            let full = turned
                .simulate_entering_at(speed, 22.0, n, Recording::default())
                .unwrap()
                .summary;
            let straight = turned.outcome_entering_at(speed, 22.0, n).unwrap();
            assert_eq!(branched.accident_type, straight.accident_type, "{direction}° at {n}");
            assert_eq!(branched.accident_time_s, straight.accident_time_s);
            for (a, b) in branched.min_contact_force_kn.iter().zip(&straight.min_contact_force_kn) {
                assert!(
                    (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                    "{direction}° at {n}: {a} vs {b}"
                );
            }
            assert!((branched.max_abs_yv_m - straight.max_abs_yv_m).abs() <= 1e-12);
            assert!((branched.max_abs_yaw_rad - straight.max_abs_yaw_rad).abs() <= 1e-12);
            // The search run stops at the accident; without one it is the whole window.
            if straight.accident_type.is_none() {
                assert_eq!(straight.min_contact_force_kn, full.min_contact_force_kn);
            }
        }
    }
}

#[test]
fn the_first_entry_is_the_papers_run_of_that_seed() {
    let m = model(RoadClass::Good, 5);
    let speed = 80.0;
    let n_e = m.gust_entry_sample(speed);
    let s = m.wind_free_snapshots(speed, &[n_e]).unwrap();
    let branched = m.branch(&s[0], speed, 20.0, &m.gust()).unwrap();
    let paper = m.outcome(speed, 20.0).unwrap();
    assert_eq!(branched.accident_type, paper.accident_type);
    for (a, b) in branched.min_contact_force_kn.iter().zip(&paper.min_contact_force_kn) {
        assert!((a - b).abs() < 1e-9);
    }
}

#[test]
fn on_a_smooth_road_p_is_zero_below_the_accident_speed_and_one_from_it() {
    let grid = SpeedGrid {
        min_speed_kmh: 50.0,
        max_speed_kmh: 120.0,
        step_kmh: 2.5,
    };
    for gust_ms in [15.0, 20.0, 25.0] {
        let road = |_r: u64| Ok(model(RoadClass::None, 1));
        let case = GustCase {
            gust_ms,
            gust: Gust::default(),
        };
        let p = probability_over_grid(&road, &grid, case, &Sampling::default()).unwrap();
        let v_a = accident_speed(&model(RoadClass::None, 1), gust_ms, &grid, SearchMethod::Climb)
            .unwrap()
            .accident_speed_kmh
            .unwrap();
        for e in &p {
            let expected = if e.vehicle_speed_kmh >= v_a { 1.0 } else { 0.0 };
            assert_eq!(e.probability, expected, "{gust_ms} m/s at {}", e.vehicle_speed_kmh);
            assert_eq!(e.interval, [expected, expected]);
            assert!(e.deterministic && e.entries == 1);
        }
        let safe = safe_speeds(&road, &grid, &[case], &Sampling::default(), SearchMethod::Auto).unwrap();
        assert_eq!(safe[0].binding.as_ref().unwrap().vehicle_speed_kmh, v_a);
        assert_eq!(safe[0].safe_speed_kmh, Some(v_a - 2.5));
    }
}

#[test]
fn a_fixed_seed_gives_the_same_estimate_and_the_sample_stops_once_clear() {
    let road = |r: u64| Ok(model(RoadClass::Good, 1 + r));
    let cases = [
        GustCase {
            gust_ms: 20.0,
            gust: crosswind(90.0),
        },
        GustCase {
            gust_ms: 20.0,
            gust: crosswind(270.0),
        },
    ];
    let sampling = Sampling {
        max_entries: 60,
        entries_per_road: 20,
        ..Sampling::default()
    };
    let a = estimate_at_speed(&road, 100.0, &cases, &sampling).unwrap();
    let b = estimate_at_speed(&road, 100.0, &cases, &sampling).unwrap();
    assert_eq!(a, b);
    // Far above the smooth road's accident speed (80 km/h at 20 m/s) every entry has an
    // accident, and one road of 20 decides.
    for e in &a {
        assert_eq!((e.entries, e.roads, e.accidents), (20, 1, 20), "{e:?}");
        assert_eq!(e.verdict, Verdict::Unacceptable);
    }
    // Without the sequential stop the sample runs to its maximum.
    let full = estimate_at_speed(
        &road,
        100.0,
        &cases[..1],
        &Sampling {
            sequential: false,
            ..sampling
        },
    )
    .unwrap();
    assert_eq!((full[0].entries, full[0].roads), (60, 3));
}

/// The road-by-road sampler, written plainly: each road's trajectory run alone, each window
/// branched from it alone, the sequential stop checked after each road.
fn road_by_road(speed_kmh: f64, case: &GustCase, sampling: &Sampling) -> (usize, usize, usize) {
    let (mut accidents, mut entries, mut roads) = (0, 0, 0);
    while entries < sampling.max_entries {
        let m = model(RoadClass::Good, 1 + roads as u64);
        let n_e = m.gust_entry_sample(speed_kmh);
        let spacing = sampling.spacing_samples(m.solver().dt_s, m.window_samples());
        let fit = (m.last_entry_sample(speed_kmh) - n_e) / spacing + 1;
        let count = fit.min(sampling.entries_per_road).min(sampling.max_entries - entries);
        let samples: Vec<usize> = (0..count).map(|j| n_e + j * spacing).collect();
        for s in m.wind_free_snapshots(speed_kmh, &samples).unwrap() {
            let outcome = m.branch(&s, speed_kmh, case.gust_ms, &case.gust).unwrap();
            accidents += usize::from(outcome.accident_type.is_some());
        }
        entries += count;
        roads += 1;
        let (lo, hi) = wilson_interval(accidents, entries, Z_95);
        if sampling.sequential && (hi <= sampling.acceptable_probability || lo > sampling.acceptable_probability) {
            break;
        }
    }
    (entries, accidents, roads)
}

#[test]
fn the_sampler_in_rounds_is_the_road_by_road_sampler() {
    let road = |r: u64| Ok(model(RoadClass::Good, 1 + r));
    let case = GustCase {
        gust_ms: 20.0,
        gust: crosswind(90.0),
    };
    let mut most_roads = 0;
    for (speed, p0, sequential) in [
        (55.0, 0.05, true),
        (60.0, 0.03, true),
        (65.0, 0.1, true),
        (60.0, 0.03, false),
    ] {
        let sampling = Sampling {
            entries_per_road: 6,
            max_entries: 90,
            acceptable_probability: p0,
            sequential,
            ..Sampling::default()
        };
        let e = &estimate_at_speed(&road, speed, &[case], &sampling).unwrap()[0];
        let plain = road_by_road(speed, &case, &sampling);
        assert_eq!((e.entries, e.accidents, e.roads), plain, "{speed} km/h, p0 {p0}: {e:?}");
        most_roads = most_roads.max(e.roads);
    }
    // Some case ran on past a group's roads, so the trajectories run ahead were used.
    assert!(most_roads > 8, "{most_roads}");
}

/// Pearson's correlation of successive values.
fn lag_one_correlation(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
    let cov: f64 = x.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    cov / var
}

#[test]
fn windows_at_the_default_spacing_are_independent_and_back_to_back_ones_are_not() {
    // What one window inherits from the one before is the vehicle's state at entry, which the
    // road put there. Its measure here: the lowest contact force of the windward rear tyre in
    // each window (no gust, so nothing but the road acts), on a 16 km average road at 60 km/h.
    let long = RoadSpec {
        points: 1 << 17,
        length_m: 16384.0,
        ..common::road(RoadClass::Average, 11)
    };
    let m = common::truck(Some(long), Criteria::default(), DEFAULT_RUN_IN_M);
    let speed = 60.0;
    let n_e = m.gust_entry_sample(speed);
    let minima = |spacing: usize| -> Vec<f64> {
        let count = ((m.last_entry_sample(speed) - n_e) / spacing + 1).min(400);
        let samples: Vec<usize> = (0..count).map(|j| n_e + j * spacing).collect();
        m.wind_free_snapshots(speed, &samples)
            .unwrap()
            .iter()
            .map(|s| m.branch(s, speed, 0.0, &Gust::default()).unwrap().min_contact_force_kn[1])
            .collect()
    };
    let spacing = Sampling::default().spacing_samples(m.solver().dt_s, m.window_samples());
    let apart = minima(spacing);
    let back_to_back = minima(m.window_samples());
    let (rho_apart, rho_adjacent) = (lag_one_correlation(&apart), lag_one_correlation(&back_to_back));
    eprintln!("lag-1 correlation: {rho_apart:.3} at the default spacing, {rho_adjacent:.3} back to back");
    // 400 pairs: the standard error of ρ is about 0.05.
    assert_eq!(apart.len(), 400);
    assert!(rho_apart.abs() < 0.2, "{rho_apart}");
    assert!(rho_adjacent > 0.4, "{rho_adjacent}");
}

/// The exact coverage of an interval rule at p: Σ over k of the binomial probability of k,
/// for the k whose interval holds p.
fn exact_coverage(p: f64, n: usize) -> f64 {
    let mut ln_pmf = n as f64 * (1.0 - p).ln(); // k = 0
    let mut total = 0.0;
    for k in 0..=n {
        if k > 0 {
            ln_pmf += ((n - k + 1) as f64 / k as f64).ln() + (p / (1.0 - p)).ln();
        }
        let (lo, hi) = wilson_interval(k, n, Z_95);
        if lo <= p && p <= hi {
            total += ln_pmf.exp();
        }
    }
    total
}

#[test]
fn the_wilson_interval_covers_a_known_probability_about_95_percent_of_the_time() {
    // Binomial draws from a separate generator: 4,000 samples of N = 400 with p = 1 % (the
    // advisory's case) and of N = 100 with p = 20 %; the share of intervals that hold p agrees
    // with the exact coverage, which lies within 2.5 points of 95 % (Wilson's coverage
    // oscillates with N and p, a little under 95 % at small N·p).
    let mut rng = ChaCha8Rng::seed_from_u64(2003);
    for (p, n) in [(0.01, 400usize), (0.2, 100)] {
        let trials = 4000;
        let covered = (0..trials)
            .filter(|_| {
                let k = (0..n).filter(|_| rng.random::<f64>() < p).count();
                let (lo, hi) = wilson_interval(k, n, Z_95);
                lo <= p && p <= hi
            })
            .count();
        let simulated = covered as f64 / trials as f64;
        let exact = exact_coverage(p, n);
        let se = (exact * (1.0 - exact) / trials as f64).sqrt();
        eprintln!("coverage at p = {p}, N = {n}: simulated {simulated:.4}, exact {exact:.4}");
        assert!((simulated - exact).abs() < 4.0 * se, "p = {p}: {simulated} vs {exact}");
        assert!((exact - 0.95).abs() < 0.025, "p = {p}: {exact}");
    }
}

#[test]
fn a_road_shorter_than_a_run_is_driven_again_with_one_entry_per_road() {
    let short = RoadSpec {
        points: 512,
        length_m: 64.0,
        ..common::road(RoadClass::Good, 1)
    };
    let m = common::truck(Some(short), Criteria::default(), DEFAULT_RUN_IN_M);
    // 64 m of profile: at 100 km/h (27.8 m/s) the run-in (50 m) and a window (13.9 m) with the
    // truck's wheelbase need more than one period, so only the paper's entry is sampled and
    // the run drives the start of the (periodic) profile again; at 5 km/h a run from the start
    // to a window's end needs 50 + 0.7 m plus the wheelbase, and entries fit until the rear
    // tyres' starting stretch would come round again.
    assert_eq!(m.last_entry_sample(100.0), m.gust_entry_sample(100.0));
    let case = GustCase {
        gust_ms: 20.0,
        gust: Gust::default(),
    };
    let sampling = Sampling {
        max_entries: 3,
        sequential: false,
        ..Sampling::default()
    };
    let estimates = estimate_at_speed(&|_| Ok(m.clone()), 100.0, &[case], &sampling).unwrap();
    assert_eq!(estimates[0].entries, 3);
    assert_eq!(estimates[0].roads, 3, "one entry on each of three roads");
    let at_5 = m.last_entry_sample(5.0);
    let (uv, dt) = (5.0 / 3.6, 0.005);
    let params = gustlimit::model::vehicle::TruckParameters::default();
    let span = params.front_axle_to_cg_m + params.rear_axle_to_cg_m;
    // The window's end (front tyres) within one period (64 m) of the rear tyres' start.
    let end_of_window = |entry: usize| uv * dt * (entry + 100) as f64 + span;
    assert!(end_of_window(at_5) <= 64.0 + 1e-9 && end_of_window(at_5 + 1) > 64.0 - 1e-9);
}
