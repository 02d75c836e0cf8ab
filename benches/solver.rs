//! The solver's speed targets (issue: the solver core), measured with criterion.
//!
//! (a) one simulation at 40 km/h, 20 m/s, normal suspension, `average` road, seed 1, with its
//!     50 m run-in (1,000 steps), the road profile already generated;
//! (b) road-profile generation for one seed (16384 points);
//! (c) one accident-speed search, 20 m/s, normal suspension, smooth road, from the request;
//! (d) the whole accident-speed table of docs/model.md §9: five suspensions × two conventions × seven
//!     gusts (70 searches, smooth road), in parallel on all cores.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gustlimit::api::Context;
use gustlimit::api::error::parse;
use gustlimit::api::ops;
use gustlimit::model::road::{RoadClass, RoadSpec, generate};
use gustlimit::model::simulate::{Cancel, Recording};

fn bench(c: &mut Criterion) {
    let limits = Context::default();

    let plan = ops::plan_simulate(
        &parse(br#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "road": {"class": "average", "seed": 1}}"#).unwrap(),
        &limits,
    )
    .unwrap();
    let model = plan.setup.build().unwrap();
    assert_eq!(
        model.simulate(40.0, 20.0, Recording::default()).unwrap().summary.steps,
        1000
    );
    c.bench_function("a_simulation_40kmh_20ms_average_road_1000_steps", |b| {
        b.iter(|| black_box(model.simulate(black_box(40.0), 20.0, Recording::default()).unwrap()))
    });

    let spec = RoadSpec {
        roughness_coefficient_m3: RoadClass::Average.roughness_coefficient_m3(),
        seed: 1,
        ..RoadSpec::default()
    };
    c.bench_function("b_road_profile_16384_points", |b| {
        b.iter(|| black_box(generate(black_box(&spec)).unwrap()))
    });

    let search = ops::plan_accident_speed(&parse(br#"{"gust_speed_ms": 20}"#).unwrap(), &limits).unwrap();
    c.bench_function("c_accident_speed_search_20ms_smooth", |b| {
        b.iter(|| black_box(ops::run_accident_speed(black_box(&search), &Cancel::new()).unwrap()))
    });

    let tables: Vec<ops::SweepPlan> = ["physical", "xu-guo-2003"]
        .iter()
        .map(|conv| {
            let body = format!(
                r#"{{"gust_speeds_ms": [10, 12.5, 15, 17.5, 20, 22.5, 25], "suspension_scales": [100, 10, 2, 1, 0.5], "aero": {{"convention": "{conv}"}}}}"#
            );
            ops::plan_sweep(&parse(body.as_bytes()).unwrap(), &limits).unwrap()
        })
        .collect();
    let mut group = c.benchmark_group("d_table3");
    group.sample_size(20);
    group.bench_function("70_searches_smooth_road", |b| {
        b.iter(|| {
            for t in &tables {
                black_box(ops::run_sweep(t, &Cancel::new()).unwrap());
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
