//! The paper's figures and the independent implementation's results (docs/model.md §9), read from the file the
//! tests read (`tests/data/xu_guo_2003_reference.json`: the figures of docs/model.md §9, the
//! independent implementation's and the paper's printed ones). The file is compiled in, so the
//! reproduction needs nothing at run time, and one copy of each figure serves both.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::model::accident::AccidentType;

/// The reference file as compiled in.
const FILE: &str = include_str!("../../tests/data/xu_guo_2003_reference.json");

/// The reference file, typed.
#[derive(Debug, Deserialize)]
pub struct Reference {
    pub natural_frequencies_hz: Frequencies,
    pub time_history_40kmh_20ms_normal_smooth_end_of_window: TimeHistories,
    pub accident_speed_smooth_road: SmoothRoad,
    pub paper_printed: PaperPrinted,
}

impl Reference {
    /// Parses the compiled-in file.
    pub fn load() -> Result<Self, serde_json::Error> {
        serde_json::from_str(FILE)
    }
}

/// The systems of the natural-frequency table (the reference's frequencies are the tests').
#[derive(Debug, Deserialize)]
pub struct Frequencies {
    /// The suspension scales of systems No. 1–5.
    pub suspension_scales: Vec<f64>,
}

/// The reference implementation's values at the end of the window, 40 km/h, 20 m/s gust.
#[derive(Debug, Deserialize)]
pub struct TimeHistories {
    pub physical: EndOfWindow,
    #[serde(rename = "xu-guo-2003")]
    pub xu_guo_2003: EndOfWindow,
}

/// One convention's values at the end of the window.
#[derive(Debug, Deserialize)]
pub struct EndOfWindow {
    pub yv_m: f64,
    pub ys_front_m: f64,
    pub yc1_m: f64,
    pub yaw_rad: f64,
    pub roll_rad: f64,
    pub peak_abs_zv_m: f64,
    pub min_contact_force_kn: Vec<f64>,
}

/// Table 3's setting and the paper's rows.
#[derive(Debug, Deserialize)]
pub struct SmoothRoad {
    /// The gust speeds of Table 3 (m/s).
    pub gust_speeds_ms: Vec<f64>,
    /// The paper's Table 3 by suspension scale (`"100"`, `"1"`): accident speed and type per gust.
    paper_table3: BTreeMap<String, Vec<(f64, AccidentType)>>,
}

impl SmoothRoad {
    /// The paper's Table 3 rows as (suspension scale, accident speed and type per gust), stiffest
    /// suspension first, as the paper prints them.
    pub fn paper_table3(&self) -> Vec<(f64, &[(f64, AccidentType)])> {
        let mut rows: Vec<(f64, &[(f64, AccidentType)])> = self
            .paper_table3
            .iter()
            .filter_map(|(scale, row)| Some((scale.parse().ok()?, row.as_slice())))
            .collect();
        rows.sort_by(|a, b| b.0.total_cmp(&a.0));
        rows
    }
}

/// The paper's printed values (docs/model.md §9).
#[derive(Debug, Deserialize)]
pub struct PaperPrinted {
    pub natural_frequencies_hz: PrintedFrequencies,
    pub static_tyre_loads_kn: FrontRear,
    pub time_history_40kmh_20ms_normal_smooth_end_of_window: PrintedEndOfWindow,
    /// Fig. 6's drop of tyre 2's lowest contact force per paper road class (kN).
    pub fig6_lowest_force_drop_kn: PaperRoads,
}

#[derive(Debug, Deserialize)]
pub struct PrintedFrequencies {
    pub lateral_tyres_held: Vec<f64>,
    pub vertical: Vec<f64>,
}

#[derive(Debug, Deserialize)]
pub struct FrontRear {
    pub front: f64,
    pub rear: f64,
}

#[derive(Debug, Deserialize)]
pub struct PrintedEndOfWindow {
    pub yv_m: f64,
    pub ys_front_m: f64,
    pub yc1_m: f64,
    pub yaw_rad: f64,
    pub peak_abs_zv_mm: f64,
    pub lowest_contact_force_kn: f64,
    pub lowest_contact_force_tyre: usize,
}

/// A value per paper road class (Table 2).
#[derive(Debug, Deserialize)]
pub struct PaperRoads {
    pub very_good: f64,
    pub good: f64,
    pub average: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_parses_and_holds_both_rows_of_table_3() {
        let r = Reference::load().unwrap();
        let rows = r.accident_speed_smooth_road.paper_table3();
        let scales: Vec<f64> = rows.iter().map(|r| r.0).collect();
        assert_eq!(scales, [100.0, 1.0]);
        for (_, row) in rows {
            assert_eq!(row.len(), r.accident_speed_smooth_road.gust_speeds_ms.len());
        }
        assert_eq!(r.natural_frequencies_hz.suspension_scales.len(), 5);
        assert_eq!(r.paper_printed.natural_frequencies_hz.vertical[0], 18.60);
    }
}
