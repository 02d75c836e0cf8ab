//! Properties over the request space (proptest): any valid request gives finite results or a
//! typed error, never a panic; the answer does not depend on field order or on cache state; any
//! byte string is parsed or refused, never a panic.

use axum::body::{Body, to_bytes};
use axum::http::Request;
use gustlimit::api::budget::Plan;
use gustlimit::api::error::parse;
use gustlimit::api::ops;
use gustlimit::api::request::{AccidentSpeedRequest, SimulateRequest};
use gustlimit::api::{ApiError, Context};
use gustlimit::model::simulate::Cancel;
use gustlimit::service::config::Config;
use gustlimit::service::{AppState, app};
use proptest::prelude::*;
use tower::ServiceExt;

/// `"key": value` pairs of a valid accident-speed request (as JSON text), over the space the
/// API accepts, with rough roads kept to speeds where a climb stays short.
fn accident_fields() -> impl Strategy<Value = Vec<(String, String)>> {
    (
        0.0f64..40.0,
        prop::sample::select(vec![100.0, 10.0, 2.0, 1.0, 0.5, 0.05, 300.0]),
        prop::sample::select(vec!["none", "very_good", "good", "average", "iso_c", "iso_h"]),
        1u64..1000,
        prop::sample::select(vec!["physical", "xu-guo-2003"]),
        prop::sample::select(vec!["climb", "auto"]),
        0.002f64..0.02,
        1.37f64..2.5,
        0.6f64..1.4,
    )
        .prop_map(|(gust, scale, class, seed, convention, method, dt, theta, density)| {
            let min = if class == "none" { 2.5 } else { 60.0 };
            vec![
                ("gust_speed_ms".into(), format!("{gust}")),
                ("vehicle".into(), format!(r#"{{"suspension_scale": {scale}}}"#)),
                ("road".into(), format!(r#"{{"class": "{class}", "seed": {seed}}}"#)),
                (
                    "aero".into(),
                    format!(r#"{{"convention": "{convention}", "air_density_kgm3": {density}}}"#),
                ),
                (
                    "search".into(),
                    format!(r#"{{"method": "{method}", "min_speed_kmh": {min}, "count": 20}}"#),
                ),
                ("solver".into(), format!(r#"{{"dt_s": {dt}, "theta": {theta}}}"#)),
            ]
        })
}

fn object(fields: &[(String, String)]) -> String {
    let inner: Vec<String> = fields.iter().map(|(k, v)| format!("\"{k}\": {v}")).collect();
    format!("{{{}}}", inner.join(", "))
}

fn finite(v: Option<f64>) -> bool {
    v.is_none_or(f64::is_finite)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn any_valid_accident_request_answers_finitely_or_with_a_typed_error(fields in accident_fields()) {
        let req: AccidentSpeedRequest = parse(object(&fields).as_bytes()).unwrap();
        let plan = ops::plan_accident_speed(&req, &Context::default()).unwrap();
        match ops::run_accident_speed(&plan, &Cancel::new()) {
            Ok(r) => {
                prop_assert!(finite(r.accident_speed_kmh) && finite(r.last_safe_speed_kmh) && finite(r.accident_time_s));
                prop_assert_eq!(r.accident_speed_kmh.is_some(), r.accident_type.is_some());
                if let (Some(v), Some(safe)) = (r.accident_speed_kmh, r.last_safe_speed_kmh) {
                    prop_assert!((v - safe - plan.search.step_kmh).abs() < 1e-9);
                }
            }
            Err(ApiError::Model(_)) => {}
            Err(e) => prop_assert!(false, "a valid request was refused: {e}"),
        }
    }

    #[test]
    fn the_answer_does_not_depend_on_field_order(fields in accident_fields(), shuffle in Just(()).prop_perturb(|_, mut rng| rng.random::<u64>())) {
        let mut permuted = fields.clone();
        // A deterministic permutation from the drawn number.
        let n = permuted.len();
        for i in (1..n).rev() {
            permuted.swap(i, (shuffle as usize / (i + 1)) % (i + 1));
        }
        let a: AccidentSpeedRequest = parse(object(&fields).as_bytes()).unwrap();
        let b: AccidentSpeedRequest = parse(object(&permuted).as_bytes()).unwrap();
        let (pa, pb) = (ops::plan_accident_speed(&a, &Context::default()).unwrap(), ops::plan_accident_speed(&b, &Context::default()).unwrap());
        prop_assert_eq!(pa.canonical_key(), pb.canonical_key());
    }

    #[test]
    fn any_valid_simulation_is_finite(speed in 1.0f64..200.0, gust in 0.0f64..35.0, scale in 0.1f64..50.0, rough in any::<bool>(), seed in 1u64..50) {
        let road = if rough { format!(r#"{{"class": "good", "seed": {seed}}}"#) } else { "{}".into() };
        let body = format!(r#"{{"vehicle_speed_kmh": {speed}, "gust_speed_ms": {gust}, "vehicle": {{"suspension_scale": {scale}}}, "road": {road}, "output": {{"decimation": 10}}}}"#);
        let req: SimulateRequest = parse(body.as_bytes()).unwrap();
        let plan = ops::plan_simulate(&req, &Context::default()).unwrap();
        match ops::run_simulate(&plan, &Cancel::new()) {
            Ok(r) => {
                for (name, series) in &r.series {
                    prop_assert!(series.iter().all(|x| x.is_finite()), "{} is not finite", name);
                    prop_assert_eq!(series.len(), r.time_s.len());
                }
                prop_assert!(r.summary.min_contact_force_kn.iter().all(|f| f.is_finite()));
            }
            Err(ApiError::Model(_)) => {}
            Err(e) => prop_assert!(false, "a valid request was refused: {e}"),
        }
    }

    #[test]
    fn any_bytes_are_parsed_or_refused_without_a_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        match parse::<AccidentSpeedRequest>(&bytes) {
            Ok(req) => prop_assert!(planned_or_named(ops::plan_accident_speed(&req, &Context::default()))),
            Err(e) => prop_assert!(malformed_and_named(&e), "{e}"),
        }
        if let Err(e) = parse::<SimulateRequest>(&bytes) {
            prop_assert!(malformed_and_named(&e), "{e}");
        }
    }

    #[test]
    fn json_shaped_noise_is_parsed_or_refused_without_a_panic(fields in prop::collection::vec(
        (prop::sample::select(vec!["gust_speed_ms", "vehicle", "road", "aero", "criteria", "search", "solver", "extra"]),
         prop::sample::select(vec!["0", "-1", "1e308", "-1e308", "\"x\"", "null", "true", "[]", "{}", "[1,2]", "{\"class\": 3}",
            "{\"seed\": -1}", "{\"points\": 0}", "{\"dt_s\": 1e-300}", "{\"method\": \"bisect\"}", "{\"parameters\": {\"body_mass_kg\": 0}}"])),
        0..8)) {
        let pairs: Vec<(String, String)> = fields.into_iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        match parse::<AccidentSpeedRequest>(object(&pairs).as_bytes()) {
            Ok(req) => prop_assert!(planned_or_named(ops::plan_accident_speed(&req, &Context::default()))),
            Err(e) => prop_assert!(malformed_and_named(&e), "{e}"),
        }
    }
}

/// A refusal to parse is a malformed request naming a field (or `body`).
fn malformed_and_named(e: &ApiError) -> bool {
    matches!(e, ApiError::Malformed(f) if !f.field.is_empty())
}

/// A parsed request is planned, or refused naming the field to change and what is allowed.
fn planned_or_named<P>(plan: Result<P, ApiError>) -> bool {
    match plan {
        Ok(_) => true,
        Err(e) => {
            matches!(e, ApiError::Invalid(_) | ApiError::OverBudget(_))
                && e.field().is_some_and(|f| !f.field.is_empty())
        }
    }
}

#[tokio::test]
async fn the_answer_does_not_depend_on_cache_state() {
    // The same request, fresh and then from the cache, gives the same body but for the flag.
    let state = AppState::new(Config::default());
    let mut bodies = Vec::new();
    for _ in 0..2 {
        let request = Request::builder()
            .method("POST")
            .uri("/accident-speed")
            .header("content-type", "application/json")
            .body(Body::from(
                r#"{"gust_speed_ms": 17.5, "road": {"class": "good", "seed": 3}}"#,
            ))
            .unwrap();
        let response = app(state.clone()).oneshot(request).await.unwrap();
        let mut v: serde_json::Value =
            serde_json::from_slice(&to_bytes(response.into_body(), usize::MAX).await.unwrap()).unwrap();
        let cached = v.as_object_mut().unwrap().remove("cached").unwrap();
        bodies.push((cached, v));
    }
    assert_eq!(bodies[0].0, false);
    assert_eq!(bodies[1].0, true);
    assert_eq!(bodies[0].1, bodies[1].1);
    // And the CLI's operation, with no cache at all, agrees.
    let req: AccidentSpeedRequest = parse(br#"{"gust_speed_ms": 17.5, "road": {"class": "good", "seed": 3}}"#).unwrap();
    let direct = ops::run_accident_speed(
        &ops::plan_accident_speed(&req, &Context::default()).unwrap(),
        &Cancel::new(),
    )
    .unwrap();
    assert_eq!(serde_json::to_value(direct).unwrap(), bodies[0].1);
}
