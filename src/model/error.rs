//! The one error type of the physics library.
//!
//! Every variant carries the values that caused it, so that a caller (the CLI, the HTTP layer)
//! can say precisely what went wrong without parsing a message.

use thiserror::Error;

/// Everything that can go wrong while building or running the model.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A vehicle description refers to a body, element or contact that does not exist, or is
    /// otherwise inconsistent (docs/model.md §3: a vehicle is data, and data can be wrong).
    #[error("invalid vehicle description: {0}")]
    InvalidVehicle(String),

    /// The assembled effective stiffness matrix of the Wilson-θ step cannot be inverted.
    #[error("the effective stiffness matrix is singular (Δt = {dt_s} s, θ = {theta})")]
    SingularSystem { dt_s: f64, theta: f64 },

    /// The mass matrix of the vehicle with its tyres held is not positive definite, so its
    /// natural frequencies are undefined.
    #[error("the mass matrix with the tyres held is not positive definite")]
    MassNotPositiveDefinite,

    /// Wilson-θ is unconditionally stable only for θ ≥ 1.37 (docs/model.md §7); smaller values diverge.
    #[error("Wilson θ = {theta} is unstable; it must be at least 1.37")]
    UnstableTheta { theta: f64 },

    /// A time step that is not a positive finite number.
    #[error("time step Δt = {dt_s} s must be positive and finite")]
    InvalidTimeStep { dt_s: f64 },

    /// The state became NaN or infinite.
    #[error("the state became non-finite at t = {time_s} s")]
    NonFinite { time_s: f64 },

    /// A user coefficient table does not cover the yaw angle the run needs.
    #[error("the aerodynamic coefficient table covers {min_deg}° … {max_deg}°, but the run needs {needed_deg}°")]
    CoefficientTableRange {
        min_deg: f64,
        max_deg: f64,
        needed_deg: f64,
    },

    /// Bisection is valid only where the outcome is monotonic in speed: on a smooth road
    /// (docs/model.md §1). On a rough road it can skip the lowest accident speed.
    #[error("the bisect search is valid only on a smooth road (roughness coefficient {roughness_coefficient_m3} m³)")]
    BisectOnRoughRoad { roughness_coefficient_m3: f64 },

    /// The run was stopped from outside (its request ran out of time).
    #[error("the run was cancelled")]
    Cancelled,

    /// The runs sharing a [`crate::model::simulate::Cancel`] took more integration steps than
    /// it allows (a request held to its budget).
    #[error("the runs took more than the {allowed_steps} integration steps allowed")]
    StepAllowanceSpent { allowed_steps: f64 },

    /// Any other argument outside its range (the name says which).
    #[error("{name} = {value} is outside {allowed}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
}
