//! The absolute joint power of an observation, `Observation::absolute_power`
//! = Σ |u_i φ̇_i| (W), checked against what the definition implies rather
//! than against the code's own output:
//!
//! * at every sample it equals the sum recomputed here from the
//!   observation's own torques u_i and link rates (φ̇_i = θ̇_i − θ̇_{i+1}),
//!   and it bounds the net power |Σ u_i φ̇_i| from above, strictly in the
//!   paper's gait (some joints brake while others drive);
//! * its time mean over the metrics window, by the trapezoid rule over
//!   samples every millisecond, equals the metrics' `mean_absolute_power`,
//!   which the core integrates separately (Gauss–Legendre on the continuous
//!   extension).

use snake_core::{Observation, Simulation};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// Σ |u_i (θ̇_i − θ̇_{i+1})| from an observation's torques and link rates.
fn recomputed(obs: &Observation) -> f64 {
    let mut sum = 0.0;
    for (i, u) in obs.torques.iter().enumerate() {
        sum += (u * (obs.theta_rate[i] - obs.theta_rate[i + 1])).abs();
    }
    sum
}

fn scenario(links: i64, form: &str) -> Scenario {
    let mut s = Scenario::paper()
        .with_override_str(&format!("gait.applied_to={form}"), "test")
        .unwrap();
    s.robot.links = links;
    s.solver.rtol = 1e-9;
    s.solver.atol = 1e-11;
    s.simulation.duration = 4.0 * s.serpenoid().period();
    s.simulation.output_interval = 1e-3;
    s.metrics.periods = Some(1);
    s
}

#[test]
fn absolute_power_is_the_sum_of_the_joint_powers_magnitudes() {
    for (links, form) in [(5, "links"), (8, "joints"), (2, "links")] {
        let s = scenario(links, form);
        let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        let window = s.metrics_window().unwrap();
        let mut samples: Vec<Observation> = Vec::new();
        let report = sim
            .run(&s.output_times(), Some(window), &mut samples)
            .unwrap();
        let mut braking = 0usize;
        for obs in &samples {
            let expected = recomputed(obs);
            assert!(
                (obs.absolute_power - expected).abs() <= 1e-12 * (1.0 + expected),
                "n = {links} ({form}), t = {}: {} vs {expected}",
                obs.t,
                obs.absolute_power
            );
            assert!(obs.absolute_power >= obs.power.abs() - 1e-12 * (1.0 + expected));
            if obs.absolute_power > obs.power.abs() * (1.0 + 1e-6) + 1e-9 {
                braking += 1;
            }
        }
        // More than one joint: joints doing negative work make Σ|P_i|
        // differ from |Σ P_i|; with one joint they coincide.
        if links > 2 {
            assert!(braking > samples.len() / 10, "n = {links}: {braking}");
        } else {
            assert_eq!(braking, 0);
        }

        // The time mean over the window, by the trapezoid rule on the
        // samples, against the metrics' own quadrature.
        let m = report.metrics.unwrap();
        let inside: Vec<&Observation> = samples
            .iter()
            .filter(|o| o.t >= window.start - 1e-12 && o.t <= window.end + 1e-12)
            .collect();
        let first = inside.first().unwrap().t;
        let last = inside.last().unwrap().t;
        assert!(first - window.start < 1e-3 && window.end - last < 1e-3);
        let integral: f64 = inside
            .windows(2)
            .map(|w| 0.5 * (w[0].absolute_power + w[1].absolute_power) * (w[1].t - w[0].t))
            .sum();
        let mean = integral / (last - first);
        assert!(m.mean_absolute_power > 0.0);
        assert!(
            (mean - m.mean_absolute_power).abs() < 1e-3 * m.mean_absolute_power,
            "n = {links} ({form}): trapezoid {mean} W vs metrics {} W",
            m.mean_absolute_power
        );
    }
}
