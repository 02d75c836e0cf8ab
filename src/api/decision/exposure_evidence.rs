//! The model's evidence over the cells of a site's exposure ([`crate::model::exposure`]): per
//! class and gust band, over one range of wind directions, the safe and accident speeds of every
//! wind of the cell, and the speeds a policy may post between them searched at the speed itself.

use super::policy_audit::{accident_at, lowest};
use super::roads::Roads;
use super::speed_limits::{SpeedLimitsPlan, assess_over_directions};
use crate::api::error::ApiError;
use crate::model::cost::Work;
use crate::model::exposure::CellEvidence;
use crate::model::policy::smooth_probability;
use crate::model::simulate::Cancel;

/// The worst-case work of [`evidence_over`]: the advisory over `directions`, and a pass over
/// each cell's lattice at each of `speeds` (a grid of one speed, never more than the first).
pub fn evidence_work(plan: &SpeedLimitsPlan, directions: &[[f64; 2]], speeds: usize) -> Work {
    plan.work_over(directions).times(1.0 + speeds as f64)
}

/// The evidence of every cell of `plan`'s ladder over `directions`, `[c][b]`: the safe and
/// accident speeds over every gust of the band and every direction, and each of `speeds_kmh`
/// that these leave open searched at itself. The plan must be of a smooth road.
pub fn evidence_over(
    plan: &SpeedLimitsPlan,
    directions: &[[f64; 2]],
    speeds_kmh: &[f64],
    cancel: &Cancel,
) -> Result<Vec<Vec<CellEvidence>>, ApiError> {
    let assessment = assess_over_directions(plan, directions, cancel)?;
    let roads = Roads::new(&plan.classes[0].1);
    let bands = plan.band_gusts_ms();
    let mut evidence = Vec::with_capacity(plan.classes.len());
    for (c, (_, class)) in plan.classes.iter().enumerate() {
        let mut model = None;
        let mut cells = Vec::with_capacity(bands.len());
        for (b, gust_ms) in bands.iter().enumerate() {
            let assessed = &assessment.directions[c][b];
            let safe_speed_kmh = lowest(assessed.iter().map(|d| d.safe_speed_kmh));
            let accident_speed_kmh = assessed.iter().filter_map(|d| d.binding_speed_kmh).reduce(f64::min);
            let mut searched = Vec::new();
            for &v in speeds_kmh {
                if smooth_probability(v, safe_speed_kmh, accident_speed_kmh).is_some() {
                    continue;
                }
                if model.is_none() {
                    model = Some(roads.model(class, 0, cancel)?.without_road());
                }
                let Some(m) = model.as_ref() else { continue };
                let p = accident_at(m, plan, v, *gust_ms, class.gust.model(), directions)?;
                searched.push((v, p > 0.0));
            }
            cells.push(CellEvidence {
                safe_speed_kmh,
                accident_speed_kmh,
                searched,
            });
        }
        evidence.push(cells);
    }
    Ok(evidence)
}
