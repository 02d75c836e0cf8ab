//! The request layer shared by the CLI and the service: defaults, validation errors that name
//! the field and the allowed range, and the canonical key.

use gustlimit::api::budget::Plan;
use gustlimit::api::error::parse;
use gustlimit::api::ops;
use gustlimit::api::request::{AccidentSpeedRequest, RoadClassName, SimulateRequest, SweepRequest};
use gustlimit::api::{ApiError, Context, FieldError, Limits};
use gustlimit::model::accident::{AccidentType, SearchMethod};
use gustlimit::model::road::RoadClass;
use gustlimit::model::simulate::Cancel;
use serde_json::Value;

fn accident(body: &str) -> Result<ops::AccidentSpeedPlan, ApiError> {
    let req: AccidentSpeedRequest = parse(body.as_bytes())?;
    ops::plan_accident_speed(&req, &Context::default())
}

fn field_of(e: ApiError) -> FieldError {
    match e {
        ApiError::Malformed(f) | ApiError::Invalid(f) => f,
        // A size over a cost bound: its first dimension is the field to change.
        ApiError::OverBudget(o) => FieldError::new(o.field(), o.to_string(), Some(o.allowed())),
        other => panic!("expected a field error, got {other}"),
    }
}

#[test]
fn defaults_reproduce_the_paper_set_up() {
    let plan = accident(r#"{"gust_speed_ms": 20}"#).unwrap();
    let s = &plan.setup;
    assert_eq!(s.vehicle.preset, "xu-guo-truck");
    assert_eq!((s.vehicle.suspension_scale, s.vehicle.damping_scale), (1.0, 1.0));
    assert_eq!(s.road.roughness_coefficient_m3, 0.0);
    assert_eq!(
        (s.road.seed, s.road.points, s.road.length_m, s.road.start_m),
        (1, 16384, 2048.0, -60.0)
    );
    assert_eq!((s.solver.dt_s, s.solver.theta), (0.005, 1.4));
    assert_eq!(
        (s.aero.air_density_kgm3, s.vehicle.parameters.sideslip_coefficient),
        (1.225, 1.0)
    );
    assert_eq!(
        (
            plan.search.min_speed_kmh,
            plan.search.max_speed_kmh,
            plan.search.step_kmh
        ),
        (2.5, 200.0, 2.5)
    );
    assert_eq!(plan.search.method, SearchMethod::Auto);
    let r = ops::run_accident_speed(&plan, &Cancel::new()).unwrap();
    assert_eq!(
        (r.accident_speed_kmh, r.accident_type),
        (Some(80.0), Some(AccidentType::Overturning))
    );
    assert_eq!(r.last_safe_speed_kmh, Some(77.5));
    assert_eq!(r.search.method_used, SearchMethod::Bisect);
}

#[test]
fn damping_scale_follows_the_suspension_scale_unless_given() {
    let p = accident(r#"{"gust_speed_ms": 20, "vehicle": {"suspension_scale": 10}}"#).unwrap();
    assert_eq!(p.setup.vehicle.damping_scale, 10.0);
    let p = accident(r#"{"gust_speed_ms": 20, "vehicle": {"suspension_scale": 10, "damping_scale": 1}}"#).unwrap();
    assert_eq!(p.setup.vehicle.damping_scale, 1.0);
}

#[test]
fn bad_input_names_the_field_and_the_allowed_range() {
    let cases: &[(&str, &str, Option<&str>)] = &[
        (r#"{"gust_speed_ms": 20, "colour": "red"}"#, "colour", None),
        (r#"{"gust_speed_ms": "NaN"}"#, "gust_speed_ms", None),
        (r#"{"gust_speed_ms": -1}"#, "gust_speed_ms", Some("[0, 80] m/s")),
        (r#"{"gust_speed_ms": 1e6}"#, "gust_speed_ms", Some("[0, 80] m/s")),
        (
            r#"{"gust_speed_ms": 20, "vehicle": {"preset": "bus"}}"#,
            "vehicle.preset",
            Some("xu-guo-truck"),
        ),
        (
            r#"{"gust_speed_ms": 20, "road": {"class": "cobbles"}}"#,
            "road.class",
            None,
        ),
        (
            r#"{"gust_speed_ms": 20, "road": {"class": "custom"}}"#,
            "road.roughness_coefficient_m3",
            Some("[0, 0.01] m³"),
        ),
        (
            r#"{"gust_speed_ms": 20, "road": {"class": "good", "roughness_coefficient_m3": 1e-5}}"#,
            "road.roughness_coefficient_m3",
            None,
        ),
        (
            r#"{"gust_speed_ms": 20, "road": {"points": 1001}}"#,
            "road.points",
            None,
        ),
        (
            r#"{"gust_speed_ms": 20, "solver": {"dt_s": 0}}"#,
            "solver.dt_s",
            Some("[0.00001, 0.05] s"),
        ),
        (
            r#"{"gust_speed_ms": 20, "solver": {"theta": 1.3}}"#,
            "solver.theta",
            Some("[1.37, 3]"),
        ),
        (
            r#"{"gust_speed_ms": 20, "criteria": {"window_s": 100}}"#,
            "criteria.window_s",
            Some("(0, 10] s"),
        ),
        (
            r#"{"gust_speed_ms": 20, "search": {"method": "guess"}}"#,
            "search.method",
            None,
        ),
        (
            r#"{"gust_speed_ms": 20, "search": {"count": 0}}"#,
            "search.count",
            Some("[1, 2000]"),
        ),
        (
            r#"{"gust_speed_ms": 20, "search": {"step_kmh": 0.001}}"#,
            "search.step_kmh",
            Some("[0.01, 300] km/h"),
        ),
        (
            r#"{"gust_speed_ms": 20, "vehicle": {"parameters": {"body_mass_kg": -5}}}"#,
            "vehicle.parameters.body_mass_kg",
            Some("[100, 100000] kg"),
        ),
        (
            r#"{"gust_speed_ms": 20, "vehicle": {"parameters": {"wings": 2}}}"#,
            "vehicle.parameters.wings",
            None,
        ),
        (
            r#"{"gust_speed_ms": 20, "road": {"class": "good"}, "search": {"method": "bisect"}}"#,
            "search.method",
            Some("climb or auto on a rough road"),
        ),
        (
            r#"{"gust_speed_ms": 20, "aero": {"air_density_kgm3": 12}}"#,
            "aero.air_density_kgm3",
            Some("[0.5, 1.5] kg/m³"),
        ),
        (r#"{"gust_speed_ms": 20} trailing"#, "body", None),
        (r#"[1, 2]"#, "body", None),
    ];
    for (body, field, allowed) in cases {
        let e = field_of(accident(body).expect_err(body));
        assert_eq!(e.field, *field, "{body}: {e}");
        if let Some(a) = allowed {
            assert_eq!(e.allowed.as_deref(), Some(*a), "{body}");
        }
        assert!(!e.message.is_empty());
    }
}

#[test]
fn the_canonical_key_ignores_field_order_and_spelled_out_defaults() {
    let a = accident(r#"{"gust_speed_ms": 20, "road": {"class": "good", "seed": 1}}"#).unwrap();
    let b = accident(
        r#"{"road": {"seed": 1, "class": "good"}, "gust_speed_ms": 20.0, "aero": {"convention": "physical"}}"#,
    )
    .unwrap();
    assert_eq!(a.canonical_key(), b.canonical_key());
    for other in [
        r#"{"gust_speed_ms": 20, "road": {"class": "good", "seed": 2}}"#,
        r#"{"gust_speed_ms": 20, "road": {"class": "good"}, "aero": {"convention": "xu-guo-2003"}}"#,
        r#"{"gust_speed_ms": 20.5, "road": {"class": "good"}}"#,
    ] {
        assert_ne!(a.canonical_key(), accident(other).unwrap().canonical_key(), "{other}");
    }
}

#[test]
fn a_coefficient_table_replaces_the_formulas_over_0_to_90_degrees() {
    // A table that reproduces Coleman & Baker at its rows (every 5°, 19 rows from 0° to 90°)
    // gives nearly the formula's answer.
    let angles: Vec<f64> = (0..=18).map(|i| (i as f64 * 5.0).to_radians()).collect();
    let rows: Vec<Value> = angles
        .iter()
        .map(|&p| {
            serde_json::json!({
                "side": 5.2 * p.powf(0.382),
                "lift": 0.93 * (1.0 + (3.0 * p).sin()),
                "roll": 7.3 * p.powf(0.294),
                "pitch": -2.0 * p.powf(1.32),
                "yaw": -2.0 * p.powf(1.77),
            })
        })
        .collect();
    let body = serde_json::json!({"gust_speed_ms": 20, "aero": {"coefficients": {"rows": rows}}}).to_string();
    let r = ops::run_accident_speed(&accident(&body).unwrap(), &Cancel::new()).unwrap();
    assert!((r.accident_speed_kmh.unwrap() - 80.0).abs() <= 2.5);
    assert_eq!(r.model.aero.coefficient_source, "table");
    let used = r.model.aero.coefficients.as_ref().unwrap();
    assert_eq!(used.yaw_angle_deg.len(), 19);
    assert!((used.yaw_angle_deg[1] - 5.0).abs() < 1e-12 && used.yaw_angle_deg[18] == 90.0);
    // Two rows are a table from 0° to 90°, linear between: it answers at any speed (the yaw
    // angle is read within 0°–90°, mirrored for a wind from behind).
    let two =
        serde_json::json!({"gust_speed_ms": 20, "gust": {"direction_deg": 150}, "aero": {"coefficients": {"rows": [
        {"side": 0, "lift": 1, "roll": 0, "pitch": 0, "yaw": 0},
        {"side": 6, "lift": 1, "roll": 8, "pitch": 0, "yaw": 0}]}}})
        .to_string();
    let r = ops::run_accident_speed(&accident(&two).unwrap(), &Cancel::new()).unwrap();
    assert_eq!(r.model.aero.coefficients.unwrap().yaw_angle_deg, vec![0.0, 90.0]);
}

#[test]
fn simulate_returns_every_series_and_respects_decimation() {
    let req: SimulateRequest =
        parse(br#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": 10}}"#).unwrap();
    let r = ops::run_simulate(&ops::plan_simulate(&req, &Context::default()).unwrap(), &Cancel::new()).unwrap();
    assert_eq!(r.time_s.len(), 11);
    assert_eq!(r.series.len(), 19, "15 DOFs and 4 contact forces");
    for s in r.series.values() {
        assert_eq!(s.len(), r.time_s.len());
    }
    assert!((r.series["y_v_m"][10] - 0.2755).abs() < 0.02 * 0.2755);
    assert!((r.static_contact_force_kn[0] - 21.582).abs() < 1e-3);
    // Too many samples for the limit is refused.
    let limits = Context::with_limits(Limits {
        max_output_samples: 50,
        ..Limits::default()
    });
    let req: SimulateRequest = parse(br#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20}"#).unwrap();
    let e = ops::plan_simulate(&req, &limits).unwrap_err();
    assert!(
        matches!(e, ApiError::OverBudget(_)),
        "a size bound is the budget's refusal: {e}"
    );
    assert_eq!(field_of(e).field, "output.decimation");
}

#[test]
fn a_sweep_answers_one_row_per_combination() {
    let req: SweepRequest = parse(
        br#"{"gust_speeds_ms": [15, 20], "road_classes": ["none", "custom"], "suspension_scales": [100, 1],
            "road": {"class": "custom", "roughness_coefficient_m3": 0}}"#,
    )
    .unwrap();
    let plan = ops::plan_sweep(&req, &Context::default()).unwrap();
    let r = ops::run_sweep(&plan, &Cancel::new()).unwrap();
    assert_eq!(r.rows.len(), 8);
    let row = r
        .rows
        .iter()
        .find(|r| r.suspension_scale == 100.0 && r.gust_speed_ms == 20.0)
        .unwrap();
    assert_eq!(
        (row.accident_speed_kmh, row.accident_type),
        (Some(97.5), Some(AccidentType::Sideslip))
    );
    assert_eq!(row.damping_scale, 100.0);
    // The paper's crosswind has no tailwind component.
    assert_eq!(row.mirrored_yaw_below_kmh, None);
    let quartering = SweepRequest {
        gust: serde_json::from_str(r#"{"direction_deg": 60}"#).unwrap(),
        ..req.clone()
    };
    let r = ops::run_sweep(
        &ops::plan_sweep(&quartering, &Context::default()).unwrap(),
        &Cancel::new(),
    )
    .unwrap();
    for row in &r.rows {
        let expected = row.gust_speed_ms * 60f64.to_radians().cos() * 3.6;
        assert!((row.mirrored_yaw_below_kmh.unwrap() - expected).abs() < 1e-9);
    }
    let too_many = SweepRequest {
        gust_speeds_ms: vec![10.0; 600],
        ..req
    };
    let e = ops::plan_sweep(&too_many, &Context::default()).unwrap_err();
    assert!(
        matches!(e, ApiError::OverBudget(_)),
        "a size bound is the budget's refusal: {e}"
    );
    assert_eq!(field_of(e).field, "gust_speeds_ms");
    // A `custom` row without a coefficient: the field is the road block's, the message says
    // which row asked for it.
    let custom_row: SweepRequest =
        serde_json::from_str(r#"{"gust_speeds_ms": [20], "road_classes": ["none", "custom"]}"#).unwrap();
    let f = field_of(ops::plan_sweep(&custom_row, &Context::default()).unwrap_err());
    assert_eq!(f.field, "road.roughness_coefficient_m3");
    assert!(f.message.contains("road_classes[1]"), "{f:?}");
}

#[test]
fn the_gust_block_turns_and_shapes_the_gust() {
    let run = |body: &str| ops::run_accident_speed(&accident(body).unwrap(), &Cancel::new()).unwrap();
    let paper = run(r#"{"gust_speed_ms": 20}"#);
    assert_eq!(paper.model.gust.direction_deg, 90.0);
    assert_eq!(paper.mirrored_yaw_below_kmh, None);
    // The truck is symmetric: a gust from the other side gives the same accident speed.
    let other_side = run(r#"{"gust_speed_ms": 20, "gust": {"direction_deg": 270}}"#);
    assert_eq!(other_side.accident_speed_kmh, paper.accident_speed_kmh);
    assert_eq!(other_side.accident_type, paper.accident_type);
    // A rising gust is gentler: the accident speed does not fall.
    let ramp = run(r#"{"gust_speed_ms": 20, "gust": {"shape": "ramp", "rise_time_s": 0.3}}"#);
    assert!(
        ramp.accident_speed_kmh.unwrap() > paper.accident_speed_kmh.unwrap(),
        "{:?}",
        ramp.accident_speed_kmh
    );
    // A gust with a tailwind component overtakes slow vehicles.
    let quartering = run(r#"{"gust_speed_ms": 20, "gust": {"direction_deg": 45}}"#);
    let below = quartering.mirrored_yaw_below_kmh.unwrap();
    assert!((below - 20.0 * 45f64.to_radians().cos() * 3.6).abs() < 1e-9);
    for (body, field) in [
        (
            r#"{"gust_speed_ms": 20, "gust": {"rise_time_s": 0.3}}"#,
            "gust.rise_time_s",
        ),
        (
            r#"{"gust_speed_ms": 20, "gust": {"shape": "one_minus_cos"}}"#,
            "gust.rise_time_s",
        ),
        (
            r#"{"gust_speed_ms": 20, "gust": {"direction_deg": 400}}"#,
            "gust.direction_deg",
        ),
    ] {
        assert_eq!(field_of(accident(body).unwrap_err()).field, field, "{body}");
    }
}

#[test]
fn a_simulation_says_when_the_relative_wind_comes_from_behind() {
    let sim = |body: &[u8]| {
        let req: SimulateRequest = parse(body).unwrap();
        ops::run_simulate(&ops::plan_simulate(&req, &Context::default()).unwrap(), &Cancel::new())
            .unwrap()
            .summary
    };
    let across = sim(br#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20}"#);
    assert!(!across.yaw_angle_mirrored);
    assert!((across.yaw_angle_deg - 20f64.atan2(40.0 / 3.6).to_degrees()).abs() < 1e-12);
    assert!((across.relative_wind_speed_ms - 20f64.hypot(40.0 / 3.6)).abs() < 1e-12);
    let behind = sim(br#"{"vehicle_speed_kmh": 10, "gust_speed_ms": 20, "gust": {"direction_deg": 30}}"#);
    assert!(behind.yaw_angle_mirrored);
    assert!(behind.yaw_angle_deg > 90.0);
}

#[test]
fn names_in_labels_and_tables_are_the_wire_names() {
    use gustlimit::model::advisory::{GustUnit, LimitStatus, SignUnit};
    let wire = |v: serde_json::Value| v.as_str().unwrap().to_string();
    // The names as docs/model.md and the README spell them, read and written back.
    let names = [
        "none",
        "very_good",
        "good",
        "average",
        "iso_a",
        "iso_b",
        "iso_c",
        "iso_d",
        "iso_e",
        "iso_f",
        "iso_g",
        "iso_h",
        "custom",
    ];
    assert_eq!(RoadClassName::NAMES, names);
    for name in names {
        let c: RoadClassName = serde_json::from_value(serde_json::json!(name)).unwrap();
        assert_eq!(
            (c.name(), wire(serde_json::to_value(c).unwrap())),
            (name, name.to_string())
        );
        assert_eq!(c == RoadClassName::Custom, c.class().is_none());
    }
    for class in RoadClass::ALL {
        assert_eq!(
            wire(serde_json::to_value(class).unwrap()),
            RoadClassName::Class(class).name()
        );
    }
    let e = serde_json::from_value::<RoadClassName>(serde_json::json!("bumpy"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bumpy") && e.contains("`iso_h`") && e.contains("`custom`"),
        "{e}"
    );
    for t in [
        AccidentType::Overturning,
        AccidentType::Sideslip,
        AccidentType::Rotation,
    ] {
        assert_eq!(t.name(), wire(serde_json::to_value(t).unwrap()));
    }
    for s in [LimitStatus::Open, LimitStatus::Restricted, LimitStatus::Closed] {
        assert_eq!(s.name(), wire(serde_json::to_value(s).unwrap()));
    }
    for u in [
        GustUnit::MetresPerSecond,
        GustUnit::KilometresPerHour,
        GustUnit::MilesPerHour,
        GustUnit::Knots,
    ] {
        assert_eq!(u.symbol(), wire(serde_json::to_value(u).unwrap()));
    }
    for u in [SignUnit::KilometresPerHour, SignUnit::MilesPerHour] {
        assert_eq!(u.symbol(), wire(serde_json::to_value(u).unwrap()));
    }
}
