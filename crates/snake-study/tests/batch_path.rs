//! The batched path of the studies (`CasePath::Batched`) gives every case
//! the scalar path's result, bit for bit: covered cases of different sizes
//! and durations, cases it does not cover (the stiff method, guidance),
//! an invalid case and a case that exhausts its step budget, in one run.

use std::sync::atomic::AtomicBool;

use snake_scenario::Scenario;
use snake_study::{run_summary_only_on, thread_pool, CasePath, CaseResult};

fn case(sets: &[&str]) -> Scenario {
    Scenario::paper().with_overrides_str(sets, "test").unwrap()
}

#[test]
fn batched_and_scalar_paths_give_the_same_results() {
    let mut invalid = case(&[]);
    invalid.robot.mass = -1.0;
    let scenarios = vec![
        case(&["simulation.duration=4"]),
        case(&[
            "robot.links=9",
            "simulation.duration=3",
            "friction.model=\"viscous_coulomb\"",
        ]),
        case(&["solver.method=\"stiff\"", "simulation.duration=2"]),
        case(&["robot.links=3", "solver.max_steps=80"]),
        invalid,
        case(&[
            "gait.applied_to=joints",
            "guidance.kind=path",
            "guidance.waypoints=[[0,0],[1,0]]",
            "simulation.duration=3",
        ]),
        case(&[
            "controller.kind=\"feedback_linearizing\"",
            "controller.kp=20",
            "controller.kd=5",
            "simulation.duration=2.5",
        ]),
        case(&["actuator.time_constant=0.005", "simulation.duration=2"]),
        case(&[
            "gait.ramp_time=0.5",
            "controller.max_torque=0.3",
            "simulation.duration=3",
        ]),
    ];
    let items: Vec<(&Scenario, Option<u32>)> = scenarios.iter().map(|s| (s, None)).collect();
    let pool = thread_pool(Some(2)).unwrap();
    let cancel = AtomicBool::new(false);
    let run = |path| run_summary_only_on(path, &pool, &items, &cancel, &|_, _| {});
    let (scalar, batched) = (run(CasePath::Scalar), run(CasePath::Batched));
    let key = |r: &CaseResult| format!("{:?} {:?}", r.outcome, r.stats);
    for (i, (s, b)) in scalar.iter().zip(&batched).enumerate() {
        assert_eq!(key(s), key(b), "case {i}");
        assert!(!s.batched);
    }
    // Which path ran: the covered cases in lanes, the others not.
    let lanes: Vec<bool> = batched.iter().map(|r| r.batched).collect();
    assert_eq!(
        lanes,
        [true, true, false, true, false, false, true, true, true]
    );
    assert!(
        scalar[3]
            .outcome
            .as_ref()
            .is_err_and(|e| e.contains("step budget") || e.contains("steps")),
        "{:?}",
        scalar[3].outcome
    );
    assert!(scalar[4].outcome.is_err());
    assert!(scalar[0].outcome.is_ok() && scalar[1].outcome.is_ok());
}

/// A set cancellation flag runs nothing on either path: every case is
/// reported as not run.
#[test]
fn a_set_cancel_flag_runs_nothing_on_either_path() {
    let scenarios = [case(&[]), case(&["robot.links=4"]), case(&[])];
    let items: Vec<(&Scenario, Option<u32>)> = scenarios.iter().map(|s| (s, None)).collect();
    let pool = thread_pool(Some(2)).unwrap();
    let cancel = AtomicBool::new(true);
    for path in [CasePath::Scalar, CasePath::Batched] {
        let results = run_summary_only_on(path, &pool, &items, &cancel, &|_, _| {});
        assert_eq!(results.len(), 3);
        for r in &results {
            assert_eq!(r.outcome.as_ref().unwrap_err(), "not run: interrupted");
        }
    }
}
