//! The road realisations an operation samples, each profile generated once and shared.

use std::sync::{Arc, OnceLock};

use crate::api::resolve::ModelSetup;
use crate::api::response::AccidentExample;
use crate::model::ModelError;
use crate::model::crossing::EntryPoint;
use crate::model::road::RoadProfile;
use crate::model::simulate::{Cancel, Model};

/// The road realisations `road.seed + r`, each profile generated once and shared by every
/// speed, class and gust that runs on it.
pub(super) struct Roads<'a> {
    setup: &'a ModelSetup,
    profiles: Vec<OnceLock<Result<Option<Arc<RoadProfile>>, ModelError>>>,
}

impl<'a> Roads<'a> {
    /// Keeps at most this many bytes of profiles (heights and slopes, 16 bytes a point) and at
    /// most [`Self::MAX_KEPT`] of them; further roads are generated on each use. At the default
    /// 16,384 points that is 64 profiles (16 MiB); at `road.points` = 2²⁰, 4.
    const KEPT_BYTES: usize = 64 << 20;
    const MAX_KEPT: usize = 64;

    pub(super) fn new(setup: &'a ModelSetup) -> Self {
        Self {
            setup,
            profiles: (0..Self::kept(setup.road.points)).map(|_| OnceLock::new()).collect(),
        }
    }

    /// How many profiles of `points` points are kept.
    fn kept(points: usize) -> usize {
        (Self::KEPT_BYTES / (16 * points.max(1))).clamp(1, Self::MAX_KEPT)
    }

    fn seed(&self, r: u64) -> u64 {
        self.setup.road.seed.wrapping_add(r)
    }

    fn generate(&self, r: u64) -> Result<Option<Arc<RoadProfile>>, ModelError> {
        let mut s = self.setup.clone();
        s.road.seed = self.seed(r);
        s.road_profile()
    }

    /// The profile of road `r`.
    fn profile(&self, r: u64) -> Result<Option<Arc<RoadProfile>>, ModelError> {
        match self.profiles.get(r as usize) {
            Some(cell) => cell.get_or_init(|| self.generate(r)).clone(),
            None => self.generate(r),
        }
    }

    /// The model of `class` (the same road block as the first) on road `r`.
    pub(super) fn model(&self, class: &ModelSetup, r: u64, cancel: &Cancel) -> Result<Model, ModelError> {
        let mut s = class.clone();
        s.road.seed = self.seed(r);
        Ok(s.build_with_road(self.profile(r)?)?.with_cancel(cancel.clone()))
    }

    /// The `/simulate` settings that rerun an entry point.
    pub(super) fn example(&self, at: Option<EntryPoint>) -> Option<AccidentExample> {
        at.map(|e| AccidentExample {
            road_seed: self.seed(e.road),
            entry_distance_m: e.distance_m,
            road_start_m: self.setup.road.start_m - e.distance_m,
            road_run_in_m: self.setup.road.run_in_m + e.distance_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_road_memo_is_bounded_by_bytes() {
        assert_eq!(Roads::kept(16_384), 64);
        assert_eq!(Roads::kept(1 << 20), 4);
        assert_eq!(Roads::kept(1 << 22), 1);
        for points in [16, 16_384, 100_000, 1 << 20, 1 << 22] {
            assert!(Roads::kept(points) * 16 * points <= (64 << 20).max(16 * points));
        }
    }
}
