//! The integrator against closed forms and its own slower paths.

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
