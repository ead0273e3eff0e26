//! The energy of the snake on viscous ground written out here, in each
//! link's frame, from the chain walk, independently of the model: the
//! terms of the energy balance the metric and actuator tests check.

use super::chain_velocities;
use snake_scenario::Scenario;

/// Friction power Σ (f·v) + Σ τ_R θ̇ (W, ≤ 0) at one state, from an
/// implementation of the friction law written here in each link's frame.
pub fn friction_power(s: &Scenario, state: &[f64]) -> f64 {
    let n = s.robot.links as usize;
    let (l, j) = (s.robot.half_length, s.robot.inertia);
    let (ct, cn) = (s.friction.ct, s.friction.cn);
    let theta = &state[..n];
    let rate = &state[n + 2..2 * n + 2];
    let (vx, vy) = chain_velocities(theta, rate, l, state[2 * n + 2], state[2 * n + 3]);
    let mut p = 0.0;
    for i in 0..n {
        let (sn, cs) = theta[i].sin_cos();
        let along = vx[i] * cs + vy[i] * sn;
        let across = -vx[i] * sn + vy[i] * cs;
        p -= ct * along * along + cn * across * across;
        p -= cn * j * rate[i] * rate[i];
    }
    p
}

/// Kinetic energy ½m Σ|v_i|² + ½J Σ θ̇_i² (J), from the chain walk.
pub fn kinetic_energy(s: &Scenario, state: &[f64]) -> f64 {
    let n = s.robot.links as usize;
    let (l, m, j) = (s.robot.half_length, s.robot.mass, s.robot.inertia);
    let theta = &state[..n];
    let rate = &state[n + 2..2 * n + 2];
    let (vx, vy) = chain_velocities(theta, rate, l, state[2 * n + 2], state[2 * n + 3]);
    let trans: f64 = vx.iter().zip(&vy).map(|(a, b)| a * a + b * b).sum();
    let rot: f64 = rate.iter().map(|w| w * w).sum();
    0.5 * m * trans + 0.5 * j * rot
}
