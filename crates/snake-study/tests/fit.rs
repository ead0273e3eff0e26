//! `run_fit`: known parameters recovered from synthetic measured
//! trajectories (noise-free to 1e-6; noisy within the reported standard
//! errors, which shrink as 1/√N), and bad fit files refused with the key
//! or column named.
//!
//! The "measured" data are made here, independently of the fit's own
//! residual path: the scenario is run by `snake_scenario::run::run_scenario`
//! on its regular output grid, with tighter solver tolerances (1e-11) than
//! the fit's (1e-8), and the columns are read from the observations by
//! name; noise comes from this file's own generator.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use snake_core::Observation;
use snake_io::record::column_names;
use snake_io::record::TableRow;
use snake_scenario::run::{run_scenario, RunOptions};
use snake_scenario::Scenario;
use snake_study::rng::SplitMix64;
use snake_study::{run_fit, thread_pool, ErrorKind, FitResult, FitSpec};

/// A fresh directory for one test's files.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("snake-fit-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The paper robot for `duration` s, with `sets` applied.
fn scenario(duration: f64, interval: f64, sets: &[(&str, f64)]) -> Scenario {
    let mut s = Scenario::paper();
    s.simulation.duration = duration;
    s.simulation.output_interval = interval;
    let o: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v:?}")).collect();
    s.with_overrides_str(&o, "test").unwrap()
}

/// The truth's trajectory on its own regular grid, solver at 1e-11.
fn truth(duration: f64, interval: f64, sets: &[(&str, f64)]) -> Vec<Observation> {
    let mut all: Vec<(&str, f64)> = vec![("solver.rtol", 1e-11), ("solver.atol", 1e-13)];
    all.extend_from_slice(sets);
    let s = scenario(duration, interval, &all)
        .into_valid("truth")
        .unwrap();
    let mut obs = Vec::new();
    run_scenario(&s, &RunOptions::default(), &mut obs).unwrap();
    obs
}

/// A standard normal deviate (Box–Muller).
fn normal(rng: &mut SplitMix64) -> f64 {
    let u1 = rng.next_f64().max(1e-300);
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Writes `t` and `columns` of `obs` as CSV, every `stride`-th sample,
/// with N(0, σ²) noise per column (`scale` multiplies the value written,
/// e.g. to degrees), cells of every `drop`-th row left empty in the first
/// column and the row after it removed.
#[allow(clippy::too_many_arguments)]
fn write_data(
    path: &Path,
    obs: &[Observation],
    columns: &[&str],
    sigma: &[f64],
    scale: &[f64],
    seed: u64,
    stride: usize,
    drop: Option<usize>,
) {
    let names = column_names(obs[0].theta.len());
    let idx: Vec<usize> = columns
        .iter()
        .map(|c| names.iter().position(|n| n == c).unwrap())
        .collect();
    let mut rng = SplitMix64::new(seed);
    let mut text = format!("t,{}\n", columns.join(","));
    for (k, o) in obs.iter().enumerate().step_by(stride) {
        let row: Vec<f64> = o.row_values().collect();
        let noisy: Vec<String> = idx
            .iter()
            .enumerate()
            .map(|(c, &i)| format!("{:?}", (row[i] + sigma[c] * normal(&mut rng)) * scale[c]))
            .collect();
        let line = k / stride;
        match drop {
            Some(d) if line % d == d - 1 => {
                // A missing cell in the first column.
                let mut cells = noisy.clone();
                cells[0] = String::new();
                text.push_str(&format!("{:?},{}\n", o.t, cells.join(",")));
            }
            Some(d) if line.is_multiple_of(d) && line > 0 => {} // an absent row
            _ => text.push_str(&format!("{:?},{}\n", o.t, noisy.join(","))),
        }
    }
    std::fs::write(path, text).unwrap();
}

/// Writes `obs`'s CM (`px`, `py`) without noise, every sample, as
/// `dir/data.csv`.
fn write_clean_cm(dir: &Path, obs: &[Observation]) {
    write_data(
        &dir.join("data.csv"),
        obs,
        &["px", "py"],
        &[0.0; 2],
        &[1.0; 2],
        1,
        1,
        None,
    );
}

/// Writes the base scenario (the paper robot, ct and cn at a start away
/// from the truth) and the fit file.
fn write_fit(dir: &Path, duration: f64, body: &str) -> PathBuf {
    let base = scenario(
        duration,
        0.05,
        &[("friction.ct", 0.8), ("friction.cn", 2.0)],
    );
    std::fs::write(dir.join("base.toml"), base.to_toml_string()).unwrap();
    let path = dir.join("fit.toml");
    std::fs::write(
        &path,
        format!("base = \"base.toml\"\ndata = \"data.csv\"\n{body}"),
    )
    .unwrap();
    path
}

const FRICTION: &str = "[[parameter]]\nkey = \"friction.ct\"\nmin = 0.05\nmax = 5.0\nscale = \"log\"\n\n[[parameter]]\nkey = \"friction.cn\"\nmin = 0.3\nmax = 30.0\nscale = \"log\"\n";

fn fit(path: &Path) -> FitResult {
    let spec = FitSpec::from_file(path).unwrap();
    let pool = thread_pool(Some(2)).unwrap();
    run_fit(&pool, &spec, &mut |_| {}, &AtomicBool::new(false)).unwrap()
}

/// Noise-free CM positions and two link angles of the paper robot with
/// ct = 0.5, cn = 3: the fit from (0.8, 2.0) recovers both to 1e-6
/// (relative), with a time offset given and a missing cell and absent rows
/// in the data.
#[test]
fn noise_free_data_recovers_the_parameters_to_1e_6() {
    let d = dir("exact");
    let obs = truth(4.0, 0.02, &[("friction.ct", 0.5), ("friction.cn", 3.0)]);
    write_data(
        &d.join("data.csv"),
        &obs,
        &["px", "py", "theta_1", "theta_5"],
        &[0.0; 4],
        &[1.0, 1.0, 180.0 / std::f64::consts::PI, 1.0],
        1,
        1,
        Some(17),
    );
    let path = write_fit(
        &d,
        4.0,
        &format!(
            "columns = [\"t\", \"px\", \"py\", \"theta_1\", \"theta_5\"]\nunits = {{ theta_1 = \"deg\" }}\n{FRICTION}"
        ),
    );
    let r = fit(&path);
    eprintln!("{}", r.summary_lines().join("\n"));
    let ct = r.estimates[0];
    let cn = r.estimates[1];
    assert!((ct / 0.5 - 1.0).abs() < 1e-6, "ct = {ct}");
    assert!((cn / 3.0 - 1.0).abs() < 1e-6, "cn = {cn}");
    assert!(r.simulations > 3);
}

/// The number of `reps` noisy data sets (σ = 2 mm on px, py; 0.01 rad
/// on θ₃) whose true (ct, cn) both lie within 3 standard errors of the
/// estimates; the mean standard errors; the sample standard deviations of
/// the estimates.
fn coverage(reps: u64, stride: usize, tag: &str) -> (usize, [f64; 2], [f64; 2]) {
    let d = dir(tag);
    let obs = truth(3.0, 0.02, &[("friction.ct", 0.5), ("friction.cn", 3.0)]);
    let path = write_fit(
        &d,
        3.0,
        &format!("columns = [\"t\", \"px\", \"py\", \"theta_3\"]\n{FRICTION}"),
    );
    let mut inside = 0;
    let mut se = [0.0; 2];
    let mut estimates = [Vec::new(), Vec::new()];
    for seed in 0..reps {
        write_data(
            &d.join("data.csv"),
            &obs,
            &["px", "py", "theta_3"],
            &[0.002, 0.002, 0.01],
            &[1.0; 3],
            1000 + seed,
            stride,
            Some(23),
        );
        let r = fit(&path);
        let s0 = r.std_errors[0].unwrap();
        let s1 = r.std_errors[1].unwrap();
        se[0] += s0 / reps as f64;
        se[1] += s1 / reps as f64;
        estimates[0].push(r.estimates[0]);
        estimates[1].push(r.estimates[1]);
        if (r.estimates[0] - 0.5).abs() <= 3.0 * s0 && (r.estimates[1] - 3.0).abs() <= 3.0 * s1 {
            inside += 1;
        }
    }
    let spread = estimates.map(|e| {
        let m = e.iter().sum::<f64>() / e.len() as f64;
        (e.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (e.len() as f64 - 1.0)).sqrt()
    });
    (inside, se, spread)
}

/// In 20 seeded repetitions the truth lies within 3 standard errors in at
/// least 18; the reported standard errors match the scatter of the 20
/// estimates (ratio in [0.6, 1.6]: neither too small nor inflated); with 4
/// times the samples (a quarter of the spacing) the standard errors are
/// halved (1/√N, within 20 %).
#[test]
fn noisy_data_truth_within_three_standard_errors_and_errors_shrink_as_one_over_root_n() {
    let (inside, se_coarse, spread) = coverage(20, 4, "coverage");
    eprintln!("coverage {inside}/20, mean standard errors {se_coarse:?}, scatter {spread:?}");
    assert!(inside >= 18, "{inside}/20 inside 3 standard errors");
    for j in 0..2 {
        let ratio = spread[j] / se_coarse[j];
        assert!(
            (0.6..1.6).contains(&ratio),
            "parameter {j}: scatter / standard error = {ratio}"
        );
    }
    let (_, se_fine, _) = coverage(3, 1, "fine");
    for j in 0..2 {
        let ratio = se_coarse[j] / se_fine[j];
        eprintln!("parameter {j}: standard error ratio (N vs 4N) {ratio}");
        assert!((ratio / 2.0 - 1.0).abs() < 0.2, "ratio {ratio}");
    }
}

/// Bad fit files fail before anything runs, naming the key or column.
#[test]
fn bad_fit_files_name_the_key_or_column() {
    let d = dir("bad");
    let obs = truth(2.0, 0.05, &[]);
    write_clean_cm(&d, &obs);
    let good = format!("columns = [\"t\", \"px\", \"py\"]\n{FRICTION}");
    let cases: Vec<(String, &str)> = vec![
        (good.replace("\"py\"]", "\"pz\"]"), "`pz`"),
        (good.replace("\"py\"]", "\"theta_9\"]"), "`theta_9`"),
        (
            format!("time_span = [50.0, 60.0]\n{good}"),
            "no measured sample overlaps",
        ),
        (good.replace("min = 0.05", "min = 1.0"), "friction.ct"),
        (good.replace("friction.cn", "friction.cx"), "friction.cx"),
        (
            good.replace("\"py\"]", "\"py\"]\nunits = { px = \"deg\" }"),
            "units.px",
        ),
        (
            good.replace("\"py\"]", "\"py\"]\nnoise = { px = 0.1 }"),
            "`py`",
        ),
        (
            good.replace("\"py\"]", "\"py\"]\nnoise = { vt = 0.1 }"),
            "noise.vt",
        ),
        (
            good.replace("\"py\"]", "\"py\"]\ntime_offset = { min = 1.0, max = 0.5 }"),
            "time_offset",
        ),
        (
            good.replace("key = \"friction.ct\"", "key = \"robot.links\""),
            "robot.links",
        ),
    ];
    for (body, expect) in &cases {
        let path = write_fit(&d, 2.0, body);
        let e = FitSpec::from_file(&path).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Input, "{}", e.message);
        assert!(
            e.message.contains(expect),
            "expected {expect:?} in: {}",
            e.message
        );
    }
    // Non-monotone time.
    let text = std::fs::read_to_string(d.join("data.csv")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(5, 6);
    std::fs::write(d.join("data.csv"), lines.join("\n")).unwrap();
    let path = write_fit(&d, 2.0, &good);
    let e = FitSpec::from_file(&path).unwrap_err();
    assert!(
        e.message.contains("row 7") && e.message.contains("`t`"),
        "{}",
        e.message
    );
}

/// The data's clock starts 0.3 s before the simulation: with the offset
/// estimated in [0, 0.6] from 0.45, the fit recovers it and (ct, cn) from
/// noise-free data to 1e-6.
#[test]
fn an_estimated_time_offset_is_recovered() {
    let d = dir("offset");
    let obs = truth(4.0, 0.02, &[("friction.ct", 0.5), ("friction.cn", 3.0)]);
    write_data(
        &d.join("data.csv"),
        &obs,
        &["px", "py", "theta_2"],
        &[0.0; 3],
        &[1.0; 3],
        1,
        1,
        None,
    );
    let text = std::fs::read_to_string(d.join("data.csv")).unwrap();
    let shifted: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return l.to_string();
            }
            let (t, rest) = l.split_once(',').unwrap();
            format!("{:?},{rest}", t.parse::<f64>().unwrap() + 0.3)
        })
        .collect();
    std::fs::write(d.join("data.csv"), shifted.join("\n")).unwrap();
    let path = write_fit(
        &d,
        4.0,
        &format!(
            "columns = [\"t\", \"px\", \"py\", \"theta_2\"]\ntime_offset = {{ min = 0.0, max = 0.6, start = 0.45 }}\n{FRICTION}"
        ),
    );
    let r = fit(&path);
    eprintln!("{}", r.summary_lines().join("\n"));
    assert_eq!(r.names[2], "time_offset");
    assert!(
        (r.estimates[2] - 0.3).abs() < 1e-6,
        "offset {}",
        r.estimates[2]
    );
    assert!((r.estimates[0] / 0.5 - 1.0).abs() < 1e-6);
    assert!((r.estimates[1] / 3.0 - 1.0).abs() < 1e-6);
}

/// With the CMA-ES stage (40 evaluations) before Levenberg–Marquardt, a
/// truth far from the start (ct = 0.15, cn = 9 from 0.8, 2.0) is still
/// recovered to 1e-6, and the stage's evaluations are counted.
#[test]
fn the_cmaes_stage_runs_first_and_the_fit_still_converges() {
    let d = dir("cmaes");
    let obs = truth(3.0, 0.05, &[("friction.ct", 0.15), ("friction.cn", 9.0)]);
    write_clean_cm(&d, &obs);
    let path = write_fit(
        &d,
        3.0,
        &format!(
            "columns = [\"t\", \"px\", \"py\"]\n{FRICTION}\n[fit]\nglobal = \"cmaes\"\ncmaes_evaluations = 40\nseed = 3\n"
        ),
    );
    let mut stages = Vec::new();
    let spec = FitSpec::from_file(&path).unwrap();
    let pool = thread_pool(Some(2)).unwrap();
    let r = run_fit(
        &pool,
        &spec,
        &mut |p| stages.push(p.stage),
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(stages.first(), Some(&"cmaes"));
    assert_eq!(stages.last(), Some(&"lm"));
    assert!(r.simulations >= 40);
    assert!(
        (r.estimates[0] / 0.15 - 1.0).abs() < 1e-6,
        "{:?}",
        r.estimates
    );
    assert!(
        (r.estimates[1] / 9.0 - 1.0).abs() < 1e-6,
        "{:?}",
        r.estimates
    );
}

/// More bad input: a run setting as a parameter, a column with every
/// sample missing, values of the wrong length for the scenario or the
/// simulated columns (errors, no panic).
#[test]
fn run_settings_empty_columns_and_wrong_lengths_are_errors() {
    let d = dir("bad2");
    let obs = truth(2.0, 0.05, &[]);
    write_clean_cm(&d, &obs);
    let good = format!("columns = [\"t\", \"px\", \"py\"]\n{FRICTION}");
    let path = write_fit(
        &d,
        2.0,
        &good.replace(
            "key = \"friction.ct\"\nmin = 0.05\nmax = 5.0\nscale = \"log\"",
            "key = \"simulation.duration\"\nmin = 1.0\nmax = 5.0",
        ),
    );
    let e = FitSpec::from_file(&path).unwrap_err();
    assert!(
        e.message.contains("simulation.duration") && e.message.contains("run setting"),
        "{}",
        e.message
    );
    let text = std::fs::read_to_string(d.join("data.csv")).unwrap();
    let blank: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                l.to_string()
            } else {
                let cells: Vec<&str> = l.split(',').collect();
                format!("{},{},", cells[0], cells[1])
            }
        })
        .collect();
    std::fs::write(d.join("data.csv"), blank.join("\n")).unwrap();
    let path = write_fit(&d, 2.0, &good);
    let e = FitSpec::from_file(&path).unwrap_err();
    assert!(
        e.message.contains("column `py` has no measured sample"),
        "{}",
        e.message
    );
    write_clean_cm(&d, &obs);
    let spec = FitSpec::from_file(&write_fit(&d, 2.0, &good)).unwrap();
    assert!(spec.scenario_at(&[0.5]).is_err());
    assert!(snake_study::simulate_columns(&spec, &[], &[0.1]).is_err());
    let cols = snake_study::simulate_columns(&spec, &[0.5, 3.0], &[0.0, 0.5, 1.0]).unwrap();
    assert_eq!(cols.len(), 2);
    assert_eq!(cols[0].len(), 3);
}

/// A joint gain and the friction together: kp = 100 N·m/rad with ct, cn
/// from joint angles and the CM (noise-free, start kp = 60), each to 1e-6.
#[test]
fn a_controller_gain_is_recovered_with_the_friction() {
    let d = dir("gain");
    let obs = truth(3.0, 0.02, &[("friction.ct", 0.5), ("friction.cn", 3.0)]);
    write_data(
        &d.join("data.csv"),
        &obs,
        &["px", "py", "phi_1", "phi_3"],
        &[0.0; 4],
        &[1.0; 4],
        1,
        1,
        None,
    );
    let path = write_fit(
        &d,
        3.0,
        &format!(
            "columns = [\"t\", \"px\", \"py\", \"phi_1\", \"phi_3\"]\n[set]\ncontroller.kp = 60.0\n\n{FRICTION}\n[[parameter]]\nkey = \"controller.kp\"\nmin = 10.0\nmax = 500.0\nscale = \"log\"\n"
        ),
    );
    let r = fit(&path);
    eprintln!("{}", r.summary_lines().join("\n"));
    for (est, truth) in r.estimates.iter().zip([0.5, 3.0, 100.0]) {
        assert!((est / truth - 1.0).abs() < 1e-6, "{:?}", r.estimates);
    }
}
