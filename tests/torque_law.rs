//! A joint-torque law evaluated inside the integrator
//! (`Simulation::advance_to_with`): a PD law written here, with the paper's
//! reference written out in closed form, gives the built-in PD's motion to
//! the integrator's tolerance; holding the same law's torques between
//! calls does not (the trap the method exists to avoid).

use snake_core::{Simulation, TorqueLaw};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// u_i = kp (φ_i,ref − φ_i) − kd φ̇_i with the paper's link-form reference
/// φ_i,ref = −2α sin(β/2) cos(ωt + (i−1)β + β/2).
struct PaperPd {
    n: usize,
    kp: f64,
    kd: f64,
    evaluations: u64,
}

impl TorqueLaw for PaperPd {
    fn torques(&mut self, t: f64, state: &[f64], u: &mut [f64]) -> bool {
        self.evaluations += 1;
        let (alpha, omega, beta) = (30f64.to_radians(), 3.0, 60f64.to_radians());
        let n = self.n;
        for i in 0..n - 1 {
            let reference = -2.0
                * alpha
                * (beta / 2.0).sin()
                * (omega * t + i as f64 * beta + beta / 2.0).cos();
            let phi = state[i] - state[i + 1];
            let rate = state[n + 2 + i] - state[n + 3 + i];
            u[i] = self.kp * (reference - phi) - self.kd * rate;
        }
        true
    }
}

fn tight(kp: f64, kd: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.solver.rtol = 1e-11;
    s.solver.atol = 1e-13;
    s.controller.kp = kp;
    s.controller.kd = kd;
    s
}

#[test]
fn a_pd_law_inside_the_integrator_equals_the_built_in_pd() {
    for (kp, kd) in [(100.0, 1.0), (500.0, 5.0)] {
        let builtin = tight(kp, kd);
        let external = builtin
            .with_override_str("controller.kind=external", "test")
            .unwrap();
        let mut a = Simulation::from_scenario(&builtin.to_valid("test").unwrap()).unwrap();
        let mut b = Simulation::from_scenario(&external.to_valid("test").unwrap()).unwrap();
        let mut law = PaperPd {
            n: 5,
            kp,
            kd,
            evaluations: 0,
        };
        for k in 1..=30 {
            let t = k as f64 * 0.1;
            a.advance_to(t).unwrap();
            b.advance_to_with(t, &mut law).unwrap();
        }
        let worst = a
            .state()
            .iter()
            .zip(b.state())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "kp = {kp}: states differ by {worst}");
        assert!(law.evaluations as f64 >= b.stats().rhs_evaluations as f64 - 31.0);
    }
}

#[test]
fn holding_the_laws_torques_between_calls_is_not_the_same() {
    // The sampled loop (torques held for 1 ms) at kp = 500, kd = 5 drifts
    // far from the continuous law: the reason advance_to_with exists.
    let mut s = Scenario::paper();
    s.controller.kp = 500.0;
    s.controller.kd = 5.0;
    s.simulation.duration = 2.0;
    let external = s
        .with_override_str("controller.kind=external", "test")
        .unwrap();
    let mut continuous = Simulation::from_scenario(&external.to_valid("test").unwrap()).unwrap();
    let mut held = Simulation::from_scenario(&external.to_valid("test").unwrap()).unwrap();
    let mut law = PaperPd {
        n: 5,
        kp: 500.0,
        kd: 5.0,
        evaluations: 0,
    };
    let mut u = [0.0; 4];
    let mut blew_up = false;
    for k in 1..=2000 {
        let t = k as f64 * 1e-3;
        continuous.advance_to_with(t, &mut law).unwrap();
        let now = held.time();
        law.torques(now, held.state(), &mut u);
        held.set_external_torques(&u).unwrap();
        if held.advance_to(t).is_err() {
            blew_up = true;
            break;
        }
    }
    assert!(!blew_up);
    // Held for 1 ms, the loop is unstable: the torques chatter at about
    // 1.5 kN·m, where the continuous law needs a few N·m.
    let mut smooth = [0.0; 4];
    let t = continuous.time();
    law.torques(t, continuous.state(), &mut smooth);
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(peak(&smooth) < 20.0, "{smooth:?}");
    assert!(peak(&u) > 200.0, "{u:?}");
}

#[test]
fn a_torque_law_needs_external_control_and_may_abort() {
    let mut sim = Simulation::from_scenario(&Scenario::paper().to_valid("test").unwrap()).unwrap();
    struct Zero;
    impl TorqueLaw for Zero {
        fn torques(&mut self, _: f64, _: &[f64], u: &mut [f64]) -> bool {
            u.fill(0.0);
            true
        }
    }
    assert!(sim.advance_to_with(1.0, &mut Zero).is_err());
    let external = Scenario::paper()
        .with_override_str("controller.kind=external", "test")
        .unwrap();
    let mut sim = Simulation::from_scenario(&external.to_valid("test").unwrap()).unwrap();
    struct Fails;
    impl TorqueLaw for Fails {
        fn torques(&mut self, t: f64, _: &[f64], u: &mut [f64]) -> bool {
            u.fill(0.0);
            t < 0.5
        }
    }
    let e = sim.advance_to_with(1.0, &mut Fails).unwrap_err();
    assert!(
        matches!(e, snake_core::SolverError::NonFiniteState { .. }),
        "{e}"
    );
    assert!(sim.time() < 0.5 + 0.1 && sim.state().iter().all(|v| v.is_finite()));
}

#[test]
fn a_run_with_a_law_reports_the_laws_torques_and_energy() {
    struct Discard;
    impl snake_core::SampleSink for Discard {
        type Error = std::convert::Infallible;
        fn sample(&mut self, _: &snake_core::Observation) -> Result<(), Self::Error> {
            Ok(())
        }
    }
    let mut builtin = tight(100.0, 1.0);
    builtin.simulation.duration = 8.0;
    let external = builtin
        .with_override_str("controller.kind=external", "test")
        .unwrap();
    let window = snake_scenario::run::metrics_window(&builtin, 0.0, None).unwrap();
    let times: Vec<f64> = (0..=80).map(|k| k as f64 * 0.1).collect();
    let mut a = Simulation::from_scenario(&builtin.to_valid("test").unwrap()).unwrap();
    let mut samples_a = Vec::new();
    let ra = a
        .run(times.as_slice(), Some(window), &mut samples_a)
        .unwrap();
    let mut b = Simulation::from_scenario(&external.to_valid("test").unwrap()).unwrap();
    let mut samples_b: Vec<snake_core::Observation> = Vec::new();
    let mut law = PaperPd {
        n: 5,
        kp: 100.0,
        kd: 1.0,
        evaluations: 0,
    };
    let rb = b
        .run_with(
            times.as_slice(),
            Some(window),
            &mut samples_b,
            None,
            &mut law,
        )
        .unwrap();
    let (ma, mb) = (ra.metrics.unwrap(), rb.metrics.unwrap());
    for (x, y, what) in [
        (ma.energy, mb.energy, "energy"),
        (ma.mean_power, mb.mean_power, "mean_power"),
        (ma.peak_torque, mb.peak_torque, "peak_torque"),
        (ma.mean_forward_velocity, mb.mean_forward_velocity, "speed"),
    ] {
        assert!((x - y).abs() < 1e-8 * (1.0 + x.abs()), "{what}: {x} vs {y}");
    }
    assert!(ma.energy > 0.1);
    let last = |s: &[snake_core::Observation]| s.last().unwrap().torques.clone();
    for (x, y) in last(&samples_a).iter().zip(last(&samples_b)) {
        assert!((x - y).abs() < 1e-8, "sampled torques {x} vs {y}");
    }
    let _ = Discard;
}
