//! The resumable simulator: bounded advancing takes the same steps as
//! unbounded advancing, and inputs changed between calls take effect.

use snake_core::Simulation;
use snake_scenario::Scenario;
use snake_scenario::{ApplyScenario, FromScenario};

#[test]
fn bounded_advance_takes_the_same_steps() {
    let scenario = Scenario::paper();
    let mut whole = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    let mut pieces = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    for k in 1..=20 {
        let t = k as f64 * 0.37;
        whole.advance_to(t).unwrap();
        let mut calls = 0;
        while !pieces.advance_to_within(t, 3).unwrap() {
            calls += 1;
            assert!(pieces.time() < t);
        }
        assert!(
            k == 1 || calls > 0,
            "a 0.37 s advance needs more than 3 steps"
        );
        assert_eq!(pieces.time(), t);
        assert_eq!(pieces.state(), whole.state());
        assert_eq!(pieces.stats(), whole.stats());
    }
    assert!(
        pieces.advance_to_within(1.0, 5).is_err(),
        "going back in time is an error"
    );
}

#[test]
fn changed_inputs_take_effect_from_the_current_time() {
    // Raising cn mid-run must change the motion after, not before, the change.
    let scenario = Scenario::paper();
    let mut a = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    let mut b = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    a.advance_to(5.0).unwrap();
    b.advance_to(5.0).unwrap();
    assert_eq!(a.state(), b.state());
    let mut stronger = scenario.clone();
    stronger.friction.cn = 10.0;
    assert!(b
        .apply_scenario(&stronger.to_valid("test").unwrap())
        .unwrap());
    a.advance_to(15.0).unwrap();
    b.advance_to(15.0).unwrap();
    let n = 5;
    assert!(
        b.state()[n] - a.state()[n] > 0.3,
        "higher cn should go faster: {} vs {}",
        b.state()[n],
        a.state()[n]
    );
    // A robot change cannot be applied live.
    let mut longer = scenario.clone();
    longer.robot.links = 6;
    assert!(!b.apply_scenario(&longer.to_valid("test").unwrap()).unwrap());
}

/// A running simulation takes the book model's keys from an applied
/// scenario: friction model, gait kind, controller kind and torque limit.
#[test]
fn applied_scenarios_carry_the_book_model_keys() {
    let mut sim = Simulation::from_scenario(&Scenario::paper().to_valid("test").unwrap()).unwrap();
    sim.advance_to(1.0).unwrap();
    let changed = Scenario::paper()
        .with_overrides_str(
            &[
                "friction.model=coulomb",
                "gait.kind=eel_like",
                "controller.kind=feedback_linearizing",
                "controller.max_torque=0.1",
            ],
            "test",
        )
        .unwrap();
    assert!(sim
        .apply_scenario(&changed.to_valid("test").unwrap())
        .unwrap());
    let model = sim.model();
    assert!(matches!(model.friction(), snake_core::Friction::Coulomb(_)));
    assert_eq!(model.gait().kind, snake_core::GaitKind::EelLike);
    assert!(model.controller().is_model_based());
    assert_eq!(model.torque_limit(), Some(0.1));
    for k in 1..=20 {
        sim.advance_to(1.0 + 0.05 * k as f64).unwrap();
        let u = &sim.observe().torques;
        assert!(u.iter().all(|v| v.abs() <= 0.1), "{u:?}");
    }
}
