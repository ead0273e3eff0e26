//! The world's cost, in one run (issue 26): thread CPU time (median of
//! interleaved repeats, this thread only, so other load on a shared machine
//! counts less) of whole runs as `snake-cli run` does them (samples every
//! 0.01 s on the dense output, metrics), then the ratios:
//!
//! * `configs/peg_lattice.toml` (60 s, 5 links, isotropic ground, a
//!   staggered lattice of 6,741 pegs) against the same scenario without
//!   the lattice (target ≤ 3×);
//! * 10 pegs beside the start against the same 10 plus 10,000 pegs 100 m
//!   away (the broad phase: target ≤ 1.5×; the trajectories are the same,
//!   `tests/world.rs`);
//! * the peg lattice with `solver.method = "stiff"` and `"auto"` against
//!   the flat floor's dopri5 run (what the contact stiffness costs other
//!   methods).
//!
//! Run:
//!
//!     cargo bench --bench world           # 7 repeats
//!     cargo bench --bench world -- 3      # 3 repeats

mod common;

use common::thread_cpu_seconds;
use snake_core::{Observation, SampleSink};
use snake_scenario::run::{run_scenario, RunOptions};
use snake_scenario::Scenario;
use snake_scenario::{LatticeSection, MethodName, ObstacleEntry};

/// Drops the samples (the CLI's `--summary-only` does the same).
struct Discard(usize);

impl SampleSink for Discard {
    type Error = std::convert::Infallible;
    fn sample(&mut self, o: &Observation) -> Result<(), Self::Error> {
        self.0 += usize::from(o.px.is_finite());
        Ok(())
    }
}

/// One run's CPU time (s), accepted steps and final CM.
fn run(s: &Scenario) -> (f64, u64, (f64, f64)) {
    let valid = s.to_valid("bench").unwrap();
    let mut sink = Discard(0);
    let t0 = thread_cpu_seconds();
    let done = run_scenario(&valid, &RunOptions::default(), &mut sink).unwrap();
    let t = thread_cpu_seconds() - t0;
    let n = s.robot.links as usize;
    let y = done.simulation.state();
    (t, done.report.stats.accepted_steps, (y[n], y[n + 1]))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(7);
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/peg_lattice.toml"
    ))
    .unwrap();
    let lattice = Scenario::from_toml_str(&text, "peg_lattice.toml").unwrap();
    let mut flat = lattice.clone();
    flat.obstacles.lattice = None;
    let mut near = flat.clone();
    for k in 0..5 {
        for (row, shift) in [(0.15, 0.0), (-0.15, 0.15)] {
            near.obstacle.push(ObstacleEntry {
                center: [-0.6 + 0.3 * k as f64 + shift, row],
                radius: 0.05,
            });
        }
    }
    let mut far = near.clone();
    far.obstacles.lattice = Some(LatticeSection {
        spacing: 1.0,
        radius: 0.05,
        x: [100.0, 199.5],
        y: [100.0, 199.5],
        stagger: false,
    });
    let mut stiff = lattice.clone();
    stiff.solver.method = MethodName::Stiff;
    let mut auto = lattice.clone();
    auto.solver.method = MethodName::Auto;
    let cases = [
        ("peg lattice", &lattice),
        ("flat, no pegs", &flat),
        ("10 pegs", &near),
        ("10 + 10,000 far pegs", &far),
        ("peg lattice, stiff", &stiff),
        ("peg lattice, auto", &auto),
    ];
    let mut times = vec![Vec::new(); cases.len()];
    let mut info = vec![(0u64, (0.0, 0.0)); cases.len()];
    for _ in 0..repeats {
        for (k, (_, s)) in cases.iter().enumerate() {
            let (t, steps, cm) = run(s);
            times[k].push(t);
            info[k] = (steps, cm);
        }
    }
    println!(
        "60 s runs, 5 links, isotropic ground (ct = cn = 1), samples every 0.01 s; median CPU of {repeats}"
    );
    let mut med = Vec::new();
    for (k, (name, s)) in cases.iter().enumerate() {
        let m = median(&mut times[k]);
        med.push(m);
        println!(
            "{name:<26} {:>5} obstacles  {:>8.1} ms  {:>7} steps  final CM ({:.4}, {:.4}) m",
            s.world_spec().map_or(0, |w| w.obstacles.len()),
            1e3 * m,
            info[k].0,
            info[k].1 .0,
            info[k].1 .1
        );
    }
    println!(
        "peg lattice / flat: {:.2}x (target <= 3x); accepted steps {:.2}x",
        med[0] / med[1],
        info[0].0 as f64 / info[1].0 as f64
    );
    println!(
        "10 + 10,000 far pegs / 10 pegs: {:.2}x (target <= 1.5x)",
        med[3] / med[2]
    );
    println!(
        "peg lattice stiff / flat: {:.2}x, auto / flat: {:.2}x",
        med[4] / med[1],
        med[5] / med[1]
    );
}
