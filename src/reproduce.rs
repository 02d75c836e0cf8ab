//! The reproduction document: our versions of the paper's tables and figures, computed afresh.
//!
//! `gustlimit reproduce --out docs` writes `docs/reproduction.md` and `docs/figures/*.svg`.
//! Everything in them is computed here; the paper's figures quoted beside ours are those that
//! SPEC §9 gives (Xu & Guo 2003, Tables 1–3 and Figs. 5–8).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::api::request::{
    AeroBlock, CriteriaBlock, GustBlock, ModelBlocks, RoadBlock, RoadClassName, SolverBlock, VehicleBlock,
};
use crate::api::resolve::{Context, ModelSetup};
use crate::model::ModelError;
use crate::model::accident::{AccidentSpeed, AccidentType, SearchMethod, SpeedGrid, accident_speed};
use crate::model::aero::Convention;
use crate::model::road::RoadClass;
use crate::model::simulate::{Histories, Model, Recording, Simulation};
use crate::model::vehicle::{Axle, Corner, Motion, TruckDof, contact_force_label, natural_frequencies};
use crate::plot::{Chart, DrawError, Line};

/// Appends one line to the document. (`writeln!` into a `String` cannot fail, but its result
/// would have to be ignored at every call.)
macro_rules! put {
    ($md:expr, $($arg:tt)*) => {{
        $md.push_str(&format!($($arg)*));
        $md.push('\n');
    }};
}

/// Why the reproduction document could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Draw(#[from] DrawError),
    #[error(transparent)]
    Model(#[from] ModelError),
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

/// The paper's suspension systems No. 1–5.
pub const SUSPENSION_SCALES: [f64; 5] = [100.0, 10.0, 2.0, 1.0, 0.5];
/// The gust speeds of Table 3 (m/s).
pub const GUSTS_MS: [f64; 7] = [10.0, 12.5, 15.0, 17.5, 20.0, 22.5, 25.0];
/// The paper's Table 3 for systems No. 1 (100×) and No. 4 (normal), as SPEC §9 gives it.
pub const PAPER_TABLE3: [(f64, [(f64, char); 7]); 2] = [
    (
        100.0,
        [
            (140.0, 's'),
            (127.5, 's'),
            (120.0, 's'),
            (110.0, 's'),
            (100.0, 's'),
            (87.5, 's'),
            (75.0, 's'),
        ],
    ),
    (
        1.0,
        [
            (135.0, 's'),
            (125.0, 'o'),
            (112.5, 'o'),
            (97.5, 'o'),
            (82.5, 'o'),
            (67.5, 'o'),
            (45.0, 'o'),
        ],
    ),
];
/// The paper's natural frequencies (Hz), lateral and vertical, systems No. 1–5 (SPEC §3).
pub const PAPER_FREQUENCIES: [(f64, f64); 5] = [(9.80, 18.60), (3.10, 5.71), (1.39, 2.55), (0.98, 1.81), (0.69, 1.28)];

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

/// The request's name of one of [`PAPER_CLASSES`].
fn class_name(c: RoadClass) -> RoadClassName {
    match c {
        RoadClass::VeryGood => RoadClassName::VeryGood,
        RoadClass::Good => RoadClassName::Good,
        _ => RoadClassName::Average,
    }
}

/// Both sign conventions of SPEC §8, the service's first.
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
    put!(md, "# Reproduction of Xu & Guo (2003)\n");
    put!(
        md,
        "Generated by `cargo run --release -- reproduce --out docs --seeds {seeds}`; every number below is computed by this crate \
         at that command. The paper is Y.L. Xu and W.H. Guo, \"Dynamic behaviour of high-sided road vehicles subject to a sudden \
         crosswind gust\", *Wind and Structures* 6(5), 325–346 (2003). Its figures quoted here are those our specification \
         (SPEC §9) gives; \"reference\" rows come from an independent implementation of the same specification.\n"
    );
    frequencies_and_static_loads(&mut md)?;
    let sims = time_histories(&mut md, &figures)?;
    let table3 = table_3_smooth_road(&mut md, &figures)?;
    table_2_rough_roads(&mut md, seeds, &table3)?;
    fig_6_rough_roads(&mut md, &figures, &sims)?;
    let path = out.join("reproduction.md");
    write_file(path.clone(), md)?;
    Ok(path)
}

/// The natural frequencies of systems No. 1–5 and the static tyre loads (SPEC §3, §4).
fn frequencies_and_static_loads(md: &mut String) -> Result<(), ReproduceError> {
    // Natural frequencies and static loads.
    put!(md, "## Natural frequencies and static loads (SPEC §3, §4)\n");
    put!(
        md,
        "| system | scale | lateral, ours (Hz) | lateral, paper | vertical, ours (Hz) | vertical, paper |"
    );
    put!(md, "|---|---|---|---|---|---|");
    for (i, scale) in SUSPENSION_SCALES.iter().enumerate() {
        let s = setup(Convention::Physical, *scale, RoadClassName::None, 1, None);
        let model = build(&s);
        let f = natural_frequencies(model.system())?;
        put!(
            md,
            "| No. {} | {scale}× | {:.2} | {:.2} | {:.2} | {:.2} |",
            i + 1,
            f.first_lateral_hz,
            PAPER_FREQUENCIES[i].0,
            f.first_vertical_hz,
            PAPER_FREQUENCIES[i].1
        );
    }
    let model = build(&setup(Convention::Physical, 1.0, RoadClassName::None, 1, None));
    let loads: Vec<String> = model
        .system()
        .contacts
        .iter()
        .map(|c| format!("{:.3}", c.static_load_n / 1000.0))
        .collect();
    put!(
        md,
        "\nThe paper prints 18.60 Hz for No. 1's vertical mode; the matrices give 18.06 (ten times No. 4's 1.806 Hz, as a \
         100× scale of every spring must), so we read 18.60 as a transposition. Static tyre loads from equilibrium under \
         gravity (tyres 1–4): {} kN (paper: 21.58 front, 15.21 rear).\n",
        loads.join(", ")
    );
    Ok(())
}

/// The time histories at 40 km/h in a 20 m/s gust, against the paper and the reference (Figs. 5–8).
fn time_histories(md: &mut String, figures: &Path) -> Result<Vec<(Convention, Simulation)>, ReproduceError> {
    // Time histories.
    put!(md, "## Time histories at 40 km/h in a 20 m/s gust (Figs. 5–8)\n");
    put!(
        md,
        "Normal suspension, smooth road, at the end of the 0.5 s window (the paper's t = 5.0 s).\n"
    );
    let sims: Vec<(Convention, Simulation)> = CONVENTIONS
        .iter()
        .map(|c| {
            let m = build(&setup(*c, 1.0, RoadClassName::None, 1, None));
            (*c, m.simulate(40.0, 20.0, Recording::default()).expect("runs"))
        })
        .collect();
    put!(
        md,
        "| quantity | paper | reference `physical` | ours `physical` | reference `xu-guo-2003` | ours `xu-guo-2003` |"
    );
    put!(md, "|---|---|---|---|---|---|");
    let (p, x) = (&sims[0].1, &sims[1].1);
    let rows: [(&str, &str, [f64; 2], f64, f64); 6] = [
        ("Yv (m)", "0.256", [0.2755, 0.2534], at_end(p, YV)?, at_end(x, YV)?),
        (
            "Ys front axle (m)",
            "0.274",
            [0.2906, 0.2983],
            at_end(p, YS_FRONT)?,
            at_end(x, YS_FRONT)?,
        ),
        ("Yc1 (m)", "0.246", [0.2753, 0.2770], at_end(p, YC1)?, at_end(x, YC1)?),
        (
            "yaw ψv (rad)",
            "0.0172",
            [0.01260, 0.01306],
            at_end(p, YAW)?,
            at_end(x, YAW)?,
        ),
        (
            "roll φv (rad)",
            "–",
            [-0.01654, 0.02549],
            at_end(p, ROLL)?,
            at_end(x, ROLL)?,
        ),
        (
            "peak \\|Zv\\| (mm)",
            "5.3",
            [5.72, 5.72],
            p.summary.peak_abs_zv_m * 1000.0,
            x.summary.peak_abs_zv_m * 1000.0,
        ),
    ];
    for (name, paper, reference, ours_p, ours_x) in rows {
        put!(
            md,
            "| {name} | {paper} | {} | {ours_p:.4} | {} | {ours_x:.4} |",
            reference[0],
            reference[1]
        );
    }
    let fmt_forces = |s: &Simulation| {
        s.summary
            .min_contact_force_kn
            .iter()
            .map(|f| format!("{f:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    put!(
        md,
        "| min Fv tyres 1–4 (kN) | 5.22 (tyre 2) | 13.100, 5.927, 21.585, 15.205 | {} | 21.587, 15.208, 8.507, 4.581 | {} |\n",
        fmt_forces(p),
        fmt_forces(x)
    );
    figs_5_to_8(md, figures, &sims)?;
    Ok(sims)
}

/// Figs. 5–8: the time histories drawn, and how far the peaks are from the paper's printed values.
fn figs_5_to_8(md: &mut String, figures: &Path, sims: &[(Convention, Simulation)]) -> Result<(), ReproduceError> {
    let (p, x) = (&sims[0].1, &sims[1].1);
    // Relative differences from the paper's printed values, computed rather than typed.
    let paper_values = [
        ("Yv", YV, 0.256),
        ("Ys front", YS_FRONT, 0.274),
        ("Yc1", YC1, 0.246),
        ("yaw", YAW, 0.0172),
    ];
    let differences = [("physical", p), ("xu-guo-2003", x)]
        .iter()
        .map(|(tag, sim)| {
            let parts = paper_values
                .iter()
                .map(|(label, which, paper)| {
                    Ok(format!(
                        "{label} {:+.0} %",
                        (at_end(sim, *which)? / paper - 1.0) * 100.0
                    ))
                })
                .collect::<Result<Vec<String>, ReproduceError>>()?;
            Ok(format!("`{tag}`: {}", parts.join(", ")))
        })
        .collect::<Result<Vec<String>, ReproduceError>>()?;
    put!(
        md,
        "Under `xu-guo-2003` the unloading tyres are 3 and 4, so the paper's \"tyre 2\" is our tyre 4. Against the paper's printed \
         values: {}. These are the differences the specification's reference implementation shows too: they come from the model \
         as specified (the paper prints neither its sideslip coefficient nor a legible sign figure; SPEC §7–§8).\n",
        differences.join("; ")
    );
    let pairs: Vec<(&str, &Simulation)> = vec![("physical", p), ("xu-guo-2003", x)];
    let charts = [
        (
            "fig5_lateral_displacements.svg",
            history_chart(
                "Fig. 5: lateral displacements, 40 km/h, 20 m/s gust",
                "displacement (m)",
                &pairs,
                &[
                    (YV, "Yv body", 1.0),
                    (YS_FRONT, "Ys front axle", 1.0),
                    (YC1, "Yc1 tyre", 1.0),
                ],
            )?,
        ),
        (
            "fig6_contact_forces.svg",
            history_chart(
                "Fig. 6: vertical contact forces, 40 km/h, 20 m/s gust",
                "contact force (kN)",
                &pairs,
                &[
                    (Series::ContactForce(Corner::One), "tyre 1", 1.0),
                    (Series::ContactForce(Corner::Two), "tyre 2", 1.0),
                    (Series::ContactForce(Corner::Three), "tyre 3", 1.0),
                    (Series::ContactForce(Corner::Four), "tyre 4", 1.0),
                ],
            )?,
        ),
        (
            "fig7_vertical_displacement.svg",
            history_chart(
                "Fig. 7: body vertical displacement, 40 km/h, 20 m/s gust",
                "Zv (mm)",
                &pairs,
                &[(ZV, "Zv", 1000.0)],
            )?,
        ),
        (
            "fig8_yaw_and_roll.svg",
            history_chart(
                "Fig. 8: body yaw and roll, 40 km/h, 20 m/s gust",
                "angle (rad)",
                &pairs,
                &[(YAW, "yaw ψv", 1.0), (ROLL, "roll φv", 1.0)],
            )?,
        ),
    ];
    for (file, chart) in &charts {
        write_file(figures.join(file), chart.to_svg(860, 480)?)?;
        put!(md, "![{}](figures/{file})\n", chart.title);
    }
    Ok(())
}

/// Table 3: the accident speed on a smooth road for every system and gust, and Figs. 9–10.
fn table_3_smooth_road(md: &mut String, figures: &Path) -> Result<Table3, ReproduceError> {
    let grid = SpeedGrid::default();
    // Table 3.
    put!(md, "## Table 3: accident vehicle speed on a smooth road\n");
    put!(
        md,
        "Accident speed (km/h) and type (o overturning, s sideslip, r rotation) on the 2.5 km/h grid, climb search.\n"
    );
    let mut table3: Table3 = Vec::new();
    for c in CONVENTIONS {
        for scale in SUSPENSION_SCALES {
            let m = build(&setup(c, scale, RoadClassName::None, 1, None));
            let row: Vec<AccidentSpeed> = GUSTS_MS
                .par_iter()
                .map(|g| accident_speed(&m, *g, &grid, SearchMethod::Climb).expect("runs"))
                .collect();
            table3.push((c, scale, row));
        }
    }
    put!(
        md,
        "| source | suspension | {} |",
        GUSTS_MS.map(|g| format!("{g} m/s")).join(" | ")
    );
    put!(md, "|---|---|{}", "---|".repeat(GUSTS_MS.len()));
    for (scale, row) in PAPER_TABLE3 {
        put!(
            md,
            "| paper | {scale}× | {} |",
            row.map(|(v, t)| format!("{v:.1} {t}")).join(" | ")
        );
    }
    for (c, scale, row) in &table3 {
        put!(
            md,
            "| ours, `{}` | {scale}× | {} |",
            c.name(),
            row.iter().map(cell).collect::<Vec<_>>().join(" | ")
        );
    }
    // Differences from the paper.
    md.push('\n');
    for c in CONVENTIONS {
        let mut miss = Vec::new();
        let mut types = 0;
        for (scale, paper) in PAPER_TABLE3 {
            let ours = &table3
                .iter()
                .find(|(cc, s, _)| *cc == c && *s == scale)
                .expect("computed")
                .2;
            for (o, (v, t)) in ours.iter().zip(paper) {
                miss.push((o.accident_speed_kmh.unwrap_or(f64::NAN) - v).abs());
                types += usize::from(o.accident_type.map(|x| x.code()) != Some(t));
            }
        }
        let (mean, _) = mean_sd(&miss);
        put!(
            md,
            "* `{}` against the paper's 14 points: mean |difference| {mean:.1} km/h, largest {:.1} km/h, {types} accident types differ.",
            c.name(),
            miss.iter().cloned().fold(0.0, f64::max)
        );
    }
    // Ours minus the paper, point by point, with a mark where the accident type differs.
    put!(
        md,
        "\nOurs minus the paper (km/h; `*` where the accident type differs):\n"
    );
    put!(
        md,
        "| convention | suspension | {} |",
        GUSTS_MS.map(|g| format!("{g} m/s")).join(" | ")
    );
    put!(md, "|---|---|{}", "---|".repeat(GUSTS_MS.len()));
    for c in CONVENTIONS {
        for (scale, paper) in PAPER_TABLE3 {
            let ours = &table3
                .iter()
                .find(|(cc, s, _)| *cc == c && *s == scale)
                .expect("computed")
                .2;
            let cells: Vec<String> = ours
                .iter()
                .zip(paper)
                .map(|(o, (v, t))| {
                    let d = o.accident_speed_kmh.unwrap_or(f64::NAN) - v;
                    let mark = if o.accident_type.map(|x| x.code()) == Some(t) {
                        ""
                    } else {
                        "*"
                    };
                    format!("{d:+.1}{mark}")
                })
                .collect();
            put!(md, "| `{}` | {scale}× | {} |", c.name(), cells.join(" | "));
        }
    }
    put!(
        md,
        "\nWhy they differ: the paper's sign figure did not survive, and no single sign convention reproduces all of its \
         Table 3 (SPEC §8); `xu-guo-2003` is the convention closest to it. Doubling every damper roughly halves the miss \
         (SPEC §8), which hints that the paper's damping differed from its printed Table 1; we keep Table 1 as printed. \
         `physical` applies every load in its physical sense and is the one for decisions.\n"
    );
    trend_and_figs_9_10(md, figures, &table3)?;
    Ok(table3)
}

/// Table 3's trend (a softer suspension never raises the accident speed) and Figs. 9–10.
fn trend_and_figs_9_10(md: &mut String, figures: &Path, table3: &Table3) -> Result<(), ReproduceError> {
    // Trend: softer suspension → accident speed non-increasing.
    for c in CONVENTIONS {
        let mut violations = Vec::new();
        for (g, gust) in GUSTS_MS.iter().enumerate() {
            let speeds: Vec<f64> = SUSPENSION_SCALES
                .iter()
                .map(|s| {
                    table3
                        .iter()
                        .find(|(cc, ss, _)| *cc == c && ss == s)
                        .expect("computed")
                        .2[g]
                        .accident_speed_kmh
                        .unwrap_or(f64::INFINITY)
                })
                .collect();
            for w in speeds.windows(2) {
                if w[1] > w[0] {
                    violations.push(format!("{gust} m/s ({:.1} → {:.1})", w[0], w[1]));
                }
            }
        }
        put!(
            md,
            "* Softer suspension → accident speed non-increasing, `{}`: {}.",
            c.name(),
            if violations.is_empty() {
                "holds at every gust speed".to_string()
            } else {
                format!("violated at {}", violations.join(", "))
            }
        );
    }
    let mut fig9 = Chart {
        title: "Accident vehicle speed against gust speed, smooth road (cf. Figs. 9-10)".into(),
        x_label: "gust speed (m/s)".into(),
        y_label: "accident vehicle speed (km/h)".into(),
        ..Default::default()
    };
    for (c, scale, row) in table3 {
        fig9.lines.push(Line {
            label: format!("{scale}× {}", c.name()),
            points: GUSTS_MS
                .iter()
                .zip(row)
                .filter_map(|(g, a)| a.accident_speed_kmh.map(|v| (*g, v)))
                .collect(),
            dashed: *c != Convention::Physical,
            color: None,
            // The accident type at each point, as the paper marks it.
            marks: GUSTS_MS
                .iter()
                .zip(row)
                .filter_map(|(g, a)| Some((*g, a.accident_speed_kmh?, crate::api::render::mark_of(a.accident_type?))))
                .collect(),
        });
    }
    fig9.mark_legend = crate::api::render::accident_legend();
    fig9.legend = crate::plot::Corner::LowerLeft;
    fig9.lines.retain(|l| !l.points.is_empty());
    // Six lines are legible; keep the rigid and normal systems of both conventions plus 0.5×.
    fig9.lines
        .retain(|l| ["100×", "1×", "0.5×"].iter().any(|p| l.label.starts_with(p)));
    write_file(figures.join("accident_speed_smooth.svg"), fig9.to_svg(860, 480)?)?;
    put!(
        md,
        "\n![accident speed against gust speed](figures/accident_speed_smooth.svg)\n"
    );
    Ok(())
}

/// Table 2: the accident speed on rough roads over road seeds, under both readings of the classes.
fn table_2_rough_roads(md: &mut String, seeds: u64, table3: &Table3) -> Result<(), ReproduceError> {
    let grid = SpeedGrid::default();
    // Table 2: roughness.
    put!(md, "## Table 2: accident vehicle speed on rough roads\n");
    put!(
        md,
        "Normal suspension; mean ± standard deviation (and range) over road seeds 1–{seeds}, climb search (`auto`). \
         The class rows read the paper's classes as the paper computed them, 2π weaker than printed (SPEC §6, revision 2: \
         the service's reading); the `literal` rows use the same roads with the printed Ar in the literal form (a custom \
         roughness coefficient), 2π rougher.\n"
    );
    let classes = PAPER_CLASSES;
    put!(
        md,
        "| convention | road | {} |",
        GUSTS_MS.map(|g| format!("{g} m/s")).join(" | ")
    );
    put!(md, "|---|---|{}", "---|".repeat(GUSTS_MS.len()));
    let mut class_means: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for c in CONVENTIONS {
        let smooth = &table3
            .iter()
            .find(|(cc, s, _)| *cc == c && *s == 1.0)
            .expect("computed")
            .2;
        put!(
            md,
            "| `{}` | none | {} |",
            c.name(),
            smooth.iter().map(cell).collect::<Vec<_>>().join(" | ")
        );
        for literal in [false, true] {
            for class in classes {
                let printed = class.printed_coefficient_m3();
                let cases: Vec<(u64, f64)> = (1..=seeds)
                    .flat_map(|s| GUSTS_MS.iter().map(move |g| (s, *g)))
                    .collect();
                let models: Vec<Model> = (1..=seeds)
                    .into_par_iter()
                    .map(|seed| {
                        let s = if literal {
                            setup(c, 1.0, RoadClassName::Custom, seed, Some(printed))
                        } else {
                            setup(c, 1.0, class_name(class), seed, None)
                        };
                        build(&s)
                    })
                    .collect();
                let results: Vec<(u64, f64, AccidentSpeed)> = cases
                    .par_iter()
                    .map(|(seed, g)| {
                        (
                            *seed,
                            *g,
                            accident_speed(&models[(*seed - 1) as usize], *g, &grid, SearchMethod::Auto).expect("runs"),
                        )
                    })
                    .collect();
                let mut cells = Vec::new();
                let mut means = Vec::new();
                for g in GUSTS_MS {
                    let v: Vec<f64> = results
                        .iter()
                        .filter(|r| r.1 == g)
                        .map(|r| r.2.accident_speed_kmh.unwrap_or(f64::NAN))
                        .collect();
                    let (mean, sd) = mean_sd(&v);
                    let (lo, hi) = v
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
                    let o = results
                        .iter()
                        .filter(|r| r.1 == g && r.2.accident_type == Some(AccidentType::Overturning))
                        .count();
                    cells.push(format!("{mean:.1} ± {sd:.1} ({lo:.1}–{hi:.1}; {o}/{} o)", v.len()));
                    means.push((mean, sd / (v.len() as f64).sqrt()));
                }
                let label = format!("{}{}", class.name(), if literal { ", literal" } else { "" });
                put!(md, "| `{}` | {label} | {} |", c.name(), cells.join(" | "));
                class_means.push((format!("{} {label}", c.name()), means));
            }
        }
    }
    md.push('\n');
    let mut exception_classes: Vec<&str> = Vec::new();
    for c in CONVENTIONS {
        for suffix in ["", ", literal"] {
            let smooth = &table3
                .iter()
                .find(|(cc, s, _)| *cc == c && *s == 1.0)
                .expect("computed")
                .2;
            // (mean, standard error) of the next-smoother road; the smooth road has no spread.
            let mut previous: Vec<(f64, f64)> = smooth
                .iter()
                .map(|a| (a.accident_speed_kmh.unwrap_or(f64::INFINITY), 0.0))
                .collect();
            let mut previous_name = "none";
            let mut exceptions = Vec::new();
            for class in classes {
                let key = format!("{} {}{suffix}", c.name(), class.name());
                let m = &class_means.iter().find(|(k, _)| *k == key).expect("computed").1;
                for (g, ((mean, se), (prev, prev_se))) in m.iter().zip(&previous).enumerate() {
                    if mean > prev {
                        exception_classes.push(class.name());
                        let se = (se * se + prev_se * prev_se).sqrt();
                        exceptions.push(format!(
                            "{} above {previous_name} at {} m/s by {:.1} km/h (standard error {se:.1})",
                            class.name(),
                            GUSTS_MS[g],
                            mean - prev
                        ));
                    }
                }
                previous = m.clone();
                previous_name = class.name();
            }
            put!(
                md,
                "* Rougher road → lower mean accident speed, `{}`{suffix}: {}.",
                c.name(),
                if exceptions.is_empty() {
                    "holds at every gust speed (none > very good > good > average)".to_string()
                } else {
                    format!("holds except {}", exceptions.join("; "))
                }
            );
        }
    }
    shifts_from_the_smooth_road(md, table3, &class_means, &exception_classes);
    Ok(())
}

/// How far each rough-road class moves the mean accident speed from the smooth road (Table 3),
/// against the paper's shifts.
fn shifts_from_the_smooth_road(
    md: &mut String,
    table3: &Table3,
    class_means: &[(String, Vec<(f64, f64)>)],
    exception_classes: &[&str],
) {
    // How far each class moves the mean accident speed from the smooth road, over the gusts.
    let mut shifts = Vec::new();
    for c in CONVENTIONS {
        let smooth = &table3
            .iter()
            .find(|(cc, s, _)| *cc == c && *s == 1.0)
            .expect("computed")
            .2;
        for suffix in ["", ", literal"] {
            for class in PAPER_CLASSES {
                let key = format!("{} {}{suffix}", c.name(), class.name());
                let m = &class_means.iter().find(|(k, _)| *k == key).expect("computed").1;
                let d: Vec<f64> = m
                    .iter()
                    .zip(smooth.iter())
                    .map(|((mean, _), a)| mean - a.accident_speed_kmh.unwrap_or(f64::NAN))
                    .collect();
                let (lo, hi) = d
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
                shifts.push(format!("`{}` {}{suffix}: {lo:+.1} to {hi:+.1}", c.name(), class.name()));
            }
        }
    }
    put!(
        md,
        "\nMean accident speed minus the smooth road's, least to most over the seven gusts (km/h): {}.\n\n\
         On a rough road the accident speed depends on where the road's excitation stands at the moment of gust entry, so a \
         single seed says little: judge a road class by many seeds.{}\n",
        shifts.join("; "),
        if !exception_classes.is_empty() && exception_classes.iter().all(|c| *c == "very_good") {
            " The exceptions above are all on the very good road, which moves the mean by little either way."
        } else {
            ""
        }
    );
}

/// Fig. 6 on rough roads: the drop of the lowest tyre-2 contact force.
fn fig_6_rough_roads(md: &mut String, figures: &Path, sims: &[(Convention, Simulation)]) -> Result<(), ReproduceError> {
    // Fig. 6 on rough roads: the drop of the lowest tyre-2 force.
    put!(md, "\n## Roughness and the lowest contact force (Fig. 6)\n");
    put!(
        md,
        "Drop of the lowest tyre-2 contact force in the window against the smooth road, 40 km/h, 20 m/s, normal suspension, \
         `physical`: mean and root-mean-square over road seeds 1–8 and over seeds 1–160, with the printed Ar read literally and \
         as the paper computed it (Ar/2π, the service's reading). The paper's Fig. 6 shows 0.1, 0.7 and 2.7 kN; the reference \
         implementation of SPEC §6 reports 1.3, 3.1, 6.8 kN (literal) and 0.4, 1.0, 2.4 kN (Ar/2π) over its 8 seeds, and \
         over 100 seeds a mean drop of 0.53, 1.70, 4.83 kN (literal) and 0.12, 0.36, 1.17 kN (Ar/2π).\n"
    );
    let smooth_min = sims[0].1.summary.min_contact_force_kn[1];
    put!(
        md,
        "| road | literal: mean, 8 seeds | literal: rms, 8 | literal: mean, 160 | literal: rms, 160 | Ar/2π: mean, 8 | Ar/2π: rms, 8 | Ar/2π: mean, 160 | Ar/2π: rms, 160 | paper |"
    );
    put!(md, "|---|---|---|---|---|---|---|---|---|---|");
    let mut fig6r = Chart {
        title: "Tyre 2 contact force on rough roads, seed 1, 40 km/h, 20 m/s".into(),
        x_label: "time after gust entry (s)".into(),
        y_label: "contact force (kN)".into(),
        x_markers: vec![(0.0, "gust entry".into())],
        ..Default::default()
    };
    let trace = |sim: &Simulation| -> Vec<(f64, f64)> {
        sim.histories
            .time_s
            .iter()
            .zip(&sim.histories.contact_forces_kn[1])
            .map(|(t, f)| (*t, *f))
            .collect()
    };
    fig6r.lines.push(Line {
        label: "smooth".into(),
        points: trace(&sims[0].1),
        dashed: false,
        color: None,
        ..Default::default()
    });
    // Summed |ours − paper| over the three roads: [Ar mean, Ar rms, Ar/2π mean, Ar/2π rms] over 8 seeds.
    let mut miss = [0.0f64; 4];
    for (class, paper) in PAPER_CLASSES.iter().zip([0.1, 0.7, 2.7]) {
        let mut cells = Vec::new();
        for divisor in [1.0, 2.0 * std::f64::consts::PI] {
            let drops: Vec<f64> = (1..=160u64)
                .into_par_iter()
                .map(|seed| {
                    let s = setup(
                        Convention::Physical,
                        1.0,
                        RoadClassName::Custom,
                        seed,
                        Some(class.printed_coefficient_m3() / divisor),
                    );
                    smooth_min
                        - build(&s)
                            .simulate(40.0, 20.0, Recording::default())
                            .expect("runs")
                            .summary
                            .min_contact_force_kn[1]
                })
                .collect();
            for n in [8, 160] {
                let d = &drops[..n];
                let mean = d.iter().sum::<f64>() / n as f64;
                let rms = (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
                cells.push(format!("{mean:.1} | {rms:.1}"));
                if n == 8 {
                    let base = if divisor == 1.0 { 0 } else { 2 };
                    miss[base] += (mean - paper).abs();
                    miss[base + 1] += (rms - paper).abs();
                }
            }
        }
        put!(md, "| {} | {} | {paper} |", class.name(), cells.join(" | "));
        let sim = build(&setup(Convention::Physical, 1.0, class_name(*class), 1, None))
            .simulate(40.0, 20.0, Recording::default())
            .expect("runs");
        fig6r.lines.push(Line {
            label: class.name().replace('_', " "),
            points: trace(&sim),
            dashed: false,
            color: None,
            ..Default::default()
        });
    }
    put!(
        md,
        "\nThe change of the lowest force has both signs from seed to seed (the road may be lifting or pressing the tyre when the \
         gust arrives), so its mean is much smaller than its typical size. The reference's figures lie close to our \
         root-mean-square drop; our mean drop is smaller. Our phases come from our own portable generator, so our seeds are not \
         the reference's roads and only the statistics can be compared. Summed over the three roads, our 8-seed figures miss \
         the paper's by {:.1} (mean) and {:.1} kN (rms) read literally, and by {:.1} and {:.1} kN read as Ar/2π: {}. This is \
         one of the three reasons SPEC §6 (revision 2) gives for reading the paper's classes as the paper computed them; \
         the ISO 8608 classes and custom coefficients keep the literal form, and a user who wants the literal reading of a \
         paper class passes `road: {{class: \"custom\", roughness_coefficient_m3: Ar}}` with the printed Ar.\n",
        miss[0],
        miss[1],
        miss[2],
        miss[3],
        if miss[2] < miss[0] && miss[3] < miss[1] {
            "the Ar/2π roads lie closer to the paper's trend by either measure, so the paper's roughness acted more weakly than the literal form gives"
        } else {
            "neither definition lies closer to the paper's trend by both measures"
        }
    );
    write_file(figures.join("fig6_rough_roads.svg"), fig6r.to_svg(860, 480)?)?;
    put!(md, "![tyre 2 on rough roads](figures/fig6_rough_roads.svg)");
    Ok(())
}
