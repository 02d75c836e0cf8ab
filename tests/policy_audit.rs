//! The audit of a published wind policy (`GET /sites/{name}/audit`), checked against the model
//! run directly on a lattice twice as fine as the audit's, and against `/accident-speed` and
//! `/crossing-probability` called separately at the wind the audit names.

use gustlimit::api::error::parse;
use gustlimit::api::sites::{AuditResponse, Sites};
use gustlimit::api::{Context, decision, ops};
use gustlimit::model::policy::CellVerdict;
use gustlimit::model::simulate::{Cancel, Model};
use rayon::prelude::*;
use serde_json::json;

use crate::common;

/// The audit's search grid step (km/h), from one sign step (10 km/h).
const GRID_STEP_KMH: f64 = 2.5;

/// A smooth-deck site with one class and a policy in m/s gusts over four bands, `postings` in
/// km/h or words.
fn site_text(postings: [&str; 4]) -> String {
    let mut text = String::from(
        r#"
name = "audit-bridge"
description = "A test site"
deck_bearing_deg = 90.0
road_class = "none"
gust_ladder_ms = [10.0, 20.0]
mean_to_gust_factor = 1.5
direction_sector_deg = 90.0

[margin]
speed_margin_kmh = 5.0

[hysteresis]
hold_s = 600.0
margin_ms = 1.0
stale_after_s = 900.0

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
"#,
    );
    for (top, posting) in [10.0, 14.0, 18.0, 22.0].iter().zip(postings) {
        text += &format!("\n[[policy.bands]]\nup_to = {top}\npostings = [{posting}]\n");
    }
    text
}

fn audit_of(text: &str) -> AuditResponse {
    let ctx = Context::default();
    let sites = Sites::from_files([("audit.toml".to_string(), text.to_string())], &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    let site = sites.get("audit-bridge").unwrap();
    (*site.audit().unwrap().unwrap()).clone()
}

/// Winds of a band twice as fine as the audit's lattice: every gust direction from 0° to 180°
/// at 0.5° and every design gust of `[lo, hi]` at 0.25 m/s, at which some give an accident at
/// `speed_kmh`.
fn accidents_in_band(model: &Model, gust_ms: [f64; 2], speed_kmh: f64) -> Vec<(f64, f64)> {
    let n = ((gust_ms[1] - gust_ms[0]) / 0.25).round() as usize;
    let winds: Vec<(f64, f64)> = (0..=360)
        .flat_map(|i| (0..=n).map(move |j| (i as f64 * 0.5, gust_ms[0] + j as f64 * 0.25)))
        .collect();
    winds
        .into_par_iter()
        .filter(|&(d, g)| common::has_accident(model, d, g, speed_kmh))
        .collect()
}

/// `/accident-speed` at one wind, on the audit's grid.
fn accident_speed(gust_ms: f64, direction_deg: f64) -> Option<f64> {
    let body = json!({
        "gust_speed_ms": gust_ms,
        "gust": {"direction_deg": direction_deg},
        "search": {"min_speed_kmh": 10, "step_kmh": GRID_STEP_KMH, "method": "climb"},
        // The audit is a decision: overturning by the windward side (docs/model.md §1).
        "criteria": {"overturning": "windward_side"},
    });
    let req = parse(body.to_string().as_bytes()).unwrap();
    ops::run_accident_speed(
        &ops::plan_accident_speed(&req, &Context::default()).unwrap(),
        &Cancel::new(),
    )
    .unwrap()
    .accident_speed_kmh
}

/// `/crossing-probability` at one wind and one speed.
fn crossing_probability(gust_ms: f64, direction_deg: f64, speed_kmh: f64) -> f64 {
    let body = json!({
        "gust_speed_ms": gust_ms,
        "gust": {"direction_deg": direction_deg},
        "speeds": {"min_speed_kmh": speed_kmh, "count": 1},
        "criteria": {"overturning": "windward_side"},
    });
    let req = parse(body.to_string().as_bytes()).unwrap();
    let curve = decision::run_crossing_probability(
        &decision::plan_crossing_probability(&req, &Context::default()).unwrap(),
        &Cancel::new(),
    )
    .unwrap();
    curve.probability[0].estimate.probability
}

/// Rounds down to a 10 km/h sign.
fn sign_below(v: f64) -> f64 {
    (v / 10.0).floor() * 10.0
}

#[test]
fn an_audit_flags_the_cell_above_the_accident_speed_and_the_cells_stricter_than_needed() {
    // A policy closed everywhere gives the model's evidence for every band.
    let probe = audit_of(&site_text(["\"closed\""; 4]));
    let safe: Vec<f64> = probe.cells.iter().map(|c| c.model_safe_speed_kmh.unwrap()).collect();
    let accident: Vec<f64> = probe
        .cells
        .iter()
        .map(|c| c.model_accident_speed_kmh.unwrap())
        .collect();
    // Band 0 two signs below what the model allows (its safe speed less 5 km/h), band 1 above its
    // accident speed, band 2 at what the model allows rounded down, band 3 closed.
    let allowed = |b: usize| safe[b].min(accident[b] - 5.0);
    let postings = [
        sign_below(allowed(0)) - 10.0,
        sign_below(accident[1]) + 10.0,
        sign_below(allowed(2)),
    ];
    let text = site_text([
        &postings[0].to_string(),
        &postings[1].to_string(),
        &postings[2].to_string(),
        "\"closed\"",
    ]);
    let audit = audit_of(&text);
    let verdicts: Vec<CellVerdict> = audit.cells.iter().map(|c| c.verdict).collect();
    assert_eq!(
        verdicts,
        [
            CellVerdict::Stricter,
            CellVerdict::Unsafe,
            CellVerdict::Safe,
            CellVerdict::Stricter
        ]
    );
    assert_eq!((audit.unsafe_cells, audit.safe_cells, audit.stricter_cells), (1, 1, 2));
    let model = common::decision_truck();
    for (b, cell) in audit.cells.iter().enumerate() {
        assert_eq!(
            cell.design_gust_ms,
            [[0.0, 10.0], [10.0, 14.0], [14.0, 18.0], [18.0, 22.0]][b]
        );
        // The wind the audit names has its accident speed by an independent search, and the
        // claimed safe speed has no accident anywhere in the band on the finer lattice.
        let (d, g) = (cell.binding_gust_direction_deg, cell.binding_design_gust_ms.unwrap());
        assert_eq!(accident_speed(g, d), cell.model_accident_speed_kmh, "band {b}");
        let s = cell.model_safe_speed_kmh.unwrap();
        let found = accidents_in_band(&model, cell.design_gust_ms, s);
        assert!(
            found.is_empty(),
            "band {b}: accidents at the safe speed {s} km/h: {found:?}"
        );
        if let Some(posted) = cell.posted_kmh {
            assert_eq!(cell.margin_kmh, Some(s - posted), "band {b}");
            assert_eq!(cell.probability, Some(crossing_probability(g, d, posted)), "band {b}");
        }
    }
    // The unsafe cell: P = 1 at the posted speed, the margin negative.
    let u = &audit.cells[1];
    assert_eq!((u.probability, u.interval), (Some(1.0), Some([1.0, 1.0])));
    assert!(u.margin_kmh.unwrap() < 0.0);
    // The stricter cell: a sign step more has no accident either, anywhere in the band.
    let st = &audit.cells[0];
    let more = st.posted_kmh.unwrap() + 10.0;
    assert!(more <= allowed(0));
    assert!(accidents_in_band(&model, st.design_gust_ms, more).is_empty());
    assert!(st.margin_kmh.unwrap() >= 10.0);
    // The safe cell is within a sign step of what the model allows; the closure is stricter than
    // the model's own limit.
    assert!(audit.cells[2].posted_kmh.unwrap() + 10.0 > allowed(2));
    assert_eq!(audit.cells[3].model_posting.status.name(), "restricted");
    assert_eq!(audit.cells[3].probability, None);
}

/// The model's critical gust at `speed_kmh` over every gust direction from 0° to 180° at 1° (the
/// band's every direction): the lowest design gust with an accident, by bisection to 0.01 m/s
/// between 0 and 40 m/s; infinite where 40 m/s has none.
fn critical_gust_ms(model: &Model, speed_kmh: f64) -> f64 {
    let directions: Vec<f64> = (0..=180).map(f64::from).collect();
    common::lowest_accident_gust_ms(model, &directions, speed_kmh, 40.0)
}

#[test]
fn the_audit_s_probability_under_the_crossing_s_gust_brackets_a_plain_rice_calculation() {
    // Band 0 open (the truck's top speed, 90 km/h), band 1 at 90, band 2 at 70, each met over the
    // site's default 1,000 m.
    let audit = audit_of(&site_text(["\"open\"", "90.0", "70.0", "\"closed\""]));
    let a = &audit.crossing_assumptions;
    assert_eq!((a.exposed_length_m, a.exposed_length_stated), (1000.0, false));
    assert!((a.upcrossing_rate_hz / common::upcrossing_rate_hz() - 1.0).abs() < 1e-3);
    let model = common::decision_truck();
    for cell in &audit.cells[..3] {
        let (v, top) = (cell.posted_kmh.unwrap(), cell.reading_up_to);
        let got = cell.crossing_probability.unwrap();
        // A reading at the band's top, the crossing meeting the largest gust of its own exposure
        // at the band's worst direction: Rice's probability at the model's own critical gust.
        let plain = common::rice(critical_gust_ms(&model, v), top, v, 1000.0);
        assert!(
            got.interval[0] <= plain + 1e-12 && plain <= got.interval[1] + 1e-12,
            "band {}: {got:?} against {plain}",
            cell.band
        );
        assert_eq!(got.probability, got.interval[1]);
    }
    // Bands 1 and 2 are posted above the sudden gust's accident speed (P = 1 there); met over a
    // crossing, the reading's top is a chance, not a certainty: the plain figure is 5–8 %, the
    // bracket's both ends between the acceptable 1 % and 1.
    for cell in &audit.cells[1..3] {
        assert_eq!((cell.verdict, cell.probability), (CellVerdict::Unsafe, Some(1.0)));
        let got = cell.crossing_probability.unwrap();
        assert!(got.interval[0] > 0.01 && got.interval[1] < 0.5, "{got:?}");
    }
    assert!(audit.cells[3].crossing_probability.is_none());
}

#[test]
fn a_posted_speed_between_two_grid_speeds_is_answered_conservatively() {
    // A band whose posted speed lies strictly between the safe and the accident grid speeds: the
    // smooth road's two speeds do not settle it, and the audit searches the band at it.
    let probe = audit_of(&site_text(["\"closed\""; 4]));
    let c = &probe.cells[2];
    let (s, a) = (c.model_safe_speed_kmh.unwrap(), c.model_accident_speed_kmh.unwrap());
    assert_eq!(a - s, GRID_STEP_KMH);
    let between = s + 0.5 * GRID_STEP_KMH;
    let text = site_text(["\"closed\"", "\"closed\"", &between.to_string(), "\"closed\""]);
    let audit = audit_of(&text);
    let cell = &audit.cells[2];
    // Conservative: where the model, run on a lattice twice as fine, has an accident at that
    // speed, the audit says P = 1.
    let found = accidents_in_band(&common::decision_truck(), cell.design_gust_ms, between);
    assert!(matches!(cell.probability, Some(p) if p == 0.0 || p == 1.0), "{cell:?}");
    if !found.is_empty() {
        assert_eq!(cell.probability, Some(1.0), "accidents at {between} km/h: {found:?}");
    }
    assert_eq!(cell.margin_kmh, Some(s - between));
}

#[test]
fn readings_in_another_unit_and_of_a_mean_are_made_design_gusts() {
    let (sites, _) = common::router::ready_sites();
    // Queensferry: gusts in mph (1 mph = 0.44704 m/s); Incheon: 10-minute means times 1.4.
    let q = sites.get("queensferry-crossing").unwrap().audit().unwrap().unwrap();
    assert_eq!(q.cells[0].design_gust_ms, [0.0, 50.0 * 0.44704]);
    assert!((q.cells[2].design_gust_ms[1] - 70.0 * 0.44704).abs() < 1e-9);
    assert!((q.cells[2].posted_kmh.unwrap() - 40.0 * 1.609344).abs() < 1e-9);
    let i = sites.get("incheon-bridge").unwrap().audit().unwrap().unwrap();
    assert_eq!(i.reading_to_design_gust, 1.4);
    assert!((i.cells[2].design_gust_ms[0] - 14.0 * 1.4).abs() < 1e-9);
    assert!((i.cells[2].design_gust_ms[1] - 21.0 * 1.4).abs() < 1e-9);
    // The example site states no policy.
    assert!(sites.get("example-bridge").unwrap().audit().is_none());
}

#[test]
fn a_policy_that_does_not_fit_its_site_is_refused_naming_the_key() {
    let ctx = Context::default();
    let refused = |text: String| {
        Sites::from_files([("audit.toml".to_string(), text)], &ctx)
            .unwrap_err()
            .to_string()
    };
    let two = site_text(["50.0", "40.0", "30.0", "\"closed\""]).replace("postings = [40.0]", "postings = [40.0, 30.0]");
    assert!(refused(two).contains("policy.bands[1].postings"));
    let above = site_text(["120.0", "40.0", "30.0", "\"closed\""]);
    assert!(refused(above).contains("policy.bands[0].postings[0]"));
    let descending = site_text(["50.0", "40.0", "30.0", "\"closed\""]).replace("up_to = 14", "up_to = 9");
    assert!(refused(descending).contains("policy.bands[1].up_to"));
    let rough =
        site_text(["50.0", "40.0", "30.0", "\"closed\""]).replace("road_class = \"none\"", "road_class = \"good\"");
    assert!(refused(rough).contains("smooth deck"));
    let word = site_text(["\"slow\"", "40.0", "30.0", "\"closed\""]);
    assert!(refused(word).contains("audit.toml"));
}
