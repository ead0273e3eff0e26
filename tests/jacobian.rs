//! The analytic Jacobian of the snake model (issue 13,
//! `snake_core::jacobian`): against central differences of the
//! right-hand side written here, on random moving states at t ≠ 0, for
//! both formulations, every friction model, the torque laws it covers
//! (with a torque limit binding and not), guidance, and 2 to 20 links;
//! the friction and controller derivatives alone; the cases it declines;
//! and Rodas5P with it against Rodas5P with finite differences.

mod common;

use common::Rng;

use snake_core::integrate::{OdeSystem, Rosenbrock, SolverOptions, Stepper};
use snake_core::{Controller, CoulombFriction, Friction, Scenario, SnakeModel, ViscousFriction};

/// The model seen without its Jacobian: Rodas5P then takes finite
/// differences (the structure, q' = v and the CM columns, still declared).
struct FdOnly<'a>(&'a mut SnakeModel);

impl OdeSystem for FdOnly<'_> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.0.rhs(t, y, dydt)
    }
    fn kinematic_split(&self) -> Option<usize> {
        self.0.kinematic_split()
    }
    fn is_independent_of(&self, index: usize) -> bool {
        self.0.is_independent_of(index)
    }
}

/// A moving state of `n` links: angles within ±0.8 rad of a heading,
/// rates ±1.5 rad/s, CM anywhere within ±2 m moving at ±0.3 m/s.
fn moving_state(n: usize, rng: &mut Rng) -> Vec<f64> {
    let heading = 0.5 * rng.range(-1.0, 1.0);
    let mut y = vec![0.0; 2 * n + 4];
    for i in 0..n {
        y[i] = heading + 0.8 * rng.range(-1.0, 1.0);
        y[n + 2 + i] = 1.5 * rng.range(-1.0, 1.0);
    }
    y[n] = 2.0 * rng.range(-1.0, 1.0);
    y[n + 1] = 2.0 * rng.range(-1.0, 1.0);
    y[2 * n + 2] = 0.3 * rng.range(-1.0, 1.0);
    y[2 * n + 3] = 0.3 * rng.range(-1.0, 1.0);
    y
}

fn model(overrides: &[String]) -> SnakeModel {
    Scenario::paper()
        .with_overrides_str(overrides, "test")
        .unwrap_or_else(|e| panic!("{overrides:?}: {e}"))
        .to_valid("test")
        .unwrap_or_else(|e| panic!("{overrides:?}: {e}"))
        .build_model()
}

/// ∂f/∂y (all rows, by columns) and ∂f/∂t by the fourth-order central
/// stencil (8(f(h) − f(−h)) − (f(2h) − f(−2h)))/(12h), h = 1e-5·max(1, |x|),
/// with a bound of the stencil's rounding error per column (dim + 1
/// values, the last for t): 4ε·max|f|/h.
fn central(model: &mut SnakeModel, t: f64, y: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let dim = y.len();
    let mut jac = vec![0.0; dim * dim];
    let mut dfdt = vec![0.0; dim];
    let mut rounding = vec![0.0; dim + 1];
    let mut f = vec![vec![0.0; dim]; 4];
    let stencil = [2.0, 1.0, -1.0, -2.0];
    let combine = |f: &[Vec<f64>], h: f64, out: &mut [f64]| {
        for i in 0..out.len() {
            // Differences first: exactly 0 where f does not change.
            out[i] = (8.0 * (f[1][i] - f[2][i]) - (f[0][i] - f[3][i])) / (12.0 * h);
        }
        let largest = f.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        4.0 * f64::EPSILON * largest / h
    };
    let mut yp = y.to_vec();
    for j in 0..dim {
        let h = 1e-5 * y[j].abs().max(1.0);
        for (fk, s) in f.iter_mut().zip(stencil) {
            yp[j] = y[j] + s * h;
            model.rhs(t, &yp, fk);
        }
        yp[j] = y[j];
        rounding[j] = combine(&f, h, &mut jac[j * dim..(j + 1) * dim]);
    }
    let h = 1e-5 * t.abs().max(1.0);
    for (fk, s) in f.iter_mut().zip(stencil) {
        model.rhs(t + s * h, y, fk);
    }
    rounding[dim] = combine(&f, h, &mut dfdt);
    (jac, dfdt, rounding)
}

/// The analytic Jacobian in the split layout (lower m rows) and in the
/// full one; asserts that the two agree and that the full one's upper rows
/// are the identity on v. Returns (full J by columns, ∂f/∂t).
fn analytic(model: &mut SnakeModel, t: f64, y: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let dim = y.len();
    let m = dim / 2;
    let mut f = vec![0.0; dim];
    model.rhs(t, y, &mut f);
    let mut full = vec![f64::NAN; dim * dim];
    let mut dfdt = vec![f64::NAN; dim];
    if !model.jacobian(t, y, &f, dim, &mut full, &mut dfdt) {
        return None;
    }
    let mut lower = vec![f64::NAN; dim * m];
    let mut dfdt2 = vec![f64::NAN; dim];
    assert!(model.jacobian(t, y, &f, m, &mut lower, &mut dfdt2));
    assert_eq!(dfdt, dfdt2);
    for j in 0..dim {
        for i in 0..m {
            let identity = if j == m + i { 1.0 } else { 0.0 };
            assert_eq!(full[j * dim + i], identity, "position row {i}, column {j}");
            assert_eq!(full[j * dim + m + i], lower[j * m + i]);
        }
    }
    Some((full, dfdt))
}

/// Tolerance of the comparison, relative to each column's largest entry
/// (of the central differences, plus 1e-9 of the Jacobian's largest entry
/// for columns that are zero or nearly so), beyond the stencil's rounding
/// bound. The fourth-order stencil's truncation is ~(h/ℓ)⁴ for a scale ℓ
/// of the state (ℓ ≳ 1e-3 even for Coulomb friction at ε = 1e-3 m/s,
/// where the 5th derivative of tanh(v/ε) is ≤ 16/ε⁵: ≤ 1e-8 relative),
/// its rounding ~4ε·|f|/h ≈ 1e-10·|f| is allowed for separately. A
/// missing or wrong term of the Jacobian is O(1) of its column (a test
/// below checks that a dropped term is seen).
const TOLERANCE: f64 = 1e-6;

/// Largest difference between `a` and `b` (dim columns of `rows`, by
/// columns) relative to the column's norm, the column's rounding bound
/// `rounding[j]` (absolute) allowed for; and where.
fn worst(a: &[f64], b: &[f64], rows: usize, rounding: &[f64]) -> (f64, usize, usize) {
    let global = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut out = (0.0, 0, 0);
    for j in 0..a.len() / rows {
        let col = |x: &[f64]| x[j * rows..(j + 1) * rows].to_vec();
        let (ca, cb) = (col(a), col(b));
        let norm = cb.iter().fold(0.0f64, |m, v| m.max(v.abs())) + 1e-9 * global;
        for i in 0..rows {
            let e = ((ca[i] - cb[i]).abs() - rounding[j]).max(0.0) / norm;
            if e > out.0 {
                out = (e, i, j);
            }
        }
    }
    out
}

/// Compares the analytic Jacobian with the central one at `states` random
/// states of the model of `overrides` for `links` links, in both
/// formulations.
fn check(links: usize, overrides: &[&str], states: usize, seed: u64) {
    for form in ["reduced", "banded"] {
        let mut all: Vec<String> = vec![
            format!("robot.links={links}"),
            format!("solver.dynamics={form}"),
        ];
        all.extend(overrides.iter().map(|s| s.to_string()));
        let mut model = model(&all);
        let mut rng = Rng::new(seed);
        for k in 0..states {
            let y = moving_state(links, &mut rng);
            let t = 0.7 + 3.1 * k as f64;
            let (ja, ta) =
                analytic(&mut model, t, &y).unwrap_or_else(|| panic!("{all:?}: declined"));
            let (jc, tc, rounding) = central(&mut model, t, &y);
            let dim = y.len();
            let (e, i, j) = worst(&ja, &jc, dim, &rounding);
            assert!(
                e < TOLERANCE,
                "{all:?}, state {k}: ∂f_{i}/∂y_{j} = {} analytic, {} central ({e:e} of the column)",
                ja[j * dim + i],
                jc[j * dim + i]
            );
            let (e, i, _) = worst(&ta, &tc, dim, &rounding[dim..]);
            assert!(
                e < TOLERANCE,
                "{all:?}, state {k}: ∂f_{i}/∂t = {} analytic, {} central ({e:e})",
                ta[i],
                tc[i]
            );
            // (Held external torques do not depend on t: ∂f/∂t = 0.)
            let external = overrides.contains(&"controller.kind=external");
            assert_eq!(
                tc.iter().any(|v| v.abs() > 1e-3),
                !external,
                "{all:?}: ∂f/∂t"
            );
        }
    }
}

#[test]
fn the_paper_model_matches_central_differences_for_2_to_20_links() {
    for links in [2usize, 3, 5, 8, 20] {
        check(links, &[], 3, 11 + links as u64);
    }
}

#[test]
fn every_friction_model_matches_central_differences() {
    let cases: &[&[&str]] = &[
        &["friction.link_torque=false"],
        &["friction.model=coulomb", "friction.smoothing_velocity=1e-2"],
        &["friction.model=coulomb", "friction.smoothing_velocity=1e-3"],
        &[
            "friction.model=viscous_coulomb",
            "friction.smoothing_velocity=1e-2",
        ],
        &[
            "friction.model=viscous_coulomb",
            "friction.link_torque=false",
            "friction.smoothing_velocity=1e-3",
        ],
    ];
    for case in cases {
        for links in [2usize, 5, 8] {
            check(links, case, 3, 5 + links as u64);
        }
    }
}

#[test]
fn every_covered_torque_law_matches_central_differences() {
    let cases: &[&[&str]] = &[
        &["controller.kind=pd_reference_rate"],
        &[
            "controller.kind=pd_reference_rate",
            "gait.applied_to=joints",
        ],
        &[
            "gait.kind=eel_like",
            "controller.kp=1000",
            "controller.kd=10",
        ],
        &["controller.kind=external"],
        // A limit far above the torques: it never binds.
        &["controller.max_torque=100"],
    ];
    for case in cases {
        for links in [3usize, 5] {
            check(links, case, 3, 23 + links as u64);
        }
    }
}

#[test]
fn a_binding_torque_limit_matches_central_differences() {
    // At kp = 100 and these states the unlimited torques are up to
    // ~150 N·m: with a limit of 30 N·m some joints are clamped, some free.
    // States whose torques lie within 0.1 N·m of the limit are skipped
    // (the central differences, which move u by up to ~0.01 N·m, would
    // straddle the clamp's corner there).
    for form in ["reduced", "banded"] {
        for links in [3usize, 5, 8] {
            let base = [
                format!("robot.links={links}"),
                format!("solver.dynamics={form}"),
            ];
            let mut free = model(&base);
            let mut limited = base.to_vec();
            limited.push("controller.max_torque=30".into());
            let mut limited = model(&limited);
            let mut rng = Rng::new(99 + links as u64);
            let (mut clamped, mut unclamped, mut checked) = (0, 0, 0);
            let mut u = vec![0.0; links - 1];
            while checked < 4 {
                let y = moving_state(links, &mut rng);
                let t = 1.3 + checked as f64;
                free.joint_torques(t, &y, &mut u);
                if u.iter().any(|v| (v.abs() - 30.0).abs() < 0.1) {
                    continue;
                }
                clamped += u.iter().filter(|v| v.abs() > 30.0).count();
                unclamped += u.iter().filter(|v| v.abs() < 30.0).count();
                let (ja, ta) = analytic(&mut limited, t, &y).unwrap();
                let (jc, tc, rounding) = central(&mut limited, t, &y);
                let dim = y.len();
                let (e, i, j) = worst(&ja, &jc, dim, &rounding);
                assert!(e < TOLERANCE, "{form}, n = {links}: ∂f_{i}/∂y_{j}: {e:e}");
                let (e, i, _) = worst(&ta, &tc, dim, &rounding[dim..]);
                assert!(e < TOLERANCE, "{form}, n = {links}: ∂f_{i}/∂t: {e:e}");
                checked += 1;
            }
            assert!(
                clamped > 0 && unclamped > 0,
                "{clamped} clamped, {unclamped} free"
            );
        }
    }
}

#[test]
fn guidance_matches_central_differences() {
    // The guidance's offset depends on the heading and (path) the CM
    // position: the px, py columns are not zero. Gain 0.3 and a 60° limit
    // keep the offset off its clamp at these states (|θ̄ − θ̄_ref| ≲ 1.3 rad).
    let cases: &[&[&str]] = &[
        &[
            "gait.applied_to=joints",
            "guidance.kind=heading",
            "guidance.heading_deg=20",
            "guidance.heading_gain=0.3",
            "guidance.max_offset_deg=60",
        ],
        &[
            "gait.applied_to=joints",
            "guidance.kind=path",
            "guidance.waypoints=[[-3.0, -1.0], [4.0, 2.0]]",
            "guidance.heading_gain=0.3",
            "guidance.max_offset_deg=60",
            "controller.kind=pd_reference_rate",
        ],
    ];
    for case in cases {
        for links in [3usize, 5, 8] {
            check(links, case, 3, 41 + links as u64);
        }
    }
    // The CM columns are exercised: not zero.
    let mut m = model(&[
        "gait.applied_to=joints".into(),
        "guidance.kind=path".into(),
        "guidance.waypoints=[[-3.0, -1.0], [4.0, 2.0]]".into(),
        "guidance.heading_gain=0.3".into(),
        "guidance.max_offset_deg=60".into(),
    ]);
    let y = moving_state(5, &mut Rng::new(3));
    let (j, _) = analytic(&mut m, 0.5, &y).unwrap();
    let dim = y.len();
    assert!(j[5 * dim..7 * dim].iter().any(|v| v.abs() > 1e-3));
    assert!(!m.is_independent_of(5));
}

#[test]
fn the_comparison_sees_a_dropped_term() {
    // The check must be able to fail: the Jacobian of the model without
    // the link torque (−c_θ J on the diagonal of ∂r/∂θ̇) against central
    // differences of the model with it differs by far more than the
    // tolerance in the θ̇ columns.
    let mut with = model(&[]);
    let mut without = model(&["friction.link_torque=false".into()]);
    let y = moving_state(5, &mut Rng::new(7));
    let (ja, _) = analytic(&mut without, 0.9, &y).unwrap();
    let (jc, _, rounding) = central(&mut with, 0.9, &y);
    let (e, _, _) = worst(&ja, &jc, y.len(), &rounding);
    assert!(e > 1e3 * TOLERANCE, "{e:e}");
}

/// Per-link friction derivatives against central differences of the
/// force (N), each model alone.
#[test]
fn friction_force_derivatives_match_central_differences() {
    let models = [
        Friction::Viscous(ViscousFriction::PAPER),
        Friction::Coulomb(CoulombFriction {
            smoothing_velocity: 1e-2,
            ..CoulombFriction::DEFAULT
        }),
        Friction::Coulomb(CoulombFriction::DEFAULT),
        Friction::ViscousCoulomb(ViscousFriction::PAPER, CoulombFriction::DEFAULT),
    ];
    let mut rng = Rng::new(17);
    for friction in models {
        for _ in 0..50 {
            let (theta, vx, vy) = (
                3.0 * rng.range(-1.0, 1.0),
                0.01 * rng.range(-1.0, 1.0),
                0.01 * rng.range(-1.0, 1.0),
            );
            let mass = 1.0 + rng.range(-1.0, 1.0).abs();
            let force = |theta: f64, vx: f64, vy: f64| {
                let (s, c) = theta.sin_cos();
                friction.force(mass, s, c, vx, vy)
            };
            let (s, c) = theta.sin_cos();
            let d = friction.force_derivative(mass, s, c, vx, vy);
            assert_eq!((d.fx, d.fy), force(theta, vx, vy));
            let h = 1e-8;
            let diff = |f: &dyn Fn(f64) -> (f64, f64)| {
                let (a, b) = (f(h), f(-h));
                ((a.0 - b.0) / (2.0 * h), (a.1 - b.1) / (2.0 * h))
            };
            let dvx = diff(&|e| force(theta, vx + e, vy));
            let dvy = diff(&|e| force(theta, vx, vy + e));
            let dth = diff(&|e| force(theta + e, vx, vy));
            let scale = [d.fx_vx, d.fx_vy, d.fy_vx, d.fy_vy]
                .iter()
                .fold(1.0f64, |m, v| m.max(v.abs()));
            for (name, a, b) in [
                ("fx_vx", d.fx_vx, dvx.0),
                ("fy_vx", d.fy_vx, dvx.1),
                ("fx_vy", d.fx_vy, dvy.0),
                ("fy_vy", d.fy_vy, dvy.1),
                ("fx_theta", d.fx_theta, dth.0),
                ("fy_theta", d.fy_theta, dth.1),
            ] {
                assert!(
                    (a - b).abs() < 1e-5 * scale,
                    "{friction:?} at θ = {theta}, v = ({vx}, {vy}): {name} {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn controller_derivatives_match_their_commands() {
    // u_i is affine in (φ_i, φ̇_i, φ_ref,i, φ̇_ref,i): one unit step in each
    // changes it by the derivative exactly (to rounding).
    for controller in [
        Controller::Pd { kp: 100.0, kd: 1.0 },
        Controller::PdReferenceRate { kp: 30.0, kd: 4.0 },
        Controller::External,
    ] {
        let d = controller.command_derivative().unwrap();
        let base = [0.3, -0.2, 0.1, 0.5];
        let command = |x: [f64; 4]| {
            let mut out = [0.0];
            controller.command(&[x[0]], &[x[1]], &[x[2]], &[x[3]], &[0.0], &[0.7], &mut out);
            out[0]
        };
        for (k, expected) in [d.phi, d.phi_rate, d.phi_ref, d.phi_ref_rate]
            .into_iter()
            .enumerate()
        {
            let mut x = base;
            x[k] += 1.0;
            let got = command(x) - command(base);
            assert!((got - expected).abs() < 1e-12, "{controller:?} #{k}");
        }
    }
    let pfl = Controller::FeedbackLinearizing { kp: 1.0, kd: 1.0 };
    assert!(pfl.command_derivative().is_none());
}

#[test]
fn feedback_linearisation_and_long_snakes_decline() {
    let y5 = moving_state(5, &mut Rng::new(1));
    let mut pfl = model(&[
        "controller.kind=feedback_linearizing".into(),
        "controller.kp=20".into(),
        "controller.kd=5".into(),
    ]);
    assert!(analytic(&mut pfl, 0.3, &y5).is_none());
    let n = snake_core::jacobian::ANALYTIC_JACOBIAN_MAX_LINKS;
    let mut long = model(&[format!("robot.links={}", n + 1)]);
    assert!(analytic(&mut long, 0.3, &moving_state(n + 1, &mut Rng::new(2))).is_none());
    let mut longest = model(&[format!("robot.links={n}")]);
    assert!(analytic(&mut longest, 0.3, &moving_state(n, &mut Rng::new(2))).is_some());
    // Feedback linearisation still runs stiff (finite differences): the
    // same steps, bit for bit, as with the Jacobian hidden.
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    let y0 = pfl.rest_state();
    let mut a = Rosenbrock::new(&pfl, 0.0, &y0, options).unwrap();
    a.advance_to(&mut pfl, 2.0).unwrap();
    let mut pfl2 = model(&[
        "controller.kind=feedback_linearizing".into(),
        "controller.kp=20".into(),
        "controller.kd=5".into(),
    ]);
    let mut fd = FdOnly(&mut pfl2);
    let mut b = Rosenbrock::new(&fd, 0.0, &y0, options).unwrap();
    b.advance_to(&mut fd, 2.0).unwrap();
    assert_eq!(a.y(), b.y());
    assert_eq!(a.stats(), b.stats());
}

/// The CM every 0.01 s of a Rodas5P run of `model` over `t_end`, and its
/// statistics.
fn track<S: OdeSystem>(
    system: &mut S,
    y0: &[f64],
    options: SolverOptions,
    t_end: f64,
) -> (Vec<(f64, f64)>, snake_core::SolverStats) {
    let n = (y0.len() - 4) / 2;
    let mut s = Rosenbrock::new(system, 0.0, y0, options).unwrap();
    let mut out = vec![0.0; y0.len()];
    let mut points = Vec::new();
    let samples = (t_end / 0.01).round() as usize;
    let mut k = 0;
    while k <= samples {
        let t = k as f64 * 0.01;
        if t <= s.t() {
            s.interpolate(t, &mut out).unwrap();
            points.push((out[n], out[n + 1]));
            k += 1;
        } else {
            s.step(system, Some(t_end)).unwrap();
        }
    }
    (points, s.stats())
}

#[test]
fn rodas5p_with_the_analytic_jacobian_follows_finite_differences_with_fewer_evaluations() {
    for (overrides, t_end) in [
        (vec![], 20.0),
        (
            vec![
                "friction.model=coulomb".to_string(),
                "friction.smoothing_velocity=1e-2".to_string(),
            ],
            3.0,
        ),
        (
            // Guidance (the CM columns are not zero), the reference-rate
            // PD and a torque limit that binds at the peaks.
            [
                "gait.applied_to=joints",
                "guidance.kind=path",
                "guidance.waypoints=[[0.0, 0.3], [10.0, 1.0]]",
                "controller.kind=pd_reference_rate",
                "controller.max_torque=0.35",
            ]
            .map(String::from)
            .to_vec(),
            10.0,
        ),
    ] {
        let options = SolverOptions {
            rtol: 1e-6,
            atol: 1e-9,
            ..SolverOptions::default()
        };
        let mut analytic_model = model(&overrides);
        let y0 = analytic_model.rest_state();
        let (a, sa) = track(&mut analytic_model, &y0, options, t_end);
        let mut fd_model = model(&overrides);
        let (b, sb) = track(&mut FdOnly(&mut fd_model), &y0, options, t_end);
        let d = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p.0 - q.0).hypot(p.1 - q.1))
            .fold(0.0, f64::max);
        // Two Jacobians that agree to ~1e-7 give steps that agree to the
        // tolerance's order: well within 1e-6 m on a path of metres.
        assert!(d < 1e-6, "{overrides:?}: CM tracks differ by {d:e} m");
        let moved = a.last().unwrap().0.hypot(a.last().unwrap().1);
        assert!(moved > 0.05, "CM moved only {moved} m");
        // Per attempted step: 1 + 7 evaluations with the analytic J,
        // 1 + 12 + 1 + 7 with finite differences (the CM columns skipped).
        let per_attempt = |s: snake_core::SolverStats| {
            s.rhs_evaluations as f64 / (s.accepted_steps + s.rejected_steps) as f64
        };
        println!("{overrides:?}: analytic {sa:?}\n  fd {sb:?}\n  CM difference {d:e} m");
        assert!(per_attempt(sa) < 8.5, "{sa:?}");
        assert!(per_attempt(sb) > 15.0, "{sb:?}");
        assert!(sa.jacobian_evaluations >= sa.accepted_steps);
        let ratio = sa.accepted_steps as f64 / sb.accepted_steps as f64;
        assert!((0.9..1.1).contains(&ratio), "{sa:?} vs {sb:?}");
    }
}
