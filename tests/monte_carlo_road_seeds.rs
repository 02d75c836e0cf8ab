//! Monte Carlo over road seeds (`/accident-probability`): one seed is the single run, the
//! same base seed gives the same answer, and every seed's answer is its own search's.

use gustlimit::api::error::parse;
use gustlimit::api::response::AccidentProbabilityResponse;
use gustlimit::api::{Context, decision, ops};
use gustlimit::model::accident::SearchMethod;
use gustlimit::model::simulate::Cancel;
use serde_json::{Value, json};

fn monte_carlo(body: Value) -> AccidentProbabilityResponse {
    let req = parse(body.to_string().as_bytes()).unwrap();
    let plan = decision::plan_accident_probability(&req, &Context::default()).unwrap();
    decision::run_accident_probability(&plan, &Cancel::new()).unwrap()
}

fn single(seed: u64, gust_ms: f64) -> gustlimit::api::response::AccidentSpeedResponse {
    single_on("average", seed, gust_ms)
}

fn single_on(class: &str, seed: u64, gust_ms: f64) -> gustlimit::api::response::AccidentSpeedResponse {
    let body = json!({"gust_speed_ms": gust_ms, "road": {"class": class, "seed": seed}});
    let req = parse(body.to_string().as_bytes()).unwrap();
    ops::run_accident_speed(
        &ops::plan_accident_speed(&req, &Context::default()).unwrap(),
        &Cancel::new(),
    )
    .unwrap()
}

#[test]
fn one_seed_is_the_single_run() {
    let mc = monte_carlo(json!({"gust_speed_ms": 20, "seeds": 1, "road": {"class": "average", "seed": 7}}));
    let one = single(7, 20.0);
    assert_eq!(mc.accident_speeds.len(), 1);
    assert_eq!(mc.accident_speeds[0].seed, 7);
    assert_eq!(mc.accident_speeds[0].accident_speed_kmh, one.accident_speed_kmh);
    assert_eq!(mc.accident_speeds[0].accident_type, one.accident_type);
    assert_eq!(mc.model, one.model);
    assert_eq!(mc.search.method_used, one.search.method_used);
    for q in &mc.quantiles {
        assert_eq!(q.accident_speed_kmh, one.accident_speed_kmh, "quantile {}", q.quantile);
    }
    // F(v) is the step at the accident speed.
    let v_a = one.accident_speed_kmh.unwrap();
    for p in &mc.probability {
        let expected = if p.vehicle_speed_kmh >= v_a { 1.0 } else { 0.0 };
        assert_eq!(p.share_accident_at_or_below, expected, "{} km/h", p.vehicle_speed_kmh);
    }
}

#[test]
fn every_seed_is_its_own_search_and_the_base_seed_reproduces_the_answer() {
    let body = json!({"gust_speed_ms": 22.5, "seeds": 6, "road": {"class": "average", "seed": 40}, "quantiles": [0.05, 0.5, 1.0]});
    let a = monte_carlo(body.clone());
    let b = monte_carlo(body);
    assert_eq!(a, b, "same base seed, same answer");
    let mut speeds = Vec::new();
    for (i, s) in a.accident_speeds.iter().enumerate() {
        assert_eq!(s.seed, 40 + i as u64);
        let one = single(s.seed, 22.5);
        assert_eq!(s.accident_speed_kmh, one.accident_speed_kmh, "seed {}", s.seed);
        assert_eq!(s.accident_type, one.accident_type);
        speeds.push(s.accident_speed_kmh.unwrap_or(f64::INFINITY));
    }
    speeds.sort_by(f64::total_cmp);
    // k = ⌈qN⌉: 1st, 3rd and 6th of six.
    let q: Vec<Option<f64>> = a.quantiles.iter().map(|q| q.accident_speed_kmh).collect();
    let finite = |v: f64| v.is_finite().then_some(v);
    assert_eq!(q, vec![finite(speeds[0]), finite(speeds[2]), finite(speeds[5])]);
    assert!(
        speeds.windows(2).any(|w| w[0] != w[1]),
        "the road realisations differ: {speeds:?}"
    );
    // Another base seed: other roads.
    let c = monte_carlo(json!({"gust_speed_ms": 22.5, "seeds": 6, "road": {"class": "average", "seed": 41}}));
    assert_eq!(
        c.accident_speeds[0].accident_speed_kmh,
        a.accident_speeds[1].accident_speed_kmh
    );
}

#[test]
fn the_probability_at_each_speed_counts_every_roads_outcome() {
    let body = json!({"gust_speed_ms": 20, "seeds": 4, "road": {"class": "average", "seed": 1},
        "search": {"min_speed_kmh": 40, "count": 25}, "outcomes_at_each_speed": true});
    let full = monte_carlo(body);
    let mut body = json!({"gust_speed_ms": 20, "seeds": 4, "road": {"class": "average", "seed": 1},
        "search": {"min_speed_kmh": 40, "count": 25}});
    let quick = monte_carlo(body.take());
    // The accident speeds read off the full grid are the climbs' answers.
    assert_eq!(full.accident_speeds, quick.accident_speeds);
    for (p, q) in full.probability.iter().zip(&quick.probability) {
        assert_eq!(p.share_accident_at_or_below, q.share_accident_at_or_below);
        let at = p.share_accident_at.unwrap();
        assert_eq!(q.share_accident_at, None);
        // An accident at v means the accident speed is at or below v.
        assert!(at <= p.share_accident_at_or_below + 1e-12, "{p:?}");
        // Every road whose accident speed is exactly v has an accident at v.
        let exactly = full
            .accident_speeds
            .iter()
            .filter(|s| s.accident_speed_kmh == Some(p.vehicle_speed_kmh))
            .count() as f64
            / 4.0;
        assert!(at >= exactly - 1e-12, "{p:?}");
    }
    assert_eq!(full.search.evaluations, 4 * 25);
}

#[test]
fn on_a_smooth_road_every_seed_is_the_same_road() {
    let mc = monte_carlo(json!({"gust_speed_ms": 20, "seeds": 50}));
    let one = single_on("none", 1, 20.0);
    assert_eq!(mc.seeds, 50);
    assert_eq!(mc.accident_speeds.len(), 50);
    assert!(one.accident_speed_kmh.is_some());
    assert!(
        mc.accident_speeds
            .iter()
            .all(|s| s.accident_speed_kmh == one.accident_speed_kmh)
    );
    assert_eq!(mc.quantiles[0].accident_speed_kmh, one.accident_speed_kmh);
    // One road was searched, as /accident-speed searches it.
    assert_eq!(mc.search.method_used, one.search.method_used);
    assert_eq!(mc.search.evaluations, one.search.evaluations);
    // The search asked for is the search that runs.
    let climbed = monte_carlo(json!({"gust_speed_ms": 20, "seeds": 5, "search": {"method": "climb"}}));
    assert_eq!(climbed.search.method_used, SearchMethod::Climb);
    assert_eq!(climbed.accident_speeds[0].accident_speed_kmh, one.accident_speed_kmh);
}
