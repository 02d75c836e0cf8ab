//! Natural modes and frequencies of an assembled vehicle with its tyres held laterally
//! (docs/model.md §3, the targets of docs/model.md §9).

use serde::{Deserialize, Serialize};

use super::*;
use crate::model::error::ModelError;

/// A natural mode of the vehicle with its tyres held laterally.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    pub frequency_hz: f64,
    /// Share of the mode's kinetic energy in the vertical DOFs (Zv, θ, Zs).
    pub vertical_energy_share: f64,
}

/// The first lateral and first vertical natural frequencies (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NaturalFrequencies {
    pub first_lateral_hz: f64,
    pub first_vertical_hz: f64,
}

/// All natural modes of the system with its tyres held laterally, lowest first.
///
/// Solves `K φ = ω² M φ` by the Cholesky factor `M = L Lᵀ` and the symmetric eigenproblem of
/// `L⁻¹ K L⁻ᵀ`.
pub fn modes(system: &AssembledSystem) -> Result<Vec<Mode>, ModelError> {
    let keep = system.free_dofs_with_tyres_held();
    let m = system.mass.select_rows(&keep).select_columns(&keep);
    let k = system.stiffness.select_rows(&keep).select_columns(&keep);
    let chol = m.clone().cholesky().ok_or(ModelError::MassNotPositiveDefinite)?;
    let l = chol.l();
    let l_inv = l.clone().try_inverse().ok_or(ModelError::MassNotPositiveDefinite)?;
    let a = &l_inv * &k * l_inv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let mut modes: Vec<Mode> = (0..keep.len())
        .map(|j| {
            let phi = l_inv.transpose() * eig.eigenvectors.column(j);
            let mphi = &m * &phi;
            let (mut vert, mut total) = (0.0, 0.0);
            for (r, &i) in keep.iter().enumerate() {
                let e = phi[r] * mphi[r];
                total += e;
                if system.dof_vertical[i] {
                    vert += e;
                }
            }
            Mode {
                frequency_hz: eig.eigenvalues[j].max(0.0).sqrt() / (2.0 * std::f64::consts::PI),
                vertical_energy_share: if total > 0.0 { vert / total } else { 0.0 },
            }
        })
        .collect();
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(modes)
}

/// First lateral and first vertical natural frequency, each mode classed by where most of its
/// kinetic energy lies (docs/model.md §3).
pub fn natural_frequencies(system: &AssembledSystem) -> Result<NaturalFrequencies, ModelError> {
    let modes = modes(system)?;
    let first = |vertical: bool| {
        modes
            .iter()
            .find(|m| (m.vertical_energy_share > 0.5) == vertical)
            .map(|m| m.frequency_hz)
            .unwrap_or(f64::NAN)
    };
    Ok(NaturalFrequencies {
        first_lateral_hz: first(false),
        first_vertical_hz: first(true),
    })
}
