//! Inputs changed under a running simulation take effect at once: the
//! stored first-same-as-last derivative is re-evaluated, so the next step
//! equals, bit for bit, the first step of a fresh stepper started at the
//! same point with the same step size and the changed model. A missing
//! invalidation reuses the derivative of the old inputs and fails here
//! (the weaker "goes faster afterwards" check cannot see it).

use snake_core::integrate::Stepper;
use snake_core::{Simulation, SolverOptions};
use snake_scenario::Scenario;
use snake_scenario::{ApplyScenario, FromScenario};

fn fresh_from(sim: &Simulation, changed: &Scenario) -> Simulation {
    let model = changed.to_valid("test").unwrap().build_model();
    let options = SolverOptions {
        initial_step: Some(sim.stepper().next_step_size()),
        ..changed.solver_options()
    };
    Simulation::new(model, sim.time(), sim.state(), options).unwrap()
}

#[test]
fn a_changed_input_is_used_from_the_next_step_on() {
    let scenario = Scenario::paper();
    let changes: [(&str, &str); 4] = [
        ("friction.cn", "friction.cn=10"),
        ("controller.kp", "controller.kp=300"),
        ("gait.amplitude_deg", "gait.amplitude_deg=45"),
        ("friction.model", "friction.model=viscous_coulomb"),
    ];
    for (what, change) in changes {
        let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
        sim.advance_to(5.0).unwrap();
        let changed = scenario.with_override_str(change, "test").unwrap();
        let mut fresh = fresh_from(&sim, &changed);
        let mut unchanged = sim.clone();
        assert!(
            sim.apply_scenario(&changed.to_valid("test").unwrap())
                .unwrap(),
            "{what}"
        );
        let evaluations = sim.stats().rhs_evaluations;
        sim.step().unwrap();
        fresh.step().unwrap();
        unchanged.step().unwrap();
        assert_eq!(sim.time(), fresh.time(), "{what}");
        assert_eq!(
            sim.state(),
            fresh.state(),
            "{what}: not the changed model's step"
        );
        assert_ne!(
            sim.state(),
            unchanged.state(),
            "{what}: the change did nothing"
        );
        // One re-evaluation at the current point, then six stages per
        // attempt: exactly the fresh stepper's work.
        assert_eq!(
            sim.stats().rhs_evaluations - evaluations,
            fresh.stats().rhs_evaluations,
            "{what}"
        );
    }
}

#[test]
fn setting_torques_under_external_control_takes_effect_at_once() {
    let external = Scenario::paper()
        .with_override_str("controller.kind=external", "test")
        .unwrap();
    let mut sim = Simulation::from_scenario(&external.to_valid("test").unwrap()).unwrap();
    sim.advance_to(1.0).unwrap();
    let mut fresh_model = external.to_valid("test").unwrap().build_model();
    let u = [0.3, -0.2, 0.1, 0.05];
    fresh_model.set_external_torques(&u).unwrap();
    let options = SolverOptions {
        initial_step: Some(sim.stepper().next_step_size()),
        ..external.solver_options()
    };
    let mut fresh = Simulation::new(fresh_model, sim.time(), sim.state(), options).unwrap();
    sim.set_external_torques(&u).unwrap();
    sim.step().unwrap();
    fresh.step().unwrap();
    assert_eq!(sim.state(), fresh.state());
}
