//! In-process timings for `benches/compare.sh` and docs/performance.md
//! (issue 6). Every figure it prints is meant to be read as a ratio against
//! a baseline measured in the same run, with the measurements interleaved
//! so that the noise of a shared machine hits both alike.
//!
//!     cargo bench --bench compare -- paper [repeats [variant]]  # the 60 s paper run
//!     cargo bench --bench compare -- scaling FILE.csv [n1,n2,…]  # RHS cost vs n
//!     cargo bench --bench compare -- ode-solvers          # vs the ode_solvers crate
//!     cargo bench --bench compare -- long [links] [secs]  # a long snake, banded
//!     cargo bench --bench compare -- sweep [repeats]      # 1 vs 2 threads
//!     cargo bench --bench compare -- trajectory RTOL ATOL FILE.csv
//!     cargo bench --bench compare -- cli SNAKE_CLI DIR [rounds]  # CLI process vs in process
//!     cargo bench --bench compare -- inertia-ratio [n1,n2,…]  # banded paths vs reduced
//!
//! Output lines are `key value`. Times are the CPU time of the measuring
//! thread (`CLOCK_THREAD_CPUTIME_ID`), not wall time: on a machine shared
//! with other work, wall time mostly measures the other work.

mod common;

use std::cell::RefCell;
use std::hint::black_box;

use common::moving_state;
use snake_core::integrate::OdeSystem;
use snake_core::{Observation, SampleSink, Simulation, SnakeModel};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// Time on `clock` (s).
fn clock_seconds(clock: libc::clockid_t) -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// CPU time of this thread (s).
fn cpu_now() -> f64 {
    clock_seconds(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// CPU time of the whole process, all threads (s).
fn process_cpu_now() -> f64 {
    clock_seconds(libc::CLOCK_PROCESS_CPUTIME_ID)
}

fn scenario(links: usize, form: &str, controller: &str) -> Scenario {
    let mut base = Scenario::paper();
    if links > 1000 {
        // The 0.01 s grid would exceed the output limit for a long snake.
        base.simulation.output_interval = 0.1;
    }
    base.with_override_str(&format!("robot.links={links}"), "bench")
        .unwrap()
        .with_override_str(&format!("solver.dynamics={form}"), "bench")
        .unwrap()
        .with_override_str(&format!("solver.step_controller={controller}"), "bench")
        .unwrap()
}

/// Forms every sample (as the CLI does before writing it) and drops it.
struct Discard(u64);
impl SampleSink for Discard {
    type Error = std::convert::Infallible;
    fn sample(&mut self, o: &Observation) -> Result<(), Self::Error> {
        self.0 += (o.px > 1e9) as u64;
        Ok(())
    }
}

/// One full run of `s` with its output grid; (seconds, RHS evaluations, px, py).
fn full_run(s: &Scenario) -> (f64, u64, f64, f64) {
    let start = cpu_now();
    let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
    let report = sim.run(&s.output_times(), None, &mut Discard(0)).unwrap();
    let secs = cpu_now() - start;
    let y = sim.state();
    let n = s.robot.links as usize;
    (secs, report.stats.rhs_evaluations, y[n], y[n + 1])
}

fn paper(repeats: usize, only: Option<&str>) {
    let all = [
        ("banded_pi", scenario(5, "banded", "pi")),
        ("reduced_pi", scenario(5, "reduced", "pi")),
        ("banded_integral", scenario(5, "banded", "integral")),
        ("reduced_integral", scenario(5, "reduced", "integral")),
    ];
    // `paper N banded_pi` runs one variant (for a profile).
    let variants: Vec<_> = all
        .into_iter()
        .filter(|(name, _)| only.is_none_or(|o| *name == o))
        .collect();
    let mut best = vec![f64::INFINITY; variants.len()];
    let mut last = vec![(0.0, 0u64, 0.0, 0.0); variants.len()];
    for _ in 0..repeats {
        for (k, (_, s)) in variants.iter().enumerate() {
            let r = full_run(s);
            best[k] = best[k].min(r.0);
            last[k] = r;
        }
    }
    for (k, (name, _)) in variants.iter().enumerate() {
        println!("ours_{name}_seconds {:.6}", best[k]);
        println!("ours_{name}_rhs_evaluations {}", last[k].1);
        println!("ours_{name}_final_px {:.12e}", last[k].2);
        println!("ours_{name}_final_py {:.12e}", last[k].3);
        println!(
            "ours_{name}_ns_per_rhs {:.1}",
            1e9 * best[k] / last[k].1 as f64
        );
    }
}

/// Seconds per RHS call: the best of `batches` batches of calls, each batch
/// about `target` seconds long.
struct Timer {
    model: SnakeModel,
    y: Vec<f64>,
    dydt: Vec<f64>,
    calls: u64,
    best: f64,
}

impl Timer {
    fn new(model: SnakeModel, target: f64) -> Timer {
        let n = model.links();
        let y = moving_state(n);
        let mut t = Timer {
            dydt: vec![0.0; y.len()],
            model,
            y,
            calls: 1,
            best: f64::INFINITY,
        };
        // Calibrate the batch size.
        loop {
            let s = t.batch();
            if s * t.calls as f64 > target / 4.0 || t.calls > 1 << 30 {
                t.calls = ((target / s) as u64).max(1);
                break;
            }
            t.calls *= 4;
        }
        t.best = f64::INFINITY;
        t
    }
    fn batch(&mut self) -> f64 {
        let start = cpu_now();
        for k in 0..self.calls {
            self.model.rhs(
                black_box(1.3 + k as f64 * 1e-9),
                black_box(&self.y),
                &mut self.dydt,
            );
            black_box(&self.dydt);
        }
        let per_call = (cpu_now() - start) / self.calls as f64;
        self.best = self.best.min(per_call);
        per_call
    }
}

fn scaling(path: &str, sizes: Option<&str>) {
    let sizes: Vec<usize> = match sizes {
        Some(list) => list.split(',').map(|v| v.parse().unwrap()).collect(),
        None => vec![2, 3, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000],
    };
    let mut rows = vec!["links,form,ns_per_rhs".to_string()];
    for &n in &sizes {
        let mut banded = Timer::new(
            scenario(n, "banded", "pi")
                .to_valid("bench")
                .unwrap()
                .build_model(),
            0.02,
        );
        // The dense form above 1000 links costs seconds per call: skip it.
        let mut reduced = (n <= 1000).then(|| {
            let target = if n >= 500 { 0.05 } else { 0.02 };
            Timer::new(
                scenario(n, "reduced", "pi")
                    .to_valid("bench")
                    .unwrap()
                    .build_model(),
                target,
            )
        });
        for _ in 0..11 {
            banded.batch();
            if let Some(r) = reduced.as_mut() {
                r.batch();
            }
        }
        let b = banded.best * 1e9;
        println!("rhs_banded_n{n}_ns {b:.1}");
        rows.push(format!("{n},banded,{b:.3}"));
        if let Some(r) = reduced {
            let d = r.best * 1e9;
            println!("rhs_reduced_n{n}_ns {d:.1}");
            println!("rhs_reduced_over_banded_n{n} {:.2}", d / b);
            rows.push(format!("{n},reduced,{d:.3}"));
        }
    }
    std::fs::write(path, rows.join("\n") + "\n").unwrap();
    println!("scaling_csv {path}");
}

/// The paper's model as an ode_solvers system (n = 5: 14 states).
struct Peer(RefCell<SnakeModel>);
type PeerState = ode_solvers::SVector<f64, 14>;
impl ode_solvers::System<f64, PeerState> for Peer {
    fn system(&self, t: f64, y: &PeerState, dy: &mut PeerState) {
        self.0.borrow_mut().rhs(t, y.as_slice(), dy.as_mut_slice());
    }
}

fn ode_solvers_comparison() {
    let duration = 60.0;
    // Reference: our integrator far tighter than either run.
    let reference = {
        let mut s = scenario(5, "banded", "pi");
        s.solver.rtol = 1e-12;
        s.solver.atol = 1e-14;
        let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
        sim.advance_to(duration).unwrap();
        (sim.state()[5], sim.state()[6])
    };
    for (rtol, atol) in [(1e-3, 1e-6), (1e-6, 1e-9), (1e-9, 1e-11)] {
        let mut ours_best = f64::INFINITY;
        let mut peer_best = f64::INFINITY;
        let (mut ours, mut peer) = ((0u64, 0.0), (0u32, 0.0));
        for _ in 0..5 {
            let mut s = scenario(5, "banded", "pi");
            s.solver.rtol = rtol;
            s.solver.atol = atol;
            let start = cpu_now();
            let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
            sim.advance_to(duration).unwrap();
            ours_best = ours_best.min(cpu_now() - start);
            let err = (sim.state()[5] - reference.0).hypot(sim.state()[6] - reference.1);
            ours = (sim.stats().rhs_evaluations, err);

            let model = s.to_valid("bench").unwrap().build_model();
            let start = cpu_now();
            let mut solver = ode_solvers::Dopri5::from_param(
                Peer(RefCell::new(model)),
                0.0,
                duration,
                duration,
                PeerState::zeros(),
                rtol,
                atol,
                0.9,
                0.04,
                0.2,
                10.0,
                duration,
                0.0,
                10_000_000,
                1000,
                // Every accepted step is stored (a copy of 14 numbers):
                // the cheapest output it offers that is right at t_end.
                ode_solvers::OutputType::Sparse,
            );
            let stats = solver.integrate().unwrap();
            peer_best = peer_best.min(cpu_now() - start);
            assert_eq!(*solver.x_out().last().unwrap(), duration);
            let y = solver.y_out().last().unwrap();
            peer = (
                stats.num_eval,
                (y[5] - reference.0).hypot(y[6] - reference.1),
            );
        }
        let tag = format!("rtol{rtol:e}");
        println!("odesolvers_{tag}_ours_seconds {ours_best:.6}");
        println!("odesolvers_{tag}_peer_seconds {peer_best:.6}");
        println!(
            "odesolvers_{tag}_peer_over_ours {:.2}",
            peer_best / ours_best
        );
        println!("odesolvers_{tag}_ours_rhs {}", ours.0);
        println!("odesolvers_{tag}_peer_rhs {}", peer.0);
        println!("odesolvers_{tag}_ours_cm_error_m {:.3e}", ours.1);
        println!("odesolvers_{tag}_peer_cm_error_m {:.3e}", peer.1);
    }
}

fn long(links: usize, seconds: f64) {
    let s = scenario(links, "banded", "pi")
        .with_override_str(&format!("simulation.duration={seconds}"), "bench")
        .unwrap()
        .with_override_str("simulation.output_interval=0.1", "bench")
        .unwrap();
    let (secs, rhs, px, py) = full_run(&s);
    println!("long_n{links}_{seconds}s_seconds {secs:.3}");
    println!("long_n{links}_{seconds}s_rhs_evaluations {rhs}");
    println!("long_n{links}_{seconds}s_final_px {px:.6e}");
    println!("long_n{links}_{seconds}s_final_py {py:.6e}");
    // The dense form's cost per call at this size, for the estimate.
    if links <= 2000 {
        let mut reduced = Timer::new(
            scenario(links, "reduced", "pi")
                .to_valid("bench")
                .unwrap()
                .build_model(),
            0.2,
        );
        let mut banded = Timer::new(
            scenario(links, "banded", "pi")
                .to_valid("bench")
                .unwrap()
                .build_model(),
            0.05,
        );
        for _ in 0..3 {
            reduced.batch();
            banded.batch();
        }
        println!(
            "long_n{links}_reduced_estimated_seconds {:.1}",
            reduced.best * rhs as f64
        );
        println!(
            "long_n{links}_reduced_over_banded_per_rhs {:.1}",
            reduced.best / banded.best
        );
    }
}

/// CM trajectory every 0.1 s at the given tolerances (60 s, paper scenario).
struct Cm(Vec<(f64, f64, f64)>);
impl SampleSink for Cm {
    type Error = std::convert::Infallible;
    fn sample(&mut self, o: &Observation) -> Result<(), Self::Error> {
        self.0.push((o.t, o.px, o.py));
        Ok(())
    }
}

fn trajectory(rtol: f64, atol: f64, path: &str) {
    let mut s = scenario(5, "auto", "pi");
    s.solver.rtol = rtol;
    s.solver.atol = atol;
    s.simulation.output_interval = 0.1;
    let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
    let mut cm = Cm(Vec::new());
    let report = sim.run(&s.output_times(), None, &mut cm).unwrap();
    let mut text = String::from("t,px,py\n");
    for (t, px, py) in &cm.0 {
        text.push_str(&format!("{t:.6},{px:.15e},{py:.15e}\n"));
    }
    std::fs::write(path, text).unwrap();
    println!(
        "trajectory_rhs_evaluations {}",
        report.stats.rhs_evaluations
    );
}

/// Eight paper-like scenarios (cn = 1 … 8, 30 s each) on rayon pools of 1
/// and 2 threads, interleaved; wall time (the point is parallelism).
fn sweep(repeats: usize) {
    use rayon::prelude::*;
    let cases: Vec<Scenario> = (1..=8)
        .map(|k| {
            let mut s = scenario(5, "auto", "pi");
            s.friction.cn = k as f64;
            s.simulation.duration = 30.0;
            s
        })
        .collect();
    let run_all = || -> f64 { cases.par_iter().map(|s| full_run(s).2).sum::<f64>() };
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
        })
        .collect();
    let mut best = [f64::INFINITY; 2];
    let mut cpu = [f64::INFINITY; 2];
    for _ in 0..repeats {
        for (k, pool) in pools.iter().enumerate() {
            let (start, cpu_start) = (std::time::Instant::now(), process_cpu_now());
            black_box(pool.install(run_all));
            best[k] = best[k].min(start.elapsed().as_secs_f64());
            cpu[k] = cpu[k].min(process_cpu_now() - cpu_start);
        }
    }
    println!("sweep_1_thread_wall_seconds {:.4}", best[0]);
    println!("sweep_2_threads_wall_seconds {:.4}", best[1]);
    println!("sweep_speedup_2_over_1 {:.2}", best[0] / best[1]);
    // CPU of the whole process: equal work on both pools means the cases
    // share nothing; the wall-clock speed-up then depends on free cores.
    println!("sweep_1_thread_cpu_seconds {:.4}", cpu[0]);
    println!("sweep_2_threads_cpu_seconds {:.4}", cpu[1]);
    println!("sweep_2_threads_parallelism {:.2}", cpu[1] / best[1]);
}

/// RHS cost of the banded form's two paths: at the paper's inertia ratio
/// (3.02: the joint-force system) and at 1e3 (the augmented system, see
/// `JOINT_FORCE_MAX_INERTIA_RATIO`), against the reduced form at 1e3; the
/// three timers alternate batch by batch.
fn inertia_ratio(sizes: Option<&str>) {
    let sizes: Vec<usize> = match sizes {
        Some(list) => list.split(',').map(|v| v.parse().unwrap()).collect(),
        None => vec![2, 5, 10, 20, 100, 1000],
    };
    let tiny_j = |n: usize, form: &str| {
        scenario(n, form, "pi")
            .with_override_str("robot.inertia=1.96e-5", "bench") // 0.14² / 1e3
            .unwrap()
            .to_valid("bench")
            .unwrap()
            .build_model()
    };
    for &n in &sizes {
        let mut timers = vec![
            Timer::new(
                scenario(n, "banded", "pi")
                    .to_valid("bench")
                    .unwrap()
                    .build_model(),
                0.02,
            ),
            Timer::new(tiny_j(n, "banded"), 0.02),
        ];
        if n <= 200 {
            timers.push(Timer::new(tiny_j(n, "reduced"), 0.02));
        }
        for _ in 0..11 {
            for t in timers.iter_mut() {
                t.batch();
            }
        }
        let ns: Vec<f64> = timers.iter().map(|t| t.best * 1e9).collect();
        println!("rhs_banded_joint_force_n{n}_ns {:.1}", ns[0]);
        println!("rhs_banded_augmented_n{n}_ns {:.1}", ns[1]);
        println!("rhs_augmented_over_joint_force_n{n} {:.2}", ns[1] / ns[0]);
        if let Some(r) = ns.get(2) {
            println!("rhs_reduced_ratio1e3_n{n}_ns {r:.1}");
            println!("rhs_reduced_over_augmented_n{n} {:.2}", r / ns[1]);
        }
    }
}

/// Children's CPU time so far, user + system (s).
fn children_cpu_now() -> f64 {
    // SAFETY: `rusage` is plain data, written by getrusage.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `usage` is a valid, writable rusage.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    assert_eq!(rc, 0, "getrusage failed");
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

fn best(values: &[f64]) -> f64 {
    values.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The CLI as a whole process (`snake-cli run configs/paper.toml -o …`:
/// parse, simulate, write the 6,001-row CSV) against the same run in
/// process (forming every row, not writing it), interleaved round by
/// round so that both see the same machine. Two CLI cases: into a new
/// file, and over the file the previous round wrote (what a user rerunning
/// a scenario does). Prints the median and the best of each, wall and CPU,
/// and the ratios.
fn cli(cli: &str, dir: &str, rounds: usize) {
    let paper_toml = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml");
    let s = Scenario::from_file(std::path::Path::new(paper_toml)).unwrap();
    let fresh = format!("{dir}/cli-new.csv");
    let existing = format!("{dir}/cli-existing.csv");
    let run_cli = |out: &str| -> (f64, f64) {
        let (start, cpu) = (std::time::Instant::now(), children_cpu_now());
        let status = std::process::Command::new(cli)
            .args(["run", paper_toml, "-o", out])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .expect("snake-cli runs");
        assert!(status.success(), "snake-cli failed");
        (start.elapsed().as_secs_f64(), children_cpu_now() - cpu)
    };
    run_cli(&existing);
    let names = ["in_process", "cli_new_file", "cli_existing_file"];
    let mut wall: [Vec<f64>; 3] = Default::default();
    let mut cpu: [Vec<f64>; 3] = Default::default();
    for _ in 0..rounds {
        let start = std::time::Instant::now();
        let (secs, ..) = full_run(&s);
        wall[0].push(start.elapsed().as_secs_f64());
        cpu[0].push(secs);
        let _ = std::fs::remove_file(&fresh);
        for (k, out) in [(1, &fresh), (2, &existing)] {
            let (w, c) = run_cli(out);
            wall[k].push(w);
            cpu[k].push(c);
        }
    }
    let _ = std::fs::remove_file(&fresh);
    let _ = std::fs::remove_file(&existing);
    println!("cli_rounds {rounds}");
    for (k, name) in names.iter().enumerate() {
        println!("{name}_wall_median_seconds {:.5}", median(&wall[k]));
        println!("{name}_wall_best_seconds {:.5}", best(&wall[k]));
        println!("{name}_cpu_median_seconds {:.5}", median(&cpu[k]));
        println!("{name}_cpu_best_seconds {:.5}", best(&cpu[k]));
    }
    for (k, name) in names.iter().enumerate().skip(1) {
        let ratio = median(&wall[k]) / median(&wall[0]);
        println!("{name}_over_in_process_wall_median {ratio:.2}");
        // Round by round, then the median: the runs of one round are
        // milliseconds apart, so this ratio sees the least of the drift.
        let paired: Vec<f64> = wall[k].iter().zip(&wall[0]).map(|(c, i)| c / i).collect();
        println!(
            "{name}_over_in_process_wall_paired_median {:.2}",
            median(&paired)
        );
        let ratio = median(&cpu[k]) / median(&cpu[0]);
        println!("{name}_over_in_process_cpu_median {ratio:.2}");
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let arg = |i: usize| args.get(i).map(String::as_str);
    match arg(0) {
        Some("paper") => paper(arg(1).map_or(5, |v| v.parse().unwrap()), arg(2)),
        Some("scaling") => scaling(arg(1).unwrap_or("scaling.csv"), arg(2)),
        Some("ode-solvers") => ode_solvers_comparison(),
        Some("sweep") => sweep(arg(1).map_or(3, |v| v.parse().unwrap())),
        Some("long") => long(
            arg(1).map_or(1000, |v| v.parse().unwrap()),
            arg(2).map_or(60.0, |v| v.parse().unwrap()),
        ),
        Some("trajectory") => trajectory(
            arg(1).unwrap().parse().unwrap(),
            arg(2).unwrap().parse().unwrap(),
            arg(3).unwrap(),
        ),
        Some("inertia-ratio") => inertia_ratio(arg(1)),
        Some("cli") => cli(
            arg(1).expect("path of the snake-cli binary"),
            arg(2).expect("a scratch directory"),
            arg(3).map_or(20, |v| v.parse().unwrap()),
        ),
        // `cargo bench` with no filter runs every bench binary: do nothing.
        _ => eprintln!(
            "usage: compare paper|scaling|ode-solvers|long|sweep|trajectory|cli|inertia-ratio …"
        ),
    }
}
