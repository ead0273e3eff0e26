//! The world (obstacles, walls, slope, friction patches) checked against
//! physics and closed forms, not against the code's own output:
//!
//! * the contact law by hand through the whole model (both formulations):
//!   a peg beside, in front of and at an end of a link, a wall against a
//!   link end, at rest and moving (damping, obstacle friction); the CM
//!   acceleration and the rate of angular momentum against ΣF and Σ q × F;
//!   the normal force zero at every located onset and never negative;
//! * the broad phase: 10,000 far pegs change no trajectory;
//! * a patch hand case (the last listed patch containing a CM wins) on a
//!   slope, through the model;
//! * scenario keys: parsed, refused with the key, range and line, `--set`
//!   of nested keys, a penetrating start refused naming link and obstacle;
//! * energy: with frictionless, undamped pegs the contact is conservative
//!   (joint work = ΔKE + ground losses + elastic energy), with damping or
//!   obstacle friction the loss is positive and the balance (contact power
//!   from an independent implementation of the contact law) closes;
//! * isotropic friction: a staggered peg lattice moves the snake, the flat
//!   floor does not;
//! * both formulations agree on a contact-rich run; events land contact
//!   onsets on δ = 0;
//! * slope: terminal velocities of a passive straight snake (along and
//!   across its links), Coulomb holding and sliding at g(sin σ − μ cos σ),
//!   the energy balance with gravity's work;
//! * patches: a run stepped without event location at a small maximum step
//!   converges to the event-located run; no accepted step straddles a
//!   crossing.

mod common;

use common::{chain_positions, chain_velocities, samples_of};
use snake_core::integrate::{DormandPrince, OdeSystem, SolverOptions, Stepper};
use snake_core::{Formulation, Simulation, SnakeModel};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

fn tight(mut s: Scenario, rtol: f64) -> Scenario {
    s.solver.rtol = rtol;
    s.solver.atol = rtol * 1e-2;
    s
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(text, "test.toml").unwrap()
}

/// The paper's snake with isotropic friction (ct = cn = 1) among a
/// staggered lattice of pegs: the snake can move only by pushing on them.
const PEGS: &str = r#"
[friction]
ct = 1.0
cn = 1.0
[obstacles.lattice]
spacing = 0.3
radius = 0.05
x = [-3.0, 12.0]
y = [-3.15, 3.15]
stagger = true
[simulation]
duration = 10.0
output_interval = 0.5
"#;

#[test]
fn world_keys_parse_and_bad_values_name_key_range_and_line() {
    let text = "[robot]\nradius = 0.02\n\n[[obstacle]]\ncenter = [1.0, 2.0]\nradius = 0.1\n\n[[obstacle]]\ncenter = [3.0, 2.0]\nradius = -1.0\n";
    let e = Scenario::from_toml_str(text, "w.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("w.toml:10") && e.contains("obstacle.1.radius") && e.contains("> 0"),
        "{e}"
    );
    let e = Scenario::from_toml_str("[robot]\nradius = 0.5\n", "w.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("w.toml:2") && e.contains("robot.radius") && e.contains("half_length"),
        "{e}"
    );
    for (bad, key) in [
        ("[contact]\nstiffness = 0\n", "contact.stiffness"),
        ("[contact]\nstiffness = 1e300\n", "contact.stiffness"),
        ("[contact]\ndamping = -1\n", "contact.damping"),
        ("[contact]\nfriction = nan\n", "contact.friction"),
        ("[terrain]\nslope_deg = 90\n", "terrain.slope_deg"),
        ("[terrain]\nslope_deg = -1\n", "terrain.slope_deg"),
        ("[terrain]\ndownhill_deg = inf\n", "terrain.downhill_deg"),
        ("[[wall]]\npoint = [0, -1]\nnormal = [0, 0]\n", "wall.0.normal"),
        ("[obstacles.lattice]\nspacing = 0\nradius = 0.1\nx = [0, 1]\ny = [0, 1]\n", "obstacles.lattice.spacing"),
        ("[obstacles.lattice]\nspacing = 1e-6\nradius = 1e-7\nx = [0, 100]\ny = [0, 100]\n", "obstacles.lattice.spacing"),
        ("[obstacles.lattice]\nspacing = 1\nradius = 0.1\nx = [2, 1]\ny = [0, 1]\n", "obstacles.lattice.x"),
        ("[[terrain.patch]]\nshape = \"circle\"\ncenter = [0, 0]\n", "terrain.patch.0.radius"),
        ("[[terrain.patch]]\nshape = \"circle\"\ncenter = [0, 0]\nradius = 1\nx = [0, 1]\n", "terrain.patch.0.x"),
        ("[[terrain.patch]]\nshape = \"half_plane\"\npoint = [0, 0]\nnormal = [1, 0]\nmu_n = -2\n", "terrain.patch.0.mu_n"),
    ] {
        let e = Scenario::from_toml_str(bad, "b.toml").unwrap_err().to_string();
        assert!(e.contains(key), "{bad}: {e}");
    }
    // A wrong shape name or key is a parse error naming it.
    let e = Scenario::from_toml_str("[[terrain.patch]]\nshape = \"square\"\n", "b.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("square"), "{e}");

    // Nested keys through --set (what a sweep uses).
    let s = scenario(PEGS);
    let t = s
        .with_override_str("obstacles.lattice.spacing=0.7", "--set")
        .unwrap();
    assert_eq!(t.obstacles.lattice.unwrap().spacing, 0.7);
    let e = s
        .with_override_str("obstacles.lattice.spacing=-1", "--set")
        .unwrap_err()
        .to_string();
    assert!(e.contains("obstacles.lattice.spacing"), "{e}");
    let p = scenario("[[terrain.patch]]\nshape = \"half_plane\"\npoint = [1, 0]\nnormal = [1, 0]\nmodel = \"coulomb\"\n");
    let q = p
        .with_override_str("terrain.patch.0.mu_n=0.9", "--set")
        .unwrap();
    assert_eq!(q.terrain.patch[0].mu_n, Some(0.9));
    let e = p
        .with_override_str("terrain.patch.3.mu_n=0.9", "--set")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("terrain.patch.3.mu_n") && e.contains("no entry 3"),
        "{e}"
    );
    let r = Scenario::paper()
        .with_override_str("contact.stiffness=2e4", "--set")
        .unwrap();
    assert_eq!(r.contact.stiffness, 2e4);

    // A start that penetrates an obstacle or a wall is refused, naming both.
    let e = Scenario::from_toml_str(
        "[[obstacle]]\ncenter = [0.3, 0.05]\nradius = 0.1\n",
        "p.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("obstacle 0") && e.contains("link 4"), "{e}");
    let e = Scenario::from_toml_str("[[wall]]\npoint = [0, 0.01]\nnormal = [0, 1]\n", "p.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("wall 0") && e.contains("link 1"), "{e}");
    // The paper scenario is unchanged by the new keys' defaults.
    assert!(Scenario::paper().world_spec().is_none());
}

/// The contact force of peg `c` (radius `big_r`) on a link, written here
/// from the spec: the closest point of the segment [a, b] to c, and the
/// force F with the velocity of the contact point. Returns (F, v_c, δ).
fn peg_contact(
    s: &Scenario,
    (x, y, th, vx, vy, w): (f64, f64, f64, f64, f64, f64),
    c: [f64; 2],
    big_r: f64,
) -> Option<([f64; 2], [f64; 2], f64)> {
    let (l, r) = (s.robot.half_length, s.robot.radius);
    let a = [x - l * th.cos(), y - l * th.sin()];
    let b = [x + l * th.cos(), y + l * th.sin()];
    let ab = [b[0] - a[0], b[1] - a[1]];
    let u = (((c[0] - a[0]) * ab[0] + (c[1] - a[1]) * ab[1]) / (4.0 * l * l)).clamp(0.0, 1.0);
    let q = [a[0] + u * ab[0], a[1] + u * ab[1]];
    let d = ((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)).sqrt();
    let delta = big_r + r - d;
    if delta <= 0.0 {
        return None;
    }
    let nu = [(q[0] - c[0]) / d, (q[1] - c[1]) / d];
    let qc = [q[0] - r * nu[0], q[1] - r * nu[1]];
    let vc = [vx - w * (qc[1] - y), vy + w * (qc[0] - x)];
    let rate = -(vc[0] * nu[0] + vc[1] * nu[1]);
    let k = &s.contact;
    let fnorm = f64::max(0.0, k.stiffness * delta * (1.0 + k.damping * rate));
    let slip = -vc[0] * nu[1] + vc[1] * nu[0];
    let ft = -k.friction * fnorm * (slip / s.friction.smoothing_velocity).tanh();
    let f = [fnorm * nu[0] - ft * nu[1], fnorm * nu[1] + ft * nu[0]];
    Some((f, vc, delta))
}

/// Per state: (ground friction power, contact power, elastic energy
/// Σ ½kδ², kinetic energy), from the chain walk and [`peg_contact`].
fn powers(s: &Scenario, pegs: &[([f64; 2], f64)], state: &[f64]) -> (f64, f64, f64, f64) {
    let n = s.robot.links as usize;
    let (l, m, j) = (s.robot.half_length, s.robot.mass, s.robot.inertia);
    let (ct, cn) = (s.friction.ct, s.friction.cn);
    let theta = &state[..n];
    let rate = &state[n + 2..2 * n + 2];
    let (x, y) = chain_positions(theta, l, state[n], state[n + 1]);
    let (vx, vy) = chain_velocities(theta, rate, l, state[2 * n + 2], state[2 * n + 3]);
    let (mut ground, mut contact, mut elastic, mut ke) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (sn, cs) = theta[i].sin_cos();
        let along = vx[i] * cs + vy[i] * sn;
        let across = -vx[i] * sn + vy[i] * cs;
        ground -= ct * along * along + cn * across * across + cn * j * rate[i] * rate[i];
        ke += 0.5 * m * (vx[i] * vx[i] + vy[i] * vy[i]) + 0.5 * j * rate[i] * rate[i];
        for &(c, big_r) in pegs {
            if let Some((f, vc, delta)) =
                peg_contact(s, (x[i], y[i], theta[i], vx[i], vy[i], rate[i]), c, big_r)
            {
                contact += f[0] * vc[0] + f[1] * vc[1];
                elastic += 0.5 * s.contact.stiffness * delta * delta;
            }
        }
    }
    (ground, contact, elastic, ke)
}

/// ∫ joint power, ∫ ground power and ∫ contact power over [0, T] by
/// 3-point Gauss on every step's dense output, and the elastic and kinetic
/// energies at both ends.
fn energy_terms(s: &Scenario) -> (f64, f64, f64, f64, f64) {
    let spec = s.world_spec().unwrap();
    let pegs: Vec<([f64; 2], f64)> = spec
        .obstacles
        .iter()
        .map(|o| (o.center, o.radius))
        .collect();
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut probe: SnakeModel = valid.build_model();
    let n = s.robot.links as usize;
    let mut y = vec![0.0; sim.state().len()];
    let mut u = vec![0.0; n - 1];
    let gauss = [
        (0.5 - 0.5 * 0.6f64.sqrt(), 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.5 * 0.6f64.sqrt(), 5.0 / 18.0),
    ];
    let start = powers(s, &pegs, sim.state());
    let (mut work, mut ground, mut contact) = (0.0, 0.0, 0.0);
    let t_end = s.simulation.duration;
    while sim.time() < t_end {
        let a = sim.time();
        sim.advance_to_within(t_end, 1).unwrap();
        let b = sim.time();
        for (node, weight) in gauss {
            let t = a + node * (b - a);
            sim.stepper().interpolate(t, &mut y).unwrap();
            probe.joint_torques(t, &y, &mut u);
            let joint: f64 = (0..n - 1)
                .map(|k| u[k] * (y[n + 2 + k] - y[n + 3 + k]))
                .sum();
            let (g, c, _, _) = powers(s, &pegs, &y);
            work += weight * (b - a) * joint;
            ground += weight * (b - a) * g;
            contact += weight * (b - a) * c;
        }
    }
    let end = powers(s, &pegs, sim.state());
    (work, -ground, -contact, end.3 - start.3, end.2 - start.2)
}

#[test]
fn undamped_frictionless_pegs_conserve_energy_and_damping_or_friction_dissipates() {
    let mut base = tight(scenario(PEGS), 1e-10);
    base.simulation.duration = 6.0;
    // Undamped, frictionless: the contact power is −d/dt Σ ½kδ².
    let mut s = base.clone();
    s.contact.damping = 0.0;
    let (work, ground, contact_loss, dke, delastic) = energy_terms(&s);
    assert!(ground > 0.1, "{ground}");
    assert!(
        contact_loss.abs() > 1e-4 || delastic.abs() > 0.0,
        "no contact at all"
    );
    let scale = 1.0 + ground;
    assert!(
        (contact_loss - delastic).abs() < 1e-6 * scale,
        "conservative contact: loss {contact_loss} J vs elastic change {delastic} J"
    );
    assert!(
        (work - (dke + ground + contact_loss)).abs() < 1e-6 * scale,
        "work {work} vs ΔKE {dke} + ground {ground} + contact {contact_loss}"
    );
    // Damped, and frictional: the contact dissipates, and the balance
    // closes with the independently computed contact power.
    for (damping, friction) in [(5.0, 0.0), (0.0, 0.5)] {
        let mut s = base.clone();
        s.contact.damping = damping;
        s.contact.friction = friction;
        let (work, ground, contact_loss, dke, delastic) = energy_terms(&s);
        let dissipated = contact_loss - delastic;
        assert!(
            dissipated > 1e-4,
            "c = {damping}, μ = {friction}: {dissipated} J"
        );
        assert!(
            (work - (dke + ground + contact_loss)).abs() < 1e-6 * (1.0 + ground),
            "c = {damping}, μ = {friction}: work {work} vs ΔKE {dke} + ground {ground} + contact {contact_loss}"
        );
    }
}

fn run_to_end(s: &Scenario) -> Simulation {
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    sim.advance_to(s.simulation.duration).unwrap();
    sim
}

#[test]
fn isotropic_friction_moves_only_among_pegs() {
    let s = scenario(PEGS);
    let n = s.robot.links as usize;
    let with = run_to_end(&s);
    let mut flat = s.clone();
    flat.obstacles.lattice = None;
    let without = run_to_end(&flat);
    let dx_pegs = with.state()[n] - s.initial.px;
    let dx_flat = without.state()[n] - flat.initial.px;
    let dy_flat = without.state()[n + 1] - flat.initial.py;
    assert!(
        dx_flat.abs() < 1e-6 && dy_flat.abs() < 1e-6,
        "flat: {dx_flat} {dy_flat}"
    );
    assert!(dx_pegs.abs() > 0.1, "pegs: {dx_pegs} m in 10 s");
}

#[test]
fn both_formulations_agree_on_a_contact_rich_run() {
    let mut s = tight(scenario(PEGS), 1e-11);
    s.simulation.duration = 5.0;
    s.contact.friction = 0.3;
    let n = s.robot.links as usize;
    let mut ends = Vec::new();
    for form in ["reduced", "banded"] {
        let t = s
            .with_override_str(&format!("solver.dynamics={form}"), "test")
            .unwrap();
        let sim = run_to_end(&t);
        assert!(matches!(
            sim.model().formulation(),
            Formulation::Reduced | Formulation::Banded
        ));
        ends.push(sim.state().to_vec());
    }
    let dp = (ends[0][n] - ends[1][n]).hypot(ends[0][n + 1] - ends[1][n + 1]);
    assert!(dp < 1e-8, "CM differs by {dp} m");
    for i in 0..n {
        assert!((ends[0][i] - ends[1][i]).abs() < 1e-8, "θ_{i}");
    }
    // The stiff method (finite-difference Jacobian with a world) agrees.
    let t = s.with_override_str("solver.method=stiff", "test").unwrap();
    let stiff = run_to_end(&t);
    let dp = (ends[0][n] - stiff.state()[n]).hypot(ends[0][n + 1] - stiff.state()[n + 1]);
    assert!(dp < 1e-6, "stiff: {dp} m");
}

#[test]
fn contact_onsets_are_located_on_zero_penetration() {
    // One peg ahead of the head; the snake swings into it.
    let s = tight(
        scenario("[[obstacle]]\ncenter = [0.75, 0.12]\nradius = 0.05\n[simulation]\nduration = 6.0\noutput_interval = 0.5\n"),
        1e-9,
    );
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut probe = valid.build_model();
    let count = probe.event_count();
    assert_eq!(count, 5);
    let mut g = vec![0.0; count];
    let mut located = 0;
    while sim.time() < s.simulation.duration {
        sim.advance_to_within(s.simulation.duration, 1).unwrap();
        if let Some(e) = sim.last_event() {
            if e.time == sim.time() {
                probe.event_values(e.time, sim.state(), &mut g);
                assert!(g[e.index].abs() < 1e-9, "δ = {} at the event", g[e.index]);
                located += 1;
            }
        }
    }
    assert!(located >= 2, "{located} onsets/ends located");
}

/// A passive straight snake (kp = kd = 0) on a slope.
fn passive(slope_deg: f64, downhill_deg: f64, friction: &str) -> Scenario {
    scenario(&format!(
        "[controller]\nkp = 0.0\nkd = 0.0\n[terrain]\nslope_deg = {slope_deg}\ndownhill_deg = {downhill_deg}\n[friction]\n{friction}\n[solver]\nrtol = 1e-10\natol = 1e-12\n[simulation]\nduration = 40.0\noutput_interval = 1.0\n"
    ))
}

#[test]
fn a_passive_snake_reaches_the_viscous_terminal_velocity_along_and_across() {
    let (g, sigma) = (9.81, 10f64.to_radians());
    for (downhill, c) in [(0.0, 0.5), (90.0, 3.0), (180.0, 0.5)] {
        let s = passive(10.0, downhill, "ct = 0.5\ncn = 3.0");
        let n = s.robot.links as usize;
        let sim = run_to_end(&s);
        let v = (sim.state()[2 * n + 2], sim.state()[2 * n + 3]);
        let expect = g * sigma.sin() / c; // m g sin σ = c v per link
        let d = downhill.to_radians();
        let err = (v.0 - expect * d.cos()).hypot(v.1 - expect * d.sin());
        assert!(
            err < 1e-7,
            "ψ = {downhill}: v = {v:?}, expected {expect} m/s"
        );
        // Still straight.
        assert!(sim.state()[..n].iter().all(|th| th.abs() < 1e-9));
    }
}

#[test]
fn coulomb_holds_when_mu_cos_exceeds_sin_and_slides_at_the_closed_form_otherwise() {
    let (g, sigma) = (9.81f64, 10f64.to_radians());
    let eps = 1e-3;
    // Holding: μ_t = 0.3 > tan 10°: a creep at ε·atanh(tan σ/μ), no slide.
    let s = passive(10.0, 0.0, "model = \"coulomb\"\nmu_t = 0.3\nmu_n = 0.5");
    let n = s.robot.links as usize;
    let sim = run_to_end(&s);
    let creep = eps * (sigma.tan() / 0.3).atanh();
    let v = sim.state()[2 * n + 2];
    assert!((v - creep).abs() < 1e-7, "creep {v} vs {creep}");
    assert!(sim.state()[n] < 40.0 * 1.1 * creep);
    // Sliding: μ_t = 0.1 < tan 10°: a = g(sin σ − μ cos σ) once |v| ≫ ε.
    let mut s = passive(10.0, 0.0, "model = \"coulomb\"\nmu_t = 0.1\nmu_n = 0.5");
    s.simulation.duration = 3.0;
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    sim.advance_to(1.0).unwrap();
    let v1 = sim.state()[2 * n + 2];
    sim.advance_to(3.0).unwrap();
    let v3 = sim.state()[2 * n + 2];
    let a = (v3 - v1) / 2.0;
    let expect = g * (sigma.sin() - 0.1 * sigma.cos());
    // tanh(v/ε) differs from 1 by < 2e-100 at v > 0.3 m/s.
    assert!(
        v1 > 0.3 && (a - expect).abs() < 1e-7 * expect,
        "a = {a}, expected {expect}"
    );
}

#[test]
fn the_energy_balance_closes_with_the_work_against_gravity() {
    // The paper's gait on a 5° slope, viscous ground: joint work =
    // ΔKE + friction losses + work against gravity, the last
    // −Σ m g sin σ (d̂·Δr_i) = −n m g sin σ d̂·Δp.
    let mut s = scenario("[terrain]\nslope_deg = 5.0\ndownhill_deg = 60.0\n[simulation]\nduration = 8.0\noutput_interval = 0.5\n");
    s = tight(s, 1e-10);
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut probe = valid.build_model();
    let n = s.robot.links as usize;
    let mut y = vec![0.0; sim.state().len()];
    let mut u = vec![0.0; n - 1];
    let gauss = [
        (0.5 - 0.5 * 0.6f64.sqrt(), 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.5 * 0.6f64.sqrt(), 5.0 / 18.0),
    ];
    let (_, _, _, ke0) = powers(&s, &[], sim.state());
    let (mut work, mut ground) = (0.0, 0.0);
    while sim.time() < s.simulation.duration {
        let a = sim.time();
        sim.advance_to_within(s.simulation.duration, 1).unwrap();
        let b = sim.time();
        for (node, weight) in gauss {
            let t = a + node * (b - a);
            sim.stepper().interpolate(t, &mut y).unwrap();
            probe.joint_torques(t, &y, &mut u);
            work += weight
                * (b - a)
                * (0..n - 1)
                    .map(|k| u[k] * (y[n + 2 + k] - y[n + 3 + k]))
                    .sum::<f64>();
            ground -= weight * (b - a) * powers(&s, &[], &y).0;
        }
    }
    let (_, _, _, ke1) = powers(&s, &[], sim.state());
    let w = 9.81 * 5f64.to_radians().sin() * n as f64 * s.robot.mass;
    let d = 60f64.to_radians();
    let against_gravity = -w * (sim.state()[n] * d.cos() + sim.state()[n + 1] * d.sin());
    assert!(against_gravity.abs() > 0.05, "{against_gravity}");
    let balance = ke1 - ke0 + ground + against_gravity;
    assert!(
        (work - balance).abs() < 1e-7 * (1.0 + ground),
        "work {work} vs {balance}"
    );
}

/// The model without its event functions: stepped blindly.
struct NoEvents(SnakeModel);

impl OdeSystem for NoEvents {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.0.rhs(t, y, dydt)
    }
}

const PATCHY: &str = r#"
[[terrain.patch]]
shape = "rectangle"
x = [0.5, 1.2]
y = [-5.0, 5.0]
model = "coulomb"
mu_t = 0.02
mu_n = 0.1
[[terrain.patch]]
shape = "circle"
center = [1.0, 0.0]
radius = 0.15
cn = 6.0
[simulation]
duration = 20.0
output_interval = 1.0
"#;

#[test]
fn patch_crossings_are_located_and_agree_with_small_steps() {
    let s = tight(scenario(PATCHY), 1e-10);
    let n = s.robot.links as usize;
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let probe = valid.build_model();
    let spec = s.world_spec().unwrap();
    let regions: Vec<_> = spec.patches.iter().map(|p| p.region).collect();
    let mut y = vec![0.0; sim.state().len()];
    let sides = |y: &[f64]| {
        let (x, yy) = chain_positions(&y[..n], s.robot.half_length, y[n], y[n + 1]);
        let mut v = Vec::new();
        for i in 0..n {
            for r in &regions {
                v.push(r.contains(x[i], yy[i]));
            }
        }
        v
    };
    let mut crossings = 0;
    while sim.time() < s.simulation.duration {
        let a = sim.time();
        sim.advance_to_within(s.simulation.duration, 1).unwrap();
        let b = sim.time();
        // Probes just inside the step, farther from its ends than the
        // located root's bracket (1e-13 s).
        let inset = (1e-6 * (b - a)).max(1e-11).min(0.5 * (b - a));
        sim.stepper().interpolate(a + inset, &mut y).unwrap();
        let first = sides(&y);
        sim.stepper().interpolate(b - inset, &mut y).unwrap();
        assert_eq!(
            first,
            sides(&y),
            "a step from {a} to {b} straddles a crossing; event {:?}, g at end {:?}",
            sim.last_event(),
            {
                let mut g = vec![0.0; probe.clone().event_count()];
                probe.clone().event_values(b, sim.state(), &mut g);
                g
            }
        );
        if sides(sim.state()) != first {
            crossings += 1;
        }
    }
    assert!(crossings >= 2, "{crossings} crossings");
    let located = sim.state().to_vec();

    // Blind stepping with a small maximum step converges to it.
    let mut errs = Vec::new();
    for h in [4e-3, 1e-3] {
        let options = SolverOptions {
            rtol: 1e-10,
            atol: 1e-12,
            max_step: Some(h),
            max_steps: 100_000_000,
            ..SolverOptions::default()
        };
        let mut blind = NoEvents(probe.clone());
        let y0 = s.initial_state(&blind.0);
        let mut st = DormandPrince::new(&blind, 0.0, &y0, options).unwrap();
        while st.t() < s.simulation.duration {
            st.step(&mut blind, Some(s.simulation.duration)).unwrap();
        }
        errs.push((st.y()[n] - located[n]).hypot(st.y()[n + 1] - located[n + 1]));
    }
    // (Both agree to a few nm: at rtol 1e-10 the blind steps near a jump
    // are already short; the error control does what the events do, at
    // the cost of many rejected steps.)
    assert!(errs.iter().all(|&e| e < 1e-7), "{errs:?}");
}

/// A passive straight snake on a 10° slope slides into a wall below it
/// and rests there: the wall then carries the whole downhill weight,
/// Σ f_n = n m g sin σ, shared by both ends of every link, so over the
/// window contact_impulse = n m g sin σ (t_b − t_a), contact_time_fraction
/// = 1, max_penetration = m g sin σ / (2k); on its way down, and on a
/// viscous slope without walls, work_against_gravity is
/// −n m g sin σ · (distance downhill over the window).
#[test]
fn the_world_metrics_have_their_closed_forms() {
    use snake_scenario::run::{run_scenario, RunOptions};
    struct Discard;
    impl snake_core::SampleSink for Discard {
        type Error = std::convert::Infallible;
        fn sample(&mut self, _: &snake_core::Observation) -> Result<(), Self::Error> {
            Ok(())
        }
    }
    let weight = 9.81 * 10f64.to_radians().sin(); // m g sin σ, m = 1
    let mut s = passive(10.0, -90.0, "ct = 0.5\ncn = 3.0");
    s.wall.push(snake_scenario::WallEntry {
        point: [0.0, -0.031],
        normal: [0.0, 1.0],
    });
    s.simulation.duration = 20.0;
    let done = run_scenario(
        &s.to_valid("test").unwrap(),
        &RunOptions::default(),
        &mut Discard,
    )
    .unwrap();
    let m = done.report.metrics.unwrap();
    let w = m.world.unwrap();
    let span = m.window.end - m.window.start;
    assert!(
        (w.contact_impulse - 5.0 * weight * span).abs() < 1e-6 * w.contact_impulse,
        "{w:?}"
    );
    assert!((w.contact_time_fraction - 1.0).abs() < 1e-12, "{w:?}");
    let rest = weight / (2.0 * s.contact.stiffness);
    // The approach overshoots the rest penetration: at most by the
    // undamped, frictionless bound v₀ √(m/2k), v₀ = √(2 g sin σ · 1 mm)
    // the speed after the 1-mm gap.
    let overshoot = (2.0 * weight * 0.001f64).sqrt() * (1.0 / (2.0 * s.contact.stiffness)).sqrt();
    assert!(
        w.max_penetration > rest && w.max_penetration < rest + overshoot,
        "{w:?} vs {rest} + {overshoot}"
    );
    // At rest against the wall: no work against gravity over the window.
    assert!(w.work_against_gravity.abs() < 1e-9, "{w:?}");

    // Sliding down a viscous slope at the terminal velocity g sin σ / cn.
    let s = passive(10.0, -90.0, "ct = 0.5\ncn = 3.0");
    let done = run_scenario(
        &s.to_valid("test").unwrap(),
        &RunOptions::default(),
        &mut Discard,
    )
    .unwrap();
    let m = done.report.metrics.unwrap();
    let w = m.world.unwrap();
    let expect = -5.0 * weight * (weight / 3.0) * (m.window.end - m.window.start);
    assert!(
        (w.work_against_gravity - expect).abs() < 1e-6 * expect.abs(),
        "{} vs {expect}",
        w.work_against_gravity
    );
    assert_eq!(
        (
            w.contact_impulse,
            w.contact_time_fraction,
            w.max_penetration
        ),
        (0.0, 0.0, 0.0)
    );
    // The paper's flat floor has no world metrics.
    let mut p = Scenario::paper();
    p.simulation.duration = 3.0;
    let done = run_scenario(
        &p.to_valid("test").unwrap(),
        &RunOptions::default(),
        &mut Discard,
    )
    .unwrap();
    assert!(done.report.metrics.unwrap().world.is_none());
}

/// The corridor (two walls narrower than the gait): the mean forward
/// velocity converges as the contact stiffness grows, the differences
/// between decades of k shrinking by more than 2× per decade (measured:
/// 8.8e-4, 2.8e-4, 6.2e-5 m/s from k = 1e4 to 1e7, about k^−0.6).
#[test]
fn the_corridor_speed_converges_as_the_stiffness_grows() {
    use snake_scenario::run::{run_scenario, RunOptions};
    struct Discard;
    impl snake_core::SampleSink for Discard {
        type Error = std::convert::Infallible;
        fn sample(&mut self, _: &snake_core::Observation) -> Result<(), Self::Error> {
            Ok(())
        }
    }
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/corridor.toml"
    ))
    .unwrap();
    let base = tight(
        Scenario::from_toml_str(&text, "corridor.toml").unwrap(),
        1e-9,
    );
    let speeds: Vec<f64> = [1e4, 1e5, 1e6]
        .iter()
        .map(|k| {
            let mut s = base.clone();
            s.contact.stiffness = *k;
            s.contact.damping = 0.0;
            s.simulation.duration = 10.0;
            s.simulation.output_interval = 1.0;
            let done = run_scenario(
                &s.to_valid("test").unwrap(),
                &RunOptions::default(),
                &mut Discard,
            )
            .unwrap();
            let m = done.report.metrics.unwrap();
            assert!(m.world.unwrap().contact_time_fraction > 0.5);
            m.mean_forward_velocity
        })
        .collect();
    let (d1, d2) = ((speeds[0] - speeds[1]).abs(), (speeds[1] - speeds[2]).abs());
    assert!(d2 < 0.5 * d1 && d1 < 0.01 * speeds[0], "{speeds:?}");
}

/// The snake straight along +x with its CM at (`px`, `py`), translating at
/// `v` (θ̇ = 0): the model's right-hand side gives the CM acceleration
/// p̈ and the rate of the angular momentum about the CM,
/// L̇ = Σ m (r_i − p) × a_i + J θ̈_i (a_i from θ̈ and p̈ by the chain walk,
/// exact since θ̇ = 0). The joint torques are internal and cancel in both,
/// so p̈ = ΣF/(n m) and L̇ = Σ (q − p) × F over the external forces.
fn accelerations(s: &Scenario, px: f64, py: f64, v: (f64, f64)) -> ((f64, f64), f64) {
    let valid = s.to_valid("test").unwrap();
    let mut model = valid.build_model();
    let lay = model.layout();
    let n = lay.links;
    let mut y = model.initial_state(px, py, 0.0);
    y[lay.vx()] = v.0;
    y[lay.vy()] = v.1;
    let mut dy = vec![0.0; y.len()];
    model.rhs(0.0, &y, &mut dy);
    let (ax, ay) = (dy[lay.vx()], dy[lay.vy()]);
    let theta = &y[lay.theta()];
    let acc = &dy[lay.theta_rate()];
    let (l, m, j) = (s.robot.half_length, s.robot.mass, s.robot.inertia);
    let (x, yy) = chain_positions(theta, l, px, py);
    let (axs, ays) = chain_velocities(theta, acc, l, ax, ay);
    let spin: f64 = (0..n)
        .map(|i| m * ((x[i] - px) * ays[i] - (yy[i] - py) * axs[i]) + j * acc[i])
        .sum();
    ((ax, ay), spin)
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{what}: {a} vs {b}");
}

/// Hand cases of the contact law through the whole model, both
/// formulations: the paper's snake (links' CMs at x = 9.44 … 10.56, ends
/// at 9.30 and 10.70; r = 0.03, pegs R = 0.05, k = 1e4, c = 5), each
/// contact 1 cm deep (f_n = 100 N at rest), h = 1/√2:
///
/// * a peg beside link 3, 7 cm right of its CM, below it at (10.07, −0.07):
///   F = (0, 100) N at (10.07, −0.03): p̈ = (0, 20), L̇ = 0.07·100 = 7 N·m.
///   Moving at v = (0.2, −0.1) m/s with μ_o = 0.5: δ̇ = 0.1, f_n = 150,
///   f_t = 75 against the slip, F = (−75, 150), plus the viscous ground
///   −5 (0.5·0.2, 3·(−0.1)): p̈ = (−15.1, 30.3),
///   L̇ = 0.07·150 − 0.03·75 = 8.25;
/// * a peg in front of the head on its axis at (10.77, 0): F = (−100, 0)
///   at (10.73, 0): p̈ = (−20, 0), L̇ = 0;
/// * a peg at the tail end, 45° below it at (9.30 − 0.07h, 0.07h):
///   ν = (h, −h), F = 100 ν at (9.30 − 0.03h, 0.03h): p̈ = (20h, −20h),
///   L̇ = (−0.70 − 0.03h)(−100h) − (0.03h)(100h) = 70h;
/// * a wall with normal (−1, −1) 2 cm from the head end:
///   F = 100 (−h, −h) at (10.70 + 0.03h, 0.03h): p̈ = (−20h, −20h),
///   L̇ = −70h.
#[test]
fn contact_forces_and_torques_have_their_hand_values_in_the_dynamics() {
    let h = 0.5f64.sqrt();
    let base = scenario("[robot]\nradius = 0.03\n[contact]\nstiffness = 1e4\ndamping = 5.0\n");
    let peg = |x: f64, y: f64| {
        let mut s = base.clone();
        s.obstacle.push(snake_scenario::ObstacleEntry {
            center: [x, y],
            radius: 0.05,
        });
        s
    };
    let mut wall = base.clone();
    wall.wall.push(snake_scenario::WallEntry {
        point: [10.70 + 0.02 * h, 0.02 * h],
        normal: [-1.0, -1.0],
    });
    let mut moving = peg(10.07, -0.07);
    moving.contact.friction = 0.5;
    let cases = [
        ("beside", peg(10.07, -0.07), (0.0, 0.0), (0.0, 20.0), 7.0),
        ("beside, moving", moving, (0.2, -0.1), (-15.1, 30.3), 8.25),
        ("in front", peg(10.77, 0.0), (0.0, 0.0), (-20.0, 0.0), 0.0),
        (
            "at the tail end",
            peg(9.30 - 0.07 * h, 0.07 * h),
            (0.0, 0.0),
            (20.0 * h, -20.0 * h),
            70.0 * h,
        ),
        ("wall", wall, (0.0, 0.0), (-20.0 * h, -20.0 * h), -70.0 * h),
    ];
    for (name, s, v, acc, spin) in cases {
        for form in ["reduced", "banded"] {
            let s = s
                .with_override_str(&format!("solver.dynamics={form}"), "test")
                .unwrap();
            let (a, l_rate) = accelerations(&s, 10.0, 0.0, v);
            close(a.0, acc.0, &format!("{name}, {form}: p̈x"));
            close(a.1, acc.1, &format!("{name}, {form}: p̈y"));
            close(l_rate, spin, &format!("{name}, {form}: L̇"));
        }
    }
}

/// A patch hand case through the model: the snake translating at
/// v = (0.2, −0.1) m/s (θ̇ = 0) on a 10° slope, downhill +y, over three
/// patches: x ≤ −0.4 with cn = 100 (link 1), then x ∈ [0.2, 1] with
/// ct = 1, cn = 6 (links 4, 5), then a circle round link 1's CM with
/// Coulomb friction (listed last, so it wins on link 1). The rest is the
/// paper's viscous ground. Per link, from the model's equations: viscous
/// −(ct v_x, cn v_y); Coulomb −m g cos σ (μ_t sgn v_x, μ_n sgn v_y) (the
/// smoothed sign is ±1 to rounding at 0.1 m/s ≫ ε); plus m g sin σ in y.
#[test]
fn a_link_gets_the_friction_of_the_last_patch_containing_its_cm() {
    let s = scenario(
        r#"
[terrain]
slope_deg = 10.0
downhill_deg = 90.0
[[terrain.patch]]
shape = "half_plane"
point = [-0.4, 0.0]
normal = [-1.0, 0.0]
cn = 100.0
[[terrain.patch]]
shape = "rectangle"
x = [0.2, 1.0]
y = [-1.0, 1.0]
ct = 1.0
cn = 6.0
[[terrain.patch]]
shape = "circle"
center = [-0.56, 0.0]
radius = 0.05
model = "coulomb"
"#,
    );
    let (vx, vy) = (0.2, -0.1);
    let (g, sigma) = (9.81, 10f64.to_radians());
    let viscous = |ct: f64, cn: f64| (-ct * vx, -cn * vy);
    let per_link = [
        (-g * sigma.cos() * 0.1, g * sigma.cos() * 0.5),
        viscous(0.5, 3.0),
        viscous(0.5, 3.0),
        viscous(1.0, 6.0),
        viscous(1.0, 6.0),
    ];
    let xs = [-0.56, -0.28, 0.0, 0.28, 0.56];
    let fx: f64 = per_link.iter().map(|f| f.0).sum();
    let fy: f64 = per_link.iter().map(|f| f.1 + g * sigma.sin()).sum();
    let spin: f64 = (0..5)
        .map(|i| xs[i] * (per_link[i].1 + g * sigma.sin()))
        .sum();
    for form in ["reduced", "banded"] {
        let t = s
            .with_override_str(&format!("solver.dynamics={form}"), "test")
            .unwrap();
        let (a, l_rate) = accelerations(&t, 0.0, 0.0, (vx, vy));
        close(a.0, fx / 5.0, &format!("{form}: p̈x"));
        close(a.1, fy / 5.0, &format!("{form}: p̈y"));
        close(l_rate, spin, &format!("{form}: L̇"));
    }
}

/// At every located contact onset or end (δ = 0) the link's normal force
/// is zero to the event's precision (continuous: no jump at onset,
/// whatever the approach speed); over the run it is never negative, and
/// it does reach a real push.
#[test]
fn the_normal_force_starts_from_zero_at_located_onsets_and_never_pulls() {
    let s = tight(
        scenario("[[obstacle]]\ncenter = [0.75, 0.12]\nradius = 0.05\n[simulation]\nduration = 6.0\noutput_interval = 0.01\n"),
        1e-9,
    );
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut probe = valid.build_model();
    let mut g = vec![0.0; probe.event_count()];
    let (mut located, mut peak) = (0, 0.0f64);
    while sim.time() < s.simulation.duration {
        sim.advance_to_within(s.simulation.duration, 1).unwrap();
        let mut sum = [0.0; 5];
        probe.contacts_at(sim.state(), |c| {
            assert!(c.force.normal_force >= 0.0, "{c:?}");
            sum[c.link] += c.force.normal_force;
        });
        peak = sum.iter().copied().fold(peak, f64::max);
        if let Some(e) = sim.last_event() {
            if e.time == sim.time() {
                probe.event_values(e.time, sim.state(), &mut g);
                assert!(g[e.index].abs() < 1e-9);
                // k |δ| (1 + c |δ̇|) with |δ| < 1e-9 m, |δ̇| < 10 m/s.
                assert!(sum[e.index] < 1e-4, "f_n {} N at δ = 0", sum[e.index]);
                located += 1;
            }
        }
    }
    assert!(
        located >= 2 && peak > 1.0,
        "{located} events, peak {peak} N"
    );
}

/// The broad phase: 10 pegs beside the snake, and the same 10 with 10,000
/// more 100 m away, give the same trajectory (the far pegs are never
/// tested against a link, whatever the grid's cell size becomes).
#[test]
fn ten_thousand_far_pegs_change_nothing() {
    let mut near = scenario(
        "[friction]\nct = 1.0\ncn = 1.0\n[simulation]\nduration = 10.0\noutput_interval = 0.1\n",
    );
    for k in 0..5 {
        for (row, shift) in [(0.15, 0.0), (-0.15, 0.15)] {
            near.obstacle.push(snake_scenario::ObstacleEntry {
                center: [-0.6 + 0.3 * k as f64 + shift, row],
                radius: 0.05,
            });
        }
    }
    let mut far = near.clone();
    far.obstacles.lattice = Some(snake_scenario::LatticeSection {
        spacing: 1.0,
        radius: 0.05,
        x: [100.0, 199.5],
        y: [100.0, 199.5],
        stagger: false,
    });
    assert_eq!(far.world_spec().unwrap().obstacles.len(), 10_010);
    let (a, b) = (samples_of(&near), samples_of(&far));
    assert_eq!(a.len(), b.len());
    // The pegs do move the snake on this isotropic ground.
    assert!(
        a.last().unwrap().px.abs() > 0.02,
        "{}",
        a.last().unwrap().px
    );
    for (p, q) in a.iter().zip(&b) {
        let d = (p.px - q.px).hypot(p.py - q.py);
        assert!(d < 1e-12, "t = {}: {d} m", p.t);
        assert!(p
            .theta
            .iter()
            .zip(&q.theta)
            .all(|(u, v)| (u - v).abs() < 1e-12));
        assert_eq!(p.contact_normal.len(), 5);
    }
}
