//! The researcher's workflow in sweep files: `[set]` applied as a whole
//! (like `--set`), and MATLAB-style `start`/`stop`/`step` ranges.

use std::fs;
use std::path::{Path, PathBuf};

use snake_study::Sweep;

fn scratch(name: &str, base: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "snake-study-workflow-{}-{name}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("base.toml"), base).unwrap();
    dir
}

fn parse(dir: &Path, text: &str) -> Result<Sweep, snake_study::Error> {
    Sweep::from_toml_str(text, "sweep.toml", dir, None)
}

const PARAM: &str = "[[parameter]]\nkey = \"friction.cn\"\nvalues = [1.0, 2.0]\n";

/// A long duration needs a coarser output interval: given together in
/// `[set]`, in either order, they are one valid change (each alone is not).
#[test]
fn set_is_applied_whole_then_validated() {
    let dir = scratch(
        "set-duration",
        "[simulation]\nduration = 10.0\noutput_interval = 0.01\n",
    );
    for set in [
        "simulation.duration = 200000.0\nsimulation.output_interval = 100.0\n",
        "simulation.output_interval = 100.0\nsimulation.duration = 200000.0\n",
        "[set.simulation]\nduration = 200000.0\noutput_interval = 100.0\n",
    ] {
        let text = if set.starts_with("[set.") {
            format!("base = \"base.toml\"\n{set}{PARAM}")
        } else {
            format!("base = \"base.toml\"\n[set]\n{set}{PARAM}")
        };
        let sweep = parse(&dir, &text).unwrap_or_else(|e| panic!("{text}\n→ {e}"));
        assert_eq!(sweep.base.simulation.duration, 200000.0);
        assert_eq!(sweep.base.simulation.output_interval, 100.0);
        for case in &sweep.cases {
            assert_eq!(case.scenario.simulation.duration, 200000.0);
        }
    }
    // Alone, the interval is still refused (longer than the base's 10 s),
    // so the test above is not passing by a missing check. (The duration
    // alone is valid: 2·10⁷ samples at 0.01 s are too many to write, but a
    // summary-only sweep writes none; `--keep` refuses it.)
    let e = parse(
        &dir,
        &format!("base = \"base.toml\"\n[set]\nsimulation.output_interval = 100.0\n{PARAM}"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("simulation.duration = 10"), "{e}");
    let alone = parse(
        &dir,
        &format!("base = \"base.toml\"\n[set]\nsimulation.duration = 200000.0\n{PARAM}"),
    )
    .unwrap();
    let e = alone.check_keep().unwrap_err().to_string();
    assert!(e.contains("samples") && e.contains("--keep"), "{e}");
}

/// 1,500 links need banded dynamics: with the base file saying "reduced",
/// `[set]` may change both.
#[test]
fn set_links_with_dynamics() {
    let dir = scratch(
        "set-links",
        "[simulation]\nduration = 0.1\noutput_interval = 0.05\n[solver]\ndynamics = \"reduced\"\n",
    );
    let text = format!(
        "base = \"base.toml\"\n[set]\nrobot.links = 1500\nsolver.dynamics = \"banded\"\n{PARAM}"
    );
    let sweep = parse(&dir, &text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sweep.base.robot.links, 1500);
    let e = parse(
        &dir,
        &format!("base = \"base.toml\"\n[set]\nrobot.links = 1500\n{PARAM}"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("banded"), "{e}");
}

/// Swept keys are applied to a case together too (a zip of links and
/// dynamics).
#[test]
fn case_values_are_applied_whole() {
    let dir = scratch(
        "zip-links",
        "[simulation]\nduration = 0.1\noutput_interval = 0.05\n[solver]\ndynamics = \"reduced\"\n",
    );
    let text = "base = \"base.toml\"\ndesign = \"zip\"\n\
        [[parameter]]\nkey = \"robot.links\"\nvalues = [10, 1500]\n\
        [[parameter]]\nkey = \"solver.dynamics\"\nvalues = [\"reduced\", \"banded\"]\n";
    let sweep = parse(&dir, text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sweep.cases[1].scenario.robot.links, 1500);
}

fn values(sweep: &Sweep) -> Vec<f64> {
    sweep.parameters[0]
        .values
        .iter()
        .map(|v| match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => panic!("{other}"),
        })
        .collect()
}

/// `start`/`stop`/`step` as MATLAB's `start:step:stop`; `count` gives the
/// same values when it is the number of steps plus one.
#[test]
fn start_stop_step_ranges() {
    let dir = scratch(
        "step",
        "[simulation]\nduration = 1.0\noutput_interval = 0.05\n",
    );
    let p = |body: &str| {
        parse(
            &dir,
            &format!("base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\n{body}"),
        )
    };
    let by_step = p("start = 2\nstop = 20\nstep = 2\n").unwrap();
    let by_count = p("start = 2\nstop = 20\ncount = 10\n").unwrap();
    assert_eq!(values(&by_step), values(&by_count));
    assert_eq!(
        values(&by_step),
        (1..=10).map(|i| 2.0 * i as f64).collect::<Vec<_>>()
    );
    // Counting down, and a stop that is not on the grid (1:2:8 → 1 3 5 7).
    assert_eq!(
        values(&p("start = 20\nstop = 5\nstep = -5\n").unwrap()),
        vec![20.0, 15.0, 10.0, 5.0]
    );
    assert_eq!(
        values(&p("start = 1\nstop = 8\nstep = 2\n").unwrap()),
        vec![1.0, 3.0, 5.0, 7.0]
    );
    // Integer keys take integral steps.
    let links = parse(
        &dir,
        "base = \"base.toml\"\n[[parameter]]\nkey = \"robot.links\"\nstart = 4\nstop = 12\nstep = 4\n",
    )
    .unwrap();
    assert_eq!(links.cases.len(), 3);
    assert_eq!(links.cases[2].scenario.robot.links, 12);

    for (body, needle) in [
        ("start = 1\nstop = 5\nstep = 0\n", "must not be 0"),
        ("start = 1\nstop = 5\nstep = -1\n", "must be positive"),
        ("start = 5\nstop = 1\nstep = 1\n", "must be negative"),
        ("start = 0\nstop = 1e6\nstep = 1e-3\n", "at most"),
        ("start = 1\nstop = 5\nstep = 1\ncount = 5\n", "not both"),
        (
            "start = 1\nstop = 5\nstep = 1\nspacing = \"log\"\n",
            "log spacing takes `count`",
        ),
        ("start = 1\nstop = 5\n", "`step`"),
    ] {
        let e = p(body).unwrap_err().to_string();
        assert!(e.contains(needle), "{body}: {e}");
        assert!(e.contains("friction.cn"), "{body}: {e}");
    }
}

/// The best case of each metric: highest speed, lowest tracking error,
/// failed and unparsable rows skipped, no "best" heading.
#[test]
fn best_case_of_each_metric() {
    use snake_study::{header_for, Summary};
    let header = header_for(&["friction.cn".to_string()], 0);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut rows = Vec::new();
    for (cn, status, v, err) in [
        ("1", "ok", "0.1", "0.02"),
        ("5", "ok", "0.3", "0.05"),
        ("20", "failed", "", ""),
        ("50", "ok", "0.2", "0.01"),
        ("80", "ok", "NaN", "NaN"),
    ] {
        let mut row = vec![String::new(); header.len()];
        row[0] = rows.len().to_string();
        row[1] = cn.to_string();
        row[col("status")] = status.to_string();
        row[col("mean_forward_velocity")] = v.to_string();
        row[col("rms_tracking_error_max")] = err.to_string();
        row[col("final_heading")] = "1.0".to_string();
        rows.push(row);
    }
    let table = Summary { header, rows };
    let v = table.best("mean_forward_velocity").unwrap();
    assert_eq!((v.row, v.value, v.unit), (1, 0.3, "m/s"));
    assert_eq!(v.at, "friction.cn = 5");
    let e = table.best("rms_tracking_error_max").unwrap();
    assert_eq!((e.row, e.value), (3, 0.01));
    assert!(table.best("final_heading").is_none());
    assert!(table.best("distance").is_none(), "no values, no best");
}
