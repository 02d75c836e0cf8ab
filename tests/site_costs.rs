//! What a site's policies cost with traffic (`costs` of a replay and of a climate), checked
//! against a plain implementation inside this test: its own hours, its own traffic (hour by
//! hour in UTC, the day of the week from the epoch), its own postings (from `GET
//! /sites/{name}/table` and the policy's bands as written), and its own probabilities, from the
//! model run directly over every wind of each reading's cell on a lattice finer than the
//! service's.

use gustlimit::api::error::parse;
use gustlimit::api::sites::{
    ClassTraffic, Costs, PolicyKind, ReadingBlock, Record, Sites, replay_costed, replay_with, table_of,
};
use gustlimit::api::{ApiError, Context};
use gustlimit::model::exposure::GustMet;
use gustlimit::model::simulate::Model;
use rayon::prelude::*;
use serde_json::json;

use crate::common;

/// A smooth-deck site with one class, UTC clocks, one direction sector in its own table, and a
/// policy in m/s: open to 12, 80 km/h to 20, closed to 22 (and above).
const SITE: &str = r#"
name = "costs-bridge"
description = "A test site"
deck_bearing_deg = 90.0
road_class = "none"
gust_ladder_ms = [10.0, 20.0]
mean_to_gust_factor = 1.5
direction_sector_deg = 90.0
exposed_length_m = 1200.0

[margin]
speed_margin_kmh = 5.0

[hysteresis]
hold_s = 600.0
margin_ms = 1.0
stale_after_s = 7200.0

[[vehicle_classes]]
name = "lorry"
preset = "xu-guo-truck"

[policy]
name = "a test policy"
source = "this test"
gust_unit = "m/s"
speed_unit = "km/h"
sign_step = 10.0
normal_limit = 100.0

[[policy.bands]]
up_to = 12.0
postings = ["open"]

[[policy.bands]]
up_to = 20.0
postings = [80.0]

[[policy.bands]]
up_to = 22.0
postings = ["closed"]
"#;

/// 2026-12-18 (a Friday) 20:00 UTC.
const START_S: f64 = 1_797_624_000.0;

/// The record: 30 readings, each gust above the last (so no posting ever relaxes), every
/// direction, spaced 30 minutes apart and by 0, 5 or 10 minutes more, across Friday night into
/// Saturday.
fn record() -> Vec<(f64, f64, f64)> {
    (0..30)
        .map(|i| {
            let t = START_S + i as f64 * 1800.0 + (i % 3) as f64 * 300.0;
            (t, 2.0 + i as f64 * 0.6, (i * 37 % 360) as f64)
        })
        .collect()
}

fn blocks() -> Vec<ReadingBlock> {
    record()
        .iter()
        .map(|&(t, g, d)| {
            let time = jiff::Timestamp::from_second(t as i64).unwrap().to_string();
            serde_json::from_value(json!({"time": time, "gust_ms": g, "direction_from_deg": d})).unwrap()
        })
        .collect()
}

/// Weekday hour h: 10 + h crossings; weekend hour h: 50 − h.
fn weekday(h: usize) -> f64 {
    10.0 + h as f64
}
fn weekend(h: usize) -> f64 {
    50.0 - h as f64
}

fn traffic() -> Vec<ClassTraffic> {
    vec![ClassTraffic {
        per_hour: None,
        weekday: Some((0..24).map(weekday).collect()),
        weekend: Some((0..24).map(weekend).collect()),
    }]
}

/// The crossings in `[t, t + d)`, minute by minute (every time here is a whole minute).
fn crossings(t: f64, d: f64) -> f64 {
    let mut n = 0.0;
    let mut m = t;
    while m < t + d {
        let day = (m / 86_400.0).floor() as i64;
        let hour = ((m as i64).rem_euclid(86_400) / 3600) as usize;
        // 1970-01-01 was a Thursday.
        let saturday_or_sunday = matches!((day + 3).rem_euclid(7), 5 | 6);
        n += if saturday_or_sunday {
            weekend(hour)
        } else {
            weekday(hour)
        } / 60.0;
        m += 60.0;
    }
    n
}

/// The exposure's band tops as its docs state them: the site's ladder and the policy's tops,
/// the widest band halved (the lowest of equals) until there are 20.
fn exposure_tops() -> Vec<f64> {
    let mut tops = vec![10.0, 12.0, 20.0, 22.0];
    while tops.len() < 20 {
        let widths: Vec<f64> = (0..tops.len())
            .map(|i| tops[i] - if i == 0 { 0.0 } else { tops[i - 1] })
            .collect();
        let widest = widths.iter().cloned().fold(0.0, f64::max);
        let i = widths.iter().position(|w| *w > widest - 1e-9).unwrap();
        let bottom = if i == 0 { 0.0 } else { tops[i - 1] };
        tops.insert(i, (bottom + tops[i]) / 2.0);
    }
    tops
}

/// 1 when some wind of the cell holding a gust from `from_deg` has an accident at `speed_kmh`:
/// every gust of its band at 0.25 m/s (both ends), every gust direction of its 10° sector on
/// both carriageways at 0.5°.
fn cell_probability(model: &Model, gust_ms: f64, from_deg: f64, speed_kmh: f64) -> f64 {
    let tops = exposure_tops();
    let b = tops
        .iter()
        .position(|t| gust_ms <= *t)
        .expect("a gust within the bands");
    let (lo, hi) = (if b == 0 { 0.0 } else { tops[b - 1] }, tops[b]);
    // The wind blows toward from + 180°; the deck runs at 90°.
    let angle = (from_deg + 180.0 - 90.0).rem_euclid(180.0);
    let acute = if angle > 90.0 { 180.0 - angle } else { angle };
    let s = ((acute / 10.0 - 1e-9).ceil().max(1.0) as usize - 1).min(8);
    let (a0, a1) = (s as f64 * 10.0, s as f64 * 10.0 + 10.0);
    let gusts: Vec<f64> = (0..)
        .map(|j| lo + j as f64 * 0.25)
        .take_while(|g| *g < hi)
        .chain([hi])
        .collect();
    let directions: Vec<f64> = (0..=20)
        .map(|k| a0 + k as f64 * 0.5)
        .flat_map(|d| [d, 180.0 - d])
        .filter(|d| *d <= a1 || *d >= 180.0 - a1)
        .collect();
    let any = directions.par_iter().any(|&d| {
        gusts
            .iter()
            .any(|&g| g > 0.0 && common::has_accident(model, d, g, speed_kmh))
    });
    if any { 1.0 } else { 0.0 }
}

/// The stricter of two speeds a policy lets the lorry drive (none: closed).
fn stricter(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a?.min(b?))
}

/// (accidents, crossings, closed hours, slowed hours) of a policy, the plain way: `posted(g)` is
/// the speed (km/h) the policy lets the lorry drive in a gust `g`, none where closed, and
/// `probability(gust, from_deg, speed)` a crossing's. The rule of time as docs/operations.md
/// states it, on this record whose gusts only rise: the first reading starts strict (closed); the
/// second, 30 minutes on, covers the 10-minute hold, so the run's strictest demand with the 1 m/s
/// margin is put in force; from then each reading tightens at once and nothing relaxes.
fn plain_with(posted: impl Fn(f64) -> Option<f64>, probability: impl Fn(f64, f64, f64) -> f64) -> [f64; 4] {
    let r = record();
    let mut gaps: Vec<f64> = r.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let mut sorted = gaps.clone();
    sorted.sort_by(f64::total_cmp);
    gaps.push(sorted[sorted.len() / 2]);
    let margin_ms = 1.0;
    let mut out = [0.0; 4];
    let mut in_force = None;
    for (i, (&(t, g, d), &dt)) in r.iter().zip(&gaps).enumerate() {
        in_force = match i {
            0 => None,
            1 => stricter(posted(r[0].1 + margin_ms), posted(g + margin_ms)),
            _ => stricter(in_force, posted(g)),
        };
        let n = crossings(t, dt);
        out[1] += n;
        match in_force {
            None => out[2] += dt / 3600.0,
            Some(v) => out[0] += n * probability(g, d, v),
        }
    }
    out
}

/// [`plain_with`] every crossing meeting the reading's gust at its cell's worst wind.
fn plain(posted: impl Fn(f64) -> Option<f64>) -> [f64; 4] {
    let model = common::decision_truck();
    plain_with(posted, |g, d, v| cell_probability(&model, g, d, v))
}

fn replayed(met: GustMet) -> (Costs, f64, Vec<Vec<gustlimit::model::advisory::Posting>>) {
    let ctx = Context::default();
    let sites = Sites::from_files([("costs.toml".to_string(), SITE.to_string())], &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    let site = sites.get("costs-bridge").unwrap();
    let answer = replay_costed(site, &Record::Readings(blocks()), (Some(&traffic()), met), &ctx).unwrap();
    let table = table_of(site).unwrap();
    (answer.costs.unwrap(), answer.years, table.classes[0].postings.clone())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + b.abs())
}

/// The speed the site's own postings (`table`, its one sector) let the lorry drive in a gust
/// `g`: open is driven at the lower of the policy's normal limit (100 km/h) and the lorry's top
/// speed (90 km/h, its fleet file's).
fn model_speed(table: &[Vec<gustlimit::model::advisory::Posting>], g: f64) -> Option<f64> {
    let band = [10.0, 20.0].iter().position(|t| g <= *t).unwrap_or(2);
    let p = table[0].get(band).copied()?;
    match p.status {
        gustlimit::model::advisory::LimitStatus::Closed => None,
        gustlimit::model::advisory::LimitStatus::Restricted => p.limit_kmh,
        gustlimit::model::advisory::LimitStatus::Open => Some(p.limit_kmh.unwrap_or(90.0)),
    }
}

/// The speed the published policy lets the lorry drive in a gust `g`: open is the lorry's top
/// speed, below the normal limit.
fn published_speed(g: f64) -> Option<f64> {
    match g {
        g if g <= 12.0 => Some(90.0),
        g if g <= 20.0 => Some(80.0),
        _ => None,
    }
}

/// Rice's probability over the site's 1,200 m ([`common::rice`]).
fn rice(level_ms: f64, gust_ms: f64, speed_kmh: f64) -> f64 {
    common::rice(level_ms, gust_ms, speed_kmh, 1200.0)
}

/// The model's critical gust at `speed_kmh` for a wind from `from_deg`: over every gust direction
/// of its 10° sector on both carriageways at 0.5°, the lowest gust with an accident, by bisection
/// to 0.01 m/s between 0 and 30 m/s (an accident at a gust has one at every higher gust, here).
fn critical_gust_ms(model: &Model, from_deg: f64, speed_kmh: f64) -> f64 {
    let angle = (from_deg + 180.0 - 90.0).rem_euclid(180.0);
    let acute = if angle > 90.0 { 180.0 - angle } else { angle };
    let s = ((acute / 10.0 - 1e-9).ceil().max(1.0) as usize - 1).min(8);
    let a0 = s as f64 * 10.0;
    let directions: Vec<f64> = (0..=20)
        .map(|k| a0 + k as f64 * 0.5)
        .flat_map(|d| [d, 180.0 - d])
        .collect();
    common::lowest_accident_gust_ms(model, &directions, speed_kmh, 30.0)
}

#[test]
fn the_costs_of_a_record_met_over_each_crossing_agree_with_a_plain_implementation() {
    let (costs, years, table) = replayed(GustMet::Crossing);
    assert_eq!(costs.assumptions.gust_met, GustMet::Crossing);
    assert_eq!(costs.assumptions.exposed_length_m, 1200.0);
    assert!((costs.assumptions.upcrossing_rate_hz / common::upcrossing_rate_hz() - 1.0).abs() < 1e-3);
    let model = common::decision_truck();
    let tops = exposure_tops();
    // Each (sector, speed)'s critical gust, once.
    let cache = std::sync::Mutex::new(std::collections::HashMap::new());
    let critical = |d: f64, v: f64| {
        let angle = (d + 90.0).rem_euclid(180.0);
        let key = (
            ((if angle > 90.0 { 180.0 - angle } else { angle }) / 10.0 - 1e-9).ceil() as i64,
            (v * 100.0) as i64,
        );
        if let Some(u) = cache.lock().unwrap().get(&key) {
            return *u;
        }
        let u = critical_gust_ms(&model, d, v);
        cache.lock().unwrap().insert(key, u);
        u
    };
    // The band holding the critical gust: the service reads its bottom (the last top if none).
    let bottom_of = |u: f64| match tops.iter().position(|t| u <= *t) {
        Some(0) => 0.0,
        Some(b) => tops[b - 1],
        None => *tops.last().unwrap(),
    };
    for kind in [PolicyKind::Model, PolicyKind::Published] {
        let speed = |g: f64| match kind {
            PolicyKind::Model => model_speed(&table, g),
            PolicyKind::Published => published_speed(g),
        };
        let [upper, n, closed, _] = plain_with(speed, |g, d, v| rice(bottom_of(critical(d, v)), g, v));
        let [own, ..] = plain_with(speed, |g, d, v| rice(critical(d, v), g, v));
        let c = &costs.policies.iter().find(|p| p.policy == kind).unwrap().classes[0];
        let got = c.expected_accidents_per_year * years;
        println!(
            "{kind:?}: {got} expected accidents; plain {upper} at the bands' bottoms, {own} at the model's own critical gusts; {n} crossings"
        );
        assert!(close(c.crossings_per_year * years, n));
        assert!(close(c.hours_closed_per_year * years, closed));
        assert!(
            (got - upper).abs() <= 1e-6 * (1.0 + upper),
            "{kind:?}: {got} vs {upper}"
        );
        // An upper estimate of the model's own, whose interval holds it.
        let [lo, hi] = c.accidents_interval_per_year.map(|a| a * years);
        assert!(
            lo <= own + 1e-9 && own <= hi + 1e-9,
            "{kind:?}: {own} outside [{lo}, {hi}]"
        );
    }
}

#[test]
fn the_costs_of_a_record_under_the_reading_s_peak_agree_with_a_plain_implementation() {
    let (costs, years, table) = replayed(GustMet::ReadingPeak);
    assert_eq!(costs.assumptions.gust_met, GustMet::ReadingPeak);
    assert_eq!(costs.policies.len(), 2);
    // The site's own postings: the table's one sector, by its ladder; open is driven at the
    // policy's normal limit.
    let model_speed = |g: f64| model_speed(&table, g);
    let mut accidents = Vec::new();
    for (kind, speed) in [
        (PolicyKind::Model, &model_speed as &dyn Fn(f64) -> Option<f64>),
        (PolicyKind::Published, &published_speed),
    ] {
        let got = costs.policies.iter().find(|p| p.policy == kind).unwrap();
        let [acc, n, closed, _] = plain(speed);
        let c = &got.classes[0];
        assert!(
            close(c.crossings_per_year * years, n),
            "{kind:?}: {} vs {n}",
            c.crossings_per_year * years
        );
        assert!(
            close(c.expected_accidents_per_year * years, acc),
            "{kind:?}: {} vs {acc}",
            c.expected_accidents_per_year * years
        );
        assert!(
            close(c.hours_closed_per_year * years, closed),
            "{kind:?}: closed {}",
            c.hours_closed_per_year
        );
        // A smooth deck's probabilities are exact: the interval is the point, and every wind
        // here is within the bands.
        assert_eq!(c.accidents_interval_per_year, [c.expected_accidents_per_year; 2]);
        assert_eq!(c.hours_without_evidence_per_year, 0.0);
        assert_eq!(got.all.expected_accidents_per_year, c.expected_accidents_per_year);
        accidents.push(acc);
    }
    // The figure tells the two apart: the published policy drives 80 km/h into gusts of 20 m/s.
    assert!(accidents[1] > 0.0 && accidents[0] == 0.0, "{accidents:?}");
}

#[test]
fn a_climate_s_costs_take_its_hours_at_the_mean_traffic() {
    let ctx = Context::default();
    let sites = Sites::from_files([("costs.toml".to_string(), SITE.to_string())], &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    let site = sites.get("costs-bridge").unwrap();
    let request = json!({
        "sectors": [{"direction_from_deg": 0, "share": 1, "weibull_k": 2, "weibull_c_ms": 6}],
        "traffic": [{"per_hour": 30}],
        "gust_met": "reading_peak",
    });
    let req: gustlimit::api::sites::ClimateRequest = parse(request.to_string().as_bytes()).unwrap();
    let answer = gustlimit::api::sites::climate(site, &req, &ctx).unwrap();
    let costs = answer.costs.unwrap();
    let published = costs
        .policies
        .iter()
        .find(|p| p.policy == PolicyKind::Published)
        .unwrap();
    let c = &published.classes[0];
    // Closed above 20 m/s of gust, a mean of 20/1.5: 8,760 × exp(−(u/6)²) hours.
    let closed_h = 8760.0 * (-(20.0f64 / 1.5 / 6.0).powi(2)).exp();
    assert!(
        close(c.hours_closed_per_year, closed_h),
        "{} vs {closed_h}",
        c.hours_closed_per_year
    );
    assert!(close(c.vehicles_closed_out_per_year, 30.0 * closed_h));
    assert!(close(c.crossings_per_year, 30.0 * 8760.0));
    // Slowed from 12 to 20 m/s.
    let slowed_h = 8760.0 * ((-(12.0f64 / 1.5 / 6.0).powi(2)).exp() - (-(20.0f64 / 1.5 / 6.0).powi(2)).exp());
    assert!(
        close(c.hours_slowed_per_year, slowed_h),
        "{} vs {slowed_h}",
        c.hours_slowed_per_year
    );
    assert!(c.expected_accidents_per_year <= 30.0 * (8760.0 - closed_h) + 1e-6);
    let model = costs.policies.iter().find(|p| p.policy == PolicyKind::Model).unwrap();
    assert_eq!(model.classes[0].expected_accidents_per_year, 0.0);
}

#[test]
fn a_climate_s_expected_accidents_agree_with_a_plain_implementation() {
    let ctx = Context::default();
    let sites = Sites::from_files([("costs.toml".to_string(), SITE.to_string())], &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    let site = sites.get("costs-bridge").unwrap();
    // 36 sectors of 10°: the wind from 30° (60° to the deck, which runs east: a quartering
    // wind, worse for the lorry than one square to the road) holds nearly all the hours; the
    // rest hold a share of 1e-12 each.
    let sectors: Vec<_> = (0..36)
        .map(|i| {
            let share = if i == 3 { 1.0 } else { 1e-12 };
            json!({"direction_from_deg": i as f64 * 10.0, "share": share, "weibull_k": 2, "weibull_c_ms": 6})
        })
        .collect();
    let model = common::decision_truck();
    let tops = exposure_tops();
    for met in ["reading_peak", "crossing"] {
        let request = json!({"sectors": sectors, "traffic": [{"per_hour": 30}], "gust_met": met});
        let req: gustlimit::api::sites::ClimateRequest = parse(request.to_string().as_bytes()).unwrap();
        let costs = gustlimit::api::sites::climate(site, &req, &ctx).unwrap().costs.unwrap();
        let got = costs
            .policies
            .iter()
            .find(|p| p.policy == PolicyKind::Published)
            .unwrap();
        // The plain way: each exposure band's Weibull hours (gusts of 1.5 × the hourly mean) at
        // the published posting of its top, its P at its top for the sector's winds: that of the
        // worse of its two cells under the reading's peak; over the crossing, Rice's at the bottom
        // of the band holding the lower of their critical gusts.
        let exceed = |gust_ms: f64| (-(gust_ms / 1.5 / 6.0).powi(2)).exp();
        let mut accidents = 0.0;
        let mut bottom = 0.0;
        for &top in &tops {
            let hours = 8760.0 * (exceed(bottom) - exceed(top));
            if let Some(v) = published_speed(top) {
                let p = if met == "crossing" {
                    // The sector spans winds from 25° to 35°: acute angles 55° to 65°, two of
                    // the exposure's 10° sectors.
                    let u = critical_gust_ms(&model, 25.0, v).min(critical_gust_ms(&model, 35.0, v));
                    let b = tops
                        .iter()
                        .position(|t| u <= *t)
                        .map_or(*tops.last().unwrap(), |b| if b == 0 { 0.0 } else { tops[b - 1] });
                    rice(b, top, v)
                } else {
                    cell_probability(&model, top, 25.0, v).max(cell_probability(&model, top, 35.0, v))
                };
                accidents += 30.0 * hours * p;
            }
            bottom = top;
        }
        let c = &got.classes[0];
        println!(
            "{met}: {} expected accidents a year, plain {accidents}",
            c.expected_accidents_per_year
        );
        assert!(
            (c.expected_accidents_per_year - accidents).abs() <= 1e-6 * accidents.max(1.0),
            "{met}: {} vs {accidents}",
            c.expected_accidents_per_year
        );
        assert!(accidents > 0.0);
    }
}

#[test]
fn traffic_that_does_not_fit_the_site_is_refused_naming_the_entry() {
    let ctx = Context::default();
    let sites = Sites::from_files([("costs.toml".to_string(), SITE.to_string())], &ctx).unwrap();
    let site = sites.get("costs-bridge").unwrap();
    let record = Record::Readings(blocks());
    let bad = |t: serde_json::Value| {
        let t: Vec<ClassTraffic> = serde_json::from_value(t).unwrap();
        replay_with(site, &record, Some(&t), &ctx).unwrap_err()
    };
    let two = bad(json!([{"per_hour": 1}, {"per_hour": 2}]));
    assert!(matches!(&two, ApiError::Conflict(f) if f.field == "traffic"), "{two:?}");
    let short = bad(json!([{"weekday": vec![1.0; 23], "weekend": vec![1.0; 24]}]));
    assert!(
        matches!(&short, ApiError::Invalid(f) if f.field == "traffic[0].weekday"),
        "{short:?}"
    );
    let negative = bad(json!([{"per_hour": -1}]));
    assert!(
        matches!(&negative, ApiError::Invalid(f) if f.field == "traffic[0].per_hour"),
        "{negative:?}"
    );
    let both = bad(json!([{"per_hour": 1, "weekday": vec![1.0; 24], "weekend": vec![1.0; 24]}]));
    assert!(
        matches!(&both, ApiError::Invalid(f) if f.field == "traffic[0]"),
        "{both:?}"
    );
}

#[test]
fn traffic_on_a_rough_deck_is_refused_as_a_conflict_with_the_site() {
    let ctx = Context::default();
    let rough = SITE.replace("road_class = \"none\"", "road_class = \"good\"");
    // A policy is audited on a smooth deck only: the rough site states none.
    let rough = &rough[..rough.find("[policy]").unwrap()];
    let sites = Sites::from_files([("rough.toml".to_string(), rough.to_string())], &ctx).unwrap();
    let site = sites.get("costs-bridge").unwrap();
    assert_eq!(site.exposure_status(), gustlimit::api::sites::TableStatus::Ready);
    let refused = replay_with(site, &Record::Readings(blocks()), Some(&traffic()), &ctx).unwrap_err();
    assert!(
        matches!(&refused, ApiError::Conflict(f) if f.field == "traffic" && f.message.contains("smooth deck")),
        "{refused:?}"
    );
}

#[test]
fn the_exposure_is_held_to_the_table_s_budget_as_it_runs() {
    let ctx = Context::default();
    let sites = Sites::from_files([("costs.toml".to_string(), SITE.to_string())], &ctx).unwrap();
    let site = sites.get("costs-bridge").unwrap();
    site.compute(&ctx).unwrap();
    // The same site computed under a budget of 10,000 integration steps: spent long before the
    // exposure's 9 sectors × 20 bands are searched.
    let mut small = Context::default();
    small.limits.max_steps_per_site_table = 10_000.0;
    let spent = site.compute_exposure(&small).unwrap_err();
    assert!(
        matches!(
            spent,
            ApiError::Model(gustlimit::model::ModelError::StepAllowanceSpent { .. })
        ),
        "{spent:?}"
    );
    assert_eq!(site.exposure_status(), gustlimit::api::sites::TableStatus::Failed);
    // A call with traffic is told the exposure is not ready, and why it stands.
    let refused = replay_with(site, &Record::Readings(blocks()), Some(&traffic()), &ctx).unwrap_err();
    assert!(
        matches!(
            &refused,
            ApiError::NotReady {
                what: "exposure",
                status: "failed",
                ..
            }
        ),
        "{refused:?}"
    );
    // The allowance is lifted afterwards: the next computation under the default budget runs.
    site.compute_exposure(&ctx).unwrap();
    assert!(replay_with(site, &Record::Readings(blocks()), Some(&traffic()), &ctx).is_ok());
}

#[test]
fn severn_s_own_postings_cost_no_more_than_tightening_at_once_on_two_real_years() {
    // The shipped Severn site, and the same site tightening at once (its count trigger taken
    // out): the span rule must leave the count trigger no room below what the readings demand
    // on an hourly record.
    let ctx = Context::default();
    let severn = include_str!("../config/sites/severn-bridge.toml");
    let (from, to) = (
        severn.find("[hysteresis.tighten]").unwrap(),
        severn.find("[hysteresis.relax]").unwrap(),
    );
    let at_once = format!("{}{}", &severn[..from], &severn[to..])
        .replace("name = \"severn-bridge\"", "name = \"severn-at-once\"");
    let sites = Sites::from_files(
        [
            ("severn-bridge.toml".to_string(), severn.to_string()),
            ("severn-at-once.toml".to_string(), at_once),
        ],
        &ctx,
    )
    .unwrap();
    assert!(sites.get("severn-at-once").unwrap().file.hysteresis.tighten.is_none());
    sites.compute_all(&ctx).unwrap();
    let traffic: Vec<ClassTraffic> = serde_json::from_str(include_str!("../docs/examples/lorry-traffic.json")).unwrap();
    let model_accidents = |site: &str, record: &str| {
        let answer = replay_with(
            sites.get(site).unwrap(),
            &Record::Csv(record.to_string()),
            Some(&traffic),
            &ctx,
        )
        .unwrap();
        let costs = answer.costs.unwrap();
        let model = costs.policies.iter().find(|p| p.policy == PolicyKind::Model).unwrap();
        (model.all.expected_accidents_per_year, model.all.crossings_per_year)
    };
    for (name, record) in [
        ("Sand Point", include_str!("data/tmy3-703165-sand-point-ak-wind.csv")),
        ("Greensboro", include_str!("data/tmy3-723170-greensboro-nc-wind.csv")),
    ] {
        let (own, crossings) = model_accidents("severn-bridge", record);
        let (once, _) = model_accidents("severn-at-once", record);
        assert!(crossings > 500_000.0, "{name}: {crossings} crossings");
        assert!(
            own <= once,
            "{name}: {own} expected accidents a year against {once} tightening at once"
        );
    }
}
