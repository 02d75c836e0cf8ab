//! A class derived from another by a payload (`payload` in a fleet file, docs/model.md §2): its
//! mass, centre of gravity and inertias against a hand calculation (the two-mass forms, written
//! here apart from the model's), the refusals of a file that cannot be derived, and that the load
//! moves the model the way a load moves a lorry.

use gustlimit::api::fleet::Fleet;
use gustlimit::model::accident::{Criteria, OverturningRule};
use gustlimit::model::aero::Aero;
use gustlimit::model::integrator::WilsonSettings;
use gustlimit::model::simulate::{DEFAULT_RUN_IN_M, Model};
use gustlimit::model::vehicle::TruckBuilder;

const BASE: (&str, &str) = (
    "xu-guo-truck.toml",
    include_str!("../config/vehicles/xu-guo-truck.toml"),
);

/// 5 t at 2.5 m, with inertias of its own.
const LADEN: &str = r#"
name = "laden"
description = "the paper's truck with 5 t aboard"
source = "this test"
top_speed_kmh = 90.0

[payload]
from = "xu-guo-truck"
mass_kg = 5000.0
cg_height_m = 2.5
roll_inertia_kgm2 = 2000.0
pitch_inertia_kgm2 = 30000.0
yaw_inertia_kgm2 = 40000.0
"#;

fn fleet(derived: &str) -> Result<Fleet, gustlimit::api::fleet::FleetError> {
    Fleet::from_files([
        (BASE.0.to_string(), BASE.1.to_string()),
        ("derived.toml".to_string(), derived.to_string()),
    ])
}

#[test]
fn a_payload_moves_the_mass_the_centre_of_gravity_and_the_inertias_as_by_hand() {
    let f = fleet(LADEN).unwrap();
    let empty = f.get("xu-guo-truck").unwrap().parameters;
    let laden = f.get("laden").unwrap().parameters;
    // By hand: the body (4,480 kg at hv = 1.5 m) and 5,000 kg at 2.5 m.
    let (m1, h1, m2, h2) = (4480.0, 1.5, 5000.0, 2.5);
    let h = (m1 * h1 + m2 * h2) / (m1 + m2);
    // The two point masses about their common centre: m1·m2/(m1 + m2)·(h2 − h1)².
    let pair = m1 * m2 / (m1 + m2) * (h2 - h1) * (h2 - h1);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
    assert!(close(laden.body_mass_kg, 9480.0));
    assert!(close(laden.cg_height(), h), "{} vs {h}", laden.cg_height());
    assert!(close(laden.body_roll_inertia_kgm2, 1349.0 + pair + 2000.0));
    assert!(close(laden.body_pitch_inertia_kgm2, 5516.0 + pair + 30000.0));
    assert!(close(laden.body_yaw_inertia_kgm2, 100_000.0 + 40000.0));
    // The lateral suspension stays on the chassis: 0.8 m below the old centre, so h − 1.5 more
    // below the new one.
    assert!(close(laden.lateral_suspension_below_cg_m, 0.8 + (h - 1.5)));
    // Unchanged: the aerodynamic reference, the axles, the springs and tyres.
    for (a, b) in [
        (laden.reference_area_m2, empty.reference_area_m2),
        (laden.reference_height_m, empty.reference_height_m),
        (laden.front_axle_to_cg_m, empty.front_axle_to_cg_m),
        (
            laden.upper_vertical_stiffness_n_per_m,
            empty.upper_vertical_stiffness_n_per_m,
        ),
        (
            laden.tyre_vertical_stiffness_n_per_m,
            empty.tyre_vertical_stiffness_n_per_m,
        ),
    ] {
        assert_eq!(a, b);
    }
    assert_eq!(f.get("laden").unwrap().payload.as_ref().unwrap().from, "xu-guo-truck");
}

#[test]
fn a_payload_file_that_cannot_be_derived_is_refused_naming_the_key() {
    for (text, says) in [
        (
            LADEN.replace("from = \"xu-guo-truck\"", "from = \"no-such\""),
            "payload.from",
        ),
        (LADEN.replace("mass_kg = 5000.0", "mass_kg = -1.0"), "payload.mass_kg"),
        (
            LADEN.replace("cg_height_m = 2.5", "cg_height_m = 0.0"),
            "payload.cg_height_m",
        ),
        (
            LADEN.replace("yaw_inertia_kgm2 = 40000.0", "yaw_inertia_kgm2 = -5.0"),
            "payload.yaw_inertia_kgm2",
        ),
        (
            format!("{LADEN}\n{}", &BASE.1[BASE.1.find("[parameters]").unwrap()..]),
            "not both",
        ),
        (LADEN.replace("[payload]", "[nothing]"), "unknown field"),
        (
            LADEN.replace("mass_kg = 5000.0", "mass_kg = 5000.0\nmass_lb = 11000.0"),
            "unknown field",
        ),
    ] {
        let e = fleet(&text).unwrap_err();
        assert!(e.message.contains(says), "{says}: {e}");
        assert_eq!(e.file, "derived.toml");
    }
    // A payload on a derived class: no chains.
    let chained = LADEN
        .replace("name = \"laden\"", "name = \"twice\"")
        .replace("from = \"xu-guo-truck\"", "from = \"laden\"");
    let e = Fleet::from_files([
        (BASE.0.to_string(), BASE.1.to_string()),
        ("laden.toml".to_string(), LADEN.to_string()),
        ("twice.toml".to_string(), chained),
    ])
    .unwrap_err();
    assert!(e.message.contains("payload.from"), "{e}");
}

/// The lowest cross-wind gust (m/s, to 0.05) with an accident of the class at `speed_kmh`,
/// overturning judged by the windward side; by bisection on the model run directly.
fn critical_gust_ms(parameters: gustlimit::model::vehicle::TruckParameters, speed_kmh: f64) -> f64 {
    let criteria = Criteria {
        overturning: OverturningRule::WindwardSide,
        ..Criteria::default()
    };
    let vehicle = TruckBuilder::new().parameters(parameters).build().unwrap();
    let model = Model::new(
        &vehicle,
        Aero::default(),
        None,
        criteria,
        WilsonSettings::default(),
        DEFAULT_RUN_IN_M,
    )
    .unwrap();
    let (mut lo, mut hi) = (0.0, 60.0);
    while hi - lo > 0.05 {
        let mid = (lo + hi) / 2.0;
        let accident = model.outcome(speed_kmh, mid).unwrap().accident_type;
        if accident.is_some() { hi = mid } else { lo = mid }
    }
    hi
}

#[test]
fn a_payload_steadies_the_lorry() {
    let f = fleet(LADEN).unwrap();
    let empty = f.get("xu-guo-truck").unwrap().parameters;
    let laden = f.get("laden").unwrap().parameters;
    let g = [empty, laden].map(|p| critical_gust_ms(p, 90.0));
    println!(
        "critical cross-wind gust at 90 km/h: empty {}, 5 t aboard at 2.5 m {}",
        g[0], g[1]
    );
    // More weight on the same tyres and track: it takes a stronger gust to overturn or push it
    // aside (the wind's loads do not grow with the load).
    assert!(g[1] > g[0] + 2.0, "{g:?}");
}
