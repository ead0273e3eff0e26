//! The key registry: every scenario key's meaning, unit and allowed values
//! as data, one [`KeyDoc`] per key in [`KEY_DOCS`].
//!
//! The reference page of the scenario keys, `snake-cli keys` and the JSON
//! Schema of scenario files (`snake-cli schema`) are generated from it; the
//! defaults are not written here but read from [`Scenario::default`]. Its
//! ranges are the validators' ranges: a test probes each bound through
//! [`Scenario::with_override`] and [`Scenario::validate`] (the bound
//! itself, the nearest number past it, NaN and ±inf), and another fails
//! when a key of [`KEYS`] has no entry here. Adding a key is one entry:
//!
//! ```
//! use snake_scenario::{key_doc, Allowed};
//!
//! let links = key_doc("robot.links").unwrap();
//! assert_eq!(links.allowed, Allowed::Integer { min: 2, max: Some(10_000) });
//! assert_eq!(links.default_text(), "5"); // from Scenario::default()
//! ```

use super::*;

/// What a key accepts (its type and range), as the validators check it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Allowed {
    /// A finite number, optionally bounded: `(bound, inclusive)`.
    Number {
        /// Lower bound and whether it is allowed itself.
        min: Option<(f64, bool)>,
        /// Upper bound and whether it is allowed itself.
        max: Option<(f64, bool)>,
    },
    /// An integer from `min` to `max` (inclusive); an integral float such
    /// as `10.0` reads as the integer.
    Integer {
        /// Smallest value.
        min: i64,
        /// Largest value (none: no limit but the type's).
        max: Option<i64>,
    },
    /// One of these strings.
    Choice(&'static [&'static str]),
    /// `true` or `false`.
    Bool,
    /// A list of points `[[x, y], …]` of finite numbers, at least `min`.
    Points {
        /// Fewest points.
        min: usize,
    },
}

/// A finite number (no bound).
const FINITE: Allowed = Allowed::Number {
    min: None,
    max: None,
};
/// A finite number > 0.
const POSITIVE: Allowed = Allowed::Number {
    min: Some((0.0, false)),
    max: None,
};
/// A Coulomb coefficient: 0 ≤ μ ≤ 10 ([`super::friction::MAX_FRICTION_COEFFICIENT`]).
const FRICTION_COEFFICIENT: Allowed = Allowed::Number {
    min: Some((0.0, true)),
    max: Some((super::friction::MAX_FRICTION_COEFFICIENT, true)),
};
/// A finite number ≥ 0.
const NON_NEGATIVE: Allowed = Allowed::Number {
    min: Some((0.0, true)),
    max: None,
};

impl Allowed {
    /// The range in words, as in the reference table ("finite > 0",
    /// "integer 2 … 10000", `"pd"`, …).
    pub fn describe(&self) -> String {
        let num = |v: f64| fmt_f64(v);
        match *self {
            Allowed::Number { min, max } => match (min, max) {
                (None, None) => "finite".into(),
                (Some((lo, true)), None) => format!("finite ≥ {}", num(lo)),
                (Some((lo, false)), None) => format!("finite > {}", num(lo)),
                (None, Some((hi, true))) => format!("finite ≤ {}", num(hi)),
                (None, Some((hi, false))) => format!("finite < {}", num(hi)),
                (Some((lo, a)), Some((hi, b))) => format!(
                    "{} {} x {} {}",
                    num(lo),
                    if a { "≤" } else { "<" },
                    if b { "≤" } else { "<" },
                    num(hi)
                ),
            },
            Allowed::Integer {
                min,
                max: Some(max),
            } => format!("integer {min} … {max}"),
            Allowed::Integer { min, max: None } => format!("integer ≥ {min}"),
            Allowed::Choice(names) => names
                .iter()
                .map(|n| format!("`\"{n}\"`"))
                .collect::<Vec<_>>()
                .join(", "),
            Allowed::Bool => "`true`, `false`".into(),
            Allowed::Points { min } => format!("≥ {min} points `[x, y]`, finite"),
        }
    }
}

/// One scenario key: what it means, its unit and what it accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyDoc {
    /// `section.key`, as in [`KEYS`].
    pub key: &'static str,
    /// What it sets, with its symbol, in words.
    pub meaning: &'static str,
    /// Its unit (`m`, `N·s/m`, …), or `""` for a count, a name or a ratio.
    pub unit: &'static str,
    /// Its type and range, as the validators check them.
    pub allowed: Allowed,
    /// For a key that is absent by default: what absence means.
    pub absent: Option<&'static str>,
    /// Rules beyond the range (other keys it depends on), in words.
    pub rule: Option<&'static str>,
}

impl KeyDoc {
    const fn new(
        key: &'static str,
        meaning: &'static str,
        unit: &'static str,
        allowed: Allowed,
    ) -> KeyDoc {
        KeyDoc {
            key,
            meaning,
            unit,
            allowed,
            absent: None,
            rule: None,
        }
    }

    const fn absent(mut self, text: &'static str) -> KeyDoc {
        self.absent = Some(text);
        self
    }

    const fn rule(mut self, text: &'static str) -> KeyDoc {
        self.rule = Some(text);
        self
    }

    /// The default as TOML text (from [`Scenario::default`]), or what
    /// absence means for a key that is absent by default.
    pub fn default_text(&self) -> String {
        match default_value(self.key) {
            Some(v) => value_text(&v),
            None => self.absent.unwrap_or("none").to_string(),
        }
    }

    /// The default value (from [`Scenario::default`]); `None` for a key
    /// that is absent by default.
    pub fn default_value(&self) -> Option<toml::Value> {
        default_value(self.key)
    }
}

/// The value of `section.key` in the default scenario, if present.
fn default_value(key: &str) -> Option<toml::Value> {
    let (section, field) = key.split_once('.')?;
    let table = toml::Value::try_from(Scenario::default()).ok()?;
    table.get(section)?.get(field).cloned()
}

/// The entry of `key` (`section.key`) in [`KEY_DOCS`].
pub fn key_doc(key: &str) -> Option<&'static KeyDoc> {
    KEY_DOCS.iter().find(|k| k.key == key)
}

/// Every scenario key, in [`KEYS`] order: the one table of meanings,
/// units and ranges.
pub const KEY_DOCS: &[KeyDoc] = &[
    KeyDoc::new("robot.links", "number of links n", "", Allowed::Integer { min: 2, max: Some(MAX_LINKS) }),
    KeyDoc::new("robot.half_length", "half link length l", "m", POSITIVE),
    KeyDoc::new("robot.mass", "link mass m", "kg", POSITIVE),
    KeyDoc::new("robot.inertia", "link inertia J about its CM", "kg·m²", POSITIVE)
        .rule("≥ 1e-6·mass·half_length² (m·l²/J ≤ 1e6)"),
    KeyDoc::new(
        "friction.model",
        "ground friction: anisotropic viscous (the paper), Coulomb with a smoothed sign (the book), or both",
        "",
        Allowed::Choice(&["viscous", "coulomb", "viscous_coulomb"]),
    ),
    KeyDoc::new("friction.ct", "viscous tangential coefficient c_t", "N·s/m", NON_NEGATIVE),
    KeyDoc::new("friction.cn", "viscous normal coefficient c_n", "N·s/m", NON_NEGATIVE),
    KeyDoc::new("friction.mu_t", "Coulomb coefficient along a link μ_t", "", FRICTION_COEFFICIENT),
    KeyDoc::new("friction.mu_n", "Coulomb coefficient across a link μ_n", "", FRICTION_COEFFICIENT),
    KeyDoc::new(
        "friction.gravity",
        "gravitational acceleration g; also the g of the cost of transport",
        "m/s²",
        POSITIVE,
    ),
    KeyDoc::new(
        "friction.smoothing_velocity",
        "ε of the smoothed sign tanh(v/ε); small ε is stiff (rates ≈ gμ/ε)",
        "m/s",
        POSITIVE,
    ),
    KeyDoc::new(
        "friction.link_torque",
        "the paper's viscous friction torque −c_n·J·θ̇ on each link (the book's model has none)",
        "",
        Allowed::Bool,
    ),
    KeyDoc::new(
        "gait.kind",
        "amplitude envelope: serpenoid lateral undulation, or eel-like (amplitude α·(n − i)/(n + 1), largest at the tail)",
        "",
        Allowed::Choice(&["lateral_undulation", "eel_like"]),
    ),
    KeyDoc::new(
        "gait.applied_to",
        "serpenoid on link angles (paper eqs. 20-21) or joint angles (Liljebäck)",
        "",
        Allowed::Choice(&["links", "joints"]),
    ),
    KeyDoc::new("gait.amplitude_deg", "amplitude α", "°", FINITE),
    KeyDoc::new(
        "gait.angular_frequency",
        "angular frequency ω",
        "rad/s",
        Allowed::Number {
            min: Some((-MAX_ANGULAR_FREQUENCY, true)),
            max: Some((MAX_ANGULAR_FREQUENCY, true)),
        },
    ),
    KeyDoc::new("gait.phase_shift_deg", "phase shift β", "°", FINITE),
    KeyDoc::new(
        "gait.offset_deg",
        "offset γ; steers in the joint form, cancels in the link form",
        "°",
        FINITE,
    ),
    KeyDoc::new(
        "gait.ramp_time",
        "the reference (amplitude and offset) ramps in as ½(1 − cos(πt/T)) over T, C¹, with exact derivatives in φ̇ref and φ̈ref; 0: no ramp",
        "s",
        Allowed::Number {
            min: Some((0.0, true)),
            max: Some((MAX_TIME_SECONDS, true)),
        },
    )
    .absent("0 (no ramp)"),
    KeyDoc::new(
        "controller.kind",
        "`\"pd\"`: u = kp(φref − φ) − kd φ̇ (paper eq. 22); `\"pd_reference_rate\"`: u = kp(φref − φ) + kd(φ̇ref − φ̇); `\"feedback_linearizing\"`: the book's partial feedback linearisation, u chosen so that φ̈ = φ̈ref + kd(φ̇ref − φ̇) + kp(φref − φ) exactly (with the active friction model; O(n) in the banded form); `\"external\"`: torques set by the caller (zero in the CLI)",
        "",
        Allowed::Choice(&["pd", "pd_reference_rate", "feedback_linearizing", "external"]),
    ),
    KeyDoc::new(
        "controller.kp",
        "proportional gain k_p (1/s² for `feedback_linearizing`, the book uses 20)",
        "N·m/rad",
        NON_NEGATIVE,
    ),
    KeyDoc::new(
        "controller.kd",
        "derivative gain k_d (1/s for `feedback_linearizing`, the book uses 5)",
        "N·m·s/rad",
        NON_NEGATIVE,
    ),
    KeyDoc::new(
        "controller.max_torque",
        "clamp of every joint torque to ±max_torque after the controller, any kind",
        "N·m",
        POSITIVE,
    )
    .absent("none (unlimited)"),
    KeyDoc::new(
        "solver.rtol",
        "relative tolerance",
        "",
        Allowed::Number {
            min: Some((MIN_RTOL, true)),
            max: Some((1.0, true)),
        },
    ),
    KeyDoc::new("solver.atol", "absolute tolerance", "", POSITIVE),
    KeyDoc::new("solver.max_step", "largest step", "s", POSITIVE)
        .absent("none (no limit)")
        .rule("at most solver.max_steps steps over simulation.duration"),
    KeyDoc::new(
        "solver.max_steps",
        "step budget (accepted + rejected steps)",
        "",
        Allowed::Integer { min: 1, max: None },
    ),
    KeyDoc::new(
        "solver.step_controller",
        "`\"pi\"` (Hairer's dopri5) or `\"integral\"` (SciPy's RK45)",
        "",
        Allowed::Choice(&["pi", "integral"]),
    ),
    KeyDoc::new(
        "solver.dynamics",
        "formulation of the dynamics: `\"reduced\"` (M(θ)θ̈ = …, dense n×n), `\"banded\"` (the constrained form solved in O(n); for links of inertia ratio m·l²/J above 100 it solves a larger well-conditioned system, 3–4× slower), `\"auto\"` (the faster: banded, or reduced below 16 links when m·l²/J > 100; see the performance page)",
        "",
        Allowed::Choice(&["auto", "reduced", "banded"]),
    )
    .rule("`\"reduced\"` up to 1000 links"),
    KeyDoc::new(
        "solver.method",
        "integration method: `\"dopri5\"` (explicit Dormand–Prince 5(4)); `\"stiff\"` (Rodas5P, an L-stable Rosenbrock method of order 5(4): far fewer steps when Dormand–Prince's step is bound by stability, e.g. stiff gains or Coulomb friction with a small smoothing velocity; `\"rodas5p\"` is the same); `\"auto\"` (Dormand–Prince, switching to Rodas5P while its stiffness test fires and back when it ends, and also after a short trial shows Rodas5P advancing further per unit of step cost, counted in steps so runs are reproducible; for snakes of up to 7 links: above that Rodas5P's step costs more than it saves on the paper's gains and auto stays on Dormand–Prince; the summary and the solver statistics give the switches and the time on Rodas5P)",
        "",
        Allowed::Choice(&["dopri5", "stiff", "rodas5p", "auto"]),
    )
    .rule("other than `\"dopri5\"` up to 1000 links"),
    KeyDoc::new("simulation.duration", "simulated time T", "s", POSITIVE),
    KeyDoc::new("simulation.output_interval", "time between CSV rows Δt", "s", POSITIVE)
        .rule("Δt ≤ T; at most 10⁷ rows and 2·10⁸ values written"),
    KeyDoc::new(
        "metrics.periods",
        "average the metrics over the last K whole gait periods (the same range as a sweep's `--periods`)",
        "",
        Allowed::Integer { min: 1, max: Some(MAX_PERIODS) },
    )
    .absent("the whole periods in the last third of the run"),
    KeyDoc::new("initial.px", "CM position x at the start", "m", FINITE),
    KeyDoc::new("initial.py", "CM position y at the start", "m", FINITE),
    KeyDoc::new(
        "initial.heading_deg",
        "angle of every link at the start: the snake starts straight along it, at rest",
        "°",
        FINITE,
    ),
    KeyDoc::new(
        "guidance.kind",
        "`\"none\"`, `\"heading\"` (hold `heading_deg`), `\"path\"` (line-of-sight along `waypoints`) or `\"integral_path\"` (integral LOS: `\"path\"` with the integral state y_int that removes a steady cross-track error); steers through the joint offset, so it needs `gait.applied_to = \"joints\"`",
        "",
        Allowed::Choice(&["none", "heading", "path", "integral_path"]),
    )
    .rule("not `\"none\"` only with `gait.applied_to = \"joints\"` (γ cancels in the link form)"),
    KeyDoc::new("guidance.heading_deg", "heading reference θ̄_ref for `\"heading\"`", "°", FINITE),
    KeyDoc::new("guidance.waypoints", "the path `[[x0, y0], [x1, y1], …]` for `\"path\"`", "m", Allowed::Points { min: 2 })
        .rule("consecutive points distinct"),
    KeyDoc::new("guidance.lookahead", "LOS lookahead Δ", "m", POSITIVE).absent("2nl (the robot's length)"),
    KeyDoc::new(
        "guidance.heading_gain",
        "k_θ in φ0 = clamp(k_θ·wrap(θ̄ − θ̄_ref), ±φ0,max)",
        "rad/rad",
        NON_NEGATIVE,
    ),
    KeyDoc::new(
        "guidance.max_offset_deg",
        "largest joint offset φ0,max",
        "°",
        Allowed::Number {
            min: Some((0.0, false)),
            max: Some((90.0, false)),
        },
    ),
    KeyDoc::new(
        "guidance.stop_at_end",
        "end the run when the CM reaches the end of the last segment (`\"path\"`; located as an event)",
        "",
        Allowed::Bool,
    )
    .rule("`true` is refused for a start at or past the end of the path"),
    KeyDoc::new(
        "robot.radius",
        "radius r of each link's capsule for contact with obstacles and walls",
        "m",
        POSITIVE,
    )
    .rule("below robot.half_length"),
    KeyDoc::new(
        "contact.stiffness",
        "contact stiffness k in the Hunt–Crossley law f_n = max(0, kδ(1 + cδ̇))",
        "N/m",
        Allowed::Number {
            min: Some((0.0, false)),
            max: Some((MAX_STIFFNESS, true)),
        },
    ),
    KeyDoc::new(
        "contact.damping",
        "contact damping c in f_n = max(0, kδ(1 + cδ̇))",
        "s/m",
        Allowed::Number {
            min: Some((0.0, true)),
            max: Some((super::world::MAX_CONTACT_DAMPING, true)),
        },
    ),
    KeyDoc::new(
        "contact.friction",
        "obstacle friction μ_o: f_t = −μ_o f_n tanh(v_s/ε); 0: frictionless obstacles",
        "",
        FRICTION_COEFFICIENT,
    ),
    KeyDoc::new(
        "terrain.slope_deg",
        "slope σ of the ground plane: m g sin σ in-plane on each link, Coulomb load m g cos σ",
        "°",
        Allowed::Number {
            min: Some((0.0, true)),
            max: Some((90.0, false)),
        },
    ),
    KeyDoc::new(
        "terrain.downhill_deg",
        "direction ψ of steepest descent in the plane's x–y coordinates",
        "°",
        FINITE,
    ),
    KeyDoc::new(
        "guidance.integral_gain",
        "ILOS gain σ in θ̄_ref = ψ − arctan((e + σ y_int)/Δ) (`\"integral_path\"`)",
        "",
        POSITIVE,
    )
    .absent("0.2"),
    KeyDoc::new(
        "actuator.stall_torque",
        "DC-motor stall torque τ_stall: |u| ≤ τ_stall after the controller, any kind",
        "N·m",
        POSITIVE,
    )
    .absent("none (unlimited)"),
    KeyDoc::new(
        "actuator.no_load_speed",
        "no-load speed ω_0: a driving torque (u and φ̇ of one sign) is bounded by τ_stall·(1 − |φ̇|/ω_0)",
        "rad/s",
        POSITIVE,
    )
    .absent("none (flat limit at τ_stall)")
    .rule("needs actuator.stall_torque"),
    KeyDoc::new("actuator.max_power", "power limit |u φ̇| ≤ P_max per joint", "W", POSITIVE)
        .absent("none (unlimited)"),
    KeyDoc::new(
        "actuator.time_constant",
        "first-order torque lag τ_m (n − 1 extra ODE states); a PD loop needs τ_m < kd/kp",
        "s",
        Allowed::Number {
            min: Some((super::actuator::MIN_TIME_CONSTANT, true)),
            max: Some((MAX_TIME_SECONDS, true)),
        },
    )
    .absent("none (no lag)"),
    KeyDoc::new(
        "joints.max_angle_deg",
        "mechanical joint limit |φ| ≤ φ_max, a stiff one-sided Hunt–Crossley stop located as events",
        "°",
        Allowed::Number {
            min: Some((0.0, false)),
            max: Some((180.0, false)),
        },
    )
    .absent("none (free joints)"),
    KeyDoc::new(
        "joints.stop_stiffness",
        "stop stiffness k in τ = −kδ(1 + cδ̇)",
        "N·m/rad",
        Allowed::Number {
            min: Some((0.0, false)),
            max: Some((1e9, true)),
        },
    )
    .absent("1e4"),
    KeyDoc::new(
        "joints.stop_damping",
        "stop damping c in τ = −kδ(1 + cδ̇)",
        "s/rad",
        Allowed::Number {
            min: Some((0.0, true)),
            max: Some((1000.0, true)),
        },
    )
    .absent("0.5"),
];

#[cfg(test)]
mod tests {
    use super::*;
    use toml::Value;

    /// Every key of [`KEYS`] has an entry with a meaning, in the same
    /// order, and no entry names a key that does not exist.
    #[test]
    fn every_key_has_one_entry_with_a_meaning() {
        let documented: Vec<&str> = KEY_DOCS.iter().map(|k| k.key).collect();
        for key in KEYS {
            assert!(
                documented.contains(key),
                "scenario key `{key}` has no entry in KEY_DOCS (crates/snake-scenario/src/scenario/keys.rs): add one with its meaning, unit and range"
            );
        }
        assert_eq!(
            documented, KEYS,
            "KEY_DOCS must list the keys of KEYS once each, in its order"
        );
        for k in KEY_DOCS {
            assert!(!k.meaning.trim().is_empty(), "`{}` has no meaning", k.key);
        }
    }

    /// A key absent by default says what absence means; a key with a
    /// default does not; the default is of the entry's type and in range.
    #[test]
    fn defaults_agree_with_the_entries() {
        for k in KEY_DOCS {
            match (k.default_value(), k.absent) {
                (None, None) => panic!(
                    "`{}` is absent by default: say what that means (.absent)",
                    k.key
                ),
                (Some(_), Some(_)) => panic!("`{}` has a default and an absent text", k.key),
                _ => {}
            }
            let Some(v) = k.default_value() else { continue };
            let ok = match (k.allowed, &v) {
                (Allowed::Number { .. }, Value::Float(_)) => true,
                (Allowed::Integer { min, max }, Value::Integer(i)) => {
                    *i >= min && max.is_none_or(|m| *i <= m)
                }
                (Allowed::Choice(names), Value::String(s)) => names.contains(&s.as_str()),
                (Allowed::Bool, Value::Boolean(_)) => true,
                (Allowed::Points { .. }, Value::Array(_)) => true,
                _ => false,
            };
            assert!(ok, "`{}`: default {v} does not fit {:?}", k.key, k.allowed);
        }
    }

    /// The scenario every key is probed from: guidance on (so that the
    /// guidance keys are checked at all), everything else the paper's.
    fn probe_base() -> Scenario {
        Scenario::paper()
            .with_overrides_str(
                &[
                    "gait.applied_to=\"joints\"",
                    "guidance.kind=\"path\"",
                    "guidance.waypoints=[[0.0, 0.0], [10.0, 0.0]]",
                    // actuator.no_load_speed needs a stall torque.
                    "actuator.stall_torque=100.0",
                ],
                "probe",
            )
            .unwrap()
    }

    /// Whether validation refuses `key = value` for a reason of that key
    /// (an error about another key, which the probe value may provoke,
    /// does not count).
    fn refused(base: &Scenario, key: &str, value: Value) -> bool {
        match base.with_override(key, value, "probe") {
            Ok(_) => false,
            Err(ScenarioError::Invalid { key: k, .. }) => k == key,
            Err(e) => panic!("`{key}`: unexpected error {e}"),
        }
    }

    /// Each bound of each entry is the validators' bound: the bound
    /// itself is accepted exactly when it is inclusive, the nearest number
    /// past it is refused, a value inside is accepted; NaN and ±inf are
    /// refused for every number; every choice is accepted and a near miss
    /// refused; integers just past their ends are refused.
    #[test]
    fn the_ranges_are_the_validators_ranges() {
        let base = probe_base();
        for k in KEY_DOCS {
            let key = k.key;
            let f = |v: f64| refused(&base, key, Value::Float(v));
            match k.allowed {
                Allowed::Number { min, max } => {
                    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                        assert!(f(v), "`{key}` accepts {v}");
                    }
                    if let Some((lo, inclusive)) = min {
                        assert_eq!(f(lo), !inclusive, "`{key}` at its lower bound {lo}");
                        assert!(
                            f(lo.next_down()),
                            "`{key}` accepts {} below {lo}",
                            lo.next_down()
                        );
                    } else {
                        assert!(
                            !f(-1e300),
                            "`{key}` refuses -1e300 (no lower bound documented)"
                        );
                    }
                    if let Some((hi, inclusive)) = max {
                        assert_eq!(f(hi), !inclusive, "`{key}` at its upper bound {hi}");
                        assert!(
                            f(hi.next_up()),
                            "`{key}` accepts {} above {hi}",
                            hi.next_up()
                        );
                    } else if min.is_none() {
                        assert!(
                            !f(1e300),
                            "`{key}` refuses 1e300 (no upper bound documented)"
                        );
                    }
                    assert!(
                        !f(inside(min.map_or(0.0, |m| m.0), max)),
                        "`{key}` refuses a value inside its range"
                    );
                }
                Allowed::Integer { min, max } => {
                    let i = |v: i64| refused(&base, key, Value::Integer(v));
                    assert!(!i(min), "`{key}` refuses its minimum {min}");
                    assert!(i(min - 1), "`{key}` accepts {}", min - 1);
                    if let Some(max) = max {
                        assert!(!i(max), "`{key}` refuses its maximum {max}");
                        assert!(i(max + 1), "`{key}` accepts {}", max + 1);
                    }
                }
                Allowed::Choice(names) => {
                    for n in names {
                        assert!(
                            !refused(&base, key, Value::String(n.to_string())),
                            "`{key}` refuses \"{n}\""
                        );
                    }
                    assert!(refused(&base, key, Value::String(format!("{}x", names[0]))));
                }
                Allowed::Bool => {
                    for b in [true, false] {
                        assert!(
                            !refused(&base, key, Value::Boolean(b)),
                            "`{key}` refuses {b}"
                        );
                    }
                    assert!(refused(&base, key, Value::String("yes".into())));
                }
                Allowed::Points { min } => {
                    let points = |n: usize| {
                        Value::Array(
                            (0..n)
                                .map(|i| {
                                    Value::Array(vec![Value::Float(i as f64), Value::Float(0.0)])
                                })
                                .collect(),
                        )
                    };
                    assert!(
                        !refused(&base, key, points(min)),
                        "`{key}` refuses {min} points"
                    );
                    assert!(
                        refused(&base, key, points(min - 1)),
                        "`{key}` accepts {} points",
                        min - 1
                    );
                }
            }
        }
    }

    /// A value strictly inside [lo, max): just above lo (by a thousandth
    /// of the range, or of 1).
    fn inside(lo: f64, max: Option<(f64, bool)>) -> f64 {
        let span = max.map_or(1.0, |(hi, _)| hi - lo);
        lo + 1e-3 * span
    }
}
