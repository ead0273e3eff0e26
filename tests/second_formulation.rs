//! The reduced dynamics (M θ̈ = …, as implemented) against an independent
//! second formulation: the constrained system with the joint constraint
//! forces as unknowns, solved as one dense linear system (MODEL.md, last
//! paragraph of "Dynamics"). Link velocities, friction (in the link frame)
//! and torques are recomputed here from first principles too.

mod common;

use common::{chain_velocities, Rng};
use nalgebra::{DMatrix, DVector};
use snake_core::integrate::OdeSystem;
use snake_core::{
    Controller, GaitForm, Robot, RobotParams, Serpenoid, SnakeModel, ViscousFriction,
};

struct Case {
    params: RobotParams,
    friction: ViscousFriction,
    gait: Serpenoid,
    controller: Controller,
}

fn random_case(rng: &mut Rng, n: usize) -> Case {
    let (params, friction, gait, controller) = common::random_model_parts(rng, n);
    Case {
        params,
        friction,
        gait,
        controller,
    }
}

/// φ_ref and φ̇_ref written from MODEL.md's closed forms.
fn references(g: &Serpenoid, t: f64, joints: usize) -> (Vec<f64>, Vec<f64>) {
    let (a, w, b) = (g.amplitude, g.angular_frequency, g.phase_shift);
    (0..joints)
        .map(|i| {
            let i = i as f64;
            match g.form {
                // φ_i,ref = −2α sin(β/2) cos(ωt + (i−1)β + β/2), 1-based i.
                GaitForm::Links => {
                    let arg = w * t + i * b + b / 2.0;
                    (
                        -2.0 * a * (b / 2.0).sin() * arg.cos(),
                        2.0 * a * w * (b / 2.0).sin() * arg.sin(),
                    )
                }
                GaitForm::Joints => {
                    let arg = w * t + i * b;
                    (a * arg.sin() + g.offset, a * w * arg.cos())
                }
            }
        })
        .unzip()
}

/// Accelerations (θ̈, p̈x, p̈y) from the constrained formulation.
fn constrained_accelerations(case: &Case, t: f64, state: &[f64]) -> (Vec<f64>, f64, f64) {
    let p = case.params;
    let n = p.links;
    let (l, m, j) = (p.half_length, p.mass, p.inertia);
    let theta = &state[0..n];
    let rate = &state[n + 2..2 * n + 2];
    let (vx, vy) = (state[2 * n + 2], state[2 * n + 3]);

    // Torques from the controller law, written out.
    let phi: Vec<f64> = (0..n - 1).map(|i| theta[i] - theta[i + 1]).collect();
    let phi_rate: Vec<f64> = (0..n - 1).map(|i| rate[i] - rate[i + 1]).collect();
    let (phi_ref, phi_ref_rate) = references(&case.gait, t, n - 1);
    let u: Vec<f64> = (0..n - 1)
        .map(|i| match case.controller {
            Controller::Pd { kp, kd } => kp * (phi_ref[i] - phi[i]) - kd * phi_rate[i],
            Controller::PdReferenceRate { kp, kd } => {
                kp * (phi_ref[i] - phi[i]) + kd * (phi_ref_rate[i] - phi_rate[i])
            }
            Controller::External => 0.0,
        })
        .collect();

    // Friction in each link's own frame, rotated to the global frame.
    let (xd, yd) = chain_velocities(theta, rate, l, vx, vy);
    let (ct, cn) = (case.friction.tangential, case.friction.normal);
    let mut fx = vec![0.0; n];
    let mut fy = vec![0.0; n];
    for i in 0..n {
        let (s, c) = theta[i].sin_cos();
        let v_t = c * xd[i] + s * yd[i];
        let v_n = -s * xd[i] + c * yd[i];
        let (f_t, f_n) = (-ct * v_t, -cn * v_n);
        fx[i] = c * f_t - s * f_n;
        fy[i] = s * f_t + c * f_n;
    }

    // Unknowns z = [Ẍ (n), Ÿ (n), θ̈ (n), h_x (n−1), h_y (n−1)].
    let size = 5 * n - 2;
    let (ox, oy, ot, ohx, ohy) = (0, n, 2 * n, 3 * n, 4 * n - 1);
    let mut a = DMatrix::<f64>::zeros(size, size);
    let mut rhs = DVector::<f64>::zeros(size);
    // D[r][c]: +1 at c = r, −1 at c = r+1; A[r][c]: +1 at c = r, r+1.
    let d = |r: usize, c: usize| -> f64 {
        if c == r {
            1.0
        } else if c == r + 1 {
            -1.0
        } else {
            0.0
        }
    };
    let am = |r: usize, c: usize| -> f64 {
        if c == r || c == r + 1 {
            1.0
        } else {
            0.0
        }
    };
    let mut row = 0;
    // m Ẍ_i − (Dᵀ h_x)_i = f_x,i and likewise for y.
    for i in 0..n {
        a[(row, ox + i)] = m;
        for k in 0..n - 1 {
            a[(row, ohx + k)] = -d(k, i);
        }
        rhs[row] = fx[i];
        row += 1;
        a[(row, oy + i)] = m;
        for k in 0..n - 1 {
            a[(row, ohy + k)] = -d(k, i);
        }
        rhs[row] = fy[i];
        row += 1;
    }
    // J θ̈_i + l sin θ_i (Aᵀh_x)_i − l cos θ_i (Aᵀh_y)_i = (Dᵀu)_i − cn J θ̇_i.
    for i in 0..n {
        let (s, c) = theta[i].sin_cos();
        a[(row, ot + i)] = j;
        let mut dtu = 0.0;
        for k in 0..n - 1 {
            a[(row, ohx + k)] = l * s * am(k, i);
            a[(row, ohy + k)] = -l * c * am(k, i);
            dtu += d(k, i) * u[k];
        }
        rhs[row] = dtu - cn * j * rate[i];
        row += 1;
    }
    // D Ẍ − l A S θ̈ = l A C θ̇², D Ÿ + l A C θ̈ = l A S θ̇².
    for k in 0..n - 1 {
        let (mut rx, mut ry) = (0.0, 0.0);
        for i in 0..n {
            let (s, c) = theta[i].sin_cos();
            a[(row, ox + i)] = d(k, i);
            a[(row, ot + i)] = -l * am(k, i) * s;
            rx += l * am(k, i) * c * rate[i] * rate[i];
            a[(row + 1, oy + i)] = d(k, i);
            a[(row + 1, ot + i)] = l * am(k, i) * c;
            ry += l * am(k, i) * s * rate[i] * rate[i];
        }
        rhs[row] = rx;
        rhs[row + 1] = ry;
        row += 2;
    }
    assert_eq!(row, size);
    let z = a
        .lu()
        .solve(&rhs)
        .expect("the constrained system is regular");
    let theta_dd = (0..n).map(|i| z[ot + i]).collect();
    let pxdd = (0..n).map(|i| z[ox + i]).sum::<f64>() / n as f64;
    let pydd = (0..n).map(|i| z[oy + i]).sum::<f64>() / n as f64;
    (theta_dd, pxdd, pydd)
}

#[test]
fn reduced_and_constrained_formulations_agree_on_random_states() {
    let mut rng = Rng::new(20200101);
    let mut worst: f64 = 0.0;
    for &n in &[2usize, 3, 4, 5, 7, 10, 16] {
        for _ in 0..25 {
            let case = random_case(&mut rng, n);
            let mut model = SnakeModel::new(
                Robot::new(case.params),
                case.friction,
                case.gait,
                case.controller,
            );
            let mut state = vec![0.0; 2 * n + 4];
            for (i, v) in state.iter_mut().enumerate() {
                *v = if i < n {
                    rng.range(-2.0, 2.0) // θ
                } else if i < n + 2 {
                    rng.range(-5.0, 5.0) // p
                } else if i < 2 * n + 2 {
                    rng.range(-3.0, 3.0) // θ̇
                } else {
                    rng.range(-0.5, 0.5) // ṗ
                };
            }
            let t = rng.range(0.0, 50.0);
            let mut dydt = vec![0.0; 2 * n + 4];
            model.rhs(t, &state, &mut dydt);
            // Kinematic part is the identity on the rates.
            assert_eq!(&dydt[0..n], &state[n + 2..2 * n + 2]);
            assert_eq!(dydt[n], state[2 * n + 2]);
            assert_eq!(dydt[n + 1], state[2 * n + 3]);
            let (theta_dd, pxdd, pydd) = constrained_accelerations(&case, t, &state);
            let scale = 1.0 + theta_dd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for i in 0..n {
                let e = (dydt[n + 2 + i] - theta_dd[i]).abs() / scale;
                worst = worst.max(e);
                assert!(
                    e < 1e-9,
                    "n = {n}: θ̈_{} reduced {} vs constrained {}",
                    i + 1,
                    dydt[n + 2 + i],
                    theta_dd[i]
                );
            }
            for (got, want) in [(dydt[2 * n + 2], pxdd), (dydt[2 * n + 3], pydd)] {
                let e = (got - want).abs() / (1.0 + want.abs());
                worst = worst.max(e);
                assert!(e < 1e-9, "n = {n}: p̈ reduced {got} vs constrained {want}");
            }
        }
    }
    eprintln!("worst relative disagreement: {worst:e}");
}

#[test]
fn constant_matrices_match_their_definitions() {
    for n in 2..=12 {
        let robot = Robot::new(RobotParams {
            links: n,
            ..RobotParams::PAPER
        });
        let a = DMatrix::from_fn(
            n - 1,
            n,
            |i, j| if j == i || j == i + 1 { 1.0 } else { 0.0 },
        );
        let d = DMatrix::from_fn(n - 1, n, |i, j| {
            if j == i {
                1.0
            } else if j == i + 1 {
                -1.0
            } else {
                0.0
            }
        });
        let ddt_inv = (&d * d.transpose()).try_inverse().unwrap();
        let k = a.transpose() * &ddt_inv * &d;
        let v = a.transpose() * &ddt_inv * &a;
        assert_eq!(robot.a(), &a);
        assert_eq!(robot.d(), &d);
        assert!((robot.k() - &k).amax() < 1e-12, "K differs at n = {n}");
        assert!((robot.v() - &v).amax() < 1e-12, "V differs at n = {n}");
        assert!((robot.k_transpose() - k.transpose()).amax() < 1e-12);
        // Identities the model relies on: K e = 0 (the CM is the mean of the
        // links), D Kᵀ = A (link positions satisfy the constraints).
        let e = DVector::from_element(n, 1.0);
        assert!((robot.k() * &e).amax() < 1e-12);
        assert!((&d * robot.k_transpose() - &a).amax() < 1e-12);
    }
}

#[test]
fn cholesky_solve_matches_lu() {
    let mut rng = Rng::new(7);
    for n in [1usize, 2, 5, 9, 20] {
        let b = DMatrix::from_fn(n, n, |_, _| rng.range(-1.0, 1.0));
        let m = &b * b.transpose() + DMatrix::identity(n, n) * 0.1;
        let rhs: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let want = m
            .clone()
            .lu()
            .solve(&DVector::from_vec(rhs.clone()))
            .unwrap();
        let mut lower = m.clone();
        let mut x = rhs.clone();
        snake_core::dynamics::cholesky_solve_lower(&mut lower, &mut x);
        for i in 0..n {
            assert!((x[i] - want[i]).abs() < 1e-10 * (1.0 + want[i].abs()));
        }
    }
}

#[test]
fn gait_references_match_model_md_closed_forms() {
    let mut rng = Rng::new(99);
    for _ in 0..50 {
        let gait = common::random_serpenoid(&mut rng);
        let t = rng.range(0.0, 100.0);
        let joints = 6;
        let (mut phi, mut rate) = (vec![0.0; joints], vec![0.0; joints]);
        gait.joint_references(t, &mut phi, &mut rate);
        let (want, want_rate) = references(&gait, t, joints);
        for i in 0..joints {
            assert!((phi[i] - want[i]).abs() < 1e-12);
            assert!((rate[i] - want_rate[i]).abs() < 1e-11);
        }
        // Rates are the time derivatives (central difference).
        let dt = 1e-6;
        let (mut ahead, mut behind, mut scratch) =
            (vec![0.0; joints], vec![0.0; joints], vec![0.0; joints]);
        gait.joint_references(t + dt, &mut ahead, &mut scratch);
        gait.joint_references(t - dt, &mut behind, &mut scratch);
        for i in 0..joints {
            let fd = (ahead[i] - behind[i]) / (2.0 * dt);
            assert!((fd - rate[i]).abs() < 1e-6, "rate {i}: {} vs {fd}", rate[i]);
        }
        // The link form's references are differences of link references.
        if gait.form == GaitForm::Links {
            for i in 0..joints {
                let d = gait.link_reference(t, i).0 - gait.link_reference(t, i + 1).0;
                assert!((d - phi[i]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn link_form_amplitude_at_sixty_degrees_equals_alpha() {
    // MODEL.md: amplitude 2α sin(β/2) = α at β = 60°.
    let gait = Serpenoid::PAPER;
    let mut peak: f64 = 0.0;
    let (mut phi, mut rate) = (vec![0.0; 4], vec![0.0; 4]);
    for k in 0..20_000 {
        gait.joint_references(k as f64 * 1e-4, &mut phi, &mut rate);
        peak = peak.max(phi[0].abs());
    }
    assert!(
        (peak - gait.amplitude).abs() < 1e-6,
        "peak {peak} vs α {}",
        gait.amplitude
    );
}

#[test]
fn controllers_follow_their_laws() {
    let (phi, rate, phi_ref, ref_rate) = ([0.1, -0.2], [0.5, 1.0], [0.3, 0.1], [-1.0, 2.0]);
    let mut u = [0.0; 2];
    Controller::Pd { kp: 10.0, kd: 2.0 }
        .torques(&phi, &rate, &phi_ref, &ref_rate, &[0.0; 2], &mut u);
    assert!((u[0] - (10.0 * 0.2 - 2.0 * 0.5)).abs() < 1e-15);
    assert!((u[1] - (10.0 * 0.3 - 2.0 * 1.0)).abs() < 1e-15);
    Controller::PdReferenceRate { kp: 10.0, kd: 2.0 }
        .torques(&phi, &rate, &phi_ref, &ref_rate, &[0.0; 2], &mut u);
    assert!((u[0] - (10.0 * 0.2 + 2.0 * (-1.5))).abs() < 1e-15);
    assert!((u[1] - (10.0 * 0.3 + 2.0 * 1.0)).abs() < 1e-15);
    Controller::External.torques(&phi, &rate, &phi_ref, &ref_rate, &[4.0, -3.0], &mut u);
    assert_eq!(u, [4.0, -3.0]);
}

/// The links' inertia ratio m·l²/J sets how well the banded form's
/// joint-force system is conditioned (its error grows as ~1e-16·ratio²), so
/// above `JOINT_FORCE_MAX_INERTIA_RATIO` the banded form solves the
/// augmented system in (θ̈, h) instead. Against the constrained
/// formulation, over ratios from 1e-3 to 1e10 and n = 2 … 30, every form
/// agrees to 1e-10 (worst seen 2e-11; 1e-13-level typically). Mutation
/// check: with that bound raised to 1e10 (the joint-force system at every
/// ratio) this test fails (first case: n = 2 at a ratio of 1e6, off by
/// 2.7e-10).
#[test]
fn every_form_is_accurate_at_any_inertia_ratio() {
    use snake_core::Formulation;
    let mut rng = Rng::new(77);
    let mut worst: f64 = 0.0;
    for &n in &[2usize, 5, 12, 30] {
        for &ratio in &[1e-3, 1.0, 3.0, 30.0, 100.0, 101.0, 1e3, 1e4, 1e6, 1e8, 1e10] {
            for _ in 0..3 {
                let mut case = random_case(&mut rng, n);
                let p = &mut case.params;
                p.inertia = p.mass * p.half_length * p.half_length / ratio;
                assert!((p.inertia_ratio() / ratio - 1.0).abs() < 1e-12);
                let state: Vec<f64> = (0..2 * n + 4).map(|_| rng.range(-2.0, 2.0)).collect();
                let t = rng.range(0.0, 20.0);
                let (want, pxdd, pydd) = constrained_accelerations(&case, t, &state);
                let scale = 1.0 + want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                for formulation in [Formulation::Reduced, Formulation::Banded, Formulation::Auto] {
                    let mut model = SnakeModel::with_formulation(
                        Robot::new(case.params),
                        case.friction,
                        case.gait,
                        case.controller,
                        formulation,
                    );
                    let mut d = vec![0.0; 2 * n + 4];
                    model.rhs(t, &state, &mut d);
                    let e =
                        (0..n).fold(0.0f64, |a, i| a.max((d[n + 2 + i] - want[i]).abs())) / scale;
                    let ep = (d[2 * n + 2] - pxdd).abs().max((d[2 * n + 3] - pydd).abs())
                        / (1.0 + pxdd.abs().max(pydd.abs()));
                    worst = worst.max(e).max(ep);
                    assert!(
                        e < 1e-10 && ep < 1e-10,
                        "n = {n}, ratio {ratio:e}, {formulation:?}: θ̈ off by {e:e}, p̈ by {ep:e}"
                    );
                }
            }
        }
    }
    eprintln!("worst relative disagreement: {worst:e}");
}
