//! The `gustlimit` binary: one JSON request in, one JSON response out, a clear error and a
//! non-zero exit on bad input.

use std::io::Write;
use std::process::{Command, Stdio};

fn run(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gustlimit"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    child.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn accident_speed_from_standard_input() {
    let (code, out, _) = run(
        &["accident-speed"],
        r#"{"gust_speed_ms": 25, "vehicle": {"suspension_scale": 100}}"#,
    );
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["accident_speed_kmh"], 72.5);
    assert_eq!(v["accident_type"], "sideslip");
    assert_eq!(v["model"]["aero"]["convention"], "physical");
    assert!(v["model"]["source"].as_str().unwrap().contains("Xu and W.H. Guo"));
}

#[test]
fn simulate_from_a_file() {
    let dir = std::env::temp_dir().join(format!("gustlimit-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("req.json");
    std::fs::write(
        &file,
        r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "aero": {"convention": "xu-guo-2003"}}"#,
    )
    .unwrap();
    let (code, out, _) = run(&["simulate", file.to_str().unwrap()], "");
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let min4 = v["summary"]["min_contact_force_kn"][3].as_f64().unwrap();
    assert!((min4 - 4.581).abs() < 0.01 * 4.581, "{min4}");
}

#[test]
fn sweep_rows() {
    let (code, out, _) = run(&["sweep"], r#"{"gust_speeds_ms": [10, 25], "suspension_scales": [1]}"#);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let speeds: Vec<f64> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["accident_speed_kmh"].as_f64().unwrap())
        .collect();
    assert_eq!(speeds, vec![110.0, 55.0]);
}

#[test]
fn bad_input_is_a_json_error_and_exit_code_2() {
    // `error` names the kind as the HTTP problem type does (`urn:gustlimit:problem:` + it).
    for (body, field, kind) in [
        (
            r#"{"gust_speed_ms": 20, "road": {"class": "bumpy"}}"#,
            "road.class",
            "malformed-request",
        ),
        (r#"{"gust_speed_ms": -3}"#, "gust_speed_ms", "invalid-field"),
        (r#"{"gust_speed_ms": 20, "extra": true}"#, "extra", "malformed-request"),
        ("not json", "body", "malformed-request"),
        (
            r#"{"gust_speed_ms": 20, "search": {"step_kmh": 0.01}}"#,
            "search.step_kmh",
            "over-budget",
        ),
    ] {
        let (code, out, err) = run(&["accident-speed"], body);
        assert_eq!(code, 2, "{body}");
        assert!(out.is_empty());
        let v: serde_json::Value = serde_json::from_str(&err).unwrap_or_else(|_| panic!("stderr is JSON: {err}"));
        assert_eq!(
            (v["field"].as_str(), v["error"].as_str()),
            (Some(field), Some(kind)),
            "{body}"
        );
    }
}

#[test]
fn speed_limits_and_the_fleet_check_from_the_command_line() {
    let (code, out, _) = run(
        &["speed-limits"],
        r#"{"gust_speed": 45, "gust_unit": "mph", "signage": {"unit": "mph"}}"#,
    );
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // 45 mph = 20.1168 m/s; the grid starts at one sign step, 5 mph = 8.04672 km/h. The
    // accident speed is that of `accident-speed` on the same grid (both directions alike), and
    // the limit is the grid speed below it rounded down to 5 mph.
    assert!((v["table"][0]["design_gust_ms"].as_f64().unwrap() - 20.1168).abs() < 1e-9);
    let (code, out, _) = run(
        &["accident-speed"],
        r#"{"gust_speed_ms": 20.1168, "search": {"min_speed_kmh": 8.04672}, "criteria": {"overturning": "windward_side"}}"#,
    );
    assert_eq!(code, 0);
    let single: serde_json::Value = serde_json::from_str(&out).unwrap();
    let v_a = single["accident_speed_kmh"].as_f64().unwrap();
    // A decision judges overturning by the windward side (`accident-speed` is told so), and
    // the fleet's lorry is held to 90 km/h: below 90 km/h of safe speed it is restricted.
    let limits = &v["table"][0]["limits"][0];
    assert_eq!(limits["binding_speed_kmh"].as_f64(), Some(v_a));
    assert_eq!(limits["top_speed_kmh"].as_f64(), Some(90.0));
    if v_a - 2.5 >= 90.0 {
        assert_eq!(
            (limits["status"].as_str(), limits["limit"].as_f64()),
            (Some("open"), None)
        );
    } else {
        let expected_mph = ((v_a - 2.5) / 1.609344 / 5.0).floor() * 5.0;
        assert_eq!(limits["limit"].as_f64(), Some(expected_mph));
        assert!(expected_mph >= 40.0, "{expected_mph}");
    }

    let (code, _, err) = run(
        &["speed-limits"],
        r#"{"gust_speed": 20, "margin": {"gust_factor": 0.5}}"#,
    );
    assert_eq!(code, 2);
    assert!(err.contains("margin.gust_factor"), "{err}");

    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/config/vehicles");
    let (code, out, _) = run(&["check-fleet", shipped], "");
    assert_eq!(code, 0);
    assert!(out.starts_with("xu-guo-truck\t"), "{out}");
    let (code, _, err) = run(&["check-fleet", "/no/such/folder"], "");
    assert_eq!(code, 2);
    assert!(err.contains("/no/such/folder"), "{err}");
    // A missing configuration file, and a configuration naming a missing fleet folder, are
    // refused before anything runs, naming the file or the folder.
    let (code, _, err) = run(&["--config", "/no/such/file.toml", "accident-speed"], "{}");
    assert_eq!(code, 2);
    assert!(err.contains("/no/such/file.toml"), "{err}");
    let config = std::env::temp_dir().join(format!("gustlimit-cli-fleet-{}.toml", std::process::id()));
    std::fs::write(&config, "[fleet]\ndir = \"/no/such/fleet\"\n").unwrap();
    let (code, _, err) = run(&["--config", config.to_str().unwrap(), "accident-speed"], "{}");
    std::fs::remove_file(&config).unwrap();
    assert_eq!(code, 2);
    assert!(err.contains("/no/such/fleet"), "{err}");
}

#[test]
fn charts_and_tables_from_the_command_line() {
    let body = r#"{"gust_speeds_ms": [10, 20], "suspension_scales": [100, 1]}"#;
    let (code, csv, _) = run(&["sweep", "--format", "csv"], body);
    assert_eq!(code, 0);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "gust_speed_ms,road_class,suspension_scale,damping_scale,accident_speed_kmh,accident_type,last_safe_speed_kmh"
    );
    // Table 3's reference: system No. 1 at 20 m/s sideslips at 97.5 km/h; No. 4 overturns at 80.
    assert_eq!(lines[2], "20,none,100,100,97.5,sideslip,95");
    assert_eq!(lines[4], "20,none,1,1,80,overturning,77.5");
    let (code, svg, _) = run(&["sweep", "--format", "svg"], body);
    assert_eq!(code, 0);
    assert!(svg.starts_with("<svg") && svg.contains("accident vehicle speed (km/h)"));
    let (code, _, err) = run(&["accident-speed", "--format", "svg"], r#"{"gust_speed_ms": 20}"#);
    assert_eq!(code, 2);
    assert!(err.contains("\"field\": \"format\""), "{err}");
}

#[test]
fn a_reader_that_closes_the_pipe_ends_the_output_quietly() {
    // `gustlimit openapi | head -c 100`: the document is far longer than what is read.
    let mut child = Command::new(env!("CARGO_BIN_EXE_gustlimit"))
        .arg("openapi")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 100];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
}

#[test]
fn every_route_of_the_service_is_a_subcommand_with_its_help() {
    // The service's operation routes as the README lists them; the subcommands are made from
    // the operations' list, so a route missing here or there is caught.
    let routes = [
        "simulate",
        "accident-speed",
        "sweep",
        "accident-probability",
        "crossing-probability",
        "characteristic-wind",
        "speed-limits",
    ];
    let (code, help, _) = run(&["--help"], "");
    assert_eq!(code, 0);
    let listed: Vec<&str> = help
        .lines()
        .filter_map(|l| l.strip_prefix("  ")?.split_whitespace().next())
        .filter(|name| routes.contains(name))
        .collect();
    assert_eq!(listed, routes, "{help}");
    for route in routes {
        let (code, help, _) = run(&[route, "--help"], "");
        assert_eq!(code, 0, "{route}");
        assert!(
            help.contains(&format!("Usage: gustlimit {route} [OPTIONS] [FILE]")),
            "{help}"
        );
        assert!(
            help.contains("--format <FORMAT>") && help.contains("[default: json]"),
            "{help}"
        );
    }
    // A subcommand that is no operation's is refused by the parser, naming it.
    let (code, _, err) = run(&["accident-speeds"], "");
    assert_eq!(code, 2);
    assert!(err.contains("accident-speeds"), "{err}");
}

#[test]
fn a_replay_from_the_command_line_in_each_format_and_a_bad_record_exits_2() {
    // A record starts strict: calm readings settle it after the site's 20-minute hold.
    let record = concat!(
        "time,gust_ms,direction_from_deg\n",
        "2025-12-15T09:30:00Z,8,330\n",
        "2025-12-15T09:40:00Z,8,330\n",
        "2025-12-15T09:50:00Z,8,330\n",
        "2025-12-15T10:00:00Z,8,330\n",
        "2025-12-15T10:10:00Z,22,330\n",
        "2025-12-15T10:20:00Z,31,330\n",
        "2025-12-15T12:00:00Z,5,330\n",
    );
    let replay = |format: &str| run(&["replay", "--site", "example-bridge", "--format", format], record);
    let (code, json, err) = replay("json");
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let changes = v["changes"].as_array().unwrap();
    assert!(!changes.is_empty());
    let (code, csv, _) = replay("csv");
    assert_eq!(code, 0);
    // A table ends with its last record's line break, and no empty record after it.
    assert!(csv.ends_with('\n') && !csv.ends_with("\n\n"), "{csv:?}");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("class,time,time_s,from_kmh,to_kmh,gust_ms,direction_from_deg")
    );
    assert_eq!(lines.count(), changes.len(), "{csv}");
    let (code, svg, _) = replay("svg");
    assert_eq!(code, 0);
    assert!(svg.contains("<svg") && svg.contains("example-bridge"), "{svg:.200}");
    // A record the replay cannot read is the request's fault: status 2, the field named.
    let (code, _, err) = run(&["replay", "--site", "example-bridge"], "when,speed\n1,2\n");
    assert_eq!(code, 2);
    let e: serde_json::Value = serde_json::from_str(&err).unwrap();
    assert_eq!(
        (e["error"].as_str(), e["field"].as_str()),
        (Some("invalid-field"), Some("csv")),
        "{err}"
    );
}

#[test]
fn an_audit_from_the_command_line_is_the_service_s_and_a_site_without_a_policy_exits_2() {
    let (code, json, err) = run(&["audit", "--site", "incheon-bridge"], "");
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    // 3 bands × 2 classes; each verdict one of the three.
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 6);
    for c in cells {
        assert!(
            ["unsafe", "safe", "stricter"].contains(&c["verdict"].as_str().unwrap()),
            "{c}"
        );
    }
    let (code, csv, _) = run(&["audit", "--site", "incheon-bridge", "--format", "csv"], "");
    assert_eq!(code, 0);
    assert_eq!(csv.lines().count(), 1 + 6, "{csv}");
    let (code, svg, _) = run(&["audit", "--site", "incheon-bridge", "--format", "svg"], "");
    assert_eq!(code, 0);
    assert!(svg.starts_with("<svg") && svg.contains("incheon-bridge"), "{svg:.200}");
    let (code, _, err) = run(&["audit", "--site", "example-bridge"], "");
    assert_eq!(code, 2);
    assert!(err.contains("no wind policy"), "{err}");
}

#[test]
fn a_replay_with_the_docs_traffic_file_answers_its_costs() {
    // Two hours on a Saturday at the docs' 20 an hour for each of the site's two classes.
    let record = concat!(
        "time,gust_ms,direction_from_deg\n",
        "2026-12-19T10:00:00Z,8,270\n",
        "2026-12-19T11:00:00Z,9,270\n",
    );
    let traffic = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/examples/lorry-traffic.json");
    let (code, json, err) = run(
        &["replay", "--site", "queensferry-crossing", "--traffic", traffic],
        record,
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let policies = v["costs"]["policies"].as_array().unwrap();
    assert_eq!(policies.len(), 2, "{json:.400}");
    for p in policies {
        // Crossings a year: 2 hours × 20 × 2 classes, over the record's 2 hours of 8,760.
        let per_year = p["all"]["crossings_per_year"].as_f64().unwrap();
        assert!((per_year - 80.0 * 8760.0 / 2.0).abs() < 1e-6, "{p}");
    }
    let (code, _, err) = run(
        &["replay", "--site", "queensferry-crossing", "--traffic", "/no/such/file"],
        record,
    );
    assert_eq!(code, 2, "{err}");
}

#[test]
fn tables_computes_a_site_into_the_store_once_and_a_second_run_loads_it() {
    let dir = std::env::temp_dir().join(format!("gustlimit-cli-tables-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("sites")).unwrap();
    // The shipped example bridge, its tables only (no policy): the smallest shipped site.
    let example = gustlimit::api::sites::EMBEDDED_FILES
        .iter()
        .find(|(f, _)| f.ends_with("example-bridge.toml"))
        .unwrap()
        .1;
    std::fs::write(dir.join("sites/example.toml"), example).unwrap();
    let tables = |store: &std::path::Path| {
        let out = Command::new(env!("CARGO_BIN_EXE_gustlimit"))
            .arg("tables")
            .env("GUSTLIMIT_SITES__DIR", dir.join("sites"))
            .env("GUSTLIMIT_STORE__PATH", store)
            .env("GUSTLIMIT_LOG__LEVEL", "warn")
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).to_string(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let store = dir.join("data/store.sqlite3");
    let (code, first, err) = tables(&store);
    assert_eq!(code, Some(0), "{err}");
    assert!(first.starts_with("example-bridge\tloaded 0\tcomputed 2\t"), "{first}");
    let (code, second, err) = tables(&store);
    assert_eq!(code, Some(0), "{err}");
    assert!(second.starts_with("example-bridge\tloaded 2\tcomputed 0\t"), "{second}");
    // Without a store there is nowhere to compute into.
    let (code, _, err) = tables(std::path::Path::new(""));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("store.path"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
