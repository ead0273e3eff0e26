//! Criterion benches of the core (issue 6): the right-hand side in both
//! formulations, one integrator step, the paper's scenario end to end, and
//! a sweep of scenarios on 1 and 2 threads.
//!
//!     cargo bench --bench core              # everything
//!     cargo bench --bench core -- rhs/      # one group
//!
//! Timings on a shared machine are noisy: compare figures of one run with
//! each other (docs/performance.md), not with another day's.

mod common;

use std::hint::black_box;

use common::moving_state;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rayon::prelude::*;
use snake_core::integrate::OdeSystem;
use snake_core::Simulation;
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// The paper's scenario with `links` links and the given formulation.
fn scenario(links: usize, form: &str) -> Scenario {
    Scenario::paper()
        .with_override_str(&format!("robot.links={links}"), "bench")
        .unwrap()
        .with_override_str(&format!("solver.dynamics={form}"), "bench")
        .unwrap()
}

fn rhs(c: &mut Criterion) {
    let mut group = c.benchmark_group("rhs");
    for n in [5usize, 20, 100, 1000] {
        for form in ["reduced", "banded"] {
            let mut model = scenario(n, form).to_valid("bench").unwrap().build_model();
            let y = moving_state(model.links());
            let mut dydt = vec![0.0; y.len()];
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(form, n), &n, |b, _| {
                b.iter(|| {
                    model.rhs(black_box(1.3), black_box(&y), &mut dydt);
                    black_box(dydt[n + 2]);
                })
            });
        }
    }
    group.finish();
}

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    for form in ["reduced", "banded"] {
        // Well into the gait, so that steps are of their steady size.
        let mut sim =
            Simulation::from_scenario(&scenario(5, form).to_valid("bench").unwrap()).unwrap();
        sim.advance_to(10.0).unwrap();
        let start = sim.clone();
        group.bench_function(BenchmarkId::new(form, 5), |b| {
            b.iter_batched_ref(
                || start.clone(),
                |s| black_box(s.step().unwrap()),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

/// The paper's 60 s run in process: the samples every 0.01 s are formed
/// (observations, as the CLI writes them) but not stored.
struct Discard(u64);
impl snake_core::SampleSink for Discard {
    type Error = std::convert::Infallible;
    fn sample(&mut self, o: &snake_core::Observation) -> Result<(), Self::Error> {
        self.0 += (o.px > 1e9) as u64;
        Ok(())
    }
}

fn paper(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper_60s");
    group.sample_size(10);
    for form in ["reduced", "banded"] {
        let s = scenario(5, form);
        let times = s.output_times();
        group.bench_function(form, |b| {
            b.iter(|| {
                let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
                let mut sink = Discard(0);
                black_box(sim.run(&times, None, &mut sink).unwrap().stats)
            })
        });
    }
    group.finish();
}

/// Eight paper-like scenarios (cn = 1 … 8), 30 s each, on a pool of 1 and
/// of 2 threads.
fn sweep(c: &mut Criterion) {
    let cases: Vec<Scenario> = (1..=8)
        .map(|k| {
            scenario(5, "auto")
                .with_override_str(&format!("friction.cn={k}"), "bench")
                .unwrap()
                .with_override_str("simulation.duration=30", "bench")
                .unwrap()
        })
        .collect();
    let run_all = |cases: &[Scenario]| -> f64 {
        cases
            .par_iter()
            .map(|s| {
                let mut sim = Simulation::from_scenario(&s.to_valid("bench").unwrap()).unwrap();
                sim.advance_to(s.simulation.duration).unwrap();
                sim.state()[5]
            })
            .sum()
    };
    let mut group = c.benchmark_group("sweep_8x30s");
    group.sample_size(10);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_function(BenchmarkId::new("threads", threads), |b| {
            b.iter(|| pool.install(|| black_box(run_all(&cases))))
        });
    }
    group.finish();
}

criterion_group!(benches, rhs, step, paper, sweep);
criterion_main!(benches);
