//! `snake-cli run`'s output choices: `--columns`, `--summary-only`, the
//! warning before a very large CSV, and odd `-o` targets (issue 18).

mod common;

use common::{repo, run_in, scratch, stderr};
use std::path::Path;
use std::process::Output;

/// The sorted file names in `dir`.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `snake-cli run configs/paper.toml ARGS… --set S…` in `cwd`.
fn run_paper(cwd: &Path, args: &[&str], sets: &[&str]) -> Output {
    let paper = repo().join("configs/paper.toml");
    let mut all = vec!["run", paper.to_str().unwrap()];
    all.extend(args);
    for set in sets {
        all.extend(["--set", set]);
    }
    run_in(&all, cwd)
}

/// The CSV's fields as text, one vector per line (header first).
fn fields(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

const SHORT: &[&str] = &["simulation.duration=4", "simulation.output_interval=0.05"];

/// Each selected column is, byte for byte, the column of that name in the
/// full CSV, in the order given; `theta_*` is every link angle.
#[test]
fn columns_are_the_full_csvs_columns_byte_for_byte() {
    let dir = scratch("columns");
    let full = dir.join("full.csv");
    let o = run_paper(&dir, &["-o", full.to_str().unwrap()], SHORT);
    assert!(o.status.success(), "{}", stderr(&o));
    let full = fields(&full);
    for (list, names) in [
        ("t,px,py,vt", vec!["t", "px", "py", "vt"]),
        (
            "vt,theta_*,u_4,t",
            vec![
                "vt", "theta_1", "theta_2", "theta_3", "theta_4", "theta_5", "u_4", "t",
            ],
        ),
        ("power", vec!["power"]),
    ] {
        let out = dir.join("some.csv");
        let o = run_paper(
            &dir,
            &["-o", out.to_str().unwrap(), "--columns", list],
            SHORT,
        );
        assert!(o.status.success(), "{list}: {}", stderr(&o));
        let some = fields(&out);
        assert_eq!(some[0], names, "{list}");
        assert_eq!(some.len(), full.len());
        for (k, name) in names.iter().enumerate() {
            let at = full[0].iter().position(|c| c == name).unwrap();
            for (s, f) in some.iter().zip(&full).skip(1) {
                assert_eq!(s[k], f[at], "{list}: column {name}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// An unknown or repeated column: exit 2, a message naming it and the
/// valid columns, no file, before anything is simulated (a one-step
/// budget would fail with exit 1 otherwise).
#[test]
fn bad_columns_are_refused_naming_the_column() {
    let dir = scratch("bad-columns");
    for (list, needles) in [
        (
            "t,speed",
            vec![
                "--columns: unknown column `speed`",
                "`vt`",
                "`theta_1` … `theta_5` (`theta_*`)",
                "`phi_1` … `phi_4` (`phi_*`)",
                "`power`",
            ],
        ),
        ("t,theta_6", vec!["unknown column `theta_6`", "for 5 links"]),
        (
            "cross_track_error",
            vec!["unknown column `cross_track_error`"],
        ),
        (
            "t,theta_*,theta_3",
            vec!["column `theta_3` is selected twice"],
        ),
        ("t,,px", vec!["empty column name"]),
    ] {
        let o = run_paper(
            &dir,
            &["-o", "out.csv", "--columns", list],
            &["solver.max_steps=1"],
        );
        let text = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{list}: {text}");
        for needle in needles {
            assert!(text.contains(needle), "{list}: lacks `{needle}`: {text}");
        }
        assert!(listing(&dir).is_empty(), "{list}: {:?}", listing(&dir));
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `--summary-only` writes no file (not even the default one) and prints
/// the same metrics as a run that writes its CSV: they are accumulated by
/// the integrator, whatever the sink.
#[test]
fn summary_only_writes_nothing_and_gives_the_same_metrics() {
    let dir = scratch("summary-only");
    let o = run_paper(&dir, &["--summary-only"], SHORT);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(listing(&dir).is_empty(), "{:?}", listing(&dir));
    assert!(o.stdout.is_empty());
    let quiet = stderr(&o);
    assert!(quiet.contains("summary only, no CSV written"), "{quiet}");
    let o = run_paper(&dir, &["-o", "full.csv"], SHORT);
    assert!(o.status.success(), "{}", stderr(&o));
    let loud = stderr(&o);
    // Every line but the first (the output) and the wall time agrees.
    let body = |text: &str| -> Vec<String> {
        text.lines()
            .skip(1)
            .filter(|l| !l.contains("wall time"))
            .map(str::to_string)
            .collect()
    };
    assert!(body(&quiet)
        .iter()
        .any(|l| l.contains("mean forward velocity")));
    assert_eq!(body(&quiet), body(&loud));
    // With an output or columns it is a contradiction: exit 2.
    for extra in [["-o", "x.csv"], ["--columns", "t"]] {
        let mut args = vec!["--summary-only"];
        args.extend(extra);
        let o = run_paper(&dir, &args, SHORT);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    }
    assert_eq!(listing(&dir), ["full.csv"]);
    let _ = std::fs::remove_dir_all(dir);
}

/// 1,000 links over 100 s at 0.01 s: 10,001 rows of 7,005 columns, about
/// 1.4 GB. The warning comes before the run (which a one-step budget ends
/// at once) with the estimate and the ways out; selecting a few columns
/// takes the estimate below the threshold and the warning away.
#[test]
fn a_very_large_csv_is_announced_before_the_run() {
    let dir = scratch("large");
    let sets = [
        "robot.links=1000",
        "simulation.duration=100",
        "solver.max_steps=1",
    ];
    let o = run_paper(&dir, &["-o", "big.csv"], &sets);
    let text = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{text}");
    let warning = text
        .lines()
        .position(|l| l.starts_with("snake-cli: warning: the CSV will be about 1.4 GB"))
        .unwrap_or_else(|| panic!("no warning: {text}"));
    let error = text
        .lines()
        .position(|l| l.contains("step budget"))
        .unwrap_or_else(|| panic!("no step budget error: {text}"));
    assert!(warning < error, "{text}");
    for advice in [
        "10001 rows × 7005 columns",
        "--columns",
        "simulation.output_interval",
        "--summary-only",
    ] {
        assert!(text.contains(advice), "lacks `{advice}`: {text}");
    }
    assert!(listing(&dir).is_empty(), "{:?}", listing(&dir));
    let o = run_paper(&dir, &["-o", "big.csv", "--columns", "t,px,py"], &sets);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    // The paper's own run (6001 rows × 40 columns, 4.6 MB) is not warned of.
    let o = run_paper(&dir, &["--summary-only"], &[]);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(dir);
}

/// Odd `-o` targets: each a message that says what is wrong, exit 2,
/// nothing left behind.
#[test]
fn odd_output_targets_get_the_right_message() {
    let dir = scratch("targets");
    std::fs::write(dir.join("plain.txt"), "keep\n").unwrap();
    std::fs::create_dir(dir.join("sub")).unwrap();
    let mut cases = vec![
        ("sub", "sub: output path is a directory"),
        ("plain.txt/out.csv", "plain.txt is a file, not a directory"),
        ("no/such/out.csv", "the directory no/such does not exist"),
        ("newdir/", "names a directory"),
    ];
    if Path::new("/proc/self").exists() {
        cases.push((
            "/proc/x.csv",
            "/proc/x.csv: cannot create the output file: the directory /proc exists but does not accept new files",
        ));
    }
    // Root may write into a mode-555 directory: check only where it is
    // really read-only.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let locked = dir.join("locked");
        std::fs::create_dir(&locked).unwrap();
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
        if std::fs::File::create(locked.join("probe")).is_err() {
            cases.push(("locked/out.csv", "permission denied"));
        } else {
            let _ = std::fs::remove_file(locked.join("probe"));
        }
    }
    for (target, needle) in cases {
        let before = listing(&dir);
        let o = run_paper(&dir, &["-o", target], &["solver.max_steps=1"]);
        let text = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{target}: {text}");
        assert!(text.contains(needle), "{target}: lacks `{needle}`: {text}");
        if target.starts_with("/proc") {
            assert!(!text.contains("does not exist"), "{text}");
        }
        assert_eq!(listing(&dir), before, "{target}");
        assert_eq!(
            std::fs::read_to_string(dir.join("plain.txt")).unwrap(),
            "keep\n"
        );
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ =
            std::fs::set_permissions(dir.join("locked"), std::fs::Permissions::from_mode(0o755));
    }
    let _ = std::fs::remove_dir_all(dir);
}
