//! The examples of the README and the docs are today's answers: every `curl … -d '…'` request
//! whose answer the README, `docs/api.md`, `docs/decision-support.md` or `docs/operations.md`
//! shows as JSON is sent through the service's router and compared with it (a string holding
//! "…" stands for what a document leaves out), the worked example's restriction table is the
//! advisory's answer for both roads it shows, and the yearly hours table is the replay's.

use crate::common;

use gustlimit::service::AppState;
use serde_json::Value;

const README: &str = include_str!("../README.md");
const API: &str = include_str!("../docs/api.md");
const DECISION_SUPPORT: &str = include_str!("../docs/decision-support.md");
const OPERATIONS: &str = include_str!("../docs/operations.md");
const ROUGH_ROADS: &str = include_str!("../docs/rough-roads.md");

/// The fenced blocks of a Markdown text: (info string, body), in order.
fn blocks(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut current: Option<(String, String)> = None;
    for line in text.lines() {
        let fence = line.trim_start().strip_prefix("```");
        match (&mut current, fence) {
            (None, Some(info)) => current = Some((info.trim().to_string(), String::new())),
            (Some(_), Some(_)) => out.push(current.take().unwrap()),
            (Some((_, body)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    out
}

/// The route and JSON body of a block holding one `curl -s localhost:8080/ROUTE … -d '…'`.
fn curl_request(block: &str) -> Option<(String, String)> {
    let at = block.find("localhost:8080/")? + "localhost:8080".len();
    let route: String = block[at..]
        .chars()
        .take_while(|c| !c.is_whitespace() && *c != '\'')
        .collect();
    let body_at = block.find("-d '")? + 4;
    let end = block[body_at..].find('\'')? + body_at;
    Some((route, block[body_at..end].to_string()))
}

fn state() -> AppState {
    common::router::ready_state_unhurried()
}

async fn post(route: &str, body: &str) -> Value {
    let reply = common::router::post_json(&state(), route, body).await;
    assert!(reply.status.is_success(), "{route} {body}: {}", reply.status);
    reply.json()
}

/// Whether `actual` shows what `shown` shows; `path` names the place for the message.
fn compare(shown: &Value, actual: &Value, path: &str) {
    match (shown, actual) {
        (Value::String(s), _) if s.contains('…') => {}
        (Value::Object(s), Value::Object(a)) => {
            for (k, v) in s {
                if k == "…" {
                    continue;
                }
                let got = a.get(k).unwrap_or_else(|| panic!("{path}.{k}: not in the answer"));
                compare(v, got, &format!("{path}.{k}"));
            }
        }
        (Value::Array(s), Value::Array(a)) => {
            // Elements up to a "…" placeholder are compared; the rest is left out.
            let cut = s.iter().position(|v| v.as_str().is_some_and(|t| t.contains('…')));
            let shown = &s[..cut.unwrap_or(s.len())];
            if cut.is_none() {
                assert_eq!(shown.len(), a.len(), "{path}: length");
            }
            for (i, (x, y)) in shown.iter().zip(a).enumerate() {
                compare(x, y, &format!("{path}[{i}]"));
            }
        }
        _ => assert_eq!(shown, actual, "{path}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_curl_example_with_an_answer_is_todays_answer() {
    let mut checked = Vec::new();
    for text in [README, API, DECISION_SUPPORT, OPERATIONS] {
        let blocks = blocks(text);
        for pair in blocks.windows(2) {
            let ((info, request), (answer_info, answer)) = (&pair[0], &pair[1]);
            if info != "sh" || answer_info != "json" {
                continue;
            }
            let Some((route, body)) = curl_request(request) else {
                continue;
            };
            let shown: Value = serde_json::from_str(answer).unwrap_or_else(|e| panic!("{route}: the shown JSON: {e}"));
            let actual = post(&route, &body).await;
            compare(&shown, &actual, &route);
            checked.push(route);
        }
    }
    // The documents' answered examples: a test that checks none shows nothing.
    for route in [
        "/accident-speed",
        "/simulate",
        "/sweep",
        "/crossing-probability",
        "/accident-probability",
        "/sites/example-bridge/postings",
    ] {
        assert!(
            checked.iter().any(|r| r == route),
            "no checked example of {route}: {checked:?}"
        );
    }
}

/// The rows of the first Markdown table after `marker`.
fn table_after(text: &str, marker: &str) -> Vec<Vec<String>> {
    let start = text.find(marker).unwrap_or_else(|| panic!("no `{marker}` in the text"));
    text[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect()
}

fn posted(limit: &Value) -> String {
    match limit["status"].as_str() {
        Some("closed") => "closed".into(),
        _ => format!("{} km/h", number(&limit["limit"])),
    }
}

/// A number as the README writes it: no trailing `.0`.
fn number(v: &Value) -> String {
    let x = v.as_f64().unwrap();
    if x.fract() == 0.0 {
        format!("{x:.0}")
    } else {
        format!("{x}")
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_worked_example_table_is_the_advisory_on_both_roads() {
    let marker = "checked by tests/readme_examples.rs: speed-limits worked example";
    let start = README.find(marker).unwrap();
    let (route, body) = curl_request(&README[start..]).unwrap();
    assert_eq!(route, "/speed-limits");
    // The default sampling: 2,000 entries per speed.
    assert!(!body.contains("max_entries"), "{body}");
    let good = post(&route, &body).await;
    assert_eq!(good["sampling"]["max_entries"], 2000);
    let smooth_body = body.replace(r#""road": {"class": "good"}"#, r#""road": {"class": "none"}"#);
    assert_ne!(smooth_body, body);
    let smooth = post(&route, &smooth_body).await;
    let rows = table_after(&README[start..], "| gust band |");
    let table = good["table"].as_array().unwrap();
    assert_eq!(rows.len(), table.len());
    for ((row, g), s) in rows.iter().zip(table).zip(smooth["table"].as_array().unwrap()) {
        let band = format!(
            "{}–{} m/s",
            g["gust_above"].as_f64().map_or("0".into(), |x| number(&Value::from(x))),
            number(&g["gust_up_to"])
        );
        let l = &g["limits"][0];
        let c = &l["binding_crossings"];
        let upper = (c["interval"][1].as_f64().unwrap() * 1000.0).round() / 10.0;
        let expected = [
            band,
            posted(&s["limits"][0]),
            posted(l),
            number(&l["binding_speed_kmh"]),
            format!("{} of {}", c["accidents"], c["entries"]),
            format!("{} %", number(&Value::from(upper))),
            l["binding_accident_type"].as_str().unwrap().to_string(),
        ];
        assert_eq!(row.as_slice(), expected.as_slice());
        // None of the good road's limits is above the smooth road's.
        let rank = |l: &Value| match l["status"].as_str() {
            Some("closed") => -1.0,
            _ => l["limit_kmh"].as_f64().unwrap_or(f64::INFINITY),
        };
        assert!(rank(l) <= rank(&s["limits"][0]), "{row:?}");
        // From 10 to 20 m/s no good-road limit is more than two 10 km/h signs below the
        // smooth road's.
        let top = g["gust_up_to"].as_f64().unwrap();
        if (10.0..=20.0).contains(&top) {
            assert!(rank(l) >= rank(&s["limits"][0]) - 20.0, "{row:?}");
        }
    }
    // docs/rough-roads.md repeats the good road's bands with their estimates and reruns.
    let rows = table_after(ROUGH_ROADS, "| band | smooth / good limit |");
    assert_eq!(rows.len(), table.len());
    for (row, g) in rows.iter().zip(table) {
        let l = &g["limits"][0];
        let c = &l["binding_crossings"];
        let e = &l["binding_example"];
        assert_eq!(row[2], format!("{} km/h", number(&l["binding_speed_kmh"])), "{row:?}");
        // `k of N (lo–hi %; roads)`: counts exact, the interval as rounded for the page.
        let shown: Vec<&str> = row[3]
            .split(|ch: char| !(ch.is_ascii_digit() || ch == '.' || ch == ','))
            .filter(|t| !t.is_empty())
            .collect();
        let count = |t: &str| t.replace(',', "").parse::<f64>().unwrap();
        assert_eq!(shown.len(), 5, "{row:?}");
        assert_eq!(count(shown[0]), c["accidents"].as_f64().unwrap(), "{row:?}");
        assert_eq!(count(shown[1]), c["entries"].as_f64().unwrap(), "{row:?}");
        assert_eq!(count(shown[4]), c["roads"].as_f64().unwrap(), "{row:?}");
        for (t, bound) in [(shown[2], &c["interval"][0]), (shown[3], &c["interval"][1])] {
            let decimals = t.split('.').nth(1).map_or(0, str::len) as i32;
            let percent = bound.as_f64().unwrap() * 100.0;
            assert!(
                (count(t) - percent).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-9,
                "{row:?}: {percent}"
            );
        }
        // `seed, entry m`: the entry's distance beyond the paper's entry point, to the nearest metre.
        let rerun: Vec<f64> = row[4].trim_end_matches(" m").split(", ").map(count).collect();
        assert_eq!(rerun[0], e["road_seed"].as_f64().unwrap(), "{row:?}");
        assert_eq!(rerun[1], e["entry_distance_m"].as_f64().unwrap().round(), "{row:?}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_yearly_hours_table_is_the_replay_of_the_record() {
    let marker = "checked by tests/readme_examples.rs: yearly hours worked example";
    let at = OPERATIONS.find(marker).unwrap();
    // The curl above the marker names the route and the record.
    let before = &OPERATIONS[..at];
    let curl = &before[before.rfind("curl -s localhost:8080/").unwrap()..];
    let route: String = curl["curl -s localhost:8080".len()..]
        .chars()
        .take_while(|c| !c.is_whitespace())
        .collect();
    assert_eq!(route, "/sites/example-bridge/replay");
    assert!(curl.contains("--data-binary @tests/data/tmy3-703165-sand-point-ak-wind.csv"));
    let record = include_str!("data/tmy3-703165-sand-point-ak-wind.csv");
    let reply = common::router::send(&state(), "POST", &route, &[("content-type", "text/csv")], record).await;
    assert!(reply.status.is_success(), "{}", reply.status);
    let answer = reply.json();
    assert_eq!(answer["years"], 1.0);
    let rows = table_after(&OPERATIONS[at..], "| posting |");
    let header: Vec<String> = OPERATIONS[at..]
        .lines()
        .find(|l| l.starts_with("| posting |"))
        .unwrap()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().replace(" (h/year)", ""))
        .collect();
    let hours = answer["hours"].as_array().unwrap();
    let mut shown_total = 0.0;
    for row in &rows {
        for (column, cell) in header.iter().zip(row).skip(1) {
            let got: f64 = hours
                .iter()
                .filter(|h| h["class"] == column.as_str())
                .filter(|h| {
                    let p = &h["posting"];
                    match row[0].as_str() {
                        "closed" => p["status"] == "closed",
                        label => p["limit_kmh"].as_f64().map(|l| format!("{l} km/h")).as_deref() == Some(label),
                    }
                })
                .map(|h| h["hours_per_year"].as_f64().unwrap())
                .fold(0.0, |a, b| a + b);
            assert_eq!(cell, &number(&Value::from(got)), "{} for {column}", row[0]);
            shown_total += got;
        }
    }
    // Every hour of every class is in the table.
    assert_eq!(shown_total, 8760.0 * (header.len() - 1) as f64);
}

/// Plans a request body as the named operation, as the command line would before running it.
struct PlanBody<'a>(&'a [u8]);

impl gustlimit::api::catalog::Visitor for PlanBody<'_> {
    type Output = Result<(), gustlimit::api::ApiError>;
    fn visit<O: gustlimit::api::operation::Operation>(self) -> Self::Output {
        let request: O::Request = gustlimit::api::error::parse(self.0)?;
        O::plan(&request, &gustlimit::api::Context::default()).map(|_| ())
    }
}

#[test]
fn every_request_file_the_readme_runs_is_there_and_valid() {
    let mut checked = 0;
    for (_, block) in blocks(README) {
        for line in block.lines() {
            let Some(rest) = line.trim().strip_prefix("cargo run --release -- ") else {
                continue;
            };
            let mut words = rest.split_whitespace();
            let operation = words.next().unwrap_or_default();
            let Some(file) = words.map(|w| w.trim_start_matches('<')).find(|w| w.ends_with(".json")) else {
                continue;
            };
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
            let body = std::fs::read(&path).unwrap_or_else(|e| panic!("{line}: {}: {e}", path.display()));
            let planned = gustlimit::api::catalog::visit(operation, PlanBody(&body))
                .unwrap_or_else(|| panic!("{line}: `{operation}` is no operation"));
            assert!(planned.is_ok(), "{line}: {planned:?}");
            checked += 1;
        }
    }
    assert!(checked >= 3, "the README's command-line examples were read ({checked})");
}

/// A probability to two significant figures, as the docs' tables write it: `0.23`, `0.047`,
/// `5.9e-8`; `0` and `1` for none and certainty.
fn two_figures(p: f64) -> String {
    if p == 0.0 || p == 1.0 {
        format!("{p}")
    } else if p >= 0.1 {
        format!("{p:.2}")
    } else if p >= 0.001 {
        let digits = (1.0 - p.log10().floor()) as usize;
        format!("{p:.digits$}")
    } else {
        format!("{p:.1e}")
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_published_policies_audit_table_is_todays_audit() {
    let marker = "checked by tests/readme_examples.rs: policy audit";
    let at = OPERATIONS.find(marker).unwrap();
    let rows = table_after(&OPERATIONS[at..], "| site | band |");
    let mut expected = Vec::new();
    for site in ["queensferry-crossing", "incheon-bridge", "severn-bridge"] {
        let route = format!("/sites/{site}/audit");
        let reply = common::router::send(&state(), "GET", &route, &[], "").await;
        assert!(reply.status.is_success(), "{route}: {}", reply.status);
        let a = reply.json();
        let (unit, speed) = (&a["policy"]["gust_unit"], &a["policy"]["speed_unit"]);
        for c in a["cells"].as_array().unwrap() {
            let posted = match &c["posted"] {
                Value::String(word) => word.clone(),
                limit => format!("{} {}", number(limit), speed.as_str().unwrap()),
            };
            let m = &c["model_posting"];
            let gusts = &c["design_gust_ms"];
            expected.push(vec![
                site.to_string(),
                format!(
                    "{}–{} {}",
                    number(&c["reading_above"]),
                    number(&c["reading_up_to"]),
                    unit.as_str().unwrap()
                ),
                format!("{:.1}–{:.1}", gusts[0].as_f64().unwrap(), gusts[1].as_f64().unwrap()),
                c["class"].as_str().unwrap().to_string(),
                posted,
                c["verdict"].as_str().unwrap().to_string(),
                c["probability"]
                    .as_f64()
                    .map_or("—".into(), |_| number(&c["probability"])),
                c["crossing_probability"]["interval"]
                    .as_array()
                    .map_or("—".into(), |i| {
                        let (lo, hi) = (i[0].as_f64().unwrap(), i[1].as_f64().unwrap());
                        format!("{}–{}", two_figures(lo), two_figures(hi))
                    }),
                c["model_safe_speed_kmh"]
                    .as_f64()
                    .map_or("none".into(), |s| format!("{s:.1}")),
                m["limit_kmh"]
                    .as_f64()
                    .map_or_else(|| m["status"].as_str().unwrap().to_string(), |l| format!("{l:.0} km/h")),
            ]);
        }
    }
    assert_eq!(rows, expected);
}

/// The published example of docs/operations.md: the lorry traffic of docs/examples and the Sand
/// Point year.
fn the_published_example() -> (Vec<gustlimit::api::sites::ClassTraffic>, gustlimit::api::sites::Record) {
    let traffic = serde_json::from_str(include_str!("../docs/examples/lorry-traffic.json")).unwrap();
    let record =
        gustlimit::api::sites::Record::Csv(include_str!("data/tmy3-703165-sand-point-ak-wind.csv").to_string());
    (traffic, record)
}

#[test]
fn the_published_policies_costs_table_is_today_s_replay() {
    use gustlimit::api::sites::replay_with;
    let marker = "checked by tests/readme_examples.rs: policy costs";
    let at = OPERATIONS.find(marker).unwrap();
    let rows = table_after(&OPERATIONS[at..], "| site | policy |");
    let (traffic, record) = the_published_example();
    let (sites, ctx) = common::router::ready_sites();
    let mut expected = Vec::new();
    for name in ["queensferry-crossing", "incheon-bridge", "severn-bridge"] {
        let site = sites.get(name).unwrap();
        site.compute_exposure(&ctx).unwrap();
        let costs = replay_with(site, &record, Some(&traffic), &ctx).unwrap().costs.unwrap();
        for p in &costs.policies {
            let a = &p.all;
            expected.push(vec![
                name.to_string(),
                serde_json::to_value(p.policy).unwrap().as_str().unwrap().to_string(),
                format!("{:.0}", a.crossings_per_year),
                format!("{:.0}", a.expected_accidents_per_year),
                format!("{:.0}", a.hours_closed_per_year),
                format!("{:.0}", a.vehicles_closed_out_per_year),
                format!("{:.0}", a.hours_slowed_per_year),
                format!("{:.0}", a.vehicles_slowed_per_year),
            ]);
        }
    }
    assert_eq!(rows, expected);
}

/// The Severn site with one or more of the decisions' assumptions switched back to the paper's:
/// overturning at the first tyre (`any_tyre`), and no top speed (200 km/h, the search's top).
/// One row pair of the sensitivity table: the Severn site with some of its assumptions changed.
struct Variant {
    label: &'static str,
    /// The variant site's name.
    name: &'static str,
    /// `[criteria] overturning = "any_tyre"` (the paper's criterion).
    any_tyre: bool,
    /// Each class's `top_speed_kmh = 200` (none below the speed grid's top).
    no_top_speed: bool,
    /// `[gust] shape = "one_minus_cos"` over [`RISE_TIME_S`].
    rising_gust: bool,
    met: gustlimit::model::exposure::GustMet,
}

/// The sensitivity table's rising gust's rise time (s): about the time the paper's 13.45 m truck
/// takes to enter a gust at its 90 km/h (0.54 s).
const RISE_TIME_S: f64 = 0.5;

/// The Severn site file as the variant states it.
fn severn_as(v: &Variant) -> String {
    let mut text = include_str!("../config/sites/severn-bridge.toml")
        .replace("name = \"severn-bridge\"", &format!("name = \"{}\"", v.name));
    if v.no_top_speed {
        text = text.replace(
            "preset = \"xu-guo-truck\"",
            "preset = \"xu-guo-truck\"\ntop_speed_kmh = 200.0",
        );
    }
    if v.any_tyre {
        text = text.replacen(
            "[[vehicle_classes]]",
            "[criteria]\noverturning = \"any_tyre\"\n\n[[vehicle_classes]]",
            1,
        );
    }
    if v.rising_gust {
        text = text.replacen(
            "[[vehicle_classes]]",
            &format!("[gust]\nshape = \"one_minus_cos\"\nrise_time_s = {RISE_TIME_S}\n\n[[vehicle_classes]]"),
            1,
        );
    }
    text
}

#[test]
fn the_sensitivity_table_is_today_s_replay_with_each_assumption_switched_back() {
    use gustlimit::api::sites::{Sites, replay_costed};
    use gustlimit::model::exposure::GustMet;
    let marker = "checked by tests/readme_examples.rs: sensitivity";
    let at = OPERATIONS.find(marker).unwrap();
    let rows = table_after(&OPERATIONS[at..], "| assumptions switched back |");
    let (traffic, record) = the_published_example();
    let ctx = gustlimit::api::Context::default();
    let shipped = Variant {
        label: "none (as shipped)",
        name: "severn-bridge",
        any_tyre: false,
        no_top_speed: false,
        rising_gust: false,
        met: GustMet::Crossing,
    };
    let variants = [
        Variant { ..shipped },
        Variant {
            label: "every crossing meets the reading's gust",
            met: GustMet::ReadingPeak,
            ..shipped
        },
        Variant {
            label: "overturning at the first tyre",
            name: "severn-any-tyre",
            any_tyre: true,
            ..shipped
        },
        Variant {
            label: "no top speed",
            name: "severn-no-top-speed",
            no_top_speed: true,
            ..shipped
        },
        Variant {
            label: "all three (the paper's)",
            name: "severn-as-the-paper",
            any_tyre: true,
            no_top_speed: true,
            met: GustMet::ReadingPeak,
            ..shipped
        },
        Variant {
            label: "a gust rising over 0.5 s, not a step",
            name: "severn-rising-gust",
            rising_gust: true,
            ..shipped
        },
    ];
    let mut files: Vec<(String, String)> = variants
        .iter()
        .map(|v| (format!("{}.toml", v.name), severn_as(v)))
        .collect();
    files.dedup();
    let sites = Sites::from_files(files, &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    let mut expected = Vec::new();
    for v in &variants {
        let costs = replay_costed(sites.get(v.name).unwrap(), &record, (Some(&traffic), v.met), &ctx)
            .unwrap()
            .costs
            .unwrap();
        for p in &costs.policies {
            let a = &p.all;
            expected.push(vec![
                v.label.to_string(),
                serde_json::to_value(p.policy).unwrap().as_str().unwrap().to_string(),
                format!("{:.0}", a.expected_accidents_per_year),
                format!("{:.0}", a.hours_slowed_per_year),
                format!("{:.0}", a.hours_closed_per_year),
            ]);
        }
    }
    assert_eq!(rows, expected);
}
