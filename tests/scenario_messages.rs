//! Scenario messages in plain words (issue 18): integral floats for integer
//! keys, duplicate keys and table brackets named, one range for the
//! metrics periods, and trajectory-size limits that name an output
//! interval that fits (checked by trying it).

use snake_scenario::{check_periods, MAX_OUTPUT_VALUES, MAX_SAMPLES};
use snake_scenario::{Scenario, ScenarioError};

/// Words of the deserializer that must never reach a user.
const JARGON: &[&str] = &[
    "i64",
    "u64",
    "invalid type",
    "unknown variant",
    "unknown field",
    "expected",
    "missing field",
];

fn assert_plain(m: &str) {
    for word in JARGON {
        assert!(!m.contains(word), "`{word}` in: {m}");
    }
}

fn file_error(text: &str) -> String {
    let m = Scenario::from_toml_str(text, "case.toml")
        .unwrap_err()
        .to_string();
    assert_plain(&m);
    m
}

#[test]
fn integer_keys_take_integral_floats_and_refuse_fractions() {
    let s = Scenario::from_toml_str("[robot]\nlinks = 10.0\n", "f.toml").unwrap();
    assert_eq!(s.robot.links, 10);
    let s = Scenario::from_toml_str("[solver]\nmax_steps = 2e5\n", "f.toml").unwrap();
    assert_eq!(s.solver.max_steps, 200_000);
    let s = Scenario::from_toml_str("[metrics]\nperiods = 3.0\n", "f.toml").unwrap();
    assert_eq!(s.metrics.periods, Some(3));
    let s = Scenario::paper()
        .with_overrides_str(&["robot.links=10.0"], "--set")
        .unwrap();
    assert_eq!(s.robot.links, 10);
    let s = Scenario::paper()
        .with_values(&[("robot.links", Some(toml::Value::Float(12.0)))], "py")
        .unwrap();
    assert_eq!(s.robot.links, 12);

    let m = file_error("[robot]\nlinks = 10.5\n");
    assert!(
        m.contains("robot.links must be an integer, not 10.5"),
        "{m}"
    );
    for set in [
        "robot.links=10.5",
        "solver.max_steps=1e5.5",
        "metrics.periods=2.5",
    ] {
        let m = Scenario::paper()
            .with_overrides_str(&[set], "--set")
            .unwrap_err()
            .to_string();
        assert_plain(&m);
        let key = set.split('=').next().unwrap();
        assert!(m.contains(key), "{m}");
        if set != "solver.max_steps=1e5.5" {
            assert!(m.contains("must be an integer, not"), "{m}");
        }
    }
    let m = Scenario::paper()
        .with_values(&[("robot.links", Some(toml::Value::Float(10.5)))], "py")
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("robot.links") && m.contains("must be an integer, not 10.5"),
        "{m}"
    );
    // Not a float that merely rounds: 1e19 is beyond every integer key.
    let m = file_error("[robot]\nlinks = 1e19\n");
    assert!(m.contains("robot.links must be an integer"), "{m}");
}

#[test]
fn with_values_resets_a_key_with_none_and_validates_once() {
    let s = Scenario::paper()
        .with_values(
            &[
                ("solver.max_step", Some(toml::Value::Float(0.1))),
                ("friction.cn", Some(toml::Value::Integer(5))),
            ],
            "py",
        )
        .unwrap();
    assert_eq!(s.solver.max_step, Some(0.1));
    let reset = s
        .with_values(&[("solver.max_step", None), ("friction.cn", None)], "py")
        .unwrap();
    assert_eq!(reset, Scenario::paper());
    // Either order of a longer run and a coarser grid works (one
    // validation at the end).
    let long = [
        ("simulation.duration", Some(toml::Value::Float(1e4))),
        (
            "simulation.output_interval",
            Some(toml::Value::Float(20000.0)),
        ),
        ("simulation.output_interval", Some(toml::Value::Float(1.0))),
    ];
    assert!(Scenario::paper().with_values(&long, "py").is_ok());
    let e = Scenario::paper()
        .with_values(&[("robot.linkz", Some(toml::Value::Integer(5)))], "py")
        .unwrap_err();
    assert!(matches!(e, ScenarioError::UnknownKey { .. }), "{e}");
}

#[test]
fn duplicate_keys_and_brackets_are_named_without_a_range_hint() {
    let m = file_error("[robot]\nlinks = 5\nmass = 1.0\nlinks = 6\n");
    assert!(
        m.contains("duplicate key `robot.links`") && m.contains("line 2") && m.contains("line 4"),
        "{m}"
    );
    assert!(!m.contains("takes") && !m.contains("2 to 10000"), "{m}");
    let m = file_error("[robot]\nlinks = 5\n[robot]\nmass = 2.0\n");
    assert!(
        m.contains("duplicate section `robot`") && m.contains("line 1"),
        "{m}"
    );
    let m = file_error("[[robot]]\nlinks = 7\n");
    assert!(m.contains("use [robot] (a table)"), "{m}");
    assert!(!m.contains("must be an integer"), "{m}");
    let m = file_error("[robot]\nlinkz = 5\n");
    assert!(
        m.contains("unknown key `linkz`") && m.contains("`robot.links`"),
        "{m}"
    );
    let m = file_error("[gait]\napplied_to = \"joint\"\n");
    assert!(m.contains("\"joints\""), "{m}");
    let m = file_error("[gait]\napplied_to = 3\n");
    assert!(m.contains("gait.applied_to must be a string"), "{m}");
}

#[test]
fn metrics_periods_has_one_range() {
    for k in [0i64, -3, 1_000_001] {
        let m = file_error(&format!("[metrics]\nperiods = {k}\n"));
        let reason = check_periods(k).unwrap_err();
        assert!(
            m.contains(&format!("metrics.periods = {k}: {reason}")),
            "{m}"
        );
        assert!(reason.contains("from 1 to 1000000"), "{reason}");
    }
    assert_eq!(check_periods(1), Ok(1));
    assert_eq!(check_periods(1_000_000), Ok(1_000_000));
}

/// The interval a size error suggests, read from its message.
fn suggested_interval(message: &str) -> f64 {
    let rest = message
        .split("raise simulation.output_interval to at least ")
        .nth(1)
        .unwrap_or_else(|| panic!("no suggestion in: {message}"));
    rest.split_whitespace().next().unwrap().parse().unwrap()
}

/// A scenario of `links` links over `duration` s at `interval`.
fn grid(links: i64, duration: f64, interval: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.robot.links = links;
    s.simulation.duration = duration;
    s.simulation.output_interval = interval;
    s
}

#[test]
fn too_large_a_trajectory_names_an_interval_that_fits() {
    // (links, duration, interval): too many samples, then too many values.
    let cases = [
        (5, 200_000.0, 0.01),
        (5, 1.0, 9.9e-8),
        (5, 3.0e6, 0.25),
        (2000, 60.0, 0.002),
        (10_000, 7.5, 0.001),
    ];
    for (links, duration, interval) in cases {
        let s = grid(links, duration, interval);
        s.validate("x")
            .expect("valid: only what is written is limited");
        let m = s.check_output_size("big.toml").unwrap_err().to_string();
        assert_plain(&m);
        assert!(
            m.contains("big.toml") && m.contains("simulation.output_interval"),
            "{m}"
        );
        let dt = suggested_interval(&m);
        // It fits …
        let fits = grid(links, duration, dt);
        assert!(
            fits.check_output_size("x").is_ok(),
            "{m}: {dt} does not fit"
        );
        // … and is nearly the smallest that does: 10 % less does not.
        let smaller = grid(links, duration, dt * 0.9);
        assert!(
            smaller.check_output_size("x").is_err(),
            "{m}: {dt} is not tight"
        );
        // The rows and values counted independently of the code:
        // ⌊T/Δt⌋ + 1 multiples, plus T itself when it is not one.
        let rows = (duration / dt * (1.0 + 1e-9)).floor() + 2.0;
        assert!(rows <= MAX_SAMPLES as f64 + 1.0, "{rows}");
        // t, px, py, vx, vy, vt, heading, θ, θ̇, φ, φ_ref, u, x, y, power.
        let columns = (8 + 4 * links + 3 * (links - 1)) as f64;
        let values = (rows - 1.0) * columns;
        assert!(values <= MAX_OUTPUT_VALUES as f64, "{rows} × {columns}");
    }
    assert!(grid(5, 60.0, 0.01).check_output_size("x").is_ok());
}
