//! Heading control and LOS path following (docs/model.md, "Heading control
//! and path following"): the laws checked against the formulas written out
//! here from the state, the switches against the path's geometry, and the
//! closed loop against bands stated per test.

mod common;

use common::scenarios::{along_cross, observations as run, try_joint_paper_with};

use std::f64::consts::PI;

use snake_core::{Method, MetricsWindow, Observation, Simulation};
use snake_scenario::Scenario;
use snake_scenario::{ApplyScenario, FromScenario};

/// The paper robot in the joint form with `section.key=value` overrides.
fn scenario(overrides: &[&str]) -> Scenario {
    try_joint_paper_with(overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// wrap into (−π, π], written out independently of the crate's.
fn wrap(a: f64) -> f64 {
    let w = a - 2.0 * PI * (a / (2.0 * PI)).round();
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// The last time at which |e| ≥ `band`, if any.
fn last_outside(samples: &[Observation], band: f64) -> Option<f64> {
    samples
        .iter()
        .rev()
        .find(|o| o.guidance.unwrap().cross_track_error.abs() >= band)
        .map(|o| o.t)
}

#[test]
fn los_on_the_x_axis_closes_a_1_m_offset_to_2_cm_and_stays() {
    // Measured: |e| last ≥ 2 cm at 34.9 s from heading 0 and 43.0 s from
    // heading 90° (last ≥ 5 cm at 28.2 s and 35.1 s; the specification: within
    // 5 cm in about 28 s).
    for heading in ["0", "90"] {
        let h = format!("initial.heading_deg={heading}");
        let s = scenario(&[
            "guidance.kind=\"path\"",
            "guidance.waypoints=[[0,0],[100,0]]",
            "initial.py=1",
            &h,
            "simulation.duration=100",
            "simulation.output_interval=0.05",
        ]);
        let samples = run(&s);
        let delta = 2.0 * 5.0 * 0.14;
        for o in &samples {
            let g = o.guidance.unwrap();
            // The book's LOS law on the x axis, from the sample's own state.
            assert_eq!(g.cross_track_error, o.py);
            assert!((g.heading_ref + (o.py / delta).atan()).abs() < 1e-15);
            let phi0 = wrap(o.heading - g.heading_ref).clamp(-PI / 6.0, PI / 6.0);
            assert!((g.offset - phi0).abs() < 1e-12, "t = {}", o.t);
            assert_eq!(g.segment, 0);
        }
        let settled = last_outside(&samples, 0.02).expect("starts 1 m off");
        assert!(
            settled < 50.0,
            "heading {heading}: |e| ≥ 2 cm until {settled} s"
        );
        assert!(samples.last().unwrap().px > 8.0, "it went along the path");
    }
}

/// The square course used below: three corners, start at its first point.
const SQUARE: [[f64; 2]; 5] = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]];

fn square(extra: &[&str]) -> Scenario {
    let mut o = vec![
        "guidance.kind=\"path\"",
        "guidance.waypoints=[[0,0],[2,0],[2,2],[0,2],[0,0]]",
    ];
    o.extend_from_slice(extra);
    scenario(&o)
}

#[test]
fn each_switch_is_located_where_s_reaches_the_segment_length() {
    let s = square(&["simulation.duration=70"]);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let layout = sim.model().layout();
    let mut events = 0;
    while sim.time() < 70.0 {
        let before = sim.model().guidance_segment().unwrap();
        sim.step().unwrap();
        if sim.stats().events > events {
            events = sim.stats().events;
            let y = sim.state();
            let (sk, _, len) = along_cross(
                SQUARE[before],
                SQUARE[before + 1],
                y[layout.px()],
                y[layout.py()],
            );
            assert!(
                (sk - len).abs() < 1e-9,
                "switch {events} off the segment end by {} m",
                sk - len
            );
            assert_eq!(sim.model().guidance_segment(), Some(before + 1));
        }
    }
    assert_eq!(events, 3, "three corners");
}

#[test]
fn samples_before_a_switch_see_the_old_segment_and_after_it_the_new() {
    let s = square(&["simulation.duration=70", "simulation.output_interval=0.01"]);
    // The switch times, stepping.
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let mut switches = Vec::new();
    while sim.time() < 70.0 {
        let events = sim.stats().events;
        sim.step().unwrap();
        if sim.stats().events > events {
            switches.push(sim.time());
        }
    }
    assert_eq!(switches.len(), 3);
    for o in run(&s) {
        let g = o.guidance.unwrap();
        let expected = switches.iter().filter(|&&t| t <= o.t).count();
        assert_eq!(g.segment, expected, "t = {}", o.t);
        // e and θ̄_ref on that segment, from the sample's own state.
        let (_, e, _) = along_cross(SQUARE[expected], SQUARE[expected + 1], o.px, o.py);
        assert!((g.cross_track_error - e).abs() < 1e-12, "t = {}", o.t);
        let psi = (SQUARE[expected + 1][1] - SQUARE[expected][1])
            .atan2(SQUARE[expected + 1][0] - SQUARE[expected][0]);
        assert!((g.heading_ref - (psi - (e / 1.4).atan())).abs() < 1e-12);
    }
}

/// The final state of a run of `s` to its end.
fn final_state(s: &Scenario) -> Vec<f64> {
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    sim.advance_to(s.simulation.duration).unwrap();
    sim.state().to_vec()
}

#[test]
fn the_trajectory_does_not_depend_on_the_output_grid_or_the_step_limit() {
    // Three located switches in 40 s of a tighter course; a switch taken
    // at a step's end instead of the located time would move with the
    // step sizes, which max_step changes (by up to a step, ~3e-4 s, i.e.
    // ~3e-5 m of travel at 0.12 m/s; measured differences: ~3e-11).
    let base = [
        "guidance.kind=\"path\"",
        "guidance.waypoints=[[0,0],[1,0],[1,1],[0,1],[0,0]]",
        "solver.rtol=1e-10",
        "solver.atol=1e-12",
        "simulation.duration=40",
    ];
    let with = |extra: &[&str]| {
        let mut o = base.to_vec();
        o.extend_from_slice(extra);
        scenario(&o)
    };
    let reference = final_state(&with(&[]));
    let mut sim = Simulation::from_scenario(&with(&[]).to_valid("test").unwrap()).unwrap();
    sim.advance_to(40.0).unwrap();
    // The step limits below bind: the natural steps are longer.
    let mean_step = 40.0 / sim.stats().accepted_steps as f64;
    assert!(mean_step > 4e-4, "mean step {mean_step} s");
    assert_eq!(sim.stats().events, 3, "three switches in the window");
    for extra in [
        &["solver.max_step=1.7e-4"][..],
        &["solver.max_step=3.1e-4"][..],
    ] {
        let other = final_state(&with(extra));
        let diff = reference
            .iter()
            .zip(&other)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-8, "{extra:?}: differs by {diff}");
    }
    // The run with samples ends where stepping ends.
    let s = with(&["simulation.output_interval=0.37"]);
    let samples = run(&s);
    let last = samples.last().unwrap();
    let l = sim.model().layout();
    assert!((last.px - reference[l.px()]).abs() < 1e-8);
    assert!((last.py - reference[l.py()]).abs() < 1e-8);
}

#[test]
fn heading_control_holds_the_reference_within_8_degrees() {
    // Measured: 90° is reached in about 7 s, then θ̄ oscillates by about
    // ±7° at the gait frequency (the specification: ±7°, about 8 s).
    let s = scenario(&[
        "guidance.kind=\"heading\"",
        "guidance.heading_deg=90",
        "simulation.duration=60",
        "simulation.output_interval=0.05",
    ]);
    let samples = run(&s);
    for o in samples.iter().filter(|o| o.t >= 15.0) {
        let err = wrap(o.heading - PI / 2.0).to_degrees();
        assert!(err.abs() < 8.0, "t = {}: {err}°", o.t);
    }
    let last = samples.last().unwrap();
    assert!(last.py > 5.0 && last.px.abs() < 1.0, "it went north");
}

#[test]
fn a_reference_behind_the_snake_turns_it_around() {
    let s = scenario(&[
        "guidance.kind=\"heading\"",
        "guidance.heading_deg=180",
        "simulation.duration=60",
        "simulation.output_interval=0.05",
    ]);
    let samples = run(&s);
    for o in samples.iter().filter(|o| o.t >= 20.0) {
        let err = wrap(o.heading - PI).to_degrees();
        assert!(err.abs() < 8.0, "t = {}: {err}°", o.t);
    }
    let at20 = samples.iter().find(|o| o.t >= 20.0).unwrap();
    let last = samples.last().unwrap();
    assert!(last.px < at20.px - 4.0, "it went back along −x");
}

#[test]
fn zero_heading_gain_is_the_unguided_run_bit_for_bit() {
    let plain = run(&scenario(&["simulation.duration=10"]));
    for kind in ["heading", "path"] {
        let k = format!("guidance.kind=\"{kind}\"");
        let guided = run(&scenario(&[
            &k,
            "guidance.heading_deg=73",
            "guidance.waypoints=[[0,1],[0,5]]",
            "guidance.heading_gain=0",
            "simulation.duration=10",
        ]));
        assert_eq!(plain.len(), guided.len());
        for (a, b) in plain.iter().zip(&guided) {
            assert_eq!(b.guidance.unwrap().offset, 0.0);
            let mut b = b.clone();
            b.guidance = None;
            b.guidance_path = false;
            assert_eq!(*a, b, "{kind}: t = {}", a.t);
        }
    }
}

#[test]
fn stop_at_end_ends_the_run_at_the_end_of_the_last_segment() {
    let s = scenario(&[
        "guidance.kind=\"path\"",
        "guidance.waypoints=[[0,0],[1,0],[1,1]]",
        "guidance.stop_at_end=true",
        "simulation.duration=60",
        "simulation.output_interval=0.1",
    ]);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let window = MetricsWindow {
        start: 1.0,
        end: 60.0,
        periods: 0,
    };
    let mut samples = Vec::new();
    let report = sim
        .run(&s.output_times(), Some(window), &mut samples)
        .unwrap();
    let t_stop = report.stopped_at.expect("the course ends before 60 s");
    assert!(t_stop < 60.0);
    let last = samples.last().unwrap();
    assert_eq!(last.t, t_stop);
    let (sk, _, len) = along_cross([1.0, 0.0], [1.0, 1.0], last.px, last.py);
    assert!(
        (sk - len).abs() < 1e-9,
        "stopped {} m off the end",
        sk - len
    );
    assert_eq!(last.guidance.unwrap().segment, 1);
    assert!(samples.iter().rev().skip(1).all(|o| o.t < t_stop));
    let m = report.metrics.unwrap();
    assert_eq!(
        m.cross_track_error_final,
        Some(last.guidance.unwrap().cross_track_error)
    );
    // Without stop_at_end the last segment extends beyond its end.
    let open = s
        .with_override_str("guidance.stop_at_end=false", "test")
        .unwrap();
    let mut sim = Simulation::from_scenario(&open.to_valid("test").unwrap()).unwrap();
    let report = sim
        .run(&open.output_times(), None, &mut Vec::new())
        .unwrap();
    assert_eq!(report.stopped_at, None);
}

#[test]
fn cross_track_metrics_agree_with_the_samples() {
    let s = square(&["simulation.duration=60", "simulation.output_interval=0.005"]);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let window = s.metrics_window().unwrap();
    let mut samples = Vec::new();
    let report = sim
        .run(&s.output_times(), Some(window), &mut samples)
        .unwrap();
    let m = report.metrics.unwrap();
    // Trapezoidal rule on the fine grid over the window.
    let inside: Vec<&Observation> = samples
        .iter()
        .filter(|o| o.t >= window.start - 1e-9)
        .collect();
    let mut integral = 0.0;
    for w in inside.windows(2) {
        let (ea, eb) = (
            w[0].guidance.unwrap().cross_track_error,
            w[1].guidance.unwrap().cross_track_error,
        );
        integral += 0.5 * (w[1].t - w[0].t) * (ea * ea + eb * eb);
    }
    let rms = (integral / (window.end - window.start)).sqrt();
    let got = m.cross_track_error_rms.unwrap();
    assert!((got - rms).abs() < 1e-3 * rms, "{got} vs {rms}");
    assert_eq!(
        m.cross_track_error_final,
        Some(samples.last().unwrap().guidance.unwrap().cross_track_error)
    );
    // None without path following.
    let plain = scenario(&["simulation.duration=10"]);
    let mut sim = Simulation::from_scenario(&plain.to_valid("test").unwrap()).unwrap();
    let r = sim
        .run(
            &plain.output_times(),
            Some(plain.metrics_window().unwrap()),
            &mut Vec::new(),
        )
        .unwrap();
    assert_eq!(r.metrics.unwrap().cross_track_error_rms, None);
}

#[test]
fn the_los_course_config_is_completed() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/los_course.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let s = Scenario::from_toml_str(&text, path).unwrap();
    assert!(s.guidance.waypoints.len() >= 5, "at least three corners");
    assert!(s.guidance.stop_at_end);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let report = sim.run(&s.output_times(), None, &mut Vec::new()).unwrap();
    assert!(report.stopped_at.is_some(), "the course is completed");
    assert_eq!(
        sim.model().guidance_segment(),
        Some(s.guidance.waypoints.len() - 2)
    );
}

mod no_alloc {
    //! No allocation in a right-hand side or a step with guidance on,
    //! switches included (the per-thread counting allocator of
    //! tests/common/alloc.rs).

    use snake_core::integrate::OdeSystem;
    use snake_core::Simulation;
    use snake_scenario::FromScenario;

    #[global_allocator]
    static GLOBAL: super::common::alloc::Counting = super::common::alloc::Counting;

    use super::common::alloc::allocations_in;

    #[test]
    fn guided_right_hand_sides_and_steps_do_not_allocate() {
        let (count, v) = allocations_in(|| std::hint::black_box(Vec::<f64>::with_capacity(1)));
        assert_eq!(count, 1, "the counter counts");
        drop(v);
        for kind in ["heading", "path"] {
            let k = format!("guidance.kind=\"{kind}\"");
            let s = super::square(&[&k, "guidance.heading_deg=45"]);
            let mut model = s.to_valid("test").unwrap().build_model();
            let y = s.initial_state(&model);
            let mut dydt = vec![0.0; y.len()];
            let mut g = vec![0.0; model.event_count()];
            let (count, _) = allocations_in(|| {
                model.rhs(0.3, &y, &mut dydt);
                model.event_values(0.3, &y, &mut g);
            });
            assert_eq!(count, 0, "{kind}: right-hand side");
            let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
            sim.step().unwrap();
            let (count, _) = allocations_in(|| {
                while sim.time() < 40.0 {
                    sim.step().unwrap();
                }
            });
            assert_eq!(count, 0, "{kind}: steps");
            if kind == "path" {
                assert!(sim.stats().events >= 2, "switches were stepped over");
            }
        }
    }
}

#[test]
fn a_running_simulation_takes_up_guidance_from_a_changed_scenario() {
    let plain = scenario(&["simulation.duration=30"]);
    let mut sim = Simulation::from_scenario(&plain.to_valid("test").unwrap()).unwrap();
    sim.advance_to(5.0).unwrap();
    assert!(sim.model().guidance().is_none());
    let guided = plain
        .with_override_str("guidance.kind=\"heading\"", "test")
        .unwrap()
        .with_override_str("guidance.heading_deg=90", "test")
        .unwrap();
    assert!(sim
        .apply_scenario(&guided.to_valid("test").unwrap())
        .unwrap());
    assert!(sim.model().guidance().is_some() && sim.model().depends_on_position());
    sim.advance_to(30.0).unwrap();
    // The same run as one guided from t = 5 on: it turned north.
    let heading = sim.model().heading(sim.state());
    assert!(
        wrap(heading - PI / 2.0).abs() < 8f64.to_radians(),
        "{heading}"
    );
    // An unchanged path keeps its active segment.
    let course = square(&["simulation.duration=40"]);
    let mut sim = Simulation::from_scenario(&course.to_valid("test").unwrap()).unwrap();
    sim.advance_to(25.0).unwrap();
    let k = sim.model().guidance_segment().unwrap();
    assert!(k >= 1, "a corner was passed");
    assert!(sim
        .apply_scenario(&course.to_valid("test").unwrap())
        .unwrap());
    assert_eq!(sim.model().guidance_segment(), Some(k));
}

#[test]
fn guided_rows_have_their_columns_and_unguided_tables_are_unchanged() {
    use snake_io::record::{column_names, column_names_with, CsvWriter, GuidanceColumns};
    assert_eq!(column_names_with(5, GuidanceColumns::None), column_names(5));
    for (kind, extra) in [
        ("heading", &["phi0", "heading_ref"][..]),
        (
            "path",
            &["phi0", "heading_ref", "cross_track_error", "segment"][..],
        ),
    ] {
        let k = format!("guidance.kind=\"{kind}\"");
        let s = square(&[&k, "simulation.duration=2", "simulation.output_interval=1"]);
        let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        let columns = GuidanceColumns::of(sim.model());
        assert_eq!(columns, s.guidance_columns());
        let samples = run(&s);
        let mut csv = CsvWriter::with_guidance(Vec::new(), 5, columns).unwrap();
        for o in &samples {
            csv.write(o).unwrap();
        }
        let text = String::from_utf8(csv.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let power = header.iter().position(|&c| c == "power").unwrap();
        assert_eq!(&header[power + 1..], extra, "{kind}");
        let last: Vec<f64> = lines
            .last()
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(last.len(), header.len());
        let g = samples.last().unwrap().guidance.unwrap();
        assert_eq!(last[power + 1], g.offset);
        assert_eq!(last[power + 2], g.heading_ref);
        // A guided row in a table without the guidance columns is an
        // error, not a panic or a silently wider row.
        let mut plain = CsvWriter::new(Vec::new(), 5).unwrap();
        assert!(plain.write(samples.last().unwrap()).is_err());
        let mut unguided = samples.last().unwrap().clone();
        unguided.guidance = None;
        let mut wide = CsvWriter::with_guidance(Vec::new(), 5, columns).unwrap();
        assert!(wide.write(&unguided).is_err(), "a short row");
        sim.advance_to(1.0).unwrap();
    }
}

#[test]
fn the_stiff_integrator_follows_the_same_path() {
    // Two methods, each locating the switches on its own continuous
    // extension, agree. (The guidance makes the right-hand side depend on
    // (px, py), so the model says so and Rosenbrock keeps those Jacobian
    // columns; the comparison alone would not notice them dropped: the
    // error control absorbs it.)
    let s = square(&[
        "solver.rtol=1e-9",
        "solver.atol=1e-11",
        "simulation.duration=25",
    ]);
    let model = s.to_valid("test").unwrap().build_model();
    assert!(model.depends_on_position());
    let y0 = s.initial_state(&model);
    let mut explicit = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    explicit.advance_to(25.0).unwrap();
    let mut stiff =
        Simulation::with_method(model, 0.0, &y0, s.solver_options(), Method::Rodas5p).unwrap();
    stiff.advance_to(25.0).unwrap();
    assert_eq!(stiff.stats().events, explicit.stats().events);
    assert!(explicit.stats().events >= 1);
    let l = stiff.model().layout();
    for i in [l.px(), l.py()] {
        let d = (stiff.state()[i] - explicit.state()[i]).abs();
        assert!(d < 1e-6, "component {i} differs by {d}");
    }
}
