//! A bridge's published wind policy, judged against the model cell by cell.
//!
//! Bridges publish their wind rules as ladders: per band of a gust reading (in their own unit,
//! of a gust or of a mean over a stated time) and per vehicle class, a posted limit, a closure,
//! or nothing (the road's normal limit). An owner who must defend such a rule asks of every
//! cell: is the posted speed safe for every wind the band stands for, and by how much?
//!
//! The evidence for one cell is the model's over the whole band and every wind direction: the
//! band's gusts (made design gusts in m/s) times every direction of both carriageways, searched
//! as a site's sector is ([`super::worst_case`]). On a smooth road it gives two grid speeds: the
//! highest with no accident anywhere in the cell (the *safe speed*) and the lowest with one (the
//! *accident speed*); the model's own posting for the band (its margin and signage applied) is
//! the advisory's ([`super::advisory::post_limit`]).
//!
//! # The probability at the posted speed
//!
//! On a smooth road an accident is certain or impossible, and its occurrence only grows with
//! the vehicle speed (the premise of the accident-speed search's bisection), so the probability
//! per crossing at the posted speed `v` is 0 at or below the safe speed and 1 at or above the
//! accident speed ([`smooth_probability`]). Between those two grid speeds the search says
//! nothing, and the cell is searched again at `v` itself: the probability is 1 when any wind
//! of the cell has an accident at `v`.
//!
//! # The verdict ([`judge`])
//!
//! * **unsafe**: the upper end of the probability's interval is above the acceptable
//!   probability (on a smooth road: an accident at the posted speed for some wind of the band);
//! * **stricter than the model needs**: the policy closes the road to the class where the model
//!   posts a limit or none, or posts a limit at least one of the policy's own sign steps below
//!   the speed the model would allow (its safe speed less its margin, before rounding);
//! * **safe** otherwise.
//!
//! Every cell with a posted speed states its *margin*: the model's safe speed less the posted
//! speed (negative where the cell is unsafe).

use serde::{Deserialize, Serialize};

use super::advisory::{LimitStatus, Posting};

/// What a policy posts for one class in one band, in km/h.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Posted {
    /// No wind restriction: the road's normal limit holds.
    Open { normal_limit_kmh: f64 },
    /// A posted limit.
    Limit { limit_kmh: f64 },
    /// The road is closed to the class.
    Closed,
}

impl Posted {
    /// The speed a driver who obeys the sign may drive at (km/h); none where closed.
    pub fn speed_kmh(self) -> Option<f64> {
        match self {
            Posted::Open { normal_limit_kmh } => Some(normal_limit_kmh),
            Posted::Limit { limit_kmh } => Some(limit_kmh),
            Posted::Closed => None,
        }
    }
}

/// What the model found over one cell (a band of gusts × every wind direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    /// The highest grid speed with no accident for any wind of the cell; none when even the
    /// lowest grid speed has one.
    pub safe_speed_kmh: Option<f64>,
    /// The lowest grid speed with an accident for some wind of the cell; none when no grid speed
    /// has one.
    pub accident_speed_kmh: Option<f64>,
    /// The model's own posting for the band (the advisory's margin and signage).
    pub model_posting: Posting,
}

/// The probability of an accident per crossing at `speed_kmh` on a smooth road, when a cell's
/// two grid speeds settle it (module docs): 0 at or below the safe speed, 1 at or above the
/// accident speed; none between them, where the cell must be searched at that speed.
pub fn smooth_probability(speed_kmh: f64, safe_speed_kmh: Option<f64>, accident_speed_kmh: Option<f64>) -> Option<f64> {
    if safe_speed_kmh.is_some_and(|s| speed_kmh <= s) {
        Some(0.0)
    } else if accident_speed_kmh.is_some_and(|a| speed_kmh >= a) {
        Some(1.0)
    } else {
        // Between the two grid speeds, or above a grid whose every speed was safe.
        None
    }
}

/// A cell's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CellVerdict {
    /// The accident probability at the posted speed is above the acceptable one.
    Unsafe,
    /// Acceptable, and no stricter than the model needs.
    Safe,
    /// Acceptable, and stricter than the model needs by at least a sign step (or closed where
    /// the model posts a limit or none).
    Stricter,
}

impl CellVerdict {
    /// The verdict as written in answers.
    pub fn name(self) -> &'static str {
        match self {
            CellVerdict::Unsafe => "unsafe",
            CellVerdict::Safe => "safe",
            CellVerdict::Stricter => "stricter",
        }
    }
}

/// A cell judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judgement {
    pub verdict: CellVerdict,
    /// The model's safe speed less the posted speed (km/h); none where the policy closes the
    /// road or the model has no safe speed.
    pub margin_kmh: Option<f64>,
}

/// Judges one cell (module docs): `probability_interval` is the 95 % interval of the accident
/// probability per crossing at the posted speed (both ends equal on a smooth road; ignored where
/// the policy closes the road), `acceptable` the acceptable probability, `sign_step_kmh` the
/// policy's sign step.
pub fn judge(
    posted: Posted,
    evidence: &Evidence,
    probability_interval: [f64; 2],
    acceptable: f64,
    sign_step_kmh: f64,
) -> Judgement {
    let Some(speed_kmh) = posted.speed_kmh() else {
        let verdict = if evidence.model_posting.status == LimitStatus::Closed {
            CellVerdict::Safe
        } else {
            CellVerdict::Stricter
        };
        return Judgement {
            verdict,
            margin_kmh: None,
        };
    };
    let margin_kmh = evidence.safe_speed_kmh.map(|s| s - speed_kmh);
    let verdict = if probability_interval[1] > acceptable {
        CellVerdict::Unsafe
    } else {
        // The speed the model would allow: its safe speed under its margin, before rounding
        // (none where it closes the road, which an acceptable posted speed cannot be stricter
        // than).
        let allowed_kmh = match evidence.model_posting.status {
            LimitStatus::Closed => None,
            _ => evidence.model_posting.safe_speed_kmh,
        };
        let stricter = matches!(posted, Posted::Limit { .. })
            && allowed_kmh.is_some_and(|a| speed_kmh + sign_step_kmh <= a + 1e-9);
        if stricter {
            CellVerdict::Stricter
        } else {
            CellVerdict::Safe
        }
    };
    Judgement { verdict, margin_kmh }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn posting(status: LimitStatus, limit_kmh: Option<f64>, safe_speed_kmh: Option<f64>) -> Posting {
        Posting {
            status,
            limit: limit_kmh,
            limit_kmh,
            safe_speed_kmh,
        }
    }

    /// Safe at 70, an accident at 72.5 for some wind; the model (5 km/h margin, 10 km/h signs)
    /// posts 60 with 65 allowed.
    fn evidence() -> Evidence {
        Evidence {
            safe_speed_kmh: Some(70.0),
            accident_speed_kmh: Some(72.5),
            model_posting: posting(LimitStatus::Restricted, Some(60.0), Some(65.0)),
        }
    }

    #[test]
    fn the_smooth_road_probability_is_settled_outside_the_grid_step() {
        // Safe at 70, an accident at 72.5 for some wind.
        let p = |v| smooth_probability(v, Some(70.0), Some(72.5));
        assert_eq!(
            (p(40.0), p(70.0), p(71.0), p(72.5), p(112.7)),
            (Some(0.0), Some(0.0), None, Some(1.0), Some(1.0))
        );
        // Closed from the lowest grid speed: every speed on the grid has an accident.
        let closed = |v| smooth_probability(v, None, Some(10.0));
        assert_eq!((closed(10.0), closed(5.0)), (Some(1.0), None));
        // Open: every grid speed up to 200 is safe.
        assert_eq!(smooth_probability(112.7, Some(200.0), None), Some(0.0));
        assert_eq!(smooth_probability(201.0, Some(200.0), None), None);
    }

    #[test]
    fn a_posted_speed_with_an_accident_is_unsafe_with_a_negative_margin() {
        let j = judge(Posted::Limit { limit_kmh: 80.0 }, &evidence(), [1.0, 1.0], 0.01, 10.0);
        assert_eq!(j.verdict, CellVerdict::Unsafe);
        assert_eq!(j.margin_kmh, Some(-10.0));
        let open = judge(
            Posted::Open {
                normal_limit_kmh: 112.7,
            },
            &evidence(),
            [1.0, 1.0],
            0.01,
            10.0,
        );
        assert_eq!(open.verdict, CellVerdict::Unsafe);
    }

    #[test]
    fn a_limit_a_sign_step_below_what_the_model_allows_is_stricter() {
        let e = evidence();
        // 55 + 10 = 65 ≤ 65 allowed: the model would post a step more.
        let j = judge(Posted::Limit { limit_kmh: 55.0 }, &e, [0.0, 0.0], 0.01, 10.0);
        assert_eq!(j.verdict, CellVerdict::Stricter);
        assert_eq!(j.margin_kmh, Some(15.0));
        // 60 + 10 > 65: safe, 10 km/h below the safe speed.
        let j = judge(Posted::Limit { limit_kmh: 60.0 }, &e, [0.0, 0.0], 0.01, 10.0);
        assert_eq!(j.verdict, CellVerdict::Safe);
        assert_eq!(j.margin_kmh, Some(10.0));
        // Within the model's own margin and still without an accident: safe, margin 2.
        let j = judge(Posted::Limit { limit_kmh: 68.0 }, &e, [0.0, 0.0], 0.01, 10.0);
        assert_eq!((j.verdict, j.margin_kmh), (CellVerdict::Safe, Some(2.0)));
    }

    #[test]
    fn a_closure_is_stricter_unless_the_model_closes_too() {
        let j = judge(Posted::Closed, &evidence(), [0.0, 0.0], 0.01, 10.0);
        assert_eq!((j.verdict, j.margin_kmh), (CellVerdict::Stricter, None));
        let closed = Evidence {
            model_posting: posting(LimitStatus::Closed, None, None),
            ..evidence()
        };
        assert_eq!(
            judge(Posted::Closed, &closed, [1.0, 1.0], 0.01, 10.0).verdict,
            CellVerdict::Safe
        );
    }

    #[test]
    fn an_open_road_is_never_stricter_than_the_model() {
        let open_model = Evidence {
            safe_speed_kmh: Some(200.0),
            accident_speed_kmh: None,
            model_posting: posting(LimitStatus::Open, None, Some(200.0)),
        };
        let j = judge(
            Posted::Open {
                normal_limit_kmh: 112.7,
            },
            &open_model,
            [0.0, 0.0],
            0.01,
            16.09,
        );
        assert_eq!(j.verdict, CellVerdict::Safe);
    }

    #[test]
    fn the_interval_s_upper_end_decides_on_a_rough_road() {
        let e = evidence();
        let j = judge(Posted::Limit { limit_kmh: 60.0 }, &e, [0.002, 0.012], 0.01, 10.0);
        assert_eq!(j.verdict, CellVerdict::Unsafe);
        let j = judge(Posted::Limit { limit_kmh: 60.0 }, &e, [0.0, 0.009], 0.01, 10.0);
        assert_eq!(j.verdict, CellVerdict::Safe);
    }
}
