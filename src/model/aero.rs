//! Wind loads of a crosswind gust (SPEC §5, §8).
//!
//! The vehicle at speed `Uv` meets a wind `Um` perpendicular to the road; the relative wind is
//! `UR = sqrt(Um² + Uv²)` at yaw angle `ψw = atan(Um/Uv)`, and with `q = ½ ρ UR² Af` the loads are
//! side force `q·CS`, lift `q·CL`, rolling moment `q·CR·hv`, pitching moment `q·CP·hv` and
//! yawing moment `q·CY·hv`. Drag acts along x, which is not a DOF.
//!
//! The senses in which these act depend on a sign convention the paper's figure does not
//! preserve; [`Convention`] names the two the service offers.

use serde::{Deserialize, Serialize};

use super::error::ModelError;

/// Which sign convention the wind loads follow (SPEC §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, utoipa::ToSchema)]
pub enum Convention {
    /// Every load acts in its physical sense; Coleman & Baker's `CR` is about the ground, so the
    /// moment about the centre of gravity is `q·hv·(CR − CS)`. The default, for decisions.
    #[default]
    #[serde(rename = "physical")]
    Physical,
    /// Rolling moment `q·CR·hv` about the centre of gravity, and roll, lift and pitch in the
    /// sense opposite to `physical`: the convention closest to the paper's Table 3.
    #[serde(rename = "xu-guo-2003")]
    XuGuo2003,
}

impl Convention {
    /// The name used in requests.
    pub fn name(self) -> &'static str {
        match self {
            Convention::Physical => "physical",
            Convention::XuGuo2003 => "xu-guo-2003",
        }
    }
}

/// Aerodynamic coefficients at one yaw angle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coefficients {
    pub side: f64,
    pub lift: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

/// Coleman & Baker's coefficients for the paper's lorry, yaw angle in radians (SPEC §5).
pub fn coleman_baker(yaw_rad: f64) -> Coefficients {
    let p = yaw_rad;
    Coefficients {
        side: 5.2 * p.powf(0.382),
        lift: 0.93 * (1.0 + (3.0 * p).sin()),
        roll: 7.3 * p.powf(0.294),
        pitch: -2.0 * p.powf(1.32),
        yaw: -2.0 * p.powf(1.77),
    }
}

/// A user's coefficient curves: a table over yaw angle, interpolated linearly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CoefficientTable {
    /// Yaw angles (degrees), strictly increasing.
    pub yaw_angle_deg: Vec<f64>,
    /// Side-force coefficient CS at each angle.
    pub side: Vec<f64>,
    /// Lift coefficient CL.
    pub lift: Vec<f64>,
    /// Rolling-moment coefficient CR.
    pub roll: Vec<f64>,
    /// Pitching-moment coefficient CP.
    pub pitch: Vec<f64>,
    /// Yawing-moment coefficient CY.
    pub yaw: Vec<f64>,
}

impl CoefficientTable {
    /// Checks the table's shape: at least two rows, equal lengths, increasing finite angles.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.yaw_angle_deg.len();
        if n < 2 {
            return Err("needs at least two yaw angles".into());
        }
        for (name, col) in [
            ("side", &self.side),
            ("lift", &self.lift),
            ("roll", &self.roll),
            ("pitch", &self.pitch),
            ("yaw", &self.yaw),
        ] {
            if col.len() != n {
                return Err(format!("column {name} has {} values for {n} yaw angles", col.len()));
            }
            if col.iter().any(|v| !v.is_finite()) {
                return Err(format!("column {name} has a value that is not finite"));
            }
        }
        if self
            .yaw_angle_deg
            .iter()
            .any(|a| !a.is_finite() || !(0.0..=180.0).contains(a))
        {
            return Err("yaw angles must be finite and within [0, 180] degrees".into());
        }
        if self.yaw_angle_deg.windows(2).any(|w| w[1] <= w[0]) {
            return Err("yaw angles must be strictly increasing".into());
        }
        Ok(())
    }

    /// Coefficients at a yaw angle, linear between rows; outside the table is an error.
    pub fn at(&self, yaw_rad: f64) -> Result<Coefficients, ModelError> {
        let deg = yaw_rad.to_degrees();
        let a = &self.yaw_angle_deg;
        let (lo, hi) = (a[0], a[a.len() - 1]);
        // A hair of tolerance so that a table ending at exactly 90° covers atan(∞).
        if deg < lo - 1e-9 || deg > hi + 1e-9 {
            return Err(ModelError::CoefficientTableRange {
                min_deg: lo,
                max_deg: hi,
                needed_deg: deg,
            });
        }
        let d = deg.clamp(lo, hi);
        let j = a.partition_point(|x| *x <= d).clamp(1, a.len() - 1) - 1;
        let f = (d - a[j]) / (a[j + 1] - a[j]);
        let lerp = |c: &[f64]| c[j] + f * (c[j + 1] - c[j]);
        Ok(Coefficients {
            side: lerp(&self.side),
            lift: lerp(&self.lift),
            roll: lerp(&self.roll),
            pitch: lerp(&self.pitch),
            yaw: lerp(&self.yaw),
        })
    }
}

/// Which coefficient curves to use.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum CoefficientModel {
    /// Coleman & Baker's formulas for the paper's lorry.
    #[default]
    ColemanBaker,
    /// A user's table.
    Table(CoefficientTable),
}

impl CoefficientModel {
    /// Coefficients at a yaw angle (radians).
    pub fn at(&self, yaw_rad: f64) -> Result<Coefficients, ModelError> {
        match self {
            CoefficientModel::ColemanBaker => Ok(coleman_baker(yaw_rad)),
            CoefficientModel::Table(t) => t.at(yaw_rad),
        }
    }
}

/// Everything needed to turn a gust into loads.
#[derive(Debug, Clone, PartialEq)]
pub struct Aero {
    pub convention: Convention,
    /// Air density ρ (kg/m³); 1.225 by default (SPEC §7).
    pub air_density_kgm3: f64,
    pub coefficients: CoefficientModel,
}

impl Default for Aero {
    fn default() -> Self {
        Self {
            convention: Convention::Physical,
            air_density_kgm3: 1.225,
            coefficients: CoefficientModel::ColemanBaker,
        }
    }
}

/// Generalised wind forces on the body's DOFs (SPEC §8), N and N·m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BodyLoads {
    /// On Yv.
    pub sway_n: f64,
    /// On Zv.
    pub heave_n: f64,
    /// On φ.
    pub roll_nm: f64,
    /// On θ.
    pub pitch_nm: f64,
    /// On ψ.
    pub yaw_nm: f64,
}

/// The relative wind seen by the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeWind {
    pub speed_ms: f64,
    pub yaw_angle_rad: f64,
}

/// Relative wind for a gust perpendicular to the road (SPEC §5).
pub fn relative_wind(vehicle_speed_ms: f64, gust_speed_ms: f64) -> RelativeWind {
    RelativeWind {
        speed_ms: gust_speed_ms.hypot(vehicle_speed_ms),
        yaw_angle_rad: gust_speed_ms.atan2(vehicle_speed_ms),
    }
}

impl Aero {
    /// The loads on the body once the gust acts (SPEC §5, table of §8).
    pub fn body_loads(
        &self,
        vehicle_speed_ms: f64,
        gust_speed_ms: f64,
        reference_area_m2: f64,
        reference_height_m: f64,
    ) -> Result<BodyLoads, ModelError> {
        if gust_speed_ms == 0.0 {
            return Ok(BodyLoads::default());
        }
        let wind = relative_wind(vehicle_speed_ms, gust_speed_ms);
        let c = self.coefficients.at(wind.yaw_angle_rad)?;
        let q = 0.5 * self.air_density_kgm3 * wind.speed_ms.powi(2) * reference_area_m2;
        let hv = reference_height_m;
        Ok(match self.convention {
            Convention::Physical => BodyLoads {
                sway_n: q * c.side,
                heave_n: q * c.lift,
                roll_nm: -q * hv * (c.roll - c.side),
                pitch_nm: -q * hv * c.pitch,
                yaw_nm: -q * hv * c.yaw,
            },
            Convention::XuGuo2003 => BodyLoads {
                sway_n: q * c.side,
                heave_n: -q * c.lift,
                roll_nm: q * hv * c.roll,
                pitch_nm: q * hv * c.pitch,
                yaw_nm: -q * hv * c.yaw,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coleman_baker_at_45_degrees() {
        let p = std::f64::consts::FRAC_PI_4;
        let c = coleman_baker(p);
        assert!((c.side - 5.2 * p.powf(0.382)).abs() < 1e-15);
        assert!((c.lift - 0.93 * (1.0 + (3.0 * p).sin())).abs() < 1e-15);
        assert!(c.yaw < 0.0 && c.pitch < 0.0 && c.roll > c.side);
    }

    #[test]
    fn physical_loads_push_leeward_and_unload_the_windward_tyres() {
        let a = Aero::default();
        let l = a.body_loads(40.0 / 3.6, 20.0, 10.5, 1.5).unwrap();
        assert!(l.sway_n > 0.0, "side force toward +y (leeward)");
        assert!(l.roll_nm < 0.0, "top tips toward +y: negative roll");
        assert!(l.heave_n > 0.0, "lift upward");
        assert!(l.yaw_nm > 0.0, "negative CY turns the nose leeward (+ψ)");
        // q = ½ ρ UR² Af
        let ur2 = 20.0f64.powi(2) + (40.0f64 / 3.6).powi(2);
        let c = coleman_baker(20.0f64.atan2(40.0 / 3.6));
        assert!((l.sway_n - 0.5 * 1.225 * ur2 * 10.5 * c.side).abs() < 1e-9);
    }

    #[test]
    fn xu_guo_flips_roll_lift_and_pitch_only() {
        let p = Aero::default().body_loads(20.0, 15.0, 10.5, 1.5).unwrap();
        let x = Aero {
            convention: Convention::XuGuo2003,
            ..Aero::default()
        }
        .body_loads(20.0, 15.0, 10.5, 1.5)
        .unwrap();
        assert_eq!(p.sway_n, x.sway_n);
        assert_eq!(p.yaw_nm, x.yaw_nm);
        assert_eq!(p.heave_n, -x.heave_n);
        assert_eq!(p.pitch_nm, -x.pitch_nm);
        assert!(x.roll_nm > 0.0);
    }

    #[test]
    fn a_table_interpolates_and_refuses_outside_its_range() {
        let t = CoefficientTable {
            yaw_angle_deg: vec![0.0, 30.0, 60.0],
            side: vec![0.0, 3.0, 6.0],
            lift: vec![1.0; 3],
            roll: vec![0.0, 1.0, 2.0],
            pitch: vec![0.0; 3],
            yaw: vec![0.0; 3],
        };
        t.validate().unwrap();
        let c = t.at(45f64.to_radians()).unwrap();
        assert!((c.side - 4.5).abs() < 1e-12);
        assert!((c.roll - 1.5).abs() < 1e-12);
        assert!(matches!(
            t.at(70f64.to_radians()),
            Err(ModelError::CoefficientTableRange { .. })
        ));
    }
}
