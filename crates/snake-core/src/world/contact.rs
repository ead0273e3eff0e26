//! The contact law between a capsule link and a peg or a wall
//! (docs/model.md, "Contact with obstacles"): penetration, normal and
//! contact point, Hunt–Crossley normal force, smoothed-Coulomb tangential
//! force, and the force and torque about the link's CM.

/// The parameters of the contact law (`[contact]`, with the link radius
/// and the smoothing velocity of the ground's Coulomb sign).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Stiffness k (N/m), > 0.
    pub stiffness: f64,
    /// Hunt–Crossley damping c (s/m), ≥ 0.
    pub damping: f64,
    /// Obstacle friction coefficient μ_o (dimensionless), ≥ 0.
    pub friction: f64,
    /// Smoothing velocity ε of tanh(v_s/ε) (m/s), > 0.
    pub smoothing_velocity: f64,
}

impl ContactLaw {
    /// The defaults: k = 1e4 N/m, c = 5 s/m, μ_o = 0, ε = 1e-3 m/s.
    pub const DEFAULT: ContactLaw = ContactLaw {
        stiffness: 1e4,
        damping: 5.0,
        friction: 0.0,
        smoothing_velocity: 1e-3,
    };
}

/// One link's kinematic state, as the contact law needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkState {
    /// CM position (m).
    pub x: f64,
    /// CM position (m).
    pub y: f64,
    /// sin θ.
    pub sin: f64,
    /// cos θ.
    pub cos: f64,
    /// CM velocity (m/s).
    pub vx: f64,
    /// CM velocity (m/s).
    pub vy: f64,
    /// Angular velocity θ̇ (rad/s).
    pub rate: f64,
}

/// The force of one contact on a link.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// Penetration δ (m), > 0 in contact.
    pub penetration: f64,
    /// Unit normal ν (from the obstacle towards the link).
    pub normal: [f64; 2],
    /// Contact point q_c on the link's surface (m).
    pub point: [f64; 2],
    /// Normal force f_n ≥ 0 (N).
    pub normal_force: f64,
    /// Tangential force f_t (N), along τ = (−ν_y, ν_x).
    pub tangential_force: f64,
    /// Force F = f_n ν + f_t τ on the link (N).
    pub force: [f64; 2],
    /// Torque (q_c − r) × F about the link's CM (N·m).
    pub torque: f64,
    /// Power F·v_c of the contact force at the contact point (W, ≤ 0
    /// when dissipating or storing).
    pub power: f64,
}

/// The contact force at a contact of penetration `delta` > 0 along the
/// unit normal `nu`, the contact point being `q_c` on the link `link`.
#[inline(always)]
pub fn force_at(
    law: &ContactLaw,
    link: &LinkState,
    delta: f64,
    nu: [f64; 2],
    qc: [f64; 2],
) -> ContactForce {
    let arm = [qc[0] - link.x, qc[1] - link.y];
    let vc = [link.vx - link.rate * arm[1], link.vy + link.rate * arm[0]];
    let delta_rate = -(vc[0] * nu[0] + vc[1] * nu[1]);
    let fn_ = (law.stiffness * delta * (1.0 + law.damping * delta_rate)).max(0.0);
    let tau = [-nu[1], nu[0]];
    let slip = vc[0] * tau[0] + vc[1] * tau[1];
    let ft = if law.friction == 0.0 {
        0.0
    } else {
        -law.friction * fn_ * (slip / law.smoothing_velocity).tanh()
    };
    let force = [fn_ * nu[0] + ft * tau[0], fn_ * nu[1] + ft * tau[1]];
    ContactForce {
        penetration: delta,
        normal: nu,
        point: qc,
        normal_force: fn_,
        tangential_force: ft,
        force,
        torque: arm[0] * force[1] - arm[1] * force[0],
        power: force[0] * vc[0] + force[1] * vc[1],
    }
}

/// Penetration of a capsule link (half length `l`, radius `r`) into a
/// circular obstacle (centre `c`, radius `big_r`), with the normal and the
/// contact point: the closest point on the link's axis
/// q = r_i + s t_i, s = clamp((c − r_i)·t_i, −l, l), d = |q − c|,
/// δ = R + r − d, ν = (q − c)/d (n_i if d = 0), q_c = q − r ν.
#[inline]
pub fn peg_geometry(
    link: &LinkState,
    l: f64,
    r: f64,
    c: [f64; 2],
    big_r: f64,
) -> (f64, [f64; 2], [f64; 2]) {
    let (q, dv, d2) = closest_point(link, l, c);
    finish_peg(link, r, big_r, q, dv, d2.sqrt())
}

/// The closest point q on the link's axis to `c`, q − c and |q − c|².
#[inline]
fn closest_point(link: &LinkState, l: f64, c: [f64; 2]) -> ([f64; 2], [f64; 2], f64) {
    let (t0, t1) = (link.cos, link.sin);
    let s = ((c[0] - link.x) * t0 + (c[1] - link.y) * t1).clamp(-l, l);
    let q = [link.x + s * t0, link.y + s * t1];
    let dv = [q[0] - c[0], q[1] - c[1]];
    (q, dv, dv[0] * dv[0] + dv[1] * dv[1])
}

/// |q − c|² for the closest point q on the link's axis to `c` (m²).
#[inline]
pub fn axis_distance_sq(link: &LinkState, l: f64, c: [f64; 2]) -> f64 {
    closest_point(link, l, c).2
}

#[inline]
fn finish_peg(
    link: &LinkState,
    r: f64,
    big_r: f64,
    q: [f64; 2],
    dv: [f64; 2],
    d: f64,
) -> (f64, [f64; 2], [f64; 2]) {
    let nu = if d > 0.0 {
        [dv[0] / d, dv[1] / d]
    } else {
        [-link.sin, link.cos]
    };
    (big_r + r - d, nu, [q[0] - r * nu[0], q[1] - r * nu[1]])
}

/// The penetration δ of [`peg_geometry`] (m) if it is above `floor` (m),
/// else `None`: the square root is taken only for pegs that matter.
#[inline]
pub fn peg_penetration_above(
    link: &LinkState,
    l: f64,
    r: f64,
    c: [f64; 2],
    big_r: f64,
    floor: f64,
) -> Option<f64> {
    let (_, _, d2) = closest_point(link, l, c);
    let beyond = big_r + r - floor;
    (d2 < beyond * beyond).then(|| big_r + r - d2.sqrt())
}

/// The force of a circular obstacle on a link, if they touch (δ > 0).
#[inline(always)]
pub fn peg_force(
    law: &ContactLaw,
    link: &LinkState,
    l: f64,
    r: f64,
    c: [f64; 2],
    big_r: f64,
) -> Option<ContactForce> {
    let (q, dv, d2) = closest_point(link, l, c);
    let reach = big_r + r;
    if d2 >= reach * reach {
        return None;
    }
    let (delta, nu, qc) = finish_peg(link, r, big_r, q, dv, d2.sqrt());
    (delta > 0.0).then(|| force_at(law, link, delta, nu, qc))
}

/// Penetration of the link end e = r_i + `side`·l·t_i (`side` = ±1) into
/// the half-plane wall through `point` with unit normal `w` (free space on
/// its side): δ = r − (e − point)·w, ν = w, q_c = e − r w.
#[inline]
pub fn wall_geometry(
    link: &LinkState,
    l: f64,
    r: f64,
    side: f64,
    point: [f64; 2],
    w: [f64; 2],
) -> (f64, [f64; 2], [f64; 2]) {
    let e = [link.x + side * l * link.cos, link.y + side * l * link.sin];
    let g = (e[0] - point[0]) * w[0] + (e[1] - point[1]) * w[1];
    (r - g, w, [e[0] - r * w[0], e[1] - r * w[1]])
}

/// The force of a wall on one end of a link, if it touches (δ > 0).
#[inline]
pub fn wall_force(
    law: &ContactLaw,
    link: &LinkState,
    l: f64,
    r: f64,
    side: f64,
    point: [f64; 2],
    w: [f64; 2],
) -> Option<ContactForce> {
    let (delta, nu, qc) = wall_geometry(link, l, r, side, point, w);
    (delta > 0.0).then(|| force_at(law, link, delta, nu, qc))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link_at_origin() -> LinkState {
        LinkState {
            x: 0.0,
            y: 0.0,
            sin: 0.0,
            cos: 1.0,
            vx: 0.0,
            vy: 0.0,
            rate: 0.0,
        }
    }

    const LAW: ContactLaw = ContactLaw {
        stiffness: 1000.0,
        damping: 2.0,
        friction: 0.5,
        smoothing_velocity: 0.01,
    };

    /// A peg beside the middle of a link at rest: a pure normal push, no
    /// torque. Link along x, half length 0.1, radius 0.02; peg of radius
    /// 0.05 at (0, 0.06): d = 0.06, δ = 0.07 − 0.06 = 0.01, f_n = 10 N
    /// along −y, at the contact point (0, −0.02)... on the surface facing
    /// the peg: q_c = q − r ν = (0, 0) − 0.02·(0, −1) = (0, 0.02).
    #[test]
    fn a_peg_beside_the_middle_pushes_without_torque() {
        let f = peg_force(&LAW, &link_at_origin(), 0.1, 0.02, [0.0, 0.06], 0.05).unwrap();
        assert!((f.penetration - 0.01).abs() < 1e-15);
        assert_eq!(f.normal, [0.0, -1.0]);
        assert!((f.point[1] - 0.02).abs() < 1e-15 && f.point[0] == 0.0);
        assert!((f.force[1] + 10.0).abs() < 1e-12 && f.force[0].abs() < 1e-15);
        assert!(f.torque.abs() < 1e-15);
    }

    /// A peg beside the link off its middle, at x = 0.05: the same push
    /// with a torque (q_c − r) × F = (0.05, 0.02) × (0, −10) = −0.5 N·m.
    #[test]
    fn a_peg_beside_off_the_middle_gives_a_torque() {
        let f = peg_force(&LAW, &link_at_origin(), 0.1, 0.02, [0.05, 0.06], 0.05).unwrap();
        assert!((f.torque + 0.5).abs() < 1e-12, "{}", f.torque);
    }

    /// A peg in front of the link's end, on its axis at x = 0.16: the
    /// closest point is the end (0.1, 0), d = 0.06, δ = 0.01, ν = (−1, 0),
    /// F = (−10, 0) at (0.12, 0): along the axis, no torque.
    #[test]
    fn a_peg_in_front_pushes_along_the_axis() {
        let f = peg_force(&LAW, &link_at_origin(), 0.1, 0.02, [0.16, 0.0], 0.05).unwrap();
        assert!((f.force[0] + 10.0).abs() < 1e-12 && f.force[1].abs() < 1e-15);
        assert!((f.point[0] - 0.12).abs() < 1e-15);
        assert!(f.torque.abs() < 1e-15);
    }

    /// A peg at an end, beside it at 45°: centre (0.1 + a, a) with
    /// a = 0.06/√2: d = 0.06, ν = −(1, 1)/√2, F = 10 ν at
    /// q_c = (0.1, 0) − 0.02 ν; torque = (q_c − 0) × F = 0.1·F_y
    /// (the component of q_c along ν gives none) = −1/√2 N·m.
    #[test]
    fn a_peg_at_an_end_gives_the_hand_torque() {
        let a = 0.06 / 2f64.sqrt();
        let f = peg_force(&LAW, &link_at_origin(), 0.1, 0.02, [0.1 + a, a], 0.05).unwrap();
        let h = 1.0 / 2f64.sqrt();
        assert!((f.force[0] + 10.0 * h).abs() < 1e-12);
        assert!((f.force[1] + 10.0 * h).abs() < 1e-12);
        assert!((f.torque + h).abs() < 1e-12, "{}", f.torque);
    }

    /// A wall y ≥ −0.1 (normal +y) under a link tilted by 30° down at its
    /// tail: the tail end e = −0.2·(cos 30°, sin 30°)... link at angle
    /// θ = 30°, half length 0.2, CM at (0, 0): tail end (−0.1732, −0.1);
    /// g = 0, δ = r = 0.02, F = (0, 20) at q_c = (−0.1732, −0.12):
    /// torque = (−0.1732)·20 = −3.464 N·m.
    #[test]
    fn a_wall_pushes_a_link_end_with_the_hand_torque() {
        let th = 30f64.to_radians();
        let link = LinkState {
            sin: th.sin(),
            cos: th.cos(),
            ..link_at_origin()
        };
        let f = wall_force(&LAW, &link, 0.2, 0.02, -1.0, [0.0, -0.1], [0.0, 1.0]).unwrap();
        assert!((f.penetration - 0.02).abs() < 1e-15);
        assert!((f.force[1] - 20.0).abs() < 1e-12 && f.force[0] == 0.0);
        assert!((f.torque + 0.2 * th.cos() * 20.0).abs() < 1e-12);
        // The head end is 0.2 above the wall: no contact.
        assert!(wall_force(&LAW, &link, 0.2, 0.02, 1.0, [0.0, -0.1], [0.0, 1.0]).is_none());
    }

    /// The normal force is continuous at onset (→ 0 as δ → 0, whatever the
    /// approach speed), never negative (a link leaving fast is not
    /// pulled), and grows with the approach speed (damping). Friction
    /// opposes the slip.
    #[test]
    fn the_normal_force_is_continuous_and_never_pulls() {
        for vy in [-5.0, -0.5, 0.0, 0.5, 5.0] {
            let link = LinkState {
                vy,
                vx: 0.3,
                ..link_at_origin()
            };
            for delta in [1e-12, 1e-9, 1e-6, 1e-3, 1e-2] {
                let c = [0.0, 0.07 - delta];
                let f = peg_force(&LAW, &link, 0.1, 0.02, c, 0.05).unwrap();
                assert!(f.normal_force >= 0.0);
                assert!(
                    f.normal_force <= LAW.stiffness * delta * (1.0 + LAW.damping * 5.0) + 1e-12
                );
                // Slip +x (v_c·τ with τ = (1, 0) for ν = (0, −1)): f_t ≤ 0.
                assert!(f.tangential_force <= 0.0);
                if vy < -1.0 / LAW.damping {
                    // Leaving faster than 1/c: the law would pull; clamped.
                    assert_eq!(f.normal_force, 0.0);
                }
            }
        }
        // Approaching (link moving towards the peg at +y) is stiffer.
        let toward = LinkState {
            vy: 0.4,
            ..link_at_origin()
        };
        let a = peg_force(&LAW, &toward, 0.1, 0.02, [0.0, 0.06], 0.05).unwrap();
        let b = peg_force(&LAW, &link_at_origin(), 0.1, 0.02, [0.0, 0.06], 0.05).unwrap();
        assert!((a.normal_force - 10.0 * (1.0 + 2.0 * 0.4)).abs() < 1e-12);
        assert!(a.normal_force > b.normal_force);
        // Just out of contact: none.
        assert!(peg_force(&LAW, &link_at_origin(), 0.1, 0.02, [0.0, 0.0700001], 0.05).is_none());
    }
}
