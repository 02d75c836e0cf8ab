//! The gust's direction and how it arrives (docs/model.md §7: the paper's sharp-edged step; a ramp and a
//! one-minus-cosine rise beyond it).

/// How the gust arrives. The paper's is a sharp-edged step, which it notes is conservative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum GustShape {
    /// Full at once from the gust entry (docs/model.md §7).
    #[default]
    Step,
    /// The gust speed rises linearly to full over `rise_s`.
    Ramp { rise_s: f64 },
    /// The gust speed rises as `½(1 − cos(π t/rise_s))` to full over `rise_s`.
    OneMinusCos { rise_s: f64 },
}

impl GustShape {
    /// The share of the full gust speed at `t_s` after the gust entry (0 before it).
    pub fn factor(&self, t_s: f64) -> f64 {
        match *self {
            GustShape::Step => f64::from(u8::from(t_s >= 0.0)),
            _ if t_s <= 0.0 => 0.0,
            GustShape::Ramp { rise_s } => (t_s / rise_s).min(1.0),
            GustShape::OneMinusCos { rise_s } if t_s < rise_s => {
                0.5 * (1.0 - (std::f64::consts::PI * t_s / rise_s).cos())
            }
            GustShape::OneMinusCos { .. } => 1.0,
        }
    }
}

/// The gust: its direction of travel (see [`crate::model::aero::relative_wind_at`]) and shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gust {
    /// From the vehicle's heading toward +y; π/2 is the paper's crosswind.
    pub direction_rad: f64,
    pub shape: GustShape,
}

impl Default for Gust {
    fn default() -> Self {
        Self {
            direction_rad: crate::model::aero::CROSSWIND_RAD,
            shape: GustShape::Step,
        }
    }
}

/// The gust's share of its full load at both ends of the step `step → step + 1`. The step of
/// docs/model.md §7 is full from `entry` on, with the state at `entry` the one reached before the gust,
/// so a step n → n+1 has it at both ends when n ≥ n_e; a rising gust follows its shape sample
/// by sample.
pub(super) fn gust_share(shape: GustShape, entry: usize, dt: f64, step: usize) -> (f64, f64) {
    match shape {
        GustShape::Step => {
            let on = if step >= entry { 1.0 } else { 0.0 };
            (on, on)
        }
        shape => {
            let t = |k: usize| (k as f64 - entry as f64) * dt;
            (shape.factor(t(step)), shape.factor(t(step + 1)))
        }
    }
}
