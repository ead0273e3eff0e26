//! The world's keys (docs/model.md, "The world"): `robot.radius`,
//! `[[obstacle]]`, `[obstacles.lattice]`, `[[wall]]`, `[contact]`,
//! `[terrain]` (`slope_deg`, `downhill_deg`) and `[[terrain.patch]]`; their
//! validation, the nested keys of `--set` and sweeps
//! (`obstacles.lattice.spacing`, `obstacle.0.radius`, `wall.1.normal`,
//! `terrain.patch.0.mu_n`: list entries by their index from 0), and the
//! [`WorldSpec`] they build.

use super::*;

use snake_core::world::{
    ContactLaw, Obstacle, Patch, Region, Slope, Touching, Wall, World, WorldSpec,
};

/// Default link radius for contact (m).
pub const DEFAULT_LINK_RADIUS: f64 = 0.03;

/// Most obstacles a scenario may have (its list and its lattice together).
pub const MAX_OBSTACLES: u64 = 1_000_000;

/// Largest contact stiffness accepted (N/m): beyond it the contact's time
/// scale √(m/k) falls below 30 µs for a 1-kg link and a run would take
/// millions of steps.
pub const MAX_STIFFNESS: f64 = 1e9;

/// The largest contact damping c (s/m) accepted: with c δ̇ ≫ 1 the
/// Hunt–Crossley force kδ(1 + cδ̇) is a wall of damping that only
/// diverges (the same bound as `joints.stop_damping`).
pub const MAX_CONTACT_DAMPING: f64 = 1000.0;

/// Most walls or patches a scenario may have (each is checked against
/// every link at every evaluation).
pub const MAX_WALLS_OR_PATCHES: usize = 1000;

/// Reads `[x, y]`, refusing any other number of coordinates.
fn pair<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let raw: Vec<f64> = Vec::deserialize(d)?;
    match raw[..] {
        [x, y] => Ok([x, y]),
        _ => Err(serde::de::Error::custom(format!(
            "{} numbers given: expected two, [x, y] or [min, max]",
            raw.len()
        ))),
    }
}

fn opt_pair<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    pair(d).map(Some)
}

/// One `[[obstacle]]`: a circular peg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleEntry {
    /// Centre [x, y] (m), finite.
    #[serde(deserialize_with = "pair")]
    pub center: [f64; 2],
    /// Radius (m), > 0.
    pub radius: f64,
}

/// `[obstacles.lattice]`: pegs x_min + a·spacing, y_min + b·spacing inside
/// the box (every other row shifted by half a spacing with `stagger`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSection {
    /// Distance between neighbouring pegs in a row and between rows (m), > 0.
    pub spacing: f64,
    /// Peg radius (m), > 0.
    pub radius: f64,
    /// [x_min, x_max] (m), finite, x_min ≤ x_max.
    #[serde(deserialize_with = "pair")]
    pub x: [f64; 2],
    /// [y_min, y_max] (m), finite, y_min ≤ y_max.
    #[serde(deserialize_with = "pair")]
    pub y: [f64; 2],
    /// Every other row (b odd) shifted by half a spacing along x.
    #[serde(default)]
    pub stagger: bool,
}

/// `[obstacles]`: generators of obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ObstaclesSection {
    /// `[obstacles.lattice]`, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice: Option<LatticeSection>,
}

impl ObstaclesSection {
    /// Whether it generates nothing.
    pub fn is_empty(&self) -> bool {
        self.lattice.is_none()
    }
}

/// One `[[wall]]`: a half plane, free space on the side its normal points to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallEntry {
    /// A point on the boundary [x, y] (m), finite.
    #[serde(deserialize_with = "pair")]
    pub point: [f64; 2],
    /// The normal [nx, ny], finite, not zero (normalised).
    #[serde(deserialize_with = "pair")]
    pub normal: [f64; 2],
}

/// `[contact]`: the contact law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    /// Stiffness k (N/m), > 0, at most [`MAX_STIFFNESS`]; 1e4.
    pub stiffness: f64,
    /// Hunt–Crossley damping c (s/m), ≥ 0; 5.
    pub damping: f64,
    /// Obstacle friction coefficient μ_o, ≥ 0; 0.
    pub friction: f64,
}

impl Default for ContactSection {
    fn default() -> Self {
        let d = ContactLaw::DEFAULT;
        ContactSection {
            stiffness: d.stiffness,
            damping: d.damping,
            friction: d.friction,
        }
    }
}

/// Patch shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PatchShape {
    /// `x = [min, max]`, `y = [min, max]`.
    Rectangle,
    /// `center`, `radius`.
    Circle,
    /// `point`, `normal` (inside where the normal points).
    HalfPlane,
}

/// One `[[terrain.patch]]`: a region and the friction keys that hold there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchEntry {
    /// The region's shape.
    pub shape: PatchShape,
    /// Rectangle: [x_min, x_max] (m).
    #[serde(
        default,
        deserialize_with = "opt_pair",
        skip_serializing_if = "Option::is_none"
    )]
    pub x: Option<[f64; 2]>,
    /// Rectangle: [y_min, y_max] (m).
    #[serde(
        default,
        deserialize_with = "opt_pair",
        skip_serializing_if = "Option::is_none"
    )]
    pub y: Option<[f64; 2]>,
    /// Circle: centre (m).
    #[serde(
        default,
        deserialize_with = "opt_pair",
        skip_serializing_if = "Option::is_none"
    )]
    pub center: Option<[f64; 2]>,
    /// Circle: radius (m), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Half plane: a point on the boundary (m).
    #[serde(
        default,
        deserialize_with = "opt_pair",
        skip_serializing_if = "Option::is_none"
    )]
    pub point: Option<[f64; 2]>,
    /// Half plane: the normal, pointing inside, not zero.
    #[serde(
        default,
        deserialize_with = "opt_pair",
        skip_serializing_if = "Option::is_none"
    )]
    pub normal: Option<[f64; 2]>,
    /// Friction model inside (else `friction.model`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<FrictionModel>,
    /// ct inside (N·s/m), ≥ 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ct: Option<f64>,
    /// cn inside (N·s/m), ≥ 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cn: Option<f64>,
    /// μt inside, ≥ 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu_t: Option<f64>,
    /// μn inside, ≥ 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu_n: Option<f64>,
    /// ε inside (m/s), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smoothing_velocity: Option<f64>,
}

/// `[terrain]`: the slope and the friction patches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainSection {
    /// Inclination σ (degrees), 0 ≤ σ < 90; 0.
    pub slope_deg: f64,
    /// Direction of steepest descent ψ (degrees), finite; 0.
    pub downhill_deg: f64,
    /// `[[terrain.patch]]` tables, in order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub patch: Vec<PatchEntry>,
}

/// The fields of a `[[terrain.patch]]` table.
const PATCH_FIELDS: [&str; 13] = [
    "shape",
    "x",
    "y",
    "center",
    "radius",
    "point",
    "normal",
    "model",
    "ct",
    "cn",
    "mu_t",
    "mu_n",
    "smoothing_velocity",
];

/// A step of a nested key's path: a table key or a list index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Step {
    Key(String),
    Index(usize),
}

/// The path of a nested world key (`obstacles.lattice.spacing`,
/// `obstacle.0.radius`, `wall.1.normal`, `terrain.patch.0.mu_n`), or
/// `None` for any other text.
pub(super) fn nested_key(key: &str) -> Option<Vec<Step>> {
    let parts: Vec<&str> = key.split('.').collect();
    let index = |s: &str| s.parse::<usize>().ok().filter(|_| !s.starts_with('+'));
    let k = |s: &str| Step::Key(s.to_string());
    match parts[..] {
        ["obstacles", "lattice", f] if ["spacing", "radius", "x", "y", "stagger"].contains(&f) => {
            Some(vec![k("obstacles"), k("lattice"), k(f)])
        }
        ["obstacle", i, f] if ["center", "radius"].contains(&f) => {
            Some(vec![k("obstacle"), Step::Index(index(i)?), k(f)])
        }
        ["wall", i, f] if ["point", "normal"].contains(&f) => {
            Some(vec![k("wall"), Step::Index(index(i)?), k(f)])
        }
        ["terrain", "patch", i, f] if PATCH_FIELDS.contains(&f) => {
            Some(vec![k("terrain"), k("patch"), Step::Index(index(i)?), k(f)])
        }
        _ => None,
    }
}

/// Whether `key` is a nested world key (`obstacles.lattice.spacing`,
/// `obstacle.0.radius`, `wall.1.normal`, `terrain.patch.0.mu_n`; list
/// entries counted from 0), whether or not its entry exists.
pub fn is_nested_key(key: &str) -> bool {
    nested_key(key).is_some()
}

/// The value of a nested world key in `scenario`, `None` when its entry or
/// key is absent (or `key` is not a nested key).
pub fn nested_value(scenario: &Scenario, key: &str) -> Option<toml::Value> {
    let steps = nested_key(key)?;
    let mut here = toml::Value::Table(toml::Table::try_from(scenario).ok()?);
    for step in steps {
        here = match step {
            Step::Key(k) => here.as_table_mut()?.remove(&k)?,
            Step::Index(i) => {
                let a = here.as_array_mut()?;
                if i >= a.len() {
                    return None;
                }
                a.swap_remove(i)
            }
        };
    }
    Some(here)
}

/// What a nested key accepts, in words.
pub(super) fn nested_allowed(key: &str) -> Option<&'static str> {
    let steps = nested_key(key)?;
    let Some(Step::Key(field)) = steps.last() else {
        return None;
    };
    let top = match &steps[0] {
        Step::Key(t) => t.as_str(),
        Step::Index(_) => return None,
    };
    Some(match (top, field.as_str()) {
        ("obstacles", "spacing" | "radius") | ("obstacle", "radius") | ("terrain", "radius") => {
            "a finite number > 0 (m)"
        }
        ("obstacles", "x" | "y") | ("terrain", "x" | "y") => {
            "[min, max] of finite numbers, min ≤ max (m)"
        }
        ("obstacles", "stagger") => "true or false",
        ("obstacle", "center") | ("wall", "point") | ("terrain", "center" | "point") => {
            "[x, y] of finite numbers (m)"
        }
        ("wall", "normal") | ("terrain", "normal") => "[nx, ny] of finite numbers, not both 0",
        ("terrain", "shape") => "\"rectangle\", \"circle\" or \"half_plane\"",
        ("terrain", "model") => "\"viscous\", \"coulomb\" or \"viscous_coulomb\"",
        ("terrain", "ct" | "cn") => "a finite number ≥ 0",
        ("terrain", "mu_t" | "mu_n") => "a number ≥ 0 and at most 10",
        ("terrain", "smoothing_velocity") => "a finite number > 0",
        _ => return None,
    })
}

/// The plain world keys' allowed values.
pub(super) fn allowed(key: &str) -> Option<&'static str> {
    Some(match key {
        "robot.radius" => "a finite number > 0, below robot.half_length (m)",
        "contact.stiffness" => "a finite number > 0, at most 1e9 (N/m)",
        "contact.damping" => "a number ≥ 0 and at most 1000 (s/m)",
        "contact.friction" => "a number ≥ 0 and at most 10",
        "terrain.slope_deg" => "a number ≥ 0 and < 90 (degrees)",
        "terrain.downhill_deg" => "a finite number (degrees)",
        _ => return nested_allowed(key),
    })
}

/// Sets (or with `None` removes) the value at a nested key's path in the
/// serialised scenario `table`. Missing tables on the way are created; a
/// list index must name an existing entry. An error text on failure.
pub(super) fn set_nested(
    table: &mut toml::Table,
    steps: &[Step],
    value: Option<toml::Value>,
) -> Result<(), String> {
    let mut here = toml::Value::Table(std::mem::take(table));
    let result = set_in(&mut here, steps, value);
    if let toml::Value::Table(t) = here {
        *table = t;
    }
    result
}

fn set_in(
    here: &mut toml::Value,
    steps: &[Step],
    value: Option<toml::Value>,
) -> Result<(), String> {
    let (first, rest) = steps.split_first().ok_or("empty key")?;
    match first {
        Step::Key(k) => {
            let t = here
                .as_table_mut()
                .ok_or_else(|| format!("`{k}` is not inside a table"))?;
            if rest.is_empty() {
                match value {
                    Some(v) => {
                        t.insert(k.clone(), v);
                    }
                    None => {
                        t.remove(k);
                    }
                }
                return Ok(());
            }
            let next = t.entry(k.clone()).or_insert_with(|| match rest[0] {
                Step::Key(_) => toml::Value::Table(toml::Table::new()),
                Step::Index(_) => toml::Value::Array(Vec::new()),
            });
            set_in(next, rest, value)
        }
        Step::Index(i) => {
            let a = here.as_array_mut().ok_or("not a list")?;
            let len = a.len();
            let entry = a.get_mut(*i).ok_or_else(|| {
                format!("there is no entry {i}: the list has {len} (entries are counted from 0)")
            })?;
            set_in(entry, rest, value)
        }
    }
}

/// The line (from 1) of a world key in the scenario text: `[[obstacle]]`
/// entry i's `radius`, `[obstacles.lattice]`'s `spacing`, … (tables
/// written out as headers; `None` where it cannot be found).
pub(super) fn key_line(text: &str, key: &str) -> Option<usize> {
    let steps = nested_key(key)?;
    let (header, index, field) = match &steps[..] {
        [Step::Key(a), Step::Key(b), Step::Key(f)] => (format!("{a}.{b}"), None, f.clone()),
        [Step::Key(a), Step::Index(i), Step::Key(f)] => (a.clone(), Some(*i), f.clone()),
        [Step::Key(a), Step::Key(b), Step::Index(i), Step::Key(f)] => {
            (format!("{a}.{b}"), Some(*i), f.clone())
        }
        _ => return None,
    };
    let mut seen: Option<usize> = None;
    let mut inside = false;
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            let name = t.trim_matches(|c| c == '[' || c == ']').trim();
            let is_array = t.starts_with("[[");
            inside = false;
            if name == header {
                match index {
                    Some(i) if is_array => {
                        seen = Some(seen.map_or(0, |s| s + 1));
                        inside = seen == Some(i);
                    }
                    None if !is_array => inside = true,
                    _ => {}
                }
            }
        } else if inside {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim() == field {
                    return Some(n + 1);
                }
            }
        }
    }
    None
}

/// The centres of a lattice's pegs (see [`LatticeSection`]), calling
/// `each` with every one; returns how many there are. Counts without
/// generating when `each` does nothing.
fn lattice_count(l: &LatticeSection) -> f64 {
    let cols = ((l.x[1] - l.x[0]) / l.spacing + 1e-9).floor() + 1.0;
    let rows = ((l.y[1] - l.y[0]) / l.spacing + 1e-9).floor() + 1.0;
    cols * rows
}

fn lattice_pegs(l: &LatticeSection, out: &mut Vec<Obstacle>) {
    let rows = ((l.y[1] - l.y[0]) / l.spacing + 1e-9).floor() as usize + 1;
    for b in 0..rows {
        let y = l.y[0] + b as f64 * l.spacing;
        let shift = if l.stagger && b % 2 == 1 {
            0.5 * l.spacing
        } else {
            0.0
        };
        let cols = ((l.x[1] - l.x[0] - shift) / l.spacing + 1e-9).floor();
        if cols < 0.0 {
            continue;
        }
        for a in 0..=cols as usize {
            out.push(Obstacle {
                center: [l.x[0] + shift + a as f64 * l.spacing, y],
                radius: l.radius,
            });
        }
    }
}

impl Scenario {
    /// The world of this scenario (obstacles from the list and the
    /// lattice, walls, contact law, slope, patches), or `None` when it is
    /// empty (the paper's floor).
    pub fn world_spec(&self) -> Option<WorldSpec> {
        let mut obstacles: Vec<Obstacle> = self
            .obstacle
            .iter()
            .map(|o| Obstacle {
                center: o.center,
                radius: o.radius,
            })
            .collect();
        if let Some(l) = &self.obstacles.lattice {
            if lattice_count(l) <= MAX_OBSTACLES as f64 {
                lattice_pegs(l, &mut obstacles);
            }
        }
        let patches = self
            .terrain
            .patch
            .iter()
            .filter_map(|p| {
                Some(Patch {
                    region: patch_region(p).ok()?,
                    friction: self.patch_friction(p),
                })
            })
            .collect();
        let spec = WorldSpec {
            link_radius: self.robot.radius,
            obstacles,
            walls: self
                .wall
                .iter()
                .map(|w| Wall {
                    point: w.point,
                    normal: w.normal,
                })
                .collect(),
            contact: ContactLaw {
                stiffness: self.contact.stiffness,
                damping: self.contact.damping,
                friction: self.contact.friction,
                smoothing_velocity: self.friction.smoothing_velocity,
            },
            slope: Slope {
                angle: self.terrain.slope_deg.to_radians(),
                downhill: self.terrain.downhill_deg.to_radians(),
                gravity: self.friction.gravity,
            },
            patches,
        };
        (!spec.is_empty()).then_some(spec)
    }

    /// Whether the CSV has the `contact_fn_*` columns: obstacles or walls.
    pub fn has_contacts(&self) -> bool {
        !(self.obstacle.is_empty() && self.obstacles.is_empty() && self.wall.is_empty())
    }

    /// The ground friction inside patch `p`: `[friction]` with the patch's
    /// keys in place of its own.
    fn patch_friction(&self, p: &PatchEntry) -> Friction {
        let mut f = self.friction;
        if let Some(m) = p.model {
            f.model = m;
        }
        for (slot, v) in [
            (&mut f.ct, p.ct),
            (&mut f.cn, p.cn),
            (&mut f.mu_t, p.mu_t),
            (&mut f.mu_n, p.mu_n),
            (&mut f.smoothing_velocity, p.smoothing_velocity),
        ] {
            if let Some(v) = v {
                *slot = v;
            }
        }
        friction_of(&f)
    }

    /// Checks the world's keys, and that the start touches nothing.
    pub(super) fn validate_world(&self, check: &Check) -> Result<(), ScenarioError> {
        let r = self.robot.radius;
        if !(r.is_finite() && r > 0.0 && r < self.robot.half_length) {
            return Err(check.invalid(
                "robot.radius",
                fmt_f64(r),
                format!(
                    "must be a finite number > 0 and below robot.half_length = {} (m)",
                    fmt_f64(self.robot.half_length)
                ),
            ));
        }
        let finite_pair = |key: &str, p: [f64; 2]| {
            if p.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(check.invalid(
                    key,
                    format!("{p:?}"),
                    "must be two finite numbers (m)".into(),
                ))
            }
        };
        let range = |key: &str, p: [f64; 2]| {
            finite_pair(key, p)?;
            if p[0] <= p[1] {
                Ok(())
            } else {
                Err(check.invalid(
                    key,
                    format!("{p:?}"),
                    "must be [min, max] with min ≤ max (m)".into(),
                ))
            }
        };
        let normal = |key: &str, p: [f64; 2]| {
            if p.iter().all(|v| v.is_finite())
                && p[0].hypot(p[1]) > 0.0
                && p[0].hypot(p[1]).is_finite()
            {
                Ok(())
            } else {
                Err(check.invalid(
                    key,
                    format!("{p:?}"),
                    "must be two finite numbers, not both 0".into(),
                ))
            }
        };
        if self.obstacle.len() as u64 > MAX_OBSTACLES {
            return Err(check.invalid(
                "obstacle",
                format!("{} entries", self.obstacle.len()),
                format!("at most {MAX_OBSTACLES} obstacles are allowed"),
            ));
        }
        for (i, o) in self.obstacle.iter().enumerate() {
            finite_pair(&format!("obstacle.{i}.center"), o.center)?;
            check.positive(&format!("obstacle.{i}.radius"), o.radius)?;
        }
        if let Some(l) = &self.obstacles.lattice {
            check.positive("obstacles.lattice.spacing", l.spacing)?;
            check.positive("obstacles.lattice.radius", l.radius)?;
            range("obstacles.lattice.x", l.x)?;
            range("obstacles.lattice.y", l.y)?;
            let count = lattice_count(l) + self.obstacle.len() as f64;
            if count.is_nan() || count > MAX_OBSTACLES as f64 {
                return Err(check.invalid(
                    "obstacles.lattice.spacing",
                    fmt_f64(l.spacing),
                    format!(
                        "gives {} pegs in the box x = {:?}, y = {:?}; at most {MAX_OBSTACLES} obstacles are allowed: raise the spacing or shrink the box",
                        Count(count),
                        l.x,
                        l.y
                    ),
                ));
            }
        }
        if self.wall.len() > MAX_WALLS_OR_PATCHES || self.terrain.patch.len() > MAX_WALLS_OR_PATCHES
        {
            return Err(check.invalid(
                if self.wall.len() > MAX_WALLS_OR_PATCHES { "wall" } else { "terrain.patch" },
                "too many entries".into(),
                format!("at most {MAX_WALLS_OR_PATCHES} walls and {MAX_WALLS_OR_PATCHES} patches are allowed"),
            ));
        }
        for (i, w) in self.wall.iter().enumerate() {
            finite_pair(&format!("wall.{i}.point"), w.point)?;
            normal(&format!("wall.{i}.normal"), w.normal)?;
        }
        let c = &self.contact;
        if !(c.stiffness.is_finite() && c.stiffness > 0.0 && c.stiffness <= MAX_STIFFNESS) {
            return Err(check.invalid(
                "contact.stiffness",
                fmt_f64(c.stiffness),
                format!("must be a finite number > 0 and at most {MAX_STIFFNESS:e} (N/m)"),
            ));
        }
        check.at_most("contact.damping", c.damping, MAX_CONTACT_DAMPING, "s/m")?;
        check.at_most(
            "contact.friction",
            c.friction,
            super::friction::MAX_FRICTION_COEFFICIENT,
            "",
        )?;
        let t = &self.terrain;
        if !(t.slope_deg.is_finite() && (0.0..90.0).contains(&t.slope_deg)) {
            return Err(check.invalid(
                "terrain.slope_deg",
                fmt_f64(t.slope_deg),
                "must be a number ≥ 0 and < 90 (degrees)".into(),
            ));
        }
        check.finite("terrain.downhill_deg", t.downhill_deg)?;
        for (i, p) in t.patch.iter().enumerate() {
            let key = |f: &str| format!("terrain.patch.{i}.{f}");
            for (f, v) in [("ct", p.ct), ("cn", p.cn)] {
                if let Some(v) = v {
                    check.non_negative(&key(f), v)?;
                }
            }
            for (f, v) in [("mu_t", p.mu_t), ("mu_n", p.mu_n)] {
                if let Some(v) = v {
                    check.at_most(&key(f), v, super::friction::MAX_FRICTION_COEFFICIENT, "")?;
                }
            }
            if let Some(v) = p.smoothing_velocity {
                check.positive(&key("smoothing_velocity"), v)?;
            }
            patch_region(p).map_err(|(f, value, reason)| check.invalid(&key(f), value, reason))?;
        }
        self.check_start_clear(check)
    }

    /// A start whose straight body penetrates an obstacle or a wall is
    /// refused, naming the link and what it touches.
    fn check_start_clear(&self, check: &Check) -> Result<(), ScenarioError> {
        if !self.has_contacts() {
            return Ok(());
        }
        let Some(spec) = self.world_spec() else {
            return Ok(());
        };
        let params = self.robot_params();
        if params.links < 2 {
            return Ok(());
        }
        let mut world = World::new(spec, &params, self.friction_model());
        let i = &self.initial;
        let Some((link, with, depth)) =
            world.penetration_at_start(&params, i.heading_deg.to_radians(), i.px, i.py)
        else {
            return Ok(());
        };
        let (key, what) = match with {
            Touching::Obstacle(j) if j < self.obstacle.len() => {
                let o = &self.obstacle[j];
                (
                    format!("obstacle.{j}.center"),
                    format!(
                        "obstacle {j} (centre {:?}, radius {})",
                        o.center,
                        fmt_f64(o.radius)
                    ),
                )
            }
            Touching::Obstacle(j) => {
                let spec_obstacle = world.spec().obstacles[j];
                (
                    "obstacles.lattice.spacing".to_string(),
                    format!(
                        "lattice peg {} at {:?} (obstacle {j})",
                        j - self.obstacle.len(),
                        spec_obstacle.center
                    ),
                )
            }
            Touching::Wall(j) => (
                format!("wall.{j}.point"),
                format!(
                    "wall {j} (point {:?}, normal {:?})",
                    self.wall[j].point, self.wall[j].normal
                ),
            ),
        };
        let value = match with {
            Touching::Obstacle(j) if j < self.obstacle.len() => {
                format!("{:?}", self.obstacle[j].center)
            }
            Touching::Obstacle(_) => fmt_f64(self.obstacles.lattice.map_or(0.0, |l| l.spacing)),
            Touching::Wall(j) => format!("{:?}", self.wall[j].point),
        };
        Err(check.invalid(
            &key,
            value,
            format!(
                "the start penetrates it: link {} (from 1, tail first) of the straight snake at (initial.px, initial.py) = ({}, {}), heading {}°, overlaps {what} by {:.3e} m; move the start (initial.px, initial.py, initial.heading_deg) or the obstacle",
                link + 1,
                fmt_f64(i.px),
                fmt_f64(i.py),
                fmt_f64(i.heading_deg),
                depth
            ),
        ))
    }
}

/// A patch's region, or (field, value, reason) for the first key that is
/// missing, out of range or not a key of its shape.
fn patch_region(p: &PatchEntry) -> Result<Region, (&'static str, String, String)> {
    let shape = match p.shape {
        PatchShape::Rectangle => "rectangle",
        PatchShape::Circle => "circle",
        PatchShape::HalfPlane => "half_plane",
    };
    let (needs, refuses): (&[&str], &[&str]) = match p.shape {
        PatchShape::Rectangle => (&["x", "y"], &["center", "radius", "point", "normal"]),
        PatchShape::Circle => (&["center", "radius"], &["x", "y", "point", "normal"]),
        PatchShape::HalfPlane => (&["point", "normal"], &["x", "y", "center", "radius"]),
    };
    let given = |f: &str| match f {
        "x" => p.x.is_some(),
        "y" => p.y.is_some(),
        "center" => p.center.is_some(),
        "radius" => p.radius.is_some(),
        "point" => p.point.is_some(),
        _ => p.normal.is_some(),
    };
    for &f in refuses {
        if given(f) {
            return Err((
                static_field(f),
                "(given)".into(),
                format!(
                    "is not a key of a {shape} patch, which takes {}",
                    needs.join(" and ")
                ),
            ));
        }
    }
    for &f in needs {
        if !given(f) {
            return Err((
                static_field(f),
                "(missing)".into(),
                format!("a {shape} patch needs {}", needs.join(" and ")),
            ));
        }
    }
    let finite = |f: &'static str, v: [f64; 2]| {
        if v.iter().all(|x| x.is_finite()) {
            Ok(v)
        } else {
            Err((
                f,
                format!("{v:?}"),
                "must be two finite numbers (m)".to_string(),
            ))
        }
    };
    let ordered = |f: &'static str, v: [f64; 2]| {
        let v = finite(f, v)?;
        if v[0] <= v[1] {
            Ok(v)
        } else {
            Err((
                f,
                format!("{v:?}"),
                "must be [min, max] with min ≤ max (m)".to_string(),
            ))
        }
    };
    Ok(match p.shape {
        PatchShape::Rectangle => Region::Rectangle {
            x: ordered("x", p.x.unwrap_or_default())?,
            y: ordered("y", p.y.unwrap_or_default())?,
        },
        PatchShape::Circle => {
            let radius = p.radius.unwrap_or_default();
            if !(radius.is_finite() && radius > 0.0) {
                return Err((
                    "radius",
                    fmt_f64(radius),
                    "must be a finite number > 0 (m)".into(),
                ));
            }
            Region::Circle {
                center: finite("center", p.center.unwrap_or_default())?,
                radius,
            }
        }
        PatchShape::HalfPlane => {
            let normal = finite("normal", p.normal.unwrap_or_default())?;
            let len = normal[0].hypot(normal[1]);
            if !(len > 0.0 && len.is_finite()) {
                return Err((
                    "normal",
                    format!("{normal:?}"),
                    "must be two finite numbers, not both 0".into(),
                ));
            }
            Region::HalfPlane {
                point: finite("point", p.point.unwrap_or_default())?,
                normal,
            }
        }
    })
}

fn static_field(f: &str) -> &'static str {
    ["x", "y", "center", "radius", "point", "normal"]
        .into_iter()
        .find(|&s| s == f)
        .unwrap_or("shape")
}
