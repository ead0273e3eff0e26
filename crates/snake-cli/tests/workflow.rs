//! The researcher's workflow: a file given to the wrong subcommand says
//! which one it is for; sweep output directories are checked before any
//! case runs; the best case of each metric is reported.

mod common;

use common::{run_in as snake, scratch, stderr};
use std::fs;
use std::path::Path;

fn write_base(dir: &Path) {
    fs::write(
        dir.join("base.toml"),
        "[simulation]\nduration = 2.0\noutput_interval = 0.05\n",
    )
    .unwrap();
}

const SWEEP: &str =
    "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2.0, 20.0]\n";

#[test]
fn run_on_a_sweep_file_names_the_sweep_subcommand() {
    let dir = scratch("wf-run-sweep");
    write_base(&dir);
    fs::write(dir.join("sweep.toml"), SWEEP).unwrap();
    let out = snake(&["run", "sweep.toml", "-o", "x.csv"], &dir);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("snake-cli sweep sweep.toml"), "{err}");
    assert!(!err.contains("unknown field"), "{err}");
    assert!(!dir.join("x.csv").exists());
}

#[test]
fn sweep_on_a_scenario_file_names_the_run_subcommand() {
    let dir = scratch("wf-sweep-scenario");
    write_base(&dir);
    let out = snake(&["sweep", "base.toml", "-o", "s.csv"], &dir);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("snake-cli run base.toml"), "{err}");
    assert!(!err.contains("missing field"), "{err}");
    assert!(!dir.join("s.csv").exists());
    // An empty file is a valid scenario (the paper's) too.
    fs::write(dir.join("empty.toml"), "").unwrap();
    let out = snake(&["sweep", "empty.toml"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("snake-cli run empty.toml"),
        "{}",
        stderr(&out)
    );
}

/// A scenario with a typo is still reported as a scenario error by `run`,
/// and a sweep file with a typo as a sweep error by `sweep`.
#[test]
fn real_errors_are_not_hidden() {
    let dir = scratch("wf-real-errors");
    fs::write(dir.join("bad.toml"), "[robot]\nlinkz = 5\n").unwrap();
    let err = stderr(&snake(&["run", "bad.toml"], &dir));
    assert!(err.contains("links"), "{err}");
    write_base(&dir);
    fs::write(dir.join("sweep.toml"), format!("{SWEEP}titel = \"x\"\n")).unwrap();
    let err = stderr(&snake(&["sweep", "sweep.toml"], &dir));
    assert!(!err.contains("snake-cli run"), "{err}");
}

/// A `--plot` (or `--keep`) directory that exists but takes no files is
/// refused before any case runs: no summary is written, no case line is
/// printed.
#[test]
fn unwritable_plot_directory_is_refused_first() {
    let dir = scratch("wf-unwritable");
    write_base(&dir);
    fs::write(dir.join("sweep.toml"), SWEEP).unwrap();
    // /proc/self exists and is a directory, but no one (not even root)
    // may create files in it.
    if !Path::new("/proc/self").is_dir() {
        return;
    }
    for option in ["--plot", "--keep"] {
        let out = snake(
            &["sweep", "sweep.toml", "-o", "s.csv", option, "/proc/self"],
            &dir,
        );
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(option) && err.contains("/proc/self"), "{err}");
        assert!(!err.contains("case 0"), "a case ran: {err}");
        assert!(!dir.join("s.csv").exists());
    }
}

/// The refusal of /proc/self does not claim the directory is missing.
#[test]
fn unwritable_directory_is_not_called_missing() {
    let dir = scratch("wf-unwritable-msg");
    write_base(&dir);
    fs::write(dir.join("sweep.toml"), SWEEP).unwrap();
    if !Path::new("/proc/self").is_dir() {
        return;
    }
    let err = stderr(&snake(
        &["sweep", "sweep.toml", "--plot", "/proc/self"],
        &dir,
    ));
    assert!(!err.contains("No such file"), "{err}");
    assert!(err.contains("does not accept new files"), "{err}");
}

/// The summary on stderr names the best case of the speed, and it is the
/// summary CSV's row with the highest mean forward velocity.
#[test]
fn sweep_reports_the_best_case() {
    let dir = scratch("wf-best");
    write_base(&dir);
    fs::write(
        dir.join("sweep.toml"),
        "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1.0, 5.0, 20.0]\n",
    )
    .unwrap();
    let out = snake(
        &["sweep", "sweep.toml", "-o", "s.csv", "--threads", "1"],
        &dir,
    );
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let mut r = csv::Reader::from_path(dir.join("s.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let v = header
        .iter()
        .position(|h| h == "mean_forward_velocity")
        .unwrap();
    let rows: Vec<Vec<String>> = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    let best = rows
        .iter()
        .max_by(|a, b| {
            let x: f64 = a[v].parse().unwrap();
            let y: f64 = b[v].parse().unwrap();
            x.total_cmp(&y)
        })
        .unwrap();
    let line = err
        .lines()
        .find_map(|l| l.strip_prefix("snake-cli: best mean_forward_velocity: "))
        .unwrap_or_else(|| panic!("no best line in\n{err}"));
    let (number, rest) = line.split_once(' ').unwrap();
    let shown: f64 = number.parse().unwrap();
    let exact: f64 = best[v].parse().unwrap();
    assert!(
        (shown - exact).abs() <= 5e-4 * exact.abs(),
        "{line} vs {exact}"
    );
    let at = format!("m/s at friction.cn = {} (case {})", best[1], best[0]);
    assert_eq!(rest, at);
}

/// The figures mark the best case: a labelled red dot per line panel
/// (both default metrics have a better direction) and one outlined cell
/// per heat map.
#[test]
fn sweep_figures_mark_the_best_case() {
    let dir = scratch("wf-best-figures");
    write_base(&dir);
    fs::write(dir.join("line.toml"), SWEEP).unwrap();
    fs::write(
        dir.join("grid.toml"),
        "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2.0, 20.0]\n\
         [[parameter]]\nkey = \"robot.links\"\nvalues = [5, 10]\n",
    )
    .unwrap();
    for file in ["line.toml", "grid.toml"] {
        let out = snake(
            &[
                "sweep", file, "-o", "-", "--plot", "figs", "--format", "svg",
            ],
            &dir,
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let line = fs::read_to_string(dir.join("figs/line.svg")).unwrap();
    assert_eq!(line.matches("best ").count(), 2);
    assert_eq!(line.to_ascii_uppercase().matches("#D62728").count(), 2);
    let heat = fs::read_to_string(dir.join("figs/grid_heatmap_mean_forward_velocity.svg")).unwrap();
    assert_eq!(heat.to_ascii_uppercase().matches("#D62728").count(), 1);
}

/// Run figure titles name what distinguishes runs: the gait form, γ and
/// the controller kind (two runs differing only in these had equal titles).
#[test]
fn run_figure_titles_state_form_offset_and_controller() {
    let dir = scratch("wf-titles");
    fs::write(
        dir.join("s.toml"),
        "[simulation]\nduration = 1.0\noutput_interval = 0.05\n",
    )
    .unwrap();
    let titles = |sets: &[&str], out: &str| {
        let mut args = vec!["plot", "run", "s.toml", "-o", out, "--format", "svg"];
        for s in sets {
            args.extend_from_slice(&["--set", s]);
        }
        let o = snake(&args, &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        fs::read_to_string(dir.join(out).join("fig7_cm_motion.svg")).unwrap()
    };
    let a = titles(&[], "a");
    assert!(
        a.contains("link form") && a.contains("γ = 0°") && a.contains("PD kp"),
        "{a:.2000}"
    );
    let b = titles(
        &[
            "gait.applied_to=joints",
            "gait.offset_deg=10",
            "controller.kind=pd_reference_rate",
        ],
        "b",
    );
    assert!(b.contains("joint form"));
    assert!(b.contains("γ = 10°"));
    assert!(b.contains("PD on φ̇ref"));
}

/// `show` prints every key once with its origin; its output read back as
/// a scenario (by the core's own parser) equals the scenario `run` would
/// simulate (the file with the --set applied).
#[test]
fn show_prints_the_resolved_scenario_with_origins() {
    use snake_scenario::Scenario;
    let dir = scratch("wf-show");
    fs::write(
        dir.join("s.toml"),
        "[simulation]\nduration = 2.0\noutput_interval = 0.05\n[friction]\ncn = 3.0\n",
    )
    .unwrap();
    let out = snake(
        &[
            "show",
            "s.toml",
            "--set",
            "friction.cn=7",
            "--set",
            "gait.offset_deg=5",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let line = |key: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("{key} =")))
            .unwrap_or_else(|| panic!("no {key} in\n{text}"))
            .to_string()
    };
    assert!(line("cn").ends_with("# --set"), "{text}");
    assert!(line("offset_deg").ends_with("# --set"), "{text}");
    assert!(line("duration").ends_with("# file s.toml"), "{text}");
    assert!(line("kp").ends_with("# default"), "{text}");
    for key in snake_scenario::KEYS {
        let field = key.split_once('.').unwrap().1;
        let n = text
            .lines()
            .filter(|l| {
                l.starts_with(&format!("{field} =")) || l.starts_with(&format!("# {field} unset"))
            })
            .count();
        assert!(n >= 1, "{key} missing in\n{text}");
    }
    let shown = Scenario::from_toml_str(&text, "show output").unwrap();
    let expected = Scenario::from_file(&dir.join("s.toml"))
        .unwrap()
        .with_overrides_str(&["friction.cn=7", "gait.offset_deg=5"], "--set")
        .unwrap();
    assert_eq!(shown, expected);
    assert_eq!(shown.friction.cn, 7.0);
    // Bad input: the same errors as `run`, exit 2, nothing on stdout.
    let bad = snake(&["show", "s.toml", "--set", "friction.cn=-1"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    assert!(bad.stdout.is_empty());
}

/// `plot run` on the trajectory CSV that `run` wrote draws the same
/// figures as simulating again (the CSV round-trips every f64, so the
/// figures that use no metrics are byte-identical); a CSV or scenario
/// given to the wrong command says which one it is for.
#[test]
fn plot_run_draws_an_existing_trajectory_csv() {
    let dir = scratch("wf-plot-csv");
    write_base(&dir);
    let o = snake(&["run", "base.toml", "-o", "traj.csv"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let sim = snake(
        &["plot", "run", "base.toml", "-o", "sim", "--format", "svg"],
        &dir,
    );
    assert!(sim.status.success(), "{}", stderr(&sim));
    let csv = snake(
        &[
            "plot",
            "run",
            "traj.csv",
            "--scenario",
            "base.toml",
            "-o",
            "csv",
            "--format",
            "svg",
        ],
        &dir,
    );
    assert!(csv.status.success(), "{}", stderr(&csv));
    for fig in ["fig6_references.svg", "body_snapshots.svg"] {
        let a = fs::read(dir.join("sim").join(fig)).unwrap();
        let b = fs::read(dir.join("csv").join(fig)).unwrap();
        assert!(
            a == b,
            "{fig} differs between the simulated run and its CSV"
        );
    }
    assert!(dir.join("csv/fig7_cm_motion.svg").exists());

    let fails = |args: &[&str], needle: &str| {
        let o = snake(args, &dir);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    fails(&["plot", "run", "traj.csv", "-o", "x"], "--scenario");
    fails(
        &[
            "plot",
            "run",
            "traj.csv",
            "--scenario",
            "base.toml",
            "--set",
            "robot.links=6",
            "-o",
            "x",
        ],
        "5-link run",
    );
    fails(
        &[
            "plot",
            "run",
            "traj.csv",
            "--scenario",
            "traj.csv",
            "-o",
            "x",
        ],
        "this is a CSV",
    );
    fails(
        &["plot", "sweep", "traj.csv", "-o", "x"],
        "snake-cli plot run traj.csv",
    );
    fails(
        &["plot", "sweep", "base.toml", "-o", "x"],
        "snake-cli plot run base.toml",
    );
    fs::write(dir.join("sweep.toml"), SWEEP).unwrap();
    fails(
        &["plot", "sweep", "sweep.toml", "-o", "x"],
        "snake-cli sweep sweep.toml",
    );
    // A damaged cell is named, not drawn.
    let text = fs::read_to_string(dir.join("traj.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    // px of the third sample becomes NaN (the last cell dropped to keep
    // the count).
    let mut cells: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    cells.insert(1, "NaN".into());
    cells.pop();
    lines[3] = cells.join(",");
    fs::write(dir.join("bad.csv"), lines.join("\n")).unwrap();
    fails(
        &[
            "plot",
            "run",
            "bad.csv",
            "--scenario",
            "base.toml",
            "-o",
            "bad",
        ],
        "line 4, column `px`: `NaN` is not a finite number",
    );
    assert!(!dir.join("bad").exists());
}
