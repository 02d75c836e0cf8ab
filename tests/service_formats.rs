//! Answers as SVG charts and CSV tables: content negotiation, units in the axes and headers,
//! and the numbers equal to the JSON answer's.

use crate::common;

use axum::http::StatusCode;
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::Value;

/// POSTs a JSON `body` to `uri`, with `accept` if given: the status, the content type, the body
/// as text and the `x-cache` header.
async fn post(
    state: &AppState,
    uri: &str,
    accept: Option<&str>,
    body: &str,
) -> (StatusCode, String, String, Option<String>) {
    let mut headers = vec![("content-type", "application/json")];
    headers.extend(accept.map(|a| ("accept", a)));
    let reply = common::router::send(state, "POST", uri, &headers, body).await;
    let cache = reply.header("x-cache").map(str::to_string);
    (reply.status, reply.content_type().to_string(), reply.text(), cache)
}

const SWEEP: &str = r#"{"gust_speeds_ms": [10, 15, 20, 25], "suspension_scales": [100, 1]}"#;

#[tokio::test]
async fn a_sweep_as_a_chart_marks_every_accident_type() {
    let s = AppState::new(Config::default());
    let (status, ct, json, _) = post(&s, "/sweep", None, SWEEP).await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "application/json"));
    let rows: Value = serde_json::from_str(&json).unwrap();
    let rows = rows["rows"].as_array().unwrap();
    let (status, ct, svg, cache) = post(&s, "/sweep", Some("image/svg+xml"), SWEEP).await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "image/svg+xml"));
    assert_eq!(
        cache.as_deref(),
        Some("hit"),
        "the chart is drawn from the cached answer"
    );
    for label in [
        "gust speed Um (m/s)",
        "accident vehicle speed (km/h)",
        "overturning",
        "sideslip",
        "smooth road, suspension ×100",
    ] {
        assert!(svg.contains(label), "{label}");
    }
    // One circle per overturning point and one triangle per sideslip point (the legend adds one each).
    let count = |kind: &str| rows.iter().filter(|r| r["accident_type"] == kind).count();
    assert_eq!(svg.matches("<circle").count(), count("overturning") + 1);
    assert_eq!(svg.matches("<polygon").count(), count("sideslip") + 1);
    assert!(
        count("overturning") > 0 && count("sideslip") > 0,
        "the paper's systems 1 and 4 differ in type"
    );
}

#[tokio::test]
async fn a_sweep_and_a_simulation_as_csv_carry_units_and_the_same_numbers() {
    let s = AppState::new(Config::default());
    let (_, _, json, _) = post(&s, "/sweep", None, SWEEP).await;
    let v: Value = serde_json::from_str(&json).unwrap();
    let (status, ct, csv, _) = post(&s, "/sweep?format=csv", None, SWEEP).await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "text/csv; charset=utf-8"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "gust_speed_ms,road_class,suspension_scale,damping_scale,accident_speed_kmh,accident_type,last_safe_speed_kmh"
    );
    assert_eq!(lines.len(), 1 + v["rows"].as_array().unwrap().len());
    for (line, row) in lines[1..].iter().zip(v["rows"].as_array().unwrap()) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[0].parse::<f64>().unwrap(), row["gust_speed_ms"].as_f64().unwrap());
        assert_eq!(
            cells[4].parse::<f64>().unwrap(),
            row["accident_speed_kmh"].as_f64().unwrap()
        );
        assert_eq!(cells[5], row["accident_type"].as_str().unwrap());
    }

    let sim = r#"{"vehicle_speed_kmh": 80, "gust_speed_ms": 20, "output": {"decimation": 5}}"#;
    let (_, _, json, _) = post(&s, "/simulate", None, sim).await;
    let v: Value = serde_json::from_str(&json).unwrap();
    let (status, _, csv, _) = post(&s, "/simulate", Some("text/csv"), sim).await;
    assert_eq!(status, StatusCode::OK);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "time_s");
    // Every column name ends in its unit.
    assert!(
        header
            .iter()
            .all(|h| h.ends_with("_s") || h.ends_with("_m") || h.ends_with("_rad") || h.ends_with("_kn")),
        "{header:?}"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let time = v["time_s"].as_array().unwrap();
    assert_eq!(rows.len(), time.len());
    let col = header.iter().position(|h| *h == "fv2_kn").unwrap();
    for (row, k) in rows.iter().zip(0..) {
        assert_eq!(row[0], time[k].as_f64().unwrap());
        assert_eq!(row[col], v["series"]["fv2_kn"][k].as_f64().unwrap());
    }
}

#[tokio::test]
async fn a_time_history_chart_marks_the_gust_entry_and_the_criteria() {
    let s = AppState::new(Config::default());
    let (status, ct, svg, _) = post(
        &s,
        "/simulate?format=svg",
        None,
        r#"{"vehicle_speed_kmh": 80, "gust_speed_ms": 20}"#,
    )
    .await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "image/svg+xml"));
    for label in [
        "time after gust entry (s)",
        "lateral displacement (m)",
        "contact force (kN)",
        "rotation (rad)",
        "gust entry",
        "sideslip limit ±0.5 m",
        "overturning at 0 kN",
        "overturning at 0.185 s",
        "driver reacts (0.5 s)",
    ] {
        assert!(svg.contains(label), "{label}");
    }
}

#[tokio::test]
async fn an_advisory_as_a_chart_and_a_table() {
    let s = AppState::new(Config::default());
    let body =
        r#"{"gust_ladder": [10, 20, 30], "gust_unit": "m/s", "vehicle_classes": [{"name": "lorry, high-sided"}]}"#;
    let (status, _, svg, _) = post(&s, "/speed-limits", Some("image/svg+xml"), body).await;
    assert_eq!(status, StatusCode::OK);
    assert!(svg.contains("gust speed (m/s)") && svg.contains("posted limit (km/h)") && svg.contains("closed"));
    let (_, _, csv, _) = post(&s, "/speed-limits?format=csv", None, body).await;
    let lines: Vec<&str> = csv.lines().collect();
    assert!(
        lines[0].starts_with("gust_above_ms,gust_up_to_ms,design_gust_ms,class,status,limit_kmh,"),
        "{}",
        lines[0]
    );
    assert_eq!(lines.len(), 4);
    assert!(
        lines[1].starts_with(",10,10,\"lorry, high-sided\",open,,"),
        "{}",
        lines[1]
    );
    assert!(
        lines[3].starts_with("20,30,30,\"lorry, high-sided\",restricted,10,sideslip,"),
        "{}",
        lines[3]
    );
}

#[tokio::test]
async fn formats_a_route_cannot_give_are_refused() {
    let s = AppState::new(Config::default());
    let (status, ct, body, _) = post(&s, "/accident-speed", Some("image/svg+xml"), r#"{"gust_speed_ms": 20}"#).await;
    assert_eq!(
        (status, ct.as_str()),
        (StatusCode::NOT_ACCEPTABLE, "application/problem+json")
    );
    let p: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(
        (p["field"].as_str(), p["allowed"].as_str()),
        (Some("format"), Some("json"))
    );
    let (status, _, _, _) = post(
        &s,
        "/accident-speed?format=json",
        Some("image/svg+xml"),
        r#"{"gust_speed_ms": 20}"#,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "the query parameter wins");
    let (status, _, body, _) = post(&s, "/sweep?format=xml", None, SWEEP).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert_eq!(serde_json::from_str::<Value>(&body).unwrap()["field"], "format");
    let (status, ct, _, _) = post(&s, "/sweep", Some("text/html,*/*;q=0.8"), SWEEP).await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "application/json"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_crossing_probability_as_csv_and_chart_carries_the_json_numbers() {
    let s = AppState::new(Config::default());
    let body = r#"{"gust_speed_ms": 20, "road": {"class": "good"}, "speeds": {"min_speed_kmh": 55, "step_kmh": 5, "count": 4}}"#;
    let (status, _, json, _) = post(&s, "/crossing-probability", None, body).await;
    assert_eq!(status, StatusCode::OK);
    let v: Value = serde_json::from_str(&json).unwrap();
    let points = v["probability"].as_array().unwrap();
    let (status, ct, csv, cache) = post(&s, "/crossing-probability?format=csv", None, body).await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "text/csv; charset=utf-8"));
    assert_eq!(cache.as_deref(), Some("hit"));
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(lines.len(), points.len() + 1);
    for (line, p) in lines[1..].iter().zip(points) {
        let cells: Vec<&str> = line.split(',').collect();
        let cell = |name: &str| cells[header.iter().position(|h| *h == name).unwrap()];
        assert_eq!(
            cell("vehicle_speed_kmh").parse::<f64>().unwrap(),
            p["vehicle_speed_kmh"].as_f64().unwrap()
        );
        assert_eq!(cell("entries").parse::<u64>().unwrap(), p["entries"].as_u64().unwrap());
        assert_eq!(
            cell("accidents").parse::<u64>().unwrap(),
            p["accidents"].as_u64().unwrap()
        );
        assert_eq!(
            cell("interval_high").parse::<f64>().unwrap(),
            p["interval"][1].as_f64().unwrap()
        );
        assert_eq!(cell("verdict"), p["verdict"].as_str().unwrap());
    }
    let (status, ct, svg, _) = post(&s, "/crossing-probability?format=svg", None, body).await;
    assert_eq!((status, ct.as_str()), (StatusCode::OK, "image/svg+xml"));
    for label in [
        "Accident probability per crossing, gust 20 m/s",
        "vehicle speed v (km/h)",
        "95 % interval",
        "acceptable 1 %",
        &format!("safe speed {} km/h", v["safe_speed_kmh"].as_f64().unwrap()),
    ] {
        assert!(svg.contains(label), "{label}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_csv_header_repeats_a_name() {
    // Every CSV answer, the speed-limits one with km/h and with mph signs (it once had
    // `limit_kmh` twice).
    let s = AppState::new(Config::default());
    for (uri, body) in [
        ("/sweep", SWEEP),
        (
            "/simulate",
            r#"{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "output": {"decimation": 20}}"#,
        ),
        ("/speed-limits", r#"{"gust_ladder": [15, 25]}"#),
        (
            "/speed-limits",
            r#"{"gust_ladder": [15, 25], "signage": {"unit": "mph"}}"#,
        ),
        ("/characteristic-wind", r#"{"vehicle_speeds_kmh": [60]}"#),
        ("/accident-probability", r#"{"gust_speed_ms": 20, "seeds": 2}"#),
        (
            "/crossing-probability",
            r#"{"gust_speed_ms": 20, "speeds": {"min_speed_kmh": 60, "count": 5}}"#,
        ),
    ] {
        let (status, _, csv, _) = post(&s, &format!("{uri}?format=csv"), None, body).await;
        assert_eq!(status, StatusCode::OK, "{uri} {body}");
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let mut names = header.clone();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), header.len(), "{uri}: {header:?}");
    }
}
