//! A site's replay drawn: the gust trace with the band tops and each class's posted limit over
//! the record, and its changes as CSV.

use crate::api::render::*;
use crate::model::advisory::LimitStatus;
use crate::plot::{Chart, Corner, Line, stack_svg};

/// A posting as a chart plots it (km/h; closed is 0, open with no cap is `open_kmh`).
fn posted_kmh(p: &crate::model::advisory::Posting, open_kmh: f64) -> f64 {
    match p.status {
        LimitStatus::Closed => 0.0,
        _ => p.limit_kmh.unwrap_or(open_kmh),
    }
}

/// `/sites/{name}/replay` as a chart: the gust trace with the ladder's band tops, and the posted
/// limit of each class as steps over the record.
pub fn replay_svg(r: &super::ReplayResponse) -> Result<String, RenderError> {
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
pub(super) fn posting_cell(p: &crate::model::advisory::Posting) -> String {
    match (p.status, p.limit_kmh) {
        (LimitStatus::Closed, _) => "closed".into(),
        (LimitStatus::Open, None) => "open".into(),
        (_, Some(l)) => l.to_string(),
        (LimitStatus::Restricted, None) => String::new(),
    }
}

/// `/sites/{name}/replay` as CSV: every change of posting, in order (the hours are in the JSON).
pub fn replay_csv(r: &super::ReplayResponse) -> String {
    let mut t = Table::with_header("class,time,time_s,from_kmh,to_kmh,gust_ms,direction_from_deg");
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
