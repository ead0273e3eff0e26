//! Dormand–Prince against the stiff Rosenbrock method (Rodas5P) in one run
//! (issue 13): CPU time (median of interleaved repeats, this thread only,
//! so other load on a shared machine counts less), steps, right-hand-side
//! evaluations, Jacobians and LU factorisations, and the CM error against a
//! tight reference, sampled every 0.01 s on the dense output as the CLI
//! does; then the ratios, and where the Rosenbrock time goes.
//!
//!     cargo bench --bench stiff              # everything
//!     cargo bench --bench stiff -- paper     # one case: paper | stiff-gains | coulomb | links
//!     cargo bench --bench stiff -- paper 5   # … with 5 repeats (default 7)

mod common;

use std::hint::black_box;

use common::{moving_state, thread_cpu_seconds};
use snake_core::integrate::{
    dopri5_stiffness_estimate, tableau, AutoSwitch, DormandPrince, OdeSystem, Rosenbrock,
    SolverOptions, SolverStats, StepController, Stepper, Stiffness, StiffnessDetector,
    AUTO_H_LAMBDA, STIFF_H_LAMBDA,
};
use snake_scenario::Scenario;

/// How a run is integrated.
#[derive(Clone, Copy, Debug)]
enum Method {
    Dopri5,
    /// Rodas5P with one Jacobian for up to `reuse` steps. `structured`:
    /// the model as the CLI runs it, declaring its structure (q' = v: a
    /// half Jacobian and (n+2)×(n+2) solves; the CM position's zero
    /// columns skipped) and its analytic Jacobian; otherwise the model seen
    /// as an opaque system (every row, 2n+4 dense solves, finite
    /// differences) with only the CM columns declared, the best of the
    /// earlier implementation. `fd`: the structured model with its
    /// analytic Jacobian hidden (finite differences, as before it existed).
    Rodas5p {
        reuse: u32,
        structured: bool,
        fd: bool,
    },
    /// `solver.method = "auto"`: Dormand–Prince switching to Rodas5P.
    Auto,
}

impl Method {
    fn label(self) -> String {
        match self {
            Method::Dopri5 => "dopri5".into(),
            Method::Rodas5p {
                reuse,
                structured,
                fd,
            } => format!(
                "rodas5p{}{}{}",
                if structured { "" } else { " dense" },
                if structured && fd { " fd" } else { "" },
                if reuse > 1 {
                    format!(" J×{reuse}")
                } else {
                    String::new()
                }
            ),
            Method::Auto => "auto".into(),
        }
    }
}

/// The model through `dimension` and `rhs` only: no structure declared.
struct Opaque<'a>(&'a mut snake_core::SnakeModel);

impl OdeSystem for Opaque<'_> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.0.rhs(t, y, dydt)
    }
}

/// The model with its structure declared but its analytic Jacobian
/// hidden: Rodas5P takes finite differences.
struct FdOnly<'a>(&'a mut snake_core::SnakeModel);

impl OdeSystem for FdOnly<'_> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.0.rhs(t, y, dydt)
    }
    fn kinematic_split(&self) -> Option<usize> {
        self.0.kinematic_split()
    }
    fn is_independent_of(&self, index: usize) -> bool {
        self.0.is_independent_of(index)
    }
}

struct Run {
    track: Vec<(f64, f64)>,
    stats: SolverStats,
}

/// Integrates `scenario` over its duration and samples the CM every
/// `dt` on the dense output.
fn run(scenario: &Scenario, method: Method, options: SolverOptions, dt: f64) -> Run {
    let mut model = scenario.to_valid("bench").unwrap().build_model();
    let y0 = model.rest_state();
    let layout = model.layout();
    let t_end = scenario.simulation.duration;
    let samples = (t_end / dt).round() as usize;
    let mut track = Vec::with_capacity(samples + 1);
    let mut out = vec![0.0; y0.len()];
    macro_rules! drive {
        ($s:ident, $interp:expr) => {
            drive!($s, $interp, model)
        };
        ($s:ident, $interp:expr, $system:expr) => {{
            let mut k = 0usize;
            while k <= samples {
                let tk = (k as f64 * dt).min(t_end);
                if tk <= $s.t() {
                    $interp(&mut $s, tk, &mut out);
                    track.push((out[layout.px()], out[layout.py()]));
                    k += 1;
                } else {
                    $s.step(&mut $system, Some(t_end))
                        .expect("integration failed");
                }
            }
            $s.stats()
        }};
    }
    let stats = match method {
        Method::Dopri5 => {
            let mut s = DormandPrince::new(&model, 0.0, &y0, options).unwrap();
            drive!(s, |s: &mut DormandPrince, t, out: &mut [f64]| s
                .interpolate(t, out)
                .unwrap())
        }
        Method::Rodas5p {
            reuse,
            structured,
            fd,
        } => {
            if structured && fd {
                let mut system = FdOnly(&mut model);
                let mut s = Rosenbrock::new(&system, 0.0, &y0, options).unwrap();
                s.set_jacobian_reuse(reuse).unwrap();
                drive!(
                    s,
                    |s: &mut Rosenbrock, t, out: &mut [f64]| s.interpolate(t, out).unwrap(),
                    system
                )
            } else if structured {
                let mut s = Rosenbrock::new(&model, 0.0, &y0, options).unwrap();
                s.set_jacobian_reuse(reuse).unwrap();
                drive!(s, |s: &mut Rosenbrock, t, out: &mut [f64]| s
                    .interpolate(t, out)
                    .unwrap())
            } else {
                let mut opaque = Opaque(&mut model);
                let mut s = Rosenbrock::new(&opaque, 0.0, &y0, options).unwrap();
                s.set_jacobian_reuse(reuse).unwrap();
                s.set_independent_components(&[layout.px(), layout.py()])
                    .unwrap();
                drive!(
                    s,
                    |s: &mut Rosenbrock, t, out: &mut [f64]| s.interpolate(t, out).unwrap(),
                    opaque
                )
            }
        }
        Method::Auto => {
            let mut s = AutoSwitch::new(&model, 0.0, &y0, options).unwrap();
            drive!(s, |s: &mut AutoSwitch, t, out: &mut [f64]| s
                .interpolate(t, out)
                .unwrap())
        }
    };
    Run { track, stats }
}

fn max_distance(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p.0 - q.0).hypot(p.1 - q.1))
        .fold(0.0, f64::max)
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Nanoseconds per right-hand-side evaluation of the scenario's model.
fn rhs_ns(scenario: &Scenario) -> f64 {
    let mut model = scenario.to_valid("bench").unwrap().build_model();
    let y = moving_state(model.links());
    let mut dydt = vec![0.0; y.len()];
    let calls = 200_000;
    let mut times = Vec::new();
    for _ in 0..5 {
        let t0 = thread_cpu_seconds();
        for k in 0..calls {
            model.rhs(black_box(1e-6 * k as f64), black_box(&y), &mut dydt);
            black_box(dydt[0]);
        }
        times.push((thread_cpu_seconds() - t0) / calls as f64 * 1e9);
    }
    median(&mut times)
}

/// Nanoseconds per analytic Jacobian of the scenario's model (lower half,
/// as Rodas5P asks for it), or `None` where the model declines.
fn jacobian_ns(scenario: &Scenario) -> Option<f64> {
    let mut model = scenario.to_valid("bench").unwrap().build_model();
    let y = moving_state(model.links());
    let dim = y.len();
    let rows = dim / 2;
    let mut dydt = vec![0.0; dim];
    model.rhs(0.1, &y, &mut dydt);
    let (mut jac, mut dfdt) = (vec![0.0; dim * rows], vec![0.0; dim]);
    if !model.jacobian(0.1, &y, &dydt, rows, &mut jac, &mut dfdt) {
        return None;
    }
    let calls = (2_000_000 / (dim * dim)).max(200);
    let mut times = Vec::new();
    for _ in 0..5 {
        let t0 = thread_cpu_seconds();
        for k in 0..calls {
            model.jacobian(
                black_box(0.1 + 1e-6 * k as f64),
                black_box(&y),
                &dydt,
                rows,
                &mut jac,
                &mut dfdt,
            );
            black_box(jac[0]);
        }
        times.push((thread_cpu_seconds() - t0) / calls as f64 * 1e9);
    }
    Some(median(&mut times))
}

/// What the proposed `"auto"` rule sees on the scenario: when Hairer's
/// test on Dormand–Prince's steps declares stiffness, and h·ρ(J) along a
/// Rosenbrock run (the rule switches back below 3.25).
fn stiffness(scenario: &Scenario) {
    let options = scenario.solver_options();
    let mut model = scenario.to_valid("bench").unwrap().build_model();
    let y0 = model.rest_state();
    let n = y0.len();
    let t_end = scenario.simulation.duration;
    let mut dp = DormandPrince::new(&model, 0.0, &y0, options).unwrap();
    let mut hairer = StiffnessDetector::default();
    let mut detector = StiffnessDetector::new(AUTO_H_LAMBDA);
    let mut hairer_at = None;
    let mut estimates = Vec::new();
    let mut y_old = y0.clone();
    let mut k = vec![vec![0.0; n]; 7];
    let (mut arg, mut y6) = (vec![0.0; n], vec![0.0; n]);
    let mut stiff_at = None;
    while dp.t() < t_end {
        let t0 = dp.t();
        y_old.copy_from_slice(dp.y());
        dp.step(&mut model, Some(t_end)).unwrap();
        let h = dp.t() - t0;
        // Dormand–Prince's stages of that step, recomputed from y_old.
        model.rhs(t0, &y_old, &mut k[0]);
        for st in 1..7 {
            for i in 0..n {
                arg[i] = y_old[i] + h * (0..st).map(|j| tableau::A[st][j] * k[j][i]).sum::<f64>();
            }
            model.rhs(t0 + tableau::C[st] * h, &arg, &mut k[st]);
            if st == 5 {
                y6.copy_from_slice(&arg);
            }
        }
        let hl = dopri5_stiffness_estimate(h, &arg, &y6, &k[6], &k[5]);
        if dp.t() > 10.0 {
            estimates.extend(hl);
        }
        if hairer.observe(hl) == Stiffness::Stiff && hairer_at.is_none() {
            hairer_at = Some(dp.t());
        }
        if detector.observe(hl) == Stiffness::Stiff && stiff_at.is_none() {
            stiff_at = Some((dp.t(), dp.stats().accepted_steps));
        }
    }
    let mut ro = Rosenbrock::new(&model, 0.0, &y0, options).unwrap();
    let mut scratch = vec![0.0; 2 * n];
    let mut ratios = Vec::new();
    while ro.t() < t_end {
        ro.step(&mut model, Some(t_end)).unwrap();
        ratios.push(ro.stiffness_ratio(&mut scratch));
    }
    let below = ratios.iter().filter(|&&r| r < AUTO_H_LAMBDA).count();
    let med = median(&mut ratios);
    let n_est = estimates.len();
    estimates.sort_by(f64::total_cmp);
    if n_est > 0 {
        println!(
            "dopri5 h·λ estimates after 10 s: median {:.2}, 90th percentile {:.2}, max {:.2}; \
             Hairer's test (> {STIFF_H_LAMBDA}) fires {}",
            estimates[n_est / 2],
            estimates[n_est * 9 / 10],
            estimates[n_est - 1],
            hairer_at.map_or("never".into(), |t| format!("at t = {t:.3} s"))
        );
    }
    match stiff_at {
        Some((t, steps)) => {
            print!("auto rule (> {AUTO_H_LAMBDA}): stiff at t = {t:.3} s (step {steps}); ")
        }
        None => print!("auto rule (> {AUTO_H_LAMBDA}): never stiff; "),
    }
    println!(
        "rodas5p h·ρ(J): median {med:.1}, {below} of {} steps below {AUTO_H_LAMBDA}",
        ratios.len()
    );
}

fn case(name: &str, scenario: &Scenario, repeats: usize, tolerances: &[f64]) {
    let loose = scenario.solver_options();
    let tight = SolverOptions {
        rtol: 1e-11,
        atol: 1e-13,
        ..loose
    };
    let dt = scenario.simulation.output_interval;
    println!(
        "\n== {name}: {} s, rtol {:e}, atol {:e}, output every {dt} s ==",
        scenario.simulation.duration, loose.rtol, loose.atol
    );
    let reference = run(scenario, Method::Dopri5, tight, dt);
    println!(
        "reference: dopri5 at rtol 1e-11 ({} steps)",
        reference.stats.accepted_steps
    );
    // Other tolerances keep atol/rtol.
    let with_rtol = |rtol: f64| SolverOptions {
        rtol,
        atol: loose.atol * rtol / loose.rtol,
        ..loose
    };
    let plain = Method::Rodas5p {
        reuse: 1,
        structured: false,
        fd: true,
    };
    let skip = Method::Rodas5p {
        reuse: 1,
        structured: true,
        fd: false,
    };
    let fd = Method::Rodas5p {
        reuse: 1,
        structured: true,
        fd: true,
    };
    let auto = Method::Auto;
    let mut configs: Vec<(Method, SolverOptions)> = vec![
        (Method::Dopri5, loose),
        (plain, loose),
        (skip, loose),
        (auto, loose),
        (fd, loose),
    ];
    for rtol in tolerances {
        configs.push((skip, with_rtol(*rtol)));
    }
    for rtol in tolerances {
        configs.push((auto, with_rtol(*rtol)));
    }
    for reuse in [2, 4] {
        configs.push((
            Method::Rodas5p {
                reuse,
                structured: true,
                fd: false,
            },
            loose,
        ));
    }
    let mut times = vec![Vec::new(); configs.len()];
    let mut runs: Vec<Option<Run>> = configs.iter().map(|_| None).collect();
    // Interleaved rounds: a burst of load hits every method alike.
    for _ in 0..repeats {
        for (i, &(method, options)) in configs.iter().enumerate() {
            let t0 = thread_cpu_seconds();
            let r = run(scenario, method, options, dt);
            times[i].push(thread_cpu_seconds() - t0);
            runs[i] = Some(r);
        }
    }
    let ns = rhs_ns(scenario);
    let jac_ns = jacobian_ns(scenario);
    let dp_time = median(&mut times[0].clone());
    let dp_err = max_distance(&reference.track, &runs[0].as_ref().unwrap().track);
    println!("RHS evaluation: {ns:.0} ns (median of 5 × 200,000 calls)");
    match jac_ns {
        Some(j) => println!(
            "analytic Jacobian: {j:.0} ns = {:.1} RHS evaluations (finite differences: {} + 1)",
            j / ns,
            y_dim(scenario) - 2
        ),
        None => println!("analytic Jacobian: declined (finite differences)"),
    }
    println!(
        "{:<18} {:>7} {:>9} {:>6} {:>9} {:>6} {:>6} {:>10} {:>10} {:>7} {:>9} {:>9}",
        "method",
        "rtol",
        "time ms",
        "×dp",
        "steps",
        "rej",
        "jac",
        "LU",
        "RHS",
        "RHS/st",
        "CM err m",
        "RHS share"
    );
    let mut best: Option<(f64, usize)> = None;
    for (i, &(method, options)) in configs.iter().enumerate() {
        let r = runs[i].as_ref().unwrap();
        let t = median(&mut times[i]);
        let s = r.stats;
        let err = max_distance(&reference.track, &r.track);
        if i > 0 && err <= dp_err && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, i));
        }
        let rhs_time = s.rhs_evaluations as f64 * ns * 1e-9;
        println!(
            "{:<18} {:>7.0e} {:>9.3} {:>6.2} {:>9} {:>6} {:>6} {:>10} {:>10} {:>7.1} {:>9.2e} {:>8.0}%{}",
            method.label(),
            options.rtol,
            t * 1e3,
            dp_time / t,
            s.accepted_steps,
            s.rejected_steps,
            s.jacobian_evaluations,
            s.lu_decompositions,
            s.rhs_evaluations,
            s.rhs_evaluations as f64 / (s.accepted_steps + s.rejected_steps) as f64,
            err,
            100.0 * rhs_time / t,
            if err <= dp_err { "  (≤ dopri5's error)" } else { "" }
        );
        if matches!(method, Method::Auto) {
            println!(
                "{:<18} {} switches, {:.2} s of {} s on rodas5p",
                "", s.method_switches, s.stiff_time, scenario.simulation.duration
            );
        }
    }
    match best {
        Some((t, i)) => println!(
            "at equal accuracy (CM error ≤ dopri5's {dp_err:.2e} m): {} at rtol {:e} is {:.2}× faster \
             than dopri5 at rtol {:e}",
            configs[i].0.label(),
            configs[i].1.rtol,
            dp_time / t,
            loose.rtol
        ),
        None => println!("no Rosenbrock run reached dopri5's accuracy {dp_err:.2e} m"),
    }
    // The methods as `solver.method` names them, at the scenario's rtol.
    let ratio_of = |i: usize| dp_time / median(&mut times[i].clone());
    println!(
        "at rtol {:e}: stiff (rodas5p, as the CLI runs it) {:.2}× dopri5's speed, auto {:.2}×; \
         with finite-difference Jacobians {:.2}×, the dense solve with every row of J {:.2}×; \
         analytic against finite-difference Jacobians {:.2}×",
        loose.rtol,
        ratio_of(2),
        ratio_of(3),
        ratio_of(4),
        ratio_of(1),
        ratio_of(2) / ratio_of(4)
    );
    stiffness(scenario);
    // Where a Rosenbrock step's time goes, from the counts: the analytic
    // path (its Jacobians timed alone) and the finite differences.
    let n = y_dim(scenario) as f64;
    for (i, analytic) in [(2usize, jac_ns.is_some()), (4, false)] {
        let r = runs[i].as_ref().unwrap().stats;
        let t = median(&mut times[i]);
        let attempts = (r.accepted_steps + r.rejected_steps) as f64;
        let jacobians = r.jacobian_evaluations as f64;
        // Finite differences: two columns (px, py) skipped, plus ∂f/∂t.
        let (jac_rhs, jac_time, how) = if analytic {
            (
                0.0,
                jacobians * jac_ns.unwrap() * 1e-9,
                "analytic".to_string(),
            )
        } else {
            let e = jacobians * (n - 1.0);
            (e, e * ns * 1e-9, format!("{} − 2 + 1 RHS", n))
        };
        let stage_rhs = r.rhs_evaluations as f64 - jac_rhs;
        println!(
            "{} at rtol {:e}: per attempted step {:.2} µs = Jacobian {:.2} µs ({how}) \
             + stages {:.2} µs ({:.1} RHS) + LU, solves and the rest {:.2} µs",
            configs[i].0.label(),
            loose.rtol,
            t / attempts * 1e6,
            jac_time * 1e6 / attempts,
            stage_rhs * ns * 1e-3 / attempts,
            stage_rhs / attempts,
            (t - stage_rhs * ns * 1e-9 - jac_time) / attempts * 1e6,
        );
    }
}

/// The state dimension of the scenario's model.
fn y_dim(scenario: &Scenario) -> usize {
    scenario
        .to_valid("bench")
        .unwrap()
        .build_model()
        .dimension()
}

/// Long snakes: Dormand–Prince against Rodas5P (and `"auto"`) on the paper
/// scenario with `links` links over `duration` s, at the scenario's
/// tolerances: time per run, steps, and the per-step cost of each method,
/// for the rule that keeps `"auto"` off Rodas5P above a dimension.
fn long_snakes(repeats: usize) {
    println!("\n== long snakes: paper scenario with n links, 10 s, rtol 1e-3 ==");
    println!(
        "{:>5} {:>4} {:>9} {:>8} {:>9} {:>8} {:>9} {:>8} {:>7} {:>8} {:>9} {:>7} {:>8} {:>8}",
        "links",
        "dim",
        "dp ms",
        "dp st",
        "ro ms",
        "ro st",
        "auto ms",
        "sw",
        "dp/ro",
        "µs/st ro",
        "ro fd ms",
        "fd/ro",
        "J µs",
        "FD J µs"
    );
    for links in [5usize, 6, 7, 8, 10, 15, 20, 30, 40, 50, 60] {
        let mut scenario = Scenario::paper()
            .with_overrides_str(&[format!("robot.links={links}")], "bench")
            .unwrap();
        scenario.simulation.duration = 10.0;
        let options = scenario.solver_options();
        let dt = scenario.simulation.output_interval;
        let configs = [
            Method::Dopri5,
            Method::Rodas5p {
                reuse: 1,
                structured: true,
                fd: false,
            },
            Method::Auto,
            Method::Rodas5p {
                reuse: 1,
                structured: true,
                fd: true,
            },
        ];
        let mut times = vec![Vec::new(); configs.len()];
        let mut stats = [SolverStats::default(); 4];
        for _ in 0..repeats {
            for (i, &method) in configs.iter().enumerate() {
                let t0 = thread_cpu_seconds();
                let r = run(&scenario, method, options, dt);
                times[i].push(thread_cpu_seconds() - t0);
                stats[i] = r.stats;
            }
        }
        let t: Vec<f64> = times.iter_mut().map(|v| median(v)).collect();
        let attempts = |s: SolverStats| (s.accepted_steps + s.rejected_steps) as f64;
        // The Jacobian alone: analytic, and by finite differences
        // (2n + 1 columns and ∂f/∂t, each one RHS evaluation).
        let jac = jacobian_ns(&scenario).map_or("—".to_string(), |j| format!("{:.2}", j * 1e-3));
        let fd_jac = (2 * links + 3) as f64 * rhs_ns(&scenario) * 1e-3;
        println!(
            "{:>5} {:>4} {:>9.2} {:>8} {:>9.2} {:>8} {:>9.2} {:>8} {:>7.2} {:>8.2} {:>9.2} {:>7.2} {:>8} {:>8.2}",
            links,
            2 * links + 4,
            t[0] * 1e3,
            stats[0].accepted_steps,
            t[1] * 1e3,
            stats[1].accepted_steps,
            t[2] * 1e3,
            stats[2].method_switches,
            t[0] / t[1],
            t[1] / attempts(stats[1]) * 1e6,
            t[3] * 1e3,
            t[3] / t[1],
            jac,
            fd_jac,
        );
    }
}

fn main() {
    // `cargo bench` passes `--bench`; the rest are ours.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let only = args.first().map(String::as_str);
    let repeats = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(7);
    let paper = Scenario::paper();
    if only == Some("profile") {
        // For `perf record`: the Rosenbrock run alone, repeated.
        let method = Method::Rodas5p {
            reuse: 1,
            structured: true,
            fd: false,
        };
        for _ in 0..repeats {
            black_box(run(&paper, method, paper.solver_options(), 0.01).stats);
        }
        return;
    }
    if only == Some("jacobian") {
        // For `perf record`: the analytic Jacobian alone, and its cost in
        // right-hand-side evaluations.
        let j: Vec<f64> = (0..repeats)
            .map(|_| jacobian_ns(&paper).unwrap_or(f64::NAN))
            .collect();
        println!("analytic Jacobian {j:.0?} ns, RHS {:.0} ns", rhs_ns(&paper));
        return;
    }
    if only == Some("own-cost") {
        own_cost(repeats);
        return;
    }
    if only == Some("controllers") {
        controllers(repeats);
        return;
    }
    if only.is_none_or(|o| o == "links") {
        long_snakes(repeats.min(3));
    }
    if only.is_none_or(|o| o == "paper") {
        case("paper scenario", &paper, repeats, &[5e-4, 2e-3, 5e-3]);
    }
    if only.is_none_or(|o| o == "coulomb") {
        // Liljebäck's Coulomb ground with a small smoothing velocity: rates
        // ≈ g·μ/ε make the explicit method's step tiny.
        let mut coulomb = paper
            .with_overrides_str(
                &["friction.model=coulomb", "friction.smoothing_velocity=1e-3"],
                "bench",
            )
            .unwrap();
        coulomb.simulation.duration = 5.0;
        case(
            "Coulomb friction, smoothing velocity 1e-3 m/s",
            &coulomb,
            repeats,
            &[1e-5, 1e-4, 5e-3],
        );
    }
    if only.is_none_or(|o| o == "stiff-gains") {
        let mut stiff = paper
            .with_overrides_str(&["controller.kp=1000", "controller.kd=10"], "bench")
            .unwrap();
        stiff.simulation.duration = 20.0;
        case(
            "stiff gains kp = 1000, kd = 10",
            &stiff,
            repeats,
            &[1e-6, 1e-5, 1e-4],
        );
    }
}

/// Rodas5P's step-size rule (`cargo bench --bench stiff -- controllers 5`):
/// Gustafsson's predictive controller of Hairer's `rodas`
/// ([`StepController::Pi`], the default) against the elementary one
/// ([`StepController::Integral`]), on the three cases of issue 13 at
/// several tolerances: steps, rejections, CM error against Dormand–Prince
/// at rtol 1e-11, CPU time; then, per controller, the cheapest run whose
/// CM error is no worse than Dormand–Prince's at the scenario's rtol (the
/// issue's criterion of equal accuracy).
fn controllers(repeats: usize) {
    let paper = Scenario::paper();
    let mut stiff = paper
        .with_overrides_str(&["controller.kp=1000", "controller.kd=10"], "bench")
        .unwrap();
    stiff.simulation.duration = 20.0;
    let mut coulomb = paper
        .with_overrides_str(
            &["friction.model=coulomb", "friction.smoothing_velocity=1e-3"],
            "bench",
        )
        .unwrap();
    coulomb.simulation.duration = 5.0;
    let cases: [(&str, &Scenario, &[f64]); 3] = [
        ("paper, 60 s", &paper, &[2e-3, 1e-3, 5e-4]),
        (
            "kp = 1000, kd = 10, 20 s",
            &stiff,
            &[1e-3, 1e-5, 1e-6, 2e-7],
        ),
        (
            "Coulomb, ε = 1e-3 m/s, 5 s",
            &coulomb,
            &[1e-3, 1e-4, 5e-5, 1e-5],
        ),
    ];
    let rodas = Method::Rodas5p {
        reuse: 1,
        structured: true,
        fd: false,
    };
    for (name, scenario, rtols) in cases {
        let loose = scenario.solver_options();
        let dt = scenario.simulation.output_interval;
        let tight = SolverOptions {
            rtol: 1e-11,
            atol: 1e-13,
            ..loose
        };
        let reference = run(scenario, Method::Dopri5, tight, dt);
        let mut configs = vec![(Method::Dopri5, loose)];
        for controller in [StepController::Pi, StepController::Integral] {
            for &rtol in rtols {
                configs.push((
                    rodas,
                    SolverOptions {
                        rtol,
                        atol: loose.atol * rtol / loose.rtol,
                        controller,
                        ..loose
                    },
                ));
            }
        }
        let mut times = vec![Vec::new(); configs.len()];
        let mut runs: Vec<Option<Run>> = configs.iter().map(|_| None).collect();
        for _ in 0..repeats {
            for (i, &(method, options)) in configs.iter().enumerate() {
                let t0 = thread_cpu_seconds();
                let r = run(scenario, method, options, dt);
                times[i].push(thread_cpu_seconds() - t0);
                runs[i] = Some(r);
            }
        }
        let dp_time = median(&mut times[0]);
        let dp_err = max_distance(&reference.track, &runs[0].as_ref().unwrap().track);
        println!("\n== step-size control of rodas5p: {name} ==");
        println!(
            "{:<24} {:>7} {:>9} {:>6} {:>7} {:>6} {:>9}",
            "method", "rtol", "time ms", "×dp", "steps", "rej", "CM err m"
        );
        let mut best: Vec<(String, Option<(f64, f64)>)> = Vec::new();
        for (i, &(method, options)) in configs.iter().enumerate() {
            let r = runs[i].as_ref().unwrap();
            let t = if i == 0 {
                dp_time
            } else {
                median(&mut times[i])
            };
            let err = max_distance(&reference.track, &r.track);
            let label = match method {
                Method::Dopri5 => "dopri5".to_string(),
                _ => format!("rodas5p {:?}", options.controller),
            };
            println!(
                "{:<24} {:>7.0e} {:>9.3} {:>6.2} {:>7} {:>6} {:>9.2e}",
                label,
                options.rtol,
                t * 1e3,
                dp_time / t,
                r.stats.accepted_steps,
                r.stats.rejected_steps,
                err
            );
            if i > 0 {
                if best.last().is_none_or(|(l, _)| *l != label) {
                    best.push((label.clone(), None));
                }
                let slot = &mut best.last_mut().unwrap().1;
                if err <= dp_err && slot.is_none_or(|(bt, _)| t < bt) {
                    *slot = Some((t, options.rtol));
                }
            }
        }
        for (label, b) in best {
            match b {
                Some((t, rtol)) => println!(
                    "{label}: at dopri5's accuracy ({dp_err:.2e} m) with rtol {rtol:e}, {:.2}× dopri5",
                    dp_time / t
                ),
                None => println!("{label}: no run reached dopri5's accuracy {dp_err:.2e} m"),
            }
        }
    }
}

/// The Rosenbrock step's own cost on the paper scenario
/// (`cargo bench --bench stiff -- own-cost 15`): per round, the CPU time
/// of a Rodas5P run at rtol 1e-3 and, right after it, of as many
/// right-hand-side calls as that run made (on a moving state); their
/// difference per attempted step is everything but the right-hand side:
/// forming and factorising S, the solves, the stage combinations, the
/// error norm, the continuous extension, the finite-difference loop's
/// bookkeeping and the output interpolation. Minimum and median over the
/// rounds (the minimum is the least disturbed by other load).
fn own_cost(repeats: usize) {
    let paper = Scenario::paper();
    let options = paper.solver_options();
    let dt = paper.simulation.output_interval;
    let method = Method::Rodas5p {
        reuse: 1,
        structured: true,
        fd: false,
    };
    let mut model = paper.to_valid("bench").unwrap().build_model();
    let y = moving_state(model.links());
    let mut dydt = vec![0.0; y.len()];
    let mut total = Vec::new();
    let mut rhs = Vec::new();
    let mut per_attempt = 0.0;
    for _ in 0..repeats.max(1) {
        let t0 = thread_cpu_seconds();
        let r = run(&paper, method, options, dt);
        let t_run = thread_cpu_seconds() - t0;
        let calls = r.stats.rhs_evaluations;
        let t0 = thread_cpu_seconds();
        for k in 0..calls {
            model.rhs(black_box(1e-6 * k as f64), black_box(&y), &mut dydt);
            black_box(dydt[0]);
        }
        let t_rhs = thread_cpu_seconds() - t0;
        let attempts = (r.stats.accepted_steps + r.stats.rejected_steps) as f64;
        per_attempt = calls as f64 / attempts;
        total.push(t_run / attempts * 1e6);
        rhs.push(t_rhs / calls as f64 * 1e9);
    }
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let (total_med, rhs_med) = (median(&mut total.clone()), median(&mut rhs.clone()));
    let (total_min, rhs_min) = (min(&total), min(&rhs));
    println!(
        "rodas5p, paper, rtol 1e-3: per attempted step {total_med:.2} µs (min {total_min:.2}) \
         = {per_attempt:.1} RHS of {rhs_med:.0} ns (min {rhs_min:.0}) + the rest {:.2} µs \
         (from the minima {:.2}); {} rounds",
        total_med - per_attempt * rhs_med * 1e-3,
        total_min - per_attempt * rhs_min * 1e-3,
        total.len()
    );
}
