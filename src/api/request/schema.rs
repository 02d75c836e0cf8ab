//! Schemas of list items and free-form maps that the OpenAPI document describes but no
//! Rust type carries.

use utoipa::ToSchema;

/// The schema of a number described by `description`: the items of a list field, whose
/// bounds are stamped from [`crate::api::rules`].
fn number_schema(description: &str) -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, Schema, Type};
    let number = ObjectBuilder::new()
        .schema_type(Type::Number)
        .description(Some(description));
    utoipa::openapi::RefOr::T(Schema::Object(number.build()))
}

/// A gust speed (m/s), for the schema of `gust_speeds_ms`.
#[allow(dead_code)] // a schema for the OpenAPI document only
pub struct GustSpeed;

impl utoipa::PartialSchema for GustSpeed {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        number_schema("Gust speed (m/s)")
    }
}

impl ToSchema for GustSpeed {}

/// A vehicle speed (km/h), for the schema of `vehicle_speeds_kmh`.
#[allow(dead_code)] // a schema for the OpenAPI document only
pub struct VehicleSpeed;

impl utoipa::PartialSchema for VehicleSpeed {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        number_schema("Vehicle speed (km/h)")
    }
}

impl ToSchema for VehicleSpeed {}

/// A share in (0, 1], for the schema of `quantiles`.
#[allow(dead_code)] // a schema for the OpenAPI document only
pub struct Share;

impl utoipa::PartialSchema for Share {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        number_schema("A quantile, in (0, 1]")
    }
}

impl ToSchema for Share {}

/// A gust reading in the request's unit, for the schema of `gust_ladder`.
#[allow(dead_code)] // a schema for the OpenAPI document only
pub struct GustReading;

impl utoipa::PartialSchema for GustReading {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        number_schema("Gust speed in gust_unit")
    }
}

impl ToSchema for GustReading {}

/// A suspension scale, for the schema of `suspension_scales`.
#[allow(dead_code)] // a schema for the OpenAPI document only
pub struct SuspensionScale;

impl utoipa::PartialSchema for SuspensionScale {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        number_schema("Suspension scale (multiplies every spring)")
    }
}

impl ToSchema for SuspensionScale {}

/// Parameter overrides by name, for the schema of `vehicle.parameters`: every name with its
/// unit, meaning and allowed range (the table validation uses) and no other names.
#[allow(dead_code)] // a schema for the OpenAPI document only
pub struct ParameterOverrides;

impl utoipa::PartialSchema for ParameterOverrides {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, Schema, Type};
        let mut object = ObjectBuilder::new()
            .description(Some(
                "Overrides of the preset's parameters by name (SI units); see GET /vehicles.",
            ))
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        for p in crate::api::fleet::PARAMETERS {
            let number = ObjectBuilder::new()
                .schema_type(Type::Number)
                .description(Some(format!("{} ({})", p.description, p.unit)))
                .minimum(Some(p.min))
                .maximum(Some(p.max));
            object = object.property(p.name, number);
        }
        utoipa::openapi::RefOr::T(Schema::Object(object.build()))
    }
}

impl ToSchema for ParameterOverrides {}
