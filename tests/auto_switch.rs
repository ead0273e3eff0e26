//! `solver.method = "auto"` on the bench cases: the number of switches
//! stays bounded (the dwell's back-off) where the stiffness comes and goes
//! (Coulomb ground, 99 switches in 20 s at rtol 1e-6 before the dwell),
//! and the result agrees with Dormand–Prince's at the same tolerance.

use snake_core::{Scenario, Simulation};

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
