//! Properties of the speed-limit advisory over random ladders, margins, signs, units and
//! directions (proptest, smooth road): every posted limit is a whole number of sign steps, at
//! most the accident speed minus the margin, never rising with the gust, and `closed` exactly
//! when no grid speed is safe under the margin.

use gustlimit::api::error::parse;
use gustlimit::api::{Context, decision};
use gustlimit::model::advisory::LimitStatus;
use gustlimit::model::simulate::Cancel;
use proptest::prelude::*;

fn rank(status: LimitStatus, limit_kmh: Option<f64>) -> f64 {
    match status {
        LimitStatus::Closed => -1.0,
        LimitStatus::Restricted => limit_kmh.unwrap(),
        LimitStatus::Open => f64::INFINITY,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, .. ProptestConfig::default() })]

    #[test]
    fn posted_limits_respect_the_margin_the_signs_and_the_gust_order(
        first in 4.0f64..20.0,
        steps in prop::collection::vec(0.5f64..6.0, 1..6),
        unit in prop::sample::select(vec!["m/s", "km/h", "mph", "knots"]),
        factor in 1.0f64..1.3,
        margin in 0.0f64..20.0,
        sign in prop::sample::select(vec![("km/h", 10.0), ("km/h", 5.0), ("mph", 5.0), ("mph", 10.0)]),
        direction in -180.0f64..180.0,
        scale in prop::sample::select(vec![100.0, 10.0, 2.0, 1.0, 0.5]),
    ) {
        // Ascending band tops in m/s, converted into the request's unit.
        let per_ms = match unit { "m/s" => 1.0, "km/h" => 3.6, "mph" => 3.6 / 1.609344, _ => 3.6 / 1.852 };
        let mut tops = vec![first];
        for s in &steps {
            tops.push(tops.last().unwrap() + s);
        }
        let ladder: Vec<f64> = tops.iter().map(|g| g * per_ms).collect();
        let body = serde_json::json!({
            "gust_ladder": ladder, "gust_unit": unit, "gust_direction_deg": direction,
            "vehicle_classes": [{"suspension_scale": scale}],
            "margin": {"gust_factor": factor, "speed_margin_kmh": margin},
            "signage": {"unit": sign.0, "step": sign.1},
        });
        let req = parse(body.to_string().as_bytes()).unwrap();
        let plan = decision::plan_speed_limits(&req, &Context::default()).unwrap();
        let step_kmh = sign.1 * if sign.0 == "mph" { 1.609344 } else { 1.0 };
        let r = decision::run_speed_limits(&plan, &Cancel::new()).unwrap();
        let mut previous = f64::INFINITY;
        for (row, top) in r.table.iter().zip(&tops) {
            prop_assert!((row.design_gust_ms - top * factor).abs() < 1e-9);
            let l = &row.limits[0];
            for d in &l.directions {
                let p = &d.posting;
                // Closed exactly when no grid speed below v_a lies at or below v_a − margin
                // and at or above one sign step (the lowest grid speed).
                let safe_exists = match (d.binding_speed_kmh, d.safe_speed_kmh) {
                    (None, _) => true,
                    (Some(_), None) => false,
                    (Some(v), Some(s)) => s.min(v - margin) >= step_kmh - 1e-9,
                };
                prop_assert_eq!(p.status == LimitStatus::Closed, !safe_exists, "{:?}", d);
                if let (Some(v), Some(limit_kmh)) = (d.binding_speed_kmh, p.limit_kmh) {
                    prop_assert!(limit_kmh <= v - margin + 1e-9, "{} posted, accident at {}", limit_kmh, v);
                    prop_assert!(limit_kmh < v);
                }
                if let Some(limit) = p.limit {
                    prop_assert!((limit / sign.1 - (limit / sign.1).round()).abs() < 1e-9, "{} is not a sign", limit);
                    prop_assert!(limit >= sign.1 - 1e-9);
                }
            }
            let here = rank(l.status, l.limit_kmh);
            prop_assert!(here <= previous, "the limit rose from {} to {}", previous, here);
            previous = here;
        }
    }
}
