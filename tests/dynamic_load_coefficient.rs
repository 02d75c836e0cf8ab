//! The dynamic load coefficient of each tyre (σ(Fv)/FG), against the figures docs/model.md §6 quotes
//! for the paper's truck at 60 km/h over 10 s and 5 seeds, under both readings of the roads.

use crate::common;

use gustlimit::model::accident::Criteria;
use gustlimit::model::road::{RoadClass, RoadSpec};
use gustlimit::model::simulate::Recording;

/// Each tyre's dynamic load coefficient over 10 s without wind at 60 km/h (the run-in of a
/// run whose gust is 0), seeds 1–5.
fn coefficients(ar: f64) -> Vec<[f64; 4]> {
    let speed_kmh = 60.0;
    let run_in_m = 10.0 * speed_kmh / 3.6;
    (1..=5)
        .map(|seed| {
            let road = RoadSpec {
                roughness_coefficient_m3: ar,
                seed,
                // The profile starts before the 10 s run-in.
                start_m: -run_in_m - 20.0,
                ..RoadSpec::default()
            };
            let m = common::truck(Some(road), Criteria::default(), run_in_m);
            let s = m
                .simulate(
                    speed_kmh,
                    0.0,
                    Recording {
                        decimation: 1,
                        include_run_in: true,
                    },
                )
                .unwrap();
            // The summary's figure against one computed here from the force histories.
            let dlc = s.summary.dynamic_load_coefficient.run_in.unwrap();
            let n_e = s.summary.gust_entry_sample;
            for (i, c) in m.system().contacts.iter().enumerate() {
                let f: Vec<f64> = s.histories.contact_forces_kn[i][..=n_e]
                    .iter()
                    .map(|f| f * 1000.0)
                    .collect();
                let mean = f.iter().sum::<f64>() / f.len() as f64;
                let var = f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / f.len() as f64;
                let direct = var.sqrt() / c.static_load_n;
                assert!((dlc[i] - direct).abs() < 1e-9, "tyre {}: {} vs {direct}", i + 1, dlc[i]);
            }
            [dlc[0], dlc[1], dlc[2], dlc[3]]
        })
        .collect()
}

fn mean_and_rear_max(c: &[[f64; 4]]) -> (f64, f64) {
    let mean = c.iter().flatten().sum::<f64>() / (4 * c.len()) as f64;
    // Tyres 2 and 4 are the rear ones.
    let rear = c.iter().flat_map(|t| [t[1], t[3]]).fold(0.0, f64::max);
    (mean, rear)
}

#[test]
fn the_dynamic_load_coefficients_are_those_spec_section_6_quotes() {
    // docs/model.md §6: paper reading 0.04 / 0.075 / 0.15 on average (rear tyres up to 0.05 / 0.11 /
    // 0.22); literal reading 0.09 / 0.19 / 0.38 (rear up to 0.5 on the average road).
    for (class, mean_paper, rear_paper, mean_literal) in [
        (RoadClass::VeryGood, 0.04, 0.05, 0.09),
        (RoadClass::Good, 0.075, 0.11, 0.19),
        (RoadClass::Average, 0.15, 0.22, 0.38),
    ] {
        let (mean, rear) = mean_and_rear_max(&coefficients(class.roughness_coefficient_m3()));
        let (literal, _) = mean_and_rear_max(&coefficients(class.printed_coefficient_m3()));
        eprintln!("{class:?}: paper {mean:.3} (rear up to {rear:.3}), literal {literal:.3}");
        assert!((mean / mean_paper - 1.0).abs() < 0.15, "{class:?}: {mean}");
        assert!((rear / rear_paper - 1.0).abs() < 0.2, "{class:?}: rear {rear}");
        assert!(
            (literal / mean_literal - 1.0).abs() < 0.15,
            "{class:?}: literal {literal}"
        );
        // The two readings are 2π apart in PSD, √(2π) in amplitude; the model is linear
        // without wind.
        assert!((literal / mean - (2.0 * std::f64::consts::PI).sqrt()).abs() < 1e-6);
    }
}
