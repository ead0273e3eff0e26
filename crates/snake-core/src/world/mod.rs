//! The snake's world (docs/model.md, "The world: obstacles, walls, slope
//! and friction patches"): circular obstacles (pegs) and half-plane walls
//! that push on the capsule links, an inclined ground, and regions of other
//! ground friction. One type, [`World`], behind one interface:
//!
//! * [`World::evaluate`] at a state fills [`LinkLoads`]: per link, the
//!   ground friction model that holds at its CM (the last listed patch
//!   containing it, else `[friction]`, with the Coulomb normal load
//!   m·g·cos σ), and the extra force at the CM and torque about it (the
//!   contact forces, each moved from its contact point, and the in-plane
//!   gravity m·g·sin σ). Both formulations of the dynamics add them to the
//!   ground friction force f_R and the torque τ_R.
//! * [`World::event_values`]: the event functions that the integrator
//!   locates on its dense output (contact onset and end per link, patch
//!   boundary crossings per link and patch).
//! * A broad phase ([`grid::Grid`]) so that the contact cost does not grow
//!   with obstacles far from the snake, and on top of it a candidate list
//!   per link kept across evaluations (a Verlet list with a skin,
//!   re-queried only when the link has moved more than the skin allows:
//!   the pegs found are exactly the grid query's, so the forces are the
//!   same bits).
//! * The links' sines and cosines of each evaluation, in [`LinkLoads`],
//!   so that the dynamics need not compute them again.
//!
//! Nothing is allocated after [`World::new`].

pub mod contact;
pub mod grid;
mod neighbours;

pub use contact::{ContactForce, ContactLaw, LinkState};

use crate::friction::Friction;
use crate::robot::RobotParams;
use grid::Grid;
use neighbours::Neighbours;

/// A circular obstacle (peg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Centre (m).
    pub center: [f64; 2],
    /// Radius R (m), > 0.
    pub radius: f64,
}

/// A half-plane wall: free space on the side its normal points to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// A point on the boundary (m).
    pub point: [f64; 2],
    /// The normal (any non-zero length; normalised by [`World::new`]).
    pub normal: [f64; 2],
}

/// The region of a friction patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Region {
    /// x_min ≤ x ≤ x_max, y_min ≤ y ≤ y_max (m).
    Rectangle {
        /// [x_min, x_max] (m).
        x: [f64; 2],
        /// [y_min, y_max] (m).
        y: [f64; 2],
    },
    /// |p − centre| ≤ radius (m).
    Circle {
        /// Centre (m).
        center: [f64; 2],
        /// Radius (m), > 0.
        radius: f64,
    },
    /// (p − point)·normal ≥ 0.
    HalfPlane {
        /// A point on the boundary (m).
        point: [f64; 2],
        /// The normal, pointing inside (any non-zero length).
        normal: [f64; 2],
    },
}

impl Region {
    /// A continuous function of the point, ≥ 0 exactly inside (m): the
    /// distance to the boundary inside a rectangle (the smallest margin),
    /// R − |p − c| for a circle, the signed distance for a half plane
    /// (with the normal as given). Its zero crossings are the boundary
    /// crossings the integrator locates.
    #[inline]
    pub fn value(&self, x: f64, y: f64) -> f64 {
        match *self {
            Region::Rectangle { x: xs, y: ys } => {
                (x - xs[0]).min(xs[1] - x).min(y - ys[0]).min(ys[1] - y)
            }
            Region::Circle { center, radius } => radius - (x - center[0]).hypot(y - center[1]),
            Region::HalfPlane { point, normal } => {
                let len = normal[0].hypot(normal[1]);
                ((x - point[0]) * normal[0] + (y - point[1]) * normal[1]) / len
            }
        }
    }

    /// Whether (x, y) is inside (boundary included).
    #[inline]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.value(x, y) >= 0.0
    }
}

/// A region of other ground friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// Where it holds.
    pub region: Region,
    /// The ground friction inside (the `[friction]` model with the patch's
    /// keys in place of its own).
    pub friction: Friction,
}

/// The inclined ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slope {
    /// Inclination σ (rad), 0 ≤ σ < π/2.
    pub angle: f64,
    /// Direction of steepest descent ψ in the plane's x–y coordinates (rad).
    pub downhill: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity: f64,
}

/// Everything in the world besides the snake and the uniform ground.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSpec {
    /// Link radius r for contact (m): links are capsules.
    pub link_radius: f64,
    /// Circular obstacles (the `[[obstacle]]` list, then the lattice's).
    pub obstacles: Vec<Obstacle>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// The contact law.
    pub contact: ContactLaw,
    /// The slope (angle 0: level ground).
    pub slope: Slope,
    /// Friction patches, in order (the last containing a CM wins).
    pub patches: Vec<Patch>,
}

impl WorldSpec {
    /// Whether the world changes nothing: no obstacle, wall or patch, and
    /// level ground. The model then runs exactly as without a world.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
            && self.walls.is_empty()
            && self.patches.is_empty()
            && self.slope.angle == 0.0
    }

    /// Whether anything can touch the snake.
    pub fn has_contacts(&self) -> bool {
        !(self.obstacles.is_empty() && self.walls.is_empty())
    }
}

/// Per link, what the world adds to the dynamics: the ground friction in
/// force, and an extra force at the CM and torque about it.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkLoads {
    /// The ground friction model of each link (N: n entries).
    pub friction: Vec<Friction>,
    /// Extra force on each link, x (N).
    pub fx: Vec<f64>,
    /// Extra force on each link, y (N).
    pub fy: Vec<f64>,
    /// Extra torque about each link's CM (N·m).
    pub torque: Vec<f64>,
    /// The link angles θ_i of the evaluation (rad).
    pub theta: Vec<f64>,
    /// sin θ_i at the evaluation: the dynamics take them from here rather
    /// than computing them again (the same bits).
    pub sin: Vec<f64>,
    /// cos θ_i at the evaluation.
    pub cos: Vec<f64>,
}

impl LinkLoads {
    /// Copies the first `n` links' entries of `other`.
    fn copy_from(&mut self, other: &LinkLoads, n: usize) {
        self.friction[..n].copy_from_slice(&other.friction[..n]);
        self.fx[..n].copy_from_slice(&other.fx[..n]);
        self.fy[..n].copy_from_slice(&other.fy[..n]);
        self.torque[..n].copy_from_slice(&other.torque[..n]);
        self.theta[..n].copy_from_slice(&other.theta[..n]);
        self.sin[..n].copy_from_slice(&other.sin[..n]);
        self.cos[..n].copy_from_slice(&other.cos[..n]);
    }
}

/// Everything [`World::evaluate`] leaves behind at one state, with the
/// state it was computed at (one slot of the world's memo).
#[derive(Debug, Clone)]
struct Evaluation {
    /// Whether the slot holds an evaluation.
    valid: bool,
    /// The link mass (kg), θ (n), θ̇ (n), p, ṗ of the evaluation.
    mass: f64,
    theta: Vec<f64>,
    rate: Vec<f64>,
    cm: (f64, f64),
    cm_velocity: (f64, f64),
    loads: LinkLoads,
    normal_sum: Vec<f64>,
    max_penetration: f64,
    contact_power: f64,
    touching: bool,
}

/// Bitwise equality of two slices (−0 ≠ +0, NaN = NaN of the same bits):
/// the memo hits exactly when the evaluation would repeat itself.
#[inline]
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[inline]
fn same_pair(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0.to_bits() == b.0.to_bits() && a.1.to_bits() == b.1.to_bits()
}

impl Evaluation {
    fn matches(
        &self,
        mass: f64,
        theta: &[f64],
        rate: &[f64],
        cm: (f64, f64),
        cm_velocity: (f64, f64),
    ) -> bool {
        self.valid
            && self.mass.to_bits() == mass.to_bits()
            && same_pair(self.cm, cm)
            && same_pair(self.cm_velocity, cm_velocity)
            && same_bits(&self.theta, theta)
            && same_bits(&self.rate, rate)
    }
}

/// The number of memo slots: the metrics visit each quadrature point of a
/// step three or four times (penetration, extremes, window integrals and
/// the torques there) after visiting the step's other points, so four
/// states back cover them.
const MEMO_SLOTS: usize = 4;

/// What touched what at the last [`World::evaluate`]: one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Link index (from 0, tail first).
    pub link: usize,
    /// What the link touches.
    pub with: Touching,
    /// The force and geometry.
    pub force: ContactForce,
}

/// The other body of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Touching {
    /// Obstacle j (the scenario's order: `[[obstacle]]`, then the lattice).
    Obstacle(usize),
    /// Wall j.
    Wall(usize),
}

/// The world, ready to evaluate: the spec, its broad phase, the friction
/// models per region, and its work space.
#[derive(Debug, Clone)]
pub struct World {
    spec: WorldSpec,
    walls: Vec<([f64; 2], [f64; 2])>,
    centers: Vec<[f64; 2]>,
    radii: Vec<f64>,
    grid: Grid,
    /// The per-link candidate lists over the grid.
    neighbours: Neighbours,
    /// Index 0: `[friction]`; k + 1: patch k; each with the normal load
    /// m·g·cos σ.
    frictions: Vec<Friction>,
    half_length: f64,
    links: Vec<LinkState>,
    /// The bits of the θ_i whose sines and cosines `links` holds: they are
    /// computed again only for the angles that changed.
    angle_bits: Vec<u64>,
    /// n zeros (the rates of a position-only evaluation).
    zeros: Vec<f64>,
    loads: LinkLoads,
    /// Σ f_n per link at the last evaluation (N).
    normal_sum: Vec<f64>,
    /// The largest penetration at the last evaluation (m, 0 without contact).
    max_penetration: f64,
    /// Σ F·v_c over the contacts at the last evaluation (W).
    contact_power: f64,
    /// Whether any link touched anything at the last evaluation.
    touching: bool,
    /// The last [`MEMO_SLOTS`] evaluations (see [`World::evaluate`]).
    memo: Vec<Evaluation>,
    /// The slot the next new evaluation goes to.
    memo_next: usize,
}

/// The skin s of the candidate lists (m): a tenth of the reach
/// l + r + R_max of a link. A larger skin keeps a list longer but with
/// more pegs in it; on `configs/peg_lattice.toml` a tenth and a quarter
/// cost the same to within the noise (docs/performance.md, "World").
fn neighbour_skin(l: f64, r: f64, radii: &[f64]) -> f64 {
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    0.1 * (l + r + r_max)
}

/// The friction model with its Coulomb normal load scaled by cos σ.
fn on_slope(friction: Friction, cos_slope: f64) -> Friction {
    let mut f = friction;
    match &mut f {
        Friction::Coulomb(k) | Friction::ViscousCoulomb(_, k) => k.gravity *= cos_slope,
        Friction::Viscous(_) => {}
    }
    f
}

impl World {
    /// The world of `spec` for the robot `params`, on the ground
    /// `friction` outside the patches. Allocates everything the evaluations
    /// need.
    pub fn new(spec: WorldSpec, params: &RobotParams, friction: Friction) -> World {
        let n = params.links.max(2);
        let centers: Vec<[f64; 2]> = spec.obstacles.iter().map(|o| o.center).collect();
        let radii: Vec<f64> = spec.obstacles.iter().map(|o| o.radius).collect();
        let grid = Grid::new(&centers, &radii, params.half_length, spec.link_radius);
        let neighbours = Neighbours::new(
            n,
            neighbour_skin(params.half_length, spec.link_radius, &radii),
        );
        let walls = spec
            .walls
            .iter()
            .map(|w| {
                let len = w.normal[0].hypot(w.normal[1]);
                (w.point, [w.normal[0] / len, w.normal[1] / len])
            })
            .collect();
        let cos_slope = spec.slope.angle.cos();
        let mut frictions = vec![on_slope(friction, cos_slope)];
        frictions.extend(spec.patches.iter().map(|p| on_slope(p.friction, cos_slope)));
        let still = LinkState {
            x: 0.0,
            y: 0.0,
            sin: 0.0,
            cos: 1.0,
            vx: 0.0,
            vy: 0.0,
            rate: 0.0,
        };
        let loads = LinkLoads {
            friction: vec![friction; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            torque: vec![0.0; n],
            theta: vec![0.0; n],
            sin: vec![0.0; n],
            cos: vec![1.0; n],
        };
        let slot = Evaluation {
            valid: false,
            mass: 0.0,
            theta: vec![0.0; n],
            rate: vec![0.0; n],
            cm: (0.0, 0.0),
            cm_velocity: (0.0, 0.0),
            loads: loads.clone(),
            normal_sum: vec![0.0; n],
            max_penetration: 0.0,
            contact_power: 0.0,
            touching: false,
        };
        World {
            walls,
            centers,
            radii,
            grid,
            neighbours,
            frictions,
            half_length: params.half_length,
            links: vec![still; n],
            // sin 0 = 0 and cos 0 = 1 exactly: the cache starts consistent.
            angle_bits: vec![0.0f64.to_bits(); n],
            zeros: vec![0.0; n],
            loads,
            normal_sum: vec![0.0; n],
            max_penetration: 0.0,
            contact_power: 0.0,
            touching: false,
            memo: vec![slot; MEMO_SLOTS],
            memo_next: 0,
            spec,
        }
    }

    /// The spec.
    pub fn spec(&self) -> &WorldSpec {
        &self.spec
    }

    /// Replaces the ground friction outside the patches.
    pub fn set_base_friction(&mut self, friction: Friction) {
        self.frictions[0] = on_slope(friction, self.spec.slope.angle.cos());
        for slot in &mut self.memo {
            slot.valid = false;
        }
    }

    /// Whether the dynamics depend on where the snake is (obstacles,
    /// walls or patches).
    pub fn depends_on_position(&self) -> bool {
        self.spec.has_contacts() || !self.spec.patches.is_empty()
    }

    /// The loads of the last [`evaluate`](Self::evaluate).
    pub fn loads(&self) -> &LinkLoads {
        &self.loads
    }

    /// Σ f_n on each link at the last evaluation (N).
    pub fn normal_force_sums(&self) -> &[f64] {
        &self.normal_sum
    }

    /// The largest penetration at the last evaluation (m; 0 without contact).
    pub fn max_penetration(&self) -> f64 {
        self.max_penetration
    }

    /// Σ F·v_c of the contact forces at the last evaluation (W): minus the
    /// rate at which the snake does work on the obstacles.
    pub fn contact_power(&self) -> f64 {
        self.contact_power
    }

    /// How many per-link candidate lists have been built so far (each a
    /// grid query; see [`World::evaluate`]'s cost model).
    pub fn candidate_list_rebuilds(&self) -> u64 {
        self.neighbours.rebuilds()
    }

    /// Whether anything touched at the last evaluation.
    pub fn touching(&self) -> bool {
        self.touching
    }

    /// The in-plane gravity force on one link, m·g·sin σ·(cos ψ, sin ψ) (N).
    pub fn gravity_force(&self, mass: f64) -> (f64, f64) {
        let s = &self.spec.slope;
        if s.angle == 0.0 {
            return (0.0, 0.0);
        }
        let w = mass * s.gravity * s.angle.sin();
        let (sy, cy) = s.downhill.sin_cos();
        (w * cy, w * sy)
    }

    /// Link CM positions and velocities, sines and cosines, along the chain
    /// (as [`crate::banded::chain_link_positions`]) into `self.links`.
    fn kinematics(&mut self, theta: &[f64], rate: &[f64], cm: (f64, f64), cm_velocity: (f64, f64)) {
        let n = theta.len();
        let l = self.half_length;
        let links = &mut self.links[..n];
        let angle_bits = &mut self.angle_bits[..n];
        let (mut rx, mut ry, mut wx, mut wy) = (0.0, 0.0, 0.0, 0.0);
        let (mut sum_r, mut sum_v) = ([0.0; 2], [0.0; 2]);
        let (mut prev_s, mut prev_c, mut prev_w) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let bits = theta[i].to_bits();
            let (s, c) = if bits == angle_bits[i] {
                (links[i].sin, links[i].cos)
            } else {
                angle_bits[i] = bits;
                theta[i].sin_cos()
            };
            let w = rate[i];
            if i > 0 {
                rx += l * (prev_c + c);
                ry += l * (prev_s + s);
                wx -= l * (prev_s * prev_w + s * w);
                wy += l * (prev_c * prev_w + c * w);
            }
            links[i] = LinkState {
                x: rx,
                y: ry,
                sin: s,
                cos: c,
                vx: wx,
                vy: wy,
                rate: w,
            };
            sum_r[0] += rx;
            sum_r[1] += ry;
            sum_v[0] += wx;
            sum_v[1] += wy;
            prev_s = s;
            prev_c = c;
            prev_w = w;
        }
        let nf = n as f64;
        let (dx, dy) = (cm.0 - sum_r[0] / nf, cm.1 - sum_r[1] / nf);
        let (dvx, dvy) = (cm_velocity.0 - sum_v[0] / nf, cm_velocity.1 - sum_v[1] / nf);
        for link in links.iter_mut() {
            link.x += dx;
            link.y += dy;
            link.vx += dvx;
            link.vy += dvy;
        }
    }

    /// Fills the loads at a state: θ, θ̇ (n each), the CM position and
    /// velocity. No allocation.
    ///
    /// The evaluation is a function of the state alone, and the run's
    /// metrics ask for the same state more than once (each quadrature
    /// point of a step for its penetration and for its window integrals),
    /// so the last four evaluations are kept with their states: a state
    /// equal bit for bit to one of them is copied back, not recomputed
    /// (the same bits as a recomputation).
    /// [`set_base_friction`](Self::set_base_friction) forgets them.
    pub fn evaluate(
        &mut self,
        params: &RobotParams,
        theta: &[f64],
        rate: &[f64],
        cm: (f64, f64),
        cm_velocity: (f64, f64),
    ) {
        self.evaluate_in(params, theta, rate, cm, cm_velocity, true);
    }

    /// [`evaluate`](Self::evaluate) at a state that will not be asked for
    /// again (an integrator's stage): found in the memo if it is there,
    /// but not kept in it.
    pub fn evaluate_transient(
        &mut self,
        params: &RobotParams,
        theta: &[f64],
        rate: &[f64],
        cm: (f64, f64),
        cm_velocity: (f64, f64),
    ) {
        self.evaluate_in(params, theta, rate, cm, cm_velocity, false);
    }

    fn evaluate_in(
        &mut self,
        params: &RobotParams,
        theta: &[f64],
        rate: &[f64],
        cm: (f64, f64),
        cm_velocity: (f64, f64),
        remember: bool,
    ) {
        let n = theta.len();
        let mass = params.mass;
        if n > self.links.len() || rate.len() != n {
            // Not a state of this world: no memo (evaluate_with indexes as
            // it always has).
            self.evaluate_with(params, theta, rate, cm, cm_velocity, |_| {});
            return;
        }
        if let Some(slot) = self
            .memo
            .iter()
            .find(|e| e.matches(mass, theta, rate, cm, cm_velocity))
        {
            self.loads.copy_from(&slot.loads, n);
            self.normal_sum[..n].copy_from_slice(&slot.normal_sum[..n]);
            self.max_penetration = slot.max_penetration;
            self.contact_power = slot.contact_power;
            self.touching = slot.touching;
            return;
        }
        self.evaluate_with(params, theta, rate, cm, cm_velocity, |_| {});
        if !remember {
            return;
        }
        let slot = &mut self.memo[self.memo_next];
        self.memo_next = (self.memo_next + 1) % MEMO_SLOTS;
        // Slots of n entries: truncate without freeing (the capacity of
        // World::new's links stays), then refill.
        slot.theta.clear();
        slot.theta.extend_from_slice(theta);
        slot.rate.clear();
        slot.rate.extend_from_slice(rate);
        slot.mass = mass;
        slot.cm = cm;
        slot.cm_velocity = cm_velocity;
        slot.loads.copy_from(&self.loads, n);
        slot.normal_sum[..n].copy_from_slice(&self.normal_sum[..n]);
        slot.max_penetration = self.max_penetration;
        slot.contact_power = self.contact_power;
        slot.touching = self.touching;
        slot.valid = true;
    }

    /// [`evaluate`](Self::evaluate), calling `each` with every contact.
    pub fn evaluate_with(
        &mut self,
        params: &RobotParams,
        theta: &[f64],
        rate: &[f64],
        cm: (f64, f64),
        cm_velocity: (f64, f64),
        mut each: impl FnMut(Contact),
    ) {
        let n = theta.len();
        self.kinematics(theta, rate, cm, cm_velocity);
        for (i, link) in self.links[..n].iter().enumerate() {
            self.loads.theta[i] = theta[i];
            self.loads.sin[i] = link.sin;
            self.loads.cos[i] = link.cos;
        }
        let (gx, gy) = self.gravity_force(params.mass);
        let l = self.half_length;
        let World {
            spec,
            walls,
            centers,
            radii,
            grid,
            neighbours,
            frictions,
            links,
            loads,
            normal_sum,
            ..
        } = self;
        let (r, law) = (spec.link_radius, &spec.contact);
        let (mut deepest, mut power, mut touching) = (0.0f64, 0.0, false);
        for i in 0..n {
            let link = links[i];
            // The ground: the last patch containing the CM.
            let mut k = 0;
            for (p, patch) in spec.patches.iter().enumerate() {
                if patch.region.contains(link.x, link.y) {
                    k = p + 1;
                }
            }
            loads.friction[i] = frictions[k];
            let (mut fx, mut fy, mut tq, mut fn_sum) = (gx, gy, 0.0, 0.0);
            let mut add = |c: ContactForce, with: Touching| {
                fx += c.force[0];
                fy += c.force[1];
                tq += c.torque;
                fn_sum += c.normal_force;
                power += c.power;
                deepest = deepest.max(c.penetration);
                touching = true;
                each(Contact {
                    link: i,
                    with,
                    force: c,
                });
            };
            if !centers.is_empty() {
                let a = [link.x - l * link.cos, link.y - l * link.sin];
                let b = [link.x + l * link.cos, link.y + l * link.sin];
                neighbours.for_each_candidate(i, &link, l, r, a, b, grid, centers, radii, |o| {
                    if let Some(c) = contact::peg_force(law, &link, l, r, centers[o], radii[o]) {
                        add(c, Touching::Obstacle(o));
                    }
                });
            }
            for (j, &(point, w)) in walls.iter().enumerate() {
                for side in [-1.0, 1.0] {
                    if let Some(c) = contact::wall_force(law, &link, l, r, side, point, w) {
                        add(c, Touching::Wall(j));
                    }
                }
            }
            loads.fx[i] = fx;
            loads.fy[i] = fy;
            loads.torque[i] = tq;
            normal_sum[i] = fn_sum;
        }
        self.max_penetration = deepest;
        self.contact_power = power;
        self.touching = touching;
    }

    /// Number of event functions for `links` links: one per link when
    /// anything can touch (its deepest penetration), and one per link and
    /// patch (the patch's [`Region::value`] at the link's CM).
    pub fn event_count(&self, links: usize) -> usize {
        let contacts = if self.spec.has_contacts() { links } else { 0 };
        contacts + links * self.spec.patches.len()
    }

    /// Writes the event functions at a state (θ, CM position): first, per
    /// link, the deepest penetration δ of the link into any obstacle or
    /// wall near it (m; no lower than −1 m: a zero crossing is the onset of
    /// the link's first contact or the end of its last), then per link i
    /// and patch p (index n_c + i·P + p) the patch's region value at the
    /// link's CM (m; a zero crossing is a boundary crossing).
    pub fn event_values(&mut self, theta: &[f64], cm: (f64, f64), g: &mut [f64]) {
        let n = theta.len();
        let zeros = std::mem::take(&mut self.zeros);
        self.kinematics(theta, &zeros[..n], cm, (0.0, 0.0));
        self.zeros = zeros;
        let l = self.half_length;
        let r = self.spec.link_radius;
        let mut at = 0;
        if self.spec.has_contacts() {
            for i in 0..n {
                let link = self.links[i];
                let mut deepest = -1.0f64;
                let a = [link.x - l * link.cos, link.y - l * link.sin];
                let b = [link.x + l * link.cos, link.y + l * link.sin];
                let (centers, radii) = (&self.centers, &self.radii);
                self.grid.for_each_near(a, b, |o| {
                    let floor = deepest;
                    if let Some(d) =
                        contact::peg_penetration_above(&link, l, r, centers[o], radii[o], floor)
                    {
                        deepest = deepest.max(d);
                    }
                });
                for &(point, w) in &self.walls {
                    for side in [-1.0, 1.0] {
                        let (d, _, _) = contact::wall_geometry(&link, l, r, side, point, w);
                        deepest = deepest.max(d);
                    }
                }
                g[at] = deepest;
                at += 1;
            }
        }
        let patches = self.spec.patches.len();
        for i in 0..n {
            let link = self.links[i];
            for p in 0..patches {
                g[at + i * patches + p] = self.spec.patches[p].region.value(link.x, link.y);
            }
        }
    }

    /// The first link (from 0) that penetrates an obstacle or a wall when
    /// the snake lies straight along `heading` (rad) with its CM at
    /// (`px`, `py`), with what it touches and how deep (m).
    pub fn penetration_at_start(
        &mut self,
        params: &RobotParams,
        heading: f64,
        px: f64,
        py: f64,
    ) -> Option<(usize, Touching, f64)> {
        let n = params.links;
        let theta = vec![heading; n];
        let zeros = vec![0.0; n];
        let mut first: Option<(usize, Touching, f64)> = None;
        self.evaluate_with(params, &theta, &zeros, (px, py), (0.0, 0.0), |c| {
            if first.is_none() {
                first = Some((c.link, c.with, c.force.penetration));
            }
        });
        first
    }
}

/// The world's metrics of a run (in [`crate::Metrics::world`] when the
/// scenario has a world).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WorldMetrics {
    /// ∫ Σ f_n dt over the metrics window (N·s): every contact's normal
    /// force, summed.
    pub contact_impulse: f64,
    /// Fraction of the metrics window with at least one contact.
    pub contact_time_fraction: f64,
    /// The largest penetration δ over the whole run (m), at the steps'
    /// ends and quadrature points.
    pub max_penetration: f64,
    /// Work done against gravity over the metrics window (J):
    /// −n m g sin σ (cos ψ, sin ψ)·(p(t_b) − p(t_a)), the rise in potential
    /// energy; 0 on level ground. With it the energy balance reads
    /// joint work = ΔKE + ground losses + contact losses + this.
    pub work_against_gravity: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::{CoulombFriction, ViscousFriction};

    fn spec() -> WorldSpec {
        WorldSpec {
            link_radius: 0.03,
            obstacles: Vec::new(),
            walls: Vec::new(),
            contact: ContactLaw::DEFAULT,
            slope: Slope {
                angle: 0.0,
                downhill: 0.0,
                gravity: 9.81,
            },
            patches: Vec::new(),
        }
    }

    /// A link whose CM is inside a patch gets the patch's friction; where
    /// patches overlap the last listed wins; outside, `[friction]`. Hand
    /// case: a 3-link snake along x with CMs at x = −0.28, 0, 0.28.
    #[test]
    fn a_link_inside_a_patch_gets_its_friction_and_the_last_patch_wins() {
        let params = RobotParams {
            links: 3,
            ..RobotParams::PAPER
        };
        let a = Friction::Viscous(ViscousFriction {
            tangential: 1.0,
            normal: 1.0,
            link_torque: true,
        });
        let b = Friction::Coulomb(CoulombFriction::DEFAULT);
        let mut s = spec();
        s.patches = vec![
            Patch {
                region: Region::HalfPlane {
                    point: [-0.1, 0.0],
                    normal: [2.0, 0.0],
                },
                friction: a,
            },
            Patch {
                region: Region::Circle {
                    center: [0.3, 0.0],
                    radius: 0.05,
                },
                friction: b,
            },
        ];
        let mut w = World::new(s, &params, Friction::PAPER);
        w.evaluate(&params, &[0.0; 3], &[0.0; 3], (0.0, 0.0), (0.0, 0.0));
        assert_eq!(w.loads().friction, vec![Friction::PAPER, a, b]);
        // Moved 0.2 m to −x: link 1 at −0.2 leaves the half plane; link 2 at
        // 0.08 leaves the circle but is in the half plane.
        w.evaluate(&params, &[0.0; 3], &[0.0; 3], (-0.2, 0.0), (0.0, 0.0));
        assert_eq!(
            w.loads().friction,
            vec![Friction::PAPER, Friction::PAPER, a]
        );
        let mut g = vec![0.0; w.event_count(3)];
        w.event_values(&[0.0; 3], (-0.2, 0.0), &mut g);
        // Link 0 at x = −0.48: half plane −0.38, circle 0.05 − 0.78.
        assert!(
            (g[0] + 0.38).abs() < 1e-12 && (g[1] + 0.73).abs() < 1e-12,
            "{g:?}"
        );
    }

    /// The memo of [`World::evaluate`]: a repeated state gives what a
    /// fresh world computes there, a state between two others does not
    /// leak into them, and a new base friction is seen at once.
    #[test]
    fn a_repeated_state_gives_a_fresh_evaluation_and_a_new_friction_is_seen() {
        let params = RobotParams::PAPER;
        let mut s = spec();
        s.obstacles = vec![Obstacle {
            center: [0.0, 0.07],
            radius: 0.05,
        }];
        let theta = [0.1, 0.0, -0.1, 0.05, 0.0];
        let rate = [0.3, -0.2, 0.1, 0.0, 0.4];
        let (cm, v) = ((0.0, 0.0), (0.05, -0.02));
        let fresh = |friction: Friction| {
            let mut w = World::new(s.clone(), &params, friction);
            w.evaluate(&params, &theta, &rate, cm, v);
            (w.loads().clone(), w.normal_force_sums().to_vec())
        };
        let mut w = World::new(s.clone(), &params, Friction::PAPER);
        w.evaluate(&params, &theta, &rate, cm, v);
        assert!(w.touching() && w.normal_force_sums()[2] > 0.0);
        // Away from the peg: nothing touches.
        w.evaluate(&params, &theta, &rate, (3.0, 0.0), v);
        assert!(!w.touching() && w.normal_force_sums().iter().all(|&f| f == 0.0));
        w.evaluate(&params, &theta, &rate, cm, v);
        assert!(w.touching());
        assert_eq!(
            (w.loads().clone(), w.normal_force_sums().to_vec()),
            fresh(Friction::PAPER)
        );
        let other = Friction::Coulomb(crate::friction::CoulombFriction::DEFAULT);
        w.set_base_friction(other);
        w.evaluate(&params, &theta, &rate, cm, v);
        assert_eq!(w.loads().friction[0], other);
        assert_eq!(
            (w.loads().clone(), w.normal_force_sums().to_vec()),
            fresh(other)
        );
    }

    /// The per-link candidate lists (a Verlet list with a skin) find
    /// exactly the pegs the full grid query finds within reach: on a
    /// random walk of the snake through a dense staggered lattice (small
    /// moves that reuse the lists, jumps that rebuild them), the loads
    /// with the lists equal those without bit for bit, and both equal
    /// an all-pairs sum over every peg to rounding.
    #[test]
    fn the_candidate_lists_find_the_pegs_the_full_query_finds() {
        let params = RobotParams::PAPER;
        let n = params.links;
        let mut s = spec();
        s.contact.friction = 0.3;
        for a in 0..40 {
            for b in 0..20 {
                let shift = if b % 2 == 1 { 0.15 } else { 0.0 };
                s.obstacles.push(Obstacle {
                    center: [-3.0 + 0.3 * a as f64 + shift, -3.0 + 0.3 * b as f64],
                    radius: 0.05 + 0.01 * ((a * 7 + b * 3) % 4) as f64,
                });
            }
        }
        let mut listed = World::new(s.clone(), &params, Friction::PAPER);
        let mut plain = World::new(s.clone(), &params, Friction::PAPER);
        plain.neighbours.set_enabled(false);
        let mut seed = 99u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut theta = vec![0.0; n];
        let mut rate = vec![0.0; n];
        let (mut cm, mut v) = ((0.0, 0.0), (0.0, 0.0));
        let (mut evaluations, mut contacts) = (0u64, 0usize);
        for step in 0..4000 {
            let jump = step % 200 == 0;
            let size = if jump { 1.0 } else { 0.004 };
            cm = (
                (cm.0 + 4.0 * size * rnd()).clamp(-2.5, 8.0),
                (cm.1 + 4.0 * size * rnd()).clamp(-2.5, 2.5),
            );
            for i in 0..n {
                theta[i] += 3.0 * size * rnd();
                rate[i] = 4.0 * rnd();
            }
            v = (v.0 + rnd(), v.1 + rnd());
            listed.evaluate(&params, &theta, &rate, cm, v);
            plain.evaluate(&params, &theta, &rate, cm, v);
            evaluations += 1;
            assert_eq!(listed.loads(), plain.loads(), "step {step}");
            assert_eq!(listed.normal_force_sums(), plain.normal_force_sums());
            assert_eq!(listed.max_penetration(), plain.max_penetration());
            assert_eq!(listed.contact_power(), plain.contact_power());
            // All pairs, at the same link states.
            let (l, r) = (params.half_length, s.link_radius);
            for (i, link) in listed.links[..n].iter().enumerate() {
                let (mut fx, mut fy, mut tq) = (0.0, 0.0, 0.0);
                for o in &s.obstacles {
                    if let Some(c) = contact::peg_force(&s.contact, link, l, r, o.center, o.radius)
                    {
                        fx += c.force[0];
                        fy += c.force[1];
                        tq += c.torque;
                        contacts += 1;
                    }
                }
                let loads = listed.loads();
                let scale = 1.0 + fx.abs() + fy.abs() + tq.abs();
                assert!(
                    (loads.fx[i] - fx).abs() <= 1e-12 * scale,
                    "step {step} link {i}"
                );
                assert!((loads.fy[i] - fy).abs() <= 1e-12 * scale);
                assert!((loads.torque[i] - tq).abs() <= 1e-12 * scale);
            }
        }
        // The lists were reused (most evaluations built none) and rebuilt,
        // and the walk touched pegs often.
        let rebuilds = listed.candidate_list_rebuilds();
        assert!(
            rebuilds > 100 && rebuilds < evaluations * n as u64 / 4,
            "{rebuilds}"
        );
        assert!(contacts > 1000, "{contacts}");
    }

    /// On a slope the Coulomb normal load is m g cos σ and every link feels
    /// m g sin σ downhill; viscous friction is unchanged.
    #[test]
    fn a_slope_scales_the_coulomb_load_and_pulls_downhill() {
        let params = RobotParams::PAPER;
        let mut s = spec();
        s.slope = Slope {
            angle: 0.3,
            downhill: 1.0,
            gravity: 9.81,
        };
        let base = Friction::ViscousCoulomb(ViscousFriction::PAPER, CoulombFriction::DEFAULT);
        let mut w = World::new(s, &params, base);
        w.evaluate(&params, &[0.0; 5], &[0.0; 5], (0.0, 0.0), (0.0, 0.0));
        let f = w.loads().friction[2];
        assert_eq!(f.coulomb().unwrap().gravity, 9.81 * 0.3f64.cos());
        assert_eq!(f.viscous(), base.viscous());
        let w_sin = 9.81 * 0.3f64.sin();
        assert!((w.loads().fx[4] - w_sin * 1f64.cos()).abs() < 1e-14);
        assert!((w.loads().fy[4] - w_sin * 1f64.sin()).abs() < 1e-14);
        assert_eq!(w.loads().torque[4], 0.0);
    }
}
