//! The decision answers drawn: the restriction table, P(v) per crossing, the characteristic wind
//! curve and the distribution of the accident speed over roads.

use super::*;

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
    one_panel(&Chart {
        title: "Speed limit per vehicle class by gust band".into(),
        x_label: format!("gust speed ({unit})"),
        y_label: format!("posted limit ({sign}); 0 = closed"),
        lines,
        mark_legend: vec![(MarkShape::Square, "closed".into())],
        legend: Corner::LowerLeft,
        y_range: Some((-0.05 * top.max(10.0), 1.12 * top.max(10.0))),
        ..Default::default()
    })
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
    one_panel(&Chart {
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
    })
}

/// `/crossing-probability` as CSV, one row per grid speed.
pub fn crossing_probability_csv(r: &CrossingProbabilityResponse) -> String {
    let mut t = Table::with_header(
        "vehicle_speed_kmh,entries,roads,accidents,overturning,sideslip,rotation,probability,interval_low,interval_high,verdict,first_accident_road_seed,first_accident_entry_distance_m",
    );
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
    one_panel(&Chart {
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
    })
}

/// `/characteristic-wind` as CSV.
pub fn characteristic_wind_csv(r: &CharacteristicWindResponse) -> String {
    let mut t = Table::with_header("vehicle_speed_kmh,critical_gust_ms,accident_type,last_safe_gust_ms,evaluations");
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
    one_panel(&Chart {
        title: format!("{} road realisations, gust {} m/s", r.seeds, r.gust_speed_ms),
        x_label: "vehicle speed v (km/h)".into(),
        y_label: "share of roads".into(),
        lines,
        x_markers,
        y_range: Some((-0.02, 1.02)),
        ..Default::default()
    })
}

/// `/accident-probability` as CSV, one row per grid speed.
pub fn accident_probability_csv(r: &AccidentProbabilityResponse) -> String {
    let mut t = Table::with_header("vehicle_speed_kmh,share_accident_at_or_below,share_accident_at");
    for p in &r.probability {
        t.row([
            p.vehicle_speed_kmh.to_string(),
            p.share_accident_at_or_below.to_string(),
            num(p.share_accident_at),
        ]);
    }
    t.finish()
}
