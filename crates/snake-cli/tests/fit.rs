//! `snake-cli fit` and `snake-cli plot fit` on the example
//! `examples/fit_friction` (data made by its script from ct = 0.35,
//! cn = 4.2 with noise and dropped samples): the truth within the reported
//! uncertainty, the fitted scenario runs, the figure is drawn; bad fit
//! files and data exit 2 naming the key or column, with nothing written.

mod common;

use common::{run_in as snake, scratch, stderr};
use std::fs;
use std::path::PathBuf;

/// A copy of the example in a fresh directory.
fn example(name: &str) -> PathBuf {
    let dir = scratch(name);
    let src = common::repo().join("examples/fit_friction");
    for f in ["robot.toml", "fit.toml", "measured.csv"] {
        fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    dir
}

/// The example's fit recovers the truth within 3 standard errors, writes
/// the leading columns the issue names and a correlation matrix with a
/// unit diagonal; the fitted scenario runs and holds the estimates; the
/// figure is a PNG.
#[test]
fn the_example_recovers_its_friction_within_the_reported_errors() {
    let dir = example("fit-example");
    let out = snake(
        &["fit", "fit.toml", "-o", "est.csv", "--best", "fitted.toml"],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = common::read_csv(&dir.join("est.csv"));
    assert_eq!(&header[..3], ["key", "estimate", "std_error"]);
    assert_eq!(rows.len(), 2);
    for (row, truth) in rows.iter().zip([0.35, 4.2]) {
        let est: f64 = row[1].parse().unwrap();
        let se: f64 = row[2].parse().unwrap();
        assert!(se > 0.0 && se < 0.05 * truth, "{row:?}");
        assert!((est - truth).abs() <= 3.0 * se, "{row:?}: truth {truth}");
        let lo: f64 = row[3].parse().unwrap();
        let hi: f64 = row[4].parse().unwrap();
        assert!(lo < est && est < hi);
    }
    let c = header.iter().position(|h| h == "corr_friction.ct").unwrap();
    assert_eq!(rows[0][c].parse::<f64>().unwrap(), 1.0);
    assert_eq!(rows[0][c + 1], rows[1][c]);
    let r: f64 = rows[0][c + 1].parse().unwrap();
    assert!(r.abs() < 1.0);
    let fitted = fs::read_to_string(dir.join("fitted.toml")).unwrap();
    assert!(fitted.contains(&format!("ct = {}", rows[0][1])), "{fitted}");
    let run = snake(&["run", "fitted.toml", "--summary-only"], &dir);
    assert!(run.status.success(), "{}", stderr(&run));

    let plot = snake(
        &["plot", "fit", "fit.toml", "est.csv", "-o", "fit.png"],
        &dir,
    );
    assert!(plot.status.success(), "{}", stderr(&plot));
    let png = fs::read(dir.join("fit.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(png.len() > 20_000);
}

/// Each bad fit file or data set: exit 2, the key or column named, no
/// estimates and no fitted scenario written.
#[test]
fn bad_fit_files_exit_2_naming_the_key_and_write_nothing() {
    let dir = example("fit-bad");
    let good = fs::read_to_string(dir.join("fit.toml")).unwrap();
    let data = fs::read_to_string(dir.join("measured.csv")).unwrap();
    let mut lines: Vec<&str> = data.lines().collect();
    lines.swap(30, 31);
    let shuffled = lines.join("\n");
    let cases: Vec<(&str, String, Option<String>, &str)> = vec![
        (
            "unknown column",
            good.replace("\"x_5\", \"y_5\"]", "\"x_5\", \"z_5\"]"),
            None,
            "`z_5`",
        ),
        (
            "column missing in the data",
            good.replace("\"x_5\", \"y_5\"]", "\"x_5\", \"y_5\", \"vt\"]"),
            None,
            "`vt`",
        ),
        (
            "no overlap in time",
            good.replace(
                "time_offset = 0.5",
                "time_offset = 0.5\ntime_span = [100.0, 200.0]",
            ),
            None,
            "overlaps",
        ),
        ("non-monotone time", good.clone(), Some(shuffled), "row 32"),
        (
            "bounds that exclude the start",
            good.replace("min = 0.3", "min = 3.5"),
            None,
            "friction.cn",
        ),
        (
            "not a scenario key",
            good.replace("key = \"friction.ct\"", "key = \"friction.cz\""),
            None,
            "friction.cz",
        ),
        (
            "a text key",
            good.replace("key = \"friction.ct\"", "key = \"friction.model\""),
            None,
            "friction.model",
        ),
        (
            "a bad unit",
            good.replace("theta_1 = \"deg\" }", "theta_1 = \"grad\" }"),
            None,
            "units.theta_1",
        ),
        (
            "a negative noise level",
            good.replace("px = 0.002,", "px = -0.002,"),
            None,
            "noise.px",
        ),
        (
            "an unknown top-level key",
            good.replace("title =", "colums = [\"px\"]\ntitle ="),
            None,
            "colums",
        ),
    ];
    for (what, fit, data_text, expect) in cases {
        fs::write(dir.join("bad.toml"), &fit).unwrap();
        fs::write(
            dir.join("measured.csv"),
            data_text.as_deref().unwrap_or(&data),
        )
        .unwrap();
        let out = snake(
            &["fit", "bad.toml", "-o", "est.csv", "--best", "best.toml"],
            &dir,
        );
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(expect), "{what}: expected {expect:?} in {err}");
        assert!(!dir.join("est.csv").exists(), "{what}: estimates written");
        assert!(!dir.join("best.toml").exists(), "{what}: best written");
    }
}

/// The estimates do not depend on the number of threads (the Jacobian's
/// columns are computed in parallel but assembled in order).
#[test]
fn the_estimates_do_not_depend_on_the_thread_count() {
    let dir = example("fit-threads");
    for n in ["1", "2"] {
        let out = snake(
            &[
                "fit",
                "fit.toml",
                "-o",
                &format!("est{n}.csv"),
                "--threads",
                n,
            ],
            &dir,
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let one = fs::read(dir.join("est1.csv")).unwrap();
    let two = fs::read(dir.join("est2.csv")).unwrap();
    assert_eq!(one, two);
}
