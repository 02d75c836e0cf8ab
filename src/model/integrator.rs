//! Wilson-θ time integration with a state-dependent diagonal damping (SPEC §4, §7).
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
    /// Checks θ and Δt (SPEC §7).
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
    // Work space, kept to avoid allocating on every step.
    tm: Vec<f64>,
    tc: Vec<f64>,
    fhat: Vec<f64>,
    y0: Vec<f64>,
    y: Vec<f64>,
    trial: State,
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
            tm: vec![0.0; n],
            tc: vec![0.0; n],
            fhat: vec![0.0; n],
            y0: vec![0.0; n],
            y: vec![0.0; n],
            trial: State::zeros(n),
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> WilsonSettings {
        self.settings
    }

    /// Advances `state` by one step from the loads at both ends of the step.
    ///
    /// `coeffs` holds the variable damping coefficients to try first (on entry, those of the
    /// end of the previous step). After each solve, `refresh` is shown the trial end-of-step
    /// state; it writes the coefficients that state implies into `coeffs` and returns how much
    /// its measure changed (for the vehicle: the largest contact-force change, N). The step is
    /// accepted once that change is at most the tolerance; `coeffs` then holds the end-of-step
    /// coefficients, ready for the next step. When `max_iterations` solves leave a larger
    /// change, the last solve is accepted all the same (its state, and in `coeffs` the
    /// coefficients it implies) and the step is reported as not converged: the caller counts
    /// such steps rather than losing the run (a cap of 1 is the semi-implicit scheme that
    /// lags the coefficients by one step).
    ///
    /// With `accept_unmoved`, the first solve also stands when the new coefficients move the
    /// variable damping's force `c_i·u̇_i` on its DOFs by no more than the tolerance: the
    /// coefficients act on the state only through that force, so a further iteration would
    /// repeat the solve to round-off. This is the case of a vehicle on a road without wind,
    /// where the tyres do not move sideways (both tracks see one profile, SPEC §6) and the
    /// contact forces, though they change from step to step, change nothing else.
    #[allow(clippy::too_many_arguments)]
    pub fn step<F>(
        &mut self,
        state: &mut State,
        load_t: &[f64],
        load_t1: &[f64],
        coeffs: &mut [f64],
        time_s: f64,
        accept_unmoved: bool,
        mut refresh: F,
    ) -> Result<Iterations, ModelError>
    where
        F: FnMut(&State, &mut [f64]) -> f64,
    {
        let n = self.n;
        let m = self.variable_dofs.len();
        let [a0, a1, a2, a3, a4, a5, a6, a7, a8] = self.c;
        let theta = self.settings.theta;
        let dt = self.settings.dt_s;
        for i in 0..n {
            let (u, v, a) = (state.u[i], state.v[i], state.a[i]);
            self.tm[i] = a0 * u + a2 * v + 2.0 * a;
            self.tc[i] = a1 * u + 2.0 * v + a3 * a;
        }
        for i in 0..n {
            let inertia = match &self.mass {
                MassMatrix::Diagonal(d) => d[i] * self.tm[i],
                MassMatrix::Dense(m) => dot(&m[i * n..(i + 1) * n], &self.tm),
            };
            self.fhat[i] = load_t[i] + theta * (load_t1[i] - load_t[i]) + inertia + self.damping.row_dot(i, &self.tc);
        }
        for i in 0..n {
            self.y0[i] = dot(&self.p[i * n..(i + 1) * n], &self.fhat);
        }
        let mut g = [0.0; MAX_VARIABLE];
        let mut dz = [0.0; MAX_VARIABLE];
        // At least one solve, whatever the settings say.
        let max_iterations = self.settings.max_iterations.max(1);
        let mut iteration = 0;
        loop {
            iteration += 1;
            // y = P F̂(c): the variable damping also enters F̂ through C (a1 u + 2 u̇ + a3 ü).
            self.y.copy_from_slice(&self.y0);
            for j in 0..m {
                g[j] = coeffs[j] * self.tc[self.variable_dofs[j]];
                axpy(g[j], &self.w[j * n..(j + 1) * n], &mut self.y);
            }
            // z = (I + S D)⁻¹ y_d, then u(t+τ) = y − W D z.
            let mut a = [[0.0; MAX_VARIABLE + 1]; MAX_VARIABLE];
            for (l, row) in a.iter_mut().take(m).enumerate() {
                for j in 0..m {
                    row[j] = self.s[l * m + j] * a1 * coeffs[j] + if l == j { 1.0 } else { 0.0 };
                }
                row[m] = self.y[self.variable_dofs[l]];
            }
            let z = solve_small(&mut a, m).ok_or(ModelError::SingularSystem { dt_s: dt, theta })?;
            for j in 0..m {
                dz[j] = a1 * coeffs[j] * z[j];
                axpy(-dz[j], &self.w[j * n..(j + 1) * n], &mut self.y);
            }
            let mut finite = true;
            for i in 0..n {
                let (u, v, a) = (state.u[i], state.v[i], state.a[i]);
                let acc = a4 * (self.y[i] - u) + a5 * v + a6 * a;
                self.trial.a[i] = acc;
                self.trial.v[i] = v + a7 * (acc + a);
                self.trial.u[i] = u + dt * v + a8 * (acc + 2.0 * a);
                finite &= acc.is_finite();
            }
            if !finite {
                return Err(ModelError::NonFinite { time_s });
            }
            let mut before = [0.0; MAX_VARIABLE];
            before[..m].copy_from_slice(&coeffs[..m]);
            let change = refresh(&self.trial, coeffs);
            if !change.is_finite() {
                return Err(ModelError::NonFinite { time_s });
            }
            let unmoved = accept_unmoved
                && (0..m).all(|j| {
                    ((coeffs[j] - before[j]) * self.trial.v[self.variable_dofs[j]]).abs() <= self.settings.tolerance
                });
            let converged = change <= self.settings.tolerance || unmoved;
            if converged || iteration >= max_iterations {
                state.u.copy_from_slice(&self.trial.u);
                state.v.copy_from_slice(&self.trial.v);
                state.a.copy_from_slice(&self.trial.a);
                return Ok(Iterations {
                    count: iteration,
                    converged,
                    change,
                });
            }
        }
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
#[derive(Debug, Clone)]
enum MassMatrix {
    Diagonal(Vec<f64>),
    /// Row-major n×n.
    Dense(Vec<f64>),
}

/// A matrix stored as its non-zero entries row by row.
#[derive(Debug, Clone)]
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

    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        self.entries[self.starts[i]..self.starts[i + 1]]
            .iter()
            .map(|&(j, a)| a * x[j])
            .sum()
    }
}

/// The most DOFs with variable damping (one per tyre; eight covers a four-axle vehicle).
pub const MAX_VARIABLE: usize = 8;

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[inline]
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Gaussian elimination with partial pivoting on an augmented m×(m+1) system.
fn solve_small(a: &mut [[f64; MAX_VARIABLE + 1]; MAX_VARIABLE], m: usize) -> Option<[f64; MAX_VARIABLE]> {
    for col in 0..m {
        let pivot = (col..m).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        let (top, bottom) = a.split_at_mut(col + 1);
        let pivot_row = &top[col];
        for row in bottom.iter_mut().take(m - col - 1) {
            let f = row[col] / pivot_row[col];
            for (x, p) in row[col..=m].iter_mut().zip(&pivot_row[col..=m]) {
                *x -= f * p;
            }
        }
    }
    let mut x = [0.0; MAX_VARIABLE];
    for row in (0..m).rev() {
        let mut s = a[row][m];
        for k in row + 1..m {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut w = WilsonTheta::new(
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
            w.step(&mut s, &[f], &[f], &mut [], n as f64 * dt, false, |_, _| 0.0)
                .unwrap();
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
        let mut w = WilsonTheta::new(&mass, &damp, &stiff, &[2], settings).unwrap();
        let mut s = State::zeros(3);
        let cvar = 7.5;
        let load = [0.0, 10.0, 5.0];
        w.step(&mut s, &load, &load, &mut [cvar], 0.005, false, |_, c| {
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
            let mut w = WilsonTheta::new(&mass, &damp, &stiff, &[1], WilsonSettings::default()).unwrap();
            let mut s = State::zeros(2);
            let mut c = [1.0];
            let mut last = 0.0;
            let mut iterations = 0;
            for n in 0..20 {
                // The coefficient follows the loaded DOF's displacement, as the sideslip
                // damping follows the contact forces.
                iterations += w
                    .step(
                        &mut s,
                        &load,
                        &load,
                        &mut c,
                        n as f64 * 0.005,
                        accept_unmoved,
                        |t, c| {
                            let f = 1.0 + 1e4 * t.u[0];
                            c[0] = f;
                            let change = (f - last).abs();
                            last = f;
                            change
                        },
                    )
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
    fn a_refresh_that_never_settles_is_accepted_at_the_cap_and_reported() {
        let (m, c, k) = sdof(1.0, 1.0, 1.0);
        let mut w = WilsonTheta::new(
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
        let r = w.step(&mut s, &[1.0], &[1.0], &mut [1.0], 0.1, false, |_, c| {
            c[0] += 1.0;
            1.0
        });
        let r = r.unwrap();
        assert_eq!((r.count, r.converged, r.change), (3, false, 1.0));
        // The coefficient the refresh wrote last is kept for the next step.
        let mut c = [1.0];
        let mut s = State::zeros(1);
        w.step(&mut s, &[1.0], &[1.0], &mut c, 0.1, false, |_, c| {
            c[0] += 1.0;
            1.0
        })
        .unwrap();
        assert_eq!(c[0], 4.0);
    }
}
