//! The request bodies of the operations: their own fields, then their blocks, each optional,
//! defaulted and read from a JSON object only (`object::block`). A body that builds a model
//! has the six model blocks (vehicle, road, aero, gust, criteria, solver) and lends them to
//! validation as [`ModelBlocks`].

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::blocks::*;
use super::schema::{GustReading, GustSpeed, Share, SuspensionScale, VehicleSpeed};
use super::{BlockPaths, ModelBlocks, RoadClassName, object, whole};
use crate::model::advisory::GustUnit;

/// One run at one vehicle speed and gust speed: time histories and summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// Vehicle speed Uv (km/h).
    #[schema(example = 40.0)]
    pub vehicle_speed_kmh: f64,
    /// Gust speed Um (m/s), perpendicular to the road.
    #[schema(example = 20.0)]
    pub gust_speed_ms: f64,
    #[serde(default, deserialize_with = "object::block")]
    pub output: OutputBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub vehicle: VehicleBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub gust: GustBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}

impl SimulateRequest {
    /// The request's model blocks.
    pub fn model_blocks(&self) -> ModelBlocks<'_> {
        ModelBlocks {
            paths: BlockPaths::OWN,
            vehicle: &self.vehicle,
            road: &self.road,
            aero: &self.aero,
            gust: &self.gust,
            criteria: &self.criteria,
            solver: &self.solver,
        }
    }
}

/// The accident vehicle speed of one gust speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AccidentSpeedRequest {
    /// Gust speed Um (m/s).
    #[schema(example = 20.0)]
    pub gust_speed_ms: f64,
    #[serde(default, deserialize_with = "object::block")]
    pub search: SearchBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub vehicle: VehicleBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub gust: GustBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}

impl AccidentSpeedRequest {
    /// The request's model blocks.
    pub fn model_blocks(&self) -> ModelBlocks<'_> {
        ModelBlocks {
            paths: BlockPaths::OWN,
            vehicle: &self.vehicle,
            road: &self.road,
            aero: &self.aero,
            gust: &self.gust,
            criteria: &self.criteria,
            solver: &self.solver,
        }
    }
}

/// Accident speeds over gust speeds × road classes × suspension scales.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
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
    #[serde(default, deserialize_with = "object::block")]
    pub search: SearchBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub vehicle: VehicleBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub gust: GustBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}

impl SweepRequest {
    /// The request's model blocks.
    pub fn model_blocks(&self) -> ModelBlocks<'_> {
        ModelBlocks {
            paths: BlockPaths::OWN,
            vehicle: &self.vehicle,
            road: &self.road,
            aero: &self.aero,
            gust: &self.gust,
            criteria: &self.criteria,
            solver: &self.solver,
        }
    }
}

/// Monte Carlo over road seeds: the distribution of the accident speed of one gust speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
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
    #[serde(default, deserialize_with = "object::block")]
    pub search: SearchBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub vehicle: VehicleBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub gust: GustBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}

impl AccidentProbabilityRequest {
    /// The request's model blocks.
    pub fn model_blocks(&self) -> ModelBlocks<'_> {
        ModelBlocks {
            paths: BlockPaths::OWN,
            vehicle: &self.vehicle,
            road: &self.road,
            aero: &self.aero,
            gust: &self.gust,
            criteria: &self.criteria,
            solver: &self.solver,
        }
    }
}

/// The characteristic wind curve: the lowest gust that causes an accident at each vehicle speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CharacteristicWindRequest {
    /// Vehicle speeds (km/h); 10, 20, …, 150 by default.
    #[schema(example = json!([20.0, 40.0, 60.0, 80.0, 100.0]), value_type = Option<Vec<VehicleSpeed>>)]
    pub vehicle_speeds_kmh: Option<Vec<f64>>,
    #[serde(default, deserialize_with = "object::block")]
    pub gusts: GustGridBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub vehicle: VehicleBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub gust: GustBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}

impl CharacteristicWindRequest {
    /// The request's model blocks.
    pub fn model_blocks(&self) -> ModelBlocks<'_> {
        ModelBlocks {
            paths: BlockPaths::OWN,
            vehicle: &self.vehicle,
            road: &self.road,
            aero: &self.aero,
            gust: &self.gust,
            criteria: &self.criteria,
            solver: &self.solver,
        }
    }
}

/// The accident probability per crossing at each grid speed: a lorry crosses at speed v and
/// the gust strikes at a random point of the road.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CrossingProbabilityRequest {
    /// Gust speed Um (m/s).
    #[schema(example = 20.0)]
    pub gust_speed_ms: f64,
    /// The decision threshold p₀ that sequential sampling stops against, and that the answer's
    /// safe speed rests on; 0.01 by default.
    pub acceptable_probability: Option<f64>,
    #[serde(default, deserialize_with = "object::block")]
    pub sampling: SamplingBlock,
    /// The vehicle speeds; 2.5 to 200 km/h in 2.5 km/h by default.
    #[serde(default, deserialize_with = "object::block")]
    pub speeds: SpeedGridBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub vehicle: VehicleBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub gust: GustBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}

impl CrossingProbabilityRequest {
    /// The request's model blocks.
    pub fn model_blocks(&self) -> ModelBlocks<'_> {
        ModelBlocks {
            paths: BlockPaths::OWN,
            vehicle: &self.vehicle,
            road: &self.road,
            aero: &self.aero,
            gust: &self.gust,
            criteria: &self.criteria,
            solver: &self.solver,
        }
    }
}

/// A speed-limit advisory: the limit per vehicle class for the gust now, or the restriction
/// table of a ladder of gust bands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SpeedLimitsRequest {
    /// The gust speed now (m/s). Give exactly one of this, `gust_ladder_ms`, `gust_speed` and
    /// `gust_ladder`.
    #[schema(example = 20.0)]
    pub gust_speed_ms: Option<f64>,
    /// The tops of the gust bands (m/s), each once, in any order: the table has one row per
    /// band (previous top, top], ascending, each assessed over every gust in it.
    #[schema(example = json!([10.0, 15.0, 20.0, 25.0, 30.0]), value_type = Option<Vec<GustSpeed>>)]
    pub gust_ladder_ms: Option<Vec<f64>>,
    /// The gust speed now as read in another unit, `gust_unit` (an anemometer's knots or mph):
    /// `gust_speed_ms` in that unit.
    pub gust_speed: Option<f64>,
    /// The band tops in `gust_unit`: `gust_ladder_ms` in that unit.
    #[schema(value_type = Option<Vec<GustReading>>)]
    pub gust_ladder: Option<Vec<f64>>,
    /// The unit of `gust_speed` and `gust_ladder`: `m/s` (default), `km/h`, `mph` or `knots`
    /// (with `gust_speed_ms` or `gust_ladder_ms`, left out or `m/s`). The answer's band tops are
    /// in it.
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
    #[serde(default, deserialize_with = "object::block")]
    pub margin: MarginBlock,
    /// How entry points are sampled on a rough road (ignored on a smooth one).
    #[serde(default, deserialize_with = "object::block")]
    pub sampling: SamplingBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub signage: SignageBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub road: RoadBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub aero: AeroBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub criteria: CriteriaBlock,
    /// The accident-speed search; by default from one signage step to 200 km/h in 2.5 km/h.
    #[serde(default, deserialize_with = "object::block")]
    pub search: SearchBlock,
    #[serde(default, deserialize_with = "object::block")]
    pub solver: SolverBlock,
}
