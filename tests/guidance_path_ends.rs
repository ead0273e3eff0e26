//! The ends of a guidance path (docs/model.md, "Heading control and path
//! following"): a start past the end of a segment, a start at or past the
//! end of the whole path with `guidance.stop_at_end`, and a switch that
//! lands past the end. The expected segments and errors are worked out
//! here from the path's geometry, not read from the code.

mod common;

use common::scenarios::{along_cross, run_report, try_joint_paper_with};
use snake_core::guidance::Guidance;
use snake_core::{Observation, Simulation};
use snake_scenario::{Scenario, ScenarioError};

/// The paper robot in the joint form with `section.key=value` overrides
/// (not validated: the caller validates).
fn scenario(overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let mut all = vec!["guidance.kind=\"path\""];
    all.extend_from_slice(overrides);
    try_joint_paper_with(&all)
}

fn run(s: &Scenario) -> (Vec<Observation>, Option<f64>) {
    let (report, samples) = run_report(s, None);
    (samples, report.stopped_at)
}

/// A start at or past the end of the last segment with stop_at_end would
/// never stop (s − L starts ≥ 0 and only grows): the scenario is refused
/// before any simulating, naming the key, the start and the end.
#[test]
fn a_start_at_or_past_the_end_with_stop_at_end_is_refused() {
    for (px, py, word) in [("2", "0", "past"), ("1", "0", "at"), ("1.5", "-3", "past")] {
        let err = scenario(&[
            "guidance.waypoints=[[0,0],[1,0]]",
            "guidance.stop_at_end=true",
            &format!("initial.px={px}"),
            &format!("initial.py={py}"),
        ])
        .expect_err("a start past the end must be refused");
        let text = err.to_string();
        assert!(
            matches!(&err, ScenarioError::Invalid { key, .. } if key == "guidance.stop_at_end"),
            "{text}"
        );
        assert!(
            text.contains(&format!("already {word} the end of the path")),
            "{text}"
        );
        assert!(text.contains(&format!("({px}, {py})")), "{text}");
        assert!(text.contains("[1, 0]") && text.contains("test"), "{text}");
    }
    // Past the end of the last of three segments, after skipping two.
    let err = scenario(&[
        "guidance.waypoints=[[0,0],[2,0],[2,3],[0,3]]",
        "guidance.stop_at_end=true",
        "initial.px=-0.5",
        "initial.py=3.2",
    ]);
    // (−0.5, 3.2): s = −0.5 < 2 on the first segment, so it starts there:
    // the path's end is far ahead, and the run is fine.
    assert!(err.is_ok(), "{err:?}");
    // Just before the end, and past it without stop_at_end: both run.
    for sets in [
        ["guidance.stop_at_end=true", "initial.px=0.9"],
        ["guidance.stop_at_end=false", "initial.px=2"],
    ] {
        let mut all = vec!["guidance.waypoints=[[0,0],[1,0]]", "simulation.duration=1"];
        all.extend_from_slice(&sets);
        let s = scenario(&all).unwrap_or_else(|e| panic!("{sets:?}: {e}"));
        let (samples, stopped) = run(&s);
        assert_eq!(samples.last().unwrap().t, 1.0, "{sets:?}");
        assert_eq!(stopped, None, "{sets:?}");
    }
}

/// The core's own run, for a caller that builds a simulation from a state
/// (not a scenario): a CM already past the end with stop_at_end ends the
/// run where it begins, with its one sample there.
#[test]
fn a_simulation_started_past_the_end_stops_at_its_start() {
    let s = scenario(&["guidance.waypoints=[[0,0],[5,0]]", "simulation.duration=1"]).unwrap();
    let mut model = s.to_valid("test").unwrap().build_model();
    let path = Guidance::path(&[[0.0, 0.0], [1.0, 0.0]], 1.4, 1.0, 0.5, true).unwrap();
    model.set_guidance(Some(path));
    let mut state = s.initial_state(&model);
    let layout = model.layout();
    state[layout.px()] = 1.25;
    let mut sim = Simulation::new(model, 0.0, &state, s.solver_options()).unwrap();
    let mut samples = Vec::new();
    let report = sim.run(&s.output_times(), None, &mut samples).unwrap();
    assert_eq!(report.stopped_at, Some(0.0));
    assert_eq!(samples.len(), 1);
    assert_eq!((samples[0].t, samples[0].px), (0.0, 1.25));
    assert_eq!(report.stats.accepted_steps, 0);
}

/// A switch onto the last segment with the CM already past that segment's
/// end (here 0.05 m long, reached ~0.4 m left of the first) stops the run
/// at the switch, located where s − L_0 = 0; a longer last segment does
/// not stop it there.
#[test]
fn a_switch_that_lands_past_the_end_stops_the_run_at_the_switch() {
    let sets = |last: &str, stop: &str| {
        scenario(&[
            &format!("guidance.waypoints=[[0,0],[1,0],{last}]"),
            &format!("guidance.stop_at_end={stop}"),
            "initial.py=0.5",
            "simulation.duration=40",
            "simulation.output_interval=0.1",
        ])
        .unwrap()
    };
    let (samples, stopped) = run(&sets("[1,0.05]", "true"));
    let t_stop = stopped.expect("the run stops at the switch");
    let last = samples.last().unwrap();
    assert_eq!(last.t, t_stop);
    let (s0, _, l0) = along_cross([0.0, 0.0], [1.0, 0.0], last.px, last.py);
    assert!((s0 - l0).abs() < 1e-9, "s − L = {}", s0 - l0);
    let (s1, _, l1) = along_cross([1.0, 0.0], [1.0, 0.05], last.px, last.py);
    assert!(
        s1 > l1 + 0.1,
        "s1 = {s1}: the end of the path was not passed"
    );
    let g = last.guidance.unwrap();
    assert_eq!(g.segment, 1);
    // Before the switch every sample is on the first segment.
    assert!(samples[..samples.len() - 1]
        .iter()
        .all(|o| o.guidance.unwrap().segment == 0 && o.t < t_stop));
    // A last segment 5 m long: the switch only switches.
    let (samples, stopped) = run(&sets("[1,5]", "true"));
    assert!(stopped.is_none_or(|t| t > t_stop + 1.0), "{stopped:?}");
    assert!(samples
        .iter()
        .any(|o| o.t > t_stop + 1.0 && o.guidance.unwrap().segment == 1));
    // Without stop_at_end the short last segment extends beyond its end.
    let (_, stopped) = run(&sets("[1,0.05]", "false"));
    assert_eq!(stopped, None);
}

/// A start past the end of one or two segments begins on the first
/// segment whose end is ahead (k advances while s ≥ L_k): the first
/// sample's segment, e and θ̄_ref are those of that segment.
#[test]
fn a_start_past_intermediate_segments_begins_on_the_next_one_ahead() {
    let pts = [[0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [0.0, 3.0]];
    let delta = 2.0 * 5.0 * 0.14;
    for (px, py, k) in [
        (2.5, 0.5, 1),  // past the end of segment 0 (s = 2.5 ≥ 2)
        (2.5, 3.5, 2),  // and of segment 1 (s = 3.5 ≥ 3)
        (2.0, 3.0, 2),  // exactly at the end of both: s = L advances
        (1.9, 0.5, 0),  // not yet at the end of segment 0
        (2.0, -1.0, 1), // s = L on segment 0, then s = −1 on segment 1
    ] {
        let s = scenario(&[
            "guidance.waypoints=[[0,0],[2,0],[2,3],[0,3]]",
            &format!("initial.px={px}"),
            &format!("initial.py={py}"),
            "simulation.duration=2",
        ])
        .unwrap();
        let (samples, _) = run(&s);
        let g = samples[0].guidance.unwrap();
        assert_eq!(g.segment, k, "start ({px}, {py})");
        let (_, e, _) = along_cross(pts[k], pts[k + 1], px, py);
        assert!(
            (g.cross_track_error - e).abs() < 1e-12,
            "({px}, {py}): {g:?}"
        );
        let psi = (pts[k + 1][1] - pts[k][1]).atan2(pts[k + 1][0] - pts[k][0]);
        assert!(
            (g.heading_ref - (psi - (e / delta).atan())).abs() < 1e-12,
            "({px}, {py}): {g:?}"
        );
    }
}
