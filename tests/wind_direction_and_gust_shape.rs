//! Wind direction and gust shape through the request layer: the paper's case spelled out
//! changes nothing, and a wind from the other side mirrors the response.

use gustlimit::api::error::parse;
use gustlimit::api::response::SimulateResponse;
use gustlimit::api::{Context, ops};
use gustlimit::model::simulate::Cancel;

fn simulate(body: &str) -> SimulateResponse {
    let req = parse(body.as_bytes()).unwrap();
    ops::run_simulate(&ops::plan_simulate(&req, &Context::default()).unwrap(), &Cancel::new()).unwrap()
}

#[test]
fn ninety_degrees_and_a_step_are_the_papers_gust_to_1e_12() {
    for road in [r#""none""#, r#""average""#] {
        let paper = simulate(&format!(
            r#"{{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "road": {{"class": {road}}}}}"#
        ));
        let explicit = simulate(&format!(
            r#"{{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "road": {{"class": {road}}},
                "gust": {{"direction_deg": 90, "shape": "step"}}}}"#
        ));
        assert_eq!(
            paper.series.keys().collect::<Vec<_>>(),
            explicit.series.keys().collect::<Vec<_>>()
        );
        for (name, a) in &paper.series {
            for (x, y) in a.iter().zip(&explicit.series[name]) {
                assert!((x - y).abs() <= 1e-12, "{road} {name}: {x} vs {y}");
            }
        }
        assert_eq!(paper.summary.accident_type, explicit.summary.accident_type);
    }
}

#[test]
fn a_wind_from_the_other_side_mirrors_the_response() {
    let left = simulate(r#"{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "road": {"class": "good"}}"#);
    let right = simulate(
        r#"{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "road": {"class": "good"}, "gust": {"direction_deg": 270}}"#,
    );
    // Lateral displacement, roll and yaw change sign; vertical motion does not; the windward
    // tyres (1, 2) and the leeward (3, 4) swap.
    let close = |a: &[f64], b: &[f64], sign: f64, name: &str| {
        for (x, y) in a.iter().zip(b) {
            assert!((x - sign * y).abs() <= 1e-9 * x.abs().max(1e-3), "{name}: {x} vs {y}");
        }
    };
    close(&left.series["y_v_m"], &right.series["y_v_m"], -1.0, "y_v_m");
    close(&left.series["phi_v_rad"], &right.series["phi_v_rad"], -1.0, "phi_v_rad");
    close(&left.series["psi_v_rad"], &right.series["psi_v_rad"], -1.0, "psi_v_rad");
    close(&left.series["z_v_m"], &right.series["z_v_m"], 1.0, "z_v_m");
    close(&left.series["fv1_kn"], &right.series["fv3_kn"], 1.0, "fv1 vs fv3");
    close(&left.series["fv2_kn"], &right.series["fv4_kn"], 1.0, "fv2 vs fv4");
    assert!(
        left.series["y_v_m"].last().unwrap().abs() > 0.01,
        "the gust moves the truck"
    );
}
