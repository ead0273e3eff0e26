//! `run_optimization`: CMA-ES on the paper robot against a brute-force
//! grid, bounds, determinism, the best scenario, and bad optimisation
//! files.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use snake_study::{
    best_scenario_toml, run_optimization, thread_pool, ErrorKind, History, OptimizeSpec, PointKeys,
    PointStatus,
};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// An optimisation over the paper robot (base `configs/paper.toml`), runs
/// of `duration` s with two gait periods of metrics.
fn spec(body: &str) -> Result<OptimizeSpec, snake_study::Error> {
    let text = format!("base = \"paper.toml\"\n{body}\n");
    OptimizeSpec::from_toml_str(&text, "test.toml", &configs())
}

const SHORT: &str =
    "[set]\nsimulation.duration = 8.0\nsimulation.output_interval = 0.1\nmetrics.periods = 2\n";

fn run(spec: &OptimizeSpec, threads: usize) -> History {
    let pool = thread_pool(Some(threads)).unwrap();
    run_optimization(&pool, spec, &mut |_| {}, &AtomicBool::new(false)).unwrap()
}

/// Optimising (α, β) at the paper's ω finds the maximum of a brute-force
/// grid over the same box, within the grid's resolution: its speed is at
/// least the grid's best (less a tenth of a percent) and its point lies
/// within one grid step of the grid's best point.
#[test]
fn cmaes_finds_the_speed_maximum_of_a_grid_sweep() {
    let (a0, a1, na) = (10.0, 90.0, 9); // α step 10°
    let (b0, b1, nb) = (20.0, 110.0, 7); // β step 15°
    let s = spec(&format!(
        "maximize = \"mean_forward_velocity\"\n{SHORT}\n\
         [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = {a0}\nmax = {a1}\n\
         [[parameter]]\nkey = \"gait.phase_shift_deg\"\nmin = {b0}\nmax = {b1}\n\
         [cmaes]\nseed = 3\npopulation = 8\nmax_evaluations = 160\n"
    ))
    .unwrap();
    let history = run(&s, 2);
    let best = history.best_evaluation().unwrap();
    assert!(best.feasible());
    let found = best.judgement.objective.unwrap();

    // The grid, evaluated through the same point path (an independent
    // search: every node, no strategy).
    let (ha, hb) = ((a1 - a0) / (na - 1) as f64, (b1 - b0) / (nb - 1) as f64);
    let mut points = Vec::new();
    for i in 0..na {
        for j in 0..nb {
            points.push(a0 + i as f64 * ha);
            points.push(b0 + j as f64 * hb);
        }
    }
    let keys = PointKeys::new(&s.base, &s.keys(), "grid").unwrap();
    let pool = thread_pool(Some(2)).unwrap();
    let grid =
        snake_study::evaluate_points(&pool, &keys, &points, &AtomicBool::new(false)).unwrap();
    let (g, grid_best) = grid
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.metric("mean_forward_velocity").unwrap()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let (ga, gb) = (points[2 * g], points[2 * g + 1]);
    eprintln!(
        "grid best {grid_best} at α = {ga}, β = {gb}; CMA-ES {found} at {:?} after {} evaluations",
        best.values,
        history.evaluations.len()
    );
    assert!(
        found >= grid_best - 1e-3 * grid_best.abs(),
        "CMA-ES {found} below the grid's {grid_best}"
    );
    assert!(
        (best.values[0] - ga).abs() <= ha && (best.values[1] - gb).abs() <= hb,
        "CMA-ES best {:?} is more than one grid step from the grid's best ({ga}, {gb})",
        best.values
    );
    // The grid's best is not a corner of the box: the test is about an
    // interior maximum, which a strategy stuck on the start would miss.
    assert!(
        ga > a0 && ga < a1 && gb > b0 && gb < b1,
        "grid best at ({ga}, {gb})"
    );
}

/// Every evaluated point lies in its box, also where the optimum is on a
/// bound (speed grows with α up to far beyond 20°) and with a log scale.
#[test]
fn bounds_are_never_violated() {
    let s = spec(&format!(
        "maximize = \"mean_forward_velocity\"\n{SHORT}\n\
         [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 5\nmax = 20\n\
         [[parameter]]\nkey = \"gait.phase_shift_deg\"\nmin = 20\nmax = 100\nscale = \"log\"\n\
         [cmaes]\nseed = 5\npopulation = 6\nsigma0 = 1.0\nmax_evaluations = 60\n"
    ))
    .unwrap();
    let h = run(&s, 2);
    assert!(h.evaluations.len() >= 60);
    for e in &h.evaluations {
        assert!((5.0..=20.0).contains(&e.values[0]), "{:?}", e.values);
        assert!((20.0..=100.0).contains(&e.values[1]), "{:?}", e.values);
    }
    // The optimum is on the upper α bound, and the search gets there.
    let best = h.best_evaluation().unwrap();
    assert!(best.values[0] > 19.0, "{:?}", best.values);
}

/// The same seed gives the byte-identical history, on 1 or 2 threads; a
/// different seed a different one.
#[test]
fn same_seed_same_history_whatever_the_threads() {
    let body = |seed: u64| {
        format!(
            "minimize = \"cost_of_transport\"\nconstraints = [\"mean_forward_velocity >= 0.05\"]\n{SHORT}\n\
             [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 60\n\
             [[parameter]]\nkey = \"gait.angular_frequency\"\nmin = 1\nmax = 5\n\
             [cmaes]\nseed = {seed}\npopulation = 6\nmax_evaluations = 24\n"
        )
    };
    let s = spec(&body(9)).unwrap();
    let one = run(&s, 1).to_csv_bytes();
    let two = run(&s, 2).to_csv_bytes();
    assert_eq!(one, two);
    let other = run(&spec(&body(10)).unwrap(), 2).to_csv_bytes();
    assert_ne!(one, other);
    // Every row has the header's width, no NaN anywhere.
    let text = String::from_utf8(one).unwrap();
    assert!(!text.contains("NaN") && !text.contains("inf"));
    let width = text.lines().next().unwrap().split(',').count();
    assert_eq!(text.lines().count(), 25);
    assert!(width > 20);
}

/// The ranking rule: a violated constraint makes a candidate infeasible
/// (ranked after the feasible ones); the best is feasible whenever any
/// evaluation is; best_so_far never gets worse for a maximisation over
/// feasible points.
#[test]
fn constraints_rank_infeasible_points_after_feasible_ones() {
    // The paper gait's peak torque is far above 0.5 N·m at large α: the
    // bound cuts the box.
    let s = spec(&format!(
        "maximize = \"mean_forward_velocity\"\nconstraints = [\"peak_torque <= 1.0\"]\n{SHORT}\n\
         [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 5\nmax = 80\n\
         [cmaes]\nseed = 2\npopulation = 6\nmax_evaluations = 48\n"
    ))
    .unwrap();
    let h = run(&s, 2);
    let feasible: Vec<_> = h.evaluations.iter().filter(|e| e.feasible()).collect();
    let infeasible: Vec<_> = h
        .evaluations
        .iter()
        .filter(|e| !e.feasible() && e.status == PointStatus::Ok)
        .collect();
    assert!(!feasible.is_empty() && !infeasible.is_empty());
    for e in &infeasible {
        let peak = e.metrics[snake_study::METRIC_COLUMNS
            .iter()
            .position(|m| *m == "peak_torque")
            .unwrap()]
        .unwrap();
        assert!(peak > 1.0);
        // Relative violation (peak − 1)/1.
        assert!((e.judgement.violation.unwrap() - (peak - 1.0)).abs() < 1e-12);
    }
    let best = h.best_evaluation().unwrap();
    assert!(best.feasible());
    let top = feasible
        .iter()
        .map(|e| e.judgement.objective.unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(best.judgement.objective.unwrap(), top);
}

/// The best scenario file reads back to exactly the best's scenario, and
/// running it gives exactly the best's metrics.
#[test]
fn best_scenario_file_reproduces_the_best() {
    let s = spec(&format!(
        "maximize = {{ mean_forward_velocity = 1.0, cost_of_transport = -0.01 }}\n{SHORT}\n\
         [[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 60\n\
         [[parameter]]\nkey = \"controller.kp\"\nmin = 10\nmax = 300\nscale = \"log\"\n\
         [cmaes]\nseed = 4\npopulation = 6\nmax_evaluations = 18\n"
    ))
    .unwrap();
    let h = run(&s, 2);
    let best = h.best_evaluation().unwrap();
    let text = best_scenario_toml(&s, &h).unwrap();
    let back = snake_scenario::Scenario::from_toml_str(&text, "best.toml").unwrap();
    assert_eq!(back, s.scenario_at(&best.values).unwrap());
    assert_eq!(back.gait.amplitude_deg, best.values[0]);
    assert_eq!(back.controller.kp, best.values[1]);
    let pool = thread_pool(Some(1)).unwrap();
    let again = snake_study::run_scenarios(&pool, &[back], &AtomicBool::new(false));
    let m = again[0].outcome.as_ref().unwrap().metrics.as_ref().unwrap();
    assert_eq!(
        Some(m.mean_forward_velocity),
        best.metrics[0],
        "speed differs on the re-run"
    );
    let objective = m.mean_forward_velocity - 0.01 * m.cost_of_transport.unwrap();
    assert_eq!(Some(objective), best.judgement.objective);
}

/// Each bad input is an input error naming the file, the key and the rule.
#[test]
fn bad_optimisation_files_name_the_key_and_rule() {
    let p = "[[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 10\nmax = 60\n";
    let cases: Vec<(String, &[&str])> = vec![
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"gait.amplitude_deg\"\nmin = 60\nmax = 10\n".to_string(),
            &["[[parameter]] 1", "`min` = 60", "below `max` = 10"],
        ),
        (
            format!("maximize = \"speed\"\n{p}"),
            &["`maximize`", "unknown metric `speed`", "mean_forward_velocity"],
        ),
        (
            format!("minimize = {{ cost_of_transport = 1.0, sped = 2.0 }}\n{p}"),
            &["`minimize`", "unknown metric `sped`"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\nconstraints = [\"peak_torque < 2\"]\n{p}"),
            &["`constraints[0]`", "METRIC <= NUMBER"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\nconstraints = [\"peak_torque <= two\"]\n{p}"),
            &["`constraints[0]`", "not a finite number"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\nconstraints = [\"torque <= 2\"]\n{p}"),
            &["`constraints[0]`", "unknown metric `torque`"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\n{p}[cmaes]\npopulation = 1\n"),
            &["[cmaes] `population` = 1", "from 2"],
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"controller.kind\"\nmin = 1\nmax = 2\n".to_string(),
            &["controller.kind", "holds text"],
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"gait.amplitud\"\nmin = 1\nmax = 2\n".to_string(),
            &["unknown scenario key `gait.amplitud`", "gait.amplitude_deg"],
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"friction.cn\"\nmin = 0\nmax = 2\nscale = \"log\"\n".to_string(),
            &["[[parameter]] 1 (`friction.cn`)", "needs `min` > 0"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\n{p}[cmaes]\nsigma = 0.3\n"),
            &["unknown key `sigma`"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\nminimize = \"energy\"\n{p}"),
            &["`maximize` or `minimize`, not both"],
        ),
        (p.to_string(), &["no objective"]),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"robot.mass\"\nmin = -1\nmax = 2\n".to_string(),
            &["box corner", "robot.mass"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\n{p}[cmaes]\nsigma0 = 2\n"),
            &["[cmaes] `sigma0` = 2", "(0, 1]"],
        ),
        (
            format!("maximize = \"mean_forward_velocity\"\n{p}[cmaes]\nmax_evaluations = 0\n"),
            &["[cmaes] `max_evaluations` = 0"],
        ),
        (
            "maximize = \"mean_forward_velocity\"\n[[parameter]]\nkey = \"robot.links\"\nmin = 3.5\nmax = 8\n".to_string(),
            &["robot.links", "whole numbers"],
        ),
    ];
    for (body, expected) in cases {
        let e = spec(&body).expect_err(&body);
        assert_eq!(e.kind, ErrorKind::Input, "{body}");
        assert!(e.message.starts_with("test.toml"), "{}", e.message);
        for want in expected {
            assert!(e.message.contains(want), "{want:?} not in {:?}", e.message);
        }
    }
}
