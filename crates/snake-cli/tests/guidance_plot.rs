//! `snake-cli plot run` with guidance (the path under the CM trail, the
//! cross-track and heading panels, the guidance figure), from a scenario
//! and from a trajectory CSV; and the CLI's answer to a start past the end
//! of the path with `guidance.stop_at_end`.

mod common;

use common::{run_in as snake, scratch, stderr};
use std::fs;
use std::path::Path;

/// The path's colour in the figures (snake-plot's PATH, #F7C948).
const PATH_HEX: &str = "#F7C948";

const GUIDED: &str = "\
[gait]
applied_to = \"joints\"
[guidance]
kind = \"path\"
waypoints = [[0.0, 0.0], [0.6, 0.0], [0.6, 2.0]]
[simulation]
duration = 14.0
output_interval = 0.05
";

const PLAIN: &str = "[simulation]\nduration = 6.0\noutput_interval = 0.05\n";

fn svg(dir: &Path, name: &str) -> String {
    let path = dir.join(name);
    fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_ascii_uppercase()
}

#[test]
fn a_guided_run_draws_the_path_and_the_guidance_panels() {
    let dir = scratch("guided-plot");
    fs::write(dir.join("g.toml"), GUIDED).unwrap();
    fs::write(dir.join("p.toml"), PLAIN).unwrap();
    let o = snake(
        &["plot", "run", "g.toml", "-o", "g", "--format", "both"],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("guidance.png"), "{}", stderr(&o));
    let fig7 = svg(&dir.join("g"), "fig7_cm_motion.svg");
    assert!(fig7.contains(PATH_HEX), "Fig. 7 has no path");
    assert!(fig7.contains("CROSS-TRACK ERROR"));
    assert!(fig7.contains("E (M)"));
    let snaps = svg(&dir.join("g"), "body_snapshots.svg");
    assert!(snaps.contains(PATH_HEX), "the snapshots have no path");
    let guidance = svg(&dir.join("g"), "guidance.svg");
    for text in [
        PATH_HEX,
        "CROSS-TRACK ERROR",
        "TO SCALE",
        "JOINT OFFSET",
        "P2",
    ] {
        assert!(guidance.contains(text), "guidance.svg has no `{text}`");
    }
    assert!(dir.join("g/guidance.png").is_file());

    // Unguided: no path, no extra panel, no guidance figure.
    let o = snake(
        &["plot", "run", "p.toml", "-o", "p", "--format", "svg"],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let fig7 = svg(&dir.join("p"), "fig7_cm_motion.svg");
    assert!(!fig7.contains(PATH_HEX));
    assert!(!fig7.contains("CROSS-TRACK"));
    assert!(!svg(&dir.join("p"), "body_snapshots.svg").contains(PATH_HEX));
    assert!(!dir.join("p/guidance.svg").exists());
}

/// From the CSV of the same run (its guidance columns read back, the path
/// from --scenario) the figures that use no metrics are byte-identical to
/// the simulated ones; a CSV and a scenario of different guidance say so.
#[test]
fn a_guided_trajectory_csv_draws_the_same_figures() {
    let dir = scratch("guided-csv");
    fs::write(dir.join("g.toml"), GUIDED).unwrap();
    fs::write(dir.join("p.toml"), PLAIN).unwrap();
    let o = snake(&["run", "g.toml", "-o", "traj.csv"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let sim = snake(
        &["plot", "run", "g.toml", "-o", "sim", "--format", "svg"],
        &dir,
    );
    assert!(sim.status.success(), "{}", stderr(&sim));
    let csv = snake(
        &[
            "plot",
            "run",
            "traj.csv",
            "--scenario",
            "g.toml",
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
        assert!(a == b, "{fig} differs between the run and its CSV");
    }
    let guidance = svg(&dir.join("csv"), "guidance.svg");
    assert!(guidance.contains(PATH_HEX) && guidance.contains("CROSS-TRACK ERROR"));
    // A guided CSV with an unguided scenario, and the other way round.
    let o = snake(&["run", "p.toml", "-o", "plain.csv"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    for (csv, toml) in [("traj.csv", "p.toml"), ("plain.csv", "g.toml")] {
        let o = snake(&["plot", "run", csv, "--scenario", toml, "-o", "x"], &dir);
        assert_eq!(o.status.code(), Some(2), "{csv} {toml}: {}", stderr(&o));
        assert!(stderr(&o).contains("guidance.kind"), "{}", stderr(&o));
    }
}

/// A start past the end of the path with stop_at_end: exit 2 before any
/// simulating, the key and the start named, no CSV written.
#[test]
fn a_start_past_the_end_of_the_path_is_refused() {
    let dir = scratch("past-end");
    let paper = common::repo().join("configs/paper.toml");
    let paper = paper.to_str().unwrap();
    let sets = [
        "--set",
        "gait.applied_to=joints",
        "--set",
        "guidance.kind=path",
        "--set",
        "guidance.waypoints=[[0,0],[1,0]]",
        "--set",
        "guidance.stop_at_end=true",
    ];
    let mut args = vec!["run", paper, "-o", "out.csv"];
    args.extend_from_slice(&sets);
    args.extend_from_slice(&["--set", "initial.px=2.5"]);
    let o = snake(&args, &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("guidance.stop_at_end"), "{err}");
    assert!(
        err.contains("(2.5, 0) is already past the end of the path"),
        "{err}"
    );
    assert!(
        err.contains("1.500 m beyond the last waypoint [1, 0]"),
        "{err}"
    );
    assert!(!dir.join("out.csv").exists());
    // plot run says the same, and draws nothing.
    let mut args = vec!["plot", "run", paper, "-o", "figs"];
    args.extend_from_slice(&sets);
    args.extend_from_slice(&["--set", "initial.px=2.5"]);
    let o = snake(&args, &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("already past the end"));
    assert!(!dir.join("figs/fig7_cm_motion.png").exists());
    // Before the end: a run that stops at the end.
    let mut args = vec!["run", paper, "-o", "ok.csv"];
    args.extend_from_slice(&sets);
    args.extend_from_slice(&["--set", "initial.px=0.5"]);
    let o = snake(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("stopped at t"), "{}", stderr(&o));
}
