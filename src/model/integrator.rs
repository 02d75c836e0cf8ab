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
        // The work space as local slices of their exact lengths: their bounds live in
        // registers, and the loops below index them without checks.
        let Work {
            tc,
            y0,
            y,
            tu,
            tv,
            ta,
            su,
            sv,
            sa,
            g,
            new_coeffs,
            system,
            ..
        } = &mut b.work;
        let (tc, y0, y) = (&tc[..n], &y0[..n], &mut y[..n]);
        let (tu, tv, ta, su, sv, sa) = (
            &mut tu[..n],
            &mut tv[..n],
            &mut ta[..n],
            &mut su[..n],
            &mut sv[..n],
            &mut sa[..n],
        );
        let (g, new_coeffs) = (&mut g[..m], &mut new_coeffs[..m]);
        let (u, v, a) = (&u[..n], &v[..n], &a[..n]);
        // The accepted states start as the present ones: a lane beyond `in_use` keeps its
        // own (zero) state, and the whole group is copied back at the end as whole lanes.
        su.copy_from_slice(u);
        sv.copy_from_slice(v);
        sa.copy_from_slice(a);
        let mut pending = [false; W];
        pending[..in_use].fill(true);
        let accept_unmoved = b.accept_unmoved[group];
        let coeffs = b.coeffs.group_mut(group);
        // At least one solve, whatever the settings say.
        let max_iterations = self.settings.max_iterations.max(1);
        let mut iteration = 0;
        while pending.iter().any(|p| *p) {
            iteration += 1;
            // y = P F̂(c): the variable damping also enters F̂ through C (a1 u + 2 u̇ + a3 ü).
            y[..n].copy_from_slice(&y0[..n]);
            for (j, &dj) in self.variable_dofs.iter().enumerate() {
                for q in 0..W {
                    g[j][q] = coeffs[j][q] * tc[dj][q];
                }
            }
            for j in 0..m {
                let wj = &self.w[j * n..(j + 1) * n];
                for (y, wij) in y[..n].iter_mut().zip(wj) {
                    for q in 0..W {
                        y[q] += g[j][q] * wij;
                    }
                }
            }
            // z = (I + S D)⁻¹ y_d, then u(t+τ) = y − W D z.
            let dz = self
                .solve_correction(coeffs, y, system)
                .map_err(|q| StepFailure::Singular { lane: group * W + q })?;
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
                    (ta[i][q], tv[i][q], tu[i][q]) = self.end_of_step(y[i][q], u[i][q], v[i][q], a[i][q]);
                }
            }
            new_coeffs[..m].copy_from_slice(&coeffs[..m]);
            let mut change = [0.0; W];
            let trial = GroupTrial {
                u: &tu[..n],
                v: &tv[..n],
                pending,
            };
            refresh(group, &trial, &mut new_coeffs[..m], &mut change);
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
                        su[i][q] = tu[i][q];
                        sv[i][q] = tv[i][q];
                        sa[i][q] = ta[i][q];
                    }
                }
            }
        }
        let (u, v, a) = (b.u.group_mut(group), b.v.group_mut(group), b.a.group_mut(group));
        u[..n].copy_from_slice(su);
        v[..n].copy_from_slice(sv);
        a[..n].copy_from_slice(sa);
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

/// The rows of `P` that [`WilsonTheta::step`] sums side by side: five independent chains of
/// additions hide an addition's latency, and five divide the truck's 15 DOFs.
const ROW_BLOCK: usize = 5;

/// `out = A x` for the square row-major matrix `a` (`n = x.len()`) and every lane, in blocks
/// of [`ROW_BLOCK`] rows and the rest one by one, each sum taken in column order.
#[inline(always)]
fn matrix_times<const W: usize>(a: &[f64], x: &[Lane<W>], out: &mut [Lane<W>]) {
    let n = x.len();
    let blocks = n / ROW_BLOCK;
    for (ys, rows) in out[..blocks * ROW_BLOCK]
        .chunks_exact_mut(ROW_BLOCK)
        .zip(a.chunks_exact(n * ROW_BLOCK))
    {
        rows_times::<W, ROW_BLOCK>(rows, x, ys);
    }
    for (y, row) in out[blocks * ROW_BLOCK..n]
        .chunks_exact_mut(1)
        .zip(a[blocks * ROW_BLOCK * n..].chunks_exact(n))
    {
        rows_times::<W, 1>(row, x, y);
    }
}

/// `out[r] = Σ_k rows[r·n + k] · x[k]` for the `R` rows of `rows` (row-major, `n = x.len()`
/// columns) and every lane, each sum taken in column order.
#[inline(always)]
fn rows_times<const W: usize, const R: usize>(rows: &[f64], x: &[Lane<W>], out: &mut [Lane<W>]) {
    let n = x.len();
    let (rows, out) = (&rows[..R * n], &mut out[..R]);
    let mut sums = [[0.0; W]; R];
    for (k, xk) in x.iter().enumerate() {
        for r in 0..R {
            let p = rows[r * n + k];
            for q in 0..W {
                sums[r][q] += p * xk[q];
            }
        }
    }
    out.copy_from_slice(&sums);
}

/// Lanes in a group of a batch of many runs: the width of the loops its step is made of. Four
/// `f64` are one AVX register or two SSE2 ones (the baseline of x86-64). A single run is a
/// batch of groups of one ([`Lanes`] with `W = 1`): the same code, compiled for one lane, so
/// that it does not pay for lanes it does not use.
pub const GROUP: usize = 4;

/// One quantity of a group's `W` lanes.
pub type Lane<const W: usize> = [f64; W];

/// Why a step could not be taken, and in which lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepFailure {
    /// The low-rank correction's system was singular.
    Singular { lane: usize },
    /// A lane's trial state or its refreshed measure was not finite.
    NonFinite { lane: usize },
}

/// The trial end-of-step states of a group, shown to the refresh function.
#[derive(Debug)]
pub struct GroupTrial<'a, const W: usize> {
    /// Displacements and velocities, one [`Lane`] per DOF.
    pub u: &'a [Lane<W>],
    pub v: &'a [Lane<W>],
    /// Whether each lane is still iterating: a refresh updates its own per-lane state (the
    /// vehicle's trial contact forces) only for these.
    pub pending: [bool; W],
}

/// A quantity with `rows` values per lane (a DOF, a contact, …) for up to a capacity of
/// lanes, held in groups of `W`: row `r` of lane `l` is element `l % W` of
/// entry `(l / W)·rows + r`, so that a group's rows are contiguous.
#[derive(Debug, Clone)]
pub struct LaneArray<const W: usize> {
    rows: usize,
    data: Vec<Lane<W>>,
}

impl<const W: usize> LaneArray<W> {
    /// Zeros for `capacity` lanes.
    pub fn new(rows: usize, capacity: usize) -> Self {
        Self {
            rows,
            data: vec![[0.0; W]; rows * capacity.div_ceil(W).max(1)],
        }
    }

    /// Row `row` of lane `slot`.
    #[inline]
    pub fn get(&self, slot: usize, row: usize) -> f64 {
        self.data[(slot / W) * self.rows + row][slot % W]
    }

    /// Sets row `row` of lane `slot`.
    #[inline]
    pub fn set(&mut self, slot: usize, row: usize, value: f64) {
        self.data[(slot / W) * self.rows + row][slot % W] = value;
    }

    /// Every row of group `group`.
    #[inline]
    pub fn group(&self, group: usize) -> &[Lane<W>] {
        &self.data[group * self.rows..(group + 1) * self.rows]
    }

    /// Every row of group `group`, to write.
    #[inline]
    pub fn group_mut(&mut self, group: usize) -> &mut [Lane<W>] {
        &mut self.data[group * self.rows..(group + 1) * self.rows]
    }

    /// Moves lane `from` into slot `to` and leaves zeros behind.
    pub fn move_lane(&mut self, from: usize, to: usize) {
        for row in 0..self.rows {
            let x = self.get(from, row);
            self.set(to, row, x);
            self.set(from, row, 0.0);
        }
    }
}

/// The states of up to a capacity of runs of one system, advanced together by
/// [`WilsonTheta::step`], in groups of `W` lanes ([`LaneArray`]). Lanes occupy slots
/// `0..len`; [`Lanes::swap_remove`] ends one by moving the last into its slot. The slots of
/// the last group beyond `len` hold zeros, which a step carries along harmlessly.
#[derive(Debug, Clone)]
pub struct Lanes<const W: usize> {
    n: usize,
    m: usize,
    capacity: usize,
    len: usize,
    u: LaneArray<W>,
    v: LaneArray<W>,
    a: LaneArray<W>,
    /// The variable damping coefficients.
    coeffs: LaneArray<W>,
    /// The loads at both ends of the step, written by the caller.
    load_t: LaneArray<W>,
    load_t1: LaneArray<W>,
    /// Per group and lane: accept a first solve that leaves the variable damping's force
    /// unmoved.
    accept_unmoved: Vec<[bool; W]>,
    /// Per lane: how its last step's iteration ended.
    iterations: Vec<Iterations>,
    work: Work<W>,
}

/// A step's work space for one group, shared by the groups in turn.
#[derive(Debug, Clone)]
struct Work<const W: usize> {
    tm: Vec<Lane<W>>,
    tc: Vec<Lane<W>>,
    fhat: Vec<Lane<W>>,
    y0: Vec<Lane<W>>,
    y: Vec<Lane<W>>,
    tu: Vec<Lane<W>>,
    tv: Vec<Lane<W>>,
    ta: Vec<Lane<W>>,
    /// The accepted trials.
    su: Vec<Lane<W>>,
    sv: Vec<Lane<W>>,
    sa: Vec<Lane<W>>,
    g: Vec<Lane<W>>,
    new_coeffs: Vec<Lane<W>>,
    system: Vec<Lane<W>>,
}

impl<const W: usize> Lanes<W> {
    /// Room for `capacity` lanes of `integrator`'s system, none in use.
    pub fn new(integrator: &WilsonTheta, capacity: usize) -> Self {
        let (n, m) = (integrator.n, integrator.variable_dofs.len());
        let capacity = capacity.max(1);
        let groups = capacity.div_ceil(W);
        let rows = |r: usize| vec![[0.0; W]; r];
        let unconverged = Iterations {
            count: 0,
            converged: false,
            change: f64::NAN,
        };
        Self {
            n,
            m,
            capacity,
            len: 0,
            u: LaneArray::new(n, capacity),
            v: LaneArray::new(n, capacity),
            a: LaneArray::new(n, capacity),
            coeffs: LaneArray::new(m, capacity),
            load_t: LaneArray::new(n, capacity),
            load_t1: LaneArray::new(n, capacity),
            accept_unmoved: vec![[false; W]; groups],
            iterations: vec![unconverged; groups * W],
            work: Work {
                tm: rows(n),
                tc: rows(n),
                fhat: rows(n),
                y0: rows(n),
                y: rows(n),
                tu: rows(n),
                tv: rows(n),
                ta: rows(n),
                su: rows(n),
                sv: rows(n),
                sa: rows(n),
                g: rows(m),
                new_coeffs: rows(m),
                system: rows(m * (m + 1)),
            },
        }
    }

    /// Lanes in use.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no lane is in use.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds a lane with this state and these variable damping coefficients; returns its slot.
    ///
    /// # Panics
    /// When the batch is full, or the state or coefficients are of another size.
    pub fn push(&mut self, state: &State, coeffs: &[f64]) -> usize {
        assert!(self.len < self.capacity, "a batch of {} lanes is full", self.capacity);
        assert_eq!((state.u.len(), coeffs.len()), (self.n, self.m));
        let l = self.len;
        for i in 0..self.n {
            self.u.set(l, i, state.u[i]);
            self.v.set(l, i, state.v[i]);
            self.a.set(l, i, state.a[i]);
        }
        for (j, c) in coeffs.iter().enumerate() {
            self.coeffs.set(l, j, *c);
        }
        self.len += 1;
        l
    }

    /// Ends the lane in `slot`: the last lane moves into it (its slot becomes `slot`).
    pub fn swap_remove(&mut self, slot: usize) {
        assert!(slot < self.len);
        let last = self.len - 1;
        for array in [
            &mut self.u,
            &mut self.v,
            &mut self.a,
            &mut self.coeffs,
            &mut self.load_t,
            &mut self.load_t1,
        ] {
            if slot != last {
                array.move_lane(last, slot);
            } else {
                for row in 0..array.rows {
                    array.set(last, row, 0.0);
                }
            }
        }
        self.accept_unmoved[slot / W][slot % W] = self.accept_unmoved[last / W][last % W];
        self.iterations[slot] = self.iterations[last];
        self.len = last;
    }

    /// DOF `i`'s displacement in the lane in `slot`.
    #[inline]
    pub fn u(&self, slot: usize, i: usize) -> f64 {
        self.u.get(slot, i)
    }

    /// The variable damping coefficients of the lane in `slot`.
    pub fn coeffs(&self, slot: usize) -> Vec<f64> {
        (0..self.m).map(|j| self.coeffs.get(slot, j)).collect()
    }

    /// The state of the lane in `slot`.
    pub fn state(&self, slot: usize) -> State {
        State {
            u: (0..self.n).map(|i| self.u.get(slot, i)).collect(),
            v: (0..self.n).map(|i| self.v.get(slot, i)).collect(),
            a: (0..self.n).map(|i| self.a.get(slot, i)).collect(),
        }
    }

    /// The loads at both ends of the coming step of the group holding the lane in `slot`, one
    /// [`Lane`] per DOF, and the lane's place in them: the lane's loads are element `q` of each.
    #[inline]
    pub fn loads_mut(&mut self, slot: usize) -> (&mut [Lane<W>], &mut [Lane<W>], usize) {
        let (group, q) = (slot / W, slot % W);
        (self.load_t.group_mut(group), self.load_t1.group_mut(group), q)
    }

    /// Whether the lane in `slot` may accept a first solve that leaves the variable damping's
    /// force unmoved ([`WilsonTheta::step`]).
    #[inline]
    pub fn set_accept_unmoved(&mut self, slot: usize, accept: bool) {
        self.accept_unmoved[slot / W][slot % W] = accept;
    }

    /// How the last step's iteration of the lane in `slot` ended.
    #[inline]
    pub fn iterations(&self, slot: usize) -> Iterations {
        self.iterations[slot]
    }
}

/// How one step's iteration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iterations {
    /// Solves made.
    pub count: usize,
    /// Whether the last change was within the tolerance.
    pub converged: bool,
    /// The last change measure (N for the vehicle's contact forces).
    pub change: f64,
}

/// A mass matrix, diagonal for lumped masses.
#[derive(Debug, Clone, PartialEq)]
enum MassMatrix {
    Diagonal(Vec<f64>),
    /// Row-major n×n.
    Dense(Vec<f64>),
}

/// A matrix stored as its non-zero entries row by row.
#[derive(Debug, Clone, PartialEq)]
struct SparseRows {
    /// Row `i` holds `entries[starts[i]..starts[i + 1]]`.
    starts: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl SparseRows {
    fn new(a: &DMatrix<f64>) -> Self {
        let mut starts = vec![0];
        let mut entries = Vec::new();
        for i in 0..a.nrows() {
            entries.extend((0..a.ncols()).filter(|&j| a[(i, j)] != 0.0).map(|j| (j, a[(i, j)])));
            starts.push(entries.len());
        }
        Self { starts, entries }
    }

    /// Row `i`'s non-zero entries, (column, value).
    #[inline]
    fn row(&self, i: usize) -> &[(usize, f64)] {
        &self.entries[self.starts[i]..self.starts[i + 1]]
    }
}

/// The most DOFs with variable damping (one per tyre; eight covers a four-axle vehicle).
pub const MAX_VARIABLE: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    /// One step of a single lane, with a refresh that sees the lane's trial state and
    /// updates its coefficients in place (a batch of one).
    fn step<F>(
        w: &WilsonTheta,
        state: &mut State,
        (load_t, load_t1): (&[f64], &[f64]),
        coeffs: &mut [f64],
        accept_unmoved: bool,
        mut refresh: F,
    ) -> Result<Iterations, StepFailure>
    where
        F: FnMut(&State, &mut [f64]) -> f64,
    {
        let n = w.dofs();
        let mut lanes = Lanes::<1>::new(w, 1);
        lanes.push(state, coeffs);
        let (at_t, at_t1, q) = lanes.loads_mut(0);
        for i in 0..n {
            at_t[i][q] = load_t[i];
            at_t1[i][q] = load_t1[i];
        }
        lanes.set_accept_unmoved(0, accept_unmoved);
        w.step(&mut lanes, |_, trial, new_coeffs, change| {
            let trial_state = State {
                u: trial.u.iter().map(|x| x[0]).collect(),
                v: trial.v.iter().map(|x| x[0]).collect(),
                a: vec![0.0; n],
            };
            let mut c: Vec<f64> = new_coeffs.iter().map(|x| x[0]).collect();
            change[0] = refresh(&trial_state, &mut c);
            for (x, c) in new_coeffs.iter_mut().zip(c) {
                x[0] = c;
            }
        })?;
        *state = lanes.state(0);
        coeffs.copy_from_slice(&lanes.coeffs(0));
        Ok(lanes.iterations(0))
    }

    fn sdof(mass: f64, c: f64, k: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        (
            DMatrix::from_element(1, 1, mass),
            DMatrix::from_element(1, 1, c),
            DMatrix::from_element(1, 1, k),
        )
    }

    /// Damped oscillator under a step load from rest: the closed form.
    fn exact(t: f64, m: f64, c: f64, k: f64, f: f64) -> f64 {
        let wn = (k / m).sqrt();
        let zeta = c / (2.0 * (k * m).sqrt());
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        f / k * (1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
    }

    fn max_error(dt: f64) -> f64 {
        let (m, c, k, f) = (2.0, 3.0, 800.0, 100.0); // 3.18 Hz, ζ = 0.038
        let (mm, cc, kk) = sdof(m, c, k);
        let w = WilsonTheta::new(
            &mm,
            &cc,
            &kk,
            &[],
            WilsonSettings {
                dt_s: dt,
                ..Default::default()
            },
        )
        .unwrap();
        let mut s = State::zeros(1);
        s.a[0] = f / m; // consistent with the load at t = 0
        let mut worst: f64 = 0.0;
        let steps = (2.0 / dt).round() as usize;
        for n in 1..=steps {
            step(&w, &mut s, (&[f], &[f]), &mut [], false, |_, _| 0.0).unwrap();
            worst = worst.max((s.u[0] - exact(n as f64 * dt, m, c, k, f)).abs());
        }
        worst / (f / k)
    }

    #[test]
    fn step_response_of_a_damped_oscillator_matches_the_closed_form() {
        // 2 s (6 periods) at Δt = T/630: within 0.5 % of the static deflection.
        let e = max_error(0.0005);
        assert!(e < 5e-3, "relative error {e}");
    }

    #[test]
    fn the_error_falls_with_the_square_of_the_step() {
        let e1 = max_error(0.002);
        let e2 = max_error(0.001);
        let order = (e1 / e2).log2();
        assert!((1.7..2.3).contains(&order), "observed order {order}");
    }

    #[test]
    fn a_system_without_variable_damping_steps_as_one_with_it_at_zero() {
        // Three coupled masses: the step that takes its first solve as the step (no variable
        // damping) against the iterating one with zero coefficients, bit for bit.
        let mass = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![2.0, 1.0, 0.5]));
        let stiffness = DMatrix::from_row_slice(3, 3, &[900.0, -300.0, 0.0, -300.0, 500.0, -200.0, 0.0, -200.0, 200.0]);
        let damping = &stiffness * 0.01;
        let settings = WilsonSettings::default();
        let fixed = WilsonTheta::new(&mass, &damping, &stiffness, &[], settings).unwrap();
        let variable = WilsonTheta::new(&mass, &damping, &stiffness, &[1], settings).unwrap();
        let (mut a, mut b) = (State::zeros(3), State::zeros(3));
        let mut zero = [0.0];
        for n in 0..200 {
            let load = |n: usize| [(n as f64 * 0.05).sin() * 40.0, 0.0, 10.0];
            let (l0, l1) = (load(n), load(n + 1));
            let fixed_step = step(&fixed, &mut a, (&l0, &l1), &mut [], false, |_, _| 0.0).unwrap();
            step(&variable, &mut b, (&l0, &l1), &mut zero, false, |_, _| 0.0).unwrap();
            assert_eq!((fixed_step.count, fixed_step.converged), (1, true));
            for (x, y) in [(&a.u, &b.u), (&a.v, &b.v), (&a.a, &b.a)] {
                for (p, q) in x.iter().zip(y) {
                    assert_eq!(p.to_bits(), q.to_bits(), "step {n}");
                }
            }
        }
        assert!(a.u.iter().all(|u| u.abs() > 1e-6));
    }

    #[test]
    fn theta_below_the_stability_limit_is_refused() {
        let (m, c, k) = sdof(1.0, 0.0, 1.0);
        let s = WilsonSettings {
            theta: 1.3,
            ..Default::default()
        };
        assert_eq!(
            WilsonTheta::new(&m, &c, &k, &[], s).unwrap_err(),
            ModelError::UnstableTheta { theta: 1.3 }
        );
        let s = WilsonSettings {
            dt_s: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            WilsonTheta::new(&m, &c, &k, &[], s),
            Err(ModelError::InvalidTimeStep { .. })
        ));
    }

    #[test]
    fn the_low_rank_update_equals_a_direct_solve() {
        // Three DOFs, one massless with variable damping: compare against K̂ built in full.
        let mass = DMatrix::from_row_slice(3, 3, &[2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let damp = DMatrix::from_row_slice(3, 3, &[5.0, -1.0, 0.0, -1.0, 3.0, -2.0, 0.0, -2.0, 2.0]);
        let stiff = DMatrix::from_row_slice(3, 3, &[900.0, -300.0, 0.0, -300.0, 700.0, -400.0, 0.0, -400.0, 400.0]);
        let settings = WilsonSettings::default();
        let w = WilsonTheta::new(&mass, &damp, &stiff, &[2], settings).unwrap();
        let mut s = State::zeros(3);
        let cvar = 7.5;
        let load = [0.0, 10.0, 5.0];
        step(&w, &mut s, (&load, &load), &mut [cvar], false, |_, c| {
            c[0] = cvar;
            0.0
        })
        .unwrap();
        // Direct.
        let mut cfull = damp.clone();
        cfull[(2, 2)] += cvar;
        let tau = settings.theta * settings.dt_s;
        let khat = &stiff + &mass * (6.0 / (tau * tau)) + &cfull * (3.0 / tau);
        let fhat = nalgebra::DVector::from_row_slice(&load);
        let u_tau = khat.lu().solve(&fhat).unwrap();
        let theta = settings.theta;
        for i in 0..3 {
            let acc = 6.0 / (theta.powi(3) * settings.dt_s.powi(2)) * u_tau[i];
            assert!(
                (s.a[i] - acc).abs() < 1e-9 * acc.abs().max(1.0),
                "dof {i}: {} vs {acc}",
                s.a[i]
            );
        }
    }

    #[test]
    fn accept_unmoved_stops_only_when_the_variable_damping_force_stands_still() {
        // Two uncoupled DOFs: a loaded one, and one with variable damping that nothing moves.
        let mass = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let damp = DMatrix::from_row_slice(2, 2, &[5.0, 0.0, 0.0, 3.0]);
        let stiff = DMatrix::from_row_slice(2, 2, &[900.0, 0.0, 0.0, 700.0]);
        let run = |load: [f64; 2], accept_unmoved: bool| {
            let w = WilsonTheta::new(&mass, &damp, &stiff, &[1], WilsonSettings::default()).unwrap();
            let mut s = State::zeros(2);
            let mut c = [1.0];
            let mut last = 0.0;
            let mut iterations = 0;
            for _ in 0..20 {
                // The coefficient follows the loaded DOF's displacement, as the sideslip
                // damping follows the contact forces.
                iterations += step(&w, &mut s, (&load, &load), &mut c, accept_unmoved, |t, c| {
                    let f = 1.0 + 1e4 * t.u[0];
                    c[0] = f;
                    let change = (f - last).abs();
                    last = f;
                    change
                })
                .unwrap()
                .count;
            }
            (s, iterations)
        };
        let (plain, n_plain) = run([10.0, 0.0], false);
        let (early, n_early) = run([10.0, 0.0], true);
        assert_eq!(n_early, 20, "one solve per step");
        assert!(n_plain > 20);
        for i in 0..2 {
            assert!((plain.u[i] - early.u[i]).abs() <= 1e-12 * plain.u[i].abs().max(1e-12));
        }
        // Once the damped DOF moves, changing its coefficient moves its force: no early stop.
        let (_, n_moving) = run([10.0, 5.0], true);
        assert!(n_moving > 20);
    }

    #[test]
    fn the_blocked_product_is_the_plain_product_to_the_bit() {
        // Every size from one row to three blocks and two more, so that both the blocks and
        // the rows left over are met; values of mixed signs and magnitudes, where a sum taken
        // in another order would round differently.
        let value = |i: usize| (i as f64 * 0.7368).sin() * 10f64.powi((i % 7) as i32 - 3);
        for n in 1..=17 {
            let a: Vec<f64> = (0..n * n).map(value).collect();
            let x: Vec<Lane<4>> = (0..n)
                .map(|k| [value(3 * k + 1), value(5 * k + 2), -value(7 * k), value(k + 11)])
                .collect();
            let mut out = vec![[f64::NAN; 4]; n];
            matrix_times(&a, &x, &mut out);
            for i in 0..n {
                for q in 0..4 {
                    let mut plain = 0.0;
                    for k in 0..n {
                        plain += a[i * n + k] * x[k][q];
                    }
                    assert_eq!(out[i][q].to_bits(), plain.to_bits(), "n {n}, row {i}, lane {q}");
                }
            }
        }
    }

    #[test]
    fn a_refresh_that_never_settles_is_accepted_at_the_cap_and_reported() {
        let (m, c, k) = sdof(1.0, 1.0, 1.0);
        let w = WilsonTheta::new(
            &m,
            &c,
            &k,
            &[0],
            WilsonSettings {
                max_iterations: 3,
                ..Default::default()
            },
        )
        .unwrap();
        let mut s = State::zeros(1);
        let r = step(&w, &mut s, (&[1.0], &[1.0]), &mut [1.0], false, |_, c| {
            c[0] += 1.0;
            1.0
        });
        let r = r.unwrap();
        assert_eq!((r.count, r.converged, r.change), (3, false, 1.0));
        // The coefficient the refresh wrote last is kept for the next step.
        let mut c = [1.0];
        let mut s = State::zeros(1);
        step(&w, &mut s, (&[1.0], &[1.0]), &mut c, false, |_, c| {
            c[0] += 1.0;
            1.0
        })
        .unwrap();
        assert_eq!(c[0], 4.0);
    }
}
