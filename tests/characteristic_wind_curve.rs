//! The characteristic wind curve (`/characteristic-wind`) against the accident-speed search:
//! the two must agree where they cross.

use gustlimit::api::error::parse;
use gustlimit::api::{Context, decision, ops};
use gustlimit::model::simulate::Cancel;
use serde_json::json;

fn accident(gust_ms: f64, scale: f64) -> (f64, Option<f64>) {
    let body = json!({"gust_speed_ms": gust_ms, "vehicle": {"suspension_scale": scale}});
    let req = parse(body.to_string().as_bytes()).unwrap();
    let a = ops::run_accident_speed(
        &ops::plan_accident_speed(&req, &Context::default()).unwrap(),
        &Cancel::new(),
    )
    .unwrap();
    (a.accident_speed_kmh.unwrap(), a.last_safe_speed_kmh)
}

#[test]
fn the_curve_and_the_accident_speed_search_agree_at_their_crossings() {
    for scale in [1.0, 100.0] {
        for g in [10.0, 15.0, 20.0, 25.0] {
            let (v_a, v_s) = accident(g, scale);
            let v_s = v_s.unwrap();
            let body = json!({
                "vehicle_speeds_kmh": [v_a, v_s],
                "gusts": {"min_ms": 0, "span_ms": 40, "resolution_ms": 0.5, "coarse_step_ms": 2.5},
                "vehicle": {"suspension_scale": scale},
            });
            let req = parse(body.to_string().as_bytes()).unwrap();
            let plan = decision::plan_characteristic_wind(&req, &Context::default()).unwrap();
            let curve = decision::run_characteristic_wind(&plan, &Cancel::new()).unwrap().curve;
            // At v_a the gust g causes an accident: the critical gust is at most g.
            let at_accident = curve[0].critical_gust_ms.unwrap();
            assert!(at_accident <= g + 1e-9, "scale {scale}, {g} m/s: {:?}", curve[0]);
            // At the speed below, g does not: the critical gust is above it.
            let below = curve[1].critical_gust_ms.unwrap();
            assert!(below > g + 1e-9, "scale {scale}, {g} m/s: {:?}", curve[1]);
            // And the gust just below the critical one is safe at that speed.
            assert!((curve[1].last_safe_gust_ms.unwrap() - (below - 0.5)).abs() < 1e-9);
            assert!(curve[0].accident_type.is_some());
        }
    }
}

#[test]
fn the_critical_gust_falls_as_the_vehicle_speeds_up() {
    let body = json!({"vehicle_speeds_kmh": [20, 40, 60, 80, 100, 120]});
    let req = parse(body.to_string().as_bytes()).unwrap();
    let plan = decision::plan_characteristic_wind(&req, &Context::default()).unwrap();
    let r = decision::run_characteristic_wind(&plan, &Cancel::new()).unwrap();
    assert_eq!(r.gusts.resolution_ms, 0.1);
    let gusts: Vec<f64> = r.curve.iter().map(|c| c.critical_gust_ms.unwrap()).collect();
    assert!(gusts.windows(2).all(|w| w[1] <= w[0]), "{gusts:?}");
    // Table 3's reference: 20 m/s overturns the truck at 80 km/h, not at 77.5.
    let at_80 = gusts[3];
    assert!(at_80 <= 20.0 && at_80 > 17.5, "{at_80}");
    // Each point is found in far fewer runs than the 601 grid gusts.
    assert!(r.curve.iter().all(|c| c.evaluations <= 31 + 5), "{:?}", r.curve);
}
