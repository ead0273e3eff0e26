//! Issue 18 through the CLI: sweep files in plain words (brackets,
//! duplicate keys, integral floats), warnings for settings that do
//! nothing (`run`, `show`, `sweep` once), one range for `--periods` and
//! `metrics.periods`, and trajectory-size limits only on what is written.

mod common;

use common::{run_in as snake_cli, scratch, stderr};
use std::path::Path;

const JARGON: &[&str] = &[
    "i64",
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

/// A short base scenario (2 s) in `dir`.
fn base(dir: &Path, extra: &str) {
    std::fs::write(
        dir.join("base.toml"),
        format!("[simulation]\nduration = 2.0\noutput_interval = 0.1\n{extra}"),
    )
    .unwrap();
}

/// Runs `snake-cli sweep sweep.toml -o out.csv ARGS` on `text`.
fn sweep(dir: &Path, text: &str, args: &[&str]) -> std::process::Output {
    std::fs::write(dir.join("sweep.toml"), text).unwrap();
    let _ = std::fs::remove_file(dir.join("out.csv"));
    let mut all = vec!["sweep", "sweep.toml", "-o", "out.csv", "--threads", "1"];
    all.extend_from_slice(args);
    snake_cli(&all, dir)
}

#[test]
fn bad_sweep_files_say_what_to_write() {
    let dir = scratch("scen-sweep-words");
    base(&dir, "");
    let param = "[[parameter]]\nkey = \"friction.cn\"\nvalues = [1, 2]\n";
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            "base = \"base.toml\"\n[parameter]\nkey = \"friction.cn\"\nvalues = [1, 2]\n".into(),
            vec!["use [[parameter]] (an array of tables)", "line 2"],
        ),
        (
            format!("base = \"base.toml\"\n[[set]]\nfriction.ct = 1\n{param}"),
            vec!["use [set] (a table)"],
        ),
        (
            format!("base = \"base.toml\"\n{param}[[metrics]]\nperiods = 2\n"),
            vec!["use [metrics] (a table)"],
        ),
        (
            format!("base = \"base.toml\"\nbase = \"other.toml\"\n{param}"),
            vec!["duplicate key `base`", "line 1"],
        ),
        (
            format!("base = \"base.toml\"\n[set]\nfriction.ct = 1\nfriction.ct = 2\n{param}"),
            vec!["duplicate key", "friction.ct"],
        ),
        (
            format!("base = \"base.toml\"\nbasee = 1\n{param}"),
            vec!["unknown key `basee`", "`base`"],
        ),
        (
            param.to_string(),
            vec!["missing key `base`"],
        ),
        (
            "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nstart = 1\nstop = 2\ncount = 2.5\n".into(),
            vec!["must be an integer, not 2.5"],
        ),
        (
            "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1]\nspacing = \"lin\"\n".into(),
            vec!["\"linear\"", "\"log\""],
        ),
        (
            "base = \"base.toml\"\n[[parameter]]\nkey = \"robot.links\"\nvalues = [5, 6.5]\n".into(),
            vec!["robot.links must be an integer, not 6.5"],
        ),
    ];
    for (text, needles) in &cases {
        let out = sweep(&dir, text, &[]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{text}\n{err}");
        assert_plain(&err);
        assert!(err.contains("sweep.toml"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{text}\nlacks `{n}`:\n{err}");
        }
        // A duplicate key is not a range problem.
        if text.contains("friction.ct = 2") || text.contains("base = \"other") {
            assert!(!err.contains("takes"), "{err}");
        }
        assert!(!dir.join("out.csv").exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn integral_floats_run_like_integers() {
    let dir = scratch("scen-integral");
    base(&dir, "[robot]\nlinks = 6.0\n");
    let a = snake_cli(&["run", "base.toml", "-o", "a.csv"], &dir);
    assert!(a.status.success(), "{}", stderr(&a));
    base(&dir, "");
    let b = snake_cli(
        &[
            "run",
            "base.toml",
            "-o",
            "b.csv",
            "--set",
            "robot.links=6.0",
        ],
        &dir,
    );
    assert!(b.status.success(), "{}", stderr(&b));
    let c = snake_cli(
        &["run", "base.toml", "-o", "c.csv", "--set", "robot.links=6"],
        &dir,
    );
    assert!(c.status.success(), "{}", stderr(&c));
    let a = std::fs::read(dir.join("a.csv")).unwrap();
    assert_eq!(a, std::fs::read(dir.join("b.csv")).unwrap());
    assert_eq!(a, std::fs::read(dir.join("c.csv")).unwrap());
    // Six links: theta_1 … theta_6 in the header.
    let header = String::from_utf8_lossy(&a)
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert!(
        header.contains("theta_6,") && !header.contains("theta_7"),
        "{header}"
    );

    for (file, set) in [
        ("[robot]\nlinks = 10.5\n", None),
        ("", Some("robot.links=10.5")),
    ] {
        base(&dir, file);
        let mut args = vec!["run", "base.toml", "-o", "d.csv"];
        if let Some(s) = set {
            args.extend(["--set", s]);
        }
        let out = snake_cli(&args, &dir);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("robot.links") && err.contains("must be an integer, not 10.5"),
            "{err}"
        );
        assert_plain(&err);
        assert!(!dir.join("d.csv").exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn warning_lines(err: &str) -> Vec<&str> {
    err.lines().filter(|l| l.contains("warning: ")).collect()
}

#[test]
fn settings_that_do_nothing_are_warned_about() {
    let dir = scratch("scen-warn");
    base(&dir, "[gait]\noffset_deg = 10\n");
    let run = snake_cli(&["run", "base.toml", "-o", "a.csv"], &dir);
    assert!(run.status.success(), "{}", stderr(&run));
    let err = stderr(&run);
    let lines = warning_lines(&err);
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].contains("gait.offset_deg = 10") && lines[0].contains("\"links\""),
        "{err}"
    );
    // The warning is true: the run equals γ = 0.
    let zero = snake_cli(
        &[
            "run",
            "base.toml",
            "-o",
            "b.csv",
            "--set",
            "gait.offset_deg=0",
        ],
        &dir,
    );
    assert!(
        warning_lines(&stderr(&zero)).is_empty(),
        "{}",
        stderr(&zero)
    );
    let a = std::fs::read_to_string(dir.join("a.csv")).unwrap();
    let b = std::fs::read_to_string(dir.join("b.csv")).unwrap();
    // t, px and py of every row agree (to rounding).
    for (ra, rb) in a.lines().zip(b.lines()).skip(1) {
        let pa: Vec<f64> = ra.split(',').take(3).map(|v| v.parse().unwrap()).collect();
        let pb: Vec<f64> = rb.split(',').take(3).map(|v| v.parse().unwrap()).collect();
        for (x, y) in pa.iter().zip(&pb) {
            assert!((x - y).abs() < 1e-9, "{ra}\n{rb}");
        }
    }
    // In the joint form γ steers: no warning.
    let joints = snake_cli(
        &[
            "run",
            "base.toml",
            "-o",
            "c.csv",
            "--set",
            "gait.applied_to=joints",
        ],
        &dir,
    );
    assert!(joints.status.success());
    assert!(
        warning_lines(&stderr(&joints)).is_empty(),
        "{}",
        stderr(&joints)
    );

    let show = snake_cli(&["show", "base.toml"], &dir);
    assert!(show.status.success());
    assert_eq!(warning_lines(&stderr(&show)).len(), 1, "{}", stderr(&show));
    // Standard output stays a scenario file.
    assert!(!String::from_utf8_lossy(&show.stdout).contains("warning"));

    // A sweep of three cases says it once.
    let out = sweep(
        &dir,
        "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2, 3, 4]\n",
        &[],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    let lines = warning_lines(&err);
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains("gait.offset_deg"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn periods_from_the_command_line_and_the_file_share_one_range() {
    let dir = scratch("scen-periods");
    base(&dir, "");
    let param = "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [3]\n";
    let from_flag = sweep(&dir, param, &["--periods", "1000001"]);
    let from_file = sweep(&dir, &format!("{param}[metrics]\nperiods = 1000001\n"), &[]);
    std::fs::write(dir.join("s.toml"), "[metrics]\nperiods = 1000001\n").unwrap();
    let from_scenario = snake_cli(&["run", "s.toml", "-o", "s.csv"], &dir);
    let reason = "must be an integer from 1 to 1000000";
    for (out, name) in [
        (&from_flag, "--periods = 1000001"),
        (&from_file, "metrics.periods = 1000001"),
        (&from_scenario, "metrics.periods = 1000001"),
    ] {
        let err = stderr(out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("{name}: {reason}")), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn size_limits_apply_to_what_is_written_only() {
    let dir = scratch("scen-limits");
    // 1.01e7 samples of two links over 1 s: too many rows to write, but a
    // summary-only sweep stores none of them.
    std::fs::write(
        dir.join("big.toml"),
        "[robot]\nlinks = 2\n[simulation]\nduration = 1.0\noutput_interval = 9.9e-8\n",
    )
    .unwrap();
    let run = snake_cli(&["run", "big.toml", "-o", "big.csv"], &dir);
    let err = stderr(&run);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("raise simulation.output_interval to at least 1.1e-7"),
        "{err}"
    );
    assert!(!dir.join("big.csv").exists());

    let text = "base = \"big.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [3]\n";
    let out = sweep(&dir, text, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary = std::fs::read_to_string(dir.join("out.csv")).unwrap();
    assert!(
        summary.lines().nth(1).unwrap().contains(",ok,"),
        "{summary}"
    );

    // With --keep it is refused before any case runs.
    let out = sweep(&dir, text, &["--keep", "kept"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--keep") && err.contains("case 0"), "{err}");
    assert!(err.contains("raise simulation.output_interval"), "{err}");
    assert!(!dir.join("out.csv").exists());
    assert!(!err.contains("[1/1]"), "a case ran: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}
