//! The batched lanes (`snake_core::batch`) beside the scalar path in one
//! run (issue 28): the paper's 60-s gait over a grid of amplitudes and
//! phase shifts, one thread, CPU time of this thread (median of
//! interleaved repeats), the ratios, the lane width and the time per lane
//! step, for the lanes with their right-hand side in the lanes (the
//! default) and with each lane's scalar right-hand side
//! (`BatchCase::with_scalar_rhs`, bit for bit with the scalar path); then
//! where one scalar run's time goes (RHS evaluations and their cost, the
//! metrics, the stepper).
//!
//!     cargo bench --bench batch            # 64 gaits, 3 repeats
//!     cargo bench --bench batch -- 16 1    # smoke: 16 gaits, 1 repeat

mod common;

use std::hint::black_box;

use common::thread_cpu_seconds;

use snake_core::batch::{lane_width, BatchCase, LaneTrig};
use snake_core::integrate::OdeSystem;
use snake_core::Simulation;
use snake_scenario::{Scenario, ValidScenario};
use snake_study::lanes::run_batch_with_width;

use snake_core::DiscardSamples as Discard;
use snake_scenario::{BatchFromScenario, FromScenario};

fn gaits(count: usize) -> Vec<ValidScenario> {
    let side = (count as f64).sqrt().ceil() as usize;
    (0..count)
        .map(|i| {
            let (a, b) = (i / side, i % side);
            let amplitude = 10.0 + 50.0 * a as f64 / (side.max(2) - 1) as f64;
            let phase = 20.0 + 100.0 * b as f64 / (side.max(2) - 1) as f64;
            Scenario::paper()
                .with_overrides_str(
                    &[
                        &format!("gait.amplitude_deg={amplitude}"),
                        &format!("gait.phase_shift_deg={phase}"),
                    ],
                    "bench",
                )
                .unwrap()
                .into_valid("bench")
                .unwrap()
        })
        .collect()
}

fn window(s: &ValidScenario) -> snake_core::MetricsWindow {
    snake_scenario::run::metrics_window(s, 0.0, None).unwrap()
}

/// Scalar runs; returns (CPU s, accepted+rejected steps, distance checksum).
fn scalar(cases: &[ValidScenario]) -> (f64, u64, f64) {
    let t0 = thread_cpu_seconds();
    let (mut steps, mut sum) = (0, 0.0);
    for s in cases {
        let mut sim = Simulation::from_scenario(s).unwrap();
        let r = sim
            .run(&s.output_times(), Some(window(s)), &mut Discard)
            .unwrap();
        steps += r.stats.accepted_steps + r.stats.rejected_steps;
        sum += r.metrics.unwrap().distance;
    }
    (thread_cpu_seconds() - t0, steps, black_box(sum))
}

/// Which right-hand side the lanes run.
#[derive(Clone, Copy)]
enum Rhs {
    /// Each lane's own scalar `SnakeModel::rhs`.
    Scalar,
    /// The lane right-hand side with libm's sin and cos (the default).
    Lanes,
    /// The lane right-hand side with the polynomial sin and cos.
    Polynomial,
}

/// Batched runs at `width` with the right-hand side `how`; returns (CPU s, lock-step iterations, lane attempts,
/// distance checksum).
fn batched(cases: &[ValidScenario], width: usize, how: Rhs) -> (f64, u64, u64, f64) {
    let t0 = thread_cpu_seconds();
    let mut queue = cases
        .iter()
        .map(|s| {
            let case = BatchCase::from_scenario(s, Some(window(s))).unwrap();
            match how {
                Rhs::Scalar => case.with_scalar_rhs(),
                Rhs::Lanes => case,
                Rhs::Polynomial => case.with_trig(LaneTrig::Polynomial),
            }
        })
        .enumerate();
    let mut sum = 0.0;
    let stats = run_batch_with_width(
        width,
        14,
        &mut || queue.next(),
        &mut |_, r| sum += r.outcome.unwrap().metrics.unwrap().distance,
        None,
    );
    (
        thread_cpu_seconds() - t0,
        stats.iterations,
        stats.lane_attempts,
        black_box(sum),
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let count = args.first().copied().unwrap_or(64);
    let repeats = args.get(1).copied().unwrap_or(3);
    let cases = gaits(count);
    let width = lane_width();
    println!("{count} paper gaits (60 s each), 1 thread, lane width {width}, {repeats} repeats");
    let (mut ts, mut tb, mut tv, mut t4) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut tp, mut poly_rel) = (Vec::new(), 0.0);
    let (mut steps, mut iters, mut attempts) = (0, 0, 0);
    let (mut v_iters, mut v_attempts) = (0, 0);
    for _ in 0..repeats {
        let (t, s, sum_s) = scalar(&cases);
        ts.push(t);
        steps = s;
        let (t, it, at, sum_b) = batched(&cases, width, Rhs::Scalar);
        tb.push(t);
        (iters, attempts) = (it, at);
        assert_eq!(sum_s.to_bits(), sum_b.to_bits(), "lanes differ from scalar");
        let (t, it, at, sum_v) = batched(&cases, width, Rhs::Lanes);
        tv.push(t);
        (v_iters, v_attempts) = (it, at);
        assert_eq!(
            sum_s.to_bits(),
            sum_v.to_bits(),
            "lane RHS differs from scalar"
        );
        let (t, _, _, sum_p) = batched(&cases, width, Rhs::Polynomial);
        tp.push(t);
        poly_rel = (sum_p - sum_s).abs() / sum_s.abs();
        if width != 4 {
            t4.push(batched(&cases, 4, Rhs::Lanes).0);
        }
    }
    let (ts, tb, tv, tp) = (median(ts), median(tb), median(tv), median(tp));
    println!(
        "scalar : {:8.3} s CPU, {:.2} ms per gait, {steps} step attempts, {:.0} ns per attempt",
        ts,
        1e3 * ts / count as f64,
        1e9 * ts / steps as f64
    );
    println!(
        "batched, lane RHS: {:8.3} s CPU, {:.2} ms per gait, {v_iters} lock-step iterations × {width} lanes, occupancy {:.1} %, {:.0} ns per lane-step",
        tv,
        1e3 * tv / count as f64,
        100.0 * v_attempts as f64 / (v_iters * width as u64) as f64,
        1e9 * tv / v_attempts as f64
    );
    println!(
        "batched, scalar RHS per lane: {:8.3} s CPU, {:.2} ms per gait, {iters} lock-step iterations × {width} lanes, occupancy {:.1} %, {:.0} ns per lane-step",
        tb,
        1e3 * tb / count as f64,
        100.0 * attempts as f64 / (iters * width as u64) as f64,
        1e9 * tb / attempts as f64
    );
    if !t4.is_empty() {
        println!(
            "batched, lane RHS, 4 lanes (AVX2): {:8.3} s CPU",
            median(t4)
        );
    }
    println!(
        "batched, lane RHS, polynomial sin/cos: {:8.3} s CPU, {:.2} ms per gait (distance sum off by {poly_rel:.1e} relative)",
        tp,
        1e3 * tp / count as f64
    );
    println!(
        "ratio scalar / batched: {:.3}× (lane RHS), {:.3}× (polynomial sin/cos), {:.3}× (scalar RHS per lane)",
        ts / tv,
        ts / tp,
        ts / tb
    );

    // Where one scalar run's time goes.
    let s = &cases[0];
    let mut sim = Simulation::from_scenario(s).unwrap();
    let t0 = thread_cpu_seconds();
    let r = sim
        .run(&s.output_times(), Some(window(s)), &mut Discard)
        .unwrap();
    let run = thread_cpu_seconds() - t0;
    let mut sim2 = Simulation::from_scenario(s).unwrap();
    let t0 = thread_cpu_seconds();
    let r2 = sim2.run(&s.output_times(), None, &mut Discard).unwrap();
    let no_metrics = thread_cpu_seconds() - t0;
    let mut model = s.build_model();
    let y = sim.state().to_vec();
    let mut f = vec![0.0; y.len()];
    let reps = 200_000;
    let t0 = thread_cpu_seconds();
    for i in 0..reps {
        model.rhs(black_box(i as f64 * 1e-4), black_box(&y), &mut f);
    }
    let per_rhs = (thread_cpu_seconds() - t0) / reps as f64;
    let rhs_total = per_rhs * r2.stats.rhs_evaluations as f64;
    println!(
        "one gait ({}): {:.2} ms with metrics, {:.2} ms without; {} accepted + {} rejected steps, {} RHS at {:.0} ns = {:.2} ms ({:.0} %), metrics {:.2} ms, stepper and rest {:.2} ms",
        s.robot.links,
        1e3 * run,
        1e3 * no_metrics,
        r.stats.accepted_steps,
        r.stats.rejected_steps,
        r.stats.rhs_evaluations,
        1e9 * per_rhs,
        1e3 * rhs_total,
        100.0 * rhs_total / run,
        1e3 * (run - no_metrics),
        1e3 * (no_metrics - rhs_total)
    );
}
