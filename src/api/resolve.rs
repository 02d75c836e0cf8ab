//! Validation: from a request's optional blocks to a fully resolved [`ModelSetup`].
//!
//! The resolved setup has every default filled in. It is echoed in every response (the
//! `model` block: every constant the answer used) and its canonical JSON is the cache key, so
//! two requests that differ only in field order or in spelling out a default share one entry.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::{ApiError, FieldError, within_bound};
use super::fleet::{self, Fleet, PRESET_XU_GUO_TRUCK};
use super::limits::{Context, Limits};
use super::request::{
    AeroBlock, CriteriaBlock, GustBlock, GustShapeName, ModelBlocks, RoadBlock, RoadClassName, SamplingBlock,
    SearchBlock, SolverBlock, VehicleBlock,
};
use super::rules;
use crate::model::ModelError;
use crate::model::accident::{Criteria, SearchMethod, SpeedGrid};
use crate::model::aero::{Aero, CoefficientModel, CoefficientTable, Convention};
use crate::model::crossing::Sampling;
use crate::model::integrator::WilsonSettings;
use crate::model::road::{self, IsoClass, RoadClass, RoadProfile, RoadReading, RoadSpec};
use crate::model::simulate::{Gust, GustShape, Model};
use crate::model::vehicle::{TruckBuilder, TruckParameters};

/// The source every answer rests on.
pub const SOURCE: &str = "Y.L. Xu and W.H. Guo, \"Dynamic behaviour of high-sided road vehicles subject to a sudden crosswind gust\", Wind and Structures 6(5), 325-346 (2003)";

/// The vehicle as resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VehicleSetup {
    pub preset: String,
    pub suspension_scale: f64,
    pub damping_scale: f64,
    pub parameters: TruckParameters,
}

/// The road as resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoadSetup {
    pub class: RoadClassName,
    /// The Ar used (m³/cycle), in the literal form `S(n) = Ar·(n/n0)^−2` (docs/model.md §6): for the
    /// paper's classes the printed value over 2π, for ISO classes `Gd·(0.2π)²`, or the custom value.
    pub roughness_coefficient_m3: f64,
    /// How the class's printed coefficient was read: `paper` (the paper's three classes and
    /// `none`, as the paper computed them) or `literal` (ISO 8608 classes, `custom`).
    pub reading: RoadReading,
    /// The coefficient as the source prints it (m³); null for `custom`.
    pub printed_coefficient_m3: Option<f64>,
    /// The ISO 8608 class the coefficient used falls in (A for a smooth road).
    pub iso_8608_class: IsoClass,
    pub seed: u64,
    pub points: usize,
    pub length_m: f64,
    pub start_m: f64,
    pub run_in_m: f64,
}

impl RoadSetup {
    /// Whether the road has a profile (a roughness above zero): its runs start at a run-in and
    /// an accident is a probability over roads and entry points.
    pub fn is_rough(&self) -> bool {
        self.roughness_coefficient_m3 > 0.0
    }
}

/// The wind loads as resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AeroSetup {
    pub convention: Convention,
    pub air_density_kgm3: f64,
    /// `coleman_baker` (the formulas of docs/model.md §5) or `table`.
    pub coefficient_source: String,
    pub coefficients: Option<CoefficientTable>,
}

/// The gust as resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GustSetup {
    pub direction_deg: f64,
    pub shape: GustShapeName,
    pub rise_time_s: Option<f64>,
}

impl GustSetup {
    /// The model's gust: this direction and shape.
    pub fn model(&self) -> Gust {
        let rise = self.rise_time_s.unwrap_or(f64::NAN);
        let shape = match self.shape {
            GustShapeName::Step => GustShape::Step,
            GustShapeName::Ramp => GustShape::Ramp { rise_s: rise },
            GustShapeName::OneMinusCos => GustShape::OneMinusCos { rise_s: rise },
        };
        Gust {
            direction_rad: self.direction_deg.to_radians(),
            shape,
        }
    }
}

/// Resolves the gust block, whose fields are named `{at}direction_deg`, … (`at`: [`BlockPaths`]).
pub fn gust(block: &GustBlock, at: &str) -> Result<GustSetup, FieldError> {
    const _: () = assert!(rules::RISE_TIME_S.is_fixed() && rules::GUST_DIRECTION_DEG.is_fixed());
    let shape = block.shape.unwrap_or_default();
    let rise_time_s = match (shape, block.rise_time_s) {
        (GustShapeName::Step, None) => None,
        (GustShapeName::Step, Some(_)) => {
            return Err(FieldError::new(
                format!("{at}rise_time_s"),
                format!("is only allowed with {at}shape `ramp` or `one_minus_cos`"),
                None,
            ));
        }
        (_, None) => {
            return Err(FieldError::new(
                format!("{at}rise_time_s"),
                "is required with a rising gust",
                Some(rules::RISE_TIME_S.allowed_fixed()),
            ));
        }
        (_, Some(t)) => Some(rules::RISE_TIME_S.check_fixed(&format!("{at}rise_time_s"), t)?),
    };
    Ok(GustSetup {
        direction_deg: rules::GUST_DIRECTION_DEG.resolve_fixed(&format!("{at}direction_deg"), block.direction_deg)?,
        shape,
        rise_time_s,
    })
}

/// The integrator as resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SolverSetup {
    pub dt_s: f64,
    pub theta: f64,
    pub tolerance_n: f64,
    pub max_iterations: usize,
}

/// Every constant an answer used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ModelSetup {
    /// The paper the model follows.
    pub source: String,
    pub vehicle: VehicleSetup,
    pub road: RoadSetup,
    pub aero: AeroSetup,
    pub gust: GustSetup,
    pub criteria: Criteria,
    pub solver: SolverSetup,
}

/// The search as resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SearchSetup {
    pub min_speed_kmh: f64,
    /// The grid's top, `min_speed_kmh + (count − 1)·step_kmh`.
    pub max_speed_kmh: f64,
    pub step_kmh: f64,
    /// The number of grid speeds.
    pub count: usize,
    pub method: SearchMethod,
}

impl SearchSetup {
    /// The grid.
    pub fn grid(&self) -> SpeedGrid {
        SpeedGrid {
            min_speed_kmh: self.min_speed_kmh,
            max_speed_kmh: self.max_speed_kmh,
            step_kmh: self.step_kmh,
        }
    }
}

/// Resolves the vehicle block against the fleet; its fields are named `{at}preset`, …
/// (`at`: [`BlockPaths`]).
pub fn vehicle(block: &VehicleBlock, fleet: &Fleet, at: &str) -> Result<VehicleSetup, FieldError> {
    let preset = block.preset.clone().unwrap_or_else(|| PRESET_XU_GUO_TRUCK.to_string());
    let class = fleet.get(&preset).ok_or_else(|| {
        FieldError::new(
            format!("{at}preset"),
            format!("unknown vehicle class `{preset}`"),
            Some(fleet.names().join(", ")),
        )
    })?;
    let base = class.parameters;
    const _: () = assert!(rules::SUSPENSION_SCALE.is_fixed() && rules::DAMPING_SCALE.is_fixed());
    let suspension_scale = rules::SUSPENSION_SCALE.check_fixed(
        &format!("{at}suspension_scale"),
        block.suspension_scale.unwrap_or(class.suspension_scale),
    )?;
    // A class's own damping scale holds only while the request keeps its suspension scale.
    let class_damping = match block.suspension_scale {
        None => class.damping_scale,
        Some(_) => None,
    };
    let damping_scale = rules::DAMPING_SCALE.check_fixed(
        &format!("{at}damping_scale"),
        block.damping_scale.or(class_damping).unwrap_or(suspension_scale),
    )?;
    let parameters = fleet::apply_overrides(base, block.parameters.as_ref(), &format!("{at}parameters."))?;
    Ok(VehicleSetup {
        preset,
        suspension_scale,
        damping_scale,
        parameters,
    })
}

/// Resolves the road block; `class` overrides the block's class (for sweeps).
pub fn road(block: &RoadBlock, class: Option<RoadClassName>, limits: &Limits) -> Result<RoadSetup, FieldError> {
    let class = class.or(block.class).unwrap_or(RoadClassName::NONE);
    let roughness_coefficient_m3 = match (class.class(), block.roughness_coefficient_m3) {
        (None, Some(ar)) => rules::ROUGHNESS_COEFFICIENT.check(ar, limits)?,
        (None, None) => {
            return Err(FieldError::new(
                "road.roughness_coefficient_m3",
                "is required with class `custom`",
                Some(rules::ROUGHNESS_COEFFICIENT.allowed(limits)),
            ));
        }
        (Some(c), None) => c.roughness_coefficient_m3(),
        (Some(_), Some(_)) => {
            return Err(FieldError::new(
                "road.roughness_coefficient_m3",
                format!("is only allowed with class `custom`, not `{}`", class.name()),
                None,
            ));
        }
    };
    let points = rules::ROAD_POINTS.resolve_count(block.points, limits)?;
    if !points.is_multiple_of(2) {
        return Err(FieldError::new(
            "road.points",
            format!("{points} is odd"),
            Some(format!("an even number in [16, {}]", limits.max_road_points)),
        ));
    }
    let model_class = class.class();
    Ok(RoadSetup {
        class,
        roughness_coefficient_m3,
        reading: model_class.map_or(RoadReading::Literal, RoadClass::reading),
        printed_coefficient_m3: model_class.map(RoadClass::printed_coefficient_m3),
        iso_8608_class: IsoClass::of_coefficient(roughness_coefficient_m3),
        seed: rules::ROAD_SEED.resolve(block.seed.map(|s| s as f64), limits)? as u64,
        points,
        length_m: rules::ROAD_LENGTH_M.resolve(block.length_m, limits)?,
        start_m: rules::ROAD_START_M.resolve(block.start_m, limits)?,
        run_in_m: rules::RUN_IN_M.resolve(block.run_in_m, limits)?,
    })
}

/// Resolves the aero block.
pub fn aero(block: &AeroBlock, limits: &Limits) -> Result<AeroSetup, FieldError> {
    let table = match &block.coefficients {
        Some(rows) => {
            rules::TABLE_ROWS.check(rows.rows.len(), limits)?;
            for (i, r) in rows.rows.iter().enumerate() {
                for (name, v) in [
                    ("side", r.side),
                    ("lift", r.lift),
                    ("roll", r.roll),
                    ("pitch", r.pitch),
                    ("yaw", r.yaw),
                ] {
                    rules::TABLE_COEFFICIENT.check_as(&format!("aero.coefficients.rows[{i}].{name}"), v, limits)?;
                }
            }
            let t = rows.table();
            // Always holds for rows the schema allows (two or more, finite); kept as the
            // model's own check of the table it is given.
            t.validate()
                .map_err(|m| FieldError::new("aero.coefficients", m.to_string(), None))?;
            Some(t)
        }
        None => None,
    };
    Ok(AeroSetup {
        convention: block.convention.unwrap_or_default(),
        air_density_kgm3: rules::AIR_DENSITY.resolve(block.air_density_kgm3, limits)?,
        coefficient_source: if block.coefficients.is_some() {
            "table"
        } else {
            "coleman_baker"
        }
        .into(),
        coefficients: table,
    })
}

/// Resolves the criteria block.
pub fn criteria(block: &CriteriaBlock, limits: &Limits) -> Result<Criteria, FieldError> {
    Ok(Criteria {
        window_s: rules::WINDOW_S.resolve(block.window_s, limits)?,
        overturning_kn: rules::OVERTURNING_KN.resolve(block.overturning_kn, limits)?,
        overturning: block.overturning.unwrap_or(Criteria::default().overturning),
        min_lift_s: rules::MIN_LIFT_S.resolve(block.min_lift_s, limits)?,
        sideslip_m: rules::SIDESLIP_M.resolve(block.sideslip_m, limits)?,
        rotation_rad: rules::ROTATION_RAD.resolve(block.rotation_rad, limits)?,
    })
}

/// Resolves the solver block.
pub fn solver(block: &SolverBlock) -> Result<SolverSetup, FieldError> {
    use rules::{DT_S, MAX_ITERATIONS, THETA, TOLERANCE_N};
    const _: () = assert!(DT_S.is_fixed() && THETA.is_fixed() && TOLERANCE_N.is_fixed() && MAX_ITERATIONS.is_fixed());
    Ok(SolverSetup {
        dt_s: DT_S.resolve_fixed(DT_S.field, block.dt_s)?,
        theta: THETA.resolve_fixed(THETA.field, block.theta)?,
        tolerance_n: TOLERANCE_N.resolve_fixed(TOLERANCE_N.field, block.tolerance_n)?,
        max_iterations: MAX_ITERATIONS.resolve_fixed(MAX_ITERATIONS.field, block.max_iterations.map(|v| v as f64))?
            as usize,
    })
}

/// Which block a speed grid comes from: its fields are named after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridBlock {
    /// `search` of an accident-speed search.
    Search,
    /// `speeds` of a crossing-probability curve.
    Speeds,
}

impl GridBlock {
    /// The request's names of (bottom, step, count).
    fn fields(self) -> [&'static str; 3] {
        match self {
            GridBlock::Search => ["search.min_speed_kmh", "search.step_kmh", "search.count"],
            GridBlock::Speeds => ["speeds.min_speed_kmh", "speeds.step_kmh", "speeds.count"],
        }
    }
}

/// Resolves a speed grid with its method: the speeds `min_speed_kmh + k·step_kmh`,
/// `k = 0 … count − 1` (a bottom, a step and a count, so that any values the schema allows
/// make a grid). A count left out reaches 200 km/h; when that is more than
/// `limits.max_grid_points` speeds, the request is refused as over budget (a cost bound),
/// naming the step that makes it so.
pub fn search(block: &SearchBlock, grid: GridBlock, limits: &Limits) -> Result<SearchSetup, ApiError> {
    let [min_field, step_field, count_field] = grid.fields();
    let min_speed_kmh = rules::MIN_SPEED_KMH.resolve_as(min_field, block.min_speed_kmh, limits)?;
    let step_kmh = rules::STEP_KMH.resolve_as(step_field, block.step_kmh, limits)?;
    let count = match block.count {
        Some(n) => rules::GRID_SPEEDS.check_as(count_field, n as f64, limits)? as usize,
        None => {
            let n = default_count(min_speed_kmh, step_kmh);
            within_bound(
                "grid speeds",
                "limits.max_grid_points",
                limits.max_grid_points,
                n as f64,
                vec![
                    (step_field, step_kmh),
                    (min_field, min_speed_kmh),
                    (count_field, n as f64),
                ],
            )?;
            n
        }
    };
    Ok(SearchSetup {
        min_speed_kmh,
        max_speed_kmh: min_speed_kmh + (count - 1) as f64 * step_kmh,
        step_kmh,
        count,
        method: block.method.unwrap_or_default(),
    })
}

/// The default count of a speed grid: as many speeds as reach the top of the paper's grid
/// (200 km/h, docs/model.md §1), at least one.
pub fn default_count(min_speed_kmh: f64, step_kmh: f64) -> usize {
    let top = SpeedGrid::default().max_speed_kmh;
    ((top - min_speed_kmh) / step_kmh + 1e-9).floor().max(0.0) as usize + 1
}

/// Resolves the sampling of gust entry points (`model::crossing`) with the decision
/// threshold `acceptable_probability` (field named `threshold_field`).
pub fn sampling(
    block: &SamplingBlock,
    acceptable_probability: Option<f64>,
    threshold_field: &str,
    limits: &Limits,
) -> Result<Sampling, FieldError> {
    let p = &rules::ACCEPTABLE_PROBABILITY;
    Ok(Sampling {
        entry_spacing_s: rules::ENTRY_SPACING_S.resolve(block.entry_spacing_s, limits)?,
        entries_per_road: rules::ENTRIES_PER_ROAD.resolve_count(block.entries_per_road, limits)?,
        max_entries: rules::MAX_ENTRIES.resolve_count(block.max_entries, limits)?,
        acceptable_probability: p.check_as(
            threshold_field,
            acceptable_probability.unwrap_or(Sampling::default().acceptable_probability),
            limits,
        )?,
        sequential: block.sequential.unwrap_or(Sampling::default().sequential),
    })
}

/// Checks that one road's wind-free trajectory at `speed_kmh` (its run-in and the entries a
/// road may hold, `sampling.entries_per_road` spaced `sampling.entry_spacing_s`) stays within
/// the step limit of one run (`limits.max_steps_per_run`, a cost bound: over it, the budget's
/// refusal).
pub fn check_trajectory_length(
    setup: &ModelSetup,
    sampling: &Sampling,
    speed_kmh: f64,
    field: &'static str,
    limits: &Limits,
) -> Result<(), ApiError> {
    if setup.road.roughness_coefficient_m3 == 0.0 {
        return Ok(());
    }
    let window = setup.criteria.window_samples(setup.solver.dt_s);
    let run_in = (setup.road.run_in_m / (speed_kmh / 3.6 * setup.solver.dt_s)).ceil();
    let spacing = sampling.spacing_samples(setup.solver.dt_s, window) as f64;
    let steps = run_in + (sampling.entries_per_road as f64 - 1.0) * spacing + window as f64;
    steps_per_run(
        steps,
        limits,
        vec![
            ("sampling.entries_per_road", sampling.entries_per_road as f64),
            ("sampling.entry_spacing_s", sampling.entry_spacing_s),
            (field, speed_kmh),
            ("road.run_in_m", setup.road.run_in_m),
            ("solver.dt_s", setup.solver.dt_s),
        ],
    )
}

/// Checks that one run at `speed_kmh` (the request's `field`) stays within the step limit of
/// one run (`limits.max_steps_per_run`, a cost bound: over it, the budget's refusal).
pub fn check_run_length(
    setup: &ModelSetup,
    speed_kmh: f64,
    field: &'static str,
    limits: &Limits,
) -> Result<(), ApiError> {
    let window = setup.criteria.window_samples(setup.solver.dt_s);
    let run_in = if setup.road.is_rough() {
        (setup.road.run_in_m / (speed_kmh / 3.6 * setup.solver.dt_s)).ceil()
    } else {
        0.0
    };
    steps_per_run(
        run_in + window as f64,
        limits,
        vec![
            (field, speed_kmh),
            ("solver.dt_s", setup.solver.dt_s),
            ("criteria.window_s", setup.criteria.window_s),
            ("road.run_in_m", setup.road.run_in_m),
        ],
    )
}

fn steps_per_run(steps: f64, limits: &Limits, dimensions: Vec<(&'static str, f64)>) -> Result<(), ApiError> {
    within_bound(
        "integration steps in one run",
        "limits.max_steps_per_run",
        limits.max_steps_per_run,
        steps,
        dimensions,
    )
}

impl ModelSetup {
    /// Resolves all the model blocks.
    pub fn resolve(blocks: ModelBlocks<'_>, ctx: &Context) -> Result<Self, FieldError> {
        let limits = &ctx.limits;
        Ok(Self {
            source: SOURCE.into(),
            vehicle: vehicle(blocks.vehicle, &ctx.fleet, blocks.paths.vehicle)?,
            road: road(blocks.road, None, limits)?,
            aero: aero(blocks.aero, limits)?,
            gust: gust(blocks.gust, blocks.paths.gust)?,
            criteria: criteria(blocks.criteria, limits)?,
            solver: solver(blocks.solver)?,
        })
    }

    /// The road spec of the model.
    pub fn road_spec(&self) -> RoadSpec {
        RoadSpec {
            roughness_coefficient_m3: self.road.roughness_coefficient_m3,
            seed: self.road.seed,
            points: self.road.points,
            length_m: self.road.length_m,
            start_m: self.road.start_m,
        }
    }

    /// Generates the road profile (`None` for a smooth road).
    pub fn road_profile(&self) -> Result<Option<Arc<RoadProfile>>, ModelError> {
        if self.road.roughness_coefficient_m3 == 0.0 {
            return Ok(None);
        }
        Ok(Some(Arc::new(road::generate(&self.road_spec())?)))
    }

    /// Builds the runnable model, with a road profile generated beforehand (or `None`).
    pub fn build_with_road(&self, road: Option<Arc<RoadProfile>>) -> Result<Model, ModelError> {
        let vehicle = TruckBuilder::new()
            .parameters(self.vehicle.parameters)
            .suspension_scale(self.vehicle.suspension_scale)
            .damping_scale(self.vehicle.damping_scale)
            .build()?;
        let aero = Aero {
            convention: self.aero.convention,
            air_density_kgm3: self.aero.air_density_kgm3,
            coefficients: match &self.aero.coefficients {
                Some(t) => CoefficientModel::Table(t.clone()),
                None => CoefficientModel::ColemanBaker,
            },
        };
        let solver = WilsonSettings {
            theta: self.solver.theta,
            dt_s: self.solver.dt_s,
            tolerance: self.solver.tolerance_n,
            max_iterations: self.solver.max_iterations,
        };
        Model::new(&vehicle, aero, road, self.criteria, solver, self.road.run_in_m)?.with_gust(self.gust.model())
    }

    /// Builds the runnable model, generating its road.
    pub fn build(&self) -> Result<Model, ModelError> {
        self.build_with_road(self.road_profile()?)
    }
}
