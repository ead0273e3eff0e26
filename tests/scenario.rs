//! Scenario files: the paper's file states the paper's values, defaults
//! are the paper's, every key is reachable by --set, bad input is named.

use snake_scenario::{parse_override, KEYS};
use snake_scenario::{Scenario, ScenarioError};
use std::path::Path;

fn paper_file() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    Scenario::from_file(&path).expect("configs/paper.toml loads")
}

#[test]
fn paper_file_states_tables_one_and_two() {
    // Values typed from the paper's Tables I and II (docs/model.md), not from code.
    let s = paper_file();
    assert_eq!(s.robot.links, 5);
    assert_eq!(s.robot.half_length, 0.14);
    assert_eq!(s.robot.mass, 1.0);
    assert_eq!(s.robot.inertia, 0.0065);
    assert_eq!((s.friction.ct, s.friction.cn), (0.5, 3.0));
    assert_eq!(s.gait.amplitude_deg, 30.0);
    assert_eq!(s.gait.angular_frequency, 3.0);
    assert_eq!(s.gait.phase_shift_deg, 60.0);
    assert_eq!(s.gait.offset_deg, 0.0);
    assert_eq!((s.controller.kp, s.controller.kd), (100.0, 1.0));
    assert_eq!((s.solver.rtol, s.solver.atol), (1e-3, 1e-6));
    // And the built-in defaults are the same scenario.
    assert_eq!(s, Scenario::paper());
    assert_eq!(
        Scenario::from_toml_str("", "empty").unwrap(),
        Scenario::paper()
    );
}

#[test]
fn every_key_is_listed_and_every_listed_key_exists() {
    let mut s = Scenario::paper();
    s.solver.max_step = Some(0.1);
    s.metrics.periods = Some(3);
    s.controller.max_torque = Some(2.0);
    s.guidance.lookahead = Some(1.0);
    // Keys written only when set (absent or default means the default).
    s.gait.ramp_time = 2.0;
    s.guidance.integral_gain = 0.3;
    s.actuator.stall_torque = Some(1.0);
    s.actuator.no_load_speed = Some(5.0);
    s.actuator.max_power = Some(2.0);
    s.actuator.time_constant = Some(0.01);
    s.joints.max_angle_deg = Some(30.0);
    s.joints.stop_stiffness = Some(1e4);
    s.joints.stop_damping = Some(0.5);
    let table = toml::Table::try_from(s).unwrap();
    let mut serialised: Vec<String> = table
        .iter()
        .flat_map(|(section, v)| {
            v.as_table()
                .unwrap()
                .keys()
                .map(move |k| format!("{section}.{k}"))
        })
        .collect();
    serialised.sort();
    let mut listed: Vec<String> = KEYS.iter().map(|k| k.to_string()).collect();
    listed.sort();
    assert_eq!(serialised, listed);
}

#[test]
fn overrides_set_values_of_each_type() {
    let s = Scenario::paper()
        .with_override_str("friction.cn=5", "--set")
        .unwrap()
        .with_override_str("robot.links = 9", "--set")
        .unwrap()
        .with_override_str("gait.applied_to=joints", "--set")
        .unwrap()
        .with_override_str("controller.kind=\"pd_reference_rate\"", "--set")
        .unwrap()
        .with_override_str("solver.rtol=1e-10", "--set")
        .unwrap()
        .with_override_str("solver.max_step=0.002", "--set")
        .unwrap();
    assert_eq!(s.friction.cn, 5.0);
    assert_eq!(s.robot.links, 9);
    assert_eq!(s.gait.applied_to, snake_scenario::AppliedTo::Joints);
    assert_eq!(
        s.controller.kind,
        snake_scenario::ControllerKind::PdReferenceRate
    );
    assert_eq!(s.solver.rtol, 1e-10);
    assert_eq!(s.solver.max_step, Some(0.002));
}

fn message(e: ScenarioError) -> String {
    e.to_string()
}

#[test]
fn bad_input_names_the_key_and_the_range() {
    let bad = |text: &str| message(Scenario::from_toml_str(text, "bad.toml").unwrap_err());
    let m = bad("[robot]\nlinks = 1\n");
    assert!(
        m.contains("bad.toml") && m.contains("robot.links") && m.contains("2 to"),
        "{m}"
    );
    let m = bad("[friction]\ncn = -1.0\n");
    assert!(m.contains("friction.cn") && m.contains("≥ 0"), "{m}");
    let m = bad("[friction]\ncn = nan\n");
    assert!(m.contains("friction.cn") && m.contains("nan"), "{m}");
    let m = bad("[simulation]\nduration = 1.0\noutput_interval = 2.0\n");
    assert!(
        m.contains("simulation.output_interval") && m.contains("≤ simulation.duration"),
        "{m}"
    );
    // 10¹² samples: a valid scenario (a summary-only run stores none of
    // them), but too many to write.
    let huge = Scenario::from_toml_str(
        "[simulation]\nduration = 1e6\noutput_interval = 1e-6\n",
        "big.toml",
    )
    .unwrap();
    let m = message(huge.check_output_size("big.toml").unwrap_err());
    assert!(
        m.contains("samples") && m.contains("raise simulation.output_interval"),
        "{m}"
    );
    let m = bad("[friction]\ncm = 3.0\n");
    assert!(
        m.contains("cm") && m.contains("line 2") && m.contains("friction.cn"),
        "{m}"
    );
    let m = bad("[robot\nlinks = 5\n");
    assert!(m.contains("line 1"), "{m}");
    let m = bad("[robot]\nlinks = \"five\"\n");
    assert!(m.contains("links") && m.contains("line 2"), "{m}");
    let m = bad("[gait]\napplied_to = \"tail\"\n");
    assert!(
        m.contains("tail") && m.contains("links") && m.contains("joints"),
        "{m}"
    );

    let over = |text: &str| {
        message(
            Scenario::paper()
                .with_override_str(text, "--set")
                .unwrap_err(),
        )
    };
    let m = over("friction.cm=3");
    assert!(
        m.contains("friction.cm") && m.contains("friction.cn"),
        "{m}"
    );
    let m = over("friction.cn");
    assert!(m.contains("section.key=value"), "{m}");
    let m = over("robot.links=0");
    assert!(m.contains("robot.links = 0"), "{m}");
    let m = over("robot.links=2.5");
    assert!(m.contains("robot.links") && m.contains("2.5"), "{m}");
    assert!(parse_override("=3", "--set").is_err());
}

#[test]
fn output_times_cover_zero_to_duration_exactly() {
    let mut s = Scenario::paper();
    let times: Vec<f64> = s.output_times().iter().collect();
    assert_eq!(times.len(), 6001);
    assert_eq!(times[0], 0.0);
    assert_eq!(*times.last().unwrap(), 60.0);
    assert_eq!(times[1234], 1234.0 * 0.01);
    s.simulation.duration = 1.05;
    s.simulation.output_interval = 0.1;
    let times: Vec<f64> = s.output_times().iter().collect();
    assert_eq!(times.len(), 12, "{times:?}");
    assert_eq!(*times.last().unwrap(), 1.05);
    assert!((times[10] - 1.0).abs() < 1e-15);
}

#[test]
fn every_key_documents_what_it_accepts() {
    for key in KEYS {
        assert!(
            snake_scenario::allowed_values(key).is_some(),
            "{key} has no allowed-values text"
        );
    }
}

#[test]
fn overrides_apply_together_whatever_their_order() {
    // Lengthening the run and coarsening the grid: either order is valid.
    let a = Scenario::paper()
        .with_overrides_str(
            &["simulation.duration=1e5", "simulation.output_interval=1"],
            "--set",
        )
        .unwrap();
    let b = Scenario::paper()
        .with_overrides_str(
            &["simulation.output_interval=1", "simulation.duration=1e5"],
            "--set",
        )
        .unwrap();
    assert_eq!(a, b);
    assert_eq!(a.simulation.duration, 1e5);
    // The range error still names the key.
    let e = Scenario::paper()
        .with_overrides_str(
            &["simulation.duration=1", "simulation.output_interval=2"],
            "--set",
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("simulation.output_interval = 2"), "{e}");
}

/// Input files are read up to a limit: exactly the limit is accepted, one
/// byte more is refused with the limit in the message, and invalid UTF-8
/// is named as such with its offset.
#[test]
fn input_reads_are_bounded() {
    use snake_scenario::{read_bounded, read_text_bounded};
    let dir = std::env::temp_dir().join(format!("snake-read-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("f.toml");
    std::fs::write(&path, vec![b'#'; 1000]).unwrap();
    assert_eq!(read_bounded(&path, 1000).unwrap().len(), 1000);
    let e = read_bounded(&path, 999).unwrap_err();
    assert!(e.to_string().contains("longer than 999 bytes"), "{e}");
    std::fs::write(&path, b"ok = 1 # \xff\n").unwrap();
    let e = read_text_bounded(&path, 1000).unwrap_err();
    assert!(
        e.to_string().contains("UTF-8") && e.to_string().contains("offset 9"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Issue 17: `OutputTimes::new(1.0, 0.0)` overflowed to an empty grid; a
/// bad grid is now an error, and a good one starts at 0 and ends at T.
#[test]
fn output_times_refuse_a_bad_grid() {
    use snake_scenario::{OutputTimes, OutputTimesError};
    assert!(matches!(
        OutputTimes::new(1.0, 0.0),
        Err(OutputTimesError::Interval { .. })
    ));
    assert!(OutputTimes::new(1.0, f64::NAN).is_err());
    assert!(OutputTimes::new(1.0, 2.0).is_err());
    assert!(matches!(
        OutputTimes::new(0.0, 0.1),
        Err(OutputTimesError::Duration(_))
    ));
    assert!(OutputTimes::new(f64::INFINITY, 1.0).is_err());
    assert!(matches!(
        OutputTimes::new(1e300, 1e-300),
        Err(OutputTimesError::TooMany(_))
    ));
    let grid = OutputTimes::new(1.05, 0.1).unwrap();
    let times: Vec<f64> = grid.iter().collect();
    assert_eq!(times.len(), 12);
    assert_eq!((times[0], times[11]), (0.0, 1.05));
    // An unvalidated scenario with a zero interval gives the one sample 0.
    let mut s = Scenario::paper();
    s.simulation.output_interval = 0.0;
    assert_eq!(s.output_times().iter().collect::<Vec<_>>(), vec![0.0]);
}

/// Robot construction never panics: fewer than two links, or a length,
/// mass or inertia that is not a number > 0, is an error.
#[test]
fn robot_construction_refuses_bad_parameters() {
    use snake_core::{Robot, RobotParams};
    for links in [0usize, 1] {
        let e = Robot::new(RobotParams {
            links,
            ..RobotParams::PAPER
        })
        .unwrap_err();
        assert!(e.to_string().contains("two links"), "{e}");
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(Robot::new(RobotParams {
            mass: bad,
            ..RobotParams::PAPER
        })
        .is_err());
    }
    let mut s = Scenario::paper();
    s.robot.links = -3;
    // Only a validated scenario builds a model or a simulation, and a
    // negative count is refused by name (it never wraps to a huge n).
    let e = s.to_valid("test").unwrap_err().to_string();
    assert!(e.contains("robot.links") && e.contains("-3"), "{e}");
    assert_eq!(s.robot_params().links, 0, "refused, not wrapped");
}
