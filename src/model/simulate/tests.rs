use super::*;
use crate::model::road::{RoadSpec, generate};
use crate::model::simulate::batch::run_lanes;
use crate::model::vehicle::{TruckBuilder, TruckDof};

fn model(road: Option<Arc<RoadProfile>>) -> Model {
    let v = TruckBuilder::new().build().unwrap();
    Model::new(
        &v,
        Aero::default(),
        road,
        Criteria::default(),
        WilsonSettings::default(),
        DEFAULT_RUN_IN_M,
    )
    .unwrap()
}

#[test]
fn no_wind_and_no_roughness_leaves_the_vehicle_at_rest() {
    let s = model(None).simulate(60.0, 0.0, Recording::default()).unwrap();
    for series in &s.histories.dofs {
        assert!(series.iter().all(|x| *x == 0.0));
    }
    let m = model(None);
    for (i, c) in m.system().contacts.iter().enumerate() {
        assert!(
            s.histories.contact_forces_kn[i]
                .iter()
                .all(|f| (f - c.static_load_n / 1000.0).abs() < 1e-12)
        );
    }
    assert_eq!(s.summary.accident_type, None);
}

#[test]
fn the_two_ends_of_an_axle_share_one_road_input() {
    let road = generate(&RoadSpec {
        roughness_coefficient_m3: 80e-6,
        ..RoadSpec::default()
    })
    .unwrap();
    let m = model(Some(Arc::new(road)));
    // The truck's contacts alternate front and rear along each side.
    assert_eq!(m.road_twin[..4], [0, 1, 0, 1]);
    let start = run::start_heights(&m);
    let profile = m.road.as_ref().unwrap();
    let uv = 60.0 / 3.6;
    for sample in [0, 1, 977, 20_000] {
        let (mut zc, mut rate) = ([0.0; 4], [0.0; 4]);
        run::road_inputs(&m, uv, &start, sample, 0.005, &mut zc, &mut rate);
        for (i, c) in m.system.contacts.iter().enumerate() {
            // Each contact's own height and slope, read directly.
            let x = -m.run_in_m + uv * sample as f64 * 0.005 + c.x_m;
            assert_eq!(zc[i], profile.height_m(x) - profile.height_m(-m.run_in_m + c.x_m));
            assert_eq!(rate[i], profile.slope(x) * uv);
        }
    }
}

#[test]
fn gust_entry_follows_the_run_in() {
    let road = generate(&RoadSpec {
        roughness_coefficient_m3: 20e-6,
        ..RoadSpec::default()
    })
    .unwrap();
    let m = model(Some(Arc::new(road)));
    // 50 m at 40 km/h and Δt = 5 ms: 50 / (11.11 · 0.005) = 900 exactly.
    assert_eq!(m.gust_entry_sample(40.0), 900);
    assert_eq!(m.gust_entry_sample(45.0), 800);
    assert_eq!(model(None).gust_entry_sample(40.0), 0);
    let s = m
        .simulate(
            40.0,
            20.0,
            Recording {
                decimation: 10,
                include_run_in: false,
            },
        )
        .unwrap();
    assert_eq!(s.histories.time_s.first(), Some(&0.0));
    assert!((s.histories.time_s.last().unwrap() - 0.5).abs() < 1e-12);
    assert_eq!(s.summary.steps, 1000);
}

/// The smooth-road truck under the paper's step gust blowing toward `direction_deg`.
fn step_gust_toward_deg(direction_deg: f64) -> Model {
    let gust = Gust {
        direction_rad: direction_deg.to_radians(),
        shape: GustShape::Step,
    };
    model(None).with_gust(gust).unwrap()
}

/// A whole run of `model` at `speed_kmh` in a 20 m/s gust, every sample kept.
fn at_20_ms(model: &Model, speed_kmh: f64) -> Simulation {
    model.simulate(speed_kmh, 20.0, Recording::default()).unwrap()
}

#[test]
fn the_windward_tyres_are_the_ones_the_gust_unloads_from_either_side() {
    use crate::model::vehicle::Corner;
    for direction_deg in [90.0, 270.0] {
        let run = at_20_ms(&step_gust_toward_deg(direction_deg), 60.0);
        let min_kn = &run.summary.min_contact_force_kn;
        let lowest = |windward: bool| {
            Corner::ALL
                .into_iter()
                .filter(|c| c.is_windward(f64::to_radians(direction_deg)) == windward)
                .map(|c| min_kn[c.contact()])
                .fold(f64::INFINITY, f64::min)
        };
        assert!(lowest(true) < lowest(false), "{direction_deg}°: {min_kn:?}");
    }
    assert!(Corner::One.is_windward(90f64.to_radians()) && !Corner::Three.is_windward(90f64.to_radians()));
}

#[test]
fn the_papers_gust_given_explicitly_changes_nothing() {
    let default = at_20_ms(&model(None), 40.0);
    let explicit = at_20_ms(&step_gust_toward_deg(90.0), 40.0);
    for (a, b) in default
        .histories
        .dofs
        .iter()
        .flatten()
        .zip(explicit.histories.dofs.iter().flatten())
    {
        assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-3), "{a} vs {b}");
    }
    assert_eq!(default.summary.accident_type, explicit.summary.accident_type);
}

#[test]
fn a_gust_from_the_other_side_mirrors_the_response() {
    let left = at_20_ms(&model(None), 60.0);
    let right = at_20_ms(&step_gust_toward_deg(270.0), 60.0);
    let h = &left.histories;
    let (l, r) = (h.dofs.len(), right.histories.dofs.len());
    assert_eq!(l, r);
    for dof in TruckDof::all() {
        // Lateral motions, roll and yaw change sign; tyres 1↔3 and 2↔4 swap.
        let (mirror, sign) = dof.mirror();
        let (a, b) = (h.dof(dof.dof()).unwrap(), right.histories.dof(mirror.dof()).unwrap());
        for (a, b) in a.iter().zip(b) {
            assert!((a - sign * b).abs() <= 1e-9 * a.abs().max(1e-6), "{dof:?}: {a} vs {b}");
        }
    }
    let (fl, fr) = (&left.summary.min_contact_force_kn, &right.summary.min_contact_force_kn);
    for (i, k) in [(0, 2), (1, 3), (2, 0), (3, 1)] {
        assert!((fl[i] - fr[k]).abs() < 1e-9, "tyre {} vs {}", i + 1, k + 1);
    }
}

#[test]
fn a_rising_gust_is_gentler_than_the_step() {
    assert!((GustShape::OneMinusCos { rise_s: 0.4 }.factor(0.2) - 0.5).abs() < 1e-15);
    assert_eq!(GustShape::Ramp { rise_s: 0.4 }.factor(0.1), 0.25);
    assert_eq!(GustShape::Ramp { rise_s: 0.4 }.factor(-0.1), 0.0);
    assert_eq!(GustShape::OneMinusCos { rise_s: 0.4 }.factor(1.0), 1.0);
    let step = model(None).simulate(40.0, 20.0, Recording::default()).unwrap().summary;
    for shape in [GustShape::Ramp { rise_s: 0.3 }, GustShape::OneMinusCos { rise_s: 0.3 }] {
        let gust = Gust {
            shape,
            ..Gust::default()
        };
        let rising = model(None)
            .with_gust(gust)
            .unwrap()
            .simulate(40.0, 20.0, Recording::default())
            .unwrap()
            .summary;
        assert!(
            rising.min_contact_force_kn[1] > step.min_contact_force_kn[1] + 0.5,
            "{shape:?}"
        );
        assert!(rising.max_abs_yv_m < step.max_abs_yv_m);
    }
    let bad = Gust {
        shape: GustShape::Ramp { rise_s: 0.0 },
        ..Gust::default()
    };
    assert!(matches!(model(None).with_gust(bad), Err(ModelError::OutOfRange { .. })));
}

#[test]
fn a_cancelled_model_stops_with_a_typed_error() {
    let cancel = Cancel::new();
    let m = model(None).with_cancel(cancel.clone());
    assert!(m.outcome(100.0, 20.0).is_ok());
    cancel.cancel();
    assert_eq!(m.outcome(100.0, 20.0).unwrap_err(), ModelError::Cancelled);
}

#[test]
fn a_run_past_its_step_allowance_stops_and_its_steps_are_counted_from_below() {
    let road = generate(&RoadSpec {
        roughness_coefficient_m3: crate::model::road::RoadClass::Good.roughness_coefficient_m3(),
        ..RoadSpec::default()
    })
    .unwrap();
    let counted = Cancel::new();
    let m = model(Some(Arc::new(road))).with_cancel(counted.clone());
    // A 5 m/s gust at 30 km/h has no accident: the run is its run-in, 50 m at 30 km/h in
    // steps of 5 ms (1,200), then the 100-step window.
    assert!(m.outcome(30.0, 5.0).unwrap().accident_type.is_none());
    let steps = 1_200 + 100;
    let taken = counted.steps_taken();
    assert!(taken <= steps && steps - taken < 64, "{taken} counted of {steps}");
    let held = Cancel::new();
    held.allow_steps(500.0);
    let m = m.with_cancel(held.clone());
    assert_eq!(
        m.outcome(30.0, 5.0).unwrap_err(),
        ModelError::StepAllowanceSpent { allowed_steps: 500.0 }
    );
    assert!(held.steps_taken() <= 500 + 64, "{}", held.steps_taken());
}

/// Every DOF and contact force at every sample of a run, as an observer keeps them.
struct EverySample(Vec<(usize, Vec<f64>, Vec<f64>)>);

impl Observer for EverySample {
    type Output = Vec<(usize, Vec<f64>, Vec<f64>)>;

    fn observe<const W: usize>(&mut self, sample: usize, _: f64, s: &Sample<'_, W>) {
        self.0.push((sample, s.state().u, s.forces_n()));
    }

    fn finish(self) -> Self::Output {
        self.0
    }
}

/// The models of [`a_run_in_a_batch_is_the_run_alone`]: all five suspension systems, each on
/// a smooth and a rough road, in both conventions.
fn batch_test_models() -> Vec<Model> {
    use crate::model::aero::Convention;
    let road = Arc::new(
        generate(&RoadSpec {
            roughness_coefficient_m3: 20e-6,
            ..RoadSpec::default()
        })
        .unwrap(),
    );
    let mut models = Vec::new();
    for (k, scale) in [100.0, 10.0, 2.0, 1.0, 0.5].into_iter().enumerate() {
        let vehicle = TruckBuilder::new().suspension_scale(scale).build().unwrap();
        for (rough, convention) in [(false, Convention::Physical), (true, Convention::XuGuo2003)] {
            let aero = Aero {
                convention: if k % 2 == 0 { convention } else { Convention::Physical },
                ..Aero::default()
            };
            let model = Model::new(
                &vehicle,
                aero,
                rough.then(|| road.clone()),
                Criteria::default(),
                WilsonSettings::default(),
                DEFAULT_RUN_IN_M,
            )
            .unwrap();
            models.push(model);
        }
    }
    models
}

#[test]
fn a_run_in_a_batch_is_the_run_alone() {
    use rand::{Rng, SeedableRng};
    let uniform = |lo: f64, hi: f64, rng: &mut rand_chacha::ChaCha8Rng| {
        lo + (hi - lo) * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    };
    // Random cases over all five suspension systems, smooth and rough roads, both
    // conventions, step and rising gusts from several directions, straight runs and
    // windows branched from trajectories at several speeds: every case run alone (a batch
    // of one) and all of them together in batches of several lanes.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
    let models = batch_test_models();
    let shapes = [
        GustShape::Step,
        GustShape::Ramp { rise_s: 0.2 },
        GustShape::OneMinusCos { rise_s: 0.3 },
    ];
    let mut checked = 0;
    for model in &models {
        let gusts: Vec<Gust> = (0..6)
            .map(|i| Gust {
                direction_rad: uniform(20.0, 160.0, &mut rng).to_radians() * if i % 2 == 0 { 1.0 } else { -1.0 },
                shape: shapes[i % 3],
            })
            .collect();
        let speeds: Vec<f64> = (0..6).map(|_| uniform(30.0, 110.0, &mut rng)).collect();
        let gust_ms: Vec<f64> = (0..6).map(|_| uniform(12.0, 30.0, &mut rng)).collect();
        // Straight runs with histories kept, 6 lanes in one batch.
        let specs: Vec<LaneSpec<'_>> = (0..6)
            .map(|i| {
                let entry = model.gust_entry_sample(speeds[i]) + 37 * i;
                LaneSpec {
                    model,
                    speed_kmh: speeds[i],
                    gust_ms: gust_ms[i],
                    run: RunSpec {
                        gust: &gusts[i],
                        entry: Some(entry),
                        last: entry + model.window_samples(),
                        start: None,
                        stop_at_accident: i % 2 == 0,
                    },
                }
            })
            .collect();
        let mut together: Vec<EverySample> = (0..6).map(|_| EverySample(Vec::new())).collect();
        let summaries = run_lanes::<4, _>(&specs, |lane, n, t, s| together[lane].observe(n, t, s)).unwrap();
        for (i, spec) in specs.iter().enumerate() {
            let mut alone = EverySample(Vec::new());
            let single = run_lanes::<1, _>(std::slice::from_ref(spec), |_, n, t, s| alone.observe(n, t, s)).unwrap();
            assert_eq!(summaries[i], single[0], "case {i}: the summary");
            let (a, b) = (&together[i].0, &alone.0);
            assert_eq!(a.len(), b.len());
            for ((na, ua, fa), (nb, ub, fb)) in a.iter().zip(b) {
                assert_eq!(na, nb);
                for (x, y) in ua.iter().chain(fa).zip(ub.iter().chain(fb)) {
                    assert!(
                        (x - y).abs() <= 1e-12 * x.abs().max(1e-9),
                        "case {i}, sample {na}: {x} vs {y}"
                    );
                }
            }
            checked += 1;
        }
        // Windows branched from one trajectory, as the samplers run them (batches over
        // threads), against each branched alone.
        let speed = speeds[0];
        let n_e = model.gust_entry_sample(speed);
        let entries: Vec<usize> = (0..5).map(|j| n_e + 150 * j).collect();
        let snapshots = model.wind_free_snapshots(speed, &entries).unwrap();
        let windows: Vec<Window<'_>> = snapshots
            .iter()
            .flat_map(|from| {
                gusts.iter().zip(&gust_ms).map(move |(gust, &g)| Window {
                    model,
                    from,
                    speed_kmh: speed,
                    gust_ms: g,
                    gust,
                })
            })
            .collect();
        let batched = run_windows(&windows).unwrap();
        for (w, summary) in windows.iter().zip(&batched) {
            assert_eq!(*summary, model.branch(w.from, speed, w.gust_ms, w.gust).unwrap());
            checked += 1;
        }
    }
    assert_eq!(checked, 10 * (6 + 30));
    // The test sees both outcomes.
    assert!(
        models
            .iter()
            .any(|m| m.outcome(110.0, 30.0).unwrap().accident_type.is_some())
    );
}

#[test]
fn the_first_crossing_decides_the_accident_type() {
    // 20 m/s at 120 km/h overturns the paper's truck well inside the window.
    let s = model(None).outcome(120.0, 20.0).unwrap();
    assert_eq!(s.accident_type, Some(AccidentType::Overturning));
    assert_eq!(s.accident_time_s, s.first_crossing.overturning_s);
    assert!(s.steps < 100, "the search run stops at the accident");
}
