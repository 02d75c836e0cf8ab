//! Wilson-θ time integration with a state-dependent diagonal damping (docs/model.md §4, §7).
//!
//! The equations are `M ü + (C₀ + Σ_i c_i e_i e_iᵀ) u̇ + K u = F(t)`, where the `c_i` act on a few
//! chosen DOFs (the tyres' lateral motions, where the sideslip damping `m·Fv_i/Uv` acts) and
//! depend on the state at the end of the step. Wilson's method assumes the acceleration varies
//! linearly over `τ = θΔt`, solves the equilibrium at `t + τ`,
//!
//! ```text
//!     K̂ u(t+τ) = F̂,   K̂ = K + a0 M + a1 C,   a0 = 6/τ², a1 = 3/τ,
//!     F̂ = F_t + θ (F_{t+Δt} − F_t) + M (a0 u + a2 u̇ + 2 ü) + C (a1 u + 2 u̇ + a3 ü),
//! ```
//!
//! and steps back to `t + Δt` (Bathe, *Finite Element Procedures*, table 9.3). It is
//! unconditionally stable for θ ≥ 1.37. DOFs without mass (the paper's tyres) are fine as long
//! as `K̂` is invertible, which their damping guarantees.
//!
//! Because only the `c_i` change from step to step and from iteration to iteration, `K̂` is
//! inverted once, for `c = 0`, and each iteration applies the low-rank correction
//!
//! ```text
//!     (P⁻¹ + E D Eᵀ)⁻¹ = P − W D (I + S D)⁻¹ Wᵀ,   P = K̂₀⁻¹,  W = P E,  S = Eᵀ P E,  D = a1 diag(c)
//! ```
//!
//! (Woodbury's identity in the form that admits `c_i = 0`, a lifted tyre). An iteration then
//! costs a 4×4 solve and two n×4 products instead of a factorisation.

// A step's loops run over the lanes of a group, `for q in 0..W`, indexing several arrays by
// the same lane: iterator chains would hide the one pattern the compiler is meant to vectorise.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use super::error::ModelError;

/// Settings of the Wilson-θ integrator and its per-step iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WilsonSettings {
    /// θ ≥ 1.37 (1.4 by default).
    pub theta: f64,
    /// Time step Δt (s).
    pub dt_s: f64,
    /// The iteration stops when the change measure returned by the refresh function (for the
    /// vehicle, the largest change of any contact force, N) is at most this.
    pub tolerance: f64,
    /// The most iterations a step takes: a step that reaches it is accepted with its last
    /// iterate and reported as not converged ([`Iterations::converged`]).
    pub max_iterations: usize,
}

impl Default for WilsonSettings {
    fn default() -> Self {
        Self {
            theta: 1.4,
            dt_s: 0.005,
            tolerance: 1e-3,
            max_iterations: 50,
        }
    }
}

impl WilsonSettings {
    /// Checks θ and Δt (docs/model.md §7).
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.dt_s.is_finite() && self.dt_s > 0.0) {
            return Err(ModelError::InvalidTimeStep { dt_s: self.dt_s });
        }
        if !(self.theta.is_finite() && self.theta >= 1.37) {
            return Err(ModelError::UnstableTheta { theta: self.theta });
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(ModelError::OutOfRange {
                name: "solver.tolerance_n",
                value: self.tolerance,
                allowed: "(0, ∞)",
            });
        }
        if self.max_iterations == 0 {
            return Err(ModelError::OutOfRange {
                name: "solver.max_iterations",
                value: 0.0,
                allowed: "1 or more",
            });
        }
        Ok(())
    }
}

/// Displacements, velocities and accelerations at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

impl State {
    /// All zero: static equilibrium when displacements are measured from it.
    pub fn zeros(n: usize) -> Self {
        Self {
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
        }
    }
}

/// The integrator, with `K̂₀⁻¹` and the low-rank pieces precomputed for one system and Δt.
#[derive(Debug, Clone)]
pub struct WilsonTheta {
    settings: WilsonSettings,
    n: usize,
    /// The mass matrix: its diagonal when it is diagonal (lumped masses), else dense.
    mass: MassMatrix,
    /// The constant damping `C₀`, sparse by rows (a vehicle's is mostly zeros).
    damping: SparseRows,
    /// `K̂₀⁻¹`, row-major n×n.
    p: Vec<f64>,
    /// `W = P E`, column j at `w[j*n..]`.
    w: Vec<f64>,
    /// `S = Eᵀ P E`, row-major m×m.
    s: Vec<f64>,
    variable_dofs: Vec<usize>,
    c: [f64; 9],
}

impl WilsonTheta {
    /// Prepares the integrator for `M ü + (C + Σ c_i e_i e_iᵀ) u̇ + K u = F` with the
    /// variable damping on `variable_dofs`.
    pub fn new(
        mass: &DMatrix<f64>,
        damping: &DMatrix<f64>,
        stiffness: &DMatrix<f64>,
        variable_dofs: &[usize],
        settings: WilsonSettings,
    ) -> Result<Self, ModelError> {
        settings.validate()?;
        if variable_dofs.len() > MAX_VARIABLE {
            return Err(ModelError::OutOfRange {
                name: "contact points",
                value: variable_dofs.len() as f64,
                allowed: "at most 8",
            });
        }
        let n = mass.nrows();
        let (theta, dt) = (settings.theta, settings.dt_s);
        let tau = theta * dt;
        let a0 = 6.0 / (tau * tau);
        let a1 = 3.0 / tau;
        let c = [
            a0,
            a1,
            2.0 * a1,
            tau / 2.0,
            a0 / theta,
            -2.0 * a1 / theta,
            1.0 - 3.0 / theta,
            dt / 2.0,
            dt * dt / 6.0,
        ];
        let k_hat = stiffness + mass * a0 + damping * a1;
        let p = k_hat
            .try_inverse()
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .ok_or(ModelError::SingularSystem { dt_s: dt, theta })?;
        let m = variable_dofs.len();
        let mut w = vec![0.0; n * m];
        let mut s = vec![0.0; m * m];
        for (j, &dj) in variable_dofs.iter().enumerate() {
            for i in 0..n {
                w[j * n + i] = p[(i, dj)];
            }
            for (l, &dl) in variable_dofs.iter().enumerate() {
                s[l * m + j] = p[(dl, dj)];
            }
        }
        let row_major = |a: &DMatrix<f64>| {
            let mut out = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    out[i * n + j] = a[(i, j)];
                }
            }
            out
        };
        let is_diagonal = (0..n).all(|i| (0..n).all(|j| i == j || mass[(i, j)] == 0.0));
        let mass = if is_diagonal {
            MassMatrix::Diagonal(mass.diagonal().iter().copied().collect())
        } else {
            MassMatrix::Dense(row_major(mass))
        };
        Ok(Self {
            settings,
            n,
            mass,
            damping: SparseRows::new(damping),
            p: row_major(&p),
            w,
            s,
            variable_dofs: variable_dofs.to_vec(),
            c,
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> WilsonSettings {
        self.settings
    }

    /// Whether `other` integrates the same system with the same settings: runs of the two
    /// may share a batch.
    pub fn same_system(&self, other: &WilsonTheta) -> bool {
        self.settings == other.settings
            && self.p == other.p
            && self.w == other.w
            && self.s == other.s
            && self.variable_dofs == other.variable_dofs
            && self.mass == other.mass
            && self.damping == other.damping
    }

    /// The DOFs of the system.
    pub fn dofs(&self) -> usize {
        self.n
    }

    /// The DOFs with variable damping, in the order of the coefficients.
    pub fn variable_dofs(&self) -> &[usize] {
        &self.variable_dofs
    }

    /// Advances every lane of `batch` by one step from the loads at both ends of the step
    /// ([`Lanes::loads_mut`]).
    ///
    /// Lanes are advanced in groups of `W`, each quantity of a group held as one
    /// `[f64; W]` per DOF, so that every product of the step is a loop over the group's
    /// lanes of fixed length that the compiler unrolls and vectorises: `F̂` and `y₀ = P F̂`
    /// are a 15×15 by 15×4 product, the low-rank correction two 15×4 by 4×4 ones, and the
    /// correction's 4×4 system is eliminated for the group's lanes together.
    ///
    /// Each lane keeps its own iteration: on entry its coefficients are those of the end of
    /// its previous step; after each solve, `refresh(group, trial, coeffs, change)` is shown
    /// the group's trial end-of-step states and writes, for every lane, the coefficients a
    /// trial implies into `coeffs` (which hold the lane's present ones on entry) and how much
    /// its measure changed into `change` (for the vehicle: the largest contact-force change,
    /// N), updating its own per-lane state only for the lanes still [`GroupTrial::pending`].
    /// A lane is accepted once its change is at most the tolerance, and from then on the
    /// further solves other lanes of its group need leave it untouched; its coefficients are
    /// then those of the end of the step. When `max_iterations` solves leave a larger change,
    /// the last solve is accepted all the same (its state, and the coefficients it implies)
    /// and the lane's step is reported as not converged ([`Lanes::iterations`]): the caller
    /// counts such steps rather than losing the run (a cap of 1 is the semi-implicit scheme
    /// that lags the coefficients by one step).
    ///
    /// With a lane's `accept_unmoved` ([`Lanes::set_accept_unmoved`]), its first solve also
    /// stands when the new coefficients move the variable damping's force `c_i·u̇_i` on its
    /// DOFs by no more than the tolerance: the coefficients act on the state only through
    /// that force, so a further iteration would repeat the solve to round-off. This is the
    /// case of a vehicle on a road without wind, where the tyres do not move sideways (both
    /// tracks see one profile: the road model has one profile for both wheel tracks) and the contact forces, though they change from step
    /// to step, change nothing else.
    ///
    /// Every operation on a lane is the same whatever the other lanes hold, so a lane's
    /// answer does not depend on the batch it runs in: a batch of one is a single run.
    /// On a singular or non-finite solve the step stops with the first such lane.
    #[inline(always)]
    pub fn step<const W: usize, F>(&self, batch: &mut Lanes<W>, mut refresh: F) -> Result<(), StepFailure>
    where
        F: FnMut(usize, &GroupTrial<'_, W>, &mut [Lane<W>], &mut Lane<W>),
    {
        let groups = batch.len.div_ceil(W);
        for group in 0..groups {
            let in_use = (batch.len - group * W).min(W);
            self.first_solve(batch, group);
            if self.variable_dofs.is_empty() {
                self.step_group_fixed(batch, group, in_use, &mut refresh)?;
            } else {
                self.step_group(batch, group, in_use, &mut refresh)?;
            }
        }
        Ok(())
    }

    /// The first solve of a step for one group: `F̂` from the loads and the present state (its
    /// inertia and damping terms kept in the work space's `tm`, `tc`) and `y₀ = P F̂`, the
    /// end of the step's displacement at `t + θΔt` without the variable damping.
    #[inline(always)]
    fn first_solve<const W: usize>(&self, b: &mut Lanes<W>, group: usize) {
        let n = self.n;
        let [a0, a1, a2, a3, ..] = self.c;
        let theta = self.settings.theta;
        let (u, v, a) = (b.u.group(group), b.v.group(group), b.a.group(group));
        let (load_t, load_t1) = (b.load_t.group(group), b.load_t1.group(group));
        let Work { tm, tc, fhat, y0, .. } = &mut b.work;
        let (tm, tc, fhat, y0) = (&mut tm[..n], &mut tc[..n], &mut fhat[..n], &mut y0[..n]);
        let (u, v, a) = (&u[..n], &v[..n], &a[..n]);
        // The inertia and damping terms of F̂.
        for i in 0..n {
            for q in 0..W {
                tm[i][q] = a0 * u[i][q] + a2 * v[i][q] + 2.0 * a[i][q];
                tc[i][q] = a1 * u[i][q] + 2.0 * v[i][q] + a3 * a[i][q];
            }
        }
        for i in 0..n {
            let mut f = [0.0; W];
            for q in 0..W {
                f[q] = load_t[i][q] + theta * (load_t1[i][q] - load_t[i][q]);
            }
            match &self.mass {
                MassMatrix::Diagonal(d) => {
                    for q in 0..W {
                        f[q] += d[i] * tm[i][q];
                    }
                }
                MassMatrix::Dense(mm) => {
                    for k in 0..n {
                        let mik = mm[i * n + k];
                        for q in 0..W {
                            f[q] += mik * tm[k][q];
                        }
                    }
                }
            }
            for &(k, cik) in self.damping.row(i) {
                for q in 0..W {
                    f[q] += cik * tc[k][q];
                }
            }
            fhat[i] = f;
        }
        // y₀ = P F̂, row by row, each row's sums held in registers across the group's lanes
        // (column by column, each partial sum would pass through memory n times), and
        // [`ROW_BLOCK`] rows at a time: one row's sum is a chain of n dependent additions,
        // so rows summed side by side keep the adder busy. Each row still adds its terms in
        // column order, so the sums are the same to the last bit.
        matrix_times(&self.p, fhat, y0);
    }

    /// [`WilsonTheta::step`] for one group of a system without variable damping: its first
    /// solve is the step, nothing to iterate, and the new state is written in place. `refresh`
    /// is shown it once (with no coefficients to write).
    #[inline(always)]
    fn step_group_fixed<const W: usize, F>(
        &self,
        b: &mut Lanes<W>,
        group: usize,
        in_use: usize,
        refresh: &mut F,
    ) -> Result<(), StepFailure>
    where
        F: FnMut(usize, &GroupTrial<'_, W>, &mut [Lane<W>], &mut Lane<W>),
    {
        let n = self.n;
        let y0 = &b.work.y0[..n];
        let (u, v, a) = (b.u.group_mut(group), b.v.group_mut(group), b.a.group_mut(group));
        for i in 0..n {
            for q in 0..W {
                (a[i][q], v[i][q], u[i][q]) = self.end_of_step(y0[i][q], u[i][q], v[i][q], a[i][q]);
            }
        }
        let mut pending = [false; W];
        pending[..in_use].fill(true);
        let mut change = [0.0; W];
        let trial = GroupTrial {
            u: &b.u.group(group)[..n],
            v: &b.v.group(group)[..n],
            pending,
        };
        refresh(group, &trial, &mut [], &mut change);
        let a = &b.a.group(group)[..n];
        for q in 0..in_use {
            if !(change[q].is_finite() && a.iter().all(|x| x[q].is_finite())) {
                return Err(StepFailure::NonFinite { lane: group * W + q });
            }
            b.iterations[group * W + q] = Iterations {
                count: 1,
                converged: true,
                change: change[q],
            };
        }
        Ok(())
    }

    /// The acceleration, velocity and displacement at `t + Δt` from the displacement `y` at
    /// `t + θΔt` and the state at `t` (Wilson-θ: the acceleration varies linearly over the
    /// extended step).
    #[inline(always)]
    fn end_of_step(&self, y: f64, u: f64, v: f64, a: f64) -> (f64, f64, f64) {
        let [_, _, _, _, a4, a5, a6, a7, a8] = self.c;
        let dt = self.settings.dt_s;
        let acc = a4 * (y - u) + a5 * v + a6 * a;
        (acc, v + a7 * (acc + a), u + dt * v + a8 * (acc + 2.0 * a))
    }

    /// [`WilsonTheta::step`] for one group, whose first `in_use` lanes are runs.
    #[inline(always)]
    fn step_group<const W: usize, F>(
        &self,
        b: &mut Lanes<W>,
        group: usize,
        in_use: usize,
        refresh: &mut F,
    ) -> Result<(), StepFailure>
    where
        F: FnMut(usize, &GroupTrial<'_, W>, &mut [Lane<W>], &mut Lane<W>),
    {
        let (n, m) = (self.n, self.variable_dofs.len());
        let tolerance = self.settings.tolerance;
        let (u, v, a) = (b.u.group(group), b.v.group(group), b.a.group(group));
        let (u, v, a) = (&u[..n], &v[..n], &a[..n]);
        let mut w = b.work.slices(n, m);
        // The accepted states start as the present ones: a lane beyond `in_use` keeps its
        // own (zero) state, and the whole group is copied back at the end as whole lanes.
        w.su.copy_from_slice(u);
        w.sv.copy_from_slice(v);
        w.sa.copy_from_slice(a);
        let mut pending = [false; W];
        pending[..in_use].fill(true);
        let accept_unmoved = b.accept_unmoved[group];
        let coeffs = b.coeffs.group_mut(group);
        // At least one solve, whatever the settings say.
        let max_iterations = self.settings.max_iterations.max(1);
        let mut iteration = 0;
        while pending.iter().any(|p| *p) {
            iteration += 1;
            self.trial(&mut w, coeffs, (u, v, a))
                .map_err(|q| StepFailure::Singular { lane: group * W + q })?;
            w.new_coeffs[..m].copy_from_slice(&coeffs[..m]);
            let mut change = [0.0; W];
            let trial = GroupTrial {
                u: &w.tu[..n],
                v: &w.tv[..n],
                pending,
            };
            refresh(group, &trial, &mut w.new_coeffs[..m], &mut change);
            let (new_coeffs, tu, tv, ta) = (&*w.new_coeffs, &*w.tu, &*w.tv, &*w.ta);
            for q in 0..in_use {
                if !pending[q] {
                    continue;
                }
                if !(change[q].is_finite() && ta[..n].iter().all(|x| x[q].is_finite())) {
                    return Err(StepFailure::NonFinite { lane: group * W + q });
                }
                let unmoved = accept_unmoved[q]
                    && self
                        .variable_dofs
                        .iter()
                        .enumerate()
                        .all(|(j, &dj)| ((new_coeffs[j][q] - coeffs[j][q]) * tv[dj][q]).abs() <= tolerance);
                for j in 0..m {
                    coeffs[j][q] = new_coeffs[j][q];
                }
                let converged = change[q] <= tolerance || unmoved;
                if converged || iteration >= max_iterations {
                    pending[q] = false;
                    b.iterations[group * W + q] = Iterations {
                        count: iteration,
                        converged,
                        change: change[q],
                    };
                    // Accepted: the trial is the lane's new state, kept aside until every
                    // lane of the group is done with the old one.
                    for i in 0..n {
                        w.su[i][q] = tu[i][q];
                        w.sv[i][q] = tv[i][q];
                        w.sa[i][q] = ta[i][q];
                    }
                }
            }
        }
        let (u, v, a) = (b.u.group_mut(group), b.v.group_mut(group), b.a.group_mut(group));
        u[..n].copy_from_slice(w.su);
        v[..n].copy_from_slice(w.sv);
        a[..n].copy_from_slice(w.sa);
        Ok(())
    }

    /// One trial of a group at the variable damping `coeffs`: `y = P F̂(c)` (the variable
    /// damping also enters F̂ through C: a1 u + 2 u̇ + a3 ü), corrected by the low-rank update,
    /// and the state at `t + Δt` from it (`tu`, `tv`, `ta`) from the present one `(u, v, a)`.
    /// Err(lane) if the correction's elimination meets a vanishing pivot.
    #[inline(always)]
    fn trial<const W: usize>(
        &self,
        w: &mut GroupWork<'_, W>,
        coeffs: &[Lane<W>],
        (u, v, a): (&[Lane<W>], &[Lane<W>], &[Lane<W>]),
    ) -> Result<(), usize> {
        let (n, m) = (self.n, self.variable_dofs.len());
        let y = &mut *w.y;
        y[..n].copy_from_slice(&w.y0[..n]);
        for (j, &dj) in self.variable_dofs.iter().enumerate() {
            for q in 0..W {
                w.g[j][q] = coeffs[j][q] * w.tc[dj][q];
            }
        }
        for j in 0..m {
            let wj = &self.w[j * n..(j + 1) * n];
            for (y, wij) in y[..n].iter_mut().zip(wj) {
                for q in 0..W {
                    y[q] += w.g[j][q] * wij;
                }
            }
        }
        // z = (I + S D)⁻¹ y_d, then u(t+τ) = y − W D z.
        let dz = self.solve_correction(coeffs, y, w.system)?;
        for j in 0..m {
            let wj = &self.w[j * n..(j + 1) * n];
            for (y, wij) in y[..n].iter_mut().zip(wj) {
                for q in 0..W {
                    y[q] -= dz[j][q] * wij;
                }
            }
        }
        for i in 0..n {
            for q in 0..W {
                (w.ta[i][q], w.tv[i][q], w.tu[i][q]) = self.end_of_step(y[i][q], u[i][q], v[i][q], a[i][q]);
            }
        }
        Ok(())
    }

    /// Solves `(I + S D) z = y_d`, `D = a1 diag(c)`, for a group's lanes and returns `D z`.
    /// The matrix is `I + S D` with `S` symmetric positive definite and `D ≥ 0`, so every
    /// leading principal minor is at least 1 (they are those of `I + D½ S D½`) and
    /// elimination needs no pivoting: the same operations for every lane, which is what lets
    /// it run across them. Err(lane) if a pivot vanishes all the same.
    #[inline(always)]
    fn solve_correction<const W: usize>(
        &self,
        coeffs: &[Lane<W>],
        y: &[Lane<W>],
        a: &mut [Lane<W>],
    ) -> Result<[Lane<W>; MAX_VARIABLE], usize> {
        let m = self.variable_dofs.len();
        let a1 = self.c[1];
        let cols = m + 1;
        // The augmented m×(m+1) system, entry (r, c) at r·(m+1) + c.
        for r in 0..m {
            for c in 0..m {
                let s_rc = self.s[r * m + c] * a1;
                let identity = if r == c { 1.0 } else { 0.0 };
                for q in 0..W {
                    a[r * cols + c][q] = s_rc * coeffs[c][q] + identity;
                }
            }
            a[r * cols + m] = y[self.variable_dofs[r]];
        }
        for col in 0..m {
            let pivot = a[col * cols + col];
            if let Some(q) = pivot.iter().position(|p| p.is_nan() || p.abs() < 1e-300) {
                return Err(q);
            }
            for row in col + 1..m {
                let mut f = [0.0; W];
                for q in 0..W {
                    f[q] = a[row * cols + col][q] / pivot[q];
                }
                for k in col..cols {
                    let p = a[col * cols + k];
                    for q in 0..W {
                        a[row * cols + k][q] -= f[q] * p[q];
                    }
                }
            }
        }
        // Back substitution, then D z, where the correction's products want it.
        let mut z = [[0.0; W]; MAX_VARIABLE];
        for row in (0..m).rev() {
            let mut s = a[row * cols + m];
            for k in row + 1..m {
                for q in 0..W {
                    s[q] -= a[row * cols + k][q] * z[k][q];
                }
            }
            for q in 0..W {
                z[row][q] = s[q] / a[row * cols + row][q];
            }
        }
        let mut dz = [[0.0; W]; MAX_VARIABLE];
        for j in 0..m {
            for q in 0..W {
                dz[j][q] = a1 * coeffs[j][q] * z[j][q];
            }
        }
        Ok(dz)
    }
}

/// The most DOFs with variable damping (one per tyre; eight covers a four-axle vehicle).
pub const MAX_VARIABLE: usize = 8;

mod lanes;
mod matrices;

pub use lanes::*;
use matrices::{MassMatrix, SparseRows, matrix_times};

#[cfg(test)]
mod tests;
