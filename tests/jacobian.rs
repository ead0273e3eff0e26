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
use snake_core::{Controller, CoulombFriction, Friction, SnakeModel, ViscousFriction};
use snake_scenario::Scenario;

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

/// Asserts that the analytic (J, ∂f/∂t) `a` matches the central `c`
/// (square J by columns) within [`TOLERANCE`], naming `what` and the entry.
fn assert_close(what: &str, a: (&[f64], &[f64]), c: (&[f64], &[f64]), rounding: &[f64]) {
    let dim = a.1.len();
    let (e, i, j) = worst(a.0, c.0, dim, rounding);
    assert!(
        e < TOLERANCE,
        "{what}: ∂f_{i}/∂y_{j} = {} analytic, {} central ({e:e} of the column)",
        a.0[j * dim + i],
        c.0[j * dim + i]
    );
    let (e, i, _) = worst(a.1, c.1, dim, &rounding[dim..]);
    assert!(
        e < TOLERANCE,
        "{what}: ∂f_{i}/∂t = {} analytic, {} central ({e:e})",
        a.1[i],
        c.1[i]
    );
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
            assert_close(
                &format!("{all:?}, state {k}"),
                (&ja, &ta),
                (&jc, &tc),
                &rounding,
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

/// The actuator's and the joints' regime at one joint, written here from
/// the motor's and the stop's data (issue 31): whether the flat limit
/// binds, which bound is active and whether it binds, the sign of φ̇
/// (the envelope changes slope there), and the stop's contact. Two
/// points of one regime are joined by a smooth piece of the torque law.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Regime {
    flat: bool,
    /// 0 free, 1 envelope (torque–speed line), 2 stall torque, 3 power,
    /// 4 beyond the no-load speed.
    bound: u8,
    rate_sign: bool,
    /// 0 free, 1 engaged and pushing, 2 engaged but not pushing.
    stop: u8,
}

/// The motor and stop data of a case (None: not set).
#[derive(Debug, Clone, Copy, Default)]
struct Limits {
    flat: Option<f64>,
    stall: Option<f64>,
    no_load: Option<f64>,
    power: Option<f64>,
    stop: Option<(f64, f64)>,
}

impl Limits {
    fn regime(&self, w: f64, rate: f64, phi: f64) -> Regime {
        let flat = self.flat.is_some_and(|l| w.abs() >= l);
        let w = self.flat.map_or(w, |l| w.clamp(-l, l));
        let envelope = self.stall.map(|s| match self.no_load {
            Some(w0) if w * rate > 0.0 => (s * (1.0 - rate.abs() / w0), 1u8),
            _ => (s, 2u8),
        });
        let power = self.power.filter(|_| rate != 0.0).map(|p| p / rate.abs());
        let (b, which) = match (envelope, power) {
            (Some((e, _)), _) if e <= 0.0 => (0.0, 4),
            (Some((e, k)), Some(p)) => {
                if p < e {
                    (p, 3)
                } else {
                    (e, k)
                }
            }
            (Some((e, k)), None) => (e, k),
            (None, Some(p)) => (p, 3),
            (None, None) => (f64::INFINITY, 0),
        };
        let bound = if w.abs() > b { which } else { 0 };
        let stop = match self.stop {
            Some((max, c)) if phi.abs() > max => {
                if 1.0 + c * phi.signum() * rate > 0.0 {
                    1
                } else {
                    2
                }
            }
            _ => 0,
        };
        Regime {
            flat,
            bound,
            rate_sign: rate > 0.0,
            stop,
        }
    }

    /// The regime, or None when the central differences (which move w by
    /// up to ~0.01 N·m, φ and φ̇ by ~1e-4) could straddle a corner.
    fn clear_regime(&self, w: f64, rate: f64, phi: f64) -> Option<Regime> {
        let r = self.regime(w, rate, phi);
        for dw in [-0.1, 0.0, 0.1] {
            for dr in [-1e-3, 0.0, 1e-3] {
                for dp in [-1e-3, 0.0, 1e-3] {
                    if self.regime(w + dw, rate + dr, phi + dp) != r {
                        return None;
                    }
                }
            }
        }
        Some(r)
    }
}

/// The analytic Jacobian (full rows: with auxiliary states there is no
/// kinematic split) and ∂f/∂t.
fn analytic_full(model: &mut SnakeModel, t: f64, y: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let dim = y.len();
    let mut f = vec![0.0; dim];
    model.rhs(t, y, &mut f);
    let mut jac = vec![f64::NAN; dim * dim];
    let mut dfdt = vec![f64::NAN; dim];
    model
        .jacobian(t, y, &f, dim, &mut jac, &mut dfdt)
        .then_some((jac, dfdt))
}

/// Compares the analytic Jacobian with central differences at random
/// states of the model of `overrides` (both formulations, `links` links)
/// whose joints are clear of every corner of `limits`, until `wanted`
/// states were checked; lag states are drawn within ±`lag` N·m and ILOS's
/// y_int within ±0.5 m. Returns how often each regime was seen.
fn check_actuated(
    links: usize,
    overrides: &[&str],
    limits: Limits,
    lag: f64,
    wanted: usize,
    seed: u64,
) -> Vec<(Regime, usize)> {
    let mut seen: Vec<(Regime, usize)> = Vec::new();
    for form in ["reduced", "banded"] {
        let mut all: Vec<String> = vec![
            format!("robot.links={links}"),
            format!("solver.dynamics={form}"),
        ];
        all.extend(overrides.iter().map(|s| s.to_string()));
        let mut model = model(&all);
        // The controller's torque, from the model without the actuator.
        let unlimited: Vec<String> = all
            .iter()
            .filter(|s| {
                !(s.starts_with("actuator.")
                    || s.starts_with("joints.")
                    || s.starts_with("controller.max_torque"))
            })
            .cloned()
            .collect();
        let mut free = self::model(&unlimited);
        let layout = model.layout();
        let dim = layout.dimension();
        let mut rng = Rng::new(seed);
        let (mut checked, mut tries) = (0, 0);
        let mut u = vec![0.0; links - 1];
        while checked < wanted {
            tries += 1;
            assert!(tries < 200 * wanted, "{all:?}: too few clear states");
            let mut y = moving_state(links, &mut rng);
            if let Some(r) = layout.torque_states() {
                y.extend(r.map(|_| lag * rng.range(-1.0, 1.0)));
            }
            if layout.integral_state().is_some() {
                y.push(0.5 * rng.range(-1.0, 1.0));
            }
            assert_eq!(y.len(), dim);
            let t = 0.7 + 1.3 * checked as f64;
            let m = links + 2;
            let mut regimes = Vec::new();
            if let Some(r) = layout.torque_states() {
                u.copy_from_slice(&y[r]);
            } else {
                let mech = &y[..layout.mechanical_dimension()];
                let mut y_free = mech.to_vec();
                if let Some(i) = layout.integral_state() {
                    y_free.push(y[i]);
                }
                free.joint_torques(t, &y_free, &mut u);
            }
            for q in 0..links - 1 {
                let phi = y[q] - y[q + 1];
                let rate = y[m + q] - y[m + q + 1];
                regimes.push(limits.clear_regime(u[q], rate, phi));
            }
            if regimes.iter().any(Option::is_none) {
                continue;
            }
            for r in regimes.into_iter().flatten() {
                match seen.iter_mut().find(|(s, _)| *s == r) {
                    Some((_, count)) => *count += 1,
                    None => seen.push((r, 1)),
                }
            }
            let (ja, ta) =
                analytic_full(&mut model, t, &y).unwrap_or_else(|| panic!("{all:?}: declined"));
            let (jc, tc, rounding) = central(&mut model, t, &y);
            let what = format!("{all:?}, state {checked}");
            assert_close(&what, (&ja, &ta), (&jc, &tc), &rounding);
            checked += 1;
        }
    }
    seen
}

/// How many joints of `seen` were in a regime with `pick`.
fn count(seen: &[(Regime, usize)], pick: impl Fn(&Regime) -> bool) -> usize {
    seen.iter().filter(|(r, _)| pick(r)).map(|(_, c)| c).sum()
}

#[test]
fn the_torque_speed_envelope_and_power_limit_match_central_differences() {
    // Torques of the paper's PD at these states reach ~150 N·m and joint
    // speeds ~3 rad/s: a 30 N·m motor with a 2.5 rad/s no-load speed and
    // 20 W binds on its line, at the stall torque (braking), on the power
    // hyperbola and beyond ω_0, and leaves the smaller torques free.
    let cases: [(&[&str], Limits); 4] = [
        (
            &["actuator.stall_torque=30", "actuator.no_load_speed=2.5"],
            Limits {
                stall: Some(30.0),
                no_load: Some(2.5),
                ..Limits::default()
            },
        ),
        (
            &["actuator.max_power=20"],
            Limits {
                power: Some(20.0),
                ..Limits::default()
            },
        ),
        (
            &[
                "actuator.stall_torque=30",
                "actuator.no_load_speed=2.5",
                "actuator.max_power=20",
                "controller.kind=pd_reference_rate",
            ],
            Limits {
                stall: Some(30.0),
                no_load: Some(2.5),
                power: Some(20.0),
                ..Limits::default()
            },
        ),
        (
            &[
                "actuator.stall_torque=30",
                "actuator.no_load_speed=2.5",
                "actuator.max_power=20",
                "controller.max_torque=25",
                "gait.applied_to=joints",
            ],
            Limits {
                flat: Some(25.0),
                stall: Some(30.0),
                no_load: Some(2.5),
                power: Some(20.0),
                ..Limits::default()
            },
        ),
    ];
    for (k, (sets, limits)) in cases.iter().enumerate() {
        for links in [3usize, 6] {
            let seen = check_actuated(links, sets, *limits, 0.0, 6, 71 + k as u64 + links as u64);
            assert!(
                count(&seen, |r| r.bound == 0 && !r.flat) > 0,
                "{sets:?}: none free"
            );
            assert!(count(&seen, |r| r.bound != 0) > 0, "{sets:?}: none bound");
            if limits.no_load.is_some() && links == 6 {
                assert!(count(&seen, |r| r.bound == 1) > 0, "{sets:?}: {seen:?}");
            }
            if limits.power.is_some() && links == 6 {
                assert!(count(&seen, |r| r.bound == 3) > 0, "{sets:?}: {seen:?}");
            }
        }
    }
}

#[test]
fn the_torque_lag_matches_central_differences() {
    // Lag states up to ±40 N·m (some beyond the motor's 30), with and
    // without the envelope, guidance in the joint form (the offset moves
    // the lag's demand, not the applied torque).
    let cases: [(&[&str], Limits); 3] = [
        (&["actuator.time_constant=0.02"], Limits::default()),
        (
            &[
                "actuator.time_constant=0.05",
                "actuator.stall_torque=30",
                "actuator.no_load_speed=2.5",
                "actuator.max_power=20",
            ],
            Limits {
                stall: Some(30.0),
                no_load: Some(2.5),
                power: Some(20.0),
                ..Limits::default()
            },
        ),
        (
            &[
                "actuator.time_constant=0.02",
                "actuator.stall_torque=30",
                "gait.applied_to=joints",
                "guidance.kind=path",
                "guidance.waypoints=[[-3.0, -1.0], [4.0, 2.0]]",
                "guidance.heading_gain=0.3",
                "guidance.max_offset_deg=60",
                "controller.kind=pd_reference_rate",
            ],
            Limits {
                stall: Some(30.0),
                ..Limits::default()
            },
        ),
    ];
    for (k, (sets, limits)) in cases.iter().enumerate() {
        for links in [3usize, 5] {
            let seen = check_actuated(links, sets, *limits, 40.0, 4, 91 + k as u64 + links as u64);
            if limits.stall.is_some() {
                assert!(count(&seen, |r| r.bound != 0) > 0, "{sets:?}");
                assert!(count(&seen, |r| r.bound == 0) > 0, "{sets:?}");
            }
        }
    }
    // The lag's own entries, by hand: ∂u̇_a/∂u_a = −1/τ_m on the diagonal.
    let mut m = model(&["actuator.time_constant=0.04".into()]);
    let mut y = moving_state(5, &mut Rng::new(5));
    y.extend([1.0, -2.0, 0.5, 3.0]);
    let (j, _) = analytic_full(&mut m, 0.4, &y).unwrap();
    let dim = y.len();
    for q in 0..4 {
        let (row, col) = (14 + q, 14 + q);
        assert!((j[col * dim + row] + 25.0).abs() < 1e-12);
        // ∂u̇_a,q/∂θ_q = −kp/τ_m (the PD's −kp on φ_q = θ_q − θ_(q+1)).
        assert!((j[q * dim + row] + 100.0 / 0.04).abs() < 1e-9);
    }
}

#[test]
fn the_joint_stops_match_central_differences() {
    // Joint angles at these states reach ±1.6 rad: stops at 20° are
    // engaged at many joints, pushing or (leaving fast) not. (Stiffness
    // 1e3: at the default 1e4 and a joint a radian into its stop, the
    // right-hand side reaches ~1e6 and the central differences' rounding
    // is as large as the tolerance.)
    for (k, (sets, limits)) in [
        (
            &["joints.max_angle_deg=20", "joints.stop_stiffness=1000"][..],
            Limits {
                stop: Some((20f64.to_radians(), 0.5)),
                ..Limits::default()
            },
        ),
        (
            &[
                "joints.max_angle_deg=30",
                "joints.stop_stiffness=1000",
                "joints.stop_damping=2",
                "actuator.stall_torque=30",
                "actuator.time_constant=0.02",
            ][..],
            Limits {
                stall: Some(30.0),
                stop: Some((30f64.to_radians(), 2.0)),
                ..Limits::default()
            },
        ),
    ]
    .into_iter()
    .enumerate()
    {
        for links in [3usize, 6] {
            let seen = check_actuated(links, sets, limits, 40.0, 5, 7 + k as u64 + links as u64);
            assert!(count(&seen, |r| r.stop == 1) > 0, "{sets:?}: {seen:?}");
            assert!(count(&seen, |r| r.stop == 0) > 0, "{sets:?}: {seen:?}");
        }
    }
}

#[test]
fn the_ramp_and_ilos_match_central_differences() {
    // During the ramp (t < 5 s at the first states) and after it; ILOS's
    // integral state moves the offset and has its own row.
    for sets in [
        &["gait.ramp_time=5"][..],
        &[
            "gait.ramp_time=5",
            "gait.applied_to=joints",
            "guidance.kind=heading",
            "guidance.heading_deg=20",
            "guidance.heading_gain=0.3",
            "guidance.max_offset_deg=60",
        ][..],
        &[
            "gait.applied_to=joints",
            "guidance.kind=integral_path",
            "guidance.waypoints=[[-3.0, -1.0], [4.0, 2.0]]",
            "guidance.heading_gain=0.3",
            "guidance.max_offset_deg=60",
        ][..],
    ] {
        for links in [3usize, 5] {
            check_actuated(links, sets, Limits::default(), 0.0, 5, 3 + links as u64);
        }
    }
    // The integral state's column and row are exercised: not zero.
    let mut m = model(&[
        "gait.applied_to=joints".into(),
        "guidance.kind=integral_path".into(),
        "guidance.waypoints=[[-3.0, -1.0], [4.0, 2.0]]".into(),
        "guidance.heading_gain=0.3".into(),
        "guidance.max_offset_deg=60".into(),
    ]);
    let mut y = moving_state(5, &mut Rng::new(3));
    y.push(0.2);
    let (j, _) = analytic_full(&mut m, 0.5, &y).unwrap();
    let dim = y.len();
    assert!(j[(dim - 1) * dim..].iter().any(|v| v.abs() > 1e-3));
    assert!((0..dim).any(|c| j[c * dim + dim - 1].abs() > 1e-3));
}
