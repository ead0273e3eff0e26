//! `Scenario::warnings`: every setting it calls "does nothing" really does
//! nothing (the run with it equals the run without it, simulated), and a
//! setting that does something is not warned about.

mod common;

use common::scenarios::short_paper_with;
use snake_core::Simulation;
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

fn scenario(sets: &[&str]) -> Scenario {
    short_paper_with("2", sets)
}

/// The state after 2 s of `s`.
fn final_state(s: &Scenario) -> Vec<f64> {
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    sim.advance_to(s.simulation.duration).unwrap();
    sim.state().to_vec()
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn warned_keys(s: &Scenario) -> Vec<String> {
    s.warnings().into_iter().map(|w| w.key).collect()
}

#[test]
fn the_paper_and_the_shipped_configs_have_no_warnings() {
    assert!(Scenario::paper().warnings().is_empty());
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            if let Ok(s) = Scenario::from_file(&path) {
                assert_eq!(s.warnings(), vec![], "{}", path.display());
            }
        }
    }
}

/// Each case: the settings that form the scenario, the one setting warned
/// about, and the same scenario with that setting left at its default.
/// The two runs must agree to rounding (the warning's claim), and the
/// warning must name the key.
#[test]
fn each_warned_setting_leaves_the_run_unchanged() {
    let cases: &[(&[&str], &str, &str)] = &[
        (&[], "gait.offset_deg=10", "gait.offset_deg"),
        (
            &[
                "gait.applied_to=joints",
                "guidance.kind=heading",
                "guidance.heading_deg=20",
            ],
            "gait.offset_deg=10",
            "gait.offset_deg",
        ),
        (&["friction.model=coulomb"], "friction.cn=7", "friction.cn"),
        (
            &["friction.model=coulomb"],
            "friction.ct=0.1",
            "friction.ct",
        ),
        (&[], "friction.mu_t=0.4", "friction.mu_t"),
        (&[], "friction.mu_n=0.9", "friction.mu_n"),
        (
            &[],
            "friction.smoothing_velocity=0.2",
            "friction.smoothing_velocity",
        ),
        (&[], "guidance.heading_deg=30", "guidance.heading_deg"),
        (&[], "guidance.heading_gain=3", "guidance.heading_gain"),
        (&[], "guidance.max_offset_deg=10", "guidance.max_offset_deg"),
        (&[], "guidance.lookahead=2", "guidance.lookahead"),
        (&[], "guidance.stop_at_end=true", "guidance.stop_at_end"),
        (
            &[],
            "guidance.waypoints=[[0,0],[5,1]]",
            "guidance.waypoints",
        ),
        (
            &["gait.applied_to=joints", "guidance.kind=heading"],
            "guidance.waypoints=[[0,0],[5,1]]",
            "guidance.waypoints",
        ),
        (
            &[
                "gait.applied_to=joints",
                "guidance.kind=path",
                "guidance.waypoints=[[0,0],[5,1]]",
            ],
            "guidance.heading_deg=45",
            "guidance.heading_deg",
        ),
    ];
    for (base, extra, key) in cases {
        let without = scenario(base);
        let mut sets = base.to_vec();
        sets.push(extra);
        let with = scenario(&sets);
        assert!(
            without.warnings().is_empty(),
            "{base:?}: {:?}",
            without.warnings()
        );
        assert_eq!(warned_keys(&with), vec![key.to_string()], "{sets:?}");
        let d = max_difference(&final_state(&with), &final_state(&without));
        assert!(d < 1e-9, "{sets:?}: the runs differ by {d}");
        let w = &with.warnings()[0];
        assert!(w.to_string().starts_with(key), "{w}");
        assert!(w.to_string().contains("does nothing"), "{w}");
    }
}

/// The counterpart: settings that change the run (the same keys where the
/// model uses them) get no warning, and the run does change.
#[test]
fn settings_that_change_the_run_are_not_warned_about() {
    let cases: &[(&[&str], &str)] = &[
        (&["gait.applied_to=joints"], "gait.offset_deg=10"),
        (&["friction.model=viscous_coulomb"], "friction.mu_n=0.9"),
        (&["friction.model=viscous_coulomb"], "friction.cn=7"),
        (&[], "friction.cn=7"),
        (&["friction.model=coulomb"], "friction.mu_n=0.9"),
        (&[], "controller.kp=500"),
        (
            &["gait.applied_to=joints", "guidance.kind=heading"],
            "guidance.heading_deg=30",
        ),
    ];
    for (base, extra) in cases {
        let without = scenario(base);
        let mut sets = base.to_vec();
        sets.push(extra);
        let with = scenario(&sets);
        assert_eq!(with.warnings(), vec![], "{sets:?}");
        let d = max_difference(&final_state(&with), &final_state(&without));
        assert!(d > 1e-6, "{sets:?}: the runs differ by only {d}");
    }
}

/// Gains under external control do nothing in the built-in law, but a
/// caller's law may read them from the scenario: no warning.
#[test]
fn gains_under_external_control_are_not_warned_about() {
    let s = scenario(&[
        "controller.kind=external",
        "controller.kp=500",
        "controller.kd=5",
    ]);
    assert_eq!(s.warnings(), vec![]);
}

#[test]
fn the_link_form_offset_warning_says_why_and_what_to_do() {
    let w = scenario(&["gait.offset_deg=10"]).warnings();
    assert_eq!(w.len(), 1);
    let text = w[0].to_string();
    for part in ["gait.offset_deg = 10", "\"links\"", "cancels", "\"joints\""] {
        assert!(text.contains(part), "{text}");
    }
}
