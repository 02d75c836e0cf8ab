//! Responses as pictures and tables: SVG charts (through [`crate::plot`], the module the
//! reproduction document draws with) and CSV with a header row whose names carry their units.
//!
//! Charts follow the paper's figures: accident speed against gust speed with the accident type
//! marked at each point (Figs. 9–10), time histories of displacements and contact forces with
//! the gust entry and the accident criteria marked (Figs. 5–8), and, beyond the paper, the
//! restriction table of an advisory as a step chart.

use super::response::{
    AccidentProbabilityResponse, CharacteristicWindResponse, CrossingPoint, CrossingProbabilityResponse,
    SimulateResponse, SpeedLimitsResponse, SweepResponse,
};
use crate::model::accident::AccidentType;
use crate::model::advisory::LimitStatus;
use crate::model::vehicle::{self, Axle, Motion, TruckDof, contact_force_label};
use crate::plot::{Chart, Corner, DrawError, Line, MarkShape, stack_svg};

/// How one response type is drawn and tabulated.
pub struct Renderers<T> {
    pub svg: fn(&T) -> Result<String, RenderError>,
    pub csv: fn(&T) -> String,
}

/// An answer that could not be drawn or tabulated (a bug: every answer can be).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The stored JSON is not the answer type it should be.
    #[error("the answer to draw is not its type's JSON: {0}")]
    NotTheAnswer(String),
    /// A chart names a series the answer does not have.
    #[error("the answer has no series `{0}` to draw")]
    NoSeries(String),
    #[error(transparent)]
    Draw(#[from] DrawError),
}

/// The width of every chart (px); panels are `PANEL_HEIGHT` high.
const WIDTH: u32 = 860;
const PANEL_HEIGHT: u32 = 420;
/// Points per line drawn: longer histories are thinned (every n-th sample, the last kept).
const MAX_POINTS: usize = 2_000;

/// The mark of an accident type: ○ overturning, △ sideslip, × rotation.
pub fn mark_of(t: AccidentType) -> MarkShape {
    match t {
        AccidentType::Overturning => MarkShape::Circle,
        AccidentType::Sideslip => MarkShape::Triangle,
        AccidentType::Rotation => MarkShape::Cross,
    }
}

/// The legend of the accident-type marks.
pub fn accident_legend() -> Vec<(MarkShape, String)> {
    vec![
        (MarkShape::Circle, "overturning".into()),
        (MarkShape::Triangle, "sideslip".into()),
        (MarkShape::Cross, "rotation".into()),
    ]
}

fn thin(time: &[f64], values: &[f64]) -> Vec<(f64, f64)> {
    let stride = time.len().div_ceil(MAX_POINTS).max(1);
    let mut out: Vec<(f64, f64)> = time.iter().zip(values).step_by(stride).map(|(t, v)| (*t, *v)).collect();
    if let (Some(t), Some(v)) = (time.last(), values.last())
        && out.last().map(|p| p.0) != Some(*t)
    {
        out.push((*t, *v));
    }
    out
}

/// A CSV text cell from the client's words (a class name), neutralised when a spreadsheet
/// would run it as a formula (OWASP's rule: a cell that begins with `=`, `+`, `-`, `@`, a tab or
/// a carriage return gets a leading `'`, which spreadsheets show as text). Numbers are written
/// by [`num`], never through here; quoting is the [`Table`]'s.
fn text(s: &str) -> String {
    if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{s}")
    } else {
        s.to_string()
    }
}

/// A CSV table (RFC 4180, by the `csv` crate: a field holding a comma, a quote or a line break
/// is quoted, quotes doubled), a header row and then one record at a time.
struct Table(csv::Writer<Vec<u8>>);

impl Table {
    fn new<S: AsRef<str>>(header: impl IntoIterator<Item = S>) -> Self {
        let mut t = Table(
            csv::WriterBuilder::new()
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(Vec::new()),
        );
        t.row(header);
        t
    }

    /// Writing to memory cannot fail; a record that could not be written would be the writer's bug.
    fn row<S: AsRef<str>>(&mut self, cells: impl IntoIterator<Item = S>) {
        let _ = self.0.write_record(cells.into_iter().map(|c| c.as_ref().to_string()));
    }

    fn finish(self) -> String {
        self.0
            .into_inner()
            .ok()
            .and_then(|bytes| String::from_utf8(bytes).ok())
            .unwrap_or_default()
    }
}

fn num(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

fn kind(t: Option<AccidentType>) -> &'static str {
    t.map_or("", AccidentType::name)
}

/// `/simulate` as three panels: lateral displacements, body rotations, contact forces.
pub fn simulate_svg(r: &SimulateResponse) -> Result<String, RenderError> {
    let t = &r.time_s;
    let c = &r.model.criteria;
    // A series the chart names and the answer lacks is an error, not a line left out.
    let lines = |names: &[(String, String)]| -> Result<Vec<Line>, RenderError> {
        names
            .iter()
            .map(|(key, label)| {
                let v = r.series.get(key).ok_or_else(|| RenderError::NoSeries(key.clone()))?;
                Ok(Line {
                    label: label.clone(),
                    points: thin(t, v),
                    ..Default::default()
                })
            })
            .collect()
    };
    let mut x_markers = vec![
        (0.0, "gust entry".to_string()),
        (c.window_s, format!("driver reacts ({} s)", c.window_s)),
    ];
    let accident = r.summary.accident_time_s.zip(r.summary.accident_type);
    if let Some((at, kind)) = accident {
        x_markers.push((at, format!("{} at {at:.3} s", self::kind(Some(kind)))));
    }
    let highlight = accident.map(|_| 2);
    // Tyres 1, 2 are on the side the paper's crosswind (90°) comes from; a gust blowing toward
    // the vehicle's right (sin β < 0) comes from the side of tyres 3, 4.
    let left_windward = r.model.gust.direction_deg.to_radians().sin() >= 0.0;
    let title = format!(
        "{} km/h, gust {} m/s at {}°: ",
        r.vehicle_speed_kmh, r.gust_speed_ms, r.model.gust.direction_deg
    );
    let panels = [
        Chart {
            title: format!("{title}lateral displacements"),
            x_label: "time after gust entry (s)".into(),
            y_label: "lateral displacement (m)".into(),
            lines: lines(&[
                (TruckDof::Body(Motion::Sway).label(), "body Yv".into()),
                (TruckDof::AxleSway(Axle::Front).label(), "front axle Ys".into()),
                (TruckDof::TyreSway(vehicle::Corner::One).label(), "tyre 1 Yc1".into()),
            ])?,
            x_markers: x_markers.clone(),
            y_markers: vec![
                (c.sideslip_m, format!("sideslip limit ±{} m", c.sideslip_m)),
                (-c.sideslip_m, String::new()),
            ],
            legend: Corner::UpperLeft,
            highlight_x_marker: highlight,
            ..Default::default()
        },
        Chart {
            title: format!("{title}body rotations"),
            x_label: "time after gust entry (s)".into(),
            y_label: "rotation (rad)".into(),
            lines: lines(&[
                (TruckDof::Body(Motion::Roll).label(), "roll φv".into()),
                (TruckDof::Body(Motion::Yaw).label(), "yaw ψv".into()),
                (TruckDof::Body(Motion::Pitch).label(), "pitch θv".into()),
            ])?,
            x_markers: x_markers.clone(),
            y_markers: vec![
                (c.rotation_rad, format!("rotation limit ±{} rad", c.rotation_rad)),
                (-c.rotation_rad, String::new()),
            ],
            legend: Corner::UpperRight,
            highlight_x_marker: highlight,
            ..Default::default()
        },
        Chart {
            title: format!("{title}vertical contact forces"),
            x_label: "time after gust entry (s)".into(),
            y_label: "contact force (kN)".into(),
            lines: lines(&vehicle::Corner::ALL.map(|c| {
                let near = matches!(c, vehicle::Corner::One | vehicle::Corner::Two) == left_windward;
                let side = if near { "windward" } else { "leeward" };
                let axle = if c.is_front() { "front" } else { "rear" };
                (
                    contact_force_label(c.contact()),
                    format!("Fv{} {side} {axle}", c.number()),
                )
            }))?,
            x_markers,
            y_markers: vec![(c.overturning_kn, format!("overturning at {} kN", c.overturning_kn))],
            legend: Corner::LowerRight,
            highlight_x_marker: highlight,
            ..Default::default()
        },
    ];
    Ok(stack_svg(&panels, WIDTH, PANEL_HEIGHT)?)
}

/// `/simulate` as CSV: `time_s` and every series, one row per sample.
pub fn simulate_csv(r: &SimulateResponse) -> String {
    let mut t = Table::new(std::iter::once("time_s").chain(r.series.keys().map(String::as_str)));
    for (k, time) in r.time_s.iter().enumerate() {
        t.row(std::iter::once(time.to_string()).chain(r.series.values().map(|v| v[k].to_string())));
    }
    t.finish()
}

/// `/sweep` as the paper's Figs. 9–10: accident speed against gust speed, one line per road
/// class and suspension, the accident type marked at each point.
pub fn sweep_svg(r: &SweepResponse) -> Result<String, RenderError> {
    let mut lines: Vec<Line> = Vec::new();
    let mut keys: Vec<(&str, f64)> = Vec::new();
    for row in &r.rows {
        let class = row.road_class.name();
        let key = (class, row.suspension_scale);
        let i = match keys.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                keys.push(key);
                let road = if class == "none" { "smooth" } else { class };
                lines.push(Line {
                    label: format!("{road} road, suspension ×{}", row.suspension_scale),
                    ..Default::default()
                });
                lines.len() - 1
            }
        };
        if let Some(v) = row.accident_speed_kmh {
            lines[i].points.push((row.gust_speed_ms, v));
            if let Some(t) = row.accident_type {
                lines[i].marks.push((row.gust_speed_ms, v, mark_of(t)));
            }
        }
    }
    Chart {
        title: "Accident vehicle speed against gust speed".into(),
        x_label: "gust speed Um (m/s)".into(),
        y_label: "accident vehicle speed (km/h)".into(),
        lines,
        mark_legend: accident_legend(),
        legend: Corner::LowerLeft,
        ..Default::default()
    }
    .to_svg(WIDTH, PANEL_HEIGHT)
    .map_err(RenderError::from)
}

/// `/sweep` as CSV, one row per combination.
pub fn sweep_csv(r: &SweepResponse) -> String {
    let mut t = Table::new([
        "gust_speed_ms",
        "road_class",
        "suspension_scale",
        "damping_scale",
        "accident_speed_kmh",
        "accident_type",
        "last_safe_speed_kmh",
    ]);
    for row in &r.rows {
        t.row([
            row.gust_speed_ms.to_string(),
            row.road_class.name().to_string(),
            row.suspension_scale.to_string(),
            row.damping_scale.to_string(),
            num(row.accident_speed_kmh),
            kind(row.accident_type).to_string(),
            num(row.last_safe_speed_kmh),
        ]);
    }
    t.finish()
}

/// `/speed-limits` as a step chart: the posted limit of each class across the gust bands
/// (closed drawn at 0 and marked with a square).
pub fn speed_limits_svg(r: &SpeedLimitsResponse) -> Result<String, RenderError> {
    let unit = r.gust_unit.symbol();
    let sign = r.signage.unit.symbol();
    let mut edges: Vec<f64> = vec![r.table.first().and_then(|row| row.gust_above).unwrap_or(0.0)];
    edges.extend(r.table.iter().map(|row| row.gust_up_to));
    let n_classes = r.table.first().map_or(0, |row| row.limits.len());
    let lines = (0..n_classes)
        .map(|c| {
            let values: Vec<f64> = r
                .table
                .iter()
                .map(|row| match row.limits[c].status {
                    LimitStatus::Closed => 0.0,
                    _ => row.limits[c].limit.unwrap_or(f64::NAN),
                })
                .collect();
            let marks = r
                .table
                .iter()
                .zip(&values)
                .filter(|(row, _)| row.limits[c].status == LimitStatus::Closed)
                .map(|(row, _)| (row.gust_up_to, 0.0, MarkShape::Square))
                .collect();
            Line {
                label: r.table[0].limits[c].class.clone(),
                points: crate::plot::steps(&edges, &values)
                    .into_iter()
                    .filter(|p| p.1.is_finite())
                    .collect(),
                marks,
                ..Default::default()
            }
        })
        .collect();
    let top = r
        .table
        .iter()
        .flat_map(|row| row.limits.iter().filter_map(|l| l.limit))
        .fold(0.0, f64::max);
    Chart {
        title: "Speed limit per vehicle class by gust band".into(),
        x_label: format!("gust speed ({unit})"),
        y_label: format!("posted limit ({sign}); 0 = closed"),
        lines,
        mark_legend: vec![(MarkShape::Square, "closed".into())],
        legend: Corner::LowerLeft,
        y_range: Some((-0.05 * top.max(10.0), 1.12 * top.max(10.0))),
        ..Default::default()
    }
    .to_svg(WIDTH, PANEL_HEIGHT)
    .map_err(RenderError::from)
}

/// `/speed-limits` as CSV: one row per band and class, the restriction table a bridge publishes.
/// With km/h signs the posted limit is one column; with mph signs, a column in each unit.
pub fn speed_limits_csv(r: &SpeedLimitsResponse) -> String {
    // Units in the column names, as everywhere: `ms`, `kmh`, `mph`, `knots`.
    let token = |u: &str| u.replace("m/s", "ms").replace("km/h", "kmh");
    let (unit, sign) = (token(r.gust_unit.symbol()), token(r.signage.unit.symbol()));
    let in_kmh = r.signage.unit == crate::model::advisory::SignUnit::KilometresPerHour;
    let mut header = vec![
        format!("gust_above_{unit}"),
        format!("gust_up_to_{unit}"),
        "design_gust_ms".into(),
        "class".into(),
        "status".into(),
        format!("limit_{sign}"),
    ];
    if !in_kmh {
        header.push("limit_kmh".into());
    }
    header.extend(
        [
            "binding_accident_type",
            "binding_speed_kmh",
            "binding_probability",
            "binding_probability_upper",
            "binding_entries",
            "binding_gust_direction_deg",
            "tightened_by_lower_band",
        ]
        .map(String::from),
    );
    let mut t = Table::new(header);
    for row in &r.table {
        for l in &row.limits {
            let c = l.binding_crossings.as_ref();
            let mut cells = vec![
                num(row.gust_above),
                row.gust_up_to.to_string(),
                row.design_gust_ms.to_string(),
                text(&l.class),
                l.status.name().to_string(),
                num(l.limit),
            ];
            if !in_kmh {
                cells.push(num(l.limit_kmh));
            }
            cells.extend([
                kind(l.binding_accident_type).to_string(),
                num(l.binding_speed_kmh),
                num(c.map(|c| c.probability)),
                num(c.map(|c| c.interval[1])),
                c.map(|c| c.entries.to_string()).unwrap_or_default(),
                l.binding_gust_direction_deg.to_string(),
                l.tightened_by_lower_band.to_string(),
            ]);
            t.row(cells);
        }
    }
    t.finish()
}

/// `/crossing-probability`: P(v) with its 95 % interval, the acceptable probability and the
/// safe speed marked.
pub fn crossing_probability_svg(r: &CrossingProbabilityResponse) -> Result<String, RenderError> {
    let series = |f: fn(&CrossingPoint) -> f64| -> Vec<(f64, f64)> {
        r.probability
            .iter()
            .map(|p| (p.estimate.vehicle_speed_kmh, f(p)))
            .collect()
    };
    let mut x_markers = Vec::new();
    if let Some(v) = r.safe_speed_kmh {
        x_markers.push((v, format!("safe speed {v} km/h")));
    }
    let p0 = r.sampling.acceptable_probability;
    Chart {
        title: format!("Accident probability per crossing, gust {} m/s", r.gust_speed_ms),
        x_label: "vehicle speed v (km/h)".into(),
        y_label: "P(accident) per crossing".into(),
        lines: vec![
            Line {
                label: "P".into(),
                points: series(|p| p.estimate.probability),
                ..Default::default()
            },
            Line {
                label: "95 % interval".into(),
                points: series(|p| p.estimate.interval[1]),
                dashed: true,
                color: Some(1),
                ..Default::default()
            },
            Line {
                label: "".into(),
                points: series(|p| p.estimate.interval[0]),
                dashed: true,
                color: Some(1),
                ..Default::default()
            },
        ],
        x_markers,
        y_markers: vec![(p0, format!("acceptable {} %", p0 * 100.0))],
        legend: Corner::UpperLeft,
        y_range: Some((-0.02, 1.02)),
        ..Default::default()
    }
    .to_svg(WIDTH, PANEL_HEIGHT)
    .map_err(RenderError::from)
}

/// `/crossing-probability` as CSV, one row per grid speed.
pub fn crossing_probability_csv(r: &CrossingProbabilityResponse) -> String {
    let mut t = Table::new([
        "vehicle_speed_kmh",
        "entries",
        "roads",
        "accidents",
        "overturning",
        "sideslip",
        "rotation",
        "probability",
        "interval_low",
        "interval_high",
        "verdict",
        "first_accident_road_seed",
        "first_accident_entry_distance_m",
    ]);
    for p in &r.probability {
        let e = &p.estimate;
        t.row([
            e.vehicle_speed_kmh.to_string(),
            e.entries.to_string(),
            e.roads.to_string(),
            e.accidents.to_string(),
            e.overturning.to_string(),
            e.sideslip.to_string(),
            e.rotation.to_string(),
            e.probability.to_string(),
            e.interval[0].to_string(),
            e.interval[1].to_string(),
            e.verdict.name().to_string(),
            p.first_accident.map(|a| a.road_seed.to_string()).unwrap_or_default(),
            num(p.first_accident.map(|a| a.entry_distance_m)),
        ]);
    }
    t.finish()
}

/// `/characteristic-wind`: the critical gust against vehicle speed, the accident type marked.
pub fn characteristic_wind_svg(r: &CharacteristicWindResponse) -> Result<String, RenderError> {
    let points: Vec<(f64, f64)> = r
        .curve
        .iter()
        .filter_map(|p| p.critical_gust_ms.map(|g| (p.vehicle_speed_kmh, g)))
        .collect();
    let marks = r
        .curve
        .iter()
        .filter_map(|p| Some((p.vehicle_speed_kmh, p.critical_gust_ms?, mark_of(p.accident_type?))))
        .collect();
    Chart {
        title: "Characteristic wind curve".into(),
        x_label: "vehicle speed (km/h)".into(),
        y_label: "lowest gust speed with an accident (m/s)".into(),
        lines: vec![Line {
            label: "critical gust".into(),
            points,
            marks,
            ..Default::default()
        }],
        mark_legend: accident_legend(),
        legend: Corner::LowerLeft,
        ..Default::default()
    }
    .to_svg(WIDTH, PANEL_HEIGHT)
    .map_err(RenderError::from)
}

/// `/characteristic-wind` as CSV.
pub fn characteristic_wind_csv(r: &CharacteristicWindResponse) -> String {
    let mut t = Table::new([
        "vehicle_speed_kmh",
        "critical_gust_ms",
        "accident_type",
        "last_safe_gust_ms",
        "evaluations",
    ]);
    for p in &r.curve {
        t.row([
            p.vehicle_speed_kmh.to_string(),
            num(p.critical_gust_ms),
            kind(p.accident_type).to_string(),
            num(p.last_safe_gust_ms),
            p.evaluations.to_string(),
        ]);
    }
    t.finish()
}

/// `/accident-probability`: the share of roads with an accident at or below each speed (and at
/// each speed, when computed).
pub fn accident_probability_svg(r: &AccidentProbabilityResponse) -> Result<String, RenderError> {
    let mut lines = vec![Line {
        label: "accident speed at or below v".into(),
        points: r
            .probability
            .iter()
            .map(|p| (p.vehicle_speed_kmh, p.share_accident_at_or_below))
            .collect(),
        ..Default::default()
    }];
    if r.probability.iter().all(|p| p.share_accident_at.is_some()) && !r.probability.is_empty() {
        lines.push(Line {
            label: "accident at v".into(),
            points: r
                .probability
                .iter()
                .filter_map(|p| p.share_accident_at.map(|s| (p.vehicle_speed_kmh, s)))
                .collect(),
            dashed: true,
            ..Default::default()
        });
    }
    let x_markers = r
        .quantiles
        .iter()
        .filter_map(|q| {
            q.accident_speed_kmh
                .map(|v| (v, format!("{} % quantile {v} km/h", q.quantile * 100.0)))
        })
        .collect();
    Chart {
        title: format!("{} road realisations, gust {} m/s", r.seeds, r.gust_speed_ms),
        x_label: "vehicle speed v (km/h)".into(),
        y_label: "share of roads".into(),
        lines,
        x_markers,
        y_range: Some((-0.02, 1.02)),
        ..Default::default()
    }
    .to_svg(WIDTH, PANEL_HEIGHT)
    .map_err(RenderError::from)
}

/// `/accident-probability` as CSV, one row per grid speed.
pub fn accident_probability_csv(r: &AccidentProbabilityResponse) -> String {
    let mut t = Table::new(["vehicle_speed_kmh", "share_accident_at_or_below", "share_accident_at"]);
    for p in &r.probability {
        t.row([
            p.vehicle_speed_kmh.to_string(),
            p.share_accident_at_or_below.to_string(),
            num(p.share_accident_at),
        ]);
    }
    t.finish()
}

/// A posting as a chart plots it (km/h; closed is 0, open with no cap is `open_kmh`).
fn posted_kmh(p: &crate::model::advisory::Posting, open_kmh: f64) -> f64 {
    match p.status {
        LimitStatus::Closed => 0.0,
        _ => p.limit_kmh.unwrap_or(open_kmh),
    }
}

/// `/sites/{name}/replay` as a chart: the gust trace with the ladder's band tops, and the posted
/// limit of each class as steps over the record.
pub fn replay_svg(r: &crate::api::sites::ReplayResponse) -> Result<String, RenderError> {
    let gust = Chart {
        title: format!("{}: gust over the record ({} readings)", r.site, r.readings),
        x_label: "hours from the first reading".into(),
        y_label: "gust (m/s)".into(),
        lines: vec![Line {
            label: "gust".into(),
            points: r.trace.iter().map(|p| (p.at_hours, p.gust_ms)).collect(),
            ..Default::default()
        }],
        y_markers: r
            .band_tops_ms
            .iter()
            .map(|t| (*t, format!("band top {t} m/s")))
            .collect(),
        legend: Corner::UpperRight,
        ..Default::default()
    };
    // Open with no cap is drawn above the highest limit posted.
    let highest = r.hours.iter().filter_map(|h| h.posting.limit_kmh).fold(0.0, f64::max);
    let open_kmh = highest + 20.0;
    let mut classes: Vec<&str> = r.hours.iter().map(|h| h.class.as_str()).collect();
    classes.dedup();
    let lines = classes
        .iter()
        .map(|class| {
            let changes: Vec<_> = r.changes.iter().filter(|c| c.class == *class).collect();
            let start = changes
                .first()
                .map(|c| c.from)
                .or_else(|| r.hours.iter().find(|h| h.class == *class).map(|h| h.posting));
            let mut level = start.map_or(open_kmh, |p| posted_kmh(&p, open_kmh));
            let mut points = vec![(0.0, level)];
            for c in changes {
                let at_hours = (c.time_s - r.start_time_s) / 3600.0;
                points.push((at_hours, level));
                level = posted_kmh(&c.to, open_kmh);
                points.push((at_hours, level));
            }
            points.push((r.record_hours, level));
            Line {
                label: (*class).to_string(),
                points,
                ..Default::default()
            }
        })
        .collect();
    let limits = Chart {
        title: format!("{}: posted limit per class (0 = closed; {open_kmh} = open)", r.site),
        x_label: "hours from the first reading".into(),
        y_label: "posted limit (km/h)".into(),
        lines,
        legend: Corner::UpperRight,
        ..Default::default()
    };
    Ok(stack_svg(&[gust, limits], WIDTH, PANEL_HEIGHT)?)
}

/// A posting as a CSV cell: `closed`, `open`, or the limit in km/h.
fn posting_cell(p: &crate::model::advisory::Posting) -> String {
    match (p.status, p.limit_kmh) {
        (LimitStatus::Closed, _) => "closed".into(),
        (LimitStatus::Open, None) => "open".into(),
        (_, Some(l)) => l.to_string(),
        (LimitStatus::Restricted, None) => String::new(),
    }
}

/// `/sites/{name}/replay` as CSV: every change of posting, in order (the hours are in the JSON).
pub fn replay_csv(r: &crate::api::sites::ReplayResponse) -> String {
    let mut t = Table::new([
        "class",
        "time",
        "time_s",
        "from_kmh",
        "to_kmh",
        "gust_ms",
        "direction_from_deg",
    ]);
    for c in &r.changes {
        t.row([
            text(&c.class),
            text(&c.time),
            c.time_s.to_string(),
            posting_cell(&c.from),
            posting_cell(&c.to),
            c.gust_ms.to_string(),
            c.direction_from_deg.to_string(),
        ]);
    }
    t.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_row(cells: &[&str]) -> String {
        let mut t = Table::new(["a", "b"]);
        t.row(cells.iter().map(|c| text(c)));
        t.finish()
    }

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(one_row(&["No. 1", "x"]), "a,b\nNo. 1,x\n");
        assert_eq!(one_row(&["lorry, high-sided", "x"]), "a,b\n\"lorry, high-sided\",x\n");
        assert_eq!(one_row(&["the \"big\" one", "x"]), "a,b\n\"the \"\"big\"\" one\",x\n");
        assert_eq!(one_row(&["two\nlines", "x"]), "a,b\n\"two\nlines\",x\n");
    }

    #[test]
    fn a_csv_field_a_spreadsheet_would_run_is_neutralised() {
        assert_eq!(text("=1+1"), "'=1+1");
        assert_eq!(text("@SUM(A1)"), "'@SUM(A1)");
        assert_eq!(text("-2"), "'-2");
        assert_eq!(text("+x"), "'+x");
        assert_eq!(text("\tx"), "'\tx");
        assert_eq!(text("lorry = 1"), "lorry = 1");
        // Quoted as well when it holds a quote or a comma.
        assert_eq!(
            one_row(&["=HYPERLINK(\"http://x\",\"y\")", "x"]),
            "a,b\n\"'=HYPERLINK(\"\"http://x\"\",\"\"y\"\")\",x\n"
        );
    }

    #[test]
    fn a_series_the_chart_names_and_the_answer_lacks_is_an_error() {
        use crate::api::{Context, error::parse, ops};
        use crate::model::simulate::Cancel;
        let req = parse(br#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": 10}}"#).unwrap();
        let mut r = ops::run_simulate(&ops::plan_simulate(&req, &Context::default()).unwrap(), &Cancel::new()).unwrap();
        assert!(simulate_svg(&r).is_ok());
        r.series.remove("y_c1_m");
        assert_eq!(simulate_svg(&r), Err(RenderError::NoSeries("y_c1_m".into())));
    }

    #[test]
    fn long_histories_are_thinned_keeping_the_last_sample() {
        let t: Vec<f64> = (0..5001).map(f64::from).collect();
        let p = thin(&t, &t);
        assert!(p.len() <= MAX_POINTS + 1);
        assert_eq!(p.last(), Some(&(5000.0, 5000.0)));
        assert_eq!(thin(&t[..10], &t[..10]).len(), 10);
    }
}
