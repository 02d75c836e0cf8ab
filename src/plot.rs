//! SVG line charts, shared by the reproduction document and the service's `format=svg`
//! answers (plotters' SVG backend; nothing is fetched, fonts are the viewer's sans-serif).
//!
//! A [`Chart`] is data: lines, marked points (e.g. the accident type of each point, as in the
//! paper's Figs. 9–10), and vertical and horizontal marker lines (the gust entry, an accident
//! criterion). [`Chart::to_svg`] draws one; [`stack_svg`] draws several stacked in one image.

use plotters::coord::Shift;
use plotters::prelude::*;

/// The shape of a marked point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MarkShape {
    Circle,
    Triangle,
    Cross,
    Square,
}

/// One line of a chart.
#[derive(Debug, Clone, Default)]
pub struct Line {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Draw dashed markers instead of a solid line.
    pub dashed: bool,
    /// Palette index; `None` takes the line's position.
    pub color: Option<usize>,
    /// Points drawn with a shape in the line's colour (e.g. the accident type at each point).
    pub marks: Vec<(f64, f64, MarkShape)>,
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
    /// Legend entries for the mark shapes (e.g. circle = overturning).
    pub mark_legend: Vec<(MarkShape, String)>,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes (upper left by default).
    pub legend: Corner,
    /// Draw the vertical marker with this index in red (e.g. the accident).
    pub highlight_x_marker: Option<usize>,
}

/// A corner of the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Corner {
    UpperRight,
    #[default]
    UpperLeft,
    LowerRight,
    LowerLeft,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// A tick label: at most four decimals, no trailing zeros, and never "-0".
fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { *v };
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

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

/// A chart that plotters could not draw. Its errors are generic over the backend's, so the
/// message is what is kept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the chart could not be drawn: {0}")]
pub struct DrawError(pub String);

impl DrawError {
    fn of(e: impl std::fmt::Display) -> Self {
        DrawError(e.to_string())
    }
}

impl Chart {
    /// Renders the chart as an SVG document.
    pub fn to_svg(&self, width: u32, height: u32) -> Result<String, DrawError> {
        stack_svg(std::slice::from_ref(self), width, height)
    }

    fn draw(&self, area: &DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), DrawError> {
        let (x0, x1) = bounds(
            self.lines
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.0))
                .chain(self.x_markers.iter().map(|m| m.0)),
        );
        let (y0, y1) = self.y_range.unwrap_or_else(|| {
            bounds(
                self.lines
                    .iter()
                    .flat_map(|l| l.points.iter().map(|p| p.1))
                    .chain(self.y_markers.iter().map(|m| m.0)),
            )
        });
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(DrawError::of)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(DrawError::of)?;
        for (k, (x, label)) in self.x_markers.iter().enumerate() {
            let style = if self.highlight_x_marker == Some(k) {
                RGBColor(200, 0, 0).stroke_width(2)
            } else {
                BLACK.mix(0.5).stroke_width(1)
            };
            chart
                .draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 4, 4, style))
                .map_err(DrawError::of)?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        }
        for (y, label) in &self.y_markers {
            let style = RGBColor(120, 120, 120).stroke_width(1);
            let series = chart
                .draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 8, 4, style))
                .map_err(DrawError::of)?;
            // A marker with no label (the second of a ± pair) stays out of the legend.
            if !label.is_empty() {
                series
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
        }
        for (i, line) in self.lines.iter().enumerate() {
            let color = PALETTE[line.color.unwrap_or(i) % PALETTE.len()];
            let style = color.stroke_width(2);
            let series = if line.dashed {
                chart.draw_series(DashedLineSeries::new(line.points.clone(), 6, 3, style))
            } else {
                chart.draw_series(LineSeries::new(line.points.clone(), style))
            };
            let series = series.map_err(DrawError::of)?;
            // A line with no label (the second bound of an interval) stays out of the legend.
            if !line.label.is_empty() {
                series
                    .label(line.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            // One series per shape: each shape is its own element type.
            let at = |want: MarkShape| line.marks.iter().filter(move |m| m.2 == want).map(|&(x, y, _)| (x, y));
            let style = color.stroke_width(2);
            chart
                .draw_series(at(MarkShape::Circle).map(|p| Circle::new(p, 5, style)))
                .map_err(DrawError::of)?;
            chart
                .draw_series(at(MarkShape::Triangle).map(|p| TriangleMarker::new(p, 6, style)))
                .map_err(DrawError::of)?;
            chart
                .draw_series(at(MarkShape::Cross).map(|p| Cross::new(p, 5, style)))
                .map_err(DrawError::of)?;
            chart
                .draw_series(
                    at(MarkShape::Square).map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
                )
                .map_err(DrawError::of)?;
        }
        for (shape, label) in &self.mark_legend {
            // An empty series that only carries the legend entry.
            let entry = chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(DrawError::of)?
                .label(label.clone());
            let style = BLACK.stroke_width(2);
            match shape {
                MarkShape::Circle => entry.legend(move |(x, y)| Circle::new((x + 9, y), 5, style)),
                MarkShape::Triangle => entry.legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, style)),
                MarkShape::Cross => entry.legend(move |(x, y)| Cross::new((x + 9, y), 5, style)),
                MarkShape::Square => {
                    entry.legend(move |(x, y)| Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], style))
                }
            };
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(match self.legend {
                Corner::UpperRight => SeriesLabelPosition::UpperRight,
                Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
                Corner::LowerRight => SeriesLabelPosition::LowerRight,
                Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .draw()
            .map_err(DrawError::of)?;
        Ok(())
    }
}

/// Renders charts stacked top to bottom in one SVG document, each `panel_height` high.
pub fn stack_svg(charts: &[Chart], width: u32, panel_height: u32) -> Result<String, DrawError> {
    let mut svg = String::new();
    {
        let height = panel_height * charts.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(DrawError::of)?;
        let panels = root.split_evenly((charts.len().max(1), 1));
        for (chart, panel) in charts.iter().zip(&panels) {
            chart.draw(panel)?;
        }
        root.present().map_err(DrawError::of)?;
    }
    Ok(svg)
}

/// The points of a step line: `(x_i, y_i)` held until `x_{i+1}` (for gust bands).
pub fn steps(edges: &[f64], values: &[f64]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(values.len() * 2);
    for (i, v) in values.iter().enumerate() {
        if let (Some(a), Some(b)) = (edges.get(i), edges.get(i + 1)) {
            out.push((*a, *v));
            out.push((*b, *v));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_renders_its_title_labels_lines_and_marks() {
        let c = Chart {
            title: "Lateral displacement".into(),
            x_label: "time after gust entry (s)".into(),
            y_label: "Yv (m)".into(),
            lines: vec![Line {
                label: "Yv".into(),
                points: vec![(0.0, 0.0), (0.5, 0.27)],
                marks: vec![(0.5, 0.27, MarkShape::Triangle)],
                ..Default::default()
            }],
            x_markers: vec![(0.0, "gust entry".into())],
            y_markers: vec![(0.5, "sideslip limit".into())],
            mark_legend: vec![(MarkShape::Triangle, "sideslip".into())],
            ..Default::default()
        };
        let svg = c.to_svg(640, 400).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in [
            "Lateral displacement",
            "time after gust entry (s)",
            "Yv (m)",
            "gust entry",
            "sideslip limit",
            "sideslip",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        assert!(svg.contains("<polyline"));
        // The triangle mark is a closed polygon.
        assert!(svg.contains("<polygon"), "{svg}");
    }

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        assert_eq!(tick(&-1e-17), "0");
        assert_eq!(tick(&0.05), "0.05");
        assert_eq!(tick(&130.0), "130");
        assert_eq!(tick(&-0.25), "-0.25");
        assert_eq!(tick(&2.5), "2.5");
    }

    #[test]
    fn stacked_panels_and_step_lines() {
        let c = Chart {
            title: "Panel one".into(),
            ..Default::default()
        };
        let d = Chart {
            title: "Panel two".into(),
            ..Default::default()
        };
        let svg = stack_svg(&[c, d], 600, 300).unwrap();
        assert!(svg.contains("height=\"600\""));
        assert!(svg.contains("Panel one") && svg.contains("Panel two"));
        assert_eq!(
            steps(&[0.0, 10.0, 20.0], &[100.0, 80.0]),
            vec![(0.0, 100.0), (10.0, 100.0), (10.0, 80.0), (20.0, 80.0)]
        );
    }
}
