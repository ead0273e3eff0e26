//! The stiff integrator (issue 13): Rodas5P's coefficients against the
//! order conditions and L-stability; its order of accuracy on non-stiff
//! non-autonomous problems with known solutions; published reference values
//! of two standard stiff problems; the snake model against Dormand–Prince;
//! Hairer's stiffness test on a problem that becomes stiff halfway; and no
//! allocation per step.

mod common;

use common::{max_distance, order, recomputed_h_lambda, ExpSin, ForcedOscillator};
use nalgebra::Complex;
use snake_core::integrate::rosenbrock_tableau::{A, C, D, GAMMA, M, NODES, STAGES};
use snake_core::integrate::{
    DormandPrince, OdeSystem, Rosenbrock, SolverError, SolverOptions, Stiffness, StiffnessDetector,
    AUTO_H_LAMBDA, STIFF_H_LAMBDA,
};
use snake_core::integrate::{EventAction, EventDirection, StepOutcome, Stepper, WithEvents};
use snake_scenario::Scenario;

// ---------------------------------------------------------------------------
// The coefficients.

type Mat = [[f64; STAGES]; STAGES];

/// The classical coefficients (Hairer–Wanner II, eq. IV.7.4) recovered from
/// the transformed ones: Γ = (diag(1/γ) − C)⁻¹, α = A Γ.
struct Classical {
    alpha: Mat,
    gamma: Mat,
    /// β = α + Γ (diagonal γ included).
    beta: Mat,
    /// Weights b = Γᵀm of the propagated and b̂ of the embedded solution.
    b: [f64; STAGES],
    b_hat: [f64; STAGES],
}

fn classical() -> Classical {
    // Forward substitution for the lower-triangular inverse.
    let mut g_inv = [[0.0; STAGES]; STAGES];
    for i in 0..STAGES {
        for j in 0..i {
            g_inv[i][j] = -C[i][j];
        }
        g_inv[i][i] = 1.0 / GAMMA;
    }
    let mut gamma = [[0.0; STAGES]; STAGES];
    for col in 0..STAGES {
        for i in col..STAGES {
            let mut v = if i == col { 1.0 } else { 0.0 };
            for k in col..i {
                v -= g_inv[i][k] * gamma[k][col];
            }
            gamma[i][col] = v / g_inv[i][i];
        }
    }
    let mut alpha = [[0.0; STAGES]; STAGES];
    for i in 0..STAGES {
        for j in 0..STAGES {
            alpha[i][j] = (0..STAGES).map(|k| A[i][k] * gamma[k][j]).sum();
        }
    }
    let mut beta = alpha;
    for i in 0..STAGES {
        for j in 0..STAGES {
            beta[i][j] += gamma[i][j];
        }
    }
    let weights = |m: &[f64; STAGES]| {
        let mut b = [0.0; STAGES];
        for j in 0..STAGES {
            b[j] = (0..STAGES).map(|i| m[i] * gamma[i][j]).sum();
        }
        b
    };
    Classical {
        alpha,
        gamma,
        beta,
        b: weights(&M),
        b_hat: weights(&A[STAGES - 1]),
    }
}

/// A rooted tree by its subtrees.
#[derive(Clone, Debug)]
struct Tree(Vec<Tree>);

impl Tree {
    fn order(&self) -> usize {
        1 + self.0.iter().map(Tree::order).sum::<usize>()
    }
    /// The density γ(t) = |t| Π γ(subtrees).
    fn density(&self) -> f64 {
        self.order() as f64 * self.0.iter().map(Tree::density).product::<f64>()
    }
    fn canonical(&self) -> String {
        let mut parts: Vec<String> = self.0.iter().map(Tree::canonical).collect();
        parts.sort();
        format!("[{}]", parts.concat())
    }
    /// Every tree made by attaching one leaf to a vertex of this one.
    fn grown(&self) -> Vec<Tree> {
        let mut out = vec![Tree({
            let mut c = self.0.clone();
            c.push(Tree(vec![]));
            c
        })];
        for (i, child) in self.0.iter().enumerate() {
            for g in child.grown() {
                let mut c = self.0.clone();
                c[i] = g;
                out.push(Tree(c));
            }
        }
        out
    }
    /// The stage vector of the elementary weight of a Rosenbrock method:
    /// a vertex with one son contributes β (the Jacobian terms carry Γ), a
    /// vertex with several sons α (the higher derivatives are taken at the
    /// stage arguments), a leaf 1 (Hairer–Wanner II, §IV.7, Table 7.1).
    fn weight(&self, k: &Classical) -> [f64; STAGES] {
        match self.0.len() {
            0 => [1.0; STAGES],
            1 => mat_vec(&k.beta, &self.0[0].weight(k)),
            _ => {
                let mut w = [1.0; STAGES];
                for child in &self.0 {
                    let v = mat_vec(&k.alpha, &child.weight(k));
                    for i in 0..STAGES {
                        w[i] *= v[i];
                    }
                }
                w
            }
        }
    }
}

fn mat_vec(m: &Mat, v: &[f64; STAGES]) -> [f64; STAGES] {
    let mut out = [0.0; STAGES];
    for i in 0..STAGES {
        out[i] = (0..STAGES).map(|j| m[i][j] * v[j]).sum();
    }
    out
}

fn dot(a: &[f64; STAGES], b: &[f64; STAGES]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// All rooted trees of order 1 to `max`, each once.
fn trees(max: usize) -> Vec<Tree> {
    let mut all = vec![Tree(vec![])];
    let mut last = all.clone();
    for _ in 1..max {
        let mut seen = std::collections::BTreeMap::new();
        for t in &last {
            for g in t.grown() {
                seen.entry(g.canonical()).or_insert(g);
            }
        }
        last = seen.into_values().collect();
        all.extend(last.iter().cloned());
    }
    all
}

#[test]
fn the_tree_enumeration_counts_the_known_numbers_of_trees() {
    // 1, 1, 2, 4, 9, 20 rooted trees of order 1..6 (OEIS A000081).
    let all = trees(6);
    let count = |p| all.iter().filter(|t| t.order() == p).count();
    assert_eq!([1, 2, 3, 4, 5, 6].map(count), [1, 1, 2, 4, 9, 20]);
}

/// The largest residual b·Φ(t) − 1/γ(t) over the trees of order `p`.
fn worst_residual(b: &[f64; STAGES], k: &Classical, p: usize) -> f64 {
    trees(p)
        .iter()
        .filter(|t| t.order() == p)
        .map(|t| (dot(b, &t.weight(k)) - 1.0 / t.density()).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_propagated_solution_satisfies_the_order_conditions_up_to_order_5() {
    let k = classical();
    for p in 1..=5 {
        let r = worst_residual(&k.b, &k, p);
        assert!(r < 1e-11, "order {p}: residual {r:e}");
    }
    // … and not those of order 6: the conditions can fail.
    let r6 = worst_residual(&k.b, &k, 6);
    assert!(r6 > 1e-4, "order 6 residual {r6:e}");
}

#[test]
fn the_embedded_solution_has_order_4_exactly() {
    let k = classical();
    for p in 1..=4 {
        let r = worst_residual(&k.b_hat, &k, p);
        assert!(r < 1e-11, "embedded, order {p}: residual {r:e}");
    }
    let r5 = worst_residual(&k.b_hat, &k, 5);
    assert!(
        r5 > 1e-4,
        "the embedded method must not be of order 5 (r = {r5:e}), or u₈ estimates nothing"
    );
}

#[test]
fn nodes_and_time_weights_are_the_row_sums_of_alpha_and_gamma() {
    // c_i = Σ α_ij and d_i = Σ γ_ij: the published c and d against the
    // published A and C, needed for non-autonomous problems.
    let k = classical();
    for i in 0..STAGES {
        let c: f64 = k.alpha[i].iter().sum();
        let d: f64 = k.gamma[i].iter().sum();
        assert!((c - NODES[i]).abs() < 1e-12, "c_{i}: {c} vs {}", NODES[i]);
        assert!((d - D[i]).abs() < 1e-12, "d_{i}: {d} vs {}", D[i]);
    }
}

#[test]
fn the_method_is_stiffly_accurate() {
    // b_i = β_si: the solution is the last stage argument plus its own
    // increment, so R(∞) = 0 follows.
    let k = classical();
    for j in 0..STAGES {
        assert!(
            (k.b[j] - k.beta[STAGES - 1][j]).abs() < 1e-12,
            "b_{j} = {} but β_8{j} = {}",
            k.b[j],
            k.beta[STAGES - 1][j]
        );
    }
}

/// R(z) = 1 + z bᵀ(I − zβ)⁻¹1 (Hairer–Wanner II, eq. IV.7.13).
fn stability(b: &[f64; STAGES], beta: &Mat, z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    let mut x = [Complex::new(0.0, 0.0); STAGES];
    for i in 0..STAGES {
        let mut acc = one;
        for j in 0..i {
            acc += z * beta[i][j] * x[j];
        }
        x[i] = acc / (one - z * beta[i][i]);
    }
    one + z * (0..STAGES).map(|i| x[i] * b[i]).sum::<Complex<f64>>()
}

#[test]
fn the_stability_function_vanishes_at_infinity_and_is_bounded_on_the_left() {
    let k = classical();
    // L-stability: R(−∞) = 0, so stiff components are damped, not kept.
    for z in [-1e6, -1e9, -1e12] {
        let r = stability(&k.b, &k.beta, Complex::new(z, 0.0)).norm();
        assert!(r < 1e3 / -z, "|R({z:e})| = {r:e}");
    }
    // A-stability, sampled: |R| ≤ 1 on the imaginary axis and inside the
    // left half-plane.
    for e in -30..=60 {
        let y = 10f64.powf(e as f64 / 10.0);
        let r = stability(&k.b, &k.beta, Complex::new(0.0, y)).norm();
        assert!(r <= 1.0 + 1e-12, "|R({y:e} i)| = {r}");
        for angle in [0.1, 0.5, 1.0, 1.4] {
            let z = Complex::from_polar(y, std::f64::consts::FRAC_PI_2 + angle);
            let r = stability(&k.b, &k.beta, z).norm();
            assert!(r <= 1.0 + 1e-12, "|R({z})| = {r}");
        }
    }
    // Consistency of the stability function with exp(z) for small z.
    let z = Complex::new(-0.01, 0.02);
    let err = (stability(&k.b, &k.beta, z) - z.exp()).norm();
    assert!(err < 1e-12, "R(z) − e^z = {err:e}");
}

// ---------------------------------------------------------------------------
// Order of accuracy.

#[test]
fn fixed_step_global_error_falls_as_h_to_the_fifth() {
    order::check_fixed_step_order_on_exp_sin::<Rosenbrock>(&[10.0, 20.0, 40.0, 80.0]);
}

#[test]
fn fixed_step_order_on_a_forced_oscillator() {
    order::check_fixed_step_order_on_the_oscillator::<Rosenbrock>(&[15.0, 30.0, 60.0, 120.0]);
}

#[test]
fn dense_output_between_steps_has_order_four() {
    order::check_dense_output_order::<Rosenbrock>(&[10.0, 20.0, 40.0, 80.0]);
}

#[test]
fn adaptive_error_tracks_the_tolerance() {
    order::check_adaptive_error_tracks_the_tolerance::<Rosenbrock>();
}

// ---------------------------------------------------------------------------
// Stiff reference problems.

/// Van der Pol in the scaled form of the Bari test set (Hairer–Wanner II,
/// §IV.10, VDPOL): y₁' = y₂, y₂' = ((1 − y₁²) y₂ − y₁)/ε, ε = 10⁻⁶ (μ = 1000
/// in the original time), y(0) = (2, 0) on [0, 2].
struct VanDerPol;

impl OdeSystem for VanDerPol {
    fn dimension(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / 1e-6;
    }
}

#[test]
fn van_der_pol_mu_1000_matches_the_test_set_reference() {
    // Reference of the Test Set for IVP Solvers (Mazzia & Magherini, Bari),
    // problem VDPOL, y(2) by RADAU in extended precision.
    let reference = [1.706167732170483, -0.8928097010247975];
    let options = SolverOptions {
        rtol: 1e-8,
        atol: 1e-8,
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&VanDerPol, 0.0, &[2.0, 0.0], options).unwrap();
    s.advance_to(&mut VanDerPol, 2.0).unwrap();
    let err0 = (s.y()[0] - reference[0]).abs() / reference[0].abs();
    let err1 = (s.y()[1] - reference[1]).abs() / reference[1].abs();
    assert!(
        err0 < 1e-6 && err1 < 1e-6,
        "relative errors {err0:e}, {err1:e}"
    );
    // An explicit method needs ~10⁶ steps here (stability bound ~3.3ε/|…|).
    assert!(
        s.stats().accepted_steps < 5_000,
        "{} steps",
        s.stats().accepted_steps
    );
}

/// Robertson's chemical kinetics (Hairer–Wanner II, §IV.1, ROBER).
struct Robertson;

impl OdeSystem for Robertson {
    fn dimension(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        let r1 = 0.04 * y[0];
        let r2 = 1e4 * y[1] * y[2];
        let r3 = 3e7 * y[1] * y[1];
        dydt[0] = -r1 + r2;
        dydt[1] = r1 - r2 - r3;
        dydt[2] = r3;
    }
}

#[test]
fn robertson_to_1e11_matches_the_test_set_reference() {
    // Test Set for IVP Solvers, problem ROBER, y(10¹¹).
    let reference = [
        0.2083340149701255e-07,
        0.8333360770334713e-13,
        0.999_999_979_166_505, // 0.9999999791665050 as published
    ];
    let options = SolverOptions {
        rtol: 1e-8,
        atol: 1e-20,
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&Robertson, 0.0, &[1.0, 0.0, 0.0], options).unwrap();
    s.advance_to(&mut Robertson, 1e11).unwrap();
    for i in 0..3 {
        let rel = (s.y()[i] - reference[i]).abs() / reference[i];
        assert!(
            rel < 1e-5,
            "y{}: {} vs {} ({rel:e})",
            i + 1,
            s.y()[i],
            reference[i]
        );
    }
    // Mass is conserved by every linear combination of the stages.
    let mass: f64 = s.y().iter().sum();
    assert!((mass - 1.0).abs() < 1e-12, "mass {mass}");
    assert!(s.stats().accepted_steps < 2_000);
}

/// Prothero–Robinson: y' = λ(y − sin t) + cos t, y = sin t for any λ.
struct ProtheroRobinson(f64);

impl OdeSystem for ProtheroRobinson {
    fn dimension(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = self.0 * (y[0] - t.sin()) + t.cos();
    }
}

#[test]
fn a_very_stiff_linear_problem_is_solved_at_the_accuracy_step() {
    let mut p = ProtheroRobinson(-1e8);
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&p, 0.0, &[0.0], options).unwrap();
    s.advance_to(&mut p, 10.0).unwrap();
    let err = (s.y()[0] - 10f64.sin()).abs();
    assert!(err < 1e-6, "error {err:e}");
    assert!(
        s.stats().accepted_steps < 500,
        "{} steps",
        s.stats().accepted_steps
    );
}

// ---------------------------------------------------------------------------
// The snake.

/// Runs `stepper` over the paper scenario's first `t_end` seconds and
/// returns the CM position at every multiple of `dt`, sampled on the dense
/// output, and the statistics.
macro_rules! snake_run {
    ($kind:ident, $model:expr, $options:expr, $t_end:expr, $dt:expr) => {{
        let model = &mut $model;
        let t_end: f64 = $t_end;
        let dt: f64 = $dt;
        let y0 = model.rest_state();
        let layout = model.layout();
        let mut s = $kind::new(&*model, 0.0, &y0, $options).unwrap();
        let mut out = vec![0.0; y0.len()];
        let samples = (t_end / dt).round() as usize;
        let mut track = Vec::with_capacity(samples + 1);
        let mut k = 0usize;
        while k <= samples {
            let tk = k as f64 * dt;
            if tk <= s.t() {
                s.interpolate(tk, &mut out).unwrap();
                track.push((out[layout.px()], out[layout.py()]));
                k += 1;
            } else {
                s.step(model, Some(t_end)).unwrap();
            }
        }
        (track, s.stats())
    }};
}

fn tight() -> SolverOptions {
    SolverOptions {
        rtol: 1e-11,
        atol: 1e-13,
        ..SolverOptions::default()
    }
}

#[test]
fn the_snake_at_tight_tolerance_follows_dormand_prince_to_1e_8_m() {
    let scenario = Scenario::paper();
    let (dp, _) = snake_run!(
        DormandPrince,
        scenario.to_valid("test").unwrap().build_model(),
        tight(),
        20.0,
        0.05
    );
    let (ro, stats) = snake_run!(
        Rosenbrock,
        scenario.to_valid("test").unwrap().build_model(),
        tight(),
        20.0,
        0.05
    );
    let d = max_distance(&dp, &ro);
    assert!(d < 1e-8, "CM tracks differ by {d:e} m");
    // The CM moved: the comparison is not of two resting snakes.
    let moved = ro.last().unwrap().0.hypot(ro.last().unwrap().1);
    assert!(moved > 0.1, "CM moved only {moved} m");
    assert!(stats.jacobian_evaluations >= stats.accepted_steps);
}

#[test]
fn the_snake_at_rtol_1e_3_is_as_accurate_as_dormand_prince() {
    let scenario = Scenario::paper();
    let loose = scenario.solver_options();
    assert_eq!(loose.rtol, 1e-3);
    let (reference, _) = snake_run!(
        DormandPrince,
        scenario.to_valid("test").unwrap().build_model(),
        tight(),
        60.0,
        0.01
    );
    let (dp, dp_stats) = snake_run!(
        DormandPrince,
        scenario.to_valid("test").unwrap().build_model(),
        loose,
        60.0,
        0.01
    );
    let (ro, ro_stats) = snake_run!(
        Rosenbrock,
        scenario.to_valid("test").unwrap().build_model(),
        loose,
        60.0,
        0.01
    );
    let dp_err = max_distance(&reference, &dp);
    let ro_err = max_distance(&reference, &ro);
    eprintln!(
        "CM error vs tight: dopri5 {dp_err:.3e} m ({} steps), rodas5p {ro_err:.3e} m ({} steps)",
        dp_stats.accepted_steps, ro_stats.accepted_steps
    );
    assert!(
        ro_err <= dp_err,
        "Rosenbrock {ro_err:e} m vs Dormand–Prince {dp_err:e} m"
    );
    // The point of the method: far fewer steps than the explicit one.
    assert!(ro_stats.accepted_steps * 3 < dp_stats.accepted_steps);
}

#[test]
fn skipping_the_cm_position_columns_changes_nothing_but_the_work() {
    // The snake's right-hand side does not depend on (px, py): their
    // Jacobian columns are exactly zero, so declaring them gives the same
    // steps, bit for bit, with two evaluations fewer per Jacobian. (The
    // model seen as an opaque system, so that only the declaration made
    // here differs.)
    let scenario = Scenario::paper();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let layout = model.layout();
    let y0 = model.rest_state();
    let options = scenario.solver_options();
    let mut system = Opaque(&mut model);
    let mut plain = Rosenbrock::new(&system, 0.0, &y0, options).unwrap();
    plain.advance_to(&mut system, 5.0).unwrap();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let mut system = Opaque(&mut model);
    let mut skip = Rosenbrock::new(&system, 0.0, &y0, options).unwrap();
    skip.set_independent_components(&[layout.px(), layout.py()])
        .unwrap();
    skip.advance_to(&mut system, 5.0).unwrap();
    assert_eq!(plain.y(), skip.y());
    let (a, b) = (plain.stats(), skip.stats());
    assert_eq!(a.accepted_steps, b.accepted_steps);
    assert_eq!(
        a.rhs_evaluations - b.rhs_evaluations,
        2 * a.jacobian_evaluations
    );
    // Declaring a component f does depend on is visible: the angles.
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let mut system = Opaque(&mut model);
    let mut wrong = Rosenbrock::new(&system, 0.0, &y0, options).unwrap();
    wrong.set_independent_components(&[0, 1, 2]).unwrap();
    wrong.advance_to(&mut system, 5.0).unwrap();
    assert_ne!(plain.y(), wrong.y());
    assert!(matches!(
        skip.set_independent_components(&[y0.len()]),
        Err(SolverError::InvalidOptions(_))
    ));
}

#[test]
fn a_reused_jacobian_keeps_the_error_controlled() {
    // With a stale Jacobian the method is no longer Rodas5P, but the
    // error estimate still bounds the error.
    let tol = 1e-8;
    let options = SolverOptions {
        rtol: tol,
        atol: tol,
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&ExpSin, 0.0, &[1.0], options).unwrap();
    s.set_jacobian_reuse(4).unwrap();
    s.advance_to(&mut ExpSin, 10.0).unwrap();
    let err = (s.y()[0] - ExpSin::exact(10.0)).abs();
    assert!(err < 30.0 * tol, "error {err:e}");
    assert!(s.stats().jacobian_evaluations < s.stats().accepted_steps);
    assert!(s.set_jacobian_reuse(0).is_err());
}

// ---------------------------------------------------------------------------
// Stiffness detection.

/// y' = −λ(t)(y − cos t) − sin t, y(0) = 1, so y = cos t whatever λ; λ
/// rises smoothly from 1 to 10⁴ between t = 4.5 and 5.5: stiff halfway.
struct TurnsStiff;

impl TurnsStiff {
    fn lambda(t: f64) -> f64 {
        let s = ((t - 4.5).clamp(0.0, 1.0) * std::f64::consts::PI).cos();
        1.0 + 1e4 * 0.5 * (1.0 - s)
    }
}

impl OdeSystem for TurnsStiff {
    fn dimension(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = -Self::lambda(t) * (y[0] - t.cos()) - t.sin();
        // A slow, never stiff companion: y₂ = e^{−t/10}.
        dydt[1] = -0.1 * y[1];
    }
}

#[test]
fn hairer_test_flags_stiffness_only_once_the_problem_is_stiff() {
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    for threshold in [STIFF_H_LAMBDA, AUTO_H_LAMBDA] {
        let mut system = TurnsStiff;
        let mut dp = DormandPrince::new(&system, 0.0, &[1.0, 1.0], options).unwrap();
        let mut detector = StiffnessDetector::new(threshold);
        let mut y_old = vec![1.0, 1.0];
        let mut stiff_at = None;
        while dp.t() < 10.0 && stiff_at.is_none() {
            let t0 = dp.t();
            y_old.copy_from_slice(dp.y());
            dp.step(&mut system, Some(10.0)).unwrap();
            let h = dp.t() - t0;
            let hl = recomputed_h_lambda(&mut system, t0, h, &y_old);
            if detector.observe(hl) == Stiffness::Stiff {
                stiff_at = Some(dp.t());
            }
        }
        let t_stiff = stiff_at.expect("stiffness never detected");
        // Not before λ has grown (λ h at the accuracy step is small before
        // 4.5 s), and soon after: 15 steps of ≤ 3.3/λ.
        assert!(
            (4.5..5.6).contains(&t_stiff),
            "threshold {threshold}: detected at t = {t_stiff}"
        );
    }
}

#[test]
fn the_paper_scenario_is_stiff_for_the_auto_threshold_only() {
    // Dormand–Prince's step on the paper scenario is stability-bound, at
    // oscillatory modes where h·λ ≈ 2.8–3.0: Hairer's 3.25 never fires,
    // the proposed AUTO_H_LAMBDA does, within the first second.
    let scenario = Scenario::paper();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let y0 = model.rest_state();
    let mut dp = DormandPrince::new(&model, 0.0, &y0, scenario.solver_options()).unwrap();
    let mut hairer = StiffnessDetector::default();
    let mut auto = StiffnessDetector::new(AUTO_H_LAMBDA);
    let (mut hairer_at, mut auto_at) = (None, None);
    let mut y_old = y0.clone();
    while dp.t() < 20.0 {
        let t0 = dp.t();
        y_old.copy_from_slice(dp.y());
        dp.step(&mut model, Some(20.0)).unwrap();
        let hl = recomputed_h_lambda(&mut model, t0, dp.t() - t0, &y_old);
        if hairer.observe(hl) == Stiffness::Stiff {
            hairer_at.get_or_insert(dp.t());
        }
        if auto.observe(hl) == Stiffness::Stiff {
            auto_at.get_or_insert(dp.t());
        }
    }
    assert_eq!(hairer_at, None);
    let t = auto_at.expect("the auto threshold never fired");
    assert!(t < 1.0, "auto threshold fired at t = {t}");
    // And Rosenbrock's h·ρ(J) keeps it there (no switch back).
    let mut ro = Rosenbrock::new(&model, 0.0, &y0, scenario.solver_options()).unwrap();
    let mut scratch = vec![0.0; 2 * y0.len()];
    let (mut below, mut steps) = (0, 0);
    while ro.t() < 20.0 {
        ro.step(&mut model, Some(20.0)).unwrap();
        steps += 1;
        if ro.stiffness_ratio(&mut scratch) < AUTO_H_LAMBDA {
            below += 1;
        }
    }
    assert!(
        below * 50 < steps,
        "{below} of {steps} steps below the threshold"
    );
}

#[test]
fn auto_switching_on_the_detected_stiffness_stays_accurate() {
    // The proposed "auto" rule run by hand: Dormand–Prince until Hairer's
    // test fires, then Rosenbrock from that state; back when h·ρ(J) < 3.25.
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    let t_end = 10.0;
    let mut system = TurnsStiff;
    let mut dp = DormandPrince::new(&system, 0.0, &[1.0, 1.0], options).unwrap();
    let mut detector = StiffnessDetector::default();
    let mut y_old = vec![0.0; 2];
    while dp.t() < t_end {
        let t0 = dp.t();
        y_old.copy_from_slice(dp.y());
        dp.step(&mut system, Some(t_end)).unwrap();
        let hl = recomputed_h_lambda(&mut system, t0, dp.t() - t0, &y_old);
        if detector.observe(hl) == Stiffness::Stiff {
            break;
        }
    }
    let t_switch = dp.t();
    assert!(t_switch < t_end, "no switch");
    let mut ro = Rosenbrock::new(&system, t_switch, dp.y(), options).unwrap();
    let mut scratch = vec![0.0; 4];
    let mut ratios = Vec::new();
    while ro.t() < t_end {
        ro.step(&mut system, Some(t_end)).unwrap();
        ratios.push(ro.stiffness_ratio(&mut scratch));
    }
    let exact = [t_end.cos(), (-t_end / 10.0).exp()];
    for i in 0..2 {
        let err = (ro.y()[i] - exact[i]).abs();
        assert!(err < 1e-5, "component {i}: error {err:e}");
    }
    // On the stiff part the Rosenbrock step is far beyond the explicit
    // stability bound: the rule would not switch back.
    let stiff_steps = ratios.iter().filter(|&&r| r > STIFF_H_LAMBDA).count();
    assert!(
        stiff_steps * 10 >= ratios.len() * 9,
        "h·ρ(J) per step: {ratios:?}"
    );
    // Dormand–Prince alone would need λ h ≤ 3.3 steps for the rest.
    let mut alone = DormandPrince::new(&system, 0.0, &[1.0, 1.0], options).unwrap();
    alone.advance_to(&mut system, t_end).unwrap();
    let total = dp.stats().accepted_steps + ro.stats().accepted_steps;
    assert!(
        total * 5 < alone.stats().accepted_steps,
        "auto {total} steps ({} + {} from t = {t_switch}) vs dopri5 {}",
        dp.stats().accepted_steps,
        ro.stats().accepted_steps,
        alone.stats().accepted_steps
    );
}

#[test]
fn the_stiffness_ratio_is_small_where_the_problem_is_not_stiff() {
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    let mut system = TurnsStiff;
    let mut ro = Rosenbrock::new(&system, 0.0, &[1.0, 1.0], options).unwrap();
    let mut scratch = vec![0.0; 4];
    while ro.t() < 3.0 {
        ro.step(&mut system, Some(3.0)).unwrap();
        let r = ro.stiffness_ratio(&mut scratch);
        assert!(r < STIFF_H_LAMBDA, "h·ρ(J) = {r} at t = {}", ro.t());
    }
}

// ---------------------------------------------------------------------------
// The stepper contract.

#[test]
fn bad_options_and_states_are_typed_errors() {
    let bad = SolverOptions {
        rtol: -1.0,
        ..SolverOptions::default()
    };
    assert!(matches!(
        Rosenbrock::new(&ExpSin, 0.0, &[1.0], bad),
        Err(SolverError::InvalidOptions(_))
    ));
    assert!(matches!(
        Rosenbrock::new(&ExpSin, 0.0, &[f64::NAN], SolverOptions::default()),
        Err(SolverError::NonFiniteState { .. })
    ));
    let mut s = Rosenbrock::new(&ExpSin, 0.0, &[1.0], SolverOptions::default()).unwrap();
    s.advance_to(&mut ExpSin, 1.0).unwrap();
    assert!(matches!(
        s.advance_to(&mut ExpSin, 0.5),
        Err(SolverError::TimeInPast { .. })
    ));
    let mut out = [0.0];
    for t in [s.t_previous() - 0.1, s.t() + 0.1] {
        assert!(matches!(
            s.interpolate(t, &mut out),
            Err(SolverError::OutsideLastStep { .. })
        ));
    }
    assert!(matches!(
        s.interpolate(s.t(), &mut [0.0, 0.0]),
        Err(SolverError::DimensionMismatch { .. })
    ));
    let budget = SolverOptions {
        max_steps: 3,
        rtol: 1e-10,
        atol: 1e-12,
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&ExpSin, 0.0, &[1.0], budget).unwrap();
    assert!(matches!(
        s.advance_to(&mut ExpSin, 10.0),
        Err(SolverError::StepBudgetExhausted { max_steps: 3, .. })
    ));
}

/// y' = y², y(0) = 1: blows up at t = 1.
struct BlowUp;

impl OdeSystem for BlowUp {
    fn dimension(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[0] * y[0];
    }
}

#[test]
fn a_blow_up_stops_with_an_error_not_a_non_finite_state() {
    let mut s = Rosenbrock::new(&BlowUp, 0.0, &[1.0], SolverOptions::default()).unwrap();
    let r = s.advance_to(&mut BlowUp, 2.0);
    // A linearly implicit method may step over the pole (onto the branch
    // 1/(1 − t) < 0 beyond it); what matters is that it stops with an
    // error and never sits on a non-finite state.
    let e = r.expect_err(&format!("reached {} with y = {}", s.t(), s.y()[0]));
    assert!(
        matches!(
            e,
            SolverError::StepSizeTooSmall { .. } | SolverError::NonFiniteState { .. }
        ),
        "{e}"
    );
    assert!(s.y()[0].is_finite());
}

#[test]
fn no_step_exceeds_max_step_and_stops_are_exact() {
    let options = SolverOptions {
        max_step: Some(0.05),
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&ForcedOscillator, 0.0, &[1.0, 0.0], options).unwrap();
    let t_end = 1.234;
    while s.t() < t_end {
        s.step(&mut ForcedOscillator, Some(t_end)).unwrap();
        // To the rounding of t − t_previous.
        let h = s.t() - s.t_previous();
        assert!(h <= 0.05 * (1.0 + 1e-12), "step {h}");
    }
    assert_eq!(s.t(), t_end);
}

#[test]
fn truncating_the_last_step_keeps_the_dense_output() {
    let options = SolverOptions {
        rtol: 1e-9,
        atol: 1e-12,
        ..SolverOptions::default()
    };
    let mut s = Rosenbrock::new(&ExpSin, 0.0, &[1.0], options).unwrap();
    s.step(&mut ExpSin, None).unwrap();
    s.step(&mut ExpSin, None).unwrap();
    let (a, b) = (s.t_previous(), s.t());
    let cut = a + 0.6 * (b - a);
    let mut before = [0.0];
    s.interpolate(a + 0.3 * (b - a), &mut before).unwrap();
    s.truncate_last_step(cut).unwrap();
    assert_eq!(s.t(), cut);
    assert!((s.y()[0] - ExpSin::exact(cut)).abs() < 1e-9);
    let mut after = [0.0];
    s.interpolate(a + 0.3 * (b - a), &mut after).unwrap();
    assert_eq!(before, after);
    assert!(s.interpolate(b, &mut after).is_err());
    // And the integration goes on from the cut, accurately.
    s.advance_to(&mut ExpSin, 3.0).unwrap();
    assert!((s.y()[0] - ExpSin::exact(3.0)).abs() < 1e-8);
}

/// A ball dropped from 1 m, bouncing with restitution 0.8: y'' = −g, an
/// event at y = 0 falling that reverses and damps the velocity.
struct Ball;

const G: f64 = 9.81;
const RESTITUTION: f64 = 0.8;

impl OdeSystem for Ball {
    fn dimension(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = -G;
    }
    fn event_count(&self) -> usize {
        1
    }
    fn event_values(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn event_direction(&self, _index: usize) -> EventDirection {
        EventDirection::Falling
    }
    fn handle_event(&mut self, _index: usize, _t: f64, y: &mut [f64]) -> EventAction {
        y[0] = 0.0;
        y[1] *= -RESTITUTION;
        EventAction::Continue
    }
}

#[test]
fn events_are_located_on_the_rosenbrock_dense_output() {
    // Through the shared stepper interface: WithEvents around Rosenbrock.
    // Impact times in closed form: t₁ = √(2/g), then flights of 2v_k/g
    // with v_k = e^k √(2g). The flight is a parabola, integrated exactly
    // with a zero error estimate, so without max_step one step would span
    // a whole flight: the locator compares g at the step's ends, and g = 0
    // at its start (the impact just handled) hides the landing.
    let options = SolverOptions {
        max_step: Some(0.05),
        ..SolverOptions::default()
    };
    let inner = Rosenbrock::new(&Ball, 0.0, &[1.0, 0.0], options).unwrap();
    let mut s = WithEvents::new(inner, &Ball);
    let mut impacts = Vec::new();
    while s.t() < 3.0 {
        if let StepOutcome::Event { time, .. } = s.step(&mut Ball, Some(3.0)).unwrap() {
            impacts.push(time);
        }
    }
    let mut expected = vec![(2.0 / G).sqrt()];
    let mut v = (2.0 * G).sqrt();
    while expected.len() < impacts.len() {
        v *= RESTITUTION;
        expected.push(expected.last().unwrap() + 2.0 * v / G);
    }
    assert!(impacts.len() >= 4, "impacts {impacts:?}");
    for (got, want) in impacts.iter().zip(&expected) {
        assert!(
            (got - want).abs() < 1e-9,
            "impact at {got}, expected {want}"
        );
    }
    assert_eq!(s.stats().events, impacts.len() as u64);
}

// ---------------------------------------------------------------------------
// No allocation per step.

#[global_allocator]
static GLOBAL: common::alloc::Counting = common::alloc::Counting;

#[test]
fn a_rosenbrock_step_does_not_allocate() {
    let count = common::alloc::allocations;
    // The counter sees an allocation (so the check below can fail).
    let before = count();
    drop(std::hint::black_box(Vec::<f64>::with_capacity(3)));
    assert_eq!(count() - before, 1);

    let mut model = Scenario::paper().to_valid("test").unwrap().build_model();
    let y0 = model.rest_state();
    let mut s = Rosenbrock::new(&model, 0.0, &y0, SolverOptions::default()).unwrap();
    let mut out = vec![0.0; y0.len()];
    let mut scratch = vec![0.0; 2 * y0.len()];
    let before = count();
    for _ in 0..200 {
        s.step(&mut model, Some(30.0)).unwrap();
        s.interpolate(0.5 * (s.t() + s.t_previous()), &mut out)
            .unwrap();
        std::hint::black_box(s.stiffness_ratio(&mut scratch));
    }
    s.truncate_last_step(0.5 * (s.t() + s.t_previous()))
        .unwrap();
    s.advance_to(&mut model, s.t() + 1.0).unwrap();
    assert_eq!(count() - before, 0, "allocations in 200 steps");
}

// ---------------------------------------------------------------------------
// The structured linear algebra and Jacobian (kinematic split, skipped
// columns).

/// A system seen only through `dimension` and `rhs`: no structure declared,
/// so Rodas5P evaluates every Jacobian column and solves the dense 2m×2m
/// systems.
struct Opaque<'a, S: OdeSystem>(&'a mut S);

impl<S: OdeSystem> OdeSystem for Opaque<'_, S> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.0.rhs(t, y, dydt)
    }
}

/// A damped linear chain q'' = −K q − c q' + sin(t)·e₁ (m = 4) with
/// coupled stiff springs, written as y = (q, v): q' = v holds exactly, so
/// it may declare the split (`split`) or not.
struct Chain {
    split: bool,
}

impl OdeSystem for Chain {
    fn dimension(&self) -> usize {
        8
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        let (q, v) = y.split_at(4);
        let k = [1e4, 3e3, 1e2, 1.0];
        for i in 0..4 {
            dydt[i] = v[i];
            let left = if i > 0 { q[i] - q[i - 1] } else { q[i] };
            let right = if i < 3 { q[i] - q[i + 1] } else { 0.0 };
            dydt[4 + i] = -k[i] * left - k[(i + 1) % 4] * right - (1.0 + i as f64) * v[i]
                + if i == 0 { t.sin() } else { 0.0 };
        }
    }
    fn kinematic_split(&self) -> Option<usize> {
        self.split.then_some(4)
    }
}

#[test]
fn the_reduced_solve_of_the_kinematic_split_equals_the_dense_one() {
    // The same steps (fixed initial step, tight error control) with the
    // m×m Schur-complement solve and with the dense 2m×2m LU: the
    // algebra is exact, so they agree to rounding; the work differs only
    // in the linear algebra (same evaluations).
    let y0 = [0.1, -0.2, 0.05, 0.3, 0.0, 1.0, -2.0, 0.5];
    let options = SolverOptions {
        rtol: 1e-8,
        atol: 1e-10,
        initial_step: Some(1e-3),
        ..SolverOptions::default()
    };
    let mut dense_system = Chain { split: false };
    let mut dense = Rosenbrock::new(&dense_system, 0.0, &y0, options).unwrap();
    dense.advance_to(&mut dense_system, 2.0).unwrap();
    let mut split_system = Chain { split: true };
    let mut split = Rosenbrock::new(&split_system, 0.0, &y0, options).unwrap();
    split.advance_to(&mut split_system, 2.0).unwrap();
    let scale = dense.y().iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for (a, b) in dense.y().iter().zip(split.y()) {
        assert!(
            (a - b).abs() < 1e-9 * scale,
            "{:?} vs {:?}",
            dense.y(),
            split.y()
        );
    }
    // Rounding may tip an accept/reject decision now and then.
    let (a, b) = (dense.stats(), split.stats());
    assert!(a.accepted_steps > 1000, "{a:?}");
    assert!(
        a.accepted_steps.abs_diff(b.accepted_steps) * 100 < a.accepted_steps,
        "{a:?} {b:?}"
    );
    // Fixed steps (every one accepted): one step agrees to rounding; 500
    // agree to rounding amplified by cond(W) ≈ 10⁴ per step.
    let fixed = SolverOptions {
        rtol: 1.0,
        atol: 1.0,
        initial_step: Some(4e-3),
        max_step: Some(4e-3),
        ..SolverOptions::default()
    };
    for (t_end, steps, tolerance) in [(4e-3, 1, 1e-13), (2.0, 500, 1e-8)] {
        let mut dense_system = Chain { split: false };
        let mut dense = Rosenbrock::new(&dense_system, 0.0, &y0, fixed).unwrap();
        dense.advance_to(&mut dense_system, t_end).unwrap();
        let mut split_system = Chain { split: true };
        let mut split = Rosenbrock::new(&split_system, 0.0, &y0, fixed).unwrap();
        split.advance_to(&mut split_system, t_end).unwrap();
        assert_eq!(dense.stats().accepted_steps, steps);
        assert_eq!(dense.stats().rejected_steps, 0);
        assert_eq!(split.stats(), dense.stats());
        let scale = dense.y().iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for (a, b) in dense.y().iter().zip(split.y()) {
            assert!(
                (a - b).abs() < tolerance * scale,
                "{steps}: {:?} vs {:?}",
                dense.y(),
                split.y()
            );
        }
    }
}

/// Claims a split it does not have: its first half is not v.
struct FalseSplit;

impl OdeSystem for FalseSplit {
    fn dimension(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[2] - 50.0 * y[0];
        dydt[1] = y[3];
        dydt[2] = -100.0 * y[0] - y[2];
        dydt[3] = -y[1];
    }
    fn kinematic_split(&self) -> Option<usize> {
        Some(2)
    }
}

#[test]
fn a_false_kinematic_split_is_detected_and_solved_densely() {
    let y0 = [1.0, 0.0, 0.0, 1.0];
    let options = SolverOptions {
        rtol: 1e-7,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    let mut honest = Opaque(&mut FalseSplit);
    let mut reference = Rosenbrock::new(&honest, 0.0, &y0, options).unwrap();
    reference.advance_to(&mut honest, 1.0).unwrap();
    let mut liar = FalseSplit;
    let mut checked = Rosenbrock::new(&liar, 0.0, &y0, options).unwrap();
    checked.advance_to(&mut liar, 1.0).unwrap();
    // Bit for bit: the claim is rejected at the first Jacobian.
    assert_eq!(reference.y(), checked.y());
    assert_eq!(reference.stats(), checked.stats());
}

/// f(t, y) for the snake, the Jacobian column j by central differences.
fn central_column(
    model: &mut snake_core::SnakeModel,
    t: f64,
    y: &[f64],
    j: usize,
    column: &mut [f64],
) {
    let n = y.len();
    let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
    let mut z = y.to_vec();
    let d = 1e-6 * y[j].abs().max(1.0);
    z[j] = y[j] + d;
    model.rhs(t, &z, &mut plus);
    z[j] = y[j] - d;
    model.rhs(t, &z, &mut minus);
    for i in 0..n {
        column[i] = (plus[i] - minus[i]) / (2.0 * d);
    }
}

#[test]
fn the_snake_declares_only_structure_a_central_difference_jacobian_confirms() {
    // What the model declares to the stiff method: y = (q, v) with q' = v
    // (the Jacobian's upper half is [0 I] exactly) and, without guidance,
    // zero columns for (px, py). Checked against central differences on
    // random states for both formulations, every friction model and every
    // controller; with heading guidance the CM columns are not declared.
    let mut rng = common::Rng::new(13);
    let frictions = [
        &["friction.model=viscous"][..],
        &["friction.model=coulomb", "friction.smoothing_velocity=1e-2"][..],
        &["friction.model=viscous_coulomb"][..],
    ];
    let controllers = [
        "pd",
        "pd_reference_rate",
        "external",
        "feedback_linearizing",
    ];
    let mut checked = 0;
    for dynamics in ["reduced", "banded"] {
        for friction in frictions {
            for controller in controllers {
                let mut overrides: Vec<String> = friction.iter().map(|s| s.to_string()).collect();
                overrides.push(format!("solver.dynamics={dynamics}"));
                overrides.push(format!("controller.kind={controller}"));
                let scenario = Scenario::paper()
                    .with_overrides_str(&overrides, "test")
                    .unwrap();
                let mut model = scenario.to_valid("test").unwrap().build_model();
                let layout = model.layout();
                let dim = layout.dimension();
                let m = model.kinematic_split().expect("the snake has q' = v");
                assert_eq!(2 * m, dim);
                if controller == "external" {
                    let u: Vec<f64> = (0..model.links() - 1)
                        .map(|_| rng.range(-1.0, 1.0))
                        .collect();
                    model.set_external_torques(&u).unwrap();
                }
                for _ in 0..3 {
                    let y: Vec<f64> = (0..dim)
                        .map(|i| {
                            if i == layout.px() || i == layout.py() {
                                rng.range(-5.0, 5.0)
                            } else {
                                rng.range(-0.8, 0.8)
                            }
                        })
                        .collect();
                    let t = rng.range(0.0, 10.0);
                    let mut column = vec![0.0; dim];
                    let mut scale = 0.0f64;
                    let mut off = 0.0f64;
                    for j in 0..dim {
                        central_column(&mut model, t, &y, j, &mut column);
                        for i in 0..m {
                            let expected = if j == m + i { 1.0 } else { 0.0 };
                            assert!(
                                (column[i] - expected).abs() < 1e-9,
                                "{dynamics}/{controller}: ∂q'_{i}/∂y_{j} = {}",
                                column[i]
                            );
                        }
                        scale = scale.max(column.iter().fold(0.0f64, |a, v| a.max(v.abs())));
                        if model.is_independent_of(j) {
                            assert!(j == layout.px() || j == layout.py());
                            off = off.max(column.iter().fold(0.0f64, |a, v| a.max(v.abs())));
                        }
                    }
                    assert!(model.is_independent_of(layout.px()));
                    assert!(model.is_independent_of(layout.py()));
                    // Rounding of the differences only (the other columns
                    // are of order `scale`).
                    assert!(
                        off <= 1e-7 * scale,
                        "{dynamics}/{controller}: {off} vs {scale}"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 2 * 3 * 4 * 3);
    // Heading guidance steers by the CM position: not declared.
    let guided = Scenario::paper()
        .with_overrides_str(&["guidance.kind=heading", "gait.applied_to=joints"], "test")
        .unwrap()
        .to_valid("test")
        .unwrap()
        .build_model();
    let layout = guided.layout();
    assert!(!guided.is_independent_of(layout.px()));
    assert!(!guided.is_independent_of(layout.py()));
}

#[test]
fn the_structured_jacobian_changes_the_snake_run_only_by_rounding() {
    // The snake with its declared structure (12 of 14 columns, 7×7
    // solves) against the same model seen as an opaque system (14
    // columns, 14×14 solves): the same run to the rounding the step
    // controller amplifies, with two evaluations fewer per Jacobian.
    let scenario = Scenario::paper();
    let options = tight();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let y0 = model.rest_state();
    let mut structured = Rosenbrock::new(&model, 0.0, &y0, options).unwrap();
    structured.advance_to(&mut model, 2.0).unwrap();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let mut opaque_model = Opaque(&mut model);
    let mut dense = Rosenbrock::new(&opaque_model, 0.0, &y0, options).unwrap();
    dense.advance_to(&mut opaque_model, 2.0).unwrap();
    for (a, b) in structured.y().iter().zip(dense.y()) {
        assert!(
            (a - b).abs() < 1e-9,
            "{:?} vs {:?}",
            structured.y(),
            dense.y()
        );
    }
    let (s, d) = (structured.stats(), dense.stats());
    let columns = |st: snake_core::integrate::SolverStats| {
        st.rhs_evaluations as f64 / st.jacobian_evaluations as f64
    };
    assert!(columns(d) - columns(s) > 1.5, "{s:?} {d:?}");
}

/// `dim` copies of y' = −1000 (y − cos t): stiff from the start.
struct StiffCopies {
    dim: usize,
}

impl OdeSystem for StiffCopies {
    fn dimension(&self) -> usize {
        self.dim
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        for (i, (d, v)) in dydt.iter_mut().zip(y).enumerate() {
            *d = -1000.0 * (1.0 + 0.01 * i as f64) * (v - t.cos());
        }
    }
}

#[test]
fn auto_moves_to_the_stiff_method_only_up_to_the_dimension_limit() {
    use snake_core::integrate::{AutoSwitch, AUTO_MAX_STIFF_DIMENSION};
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    };
    let t_end = 3.0;
    for (dim, switches) in [
        (AUTO_MAX_STIFF_DIMENSION, true),
        (AUTO_MAX_STIFF_DIMENSION + 1, false),
    ] {
        let mut system = StiffCopies { dim };
        let y0 = vec![0.0; dim];
        let mut auto = AutoSwitch::new(&system, 0.0, &y0, options).unwrap();
        auto.advance_to(&mut system, t_end).unwrap();
        let s = auto.stats();
        if switches {
            assert!(
                s.method_switches >= 1 && s.stiff_time > 0.5 * t_end,
                "{dim}: {s:?}"
            );
        } else {
            assert_eq!((s.method_switches, s.stiff_time), (0, 0.0), "{dim}: {s:?}");
        }
        // Accurate either way: y → cos t + O(1/1000) after the transient,
        // y = cos t − sin t/k + … to first order in 1/k.
        for (i, v) in auto.y().iter().enumerate() {
            let k = 1000.0 * (1.0 + 0.01 * i as f64);
            let quasi = (k * k * t_end.cos() + k * t_end.sin()) / (k * k + 1.0);
            assert!((v - quasi).abs() < 1e-5, "{dim}: {v} vs {quasi}");
        }
    }
    // The snake: 7 links (dimension 18) move to Rodas5P, 8 (20) do not.
    for (links, switches) in [(7, true), (8, false)] {
        let scenario = Scenario::paper()
            .with_overrides_str(&[format!("robot.links={links}")], "test")
            .unwrap();
        let mut model = scenario.to_valid("test").unwrap().build_model();
        let y0 = model.rest_state();
        let mut auto = AutoSwitch::new(&model, 0.0, &y0, scenario.solver_options()).unwrap();
        auto.advance_to(&mut model, 3.0).unwrap();
        assert_eq!(
            auto.stats().method_switches >= 1,
            switches,
            "{links}: {:?}",
            auto.stats()
        );
    }
}
