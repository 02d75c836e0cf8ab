//! The decision-support speed targets (issue: decision support), measured with criterion.
//!
//! (e) a 100-seed Monte Carlo accident-speed quantile at one gust speed (20 m/s) on the
//!     `average` road: 100 road profiles generated and 100 climbs, in parallel on all cores;
//! (f) a full restriction table on a smooth road for 5 classes (the paper's truck with
//!     suspension systems No. 1–5) × 9 gust bands, both traffic directions, cold: the solver work;
//! (g) the same table through the service from a cold cache (a fresh state and router every
//!     iteration, so this includes building the router);
//! (h) the same table through the service from a warm cache;
//! (i) drawing a 35-row sweep (5 suspensions × 7 gusts) as SVG, and as CSV;
//! (j) drawing a simulation's time histories (101 samples × 19 series, three panels) as SVG.

use std::hint::black_box;

use axum::body::{Body, to_bytes};
use axum::http::Request;
use criterion::{Criterion, criterion_group, criterion_main};
use gustlimit::api::error::parse;
use gustlimit::api::{Context, decision, ops, render};
use gustlimit::model::simulate::Cancel;
use gustlimit::service::config::Config;
use gustlimit::service::{AppState, app};
use tower::ServiceExt;

const TABLE: &str = r#"{"gust_ladder": [10, 12.5, 15, 17.5, 20, 22.5, 25, 27.5, 30],
    "vehicle_classes": [{"name": "No. 1", "suspension_scale": 100}, {"name": "No. 2", "suspension_scale": 10},
        {"name": "No. 3", "suspension_scale": 2}, {"name": "No. 4", "suspension_scale": 1},
        {"name": "No. 5", "suspension_scale": 0.5}]}"#;

fn post(router: &axum::Router, rt: &tokio::runtime::Runtime, uri: &str, body: &'static str) -> (bool, usize) {
    rt.block_on(async {
        let request = Request::builder()
            .method("POST")
            .uri(uri)
            .header("content-type", "application/json")
            .body(Body::from(body))
            .unwrap();
        let response = router.clone().oneshot(request).await.unwrap();
        let hit = response.headers().get("x-cache").is_some_and(|v| v == "hit");
        assert!(response.status().is_success());
        (hit, to_bytes(response.into_body(), usize::MAX).await.unwrap().len())
    })
}

fn bench(c: &mut Criterion) {
    let ctx = Context::default();

    let mc = decision::plan_accident_probability(
        &parse(br#"{"gust_speed_ms": 20, "seeds": 100, "quantiles": [0.05], "road": {"class": "average", "seed": 1}}"#)
            .unwrap(),
        &ctx,
    )
    .unwrap();
    let answer = decision::run_accident_probability(&mc, &Cancel::new()).unwrap();
    assert!(answer.quantiles[0].accident_speed_kmh.is_some());
    let mut group = c.benchmark_group("decision_slow");
    group.sample_size(10);
    group.bench_function("e_monte_carlo_100_seeds_average_road_20ms_quantile", |b| {
        b.iter(|| black_box(decision::run_accident_probability(&mc, &Cancel::new()).unwrap()))
    });
    group.finish();

    let table = decision::plan_speed_limits(&parse(TABLE.as_bytes()).unwrap(), &ctx).unwrap();
    let answer = decision::run_speed_limits(&table, &Cancel::new()).unwrap();
    assert_eq!((answer.table.len(), answer.table[0].limits.len()), (9, 5));
    c.bench_function("f_restriction_table_5_classes_9_bands_smooth_solver", |b| {
        b.iter(|| black_box(decision::run_speed_limits(&table, &Cancel::new()).unwrap()))
    });

    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    c.bench_function("g_restriction_table_http_cold_cache", |b| {
        b.iter(|| {
            let router = app(AppState::new(Config::default()));
            let (hit, _) = post(&router, &rt, "/speed-limits", TABLE);
            assert!(!hit);
        })
    });
    // One router, as the service holds it.
    let router = app(AppState::new(Config::default()));
    post(&router, &rt, "/speed-limits", TABLE);
    c.bench_function("h_restriction_table_http_warm_cache", |b| {
        b.iter(|| {
            let (hit, len) = post(&router, &rt, "/speed-limits", TABLE);
            assert!(hit);
            black_box(len)
        })
    });
}

fn bench_render(c: &mut Criterion) {
    let ctx = Context::default();
    let sweep = ops::run_sweep(
        &ops::plan_sweep(
            &parse(
                br#"{"gust_speeds_ms": [10, 12.5, 15, 17.5, 20, 22.5, 25], "suspension_scales": [100, 10, 2, 1, 0.5]}"#,
            )
            .unwrap(),
            &ctx,
        )
        .unwrap(),
        &Cancel::new(),
    )
    .unwrap();
    assert_eq!(sweep.rows.len(), 35);
    c.bench_function("i_render_sweep_35_rows_svg", |b| {
        b.iter(|| black_box(render::sweep_svg(&sweep).unwrap()))
    });
    c.bench_function("i_render_sweep_35_rows_csv", |b| {
        b.iter(|| black_box(render::sweep_csv(&sweep)))
    });
    let sim = ops::run_simulate(
        &ops::plan_simulate(
            &parse(br#"{"vehicle_speed_kmh": 80, "gust_speed_ms": 20}"#).unwrap(),
            &ctx,
        )
        .unwrap(),
        &Cancel::new(),
    )
    .unwrap();
    assert_eq!(sim.time_s.len(), 101);
    c.bench_function("j_render_simulation_101_samples_svg", |b| {
        b.iter(|| black_box(render::simulate_svg(&sim).unwrap()))
    });
}

criterion_group!(benches, bench, bench_render);
criterion_main!(benches);
