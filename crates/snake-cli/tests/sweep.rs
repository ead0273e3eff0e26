//! `snake-cli sweep`: summary rows equal single runs, the physics a sweep
//! must show, grids, failures and bad sweep files.

mod common;

use common::{run_in as snake, scratch as temp_dir, stderr};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use snake_core::{MetricsWindow, Simulation};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// A short base scenario (the paper's, 10 s at 0.05 s output).
fn write_base(dir: &Path) -> PathBuf {
    let path = dir.join("base.toml");
    fs::write(
        &path,
        "[simulation]\nduration = 10.0\noutput_interval = 0.05\n",
    )
    .unwrap();
    path
}

fn cell<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    &row[i]
}

fn num(header: &[String], row: &[String], name: &str) -> f64 {
    cell(header, row, name)
        .parse()
        .unwrap_or_else(|_| panic!("{name} = {:?} is not a number", cell(header, row, name)))
}

/// Runs a sweep file written in `dir`; returns the process output and the
/// summary path.
fn sweep(dir: &Path, text: &str, extra: &[&str]) -> (Output, PathBuf) {
    write_base(dir);
    fs::write(dir.join("sweep.toml"), text).unwrap();
    let summary = dir.join("summary.csv");
    let mut args = vec!["sweep", "sweep.toml", "-o", "summary.csv"];
    args.extend_from_slice(extra);
    (snake(&args, dir), summary)
}

#[test]
fn sweep_row_equals_a_single_run_of_the_same_case() {
    let dir = temp_dir("equal");
    let text = "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2, 5]\n";
    let (out, summary) = sweep(&dir, text, &["--keep", "kept"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&summary);
    assert_eq!(rows.len(), 2);

    // The same case through `snake-cli run`: the trajectory is byte for byte
    // the kept one.
    let run = snake(
        &[
            "run",
            "base.toml",
            "--set",
            "friction.cn=5",
            "-o",
            "run.csv",
        ],
        &dir,
    );
    assert!(run.status.success(), "{}", stderr(&run));
    let kept = fs::read(dir.join("kept").join("case_001_cn=5.0.csv")).unwrap();
    assert_eq!(kept, fs::read(dir.join("run.csv")).unwrap());

    // Every metric equals the library's for that scenario, exactly.
    let scenario = Scenario::from_file(&dir.join("base.toml"))
        .unwrap()
        .with_override_str("friction.cn=5", "test")
        .unwrap();
    let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    let window = MetricsWindow::last_periods(0.0, 10.0, sim.model().gait().period(), None);
    let mut samples = Vec::new();
    let report = sim
        .run(&scenario.output_times(), Some(window), &mut samples)
        .unwrap();
    let m = report.metrics.unwrap();
    let row = &rows[1];
    assert_eq!(cell(&header, row, "friction.cn"), "5.0");
    assert_eq!(cell(&header, row, "status"), "ok");
    assert_eq!(
        num(&header, row, "mean_forward_velocity"),
        m.mean_forward_velocity
    );
    assert_eq!(num(&header, row, "distance"), m.distance);
    assert_eq!(num(&header, row, "displacement_x"), m.displacement_x);
    assert_eq!(num(&header, row, "final_heading"), m.final_heading);
    assert_eq!(num(&header, row, "max_abs_py"), m.max_abs_py);
    for (j, e) in m.rms_tracking_error.iter().enumerate() {
        assert_eq!(
            num(&header, row, &format!("rms_tracking_error_{}", j + 1)),
            *e
        );
    }
    assert_eq!(num(&header, row, "window_start"), m.window.start);
    assert_eq!(num(&header, row, "window_periods"), m.window.periods as f64);
    assert_eq!(
        num(&header, row, "accepted_steps"),
        report.stats.accepted_steps as f64
    );
    assert_eq!(
        num(&header, row, "rhs_evaluations"),
        report.stats.rhs_evaluations as f64
    );
    // And px(T) in the run's last CSV row is the displacement.
    let last = samples.last().unwrap();
    assert_eq!(last.px, m.displacement_x);
}

#[test]
fn isotropic_friction_gives_zero_velocity() {
    let dir = temp_dir("isotropic");
    let text = "base = \"base.toml\"\n[set]\nfriction.ct = 1.0\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1.0]\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&summary);
    let v = num(&header, &rows[0], "mean_forward_velocity");
    let d = num(&header, &rows[0], "distance");
    assert!(v.abs() < 1e-12, "cn = ct gave v = {v} m/s");
    assert!(d < 1e-12, "cn = ct moved the CM by {d} m");
}

#[test]
fn velocity_rises_with_the_friction_anisotropy() {
    let dir = temp_dir("anisotropy");
    let text = "base = \"base.toml\"\n[set]\nfriction.ct = 1.0\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1, 2, 4, 8, 16]\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&summary);
    let v: Vec<f64> = rows
        .iter()
        .map(|r| num(&header, r, "mean_forward_velocity"))
        .collect();
    assert!(v[0].abs() < 1e-12, "{v:?}");
    for w in v.windows(2) {
        assert!(
            w[1] > w[0] + 1e-3,
            "velocity does not rise with cn − ct: {v:?}"
        );
    }
}

#[test]
fn a_grid_has_rows_times_columns_cases_in_row_major_order() {
    let dir = temp_dir("grid");
    let text = "base = \"base.toml\"\n\
        [[parameter]]\nkey = \"friction.cn\"\nvalues = [2, 3, 4]\n\
        [[parameter]]\nkey = \"robot.links\"\nstart = 4\nstop = 6\ncount = 2\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&summary);
    assert_eq!(rows.len(), 3 * 2);
    assert_eq!(
        &header[..4],
        ["case", "friction.cn", "robot.links", "status"]
    );
    let pairs: Vec<(String, String)> = rows.iter().map(|r| (r[1].clone(), r[2].clone())).collect();
    let expected: Vec<(String, String)> = ["2.0", "3.0", "4.0"]
        .iter()
        .flat_map(|cn| {
            ["4", "6"]
                .iter()
                .map(move |n| (cn.to_string(), n.to_string()))
        })
        .collect();
    assert_eq!(pairs, expected);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i.to_string());
        assert_eq!(cell(&header, r, "status"), "ok");
    }
    // 6 links have 5 joints; the 4-link rows leave joint 4 and 5 empty.
    assert_eq!(cell(&header, &rows[0], "rms_tracking_error_4"), "");
    assert_ne!(cell(&header, &rows[1], "rms_tracking_error_5"), "");
}

#[test]
fn a_failing_case_does_not_stop_the_others_and_sets_the_exit_code() {
    let dir = temp_dir("failing");
    let text = "base = \"base.toml\"\n[[parameter]]\nkey = \"solver.max_steps\"\nvalues = [5, 5000000, 7]\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("2 of 3 cases failed"),
        "{}",
        stderr(&out)
    );
    let (header, rows) = common::read_csv(&summary);
    assert_eq!(rows.len(), 3);
    assert_eq!(cell(&header, &rows[0], "status"), "failed");
    assert!(cell(&header, &rows[0], "message").contains("step budget"));
    assert_eq!(cell(&header, &rows[0], "mean_forward_velocity"), "");
    assert_eq!(cell(&header, &rows[1], "status"), "ok");
    assert!(num(&header, &rows[1], "mean_forward_velocity") > 0.05);
    assert_eq!(cell(&header, &rows[1], "message"), "");
    assert_eq!(cell(&header, &rows[2], "status"), "failed");
}

#[test]
fn one_and_two_threads_give_the_same_summary() {
    let dir = temp_dir("threads");
    let text = "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nstart = 1\nstop = 9\ncount = 5\n";
    write_base(&dir);
    fs::write(dir.join("sweep.toml"), text).unwrap();
    let a = snake(
        &["sweep", "sweep.toml", "-o", "a.csv", "--threads", "1"],
        &dir,
    );
    let b = snake(
        &["sweep", "sweep.toml", "-o", "b.csv", "--threads", "2"],
        &dir,
    );
    assert!(a.status.success() && b.status.success());
    assert_eq!(
        fs::read(dir.join("a.csv")).unwrap(),
        fs::read(dir.join("b.csv")).unwrap()
    );
    // Without a terminal, progress is plain lines.
    assert!(stderr(&b).contains("[5/5]"), "{}", stderr(&b));
}

#[test]
fn spaced_values_are_exact_and_typed_as_the_key() {
    let dir = temp_dir("spacing");
    let text = "base = \"base.toml\"\n[set]\nsimulation.duration = 1.0\n\
        [[parameter]]\nkey = \"friction.cn\"\nstart = 1\nstop = 20\ncount = 20\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (_, rows) = common::read_csv(&summary);
    let values: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    let expected: Vec<String> = (1..=20).map(|i| format!("{i}.0")).collect();
    assert_eq!(values, expected);

    let text = "base = \"base.toml\"\n[set]\nsimulation.duration = 1.0\n\
        [[parameter]]\nkey = \"solver.rtol\"\nstart = 1e-6\nstop = 1e-3\ncount = 4\nspacing = \"log\"\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (_, rows) = common::read_csv(&summary);
    let values: Vec<f64> = rows.iter().map(|r| r[1].parse().unwrap()).collect();
    assert_eq!(values[0], 1e-6);
    assert_eq!(values[3], 1e-3);
    assert!((values[1] / 1e-5 - 1.0).abs() < 1e-12 && (values[2] / 1e-4 - 1.0).abs() < 1e-12);
}

#[test]
fn periods_sets_the_metrics_window() {
    let dir = temp_dir("periods");
    let text = "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [3]\n[metrics]\nperiods = 2\n";
    let (out, summary) = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&summary);
    assert_eq!(cell(&header, &rows[0], "window_periods"), "2");
    let period = 2.0 * std::f64::consts::PI / 3.0;
    assert!((num(&header, &rows[0], "window_start") - (10.0 - 2.0 * period)).abs() < 1e-12);
    // The command line overrides the file.
    let (out, summary) = sweep(&dir, text, &["--periods", "1"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&summary);
    assert_eq!(cell(&header, &rows[0], "window_periods"), "1");
}

/// Bad sweep files exit 2 with a message naming the file and the problem,
/// never a panic, and write no summary.
#[test]
fn bad_sweep_files_exit_2_with_a_clear_message() {
    let dir = temp_dir("bad");
    let cases: &[(&str, &[&str])] = &[
        ("base = \"base.toml\"\nbogus = 1\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\n", &["bogus"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalue = [1]\n", &["value"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cnn\"\nvalues = [1]\n", &["friction.cnn", "friction.cn"]),
        ("base = \"base.toml\"\n[set]\nfriction.tc = 1\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\n", &["friction.tc"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2, -1]\n", &["case 1", "friction.cn", "-1"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"robot.links\"\nvalues = [2.5]\n", &["robot.links must be an integer, not 2.5"]),
        ("base = \"missing.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\n", &["missing.toml"]),
        ("base = \"base.toml\"\n", &["parameter"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = []\n", &["empty"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nstart = 1\nstop = 2\n", &["count"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nstart = 0\nstop = 2\ncount = 3\nspacing = \"log\"\n", &["log"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\nstart = 1\n", &["not both"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2]\n", &["twice"]),
        ("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\n[metrics]\nperiods = 0\n", &["metrics.periods"]),
        ("base = \"base.toml\"\n[[parameter]\n", &["line"]),
    ];
    for (text, expected) in cases {
        let (out, summary) = sweep(&dir, text, &[]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{text}\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("sweep.toml"),
            "message does not name the file:\n{err}"
        );
        for e in *expected {
            assert!(
                err.contains(e),
                "message for\n{text}\ndoes not contain `{e}`:\n{err}"
            );
        }
        assert!(!summary.exists(), "a bad sweep file wrote a summary");
    }
    let out = snake(&["sweep", "nonexistent.toml"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("nonexistent.toml"));
}
