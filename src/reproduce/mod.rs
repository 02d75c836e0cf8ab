//! The reproduction document: our versions of the paper's tables and figures, computed afresh.
//!
//! `gustlimit reproduce --out docs` writes `docs/reproduction.md` and `docs/figures/*.svg`.
//! Everything in them is computed here. The paper's figures and the independent implementation's
//! results quoted beside ours (docs/model.md §9: Xu & Guo 2003, Tables 1–3 and Figs. 5–8) are read from
//! `reference`, the file the tests read, so each figure is written down once.
//!
//! `smooth_road` holds the natural frequencies, the time histories and Table 3, `rough_road`
//! Table 2 and Fig. 6 on rough roads; each table or figure is one function.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::api::limits::Context;
use crate::api::request::{
    AeroBlock, BlockPaths, CriteriaBlock, GustBlock, ModelBlocks, RoadBlock, RoadClassName, SolverBlock, VehicleBlock,
};
use crate::api::resolve::ModelSetup;
use crate::model::ModelError;
use crate::model::accident::{AccidentSpeed, AccidentType, SearchMethod, SpeedGrid, accident_speed};
use crate::model::aero::Convention;
use crate::model::road::RoadClass;
use crate::model::simulate::{Histories, Model, Recording, Simulation};
use crate::model::vehicle::{Axle, Corner, Motion, TruckDof, contact_force_label, natural_frequencies};
use crate::plot::{Chart, DrawError, Line};

/// A document being written, line by line.
trait Document {
    /// Appends one line.
    fn put(&mut self, line: std::fmt::Arguments<'_>);
}

impl Document for String {
    fn put(&mut self, line: std::fmt::Arguments<'_>) {
        // Writing into a `String` cannot fail: one place ignores the `fmt::Result` so that no
        // call has to.
        let _ = std::fmt::Write::write_fmt(self, line);
        self.push('\n');
    }
}

mod reference;
mod rough_road;
mod smooth_road;

use reference::Reference;
use rough_road::{fig_6_rough_roads, table_2_rough_roads};
use smooth_road::{frequencies_and_static_loads, table_3_smooth_road, time_histories};

/// Why the reproduction document could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Draw(#[from] DrawError),
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The compiled-in reference file does not parse.
    #[error("the reference file does not parse: {0}")]
    Reference(serde_json::Error),
    /// A figure asks for a series the model's histories do not have.
    #[error("the model's histories have no series `{0}`")]
    NoSeries(String),
}

/// Writes `contents` to `path`, naming the path on failure.
fn write_file(path: PathBuf, contents: impl AsRef<[u8]>) -> Result<(), ReproduceError> {
    std::fs::write(&path, contents).map_err(|source| ReproduceError::Io { path, source })
}

/// The last value of a series of a run (the window's end).
fn at_end(sim: &Simulation, which: Series) -> Result<f64, ReproduceError> {
    Ok(*series(&sim.histories, which)?.last().unwrap_or(&f64::NAN))
}

/// A history the reproduction draws or tabulates: a DOF of the paper's truck, or a tyre's
/// vertical contact force.
#[derive(Debug, Clone, Copy)]
enum Series {
    Dof(TruckDof),
    ContactForce(Corner),
}

const YV: Series = Series::Dof(TruckDof::Body(Motion::Sway));
const YS_FRONT: Series = Series::Dof(TruckDof::AxleSway(Axle::Front));
const YC1: Series = Series::Dof(TruckDof::TyreSway(Corner::One));
const ZV: Series = Series::Dof(TruckDof::Body(Motion::Heave));
const YAW: Series = Series::Dof(TruckDof::Body(Motion::Yaw));
const ROLL: Series = Series::Dof(TruckDof::Body(Motion::Roll));

/// A series of a run, refused rather than replaced when the model has no such series.
fn series(h: &Histories, which: Series) -> Result<&[f64], ReproduceError> {
    let found = match which {
        Series::Dof(dof) => h.dof(dof.dof()),
        Series::ContactForce(c) => h.contact_forces_kn.get(c.contact()).map(Vec::as_slice),
    };
    found.ok_or_else(|| {
        ReproduceError::NoSeries(match which {
            Series::Dof(dof) => dof.label(),
            Series::ContactForce(c) => contact_force_label(c.contact()),
        })
    })
}

/// A figure as it is printed: its shortest decimal form once the last bits of a unit
/// conversion are rounded away (5.72 mm, not 5.719999999999999).
fn printed(x: f64) -> String {
    format!("{}", (x * 1e9).round() / 1e9)
}

/// The header of a table with two leading columns and one column per gust.
fn gust_table_header(md: &mut String, first: [&str; 2], gusts: &[f64]) {
    let cells: Vec<String> = gusts.iter().map(|g| format!("{g} m/s")).collect();
    md.put(format_args!("| {} | {} | {} |", first[0], first[1], cells.join(" | ")));
    md.put(format_args!("|---|---|{}", "---|".repeat(gusts.len())));
}

/// Table 3's row for one convention and suspension scale (every pair is computed).
fn table3_row(table3: &Table3, convention: Convention, scale: f64) -> &[AccidentSpeed] {
    table3
        .iter()
        .find(|(c, s, _)| *c == convention && *s == scale)
        .map_or(&[], |row| row.2.as_slice())
}

/// A model setup for the reproduction's cases.
pub fn setup(
    convention: Convention,
    scale: f64,
    class: RoadClassName,
    seed: u64,
    custom_ar: Option<f64>,
) -> ModelSetup {
    let road = RoadBlock {
        class: Some(class),
        seed: Some(seed),
        roughness_coefficient_m3: custom_ar,
        ..Default::default()
    };
    let vehicle = VehicleBlock {
        suspension_scale: Some(scale),
        ..Default::default()
    };
    let aero = AeroBlock {
        convention: Some(convention),
        ..Default::default()
    };
    let blocks = ModelBlocks {
        paths: BlockPaths::OWN,
        vehicle: &vehicle,
        road: &road,
        aero: &aero,
        gust: &GustBlock::default(),
        criteria: &CriteriaBlock::default(),
        solver: &SolverBlock::default(),
    };
    ModelSetup::resolve(blocks, &Context::default()).expect("the reproduction's cases are valid")
}

fn cell(a: &AccidentSpeed) -> String {
    match (a.accident_speed_kmh, a.accident_type) {
        (Some(v), Some(t)) => format!("{v:.1} {}", t.code()),
        _ => "none".into(),
    }
}

/// A trend's verdict: `holds` when nothing broke it, else `broken` followed by where it broke.
fn verdict(holds: &str, broken: &str, exceptions: &[String], separator: &str) -> String {
    if exceptions.is_empty() {
        holds.to_string()
    } else {
        format!("{broken} {}", exceptions.join(separator))
    }
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

fn history_chart(
    title: &str,
    y_label: &str,
    sims: &[(&str, &Simulation)],
    wanted: &[(Series, &str, f64)],
) -> Result<Chart, ReproduceError> {
    let mut lines = Vec::new();
    for (tag, sim) in sims {
        let h = &sim.histories;
        for (k, (which, label, scale)) in wanted.iter().enumerate() {
            let values = series(h, *which)?;
            lines.push(Line {
                label: format!("{label} ({tag})"),
                points: h.time_s.iter().zip(values).map(|(t, v)| (*t, v * scale)).collect(),
                dashed: *tag != "physical",
                color: Some(k),
                ..Default::default()
            });
        }
    }
    Ok(Chart {
        title: title.into(),
        x_label: "time after gust entry (s)".into(),
        y_label: y_label.into(),
        lines,
        x_markers: vec![(0.0, "gust entry".into())],
        y_markers: vec![],
        ..Default::default()
    })
}

/// The paper's three rough roads (Table 2).
const PAPER_CLASSES: [RoadClass; 3] = [RoadClass::VeryGood, RoadClass::Good, RoadClass::Average];

/// Both sign conventions of docs/model.md §8, the service's first.
const CONVENTIONS: [Convention; 2] = [Convention::Physical, Convention::XuGuo2003];

/// The model of a reproduction case (every case is a valid model).
fn build(s: &ModelSetup) -> Model {
    s.build().expect("valid model")
}

/// Table 3's rows: convention, suspension scale and the accident speed at each gust.
type Table3 = Vec<(Convention, f64, Vec<AccidentSpeed>)>;

/// Computes everything and writes the document; returns its path.
pub fn write(out: &Path, seeds: u64) -> Result<PathBuf, ReproduceError> {
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).map_err(|source| ReproduceError::Io {
        path: figures.clone(),
        source,
    })?;
    let mut md = String::new();
    md.put(format_args!("# Reproduction of Xu & Guo (2003)\n"));
    md.put(format_args!("Generated by `cargo run --release -- reproduce --out docs --seeds {seeds}`; every number below is computed by this crate \
         at that command. The paper is Y.L. Xu and W.H. Guo, \"Dynamic behaviour of high-sided road vehicles subject to a sudden \
         crosswind gust\", *Wind and Structures* 6(5), 325–346 (2003). Its figures quoted here are those \
         docs/model.md §9 gives; \"reference\" rows come from an independent implementation of the same model.\n"
    ));
    let refs = Reference::load().map_err(ReproduceError::Reference)?;
    frequencies_and_static_loads(&mut md, &refs)?;
    let sims = time_histories(&mut md, &figures, &refs)?;
    let table3 = table_3_smooth_road(&mut md, &figures, &refs)?;
    table_2_rough_roads(&mut md, seeds, &refs, &table3)?;
    fig_6_rough_roads(&mut md, &figures, &refs, &sims)?;
    let path = out.join("reproduction.md");
    write_file(path.clone(), md)?;
    Ok(path)
}
