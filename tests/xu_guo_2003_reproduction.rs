//! Every acceptance target of docs/model.md §9, asserted against the figures copied into
//! `tests/data/xu_guo_2003_reference.json` (the paper's Table 3 and the reference
//! implementation's rows), with the tolerances the specification states.

use gustlimit::model::accident::{AccidentType, Criteria, SearchMethod, SpeedGrid, accident_speed};
use gustlimit::model::aero::{Aero, Convention};
use gustlimit::model::integrator::WilsonSettings;
use gustlimit::model::simulate::{DEFAULT_RUN_IN_M, Model, Recording, Simulation};
use gustlimit::model::vehicle::{Axle, Corner, Motion, TruckBuilder, TruckDof, natural_frequencies};
use serde_json::Value;

fn reference() -> Value {
    serde_json::from_str(include_str!("data/xu_guo_2003_reference.json")).expect("reference data parses")
}

fn model(convention: Convention, scale: f64) -> Model {
    let vehicle = TruckBuilder::new().suspension_scale(scale).build().unwrap();
    let aero = Aero {
        convention,
        ..Aero::default()
    };
    Model::new(
        &vehicle,
        aero,
        None,
        Criteria::default(),
        WilsonSettings::default(),
        DEFAULT_RUN_IN_M,
    )
    .unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

#[test]
fn static_tyre_loads_are_exact() {
    let r = reference();
    let m = model(Convention::Physical, 1.0);
    let front = f(&r["static_tyre_loads_kn"]["front"]);
    let rear = f(&r["static_tyre_loads_kn"]["rear"]);
    let loads: Vec<f64> = m.system().contacts.iter().map(|c| c.static_load_n / 1000.0).collect();
    // Tyres 1, 3 front; 2, 4 rear. The reference prints five significant figures.
    for (i, load) in loads.iter().enumerate() {
        let expected = if i % 2 == 0 { front } else { rear };
        assert!(
            (load - expected).abs() < 1e-4,
            "tyre {}: {load} kN, expected {expected}",
            i + 1
        );
    }
}

#[test]
fn natural_frequencies_of_systems_1_to_5_within_a_hundredth_of_a_hertz() {
    let r = &reference()["natural_frequencies_hz"];
    let scales = r["suspension_scales"].as_array().unwrap();
    for (j, scale) in scales.iter().enumerate() {
        let system = TruckBuilder::new()
            .suspension_scale(f(scale))
            .build()
            .unwrap()
            .assemble()
            .unwrap();
        let nf = natural_frequencies(&system).unwrap();
        let lateral = f(&r["lateral_tyres_held"][j]);
        let vertical = f(&r["vertical"][j]);
        assert!(
            (nf.first_lateral_hz - lateral).abs() <= 0.01 + 1e-9,
            "scale {scale}: lateral {} vs {lateral}",
            nf.first_lateral_hz
        );
        assert!(
            (nf.first_vertical_hz - vertical).abs() <= 0.01 + 1e-9,
            "scale {scale}: vertical {} vs {vertical}",
            nf.first_vertical_hz
        );
    }
}

fn end_value(sim: &Simulation, dof: TruckDof) -> f64 {
    let h = sim.histories.dof(dof.dof()).unwrap_or_else(|| panic!("no DOF {dof:?}"));
    *h.last().unwrap()
}

fn check_time_history(convention: Convention, key: &str) {
    let r = &reference()["time_history_40kmh_20ms_normal_smooth_end_of_window"];
    let tol_disp = f(&r["tolerance"]["displacements_rel"]);
    let tol_force = f(&r["tolerance"]["contact_forces_rel"]);
    let want = &r[key];
    let sim = model(convention, 1.0)
        .simulate(40.0, 20.0, Recording::default())
        .unwrap();
    assert!(
        (sim.histories.time_s.last().unwrap() - 0.5).abs() < 1e-12,
        "the window ends 0.5 s after entry"
    );
    let close = |got: f64, want: f64, tol: f64, what: &str| {
        assert!(
            ((got - want) / want).abs() <= tol,
            "{key} {what}: {got} vs {want} (±{}%)",
            tol * 100.0
        );
    };
    close(
        end_value(&sim, TruckDof::Body(Motion::Sway)),
        f(&want["yv_m"]),
        tol_disp,
        "Yv",
    );
    close(
        end_value(&sim, TruckDof::AxleSway(Axle::Front)),
        f(&want["ys_front_m"]),
        tol_disp,
        "Ys front",
    );
    close(
        end_value(&sim, TruckDof::TyreSway(Corner::One)),
        f(&want["yc1_m"]),
        tol_disp,
        "Yc1",
    );
    close(
        end_value(&sim, TruckDof::Body(Motion::Yaw)),
        f(&want["yaw_rad"]),
        tol_disp,
        "yaw",
    );
    close(
        end_value(&sim, TruckDof::Body(Motion::Roll)),
        f(&want["roll_rad"]),
        tol_disp,
        "roll",
    );
    close(
        sim.summary.peak_abs_zv_m,
        f(&want["peak_abs_zv_m"]),
        tol_disp,
        "peak |Zv|",
    );
    for i in 0..4 {
        close(
            sim.summary.min_contact_force_kn[i],
            f(&want["min_contact_force_kn"][i]),
            tol_force,
            &format!("min Fv{}", i + 1),
        );
    }
}

#[test]
fn time_history_at_40_kmh_and_20_ms_physical() {
    check_time_history(Convention::Physical, "physical");
}

#[test]
fn time_history_at_40_kmh_and_20_ms_xu_guo_2003() {
    check_time_history(Convention::XuGuo2003, "xu-guo-2003");
}

fn accident_type(name: &str) -> AccidentType {
    match name {
        "overturning" => AccidentType::Overturning,
        "sideslip" => AccidentType::Sideslip,
        "rotation" => AccidentType::Rotation,
        other => panic!("unknown accident type {other}"),
    }
}

fn check_table3(convention: Convention, key: &str) {
    let r = &reference()["accident_speed_smooth_road"];
    let tolerance = f(&r["tolerance_kmh"]);
    let gusts: Vec<f64> = r["gust_speeds_ms"].as_array().unwrap().iter().map(f).collect();
    for (scale_key, scale) in [("100", 100.0), ("1", 1.0)] {
        let m = model(convention, scale);
        let rows = r["reference"][key][scale_key].as_array().unwrap();
        for (gust, row) in gusts.iter().zip(rows) {
            let (speed, kind) = (f(&row[0]), accident_type(row[1].as_str().unwrap()));
            for method in [SearchMethod::Climb, SearchMethod::Auto] {
                let a = accident_speed(&m, *gust, &SpeedGrid::default(), method).unwrap();
                let got = a
                    .accident_speed_kmh
                    .unwrap_or_else(|| panic!("{key} {scale}× {gust} m/s: no accident"));
                assert!(
                    (got - speed).abs() <= tolerance + 1e-9,
                    "{key} {scale}× {gust} m/s ({method:?}): {got} km/h vs reference {speed} km/h"
                );
                assert_eq!(
                    a.accident_type,
                    Some(kind),
                    "{key} {scale}× {gust} m/s ({method:?}): accident type"
                );
            }
        }
    }
}

#[test]
fn table3_reference_rows_physical() {
    check_table3(Convention::Physical, "physical");
}

#[test]
fn table3_reference_rows_xu_guo_2003() {
    check_table3(Convention::XuGuo2003, "xu-guo-2003");
}

#[test]
fn the_accident_speed_table_of_docs_model_md_is_the_tests_data() {
    // docs/model.md §9 shows the table these tests assert against: its rows are read back and
    // compared with the data file, so the document cannot drift from it.
    let doc = include_str!("../docs/model.md");
    let data = &reference()["accident_speed_smooth_road"];
    let code = |kind: &str| match kind {
        "overturning" => "o",
        "sideslip" => "s",
        "rotation" => "r",
        other => panic!("accident type {other}"),
    };
    let rows = [
        ("paper, Table 3", "100×", &data["paper_table3"]["100"]),
        ("paper, Table 3", "normal", &data["paper_table3"]["1"]),
        ("independent, `physical`", "100×", &data["reference"]["physical"]["100"]),
        ("independent, `physical`", "normal", &data["reference"]["physical"]["1"]),
        (
            "independent, `xu-guo-2003`",
            "100×",
            &data["reference"]["xu-guo-2003"]["100"],
        ),
        (
            "independent, `xu-guo-2003`",
            "normal",
            &data["reference"]["xu-guo-2003"]["1"],
        ),
    ];
    for (source, suspension, points) in rows {
        let expected: Vec<String> = points
            .as_array()
            .unwrap()
            .iter()
            .map(|p| format!("{:.1} {}", p[0].as_f64().unwrap(), code(p[1].as_str().unwrap())))
            .collect();
        let line = format!("| {source} | {suspension} | {} |", expected.join(" | "));
        assert!(doc.contains(&line), "docs/model.md lacks the row {line}");
    }
}
