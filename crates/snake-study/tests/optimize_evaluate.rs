//! `evaluate_points`: points run as sweep cases, results in input order,
//! independent of the thread count, keys checked before anything runs.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use snake_scenario::Scenario;
use snake_study::{
    evaluate_points, summary, thread_pool, Design, ErrorKind, PointKeys, PointStatus, Sweep,
    METRIC_COLUMNS,
};

/// The paper robot, run briefly (two gait periods of metrics).
fn short_paper() -> Scenario {
    Scenario::paper()
        .with_overrides_str(
            &[
                "simulation.duration=8",
                "simulation.output_interval=0.1",
                "metrics.periods=2",
            ],
            "test",
        )
        .unwrap()
}

fn keys(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn points_equal_the_rows_of_a_zip_sweep_over_the_same_values() {
    let base = short_paper();
    let k = keys(&["gait.amplitude_deg", "gait.phase_shift_deg"]);
    let points = [30.0, 60.0, 50.0, 35.5, 12.25, 90.0];
    let plan = PointKeys::new(&base, &k, "test").unwrap();
    let pool = thread_pool(Some(2)).unwrap();
    let results = evaluate_points(&pool, &plan, &points, &AtomicBool::new(false)).unwrap();
    assert_eq!(results.len(), 3);

    // The same values as a zip sweep: an independent path through the
    // sweep's own expansion and summary.
    let sweep = Sweep::from_parts(
        base,
        PathBuf::from("test.toml"),
        "test",
        vec![
            (k[0].clone(), vec![30.0.into(), 50.0.into(), 12.25.into()]),
            (k[1].clone(), vec![60.0.into(), 35.5.into(), 90.0.into()]),
        ],
        &[],
        Design::Zip,
        None,
    )
    .unwrap();
    let pool1 = thread_pool(Some(1)).unwrap();
    let rows = summary(
        &sweep,
        &snake_study::run_all(&pool1, &sweep, None, &AtomicBool::new(false), &|_| {}),
    );
    assert_eq!(plan.header(plan.base_joints()), rows.header);
    for (r, row) in results.iter().zip(&rows.rows) {
        assert_eq!(r.status, PointStatus::Ok, "{}", r.message);
        assert_eq!(&r.row, row);
        // The parsed metrics are the row's cells read back exactly.
        for (j, name) in METRIC_COLUMNS.iter().enumerate() {
            let col = rows.column(name).unwrap();
            match r.metrics[j] {
                Some(v) => assert_eq!(v, row[col].parse::<f64>().unwrap(), "{name}"),
                None => assert!(row[col].is_empty(), "{name}"),
            }
        }
        assert!(r.metric("mean_forward_velocity").unwrap() > 0.0);
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count_and_keep_input_order() {
    let base = short_paper();
    let plan = PointKeys::new(&base, &keys(&["gait.amplitude_deg"]), "test").unwrap();
    let points = [10.0, 40.0, 25.0, 70.0, 55.0];
    let stop = AtomicBool::new(false);
    let one = evaluate_points(&thread_pool(Some(1)).unwrap(), &plan, &points, &stop).unwrap();
    let two = evaluate_points(&thread_pool(Some(2)).unwrap(), &plan, &points, &stop).unwrap();
    assert_eq!(one, two);
    // Input order: reversing the points reverses the metrics.
    let reversed: Vec<f64> = points.iter().rev().cloned().collect();
    let rev = evaluate_points(&thread_pool(Some(2)).unwrap(), &plan, &reversed, &stop).unwrap();
    for (a, b) in one.iter().zip(rev.iter().rev()) {
        assert_eq!(a.metrics, b.metrics);
    }
    // Different amplitudes give different speeds (the points really differ).
    assert_ne!(one[0].metrics, one[1].metrics);
}

#[test]
fn an_invalid_point_fails_in_its_place_and_the_others_run() {
    let base = short_paper();
    let plan = PointKeys::new(&base, &keys(&["robot.mass", "robot.links"]), "test").unwrap();
    // Negative mass; fractional link count; NaN; then a valid point.
    let points = [-1.0, 5.0, 1.0, 5.5, f64::NAN, 5.0, 2.0, 6.0];
    let r = evaluate_points(
        &thread_pool(Some(2)).unwrap(),
        &plan,
        &points,
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(r.len(), 4);
    for (i, what) in [(0, "robot.mass"), (1, "whole numbers"), (2, "finite")] {
        assert_eq!(r[i].status, PointStatus::Failed);
        assert!(r[i].message.contains(what), "{}", r[i].message);
        assert!(r[i].metrics.iter().all(Option::is_none));
    }
    assert_eq!(r[3].status, PointStatus::Ok, "{}", r[3].message);
    // Six links: five per-joint columns, more than the base's four.
    let header = plan.header(5);
    assert_eq!(r[3].row.len(), header.len());
    assert!(header.contains(&"rms_tracking_error_5".to_string()));
}

#[test]
fn bad_keys_and_shapes_are_errors_before_anything_runs() {
    let base = short_paper();
    let cases: [(&[&str], &str); 4] = [
        (&["gait.amplitud_deg"], "gait.amplitude_deg"),
        (&["controller.kind"], "holds text"),
        (&["gait.amplitude_deg", "gait.amplitude_deg"], "twice"),
        (&[], "no keys"),
    ];
    for (names, expected) in cases {
        let e = PointKeys::new(&base, &keys(names), "evaluate_many").unwrap_err();
        assert_eq!(e.kind, ErrorKind::Input);
        assert!(e.message.contains(expected), "{}", e.message);
        assert!(e.message.starts_with("evaluate_many"), "{}", e.message);
    }
    let plan = PointKeys::new(&base, &keys(&["gait.amplitude_deg", "friction.cn"]), "x").unwrap();
    let e = evaluate_points(
        &thread_pool(Some(1)).unwrap(),
        &plan,
        &[1.0, 2.0, 3.0],
        &AtomicBool::new(false),
    )
    .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Input);
    assert!(e.message.contains("N × 2"), "{}", e.message);
}

#[test]
fn a_set_cancel_flag_fails_every_point_as_interrupted() {
    let plan = PointKeys::new(&short_paper(), &keys(&["friction.cn"]), "test").unwrap();
    let r = evaluate_points(
        &thread_pool(Some(1)).unwrap(),
        &plan,
        &[2.0, 3.0],
        &AtomicBool::new(true),
    )
    .unwrap();
    assert!(r
        .iter()
        .all(|p| p.status == PointStatus::Failed && p.message.contains("interrupted")));
}
