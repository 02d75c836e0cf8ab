//! Vehicle presets and their parameters, with units and allowed ranges.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::FieldError;
use crate::model::vehicle::TruckParameters;

/// The paper's truck (Xu & Guo 2003, Table 1).
pub const PRESET_XU_GUO_TRUCK: &str = "xu-guo-truck";

/// The names of all presets.
pub fn preset_names() -> Vec<&'static str> {
    vec![PRESET_XU_GUO_TRUCK]
}

/// A preset's parameters.
pub fn preset(name: &str) -> Option<TruckParameters> {
    (name == PRESET_XU_GUO_TRUCK).then(TruckParameters::default)
}

/// One parameter of a vehicle: its unit, meaning and allowed range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ParameterInfo {
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub description: String,
    pub min: f64,
    pub max: f64,
}

/// (name, unit, description, min, max) of every truck parameter; the names are the fields of
/// [`TruckParameters`].
const RANGES: &[(&str, &str, &str, f64, f64)] = &[
    ("full_length_m", "m", "full length L (reported only)", 1.0, 50.0),
    ("body_mass_kg", "kg", "body mass Mv", 100.0, 100_000.0),
    ("body_pitch_inertia_kgm2", "kg·m²", "body pitch inertia Jyv", 10.0, 1e7),
    ("body_roll_inertia_kgm2", "kg·m²", "body roll inertia Jxv", 10.0, 1e7),
    ("body_yaw_inertia_kgm2", "kg·m²", "body yaw inertia Jzv", 10.0, 1e8),
    (
        "front_axle_body_mass_kg",
        "kg",
        "front axle-body mass Ms1 = Ms3 (each side)",
        1.0,
        10_000.0,
    ),
    (
        "rear_axle_body_mass_kg",
        "kg",
        "rear axle-body mass Ms2 = Ms4 (each side)",
        1.0,
        10_000.0,
    ),
    (
        "tyre_mass_kg",
        "kg",
        "tyre mass Mc (the paper's are massless)",
        0.0,
        1_000.0,
    ),
    (
        "upper_vertical_stiffness_n_per_m",
        "N/m",
        "upper vertical spring Kuz",
        1e2,
        1e9,
    ),
    (
        "upper_lateral_stiffness_n_per_m",
        "N/m",
        "upper lateral spring Kuy",
        1e2,
        1e9,
    ),
    (
        "upper_damping_front_ns_per_m",
        "N·s/m",
        "upper vertical and lateral damper, front",
        0.0,
        1e8,
    ),
    (
        "upper_damping_rear_ns_per_m",
        "N·s/m",
        "upper vertical and lateral damper, rear",
        0.0,
        1e8,
    ),
    (
        "tyre_vertical_stiffness_n_per_m",
        "N/m",
        "tyre vertical spring Klz",
        1e2,
        1e9,
    ),
    (
        "tyre_lateral_stiffness_n_per_m",
        "N/m",
        "tyre lateral spring Kly",
        1e2,
        1e9,
    ),
    (
        "tyre_damping_ns_per_m",
        "N·s/m",
        "tyre vertical and lateral damper Clz = Cly",
        1.0,
        1e8,
    ),
    ("reference_area_m2", "m²", "aerodynamic reference area Af", 0.1, 200.0),
    ("reference_height_m", "m", "aerodynamic reference height hv", 0.1, 10.0),
    (
        "front_axle_to_cg_m",
        "m",
        "L1, front axle ahead of the centre of gravity",
        0.1,
        30.0,
    ),
    (
        "rear_axle_to_cg_m",
        "m",
        "L2, rear axle behind the centre of gravity",
        0.1,
        30.0,
    ),
    ("half_track_m", "m", "b1, half the track", 0.1, 5.0),
    (
        "lateral_suspension_below_cg_m",
        "m",
        "h1, lateral suspension below the centre of gravity",
        -5.0,
        5.0,
    ),
    (
        "sideslip_coefficient",
        "1",
        "tyre sideslip coefficient m (SPEC §4)",
        0.01,
        10.0,
    ),
    ("gravity_ms2", "m/s²", "gravitational acceleration g", 1.0, 30.0),
];

/// (name, unit, description, min, max) of every truck parameter.
pub fn parameter_ranges() -> &'static [(&'static str, &'static str, &'static str, f64, f64)] {
    RANGES
}

/// The parameters of a preset with units and ranges, in Table 1 order.
pub fn parameter_info(p: &TruckParameters) -> Vec<ParameterInfo> {
    let values = serde_json::to_value(p).unwrap_or_default();
    RANGES
        .iter()
        .map(|&(name, unit, description, min, max)| ParameterInfo {
            name: name.into(),
            value: values[name].as_f64().unwrap_or(f64::NAN),
            unit: unit.into(),
            description: description.into(),
            min,
            max,
        })
        .collect()
}

/// Applies overrides by name, checking each against its range.
pub fn apply_overrides(
    base: TruckParameters,
    overrides: Option<&BTreeMap<String, f64>>,
) -> Result<TruckParameters, FieldError> {
    let Some(overrides) = overrides else {
        return Ok(base);
    };
    let mut values =
        serde_json::to_value(base).map_err(|e| FieldError::new("vehicle.parameters", e.to_string(), None))?;
    for (name, &value) in overrides {
        let field = format!("vehicle.parameters.{name}");
        let Some(&(_, unit, _, min, max)) = RANGES.iter().find(|r| r.0 == name) else {
            return Err(FieldError::new(
                field,
                "unknown parameter",
                Some(RANGES.iter().map(|r| r.0).collect::<Vec<_>>().join(", ")),
            ));
        };
        super::setup::within(&field, value, min, max, unit)?;
        values[name.as_str()] = serde_json::json!(value);
    }
    serde_json::from_value(values).map_err(|e| FieldError::new("vehicle.parameters", e.to_string(), None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_has_a_range_and_its_default_lies_inside() {
        let info = parameter_info(&TruckParameters::default());
        let fields = serde_json::to_value(TruckParameters::default()).unwrap();
        assert_eq!(info.len(), fields.as_object().unwrap().len());
        for p in info {
            assert!(p.value >= p.min && p.value <= p.max, "{}", p.name);
        }
    }

    #[test]
    fn overrides_apply_by_name_and_unknown_names_are_refused() {
        let mut o = BTreeMap::new();
        o.insert("body_mass_kg".to_string(), 5000.0);
        assert_eq!(
            apply_overrides(TruckParameters::default(), Some(&o))
                .unwrap()
                .body_mass_kg,
            5000.0
        );
        o.insert("wheel_colour".to_string(), 1.0);
        let e = apply_overrides(TruckParameters::default(), Some(&o)).unwrap_err();
        assert_eq!(e.field, "vehicle.parameters.wheel_colour");
        let mut o = BTreeMap::new();
        o.insert("half_track_m".to_string(), -1.0);
        assert_eq!(
            apply_overrides(TruckParameters::default(), Some(&o))
                .unwrap_err()
                .allowed
                .as_deref(),
            Some("[0.1, 5] m")
        );
    }
}
