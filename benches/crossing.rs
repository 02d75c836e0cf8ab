//! The rough-road speed targets, measured with criterion.
//!
//! (k) the README's worked example, a restriction table of 9 gust bands, both directions, the
//!     paper's truck on a `good` road at the default 2,000 entries per speed, from a cold cache
//!     through the service (a fresh state and router every iteration), and the solver's work
//!     alone;
//! (l) P(v) on the `good` road at 20 m/s over 40 grid speeds (2.5–100 km/h) with at most 400
//!     entry points per speed (sequential; the default was 400 before it became 2,000);
//! (m) branching against straight runs: 50 gust windows 2 s apart at 60 km/h on one `good` road
//!     (all its 2 km hold), from one wind-free trajectory, and the same 50 as straight runs from rest;
//!     also (l) at 2,000 entries and the 50 windows as one batch;
//! (q) windows per second on one core: 2,000 windows at 60 km/h on 34 `good` roads, 15 m/s,
//!     every window run to its end or its accident (the sequential stop off).

use std::hint::black_box;
use std::sync::Arc;

use axum::body::{Body, to_bytes};
use axum::http::Request;
use criterion::{Criterion, criterion_group, criterion_main};
use gustlimit::api::error::parse;
use gustlimit::api::{Context, decision};
use gustlimit::model::accident::Criteria;
use gustlimit::model::aero::Aero;
use gustlimit::model::crossing::{GustCase, Sampling, estimate_at_speed};
use gustlimit::model::integrator::WilsonSettings;
use gustlimit::model::road::{RoadClass, RoadProfile, RoadSpec, generate};
use gustlimit::model::simulate::{Cancel, DEFAULT_RUN_IN_M, Model, Window, run_windows};
use gustlimit::model::vehicle::TruckBuilder;
use gustlimit::service::config::Config;
use gustlimit::service::{AppState, app};
use tower::ServiceExt;

/// The body of the README's worked example (the request its table is checked against).
fn readme_table_request() -> String {
    let readme = include_str!("../README.md");
    let at = readme
        .find("checked by tests/readme_examples.rs: speed-limits worked example")
        .unwrap();
    let body = &readme[at..];
    let start = body.find("-d '").unwrap() + 4;
    let end = body[start..].find('\'').unwrap() + start;
    body[start..end].to_string()
}

fn bench(c: &mut Criterion) {
    let ctx = Context::default();
    let body = readme_table_request();
    let plan = decision::plan_speed_limits(&parse(body.as_bytes()).unwrap(), &ctx).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let mut group = c.benchmark_group("rough_road");
    group.sample_size(10);
    group.bench_function("k_readme_good_road_table_http_cold_cache", |b| {
        b.iter(|| {
            let router = app(AppState::new(Config::default()));
            rt.block_on(async {
                let request = Request::builder()
                    .method("POST")
                    .uri("/speed-limits")
                    .header("content-type", "application/json")
                    .body(Body::from(body.clone()))
                    .unwrap();
                let response = router.oneshot(request).await.unwrap();
                assert!(response.status().is_success());
                black_box(to_bytes(response.into_body(), usize::MAX).await.unwrap().len())
            })
        })
    });
    group.bench_function("k_readme_good_road_table_solver", |b| {
        b.iter(|| black_box(decision::run_speed_limits(&plan, &Cancel::new()).unwrap()))
    });

    let curve = decision::plan_crossing_probability(
        &parse(br#"{"gust_speed_ms": 20, "road": {"class": "good"}, "speeds": {"min_speed_kmh": 2.5, "step_kmh": 2.5, "count": 40}, "sampling": {"max_entries": 400}}"#)
            .unwrap(),
        &ctx,
    )
    .unwrap();
    assert_eq!(curve.speeds.grid().len(), 40);
    group.bench_function("l_crossing_probability_good_road_20ms_40_speeds_400_entries", |b| {
        b.iter(|| black_box(decision::run_crossing_probability(&curve, &Cancel::new()).unwrap()))
    });

    // (l) again with 2,000 entries per speed, the default.
    let curve_2000 = decision::plan_crossing_probability(
        &parse(br#"{"gust_speed_ms": 20, "road": {"class": "good"}, "speeds": {"min_speed_kmh": 2.5, "step_kmh": 2.5, "count": 40}, "sampling": {"max_entries": 2000}}"#)
            .unwrap(),
        &ctx,
    )
    .unwrap();
    group.bench_function("l_crossing_probability_good_road_20ms_40_speeds_2000_entries", |b| {
        b.iter(|| black_box(decision::run_crossing_probability(&curve_2000, &Cancel::new()).unwrap()))
    });

    let road = generate(&RoadSpec {
        roughness_coefficient_m3: RoadClass::Good.roughness_coefficient_m3(),
        ..RoadSpec::default()
    })
    .unwrap();
    let model = Model::new(
        &TruckBuilder::new().build().unwrap(),
        Aero::default(),
        Some(Arc::new(road)),
        Criteria::default(),
        WilsonSettings::default(),
        DEFAULT_RUN_IN_M,
    )
    .unwrap();
    let speed = 60.0;
    let n_e = model.gust_entry_sample(speed);
    let entries: Vec<usize> = (0..50).map(|j| n_e + j * 400).collect();
    assert!(*entries.last().unwrap() <= model.last_entry_sample(speed));
    group.bench_function("m_50_windows_branched_from_one_trajectory", |b| {
        b.iter(|| {
            let snapshots = model.wind_free_snapshots(speed, &entries).unwrap();
            for s in &snapshots {
                black_box(model.branch(s, speed, 20.0, &model.gust()).unwrap());
            }
        })
    });
    group.bench_function("m_50_windows_batched_from_one_trajectory", |b| {
        b.iter(|| {
            let snapshots = model.wind_free_snapshots(speed, &entries).unwrap();
            let gust = model.gust();
            let windows: Vec<Window<'_>> = snapshots
                .iter()
                .map(|from| Window {
                    model: &model,
                    from,
                    speed_kmh: speed,
                    gust_ms: 20.0,
                    gust: &gust,
                })
                .collect();
            black_box(run_windows(&windows).unwrap())
        })
    });
    group.bench_function("m_50_windows_as_straight_runs", |b| {
        b.iter(|| {
            for &n in &entries {
                black_box(model.outcome_entering_at(speed, 20.0, n).unwrap());
            }
        })
    });
    // (q) Windows per second on one core: 2,000 gust windows at 60 km/h on `good` roads
    // (34 realisations of up to 59 entries 2 s apart, all that each holds), every window run to
    // its end or its accident (sequential stop off), each road's profile already generated.
    let profiles: Vec<Arc<RoadProfile>> = (0..40)
        .map(|seed| {
            Arc::new(
                generate(&RoadSpec {
                    roughness_coefficient_m3: RoadClass::Good.roughness_coefficient_m3(),
                    seed,
                    ..RoadSpec::default()
                })
                .unwrap(),
            )
        })
        .collect();
    let truck = TruckBuilder::new().build().unwrap();
    let on_road = |r: u64| {
        Model::new(
            &truck,
            Aero::default(),
            Some(profiles[r as usize].clone()),
            Criteria::default(),
            WilsonSettings::default(),
            DEFAULT_RUN_IN_M,
        )
    };
    let sampling = Sampling {
        max_entries: 2000,
        entries_per_road: 100,
        sequential: false,
        ..Sampling::default()
    };
    let case = GustCase {
        gust_ms: 15.0,
        gust: model.gust(),
    };
    let one_core = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let check = one_core.install(|| estimate_at_speed(&on_road, 60.0, &[case], &sampling).unwrap());
    assert_eq!((check[0].entries, check[0].roads), (2000, 34));
    group.bench_function("q_2000_windows_60kmh_good_roads_one_core", |b| {
        b.iter(|| one_core.install(|| black_box(estimate_at_speed(&on_road, 60.0, &[case], &sampling).unwrap())))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
