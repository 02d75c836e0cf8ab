//! SVG line charts, shared by the reproduction document (and, later, the service).

use plotters::prelude::*;

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Line {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Draw dashed markers instead of a solid line.
    pub dashed: bool,
    /// Palette index; `None` takes the line's position.
    pub color: Option<usize>,
}

/// A chart: title, axis labels with units, lines, and vertical marker lines (e.g. the gust entry).
#[derive(Debug, Clone, Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    /// Vertical lines at these x positions, with labels.
    pub x_markers: Vec<(f64, String)>,
    /// Horizontal lines at these y positions, with labels (e.g. an accident threshold).
    pub y_markers: Vec<(f64, String)>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-3) * 0.1
    };
    (lo - pad, hi + pad)
}

impl Chart {
    /// Renders the chart as an SVG document.
    pub fn to_svg(&self, width: u32, height: u32) -> Result<String, String> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            let (x0, x1) = bounds(
                self.lines
                    .iter()
                    .flat_map(|l| l.points.iter().map(|p| p.0))
                    .chain(self.x_markers.iter().map(|m| m.0)),
            );
            let (y0, y1) = bounds(
                self.lines
                    .iter()
                    .flat_map(|l| l.points.iter().map(|p| p.1))
                    .chain(self.y_markers.iter().map(|m| m.0)),
            );
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(42)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(|e| e.to_string())?;
            for (x, label) in &self.x_markers {
                let style = BLACK.mix(0.5).stroke_width(1);
                chart
                    .draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 4, 4, style))
                    .map_err(|e| e.to_string())?
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            for (y, label) in &self.y_markers {
                let style = RGBColor(120, 120, 120).stroke_width(1);
                chart
                    .draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 8, 4, style))
                    .map_err(|e| e.to_string())?
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            for (i, line) in self.lines.iter().enumerate() {
                let color = PALETTE[line.color.unwrap_or(i) % PALETTE.len()];
                let style = color.stroke_width(2);
                let series = if line.dashed {
                    chart.draw_series(DashedLineSeries::new(line.points.clone(), 6, 3, style))
                } else {
                    chart.draw_series(LineSeries::new(line.points.clone(), style))
                };
                series
                    .map_err(|e| e.to_string())?
                    .label(line.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())?;
        }
        Ok(svg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_renders_its_title_labels_and_lines() {
        let c = Chart {
            title: "Lateral displacement".into(),
            x_label: "time after gust entry (s)".into(),
            y_label: "Yv (m)".into(),
            lines: vec![Line {
                label: "Yv".into(),
                points: vec![(0.0, 0.0), (0.5, 0.27)],
                dashed: false,
                color: None,
            }],
            x_markers: vec![(0.0, "gust entry".into())],
            y_markers: vec![(0.5, "sideslip limit".into())],
        };
        let svg = c.to_svg(640, 400).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in [
            "Lateral displacement",
            "time after gust entry (s)",
            "Yv (m)",
            "gust entry",
            "sideslip limit",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        assert!(svg.contains("<polyline"));
    }
}
