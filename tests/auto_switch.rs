//! `solver.method = "auto"` on the bench cases: the number of switches
//! stays bounded (the dwell's back-off) where the stiffness comes and goes
//! (Coulomb ground, 99 switches in 20 s at rtol 1e-6 before the dwell),
//! and the result agrees with Dormand–Prince's at the same tolerance; at a
//! tight tolerance where Rodas5P is the cheaper method without any
//! stiffness (kp = 1000, rtol 1e-6), auto moves to it on cost.

mod common;

use common::scenarios::paper_with;
use common::ForcedOscillator;
use snake_core::integrate::{
    stiff_step_cost, AutoSwitch, DormandPrince, SolverOptions, Stepper, AUTO_TRIAL_INTERVAL,
};
use snake_core::{Simulation, SolverStats};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

fn run(sets: &[&str]) -> (snake_core::SolverStats, Vec<f64>) {
    let mut all = vec!["simulation.duration=20"];
    all.extend_from_slice(sets);
    let s = Scenario::paper().with_overrides_str(&all, "bench").unwrap();
    let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
    sim.advance_to(20.0).unwrap();
    (sim.stats(), sim.state().to_vec())
}

#[test]
fn auto_switches_a_bounded_number_of_times_and_agrees_with_dopri5() {
    for case in [
        &[][..],
        &["controller.kp=1000"][..],
        &["friction.model=coulomb"][..],
    ] {
        for rtol in ["1e-3", "1e-6"] {
            let tol = format!("solver.rtol={rtol}");
            let mut auto = case.to_vec();
            auto.extend([tol.as_str(), "solver.method=auto"]);
            let mut explicit = case.to_vec();
            explicit.extend([tol.as_str(), "solver.method=dopri5"]);
            let (stats, y) = run(&auto);
            let (_, reference) = run(&explicit);
            let steps = (stats.accepted_steps + stats.rejected_steps) as f64;
            // The dwell doubles at each switch after a short stay: at most
            // about 2 log2(N / 16) switches in N steps.
            let bound = 2.0 * (steps / 16.0).log2() + 2.0;
            assert!(
                (stats.method_switches as f64) <= bound.min(12.0),
                "{case:?} rtol {rtol}: {} switches in {steps} steps",
                stats.method_switches
            );
            // The CM position agrees to the tolerance's order.
            let layout_px = 5; // θ of the 5 links, then px, py
            let err = (y[layout_px] - reference[layout_px])
                .abs()
                .max((y[layout_px + 1] - reference[layout_px + 1]).abs());
            let rtol: f64 = rtol.parse().unwrap();
            assert!(
                err < 1e3 * rtol,
                "{case:?} rtol {rtol}: CM differs by {err} m"
            );
        }
    }
}

/// Work in Dormand–Prince steps: each attempted Dormand–Prince step 1,
/// each attempted Rodas5P step (one LU factorisation each)
/// `stiff_step_cost(dim)`.
fn work(stats: &SolverStats, dim: usize) -> f64 {
    let stiff = stats.lu_decompositions as f64;
    let all = (stats.accepted_steps + stats.rejected_steps) as f64;
    (all - stiff) + stiff_step_cost(dim) * stiff
}

/// The CM position at the end of the paper run with `sets`.
fn end_of(sets: &[&str]) -> (SolverStats, [f64; 2], usize) {
    let s = paper_with(sets);
    let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
    sim.advance_to(s.simulation.duration).unwrap();
    let layout = sim.model().layout();
    let y = sim.state();
    (sim.stats(), [y[layout.px()], y[layout.py()]], y.len())
}

/// Issue 25: with kp = 1000 at rtol 1e-6 Dormand–Prince's step is set by
/// accuracy (Hairer's h·λ ≈ 0.2: the stiffness test rightly stays silent),
/// yet Rodas5P takes about a third as many steps, for a step that costs
/// about 2.3 of Dormand–Prince's (`AUTO_STIFF_STEP_COST`): "auto" tries it
/// on cost and keeps it, and its result agrees with both fixed methods.
#[test]
fn auto_moves_to_the_stiff_method_where_it_is_cheaper_at_a_tight_tolerance() {
    let case = ["controller.kp=1000", "solver.rtol=1e-6"];
    let with = |method: &str| {
        let mut sets = case.to_vec();
        sets.push(method);
        end_of(&sets)
    };
    let (dp, dp_end, dim) = with("solver.method=dopri5");
    let (stiff, stiff_end, _) = with("solver.method=stiff");
    let (auto, auto_end, _) = with("solver.method=auto");
    let duration = paper_with(&[]).simulation.duration;
    // The premise, by step counts: Rodas5P is the cheaper method here.
    assert!(
        work(&stiff, dim) < work(&dp, dim),
        "stiff {stiff:?} vs dopri5 {dp:?}"
    );
    // Auto switched, and ran most of the run on Rodas5P, at once.
    assert!(auto.method_switches >= 1, "{auto:?}");
    assert!(auto.method_switches <= 3, "{auto:?}");
    assert!(auto.stiff_time > 0.9 * duration, "{auto:?}");
    // Its cost is within 1.2× of the better fixed method's.
    let best = work(&stiff, dim).min(work(&dp, dim));
    assert!(
        work(&auto, dim) <= 1.2 * best,
        "auto {} vs best {best} (Dormand–Prince steps)",
        work(&auto, dim)
    );
    // Its result agrees with both fixed methods to the tolerance's order,
    // and it is no further from a tight reference than they are.
    let (_, reference, _) = end_of(&[
        "controller.kp=1000",
        "solver.rtol=1e-10",
        "solver.atol=1e-12",
    ]);
    let distance = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let worst_fixed = distance(dp_end, reference).max(distance(stiff_end, reference));
    let auto_error = distance(auto_end, reference);
    eprintln!(
        "CM error vs rtol 1e-10: auto {auto_error:e}, dopri5 {:e}, stiff {:e} m",
        distance(dp_end, reference),
        distance(stiff_end, reference)
    );
    assert!(auto_error <= 2.0 * worst_fixed + 1e-9, "{auto_error:e}");
    for other in [dp_end, stiff_end] {
        let d = distance(auto_end, other);
        assert!(d < 1e-4, "auto and a fixed method differ by {d:e} m");
    }
}

/// The stiffness of Coulomb ground comes and goes within every gait
/// cycle; the trials on cost must not add switches there (≤ 9 in 20 s at
/// rtol 1e-6, 99 before the dwell).
#[test]
fn auto_does_not_thrash_on_coulomb_ground() {
    let (stats, _, _) = end_of(&[
        "friction.model=coulomb",
        "solver.rtol=1e-6",
        "simulation.duration=20",
        "solver.method=auto",
    ]);
    assert!(stats.method_switches <= 9, "{stats:?}");
}

/// A long smooth problem that is never stiff: Rodas5P's trials lose (its
/// step is no longer than Dormand–Prince's by more than its cost), the
/// trials back off, and auto's work stays within 1.2× of
/// Dormand–Prince's.
#[test]
fn trials_that_lose_cost_little() {
    let options = SolverOptions {
        rtol: 1e-9,
        atol: 1e-12,
        ..SolverOptions::default()
    };
    let t_end = 3000.0;
    let mut auto = AutoSwitch::new(&ForcedOscillator, 0.0, &[1.0, 0.0], options).unwrap();
    let mut dp = DormandPrince::new(&ForcedOscillator, 0.0, &[1.0, 0.0], options).unwrap();
    auto.advance_to(&mut ForcedOscillator, t_end).unwrap();
    dp.advance_to(&mut ForcedOscillator, t_end).unwrap();
    let (a, d) = (auto.stats(), dp.stats());
    eprintln!("auto {a:?}\ndopri5 {d:?}");
    let steps = (d.accepted_steps + d.rejected_steps) as f64;
    assert!(
        steps > 4.0 * AUTO_TRIAL_INTERVAL as f64,
        "too short: {steps}"
    );
    assert!(a.method_switches >= 2, "no trial was made: {a:?}");
    // Each lost trial doubles the wait for the next: O(log N) switches.
    let bound = 2.0 * (steps / AUTO_TRIAL_INTERVAL as f64).log2() + 2.0;
    assert!(a.method_switches as f64 <= bound, "{a:?}");
    assert!(work(&a, 2) <= 1.2 * work(&d, 2), "auto {a:?}, dopri5 {d:?}");
    // And it stays on the solution.
    let exact = ForcedOscillator::exact(t_end);
    let err = (auto.y()[0] - exact[0])
        .abs()
        .max((auto.y()[1] - exact[1]).abs());
    assert!(err < 1e-5, "error {err:e}");
}
