//! A site posts no limit at which the model has an accident, for any wind its cells stand for.
//!
//! A posting stands for every wind angle of its direction sector and every gust of its band. The
//! table searches each cell on a lattice of 1° by 0.5 m/s (`model::worst_case`); these tests
//! scan every angle from 0° to 90° at 0.5° and every gust up to the ladder's top at 0.25 m/s,
//! twice as fine in each, for both carriageways, and run the model itself (not the advisory)
//! at the posted limit: no wind may give an accident there, or at any speed the posting's speed
//! margin covers.
//!
//! The example site is checked cell by cell from its table; a second site with another deck
//! bearing, sector width, gust factor and margin is checked through its live call, one reading
//! at a time, so that the reading's direction from north is turned into the deck angle too; and
//! that site with a gust rising over 0.5 s is checked cell by cell in its own gust.

use gustlimit::api::Context;
use gustlimit::api::decision::plan_speed_limits;
use gustlimit::api::request::SpeedLimitsRequest;
use gustlimit::api::sites::{PostingsRequest, ReadingBlock, Site, Sites, postings_at};
use gustlimit::model::advisory::{LimitStatus, Posting};
use gustlimit::model::simulate::Model;
use rayon::prelude::*;

use crate::common;

/// The grid step of the advisory's search (km/h).
const GRID_STEP_KMH: f64 = 2.5;
/// The top of the advisory's search grid (km/h): an open posting without a cap claims it.
const GRID_TOP_KMH: f64 = 200.0;

/// The site's classes as models (its criteria, or a decision's: the windward side), with the
/// design-gust factor and speed margin of its advisory, and each class's top speed.
fn models(site: &Site, ctx: &Context) -> (Vec<(Model, Option<f64>)>, f64, f64) {
    let f = &site.file;
    let request: SpeedLimitsRequest = serde_json::from_value(serde_json::json!({
        "gust_ladder": f.gust_ladder_ms,
        "vehicle_classes": f.vehicle_classes,
        "margin": f.margin,
        "road": {"class": f.road_class},
        "criteria": f.criteria,
        "gust_shape": f.gust.as_ref().and_then(|g| g.shape),
        "gust_rise_time_s": f.gust.as_ref().and_then(|g| g.rise_time_s),
    }))
    .unwrap();
    let plan = plan_speed_limits(&request, ctx).unwrap();
    let models = plan
        .classes
        .iter()
        .zip(&plan.top_speeds_kmh)
        .map(|((_, setup), top)| (setup.build().unwrap(), *top))
        .collect();
    (models, plan.margin.gust_factor, plan.margin.speed_margin_kmh)
}

/// The speed at which a posting must have no accident: its limit, raised by its speed margin
/// (a limit is at most the accident speed less the margin, and one grid step below it). An open
/// posting without a limit claims the class's top speed, or the grid's top.
fn speed_to_check(posting: &Posting, margin_kmh: f64, top_speed_kmh: Option<f64>) -> Option<f64> {
    if posting.status == LimitStatus::Closed {
        return None;
    }
    let limit = posting.limit_kmh.unwrap_or(top_speed_kmh.unwrap_or(GRID_TOP_KMH));
    let above = (margin_kmh / GRID_STEP_KMH - 1e-9).ceil().max(1.0) * GRID_STEP_KMH;
    Some((limit + above - GRID_STEP_KMH).min(GRID_TOP_KMH))
}

/// Every wind of the scan: (acute angle to the deck, gust in m/s).
fn winds(top_ms: f64) -> Vec<(f64, f64)> {
    let angles = (0..=180).map(|i| i as f64 * 0.5);
    let gusts: Vec<f64> = (0..=(top_ms / 0.25).round() as usize)
        .map(|j| j as f64 * 0.25)
        .collect();
    angles.flat_map(|a| gusts.iter().map(move |g| (a, *g))).collect()
}

/// Whether the class has an accident at `speed_kmh` with the design gust at `acute_deg` to the
/// deck, met by either carriageway (the gust direction `a` or `180° − a`).
fn accident(model: &Model, acute_deg: f64, design_ms: f64, speed_kmh: f64) -> Option<f64> {
    [acute_deg, 180.0 - acute_deg]
        .into_iter()
        .find(|d| common::has_accident(model, *d, design_ms, speed_kmh))
}

#[test]
fn the_example_site_posts_no_limit_with_an_accident_anywhere_in_its_cells() {
    let ctx = Context::default();
    let sites = Sites::embedded(&ctx).unwrap();
    let site = sites.get("example-bridge").unwrap();
    assert!(models(site, &ctx).2 > 0.0, "the example states a speed margin");
    assert_no_accident_in_any_cell(site, &ctx);
}

#[test]
fn a_site_whose_gust_rises_posts_no_limit_with_an_accident_anywhere_in_its_cells() {
    // The other site with a gust rising as ½(1 − cos) over 0.5 s: its table is searched, and
    // scanned here, in that gust.
    let ctx = Context::default();
    let text = OTHER_SITE.replace(
        "[hysteresis]",
        "[gust]\nshape = \"one_minus_cos\"\nrise_time_s = 0.5\n\n[hysteresis]",
    );
    let sites = Sites::from_files([("rising.toml".to_string(), text)], &ctx).unwrap();
    let site = sites.get("other-bridge").unwrap();
    let (models, ..) = models(site, &ctx);
    assert_eq!(
        models[0].0.gust().shape,
        gustlimit::model::simulate::GustShape::OneMinusCos { rise_s: 0.5 }
    );
    assert_no_accident_in_any_cell(site, &ctx);
}

/// Scans every cell of `site`'s table (module docs): no wind gives an accident at its posting.
fn assert_no_accident_in_any_cell(site: &Site, ctx: &Context) {
    let table = site.compute(ctx).unwrap();
    let (models, factor, margin) = models(site, ctx);
    let top = *site.file.gust_ladder_ms.last().unwrap();
    let scan = winds(top);
    for (c, (model, top_speed_kmh)) in models.iter().enumerate() {
        let unsafe_winds: Vec<String> = scan
            .par_iter()
            .filter_map(|&(a, g)| {
                let posting = table.demanded(c, g, a);
                let speed = speed_to_check(&posting, margin, *top_speed_kmh)?;
                accident(model, a, g * factor, speed).map(|d| {
                    format!(
                        "{a}° ({d}° to the traffic), {g} m/s: posted {:?}, accident at {speed} km/h",
                        posting.limit_kmh
                    )
                })
            })
            .collect();
        assert!(
            unsafe_winds.is_empty(),
            "class {c}: {} of {} winds unsafe, e.g. {:?}",
            unsafe_winds.len(),
            scan.len(),
            &unsafe_winds[..unsafe_winds.len().min(5)]
        );
    }
}

/// A site unlike the example: another bearing, 15° sectors, a gust factor and no speed margin.
const OTHER_SITE: &str = r#"
name = "other-bridge"
example = true
description = "A test site"
deck_bearing_deg = 135.0
road_class = "none"
gust_ladder_ms = [12.0, 16.0, 20.0, 24.0]
mean_to_gust_factor = 1.4
direction_sector_deg = 15.0

[margin]
gust_factor = 1.1

[hysteresis]
hold_s = 600.0
margin_ms = 1.0
stale_after_s = 900.0

[[vehicle_classes]]
name = "lorry"
preset = "xu-guo-truck"
"#;

#[test]
fn another_site_posts_no_limit_with_an_accident_for_any_reading() {
    let ctx = Context::default();
    let sites = Sites::from_files([("other.toml".to_string(), OTHER_SITE.to_string())], &ctx).unwrap();
    let site = sites.get("other-bridge").unwrap();
    site.compute(&ctx).unwrap();
    let (models, factor, margin) = models(site, &ctx);
    assert_eq!((factor, margin), (1.1, 0.0));
    let bearing = site.file.deck_bearing_deg;
    let scan = winds(24.0);
    let unsafe_winds: Vec<String> = scan
        .par_iter()
        .filter_map(|&(a, g)| {
            // A reading from north whose wind blows toward the deck angle `a`.
            let from = (a + bearing - 180.0).rem_euclid(360.0);
            let req = PostingsRequest {
                state: None,
                readings: vec![ReadingBlock {
                    time: "2026-12-15T16:40:00Z".into(),
                    gust_ms: Some(g),
                    mean_ms: None,
                    direction_from_deg: from,
                }],
                as_of: None,
            };
            let answer = postings_at(site, &req, &ctx, 1.8e9).unwrap();
            let posting = answer.postings[0].posting;
            let speed = speed_to_check(&posting, margin, models[0].1)?;
            accident(&models[0].0, a, g * factor, speed).map(|d| {
                format!(
                    "from {from}° ({d}° to the traffic), {g} m/s: posted {:?}, accident at {speed} km/h",
                    posting.limit_kmh
                )
            })
        })
        .collect();
    assert!(
        unsafe_winds.is_empty(),
        "{} of {} readings unsafe, e.g. {:?}",
        unsafe_winds.len(),
        scan.len(),
        &unsafe_winds[..unsafe_winds.len().min(5)]
    );
}

#[test]
fn an_advisory_band_holds_for_every_gust_in_it() {
    let ctx = Context::default();
    for direction in [90.0, 40.0, 25.0] {
        let request: SpeedLimitsRequest = serde_json::from_value(serde_json::json!({
            "gust_ladder": [10.0, 15.0, 20.0, 25.0, 30.0],
            "gust_direction_deg": direction,
            "vehicle_classes": [{"preset": "xu-guo-truck"}],
        }))
        .unwrap();
        let plan = plan_speed_limits(&request, &ctx).unwrap();
        let answer =
            gustlimit::api::decision::run_speed_limits(&plan, &gustlimit::model::simulate::Cancel::new()).unwrap();
        let model = plan.classes[0].1.build().unwrap();
        let gusts: Vec<f64> = (0..=120).map(|j| j as f64 * 0.25).collect();
        let unsafe_gusts: Vec<String> = gusts
            .par_iter()
            .filter_map(|&g| {
                let row = answer.table.iter().find(|r| g <= r.gust_up_to)?;
                let limit = &row.limits[0];
                let posting = Posting {
                    status: limit.status,
                    limit: limit.limit,
                    limit_kmh: limit.limit_kmh,
                    safe_speed_kmh: None,
                };
                let speed = speed_to_check(&posting, 0.0, plan.top_speeds_kmh[0])?;
                // The advisory's two traffic directions: the gust's and the same + 180°.
                [direction, direction + 180.0_f64]
                    .into_iter()
                    .find(|d| common::has_accident(&model, *d, g, speed))
                    .map(|d| format!("{d}°, {g} m/s: posted {:?}, accident at {speed} km/h", limit.limit_kmh))
            })
            .collect();
        assert!(unsafe_gusts.is_empty(), "{direction}°: {unsafe_gusts:?}");
    }
}

/// A rough deck: the lattice is searched on the smooth road and the probability estimated at the
/// smooth road's worst wind and the sector's ends; an advisory at any angle inside the sector
/// (the same road seeds and sampling) must post no stricter than the sector.
const ROUGH_SITE: &str = r#"
name = "rough-bridge"
description = "A test site on a rough deck"
deck_bearing_deg = 0.0
road_class = "good"
gust_ladder_ms = [16.0, 20.0]
mean_to_gust_factor = 1.5
direction_sector_deg = 45.0

[margin]
acceptable_probability = 0.05

[sampling]
max_entries = 100

[hysteresis]
hold_s = 600.0
margin_ms = 1.0
stale_after_s = 900.0

[[vehicle_classes]]
name = "lorry"
preset = "xu-guo-truck"
"#;

#[test]
fn a_rough_deck_sector_posts_no_more_than_the_advisory_at_any_angle_inside_it() {
    let ctx = Context::default();
    let sites = Sites::from_files([("rough.toml".to_string(), ROUGH_SITE.to_string())], &ctx).unwrap();
    let site = sites.get("rough-bridge").unwrap();
    let table = site.compute(&ctx).unwrap();
    let f = &site.file;
    let angles: Vec<f64> = (0..=18).map(|i| i as f64 * 5.0).collect();
    let looser: Vec<String> = angles
        .par_iter()
        .flat_map(|&angle| {
            let request: SpeedLimitsRequest = serde_json::from_value(serde_json::json!({
                "gust_ladder": f.gust_ladder_ms,
                "gust_direction_deg": angle,
                "vehicle_classes": f.vehicle_classes,
                "margin": f.margin,
                "sampling": f.sampling,
                "road": {"class": f.road_class},
            }))
            .unwrap();
            let plan = plan_speed_limits(&request, &ctx).unwrap();
            let answer =
                gustlimit::api::decision::run_speed_limits(&plan, &gustlimit::model::simulate::Cancel::new()).unwrap();
            answer
                .table
                .iter()
                .enumerate()
                .filter_map(|(b, row)| {
                    let at = &row.limits[0];
                    let sector = table.posting(0, b, angle);
                    let advisory = Posting {
                        status: at.status,
                        limit: at.limit,
                        limit_kmh: at.limit_kmh,
                        safe_speed_kmh: None,
                    };
                    advisory
                        .is_stricter_than(&sector)
                        .then(|| format!("{angle}°, band {b}: sector {sector:?}, advisory {advisory:?}"))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(looser.is_empty(), "{looser:?}");
}
