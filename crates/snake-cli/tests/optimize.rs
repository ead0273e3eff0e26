//! `snake-cli optimize` and `snake-cli plot optimize`: the history, the
//! best scenario re-run with `snake-cli run`, determinism, bad input
//! (exit 2, nothing written), and a gait faster than the paper's.

mod common;

use common::{run_in as snake, scratch, stderr};
use std::fs;
use std::path::{Path, PathBuf};

/// Writes an optimisation file over the repository's paper scenario.
fn write_opt(dir: &Path, name: &str, body: &str) -> PathBuf {
    let base = common::repo().join("configs/paper.toml");
    let path = dir.join(name);
    fs::write(
        &path,
        format!(
            "base = {:?}\n{body}",
            base.canonicalize().unwrap().display().to_string()
        ),
    )
    .unwrap();
    path
}

const SHORT: &str =
    "[set]\nsimulation.duration = 8.0\nsimulation.output_interval = 0.1\nmetrics.periods = 2\n";

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// The value after `label` in `snake-cli run`'s summary, e.g. the mean
/// forward velocity printed with 6 decimals.
fn printed(text: &str, label: &str) -> f64 {
    let rest = &text[text
        .find(label)
        .unwrap_or_else(|| panic!("{label} not in {text}"))
        + label.len()..];
    rest.split_whitespace()
        .next()
        .unwrap()
        .trim_end_matches(',')
        .parse()
        .unwrap()
}

#[test]
fn history_best_file_and_rerun_agree() {
    let dir = scratch("opt-best");
    write_opt(
        &dir,
        "opt.toml",
        &format!(
            "maximize = \"mean_forward_velocity\"\nconstraints = [\"peak_torque <= 3.0\"]\n{SHORT}\n\
             [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 60\n\
             [[parameter]]\nkey = \"gait.phase_shift_deg\"\nmin = 20\nmax = 100\n\
             [cmaes]\nseed = 1\npopulation = 6\nmax_evaluations = 30\n"
        ),
    );
    let out = snake(
        &[
            "optimize",
            "opt.toml",
            "-o",
            "h.csv",
            "--best",
            "best.toml",
            "--threads",
            "2",
        ],
        &dir,
    );
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("generation 1 "), "{err}");
    assert!(err.contains("σ = "), "{err}");
    let (header, rows) = common::read_csv(&dir.join("h.csv"));
    assert!(rows.len() >= 30);
    for name in [
        "generation",
        "evaluation",
        "gait.amplitude_deg",
        "gait.phase_shift_deg",
        "status",
        "feasible",
        "objective",
        "mean_forward_velocity",
        "peak_torque",
        "cost_of_transport",
    ] {
        col(&header, name);
    }
    // The best row: the feasible row of the highest objective.
    let (o, f) = (col(&header, "objective"), col(&header, "feasible"));
    let best = rows
        .iter()
        .filter(|r| r[f] == "true")
        .max_by(|a, b| {
            a[o].parse::<f64>()
                .unwrap()
                .total_cmp(&b[o].parse().unwrap())
        })
        .unwrap();
    let best_text = fs::read_to_string(dir.join("best.toml")).unwrap();
    // The best file holds the best row's values, digit for digit.
    let a = &best[col(&header, "gait.amplitude_deg")];
    assert!(
        best_text.contains(&format!("amplitude_deg = {a}")),
        "{a} not in\n{best_text}"
    );

    // `snake-cli run` on it reproduces the row's metrics (printed to 6
    // decimals) ...
    let run = snake(&["run", "best.toml", "-o", "best.csv"], &dir);
    let text = stderr(&run);
    assert!(run.status.success(), "{text}");
    let v: f64 = best[col(&header, "mean_forward_velocity")].parse().unwrap();
    let speed = printed(&text, "s): ");
    assert!((speed - v).abs() <= 5e-7, "run {speed} vs history {v}");
    let peak: f64 = best[col(&header, "peak_torque")].parse().unwrap();
    assert!((printed(&text, "peak torque ") - peak).abs() <= 5e-7);
    // ... and exactly, as a one-case sweep over the best file (every digit).
    fs::write(
        dir.join("again.toml"),
        format!(
            "base = \"best.toml\"\n[[parameter]]\nkey = \"gait.amplitude_deg\"\nvalues = [{a}]\n"
        ),
    )
    .unwrap();
    let sweep = snake(&["sweep", "again.toml", "-o", "again.csv"], &dir);
    assert!(sweep.status.success(), "{}", stderr(&sweep));
    let (sh, sr) = common::read_csv(&dir.join("again.csv"));
    for m in [
        "mean_forward_velocity",
        "energy",
        "cost_of_transport",
        "peak_torque",
    ] {
        assert_eq!(sr[0][col(&sh, m)], best[col(&header, m)], "{m}");
    }

    // The figure.
    let fig = snake(&["plot", "optimize", "h.csv", "-o", "fig.png"], &dir);
    assert!(fig.status.success(), "{}", stderr(&fig));
    let png = fs::read(dir.join("fig.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let bad = snake(&["plot", "optimize", "again.csv", "-o", "x.png"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("not an optimisation history"));
}

#[test]
fn same_seed_same_bytes_on_one_and_two_threads() {
    let dir = scratch("opt-det");
    write_opt(
        &dir,
        "opt.toml",
        &format!(
            "minimize = \"cost_of_transport\"\nconstraints = [\"mean_forward_velocity >= 0.05\"]\n{SHORT}\n\
             [[parameter]]\nkey = \"gait.angular_frequency\"\nmin = 1\nmax = 6\n\
             [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 60\n\
             [cmaes]\nseed = 7\npopulation = 6\nmax_evaluations = 18\n"
        ),
    );
    for (threads, name) in [("1", "a.csv"), ("2", "b.csv")] {
        let out = snake(
            &["optimize", "opt.toml", "-o", name, "--threads", threads],
            &dir,
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let a = fs::read(dir.join("a.csv")).unwrap();
    assert_eq!(a, fs::read(dir.join("b.csv")).unwrap());
    // Every evaluated point in its box.
    let (h, rows) = common::read_csv(&dir.join("a.csv"));
    for r in &rows {
        let w: f64 = r[col(&h, "gait.angular_frequency")].parse().unwrap();
        let alpha: f64 = r[col(&h, "gait.amplitude_deg")].parse().unwrap();
        assert!((1.0..=6.0).contains(&w) && (10.0..=60.0).contains(&alpha));
    }
}

#[test]
fn bad_input_exits_2_naming_the_key_and_writes_nothing() {
    let dir = scratch("opt-bad");
    let p = "[[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 60\n";
    let cases: Vec<(String, &str)> = vec![
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 60\nmax = 10\n".into(),
            "`min` = 60.0 must be below `max` = 10.0",
        ),
        (format!("maximize = \"speed\"\n{p}"), "unknown metric `speed`"),
        (
            format!("maximize = \"mean_forward_velocity\"\nconstraints = [\"peak_torque = 2\"]\n{p}"),
            "`constraints[0]`",
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\n{p}[cmaes]\npopulation = 1\n"),
            "`population` = 1",
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"friction.model\"\nmin = 1\nmax = 2\n".into(),
            "friction.model",
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"gait.amplitude\"\nmin = 1\nmax = 2\n".into(),
            "unknown scenario key `gait.amplitude`",
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"friction.cn\"\nmin = -1\nmax = 2\nscale = \"log\"\n".into(),
            "needs `min` > 0",
        ),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let name = format!("bad{i}.toml");
        write_opt(&dir, &name, body);
        let out = snake(
            &["optimize", &name, "-o", "h.csv", "--best", "b.toml"],
            &dir,
        );
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{body}\n{err}");
        assert!(err.contains(want), "{want:?} not in {err}");
        assert!(err.contains(&name), "{err}");
        assert!(!err.contains("generation"), "it ran: {err}");
        assert!(!dir.join("h.csv").exists() && !dir.join("b.toml").exists());
    }
    // A scenario or a sweep file is refused with the command it is for.
    let paper = common::repo().join("configs/paper.toml");
    let sweep = common::repo().join("configs/fig9_cn_sweep.toml");
    for (file, want) in [(&paper, "snake-cli run"), (&sweep, "snake-cli sweep")] {
        let out = snake(&["optimize", file.to_str().unwrap(), "-o", "h.csv"], &dir);
        assert_eq!(out.status.code(), Some(2));
        assert!(stderr(&out).contains(want), "{}", stderr(&out));
    }
    // The reverse: an optimisation file given to `run`, `sweep` or `plot
    // sweep` names `snake-cli optimize`.
    let opt = common::repo().join("configs/optimize_speed.toml");
    let opt = opt.to_str().unwrap();
    for args in [
        vec!["run", opt, "-o", "r.csv"],
        vec!["sweep", opt, "-o", "s.csv"],
        vec!["plot", "sweep", opt, "-o", "figs"],
    ] {
        let out = snake(&args, &dir);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("snake-cli optimize"),
            "{args:?}: {}",
            stderr(&out)
        );
        assert!(!dir.join("r.csv").exists() && !dir.join("s.csv").exists());
    }
    // A bad output path fails before anything runs, too.
    write_opt(
        &dir,
        "ok.toml",
        &format!("maximize = \"mean_forward_velocity\"\n{SHORT}{p}"),
    );
    let out = snake(&["optimize", "ok.toml", "-o", "no/such/dir/h.csv"], &dir);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!stderr(&out).contains("generation"));
}

/// The optimiser, from the paper's gait, finds a faster gait than the
/// paper's 13.3 cm/s over the paper's full 60-s run.
#[test]
fn optimize_beats_the_papers_gait() {
    let dir = scratch("opt-beat");
    write_opt(
        &dir,
        "opt.toml",
        "maximize = \"mean_forward_velocity\"\n\
         [set]\nsimulation.duration = 12.0\nsimulation.output_interval = 0.1\n\
         [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 80\n\
         [[parameter]]\nkey = \"gait.phase_shift_deg\"\nmin = 20\nmax = 110\n\
         [cmaes]\nseed = 1\npopulation = 6\nmax_evaluations = 36\n",
    );
    let out = snake(
        &["optimize", "opt.toml", "-o", "h.csv", "--best", "best.toml"],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let fast = snake(
        &[
            "run",
            "best.toml",
            "-o",
            "fast.csv",
            "--set",
            "simulation.duration=60",
            "--set",
            "simulation.output_interval=0.01",
        ],
        &dir,
    );
    let paper = snake(
        &[
            "run",
            common::repo().join("configs/paper.toml").to_str().unwrap(),
            "-o",
            "paper.csv",
        ],
        &dir,
    );
    assert!(fast.status.success() && paper.status.success());
    let (vf, vp) = (
        printed(&stderr(&fast), "s): "),
        printed(&stderr(&paper), "s): "),
    );
    assert!((vp - 0.133).abs() < 0.001, "paper gait {vp}");
    assert!(vf > vp * 1.05, "optimised {vf} m/s, paper {vp} m/s");
}

/// Ctrl-C stops an optimisation with exit 130; neither output is written
/// and an existing history file is left as it was.
#[cfg(unix)]
#[test]
fn an_interrupted_optimisation_writes_nothing() {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    let dir = scratch("opt-interrupt");
    write_opt(
        &dir,
        "opt.toml",
        "maximize = \"mean_forward_velocity\"\n\
         [set]\nsimulation.duration = 100000.0\nsimulation.output_interval = 10.0\nsolver.max_steps = 1000000000\n\
         [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 80\n\
         [cmaes]\nmax_evaluations = 1000\n",
    );
    fs::write(dir.join("h.csv"), "precious\n").unwrap();
    let listing = || {
        let mut v: Vec<String> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let before = listing();
    let child = Command::new(env!("CARGO_BIN_EXE_snake-cli"))
        .args(["optimize", "opt.toml", "-o", "h.csv", "--best", "b.toml"])
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Under way once both temporary outputs exist.
    let deadline = Instant::now() + Duration::from_secs(60);
    while listing().len() < before.len() + 2 {
        assert!(Instant::now() < deadline, "the optimisation never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted; no history written"), "{err}");
    assert_eq!(listing(), before, "a temporary file was left");
    assert_eq!(fs::read_to_string(dir.join("h.csv")).unwrap(), "precious\n");
}
