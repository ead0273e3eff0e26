//! Every bad input gets a clear error: a table of bad scenarios, overrides
//! and paths, each checked for its exit code, for a message that names the
//! file, key or location, and for leaving the output directory untouched
//! (no partial file, an existing file unchanged).

mod common;

use common::{repo, run_in as snake_cli, scratch};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PRECIOUS: &str = "precious: must survive every failure\n";

/// The sorted file names in `dir`.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// One bad case: a scenario text (written to `case.toml`), extra
/// arguments, the exit code and the substrings the message must hold.
struct Case {
    name: &'static str,
    scenario: &'static str,
    args: &'static [&'static str],
    code: i32,
    needles: &'static [&'static str],
}

const fn case(
    name: &'static str,
    scenario: &'static str,
    args: &'static [&'static str],
    code: i32,
    needles: &'static [&'static str],
) -> Case {
    Case {
        name,
        scenario,
        args,
        code,
        needles,
    }
}

const CASES: &[Case] = &[
    // TOML syntax: file, line, column, the offending text.
    case(
        "unclosed table header",
        "[robot\nlinks = 5\n",
        &[],
        2,
        &["case.toml", "line 1", "column"],
    ),
    case(
        "double equals",
        "[robot]\nlinks = = 5\n",
        &[],
        2,
        &["case.toml", "line 2", "links = = 5"],
    ),
    case(
        "unterminated string",
        "[gait]\napplied_to = \"links\n",
        &[],
        2,
        &["case.toml", "line 2"],
    ),
    case(
        "duplicate key",
        "[robot]\nlinks = 5\nlinks = 6\n",
        &[],
        2,
        &["case.toml", "line 3", "links"],
    ),
    // Unknown keys, with the nearest valid key suggested.
    case(
        "unknown key",
        "[friction]\ncm = 3.0\n",
        &[],
        2,
        &["line 2", "cm", "friction.cn"],
    ),
    case(
        "unknown section",
        "[robt]\nlinks = 5\n",
        &[],
        2,
        &["robt", "`robot`"],
    ),
    case(
        "key outside a section",
        "links = 5\n",
        &[],
        2,
        &["links", "robot.links"],
    ),
    case(
        "misspelt key",
        "[solver]\nrtoll = 1e-6\n",
        &[],
        2,
        &["rtoll", "solver.rtol"],
    ),
    // Wrong types.
    case(
        "links as text",
        "[robot]\nlinks = \"five\"\n",
        &[],
        2,
        &["line 2", "robot.links", "integer"],
    ),
    case(
        "links fractional",
        "[robot]\nlinks = 5.5\n",
        &[],
        2,
        &["line 2", "robot.links"],
    ),
    case(
        "mass as boolean",
        "[robot]\nmass = true\n",
        &[],
        2,
        &["line 2", "robot.mass"],
    ),
    case(
        "unknown controller",
        "[controller]\nkind = \"pid\"\n",
        &[],
        2,
        &["pid", "pd_reference_rate"],
    ),
    case(
        "unknown gait form",
        "[gait]\napplied_to = \"tail\"\n",
        &[],
        2,
        &["tail", "joints"],
    ),
    case(
        "unknown friction model, nothing near",
        "[friction]\nmodel = \"stribeck\"\n",
        &[],
        2,
        &["stribeck", "viscous", "coulomb", "viscous_coulomb"],
    ),
    // Out of range: key path, value, allowed range (and the line).
    case(
        "one link",
        "[robot]\nlinks = 1\n",
        &[],
        2,
        &["case.toml:2", "robot.links = 1", "2 to 10000"],
    ),
    case(
        "too many links",
        "[robot]\nlinks = 10001\n",
        &[],
        2,
        &["robot.links = 10001", "2 to 10000"],
    ),
    case(
        "negative links",
        "[robot]\nlinks = -3\n",
        &[],
        2,
        &["robot.links = -3"],
    ),
    case(
        "zero length",
        "[robot]\nhalf_length = 0.0\n",
        &[],
        2,
        &["robot.half_length = 0", "> 0"],
    ),
    case(
        "negative length",
        "[robot]\nhalf_length = -0.1\n",
        &[],
        2,
        &["robot.half_length = -0.1"],
    ),
    case(
        "nan mass",
        "[robot]\nmass = nan\n",
        &[],
        2,
        &["robot.mass = nan", "finite"],
    ),
    case(
        "infinite inertia",
        "[robot]\ninertia = inf\n",
        &[],
        2,
        &["robot.inertia = inf", "finite"],
    ),
    case(
        "negative ct",
        "[friction]\nct = -1.0\n",
        &[],
        2,
        &["friction.ct = -1", "≥ 0"],
    ),
    case(
        "nan cn",
        "[friction]\ncn = nan\n",
        &[],
        2,
        &["friction.cn = nan"],
    ),
    case(
        "infinite amplitude",
        "[gait]\namplitude_deg = inf\n",
        &[],
        2,
        &["gait.amplitude_deg = inf"],
    ),
    case(
        "nan frequency",
        "[gait]\nangular_frequency = nan\n",
        &[],
        2,
        &["gait.angular_frequency"],
    ),
    case(
        "negative kp",
        "[controller]\nkp = -5.0\n",
        &[],
        2,
        &["controller.kp = -5", "≥ 0"],
    ),
    case(
        "infinite kd",
        "[controller]\nkd = -inf\n",
        &[],
        2,
        &["controller.kd = -inf"],
    ),
    case(
        "zero rtol",
        "[solver]\nrtol = 0.0\n",
        &[],
        2,
        &["solver.rtol = 0", "to 1"],
    ),
    case(
        "rtol above one",
        "[solver]\nrtol = 2.0\n",
        &[],
        2,
        &["solver.rtol = 2"],
    ),
    case(
        "negative atol",
        "[solver]\natol = -1e-6\n",
        &[],
        2,
        &["solver.atol"],
    ),
    case(
        "zero max step",
        "[solver]\nmax_step = 0.0\n",
        &[],
        2,
        &["solver.max_step = 0"],
    ),
    case(
        "zero step budget",
        "[solver]\nmax_steps = 0\n",
        &[],
        2,
        &["solver.max_steps = 0", "≥ 1"],
    ),
    case(
        "max step beyond budget",
        "[solver]\nmax_step = 1e-9\n",
        &[],
        2,
        &["solver.max_step", "solver.max_steps"],
    ),
    case(
        "zero duration",
        "[simulation]\nduration = 0.0\n",
        &[],
        2,
        &["simulation.duration = 0"],
    ),
    case(
        "negative duration",
        "[simulation]\nduration = -1.0\n",
        &[],
        2,
        &["simulation.duration = -1"],
    ),
    case(
        "zero output interval",
        "[simulation]\noutput_interval = 0.0\n",
        &[],
        2,
        &["simulation.output_interval = 0"],
    ),
    case(
        "interval beyond duration",
        "[simulation]\nduration = 1.0\noutput_interval = 2.0\n",
        &[],
        2,
        &["simulation.output_interval = 2", "≤ simulation.duration"],
    ),
    case(
        "too many samples",
        "[simulation]\nduration = 1e6\noutput_interval = 1e-3\n",
        &[],
        2,
        &["simulation.output_interval", "samples", "10000000"],
    ),
    case(
        "too many values",
        "[robot]\nlinks = 10000\n[simulation]\nduration = 60.0\noutput_interval = 0.001\n",
        &[],
        2,
        &["output values", "200000000"],
    ),
    case(
        "dense form for a long snake",
        "[robot]\nlinks = 5000\n[solver]\ndynamics = \"reduced\"\n",
        &[],
        2,
        &["solver.dynamics", "1000 links", "banded"],
    ),
    // --set: malformed pair, unknown key, bad value.
    case(
        "set without value",
        "",
        &["--set", "friction.cn"],
        2,
        &["friction.cn", "section.key=value"],
    ),
    case(
        "set without key",
        "",
        &["--set", "=5"],
        2,
        &["=5", "section.key=value"],
    ),
    case(
        "set unknown key",
        "",
        &["--set", "friction.cm=3"],
        2,
        &["friction.cm", "friction.cn"],
    ),
    case(
        "set unknown section",
        "",
        &["--set", "robt.links=3"],
        2,
        &["robt.links", "robot.links"],
    ),
    case(
        "set text for a number",
        "",
        &["--set", "robot.links=abc"],
        2,
        &["robot.links", "abc", "integer"],
    ),
    case(
        "set nan",
        "",
        &["--set", "friction.cn=nan"],
        2,
        &["--set friction.cn=nan", "friction.cn = nan"],
    ),
    case(
        "set out of range",
        "",
        &["--set", "robot.links=0"],
        2,
        &["robot.links = 0", "2 to 10000"],
    ),
    // The book model's keys (issue 11): key, value and allowed range; the
    // nearest name for a misspelt model or kind.
    case(
        "negative mu",
        "[friction]\nmodel = \"coulomb\"\nmu_n = -0.5\n",
        &[],
        2,
        &["case.toml:3", "friction.mu_n = -0.5", "≥ 0"],
    ),
    case(
        "set negative mu_t",
        "",
        &["--set", "friction.mu_t=-1"],
        2,
        &["friction.mu_t = -1", "≥ 0"],
    ),
    case(
        "zero smoothing velocity",
        "",
        &["--set", "friction.smoothing_velocity=0"],
        2,
        &["friction.smoothing_velocity = 0", "> 0"],
    ),
    case(
        "non-finite smoothing velocity",
        "[friction]\nsmoothing_velocity = inf\n",
        &[],
        2,
        &[
            "case.toml:2",
            "friction.smoothing_velocity = inf",
            "finite number > 0",
        ],
    ),
    case(
        "zero gravity",
        "",
        &["--set", "friction.gravity=0"],
        2,
        &["friction.gravity = 0", "> 0"],
    ),
    case(
        "zero torque limit",
        "",
        &["--set", "controller.max_torque=0"],
        2,
        &["controller.max_torque = 0", "> 0"],
    ),
    case(
        "negative torque limit",
        "[controller]\nmax_torque = -1.5\n",
        &[],
        2,
        &["case.toml:2", "controller.max_torque = -1.5", "> 0"],
    ),
    case(
        "unknown friction model",
        "[friction]\nmodel = \"colomb\"\n",
        &[],
        2,
        &["case.toml", "line 2", "colomb", "did you mean `coulomb`?"],
    ),
    case(
        "set unknown controller kind",
        "",
        &["--set", "controller.kind=feedback_linearising"],
        2,
        &["controller.kind", "did you mean `feedback_linearizing`?"],
    ),
    case(
        "set unknown gait kind",
        "",
        &["--set", "gait.kind=eel"],
        2,
        &["gait.kind", "did you mean `eel_like`?"],
    ),
    case(
        "non-finite heading",
        "",
        &["--set", "initial.heading_deg=nan"],
        2,
        &["initial.heading_deg = nan", "finite number"],
    ),
    case(
        "non-finite position",
        "[initial]\npy = -inf\n",
        &[],
        2,
        &["case.toml:2", "initial.py = -inf", "finite number"],
    ),
    case(
        "link torque not a boolean",
        "",
        &["--set", "friction.link_torque=2"],
        2,
        &["friction.link_torque", "true or false"],
    ),
    // Solver failures: exit 1, the time and a likely cause.
    case(
        "step budget",
        "",
        &["--set", "solver.max_steps=50"],
        1,
        &["step budget", "t = ", "stiff"],
    ),
    case(
        "stiff gains",
        "",
        &[
            "--set",
            "controller.kp=1e14",
            "--set",
            "solver.max_steps=20000",
        ],
        1,
        &["t = ", "stiff"],
    ),
    // Arguments.
    case(
        "no scenario argument",
        "",
        &["--no-such-flag"],
        2,
        &["--no-such-flag"],
    ),
    // [guidance] (issue 12): each rule names its key.
    case(
        "guidance with the link form",
        "[guidance]\nkind = \"heading\"\n",
        &[],
        2,
        &[
            "case.toml:2",
            "guidance.kind",
            "gait.applied_to = \"joints\"",
            "cancels",
        ],
    ),
    case(
        "one waypoint",
        "[gait]\napplied_to = \"joints\"\n[guidance]\nkind = \"path\"\nwaypoints = [[0.0, 0.0]]\n",
        &[],
        2,
        &["case.toml:5", "guidance.waypoints", "at least two waypoints"],
    ),
    case(
        "no waypoints",
        "",
        &["--set", "gait.applied_to=\"joints\"", "--set", "guidance.kind=\"path\""],
        2,
        &["guidance.waypoints", "at least two waypoints", "got 0"],
    ),
    case(
        "repeated waypoint",
        "[gait]\napplied_to = \"joints\"\n[guidance]\nkind = \"path\"\nwaypoints = [[0, 0], [1, 1], [1, 1]]\n",
        &[],
        2,
        &["case.toml:5", "guidance.waypoints", "waypoints 1 and 2 are equal"],
    ),
    case(
        "non-finite waypoint",
        "[gait]\napplied_to = \"joints\"\n[guidance]\nkind = \"path\"\nwaypoints = [[0, 0], [nan, 1]]\n",
        &[],
        2,
        &["case.toml:5", "guidance.waypoints", "waypoint 1", "non-finite"],
    ),
    case(
        "waypoint of three coordinates",
        "[gait]\napplied_to = \"joints\"\n[guidance]\nkind = \"path\"\nwaypoints = [[0, 0], [1, 1, 1]]\n",
        &[],
        2,
        &["case.toml", "line 5", "waypoints"],
    ),
    case(
        "zero lookahead",
        "",
        &["--set", "guidance.lookahead=0"],
        2,
        &["guidance.lookahead = 0", "> 0"],
    ),
    case(
        "negative heading gain",
        "[guidance]\nheading_gain = -1\n",
        &[],
        2,
        &["case.toml:2", "guidance.heading_gain = -1", "≥ 0"],
    ),
    case(
        "zero largest offset",
        "",
        &["--set", "guidance.max_offset_deg=0"],
        2,
        &["guidance.max_offset_deg = 0", "> 0 and < 90"],
    ),
    case(
        "largest offset of 90 degrees",
        "",
        &["--set", "guidance.max_offset_deg=90"],
        2,
        &["guidance.max_offset_deg = 90", "> 0 and < 90"],
    ),
    case(
        "non-finite heading reference",
        "",
        &["--set", "guidance.heading_deg=inf"],
        2,
        &["guidance.heading_deg = inf", "finite number"],
    ),
    case(
        "unknown guidance kind",
        "",
        &["--set", "guidance.kind=\"line\""],
        2,
        &["guidance.kind", "\"none\", \"heading\", \"path\" or \"integral_path\""],
    ),
    // The world, the actuator stage, joint stops and ILOS: NaN, infinite
    // and absurd-but-finite values, in the file and through --set.
    case(
        "lattice spacing nan",
        "[obstacles.lattice]\nspacing = nan\nradius = 0.05\nx = [-1.0, 3.0]\ny = [0.2, 0.8]\n",
        &[],
        2,
        &["case.toml", "obstacles.lattice.spacing", "finite number > 0"],
    ),
    case(
        "lattice of countless pegs",
        "[obstacles.lattice]\nspacing = 0.3\nradius = 0.05\nx = [-1.0, 3.0]\ny = [0.2, 0.8]\n",
        &["--set", "obstacles.lattice.spacing=1e-300"],
        2,
        &["obstacles.lattice.spacing", "at most"],
    ),
    case(
        "lattice box of infinite size",
        "[obstacles.lattice]\nspacing = 0.3\nradius = 0.05\nx = [-1.0, 3.0]\ny = [0.2, 0.8]\n",
        &["--set", "obstacles.lattice.x=[-1e308, 1e308]"],
        2,
        &["obstacles.lattice.spacing", "at most"],
    ),
    case(
        "infinite peg radius",
        "[[obstacle]]\ncenter = [0.8, 0.5]\nradius = inf\n",
        &[],
        2,
        &["case.toml", "obstacle.0.radius", "finite number > 0"],
    ),
    case(
        "peg centre nan",
        "[[obstacle]]\ncenter = [0.8, 0.5]\nradius = 0.05\n",
        &["--set", "obstacle.0.center=[nan, 0.5]"],
        2,
        &["obstacle.0.center", "finite"],
    ),
    case(
        "wall normal of zeros",
        "[[wall]]\npoint = [0.0, -0.12]\nnormal = [0.0, 0.0]\n",
        &[],
        2,
        &["case.toml", "wall.0.normal", "not both 0"],
    ),
    case(
        "wall point infinite",
        "[[wall]]\npoint = [0.0, -0.12]\nnormal = [0.0, 1.0]\n",
        &["--set", "wall.0.point=[0.0, -inf]"],
        2,
        &["wall.0.point", "finite"],
    ),
    case(
        "contact stiffness infinite",
        "[[wall]]\npoint = [0.0, -0.12]\nnormal = [0.0, 1.0]\n",
        &["--set", "contact.stiffness=inf"],
        2,
        &["contact.stiffness", "at most 1e9"],
    ),
    case(
        "contact damping absurd",
        "[[wall]]\npoint = [0.0, -0.12]\nnormal = [0.0, 1.0]\n",
        &["--set", "contact.damping=1e300"],
        2,
        &["contact.damping", "at most 1000"],
    ),
    case(
        "contact friction absurd",
        "[[wall]]\npoint = [0.0, -0.12]\nnormal = [0.0, 1.0]\n[contact]\nfriction = 1e6\n",
        &[],
        2,
        &["case.toml", "contact.friction", "at most 10"],
    ),
    case(
        "slope nan",
        "",
        &["--set", "terrain.slope_deg=nan"],
        2,
        &["terrain.slope_deg", "< 90"],
    ),
    case(
        "downhill direction infinite",
        "[terrain]\nslope_deg = 3.0\ndownhill_deg = -inf\n",
        &[],
        2,
        &["case.toml", "terrain.downhill_deg", "finite"],
    ),
    case(
        "patch friction absurd",
        "[[terrain.patch]]\nshape = \"rectangle\"\nx = [1.5, 2.5]\ny = [-10.0, 10.0]\nmodel = \"coulomb\"\nmu_t = 0.02\nmu_n = 1e300\n",
        &[],
        2,
        &["case.toml", "terrain.patch.0.mu_n", "at most 10"],
    ),
    case(
        "patch box nan",
        "[[terrain.patch]]\nshape = \"rectangle\"\nx = [1.5, 2.5]\ny = [-10.0, 10.0]\n",
        &["--set", "terrain.patch.0.x=[nan, 2.5]"],
        2,
        &["terrain.patch.0.x"],
    ),
    case(
        "ground Coulomb coefficient absurd",
        "",
        &["--set", "friction.mu_n=1e6"],
        2,
        &["friction.mu_n", "at most 10"],
    ),
    case(
        "stall torque nan",
        "",
        &["--set", "actuator.stall_torque=nan"],
        2,
        &["actuator.stall_torque", "finite number > 0"],
    ),
    case(
        "no-load speed infinite",
        "[actuator]\nstall_torque = 1.0\nno_load_speed = inf\n",
        &[],
        2,
        &["case.toml", "actuator.no_load_speed"],
    ),
    case(
        "power limit nan",
        "",
        &["--set", "actuator.max_power=nan"],
        2,
        &["actuator.max_power"],
    ),
    case(
        "torque lag absurdly short",
        "",
        &["--set", "actuator.time_constant=1e-300"],
        2,
        &["actuator.time_constant", "1e-4"],
    ),
    case(
        "torque lag infinite",
        "[actuator]\ntime_constant = inf\n",
        &[],
        2,
        &["case.toml", "actuator.time_constant", "86400"],
    ),
    case(
        "joint stop angle nan",
        "",
        &["--set", "joints.max_angle_deg=nan"],
        2,
        &["joints.max_angle_deg", "< 180"],
    ),
    case(
        "joint stop stiffness absurd",
        "[joints]\nmax_angle_deg = 40.0\nstop_stiffness = 1e300\n",
        &[],
        2,
        &["case.toml", "joints.stop_stiffness", "at most"],
    ),
    case(
        "joint stop damping infinite",
        "[joints]\nmax_angle_deg = 40.0\n",
        &["--set", "joints.stop_damping=inf"],
        2,
        &["joints.stop_damping", "at most"],
    ),
    case(
        "ILOS gain infinite",
        "[gait]\napplied_to = \"joints\"\n[guidance]\nkind = \"integral_path\"\nwaypoints = [[0.0, 0.0], [3.0, 0.2]]\nintegral_gain = inf\n",
        &[],
        2,
        &["case.toml", "guidance.integral_gain", "finite number > 0"],
    ),
    case(
        "ILOS gain nan",
        "[gait]\napplied_to = \"joints\"\n[guidance]\nkind = \"integral_path\"\nwaypoints = [[0.0, 0.0], [3.0, 0.2]]\n",
        &["--set", "guidance.integral_gain=nan"],
        2,
        &["guidance.integral_gain"],
    ),
];

#[test]
fn every_bad_input_is_refused_cleanly() {
    assert!(CASES.len() >= 30);
    let dir = scratch("table");
    let out = dir.join("out.csv");
    let scenario = dir.join("case.toml");
    let mut failures = Vec::new();
    for c in CASES {
        std::fs::write(&out, PRECIOUS).unwrap();
        std::fs::write(&scenario, c.scenario).unwrap();
        let before = listing(&dir);
        let mut args = vec!["run", "case.toml", "-o", "out.csv"];
        args.extend_from_slice(c.args);
        let o = snake_cli(&args, &dir);
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        let mut problems = Vec::new();
        if o.status.code() != Some(c.code) {
            problems.push(format!("exit code {:?}, want {}", o.status.code(), c.code));
        }
        for needle in c.needles {
            if !stderr.contains(needle) {
                problems.push(format!("message lacks `{needle}`"));
            }
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            problems.push("panicked".into());
        }
        if std::fs::read_to_string(&out).unwrap() != PRECIOUS {
            problems.push("existing output changed".into());
        }
        if listing(&dir) != before {
            problems.push(format!("files changed: {:?}", listing(&dir)));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {}\n  stderr: {}",
                c.name,
                problems.join("; "),
                stderr.trim()
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "{} bad inputs mishandled:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn bad_paths_are_refused_before_simulating() {
    let dir = scratch("paths");
    let out = dir.join("out.csv");
    std::fs::write(&out, PRECIOUS).unwrap();
    std::fs::write(dir.join("latin1.toml"), b"[robot]\nlinks = 5 # \xe9\n").unwrap();
    std::fs::create_dir(dir.join("sub")).unwrap();
    let paper = repo().join("configs/paper.toml");
    let paper = paper.to_str().unwrap();
    let mut cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", "missing.toml", "-o", "out.csv"], "missing.toml"),
        (vec!["run", "sub", "-o", "out.csv"], "sub"),
        (vec!["run", "latin1.toml", "-o", "out.csv"], "UTF-8"),
        (
            vec!["run", paper, "-o", "no/such/dir/out.csv"],
            "no/such/dir",
        ),
        (vec!["run", paper, "-o", "sub"], "directory"),
        (vec!["run", paper, "-o", "/proc/snake-out.csv"], "/proc"),
    ];
    // An endless "file": refused after the input limit, not read until
    // memory runs out.
    if Path::new("/dev/zero").exists() {
        cases.push((vec!["run", "/dev/zero", "-o", "out.csv"], "8 MiB"));
        cases.push((vec!["sweep", "/dev/zero", "-o", "out.csv"], "8 MiB"));
    }
    for (mut args, needle) in cases {
        let before = listing(&dir);
        // A one-step budget: had the run simulated before checking its
        // paths, it would fail with exit 1 and "step budget", not exit 2
        // and the path. (`sweep` takes no --set; its file is refused first.)
        if args[0] == "run" {
            args.extend(["--set", "solver.max_steps=1"]);
        }
        let o = snake_cli(&args, &dir);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: message lacks `{needle}`: {stderr}"
        );
        assert_eq!(listing(&dir), before, "{args:?} changed the directory");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), PRECIOUS);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_file() {
    let dir = scratch("interrupt");
    let out = dir.join("out.csv");
    std::fs::write(&out, PRECIOUS).unwrap();
    let paper = repo().join("configs/paper.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_snake-cli"))
        .args([
            "run",
            paper.to_str().unwrap(),
            "-o",
            "out.csv",
            "--set",
            "simulation.duration=1e6",
            "--set",
            "simulation.output_interval=1",
            "--set",
            "solver.max_steps=1000000000",
        ])
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is under way (its temporary file exists).
    let deadline = Instant::now() + Duration::from_secs(60);
    while listing(&dir).len() < 2 {
        assert!(Instant::now() < deadline, "the run never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert_eq!(
        listing(&dir),
        vec!["out.csv".to_string()],
        "a temporary file was left"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), PRECIOUS);
    let _ = std::fs::remove_dir_all(&dir);
}
