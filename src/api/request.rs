//! Request bodies, shared by the command line and the HTTP service.
//!
//! Field names are snake_case with the unit in the name. Every block is optional and every
//! field in it has the model's default (docs/model.md); unknown fields are refused.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::model::accident::{OverturningRule, SearchMethod};
use crate::model::advisory::{GustUnit, SignUnit};
use crate::model::aero::{CoefficientTable, Convention};
use crate::model::road::RoadClass;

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

/// The vehicle: a preset, its suspension scales, and parameter overrides by name.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleBlock {
    /// Vehicle preset, a fleet class (`GET /vehicles`; the document lists the fleet's names);
    /// `xu-guo-truck` (the paper's truck, Table 1) is the default.
    #[schema(example = "xu-guo-truck")]
    pub preset: Option<String>,
    /// Multiplies every spring stiffness (the paper's systems No. 1–5: 100, 10, 2, 1, 0.5). Default 1.
    #[schema(example = 1.0)]
    pub suspension_scale: Option<f64>,
    /// Multiplies every damping coefficient; defaults to the suspension scale.
    pub damping_scale: Option<f64>,
    /// Overrides of the preset's parameters by name (see `GET /vehicles` for names, units and ranges).
    #[schema(value_type = Option<ParameterOverrides>)]
    pub parameters: Option<BTreeMap<String, f64>>,
}

/// The road: roughness class, seed and profile geometry (docs/model.md §6).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RoadBlock {
    /// Roughness class; `none` (smooth) by default.
    pub class: Option<RoadClassName>,
    /// Roughness coefficient Ar (m³/cycle) in the literal form S(n) = Ar·(n/n0)^−2; only with `class: custom`.
    pub roughness_coefficient_m3: Option<f64>,
    /// Seed of the random phases; 1 by default.
    #[serde(default, deserialize_with = "whole::opt_u64")]
    pub seed: Option<u64>,
    /// Number of profile points N (even); 16384 by default.
    #[serde(default, deserialize_with = "whole::opt_usize")]
    #[schema(multiple_of = 2)]
    pub points: Option<usize>,
    /// Profile length (m); 2048 by default.
    pub length_m: Option<f64>,
    /// Position of the first profile point x0 (m); −60 by default.
    pub start_m: Option<f64>,
    /// Distance driven on the rough road before the gust (m); 50 by default.
    pub run_in_m: Option<f64>,
}

/// Wind loads (docs/model.md §5, §8).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AeroBlock {
    /// Sign convention of the wind loads; `physical` by default.
    pub convention: Option<Convention>,
    /// Air density ρ (kg/m³); 1.225 by default.
    pub air_density_kgm3: Option<f64>,
    /// Coefficient curves in place of Coleman & Baker's formulas: a table over yaw angle.
    pub coefficients: Option<CoefficientRows>,
}

/// Coefficient curves as a table over the yaw angle of the relative wind, interpolated
/// linearly: `n` rows at equally spaced angles from 0° to 90° (row `i` at `90·i/(n − 1)`°), the
/// range the model reads (a wind from behind is read at the mirrored angle, docs/model.md §5), so that
/// any table the schema allows covers every run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CoefficientRows {
    /// The rows, from 0° to 90°.
    pub rows: Vec<CoefficientRow>,
}

/// The coefficients at one yaw angle (signs as Coleman & Baker's: CS, CR and CY for a positive
/// yaw angle; the model takes them odd in the angle, CL and CP even).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CoefficientRow {
    /// Side-force coefficient CS.
    pub side: f64,
    /// Lift coefficient CL.
    pub lift: f64,
    /// Rolling-moment coefficient CR.
    pub roll: f64,
    /// Pitching-moment coefficient CP.
    pub pitch: f64,
    /// Yawing-moment coefficient CY.
    pub yaw: f64,
}

impl CoefficientRows {
    /// The model's table: the rows at their angles.
    pub fn table(&self) -> CoefficientTable {
        let n = self.rows.len();
        let column = |f: fn(&CoefficientRow) -> f64| self.rows.iter().map(f).collect();
        CoefficientTable {
            yaw_angle_deg: (0..n).map(|i| 90.0 * i as f64 / (n - 1).max(1) as f64).collect(),
            side: column(|r| r.side),
            lift: column(|r| r.lift),
            roll: column(|r| r.roll),
            pitch: column(|r| r.pitch),
            yaw: column(|r| r.yaw),
        }
    }
}

/// How the gust arrives: the paper's sharp-edged step across the road by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GustShapeName {
    /// Full at once (the paper's, and conservative).
    #[default]
    Step,
    /// The gust speed rises linearly over `rise_time_s`.
    Ramp,
    /// The gust speed rises as ½(1 − cos(π t/rise_time_s)).
    OneMinusCos,
}

/// The gust's direction and shape.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GustBlock {
    /// The direction the gust blows toward, from the vehicle's heading toward its left: 90 (the
    /// default) is the paper's crosswind, 270 the same from the other side, 0 a tailwind, 180 a
    /// headwind (degrees).
    pub direction_deg: Option<f64>,
    /// `step` (default), `ramp` or `one_minus_cos`.
    pub shape: Option<GustShapeName>,
    /// Rise time of a `ramp` or `one_minus_cos` gust (s); only with those shapes.
    pub rise_time_s: Option<f64>,
}

/// Accident criteria (docs/model.md §1).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CriteriaBlock {
    /// The window after gust entry in which the driver does not react (s); 0.5 by default.
    pub window_s: Option<f64>,
    /// Overturning when a contact force is at or below this (kN); 0 by default.
    pub overturning_kn: Option<f64>,
    /// Which unloaded tyres make an overturning: `any_tyre` (the paper's, the default) or
    /// `windward_side` (every tyre of one side at once: the rigid-body rollover).
    pub overturning: Option<OverturningRule>,
    /// How long (s) the overturning condition must hold without a break to count; 0 (the
    /// paper's) by default, so one sample counts.
    pub min_lift_s: Option<f64>,
    /// Sideslip when |Yv| exceeds this (m); 0.5 by default.
    pub sideslip_m: Option<f64>,
    /// Rotation when |ψv| exceeds this (rad); 0.2 by default.
    pub rotation_rad: Option<f64>,
}

/// The accident-speed search grid and method (docs/model.md §1): the speeds `min_speed_kmh + k·step_kmh`,
/// `k = 0 … count − 1`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SearchBlock {
    /// Lowest grid speed (km/h); 2.5 by default.
    pub min_speed_kmh: Option<f64>,
    /// Grid step (km/h); 2.5 by default.
    pub step_kmh: Option<f64>,
    /// Number of grid speeds; by default as many as reach 200 km/h (80 from 2.5 km/h), at most
    /// `limits.max_grid_points`.
    #[serde(default, deserialize_with = "whole::opt_usize")]
    pub count: Option<usize>,
    /// `climb` (the paper's), `bisect` (smooth roads only) or `auto` (default; returns the climb's answer).
    pub method: Option<SearchMethod>,
}

/// The Wilson-θ integrator (docs/model.md §7).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SolverBlock {
    /// Time step (s); 0.005 by default.
    pub dt_s: Option<f64>,
    /// Wilson θ (≥ 1.37); 1.4 by default.
    pub theta: Option<f64>,
    /// The per-step iteration stops when no contact force changes by more than this (N); 1e-3 by default.
    pub tolerance_n: Option<f64>,
    /// Iteration cap per step; 50 by default.
    #[serde(default, deserialize_with = "whole::opt_usize")]
    pub max_iterations: Option<usize>,
}

/// Which samples a simulation returns.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputBlock {
    /// Keep every n-th sample (the last is always kept); 1 by default.
    #[serde(default, deserialize_with = "whole::opt_usize")]
    pub decimation: Option<usize>,
    /// Also return the run-in before the gust (negative times); false by default.
    pub include_run_in: Option<bool>,
}

/// A request body: its own fields, then its blocks, each optional, defaulted and read from a
/// JSON object only (see [`object::block`]); unknown fields are refused. `+ model` adds the
/// blocks every model needs (vehicle, road, aero, gust, criteria, solver) and their
/// [`ModelBlocks`] accessor.
macro_rules! request {
    (
        $(#[$meta:meta])*
        pub struct $name:ident { $($fields:tt)* }
        blocks { $($(#[$block_meta:meta])* $block:ident: $block_type:ident,)* } + model
    ) => {
        request! {
            $(#[$meta])*
            pub struct $name { $($fields)* }
            blocks {
                $($(#[$block_meta])* $block: $block_type,)*
                vehicle: VehicleBlock,
                road: RoadBlock,
                aero: AeroBlock,
                gust: GustBlock,
                criteria: CriteriaBlock,
                solver: SolverBlock,
            }
        }

        impl $name {
            /// The request's model blocks.
            pub fn model_blocks(&self) -> ModelBlocks<'_> {
                ModelBlocks {
                    vehicle: &self.vehicle,
                    road: &self.road,
                    aero: &self.aero,
                    gust: &self.gust,
                    criteria: &self.criteria,
                    solver: &self.solver,
                }
            }
        }
    };
    (
        $(#[$meta:meta])*
        pub struct $name:ident { $($fields:tt)* }
        blocks { $($(#[$block_meta:meta])* $block:ident: $block_type:ident,)* }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $($fields)*
            $(
                $(#[$block_meta])*
                #[serde(default, deserialize_with = "object::block")]
                pub $block: $block_type,
            )*
        }
    };
}

request! {
    /// One run at one vehicle speed and gust speed: time histories and summary.
    pub struct SimulateRequest {
        /// Vehicle speed Uv (km/h).
        #[schema(example = 40.0)]
        pub vehicle_speed_kmh: f64,
        /// Gust speed Um (m/s), perpendicular to the road.
        #[schema(example = 20.0)]
        pub gust_speed_ms: f64,
    }
    blocks {
        output: OutputBlock,
    } + model
}

request! {
    /// The accident vehicle speed of one gust speed.
    pub struct AccidentSpeedRequest {
        /// Gust speed Um (m/s).
        #[schema(example = 20.0)]
        pub gust_speed_ms: f64,
    }
    blocks {
        search: SearchBlock,
    } + model
}

request! {
    /// Accident speeds over gust speeds × road classes × suspension scales.
    pub struct SweepRequest {
        /// Gust speeds (m/s).
        #[schema(example = json!([10.0, 15.0, 20.0, 25.0]), value_type = Vec<GustSpeed>)]
        pub gust_speeds_ms: Vec<f64>,
        /// Road classes; defaults to `[road.class]`.
        pub road_classes: Option<Vec<RoadClassName>>,
        /// Suspension scales; defaults to `[vehicle.suspension_scale]`. The damping follows each
        /// scale unless `vehicle.damping_scale` fixes it.
        #[schema(value_type = Option<Vec<SuspensionScale>>)]
        pub suspension_scales: Option<Vec<f64>>,
    }
    blocks {
        search: SearchBlock,
    } + model
}

request! {
    /// Monte Carlo over road seeds: the distribution of the accident speed of one gust speed.
    pub struct AccidentProbabilityRequest {
        /// Gust speed Um (m/s).
        #[schema(example = 20.0)]
        pub gust_speed_ms: f64,
        /// Road realisations: seeds `road.seed`, `road.seed + 1`, …; 20 by default. One seed gives
        /// exactly the `/accident-speed` answer for `road.seed`.
        #[serde(default, deserialize_with = "whole::opt_usize")]
        #[schema(example = 100)]
        pub seeds: Option<usize>,
        /// Quantiles of the accident speed to report, each in (0, 1]; `[0.05, 0.5, 0.95]` by default.
        #[schema(value_type = Option<Vec<Share>>)]
        pub quantiles: Option<Vec<f64>>,
        /// Also run every grid speed on every road, to give the probability of an accident *at*
        /// each speed (costly: seeds × grid runs); false by default.
        pub outcomes_at_each_speed: Option<bool>,
    }
    blocks {
        search: SearchBlock,
    } + model
}

/// The gust grid of the characteristic wind curve: `min_ms` to `min_ms + span_ms`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GustGridBlock {
    /// Lowest gust (m/s); 0 by default.
    pub min_ms: Option<f64>,
    /// How far above `min_ms` the grid reaches (m/s); 60 by default (0 to 60 m/s).
    pub span_ms: Option<f64>,
    /// Resolution of the answer (m/s); 0.1 by default.
    pub resolution_ms: Option<f64>,
    /// Step of the first, coarse climb (m/s), refined by bisection; 2 by default.
    pub coarse_step_ms: Option<f64>,
}

request! {
    /// The characteristic wind curve: the lowest gust that causes an accident at each vehicle speed.
    pub struct CharacteristicWindRequest {
        /// Vehicle speeds (km/h); 10, 20, …, 150 by default.
        #[schema(example = json!([20.0, 40.0, 60.0, 80.0, 100.0]), value_type = Option<Vec<VehicleSpeed>>)]
        pub vehicle_speeds_kmh: Option<Vec<f64>>,
    }
    blocks {
        gusts: GustGridBlock,
    } + model
}

/// A vehicle class of an advisory: a fleet class, optionally modified, under a label.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleClassBlock {
    /// The label in the table (1 to 100 characters; two classes may share one); the preset's
    /// name by default (with the suspension scale when set).
    #[schema(example = "high-sided lorry")]
    pub name: Option<String>,
    /// A fleet class (`GET /vehicles`); `xu-guo-truck` by default.
    #[schema(example = "xu-guo-truck")]
    pub preset: Option<String>,
    /// Multiplies every spring stiffness; the class's own by default.
    pub suspension_scale: Option<f64>,
    /// Multiplies every damping coefficient; follows the suspension scale by default.
    pub damping_scale: Option<f64>,
    /// Parameter overrides by name: a full parameter set can be given here.
    #[schema(value_type = Option<ParameterOverrides>)]
    pub parameters: Option<BTreeMap<String, f64>>,
}

/// The margins of a speed-limit advisory.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MarginBlock {
    /// The design gust is the measured gust times this (≥ 1); 1 by default. The design gust
    /// is assessed as it comes out, above 80 m/s too.
    pub gust_factor: Option<f64>,
    /// The limit is at most the binding speed minus this (km/h); 0 by default.
    pub speed_margin_kmh: Option<f64>,
    /// The acceptable accident probability per crossing, p₀: a speed is safe when the upper
    /// bound of the 95 % interval of its P is at most this; 0.01 by default. On a smooth road P
    /// is 0 or 1 and any p₀ gives the accident-speed search's answer.
    pub acceptable_probability: Option<f64>,
}

/// How gust entry points are sampled on rough roads (`model::crossing`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SamplingBlock {
    /// Time between successive gust entry points along one road (s); 2 by default (four
    /// windows: successive windows are independent).
    pub entry_spacing_s: Option<f64>,
    /// The most entry points on one road realisation; 100 by default.
    #[serde(default, deserialize_with = "whole::opt_usize")]
    pub entries_per_road: Option<usize>,
    /// The most entry points at one speed, over roads `road.seed`, `road.seed + 1`, …; 400 by
    /// default (the fewest that can show P ≤ 1 % with no accident is 381).
    #[serde(default, deserialize_with = "whole::opt_usize")]
    pub max_entries: Option<usize>,
    /// Stop sampling a speed once its interval lies wholly above or below the acceptable
    /// probability; true by default.
    pub sequential: Option<bool>,
}

/// The speed grid of a probability curve: `min_speed_kmh + k·step_kmh`, `k = 0 … count − 1`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SpeedGridBlock {
    /// Lowest grid speed (km/h); 2.5 by default.
    pub min_speed_kmh: Option<f64>,
    /// Grid step (km/h); 2.5 by default.
    pub step_kmh: Option<f64>,
    /// Number of grid speeds; by default as many as reach 200 km/h, at most
    /// `limits.max_grid_points`.
    #[serde(default, deserialize_with = "whole::opt_usize")]
    pub count: Option<usize>,
}

request! {
    /// The accident probability per crossing at each grid speed: a lorry crosses at speed v and
    /// the gust strikes at a random point of the road.
    pub struct CrossingProbabilityRequest {
        /// Gust speed Um (m/s).
        #[schema(example = 20.0)]
        pub gust_speed_ms: f64,
        /// The decision threshold p₀ that sequential sampling stops against, and that the answer's
        /// safe speed rests on; 0.01 by default.
        pub acceptable_probability: Option<f64>,
    }
    blocks {
        sampling: SamplingBlock,
        /// The vehicle speeds; 2.5 to 200 km/h in 2.5 km/h by default.
        speeds: SpeedGridBlock,
    } + model
}

/// How limits are posted.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SignageBlock {
    /// Limits are multiples of this, in `unit`; 10 (km/h) or 5 (mph) by default.
    pub step: Option<f64>,
    /// `km/h` (default) or `mph`.
    pub unit: Option<SignUnit>,
    /// The highest limit ever posted, in `unit` (e.g. the road's normal limit); none by default.
    pub max: Option<f64>,
}

request! {
    /// A speed-limit advisory: the limit per vehicle class for the gust now, or the restriction
    /// table of a ladder of gust bands.
    pub struct SpeedLimitsRequest {
        /// The gust speed now, in `gust_unit`. Give this or `gust_ladder`.
        #[schema(example = 20.0)]
        pub gust_speed: Option<f64>,
        /// The tops of the gust bands in `gust_unit`, each once, in any order: the table has one
        /// row per band (previous top, top], ascending, each assessed over every gust in it. Give this or
        /// `gust_speed`.
        #[schema(example = json!([10.0, 15.0, 20.0, 25.0, 30.0]), value_type = Option<Vec<GustReading>>)]
        pub gust_ladder: Option<Vec<f64>>,
        /// `m/s` (default), `km/h`, `mph` or `knots`.
        pub gust_unit: Option<GustUnit>,
        /// The direction the gust blows toward, from the deck's axis (degrees): 90 (default) is
        /// straight across. Traffic in the other direction meets it at this + 180°.
        pub gust_direction_deg: Option<f64>,
        /// Assess traffic in both directions and post the lower limit; true by default.
        pub both_directions: Option<bool>,
        /// The gust's shape: `step` (default, the paper's), `ramp` or `one_minus_cos`.
        pub gust_shape: Option<GustShapeName>,
        /// Rise time of a `ramp` or `one_minus_cos` gust (s).
        pub gust_rise_time_s: Option<f64>,
        /// The classes; every class of the fleet by default.
        pub vehicle_classes: Option<Vec<VehicleClassBlock>>,
    }
    blocks {
        margin: MarginBlock,
        /// How entry points are sampled on a rough road (ignored on a smooth one).
        sampling: SamplingBlock,
        signage: SignageBlock,
        road: RoadBlock,
        aero: AeroBlock,
        criteria: CriteriaBlock,
        /// The accident-speed search; by default from one signage step to 200 km/h in 2.5 km/h.
        search: SearchBlock,
        solver: SolverBlock,
    }
}

/// The blocks every model needs, borrowed from a request, resolved together by
/// [`super::resolve::ModelSetup::resolve`].
#[derive(Debug, Clone, Copy)]
pub struct ModelBlocks<'a> {
    pub vehicle: &'a VehicleBlock,
    pub road: &'a RoadBlock,
    pub aero: &'a AeroBlock,
    pub gust: &'a GustBlock,
    pub criteria: &'a CriteriaBlock,
    pub solver: &'a SolverBlock,
}

/// The schema of a number described by `description`: the items of a list field, whose
/// bounds are stamped from [`super::rules`].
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
        for p in super::fleet::PARAMETERS {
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
