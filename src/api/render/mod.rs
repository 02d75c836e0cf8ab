//! Responses as pictures and tables: SVG charts (through [`crate::plot`], the module the
//! reproduction document draws with) and CSV with a header row whose names carry their units.
//!
//! Charts follow the paper's figures: accident speed against gust speed with the accident type
//! marked at each point (Figs. 9–10), time histories of displacements and contact forces with
//! the gust entry and the accident criteria marked (Figs. 5–8), and, beyond the paper, the
//! restriction table of an advisory as a step chart.
//!
//! This file holds what every answer's drawing shares (the chart size, thinning, CSV cells and
//! the accident marks); the drawings are by subject: `solver` (`/simulate`, `/sweep`) and
//! `decision` (the probability, wind-curve and speed-limit answers). A site's replay is drawn
//! in `crate::api::sites` with these pieces.

mod decision;
mod solver;

pub use decision::*;
pub use solver::*;

use super::response::{
    AccidentProbabilityResponse, CharacteristicWindResponse, CrossingPoint, CrossingProbabilityResponse,
    SimulateResponse, SpeedLimitsResponse, SweepResponse,
};
pub use crate::api::error::RenderError;
use crate::model::accident::AccidentType;
use crate::model::advisory::LimitStatus;
use crate::model::vehicle::{self, Axle, Motion, TruckDof, contact_force_label};
use crate::plot::{Chart, Corner, Line, MarkShape, stack_svg};

/// How one response type is drawn and tabulated.
pub struct Renderers<T> {
    pub svg: fn(&T) -> Result<String, RenderError>,
    pub csv: fn(&T) -> String,
}

/// The width of every chart (px); panels are `PANEL_HEIGHT` high.
pub const WIDTH: u32 = 860;
/// The height of one panel of a chart (px).
pub const PANEL_HEIGHT: u32 = 420;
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

/// A chart drawn alone, as every answer but `/simulate` (which stacks three panels) is drawn.
fn one_panel(chart: &Chart) -> Result<String, RenderError> {
    chart.to_svg(WIDTH, PANEL_HEIGHT).map_err(RenderError::from)
}

/// A CSV text cell from the client's words (a class name), neutralised when a spreadsheet
/// would run it as a formula. OWASP's CSV injection guidance: a cell that begins with `=`, `+`,
/// `-`, `@`, a tab or a carriage return gets a leading `'`, which spreadsheets show as text.
/// Spreadsheets also trim what comes first and read other forms of those characters, so the
/// cell is judged by its first character after any white space (spaces, NBSP, line feeds),
/// quotes and fullwidth forms folded: a cell beginning ` =`, `\u{a0}=`, `\n=`, `"=` or `＝`
/// (U+FF1D; likewise `＋`, `－`, `＠`) is neutralised too. Numbers are written by [`num`], never
/// through here; quoting is the [`Table`]'s.
pub fn text(s: &str) -> String {
    let first = s
        .chars()
        .find(|c| !(c.is_whitespace() || matches!(c, '"' | '\'')) || matches!(c, '\t' | '\r'));
    let runs = match first {
        Some('=' | '+' | '-' | '@' | '\t' | '\r') => true,
        // The fullwidth forms (U+FF1D, U+FF0B, U+FF0D, U+FF20) and the minus sign.
        Some('\u{ff1d}' | '\u{ff0b}' | '\u{ff0d}' | '\u{ff20}' | '\u{2212}') => true,
        _ => false,
    };
    if runs { format!("'{s}") } else { s.to_string() }
}

/// A CSV table (RFC 4180, by the `csv` crate: a field holding a comma, a quote or a line break
/// is quoted, quotes doubled), a header row and then one record at a time.
pub struct Table(csv::Writer<Vec<u8>>);

impl Table {
    /// A table whose header row is `header`.
    pub fn new<S: AsRef<str>>(header: impl IntoIterator<Item = S>) -> Self {
        let mut t = Table(
            csv::WriterBuilder::new()
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(Vec::new()),
        );
        t.row(header);
        t
    }

    /// A table whose header row is `header`, its names comma-separated as they will be written.
    pub fn with_header(header: &str) -> Self {
        Self::new(header.split(','))
    }

    /// Writing to memory cannot fail; a record that could not be written would be the writer's bug.
    pub fn row<S: AsRef<str>>(&mut self, cells: impl IntoIterator<Item = S>) {
        let _ = self.0.write_record(cells.into_iter().map(|c| c.as_ref().to_string()));
    }

    /// The table as text.
    pub fn finish(self) -> String {
        self.0
            .into_inner()
            .ok()
            .and_then(|bytes| String::from_utf8(bytes).ok())
            .unwrap_or_default()
    }
}

/// A CSV number cell; empty for none.
pub fn num(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

fn kind(t: Option<AccidentType>) -> &'static str {
    t.map_or("", AccidentType::name)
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
        // Led by white space, a quote, or in fullwidth form: a spreadsheet still runs them.
        for formula in [
            " =1+1",
            "\u{a0}=1",
            "\n=1",
            "\"=1",
            "'=1",
            "\u{ff1d}1+1",
            "\u{ff0b}1",
            "\u{ff20}A1",
            "  \t x",
        ] {
            assert_eq!(text(formula), format!("'{formula}"), "{formula:?}");
        }
        assert_eq!(text(" lorry"), " lorry");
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
