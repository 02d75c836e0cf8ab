//! The vehicle as data, and its assembly into matrices (SPEC §2–§3).
//!
//! A vehicle is a list of rigid [`Body`]s, each with the motions it may make (heave, sway,
//! roll, pitch, yaw about its centre of gravity), spring–damper [`Element`]s between points of
//! bodies or between a body and the road, [`ContactPoint`]s where a tyre meets the road, and
//! equality [`Constraint`]s that tie motions together (the rigid rod between the two axle
//! bodies of one axle).
//!
//! Assembly follows the element method of SPEC §3. Each element `j` has an elongation that is
//! linear in the DOF vector, `d_j = B_j·u + ρ_j·z_c` (the road term only for elements that end on
//! the road), so that
//!
//! ```text
//!     K = Σ k_j B_jᵀ B_j,    C = Σ c_j B_jᵀ B_j,    F_road = −Σ B_jᵀ ρ_j (k_j z_c + c_j ż_c).
//! ```
//!
//! The displacement of a body point `(x, y, z)` (relative to the body's centre of gravity) is,
//! with small rotations, `Δy = Y − z·φ + x·ψ` and `Δz = Z + y·φ − x·θ` (SPEC §2).
//!
//! [`TruckBuilder`] makes the paper's two-axle truck (Xu & Guo 2003, Table 1) from
//! [`TruckParameters`].

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::error::ModelError;

/// A motion of a rigid body about its centre of gravity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Motion {
    /// Vertical translation `Z` (up positive).
    Heave,
    /// Lateral translation `Y` (left positive).
    Sway,
    /// Rotation `φ` about the x axis.
    Roll,
    /// Rotation `θ` about the y axis.
    Pitch,
    /// Rotation `ψ` about the z axis.
    Yaw,
}

impl Motion {
    /// Whether the motion belongs to the vertical family (heave, pitch) used to classify modes
    /// (SPEC §3). The others (sway, roll, yaw) are lateral.
    pub fn is_vertical(self) -> bool {
        matches!(self, Motion::Heave | Motion::Pitch)
    }

    fn symbol(self) -> &'static str {
        match self {
            Motion::Heave => "z",
            Motion::Sway => "y",
            Motion::Roll => "phi",
            Motion::Pitch => "theta",
            Motion::Yaw => "psi",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Motion::Heave | Motion::Sway => "m",
            _ => "rad",
        }
    }
}

/// A rigid body: its inertia about its centre of gravity and the motions it may make.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Short symbol used in DOF names, e.g. `v` for the vehicle body, `s1` for an axle body.
    pub symbol: String,
    /// Mass (kg); may be zero for a massless body such as the paper's tyres.
    pub mass_kg: f64,
    /// Moment of inertia about the x axis (kg·m²).
    pub roll_inertia_kgm2: f64,
    /// Moment of inertia about the y axis (kg·m²).
    pub pitch_inertia_kgm2: f64,
    /// Moment of inertia about the z axis (kg·m²).
    pub yaw_inertia_kgm2: f64,
    /// The motions that are degrees of freedom of this body.
    pub motions: Vec<Motion>,
}

impl Body {
    fn inertia(&self, motion: Motion) -> f64 {
        match motion {
            Motion::Heave | Motion::Sway => self.mass_kg,
            Motion::Roll => self.roll_inertia_kgm2,
            Motion::Pitch => self.pitch_inertia_kgm2,
            Motion::Yaw => self.yaw_inertia_kgm2,
        }
    }
}

/// The direction along which an element acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Lateral (y).
    Lateral,
    /// Vertical (z).
    Vertical,
}

/// One end of an element.
#[derive(Debug, Clone, PartialEq)]
pub enum Anchor {
    /// A point of a body, `(x, y, z)` in metres from its centre of gravity.
    Body { body: usize, point_m: [f64; 3] },
    /// The road surface under a contact point (vertical only): its height is a known input.
    Road { contact: usize },
}

/// Which suspension family an element belongs to (for reports; scaling is applied by builders).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementGroup {
    /// Between the vehicle body and an axle body.
    Upper,
    /// Between an axle body and a tyre or the road.
    Lower,
}

/// A linear spring and viscous damper in parallel.
///
/// Its elongation is `d = disp(from) − disp(to)` along `axis`; it pushes back with
/// `k·d + c·ḋ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    pub name: String,
    pub group: ElementGroup,
    pub axis: Axis,
    pub from: Anchor,
    pub to: Anchor,
    pub stiffness_n_per_m: f64,
    pub damping_ns_per_m: f64,
}

/// Where a tyre meets the road.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPoint {
    /// The tyre body; its sway DOF carries the sideslip force of SPEC §4.
    pub tyre_body: usize,
    /// Longitudinal position of the contact relative to the body's centre of gravity (m).
    pub x_m: f64,
    /// Lateral position of the contact (m, + to the left): which side of the vehicle it is on,
    /// for the `windward_side` overturning rule (SPEC §1 and issue 10).
    pub y_m: f64,
    /// Index of the element that carries the vertical contact force (the tyre's vertical
    /// spring, which ends on the road).
    pub support_element: usize,
}

/// Motions of different bodies held equal (e.g. the two axle bodies of one axle, joined by a
/// rigid rod, move laterally as one: SPEC §3).
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// Name of the merged DOF, e.g. `y_s_front`.
    pub name: String,
    /// The `(body, motion)` pairs held equal.
    pub members: Vec<(usize, Motion)>,
}

/// A complete vehicle description.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub bodies: Vec<Body>,
    pub elements: Vec<Element>,
    pub contacts: Vec<ContactPoint>,
    pub constraints: Vec<Constraint>,
    /// The body the wind acts on (its centre of gravity is the vehicle's reference point).
    pub main_body: usize,
    /// Sideslip coefficient `m` of the tyre–road contact (SPEC §4, §7).
    pub sideslip_coefficient: f64,
    /// Reference area `Af` of the aerodynamic coefficients (m²).
    pub reference_area_m2: f64,
    /// Reference height `hv` of the aerodynamic moments (m).
    pub reference_height_m: f64,
    /// Gravitational acceleration (m/s²).
    pub gravity_ms2: f64,
    /// The vehicle is its own mirror image in its centre plane (y → −y): a gust from the
    /// left and its mirror from the right give mirrored motions and the same accidents. The
    /// truck builder's vehicles are, by construction (one parameter per axle, corners at ±b1);
    /// `tests/vehicle_reflection_symmetry.rs` checks M, C and K under the reflection.
    pub mirror_symmetric: bool,
}

/// The indices, in the reduced DOF vector, of the main body's five motions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BodyDofs {
    pub heave: Option<usize>,
    pub sway: Option<usize>,
    pub roll: Option<usize>,
    pub pitch: Option<usize>,
    pub yaw: Option<usize>,
}

/// A contact point after assembly.
#[derive(Debug, Clone, PartialEq)]
pub struct AssembledContact {
    /// Reduced DOF index of the tyre's lateral motion (where the sideslip damping acts).
    pub sideslip_dof: usize,
    /// Longitudinal position relative to the centre of gravity (m).
    pub x_m: f64,
    /// Lateral position (m, + to the left).
    pub y_m: f64,
    /// `B` row of the support element in reduced DOFs (its elongation is `b·u + ρ·z_c`).
    pub support_b: Vec<(usize, f64)>,
    /// `ρ`, the coefficient of the road height in the support element's elongation.
    pub support_road: f64,
    pub support_k: f64,
    pub support_c: f64,
    /// Static share of the weight carried by this tyre, `FG_i` (N), from static equilibrium.
    pub static_load_n: f64,
}

impl AssembledContact {
    /// Vertical contact force (N), SPEC §4: the static share minus the force in the tyre's
    /// vertical spring–damper, all displacements measured from static equilibrium.
    #[inline]
    pub fn force_n(&self, u: &[f64], v: &[f64], zc_m: f64, zc_rate_ms: f64) -> f64 {
        let mut d = self.support_road * zc_m;
        let mut dd = self.support_road * zc_rate_ms;
        for &(i, b) in &self.support_b {
            d += b * u[i];
            dd += b * v[i];
        }
        self.static_load_n - self.support_k * d - self.support_c * dd
    }
}

/// The assembled equations of motion `M ü + C u̇ + K u = F_wind + R_K z_c + R_C ż_c`.
#[derive(Debug, Clone)]
pub struct AssembledSystem {
    /// DOF names with units, e.g. `y_v_m`, `phi_v_rad`, `y_s_front_m`.
    pub dof_names: Vec<String>,
    /// Whether each DOF is of the vertical family (for mode classification).
    pub dof_vertical: Vec<bool>,
    pub mass: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    /// Road coupling: column `i` gives the generalised force per metre of road height at
    /// contact `i`.
    pub road_stiffness: DMatrix<f64>,
    /// Road coupling: column `i` gives the generalised force per m/s of road-height rate.
    pub road_damping: DMatrix<f64>,
    pub contacts: Vec<AssembledContact>,
    pub body: BodyDofs,
}

impl AssembledSystem {
    /// Number of DOFs after the constraints are applied.
    pub fn dofs(&self) -> usize {
        self.mass.nrows()
    }
}

impl Vehicle {
    /// Assembles the matrices from the elements (SPEC §3).
    pub fn assemble(&self) -> Result<AssembledSystem, ModelError> {
        // 1. Full DOF list: one per (body, motion).
        let mut full: Vec<(usize, Motion)> = Vec::new();
        for (b, body) in self.bodies.iter().enumerate() {
            for &m in &body.motions {
                if full.contains(&(b, m)) {
                    return Err(ModelError::InvalidVehicle(format!(
                        "body {} lists motion {:?} twice",
                        body.symbol, m
                    )));
                }
                full.push((b, m));
            }
        }
        let find = |b: usize, m: Motion| full.iter().position(|&x| x == (b, m));

        // 2. Constraints: every member of a group maps to one reduced DOF.
        let mut reduced_of: Vec<Option<usize>> = vec![None; full.len()];
        let mut names: Vec<String> = Vec::new();
        let mut vertical: Vec<bool> = Vec::new();
        let mut constraint_of: Vec<Option<usize>> = vec![None; full.len()];
        for (ci, c) in self.constraints.iter().enumerate() {
            if c.members.len() < 2 {
                return Err(ModelError::InvalidVehicle(format!(
                    "constraint {} needs at least two members",
                    c.name
                )));
            }
            for &(b, m) in &c.members {
                let i = find(b, m).ok_or_else(|| {
                    ModelError::InvalidVehicle(format!(
                        "constraint {} names a motion {:?} of body {} that is not a DOF",
                        c.name, m, b
                    ))
                })?;
                if constraint_of[i].is_some() {
                    return Err(ModelError::InvalidVehicle(format!(
                        "a DOF is in two constraints ({})",
                        c.name
                    )));
                }
                constraint_of[i] = Some(ci);
            }
        }
        let mut constraint_dof: Vec<Option<usize>> = vec![None; self.constraints.len()];
        for (i, &(b, m)) in full.iter().enumerate() {
            match constraint_of[i] {
                Some(ci) => {
                    if let Some(r) = constraint_dof[ci] {
                        reduced_of[i] = Some(r);
                    } else {
                        let r = names.len();
                        constraint_dof[ci] = Some(r);
                        reduced_of[i] = Some(r);
                        names.push(format!("{}_{}", self.constraints[ci].name, m.unit()));
                        vertical.push(m.is_vertical());
                    }
                }
                None => {
                    reduced_of[i] = Some(names.len());
                    names.push(format!("{}_{}_{}", m.symbol(), self.bodies[b].symbol, m.unit()));
                    vertical.push(m.is_vertical());
                }
            }
        }
        let reduced: Vec<usize> = reduced_of.into_iter().map(|r| r.unwrap_or(0)).collect();
        let n = names.len();
        let nc = self.contacts.len();

        // 3. Mass matrix: a merged DOF carries the inertia of all its members (SPEC §3).
        let mut mass = DMatrix::zeros(n, n);
        for (i, &(b, m)) in full.iter().enumerate() {
            mass[(reduced[i], reduced[i])] += self.bodies[b].inertia(m);
        }

        // 4. Elements.
        let mut stiffness = DMatrix::zeros(n, n);
        let mut damping = DMatrix::zeros(n, n);
        let mut road_stiffness = DMatrix::zeros(n, nc);
        let mut road_damping = DMatrix::zeros(n, nc);
        // Each element's sparse B row and its road term (contact, ρ).
        type ElementRow = (Vec<(usize, f64)>, Option<(usize, f64)>);
        let mut rows: Vec<ElementRow> = Vec::new();
        for e in &self.elements {
            let mut b = vec![0.0; n];
            let mut road: Option<(usize, f64)> = None;
            for (anchor, sign) in [(&e.from, 1.0), (&e.to, -1.0)] {
                match *anchor {
                    Anchor::Body { body, point_m } => {
                        if body >= self.bodies.len() {
                            return Err(ModelError::InvalidVehicle(format!(
                                "element {} names body {body}, which does not exist",
                                e.name
                            )));
                        }
                        let [x, y, z] = point_m;
                        // Point displacement along the axis, SPEC §2.
                        let terms: &[(Motion, f64)] = match e.axis {
                            Axis::Vertical => &[(Motion::Heave, 1.0), (Motion::Roll, y), (Motion::Pitch, -x)],
                            Axis::Lateral => &[(Motion::Sway, 1.0), (Motion::Roll, -z), (Motion::Yaw, x)],
                        };
                        for &(m, coef) in terms {
                            if let Some(i) = find(body, m) {
                                b[reduced[i]] += sign * coef;
                            }
                        }
                    }
                    Anchor::Road { contact } => {
                        if e.axis != Axis::Vertical || contact >= nc {
                            return Err(ModelError::InvalidVehicle(format!(
                                "element {} must be vertical to end on the road under an existing contact",
                                e.name
                            )));
                        }
                        road = Some((contact, sign));
                    }
                }
            }
            let (k, c) = (e.stiffness_n_per_m, e.damping_ns_per_m);
            for i in 0..n {
                if b[i] == 0.0 {
                    continue;
                }
                for j in 0..n {
                    stiffness[(i, j)] += k * b[i] * b[j];
                    damping[(i, j)] += c * b[i] * b[j];
                }
                if let Some((ci, rho)) = road {
                    road_stiffness[(i, ci)] -= k * b[i] * rho;
                    road_damping[(i, ci)] -= c * b[i] * rho;
                }
            }
            let sparse: Vec<(usize, f64)> = b
                .iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(i, v)| (i, *v))
                .collect();
            rows.push((sparse, road));
        }

        // 5. Contacts.
        let mut contacts = Vec::with_capacity(nc);
        for (ci, c) in self.contacts.iter().enumerate() {
            let sway = find(c.tyre_body, Motion::Sway)
                .ok_or_else(|| ModelError::InvalidVehicle(format!("contact {ci}: its tyre body has no sway DOF")))?;
            let e = self
                .elements
                .get(c.support_element)
                .ok_or_else(|| ModelError::InvalidVehicle(format!("contact {ci}: support element does not exist")))?;
            let (b, road) = &rows[c.support_element];
            let rho = match road {
                Some((rc, rho)) if *rc == ci => *rho,
                _ => {
                    return Err(ModelError::InvalidVehicle(format!(
                        "contact {ci}: its support element {} does not end on the road under it",
                        e.name
                    )));
                }
            };
            contacts.push(AssembledContact {
                sideslip_dof: reduced[sway],
                x_m: c.x_m,
                y_m: c.y_m,
                support_b: b.clone(),
                support_road: rho,
                support_k: e.stiffness_n_per_m,
                support_c: e.damping_ns_per_m,
                static_load_n: 0.0,
            });
        }

        let body = |m| find(self.main_body, m).map(|i| reduced[i]);
        let mut system = AssembledSystem {
            dof_names: names,
            dof_vertical: vertical,
            mass,
            damping,
            stiffness,
            road_stiffness,
            road_damping,
            contacts,
            body: BodyDofs {
                heave: body(Motion::Heave),
                sway: body(Motion::Sway),
                roll: body(Motion::Roll),
                pitch: body(Motion::Pitch),
                yaw: body(Motion::Yaw),
            },
        };
        self.static_loads(&mut system, &full, &reduced)?;
        Ok(system)
    }

    /// Static contact loads `FG_i` from equilibrium under gravity, with the tyres held
    /// laterally (SPEC §4 gives the closed form for the paper's truck: 21.58 and 15.21 kN).
    fn static_loads(
        &self,
        system: &mut AssembledSystem,
        full: &[(usize, Motion)],
        reduced: &[usize],
    ) -> Result<(), ModelError> {
        let n = system.dofs();
        let mut gravity = DVector::zeros(n);
        for (i, &(b, m)) in full.iter().enumerate() {
            if m == Motion::Heave {
                gravity[reduced[i]] -= self.bodies[b].mass_kg * self.gravity_ms2;
            }
        }
        let keep = system.free_dofs_with_tyres_held();
        let k = system.stiffness.select_rows(&keep).select_columns(&keep);
        let g = gravity.select_rows(&keep);
        let lu = k.lu();
        let us = lu.solve(&g).ok_or_else(|| {
            ModelError::InvalidVehicle(
                "the vehicle has no static equilibrium (its stiffness matrix is singular)".into(),
            )
        })?;
        let mut u = vec![0.0; n];
        for (r, &i) in keep.iter().enumerate() {
            u[i] = us[r];
        }
        let zero = vec![0.0; n];
        for (ci, c) in system.contacts.iter_mut().enumerate() {
            // A tyre without a heave DOF puts its own weight straight onto the road.
            let tyre = &self.bodies[self.contacts[ci].tyre_body];
            let own = if tyre.motions.contains(&Motion::Heave) {
                0.0
            } else {
                tyre.mass_kg * self.gravity_ms2
            };
            // With no static share yet, `force_n` is minus the support spring's force at the
            // static deflection: the load the tyre carries.
            c.static_load_n = 0.0;
            c.static_load_n = c.force_n(&u, &zero, 0.0, 0.0) + own;
        }
        Ok(())
    }
}

impl AssembledSystem {
    /// The DOFs that stay free when every tyre is held laterally (`Yci = 0`).
    pub fn free_dofs_with_tyres_held(&self) -> Vec<usize> {
        (0..self.dofs())
            .filter(|i| !self.contacts.iter().any(|c| c.sideslip_dof == *i))
            .collect()
    }
}

/// A natural mode of the vehicle with its tyres held laterally.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    pub frequency_hz: f64,
    /// Share of the mode's kinetic energy in the vertical DOFs (Zv, θ, Zs).
    pub vertical_energy_share: f64,
}

/// The first lateral and first vertical natural frequencies (SPEC §3).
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
/// kinetic energy lies (SPEC §3).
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

/// The paper's truck parameters (Xu & Guo 2003, Table 1; SPEC §2), in SI units.
///
/// Every field can be overridden by name in a request (`vehicle.parameters`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TruckParameters {
    /// Full length L (m); reported only (drag is not a DOF).
    pub full_length_m: f64,
    /// Body mass Mv (kg).
    pub body_mass_kg: f64,
    /// Body pitch inertia Jyv (kg·m²).
    pub body_pitch_inertia_kgm2: f64,
    /// Body roll inertia Jxv (kg·m²).
    pub body_roll_inertia_kgm2: f64,
    /// Body yaw inertia Jzv (kg·m²).
    pub body_yaw_inertia_kgm2: f64,
    /// Front axle-body mass Ms1 = Ms3 (kg, each side).
    pub front_axle_body_mass_kg: f64,
    /// Rear axle-body mass Ms2 = Ms4 (kg, each side).
    pub rear_axle_body_mass_kg: f64,
    /// Tyre mass Mc (kg); the paper's tyres are massless.
    pub tyre_mass_kg: f64,
    /// Upper vertical spring Kuz (N/m, each corner).
    pub upper_vertical_stiffness_n_per_m: f64,
    /// Upper lateral spring Kuy (N/m, each corner).
    pub upper_lateral_stiffness_n_per_m: f64,
    /// Upper vertical and lateral damper, front (N·s/m).
    pub upper_damping_front_ns_per_m: f64,
    /// Upper vertical and lateral damper, rear (N·s/m).
    pub upper_damping_rear_ns_per_m: f64,
    /// Tyre vertical spring Klz (N/m).
    pub tyre_vertical_stiffness_n_per_m: f64,
    /// Tyre lateral spring Kly (N/m).
    pub tyre_lateral_stiffness_n_per_m: f64,
    /// Tyre vertical and lateral damper Clz = Cly (N·s/m).
    pub tyre_damping_ns_per_m: f64,
    /// Aerodynamic reference area Af (m²).
    pub reference_area_m2: f64,
    /// Aerodynamic reference height hv (m).
    pub reference_height_m: f64,
    /// L1, front axle ahead of the centre of gravity (m).
    pub front_axle_to_cg_m: f64,
    /// L2, rear axle behind the centre of gravity (m).
    pub rear_axle_to_cg_m: f64,
    /// b1, half the track (m).
    pub half_track_m: f64,
    /// h1, lateral suspension below the centre of gravity (m).
    pub lateral_suspension_below_cg_m: f64,
    /// Sideslip coefficient m of the tyre–road contact (SPEC §4, §7; the paper does not print it).
    pub sideslip_coefficient: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity_ms2: f64,
}

impl Default for TruckParameters {
    fn default() -> Self {
        Self {
            full_length_m: 13.45,
            body_mass_kg: 4480.0,
            body_pitch_inertia_kgm2: 5516.0,
            body_roll_inertia_kgm2: 1349.0,
            body_yaw_inertia_kgm2: 100_000.0,
            front_axle_body_mass_kg: 800.0,
            rear_axle_body_mass_kg: 710.0,
            tyre_mass_kg: 0.0,
            upper_vertical_stiffness_n_per_m: 399e3,
            upper_lateral_stiffness_n_per_m: 299e3,
            upper_damping_front_ns_per_m: 23.21e3,
            upper_damping_rear_ns_per_m: 5.18e3,
            tyre_vertical_stiffness_n_per_m: 351e3,
            tyre_lateral_stiffness_n_per_m: 121e3,
            tyre_damping_ns_per_m: 0.80e3,
            reference_area_m2: 10.5,
            reference_height_m: 1.5,
            front_axle_to_cg_m: 3.0,
            rear_axle_to_cg_m: 5.0,
            half_track_m: 1.1,
            lateral_suspension_below_cg_m: 0.8,
            sideslip_coefficient: 1.0,
            gravity_ms2: 9.81,
        }
    }
}

/// Builds the paper's two-axle truck as data (SPEC §2–§3).
///
/// ```
/// use gustlimit::model::vehicle::TruckBuilder;
/// let truck = TruckBuilder::new().suspension_scale(100.0).build().unwrap();
/// assert_eq!(truck.assemble().unwrap().dofs(), 15);
/// ```
#[derive(Debug, Clone, Default)]
pub struct TruckBuilder {
    parameters: TruckParameters,
    suspension_scale: Option<f64>,
    damping_scale: Option<f64>,
}

impl TruckBuilder {
    /// The paper's truck with Table 1 parameters and normal suspension (system No. 4).
    pub fn new() -> Self {
        Self::default()
    }

    /// Replaces all parameters.
    pub fn parameters(mut self, parameters: TruckParameters) -> Self {
        self.parameters = parameters;
        self
    }

    /// Multiplies every spring stiffness, upper and lower (the paper's systems No. 1–5 use 100,
    /// 10, 2, 1, 0.5).
    pub fn suspension_scale(mut self, scale: f64) -> Self {
        self.suspension_scale = Some(scale);
        self
    }

    /// Multiplies every damping coefficient, upper and lower; defaults to the suspension scale.
    /// The tyre sideslip term is never scaled (SPEC §4).
    pub fn damping_scale(mut self, scale: f64) -> Self {
        self.damping_scale = Some(scale);
        self
    }

    /// The stiffness scale in force.
    pub fn stiffness_scale_value(&self) -> f64 {
        self.suspension_scale.unwrap_or(1.0)
    }

    /// The damping scale in force (the suspension scale unless set).
    pub fn damping_scale_value(&self) -> f64 {
        self.damping_scale.unwrap_or(self.stiffness_scale_value())
    }

    /// Lays out the bodies, elements, contacts and constraints.
    pub fn build(&self) -> Result<Vehicle, ModelError> {
        let p = &self.parameters;
        let ks = self.stiffness_scale_value();
        let cs = self.damping_scale_value();
        let mut bodies = vec![Body {
            symbol: "v".into(),
            mass_kg: p.body_mass_kg,
            roll_inertia_kgm2: p.body_roll_inertia_kgm2,
            pitch_inertia_kgm2: p.body_pitch_inertia_kgm2,
            yaw_inertia_kgm2: p.body_yaw_inertia_kgm2,
            motions: vec![Motion::Heave, Motion::Sway, Motion::Pitch, Motion::Roll, Motion::Yaw],
        }];
        let mut elements = Vec::new();
        let mut contacts = Vec::new();
        // Corners 1..4: 1 front windward, 2 rear windward, 3 front leeward, 4 rear leeward.
        for corner in 1..=4usize {
            let front = corner == 1 || corner == 3;
            let side = if corner <= 2 { -1.0 } else { 1.0 };
            let x = if front {
                p.front_axle_to_cg_m
            } else {
                -p.rear_axle_to_cg_m
            };
            let y = side * p.half_track_m;
            let axle = bodies.len();
            bodies.push(Body {
                symbol: format!("s{corner}"),
                mass_kg: if front {
                    p.front_axle_body_mass_kg
                } else {
                    p.rear_axle_body_mass_kg
                },
                roll_inertia_kgm2: 0.0,
                pitch_inertia_kgm2: 0.0,
                yaw_inertia_kgm2: 0.0,
                motions: vec![Motion::Heave, Motion::Sway],
            });
            let tyre = bodies.len();
            bodies.push(Body {
                symbol: format!("c{corner}"),
                mass_kg: p.tyre_mass_kg,
                roll_inertia_kgm2: 0.0,
                pitch_inertia_kgm2: 0.0,
                yaw_inertia_kgm2: 0.0,
                motions: vec![Motion::Sway],
            });
            let upper_c = if front {
                p.upper_damping_front_ns_per_m
            } else {
                p.upper_damping_rear_ns_per_m
            };
            let on_axle = Anchor::Body {
                body: axle,
                point_m: [0.0, 0.0, 0.0],
            };
            elements.push(Element {
                name: format!("upper_vertical_{corner}"),
                group: ElementGroup::Upper,
                axis: Axis::Vertical,
                from: Anchor::Body {
                    body: 0,
                    point_m: [x, y, 0.0],
                },
                to: on_axle.clone(),
                stiffness_n_per_m: ks * p.upper_vertical_stiffness_n_per_m,
                damping_ns_per_m: cs * upper_c,
            });
            elements.push(Element {
                name: format!("upper_lateral_{corner}"),
                group: ElementGroup::Upper,
                axis: Axis::Lateral,
                from: Anchor::Body {
                    body: 0,
                    point_m: [x, y, -p.lateral_suspension_below_cg_m],
                },
                to: on_axle.clone(),
                stiffness_n_per_m: ks * p.upper_lateral_stiffness_n_per_m,
                damping_ns_per_m: cs * upper_c,
            });
            let support = elements.len();
            elements.push(Element {
                name: format!("tyre_vertical_{corner}"),
                group: ElementGroup::Lower,
                axis: Axis::Vertical,
                from: on_axle.clone(),
                to: Anchor::Road {
                    contact: contacts.len(),
                },
                stiffness_n_per_m: ks * p.tyre_vertical_stiffness_n_per_m,
                damping_ns_per_m: cs * p.tyre_damping_ns_per_m,
            });
            elements.push(Element {
                name: format!("tyre_lateral_{corner}"),
                group: ElementGroup::Lower,
                axis: Axis::Lateral,
                from: on_axle,
                to: Anchor::Body {
                    body: tyre,
                    point_m: [0.0, 0.0, 0.0],
                },
                stiffness_n_per_m: ks * p.tyre_lateral_stiffness_n_per_m,
                damping_ns_per_m: cs * p.tyre_damping_ns_per_m,
            });
            contacts.push(ContactPoint {
                tyre_body: tyre,
                x_m: x,
                y_m: y,
                support_element: support,
            });
        }
        // The rigid rod of each axle: the two axle bodies sway as one (SPEC §3). Axle bodies
        // of corner i sit at body index 2i − 1.
        let axle_body = |corner: usize| 2 * corner - 1;
        let constraints = vec![
            Constraint {
                name: "y_s_front".into(),
                members: vec![(axle_body(1), Motion::Sway), (axle_body(3), Motion::Sway)],
            },
            Constraint {
                name: "y_s_rear".into(),
                members: vec![(axle_body(2), Motion::Sway), (axle_body(4), Motion::Sway)],
            },
        ];
        Ok(Vehicle {
            bodies,
            elements,
            contacts,
            constraints,
            main_body: 0,
            sideslip_coefficient: p.sideslip_coefficient,
            reference_area_m2: p.reference_area_m2,
            reference_height_m: p.reference_height_m,
            gravity_ms2: p.gravity_ms2,
            mirror_symmetric: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truck(scale: f64) -> AssembledSystem {
        TruckBuilder::new()
            .suspension_scale(scale)
            .build()
            .unwrap()
            .assemble()
            .unwrap()
    }

    #[test]
    fn truck_has_fifteen_dofs_after_the_axle_rods() {
        let s = truck(1.0);
        assert_eq!(s.dofs(), 15);
        assert_eq!(s.dof_names.iter().filter(|n| n.starts_with("y_s_")).count(), 2);
        // The lateral DOF of a whole axle carries both its bodies' mass.
        let front = s.dof_names.iter().position(|n| n == "y_s_front_m").unwrap();
        assert_eq!(s.mass[(front, front)], 1600.0);
    }

    #[test]
    fn static_tyre_loads_match_the_closed_form() {
        // SPEC §4: FG = Mv g L2 / (2 (L1 + L2)) + Ms g, front; Mv g L1 / (2 (L1 + L2)) + Ms g, rear.
        let s = truck(1.0);
        let front = 4480.0 * 9.81 * 5.0 / 16.0 + 800.0 * 9.81;
        let rear = 4480.0 * 9.81 * 3.0 / 16.0 + 710.0 * 9.81;
        for (i, c) in s.contacts.iter().enumerate() {
            let expected = if i % 2 == 0 { front } else { rear };
            assert!(
                (c.static_load_n - expected).abs() < 1e-6,
                "tyre {}: {}",
                i + 1,
                c.static_load_n
            );
        }
    }

    #[test]
    fn matrices_are_symmetric() {
        let s = truck(2.0);
        assert!((&s.stiffness - s.stiffness.transpose()).amax() < 1e-6);
        assert!((&s.damping - s.damping.transpose()).amax() < 1e-6);
    }

    #[test]
    fn an_element_naming_a_missing_body_is_an_error() {
        let mut v = TruckBuilder::new().build().unwrap();
        v.elements[0].from = Anchor::Body {
            body: 99,
            point_m: [0.0; 3],
        };
        assert!(matches!(v.assemble(), Err(ModelError::InvalidVehicle(_))));
    }
}
