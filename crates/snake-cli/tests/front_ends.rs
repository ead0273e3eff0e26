//! The CLI's front ends of one scenario give the same numbers: `run`'s
//! CSV is `sweep --keep`'s trajectory of the one-case sweep of that
//! scenario byte for byte (with guidance, contact and joint-stop columns),
//! `run --summary-only` prints `run`'s summary, and the sweep's summary row
//! holds the metrics `run` prints (at the summary's six decimals).
//!
//! The shipped scenarios with guidance (a course that stops at its end),
//! walls, a peg lattice, a slope, friction patches, and the paper robot
//! with the actuator stage and joint stops.

mod common;

use common::{repo, run_in, scratch, stderr};

/// (name, scenario file, `--set` overrides, the same as sweep `[set]` lines).
const CASES: &[(&str, &str, &[&str])] = &[
    ("paper", "paper.toml", &["simulation.duration=12.0"]),
    ("los_course", "los_course.toml", &[]),
    ("corridor", "corridor.toml", &["simulation.duration=10.0"]),
    (
        "peg_lattice",
        "peg_lattice.toml",
        &["simulation.duration=10.0"],
    ),
    ("hill", "hill_traverse.toml", &["simulation.duration=15.0"]),
    (
        "hill_ilos",
        "hill_traverse.toml",
        &[
            "simulation.duration=15.0",
            "guidance.kind=\"integral_path\"",
        ],
    ),
    (
        "patchy",
        "patchy_ground.toml",
        &["simulation.duration=15.0"],
    ),
    (
        "actuated",
        "paper.toml",
        &[
            "simulation.duration=12.0",
            "actuator.stall_torque=0.4",
            "actuator.no_load_speed=6.0",
            "actuator.max_power=0.5",
            "actuator.time_constant=0.004",
            "joints.max_angle_deg=25.0",
        ],
    ),
];

fn run_args<'a>(file: &'a str, sets: &'a [&'a str], tail: &[&'a str]) -> Vec<String> {
    let mut args = vec![
        "run".to_string(),
        repo().join("configs").join(file).display().to_string(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.to_string());
    }
    args.extend(tail.iter().map(|s| s.to_string()));
    args
}

/// The summary's lines after the destination and wall-time lines.
fn summary_body(text: &str) -> Vec<String> {
    text.lines().skip(2).map(str::to_string).collect()
}

/// The number after `label` in `text` (up to the next space, comma or
/// parenthesis).
fn number_after(text: &str, label: &str) -> Option<f64> {
    let rest = &text[text.find(label)? + label.len()..];
    let end = rest.find([' ', ',', ')', '\n']).unwrap_or(rest.len());
    rest[..end].parse().ok()
}

#[test]
fn run_summary_only_and_a_one_case_sweep_agree() {
    for (name, file, sets) in CASES {
        let dir = scratch(&format!("front-ends-{name}"));
        let args = run_args(file, sets, &["-o", "run.csv"]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = run_in(&args, &dir);
        assert!(run.status.success(), "{name}: {}", stderr(&run));
        let only = run_args(file, sets, &["--summary-only"]);
        let only: Vec<&str> = only.iter().map(String::as_str).collect();
        let only = run_in(&only, &dir);
        assert!(only.status.success(), "{name}: {}", stderr(&only));
        assert_eq!(
            summary_body(&stderr(&only)),
            summary_body(&stderr(&run)),
            "{name}: --summary-only prints another summary"
        );

        // The one-case sweep: the scenario's own friction.ct as its one value.
        let ct = if *file == "peg_lattice.toml" {
            "1.0"
        } else {
            "0.5"
        };
        let mut sweep = format!(
            "base = \"{}\"\n\n[set]\n",
            repo().join("configs").join(file).display()
        );
        for s in sets.iter() {
            sweep.push_str(&format!("{s}\n"));
        }
        sweep.push_str(&format!(
            "\n[[parameter]]\nkey = \"friction.ct\"\nvalues = [{ct}]\n"
        ));
        std::fs::write(dir.join("one.toml"), sweep).unwrap();
        let out = run_in(
            &[
                "sweep",
                "one.toml",
                "-o",
                "summary.csv",
                "--keep",
                "keep",
                "--threads",
                "1",
            ],
            &dir,
        );
        assert!(
            out.status.success(),
            "{name}: sweep failed: {}",
            stderr(&out)
        );
        let kept: Vec<_> = std::fs::read_dir(dir.join("keep"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(kept.len(), 1, "{name}: {kept:?}");
        assert!(
            std::fs::read(&kept[0]).unwrap() == std::fs::read(dir.join("run.csv")).unwrap(),
            "{name}: sweep --keep wrote another trajectory than run"
        );

        // The sweep's row against the numbers run printed.
        let table = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
        let mut lines = table.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        let cell = |column: &str| -> f64 {
            let i = header.iter().position(|h| *h == column).unwrap();
            row[i].parse().unwrap()
        };
        let text = stderr(&run);
        for (label, column) in [
            ("m/s", "mean_forward_velocity"),
            ("distance ", "distance"),
            ("final heading ", "final_heading"),
            ("max |py| ", "max_abs_py"),
            ("mean power ", "mean_power"),
            ("energy ", "energy"),
            ("RMS torque ", "rms_torque"),
            ("peak torque ", "peak_torque"),
        ] {
            let printed = if label == "m/s" {
                // "... (a-b s): V m/s"
                let line = text
                    .lines()
                    .find(|l| l.contains("mean forward velocity"))
                    .unwrap();
                line.rsplit(": ")
                    .next()
                    .unwrap()
                    .trim_end_matches(" m/s")
                    .parse()
                    .ok()
            } else {
                number_after(&text, label)
            }
            .unwrap_or_else(|| panic!("{name}: no {label} in {text}"));
            assert_eq!(
                format!("{printed:.6}"),
                format!("{:.6}", cell(column)),
                "{name}: {column} of the sweep row is not the run's"
            );
        }
    }
}
