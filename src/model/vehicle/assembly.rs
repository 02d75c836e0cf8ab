//! Assembly of a [`Vehicle`] into mass, damping and stiffness matrices and the road coupling,
//! by the element method of docs/model.md §3.

use nalgebra::{DMatrix, DVector};

use super::*;
use crate::model::error::ModelError;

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
    /// Vertical contact force (N), docs/model.md §4: the static share minus the force in the tyre's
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

/// What one DOF of an assembled system moves: one body, or every member of a constraint (the
/// two axle bodies joined by a rod sway as one, docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DofOwner {
    /// A body, by its index in [`Vehicle::bodies`].
    Body(usize),
    /// A constraint group, by its index in [`Vehicle::constraints`].
    Constraint(usize),
}

/// A degree of freedom after assembly: which motion of what. [`AssembledSystem::dof_ids`] lists
/// one per row of the matrices; [`AssembledSystem::index_of`] finds a DOF's row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dof {
    pub owner: DofOwner,
    pub motion: Motion,
}

/// The assembled equations of motion `M ü + C u̇ + K u = F_wind + R_K z_c + R_C ż_c`.
#[derive(Debug, Clone)]
pub struct AssembledSystem {
    /// Each row's DOF.
    pub dof_ids: Vec<Dof>,
    /// Each row's label with units, e.g. `y_v_m`, `phi_v_rad`, `y_s_front_m` (for output only:
    /// look a DOF up by its [`Dof`]).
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

    /// The row of a DOF, if the system has it.
    pub fn index_of(&self, dof: Dof) -> Option<usize> {
        self.dof_ids.iter().position(|d| *d == dof)
    }
}

impl Vehicle {
    /// Assembles the matrices from the elements (docs/model.md §3).
    pub fn assemble(&self) -> Result<AssembledSystem, ModelError> {
        let DofMap {
            full,
            reduced,
            ids,
            names,
            vertical,
        } = self.dof_map()?;
        let find = |b: usize, m: Motion| position_of(&full, b, m);
        let n = names.len();
        let nc = self.contacts.len();

        // 3. Mass matrix: a merged DOF carries the inertia of all its members (docs/model.md §3).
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
        let mut rows: Vec<ElementRow> = Vec::new();
        for e in &self.elements {
            let (b, road) = self.element_row(e, &full, &reduced, n)?;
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
        let contacts = self.assembled_contacts(&rows, &full, &reduced)?;

        let body = |m| find(self.main_body, m).map(|i| reduced[i]);
        let mut system = AssembledSystem {
            dof_ids: ids,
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

    /// Element `e`'s row of B, the displacement along its axis of its `from` end less that of
    /// its `to` end over the `n` reduced DOFs (docs/model.md §2), and its road term (contact,
    /// sign) when an end is on the road.
    fn element_row(
        &self,
        e: &Element,
        full: &[(usize, Motion)],
        reduced: &[usize],
        n: usize,
    ) -> Result<(Vec<f64>, Option<RoadEnd>), ModelError> {
        let mut b = vec![0.0; n];
        let mut road: Option<RoadEnd> = None;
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
                    // Point displacement along the axis, docs/model.md §2.
                    let terms: &[(Motion, f64)] = match e.axis {
                        Axis::Vertical => &[(Motion::Heave, 1.0), (Motion::Roll, y), (Motion::Pitch, -x)],
                        Axis::Lateral => &[(Motion::Sway, 1.0), (Motion::Roll, -z), (Motion::Yaw, x)],
                    };
                    for &(m, coef) in terms {
                        if let Some(i) = position_of(full, body, m) {
                            b[reduced[i]] += sign * coef;
                        }
                    }
                }
                Anchor::Road { contact } => {
                    if e.axis != Axis::Vertical || contact >= self.contacts.len() {
                        return Err(ModelError::InvalidVehicle(format!(
                            "element {} must be vertical to end on the road under an existing contact",
                            e.name
                        )));
                    }
                    road = Some((contact, sign));
                }
            }
        }
        Ok((b, road))
    }

    /// The contacts as the run reads them: each one's sideslip DOF and its support element's
    /// row (`rows`: each element's sparse B row and road term), static loads still zero.
    fn assembled_contacts(
        &self,
        rows: &[ElementRow],
        full: &[(usize, Motion)],
        reduced: &[usize],
    ) -> Result<Vec<AssembledContact>, ModelError> {
        let mut contacts = Vec::with_capacity(self.contacts.len());
        for (ci, c) in self.contacts.iter().enumerate() {
            let sway = position_of(full, c.tyre_body, Motion::Sway)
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
        Ok(contacts)
    }

    /// Static contact loads `FG_i` from equilibrium under gravity, with the tyres held
    /// laterally (docs/model.md §4 gives the closed form for the paper's truck: 21.58 and 15.21 kN).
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

/// How a vehicle's motions become the DOFs of its matrices: every (body, motion), the reduced
/// DOF each maps to (the members of a constraint share one), and each reduced DOF's id, label
/// and whether it is vertical.
/// An element's end on the road: (contact, sign).
type RoadEnd = (usize, f64);

/// An element's sparse row of B and its road term.
type ElementRow = (Vec<(usize, f64)>, Option<RoadEnd>);

/// The index in the full DOF list of body `b`'s motion `m`.
fn position_of(full: &[(usize, Motion)], b: usize, m: Motion) -> Option<usize> {
    full.iter().position(|&x| x == (b, m))
}

struct DofMap {
    full: Vec<(usize, Motion)>,
    reduced: Vec<usize>,
    ids: Vec<Dof>,
    names: Vec<String>,
    vertical: Vec<bool>,
}

impl Vehicle {
    /// Steps 1 and 2 of the assembly: the full DOF list, and the constraints merging members.
    fn dof_map(&self) -> Result<DofMap, ModelError> {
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
        let mut reduced: Vec<usize> = Vec::with_capacity(full.len());
        let mut ids: Vec<Dof> = Vec::new();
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
                        reduced.push(r);
                    } else {
                        let r = names.len();
                        constraint_dof[ci] = Some(r);
                        reduced.push(r);
                        ids.push(Dof {
                            owner: DofOwner::Constraint(ci),
                            motion: m,
                        });
                        names.push(m.label(&self.constraints[ci].name));
                        vertical.push(m.is_vertical());
                    }
                }
                None => {
                    reduced.push(names.len());
                    ids.push(Dof {
                        owner: DofOwner::Body(b),
                        motion: m,
                    });
                    names.push(m.label(&self.bodies[b].symbol));
                    vertical.push(m.is_vertical());
                }
            }
        }
        Ok(DofMap {
            full,
            reduced,
            ids,
            names,
            vertical,
        })
    }
}
