//! Request bodies, shared by the command line and the HTTP service.
//!
//! Field names are snake_case with the unit in the name. Every block is optional and every
//! field in it has the model's default (docs/model.md); unknown fields are refused.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::model::road::RoadClass;

mod blocks;
mod bodies;
mod schema;

pub use blocks::*;
pub use bodies::*;
pub use schema::*;

/// A road-roughness class as requests name it: one of the model's classes ([`RoadClass`], by
/// [`RoadClass::name`]: `none`, `very_good`, …, `iso_h`), or `custom`, whose Ar
/// `road.roughness_coefficient_m3` gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RoadClassName {
    /// A class of the model (`none`, the smooth road, by default).
    Class(RoadClass),
    /// `road.roughness_coefficient_m3` gives Ar.
    Custom,
}

impl RoadClassName {
    /// Every name a request may give, the model's classes first.
    pub const NAMES: [&'static str; RoadClass::ALL.len() + 1] = {
        let mut names = ["custom"; RoadClass::ALL.len() + 1];
        let mut i = 0;
        while i < RoadClass::ALL.len() {
            names[i] = RoadClass::ALL[i].name();
            i += 1;
        }
        names
    };

    /// The smooth road, the default class.
    pub const NONE: RoadClassName = RoadClassName::Class(RoadClass::None);

    /// The name as written in requests.
    pub fn name(self) -> &'static str {
        match self {
            RoadClassName::Class(class) => class.name(),
            RoadClassName::Custom => "custom",
        }
    }

    /// The model's class; `None` for `custom`.
    pub fn class(self) -> Option<RoadClass> {
        match self {
            RoadClassName::Class(class) => Some(class),
            RoadClassName::Custom => None,
        }
    }
}

impl Serialize for RoadClassName {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for RoadClassName {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        if name == "custom" {
            return Ok(RoadClassName::Custom);
        }
        RoadClass::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .map(RoadClassName::Class)
            .ok_or_else(|| serde::de::Error::unknown_variant(&name, &Self::NAMES))
    }
}

impl utoipa::PartialSchema for RoadClassName {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{ObjectBuilder, Type};
        ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(Self::NAMES))
            .description(Some("Road-roughness class names accepted in requests."))
            .into()
    }
}

impl ToSchema for RoadClassName {}

/// Where the model blocks' fields sit in a request, as errors name them: a prefix per block
/// that is not at its own place. A request's own blocks are [`BlockPaths::OWN`]; an advisory's
/// vehicle class `i` is `vehicle_classes[i].`, and its gust fields sit at its root as `gust_…`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockPaths<'a> {
    /// The prefix of the vehicle block's fields (`vehicle.`).
    pub vehicle: &'a str,
    /// The prefix of the gust block's fields (`gust.`).
    pub gust: &'a str,
}

impl BlockPaths<'static> {
    /// Every block at its own place: `vehicle.preset`, `gust.direction_deg`.
    pub const OWN: Self = BlockPaths {
        vehicle: "vehicle.",
        gust: "gust.",
    };
}

/// The blocks every model needs, borrowed from a request, resolved together by
/// [`super::resolve::ModelSetup::resolve`].
#[derive(Debug, Clone, Copy)]
pub struct ModelBlocks<'a> {
    /// Where the blocks' fields sit in the request, as errors name them.
    pub paths: BlockPaths<'a>,
    pub vehicle: &'a VehicleBlock,
    pub road: &'a RoadBlock,
    pub aero: &'a AeroBlock,
    pub gust: &'a GustBlock,
    pub criteria: &'a CriteriaBlock,
    pub solver: &'a SolverBlock,
}

/// Blocks arrive as JSON objects only: serde's derive would also read a struct from an array
/// of its fields in order (`"output": [null, null]`), which the schema does not allow.
mod object {
    use std::marker::PhantomData;

    use serde::de::value::MapAccessDeserializer;
    use serde::de::{Deserialize, Deserializer, MapAccess, Visitor};

    pub fn block<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
        struct Object<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for Object<T> {
            type Value = T;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
                T::deserialize(MapAccessDeserializer::new(map))
            }
        }
        d.deserialize_map(Object(PhantomData))
    }
}

/// Whole numbers that also arrive as floats with no fractional part (JSON Schema counts `1.0`
/// as an integer, and so do JavaScript clients).
mod whole {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer};

    fn whole<E: Error>(n: serde_json::Number, max: u64) -> Result<u64, E> {
        n.as_u64()
            // 2^64 itself would saturate to u64::MAX: refuse it and everything above.
            .or_else(|| {
                n.as_f64()
                    .filter(|f| f.fract() == 0.0 && *f >= 0.0 && *f < 18_446_744_073_709_551_616.0)
                    .map(|f| f as u64)
            })
            .filter(|v| *v <= max)
            .ok_or_else(|| E::custom(format!("{n} is not a whole number from 0 to {max}")))
    }

    pub fn opt_u64<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
        Option::<serde_json::Number>::deserialize(d)?
            .map(|n| whole(n, u64::MAX))
            .transpose()
    }

    pub fn opt_usize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
        Option::<serde_json::Number>::deserialize(d)?
            .map(|n| whole(n, usize::MAX as u64).map(|v| v as usize))
            .transpose()
    }
}
