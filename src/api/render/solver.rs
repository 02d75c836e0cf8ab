//! The solver answers drawn: a run's time histories, and a sweep's accident speeds.

use super::*;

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
    let gust_direction_rad = r.model.gust.direction_deg.to_radians();
    let title = format!(
        "{} km/h, gust {} m/s at {}°: ",
        r.vehicle_speed_kmh, r.gust_speed_ms, r.model.gust.direction_deg
    );
    // Every panel shares the time axis, the gust entry, the driver's reaction and the accident.
    let panel = |subject: &str, y_label: &str, lines, y_markers, legend| Chart {
        title: format!("{title}{subject}"),
        x_label: "time after gust entry (s)".into(),
        y_label: y_label.into(),
        lines,
        x_markers: x_markers.clone(),
        y_markers,
        legend,
        highlight_x_marker: highlight,
        ..Default::default()
    };
    // A limit on a magnitude is drawn at ± its value, labelled once.
    let both_signs = |limit: f64, label: String| vec![(limit, label), (-limit, String::new())];
    let panels = [
        panel(
            "lateral displacements",
            "lateral displacement (m)",
            lines(&[
                (TruckDof::Body(Motion::Sway).label(), "body Yv".into()),
                (TruckDof::AxleSway(Axle::Front).label(), "front axle Ys".into()),
                (TruckDof::TyreSway(vehicle::Corner::One).label(), "tyre 1 Yc1".into()),
            ])?,
            both_signs(c.sideslip_m, format!("sideslip limit ±{} m", c.sideslip_m)),
            Corner::UpperLeft,
        ),
        panel(
            "body rotations",
            "rotation (rad)",
            lines(&[
                (TruckDof::Body(Motion::Roll).label(), "roll φv".into()),
                (TruckDof::Body(Motion::Yaw).label(), "yaw ψv".into()),
                (TruckDof::Body(Motion::Pitch).label(), "pitch θv".into()),
            ])?,
            both_signs(c.rotation_rad, format!("rotation limit ±{} rad", c.rotation_rad)),
            Corner::UpperRight,
        ),
        panel(
            "vertical contact forces",
            "contact force (kN)",
            lines(&vehicle::Corner::ALL.map(|c| {
                let side = if c.is_windward(gust_direction_rad) {
                    "windward"
                } else {
                    "leeward"
                };
                let axle = if c.is_front() { "front" } else { "rear" };
                (
                    contact_force_label(c.contact()),
                    format!("Fv{} {side} {axle}", c.number()),
                )
            }))?,
            vec![(c.overturning_kn, format!("overturning at {} kN", c.overturning_kn))],
            Corner::LowerRight,
        ),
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
    one_panel(&Chart {
        title: "Accident vehicle speed against gust speed".into(),
        x_label: "gust speed Um (m/s)".into(),
        y_label: "accident vehicle speed (km/h)".into(),
        lines,
        mark_legend: accident_legend(),
        legend: Corner::LowerLeft,
        ..Default::default()
    })
}

/// `/sweep` as CSV, one row per combination.
pub fn sweep_csv(r: &SweepResponse) -> String {
    let mut t = Table::with_header(
        "gust_speed_ms,road_class,suspension_scale,damping_scale,accident_speed_kmh,accident_type,last_safe_speed_kmh",
    );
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
