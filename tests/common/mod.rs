//! Reference problems shared by the integration tests.
#![allow(dead_code)]

pub mod alloc;
pub mod energy;
pub mod order;
pub mod scenarios;

use snake_core::integrate::OdeSystem;
use snake_core::{Controller, GaitForm, GaitKind, RobotParams, Serpenoid, ViscousFriction};

/// y' = cos(t)·y, y(0) = 1: y = exp(sin t). Non-autonomous, so wrong nodes
/// c_i show up as a loss of order.
pub struct ExpSin;

impl ExpSin {
    pub fn exact(t: f64) -> f64 {
        t.sin().exp()
    }
}

impl OdeSystem for ExpSin {
    fn dimension(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = t.cos() * y[0];
    }
}

/// A forced, damped oscillator with a known solution, two components:
/// x'' + x = cos(2t), x(0) = 1, x'(0) = 0 ⇒ x = (4/3) cos t − (1/3) cos 2t.
pub struct ForcedOscillator;

impl ForcedOscillator {
    pub fn exact(t: f64) -> [f64; 2] {
        [
            4.0 / 3.0 * t.cos() - (2.0 * t).cos() / 3.0,
            -4.0 / 3.0 * t.sin() + 2.0 / 3.0 * (2.0 * t).sin(),
        ]
    }
}

impl OdeSystem for ForcedOscillator {
    fn dimension(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = -y[0] + (2.0 * t).cos();
    }
}

/// Least-squares slope of log(y) against log(x).
pub fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// A small deterministic generator (xorshift64*), so that "random" test
/// states are the same on every run.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// Link CM positions computed independently of the model's K matrix, by
/// walking the chain (x_{i+1} = x_i + l cos θ_i + l cos θ_{i+1}) and shifting
/// so that the mean is the CM.
pub fn chain_positions(theta: &[f64], l: f64, px: f64, py: f64) -> (Vec<f64>, Vec<f64>) {
    let n = theta.len();
    let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n - 1 {
        x[i + 1] = x[i] + l * (theta[i].cos() + theta[i + 1].cos());
        y[i + 1] = y[i] + l * (theta[i].sin() + theta[i + 1].sin());
    }
    let (mx, my) = (
        x.iter().sum::<f64>() / n as f64,
        y.iter().sum::<f64>() / n as f64,
    );
    (
        x.iter().map(|v| v - mx + px).collect(),
        y.iter().map(|v| v - my + py).collect(),
    )
}

/// Link CM velocities by differentiating the chain walk.
pub fn chain_velocities(
    theta: &[f64],
    rate: &[f64],
    l: f64,
    vx: f64,
    vy: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = theta.len();
    let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n - 1 {
        x[i + 1] = x[i] - l * (theta[i].sin() * rate[i] + theta[i + 1].sin() * rate[i + 1]);
        y[i + 1] = y[i] + l * (theta[i].cos() * rate[i] + theta[i + 1].cos() * rate[i + 1]);
    }
    let (mx, my) = (
        x.iter().sum::<f64>() / n as f64,
        y.iter().sum::<f64>() / n as f64,
    );
    (
        x.iter().map(|v| v - mx + vx).collect(),
        y.iter().map(|v| v - my + vy).collect(),
    )
}

/// A serpenoid with random form, amplitude, frequency, phase and offset
/// (wide ranges, for checks of the reference formulas).
pub fn random_serpenoid(rng: &mut Rng) -> Serpenoid {
    let kind = random_gait_kind(rng);
    serpenoid_in(rng, kind, (0.1, 8.0), 3.0, 1.0)
}

/// A serpenoid of `kind` with either form at random, amplitude in ±1 rad,
/// angular frequency in `frequency` (rad/s), phase shift in ±`phase` rad
/// and offset in ±`offset` rad (drawn in that order).
fn serpenoid_in(
    rng: &mut Rng,
    kind: GaitKind,
    frequency: (f64, f64),
    phase: f64,
    offset: f64,
) -> Serpenoid {
    Serpenoid {
        kind,
        form: if rng.unit() < 0.5 {
            GaitForm::Links
        } else {
            GaitForm::Joints
        },
        amplitude: rng.range(-1.0, 1.0),
        angular_frequency: rng.range(frequency.0, frequency.1),
        phase_shift: rng.range(-phase, phase),
        offset: rng.range(-offset, offset),
    }
}

/// A random robot of `n` links, ground, gait and PD controller (either
/// form), over moderate ranges: the cases on which the formulations of the
/// dynamics are compared.
pub fn random_model_parts(
    rng: &mut Rng,
    n: usize,
) -> (RobotParams, ViscousFriction, Serpenoid, Controller) {
    let params = RobotParams {
        links: n,
        half_length: rng.range(0.05, 0.5),
        mass: rng.range(0.2, 3.0),
        inertia: rng.range(0.001, 0.05),
    };
    let friction = ViscousFriction {
        tangential: rng.range(0.0, 2.0),
        normal: rng.range(0.0, 20.0),
        link_torque: true,
    };
    let gait = serpenoid_in(rng, GaitKind::LateralUndulation, (0.5, 6.0), 2.0, 0.5);
    let (kp, kd) = (rng.range(0.0, 200.0), rng.range(0.0, 5.0));
    let controller = if rng.unit() < 0.5 {
        Controller::Pd { kp, kd }
    } else {
        Controller::PdReferenceRate { kp, kd }
    };
    (params, friction, gait, controller)
}

/// A random state of the n-link snake, (θ, p, θ̇, ṗ): angles in ±2 rad,
/// CM position in ±5 m, angular rates in ±3 rad/s, CM velocity in
/// ±0.5 m/s, drawn in that order.
pub fn random_state(rng: &mut Rng, n: usize) -> Vec<f64> {
    (0..2 * n + 4)
        .map(|i| {
            if i < n {
                rng.range(-2.0, 2.0) // θ
            } else if i < n + 2 {
                rng.range(-5.0, 5.0) // p
            } else if i < 2 * n + 2 {
                rng.range(-3.0, 3.0) // θ̇
            } else {
                rng.range(-0.5, 0.5) // ṗ
            }
        })
        .collect()
}

/// Lateral undulation or eel-like, at random.
pub fn random_gait_kind(rng: &mut Rng) -> GaitKind {
    if rng.unit() < 0.5 {
        GaitKind::LateralUndulation
    } else {
        GaitKind::EelLike
    }
}

/// Every sample of a run of `s` (validated as "test").
pub fn samples_of(s: &snake_scenario::Scenario) -> Vec<snake_core::Observation> {
    let mut out = Vec::new();
    snake_scenario::run::run_scenario(
        &s.to_valid("test").unwrap(),
        &snake_scenario::run::RunOptions::default(),
        &mut out,
    )
    .unwrap();
    out
}

/// The largest distance (m) between two CM tracks sampled at the same
/// times.
pub fn max_distance(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p.0 - q.0).hypot(p.1 - q.1))
        .fold(0.0, f64::max)
}

/// Dormand–Prince's stages on the step (t₀, t₀ + h] recomputed from the
/// tableau, independently of the stepper, and Hairer's h·λ from them (as
/// the explicit stepper's built-in test should see it).
pub fn recomputed_h_lambda<S: OdeSystem + ?Sized>(
    system: &mut S,
    t0: f64,
    h: f64,
    y0: &[f64],
) -> Option<f64> {
    use snake_core::integrate::{dopri5_stiffness_estimate, tableau};
    let n = y0.len();
    let mut k = vec![vec![0.0; n]; 7];
    let mut arg = vec![0.0; n];
    let mut y6 = vec![0.0; n];
    system.rhs(t0, y0, &mut k[0]);
    for s in 1..7 {
        for i in 0..n {
            arg[i] = y0[i] + h * (0..s).map(|j| tableau::A[s][j] * k[j][i]).sum::<f64>();
        }
        system.rhs(t0 + tableau::C[s] * h, &arg, &mut k[s]);
        if s == 5 {
            y6.copy_from_slice(&arg);
        }
    }
    // arg is now y₁ (row 7 of A is b), k[6] = f(y₁), k[5] = f(ŷ₆).
    dopri5_stiffness_estimate(h, &arg, &y6, &k[6], &k[5])
}
