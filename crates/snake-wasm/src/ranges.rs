//! The ranges the browser build accepts for the parameters its page
//! exposes: narrower than the core's (which takes any finite gait angle or
//! gain), so that a live simulation stays meaningful and fast enough to
//! watch. One table: [`LiveSimulation`](crate::LiveSimulation) enforces it
//! on every scenario and `set`, and the page reads it (`Simulation.ranges()`)
//! for its fields' limits and messages.

use snake_scenario::Scenario;

/// An allowed closed interval for one scenario key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Scenario key (`section.key`).
    pub key: &'static str,
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed.
    pub max: f64,
    /// Whether only whole numbers are allowed.
    pub integer: bool,
    /// Unit as printed after a value ("°", "rad/s", "N·s/m", "" for none).
    pub unit: &'static str,
    /// Why the range ends there, in plain words.
    pub why: &'static str,
}

/// Most links a simulation in the browser may have: every frame solves the
/// n-link model from scratch, and beyond a thousand links one frame's work
/// no longer fits in a browser's frame. The core allows
/// [`snake_scenario::MAX_LINKS`].
pub const MAX_LINKS_WASM: i64 = 1000;

/// The ranges, by key.
pub const RANGES: &[Range] = &[
    Range {
        key: "robot.links",
        min: 2.0,
        max: MAX_LINKS_WASM as f64,
        integer: true,
        unit: "",
        why: "more links than this cannot be simulated live in a browser",
    },
    Range {
        key: "gait.amplitude_deg",
        min: 0.0,
        max: 90.0,
        integer: false,
        unit: "°",
        why: "beyond 90° neighbouring links would fold back onto each other",
    },
    Range {
        key: "gait.angular_frequency",
        min: 0.0,
        max: 20.0,
        integer: false,
        unit: "rad/s",
        why: "0 stops the wave; faster than about 3 waves a second the joints cannot follow",
    },
    Range {
        key: "gait.phase_shift_deg",
        min: -180.0,
        max: 180.0,
        integer: false,
        unit: "°",
        why: "a phase shift repeats every 360°",
    },
    Range {
        key: "gait.offset_deg",
        min: -45.0,
        max: 45.0,
        integer: false,
        unit: "°",
        why: "a larger offset curls the snake into a knot",
    },
    Range {
        key: "friction.ct",
        min: 0.0,
        max: 100.0,
        integer: false,
        unit: "N·s/m",
        why: "stronger friction makes the motion too stiff to simulate live",
    },
    Range {
        key: "friction.cn",
        min: 0.0,
        max: 100.0,
        integer: false,
        unit: "N·s/m",
        why: "stronger friction makes the motion too stiff to simulate live",
    },
    Range {
        key: "controller.kp",
        min: 0.0,
        max: 1000.0,
        integer: false,
        unit: "N·m/rad",
        why: "stiffer joints need solver steps too short to simulate live",
    },
    Range {
        key: "controller.kd",
        min: 0.0,
        max: 50.0,
        integer: false,
        unit: "N·m·s/rad",
        why: "stronger damping needs solver steps too short to simulate live",
    },
    // Coulomb ground (friction.model = "coulomb" or "viscous_coulomb").
    Range {
        key: "friction.mu_t",
        min: 0.0,
        max: 2.0,
        integer: false,
        unit: "",
        why: "no ground grips harder than about twice the weight",
    },
    Range {
        key: "friction.mu_n",
        min: 0.0,
        max: 2.0,
        integer: false,
        unit: "",
        why: "no ground grips harder than about twice the weight",
    },
    Range {
        key: "friction.smoothing_velocity",
        min: 0.001,
        max: 1.0,
        integer: false,
        unit: "m/s",
        why: "a smaller ε makes Coulomb friction too stiff to simulate live; a larger one is no longer Coulomb friction",
    },
    Range {
        key: "controller.max_torque",
        min: 0.01,
        max: 1000.0,
        integer: false,
        unit: "N·m",
        why: "a limit above the largest torque the controller asks for changes nothing",
    },
    // Guidance.
    Range {
        key: "guidance.lookahead",
        min: 0.05,
        max: 50.0,
        integer: false,
        unit: "m",
        why: "a lookahead far beyond the robot's length no longer steers back to the path",
    },
    Range {
        key: "guidance.heading_gain",
        min: 0.0,
        max: 20.0,
        integer: false,
        unit: "rad/rad",
        why: "a stronger gain only saturates the joint offset",
    },
    Range {
        key: "guidance.integral_gain",
        min: 0.01,
        max: 5.0,
        integer: false,
        unit: "",
        why: "a larger integral gain makes the path following oscillate",
    },
    // The start pose.
    Range {
        key: "initial.px",
        min: -100.0,
        max: 100.0,
        integer: false,
        unit: "m",
        why: "the page's view is built for a start within 100 m of the origin",
    },
    Range {
        key: "initial.py",
        min: -100.0,
        max: 100.0,
        integer: false,
        unit: "m",
        why: "the page's view is built for a start within 100 m of the origin",
    },
    Range {
        key: "initial.heading_deg",
        min: -180.0,
        max: 180.0,
        integer: false,
        unit: "°",
        why: "a heading repeats every 360°",
    },
    // Terrain.
    Range {
        key: "terrain.slope_deg",
        min: 0.0,
        max: 60.0,
        integer: false,
        unit: "°",
        why: "on steeper ground the snake only slides down",
    },
    Range {
        key: "terrain.downhill_deg",
        min: -180.0,
        max: 180.0,
        integer: false,
        unit: "°",
        why: "a direction repeats every 360°",
    },
    // Actuators and joint limits.
    Range {
        key: "actuator.stall_torque",
        min: 0.01,
        max: 1000.0,
        integer: false,
        unit: "N·m",
        why: "a stall torque above the largest torque the controller asks for changes nothing",
    },
    Range {
        key: "actuator.no_load_speed",
        min: 0.1,
        max: 100.0,
        integer: false,
        unit: "rad/s",
        why: "the joints of the gait never turn that fast",
    },
    Range {
        key: "actuator.max_power",
        min: 0.01,
        max: 10000.0,
        integer: false,
        unit: "W",
        why: "a power limit above what the joints ever use changes nothing",
    },
    Range {
        key: "actuator.time_constant",
        min: 0.001,
        max: 1.0,
        integer: false,
        unit: "s",
        why: "a motor slower than a second cannot follow the gait",
    },
    Range {
        key: "gait.ramp_time",
        min: 0.0,
        max: 60.0,
        integer: false,
        unit: "s",
        why: "a ramp longer than a minute is longer than the page's plots",
    },
    Range {
        key: "guidance.max_offset_deg",
        min: 1.0,
        max: 89.0,
        integer: false,
        unit: "°",
        why: "a joint offset of 90° folds the body",
    },
    Range {
        key: "contact.stiffness",
        min: 100.0,
        max: 1e6,
        integer: false,
        unit: "N/m",
        why: "stiffer contacts need solver steps too short to simulate live",
    },
    Range {
        key: "contact.damping",
        min: 0.0,
        max: 50.0,
        integer: false,
        unit: "s/m",
        why: "stronger contact damping needs solver steps too short to simulate live",
    },
    Range {
        key: "contact.friction",
        min: 0.0,
        max: 2.0,
        integer: false,
        unit: "",
        why: "no peg grips harder than about twice the push on it",
    },
    Range {
        key: "robot.radius",
        min: 0.005,
        max: 0.06,
        integer: false,
        unit: "m",
        why: "a link as thick as it is long is no longer a snake's link",
    },
    Range {
        key: "joints.max_angle_deg",
        min: 1.0,
        max: 179.0,
        integer: false,
        unit: "°",
        why: "a joint cannot bend back onto its neighbour",
    },
    // The robot's links (a change restarts).
    Range {
        key: "robot.half_length",
        // Above the largest link radius, which must stay below it.
        min: 0.07,
        max: 1.0,
        integer: false,
        unit: "m",
        why: "the page's view and friction ranges are built for links up to 2 m long",
    },
    Range {
        key: "robot.mass",
        min: 0.01,
        max: 100.0,
        integer: false,
        unit: "kg",
        why: "heavier links need gains and friction beyond the page's ranges to move",
    },
    Range {
        key: "robot.inertia",
        min: 1e-5,
        max: 10.0,
        integer: false,
        unit: "kg·m²",
        why: "a link harder to turn than this cannot follow the gait with the page's gains",
    },
    // The joint stops' contact law (with joints.max_angle_deg).
    Range {
        key: "joints.stop_stiffness",
        min: 10.0,
        max: 1e5,
        integer: false,
        unit: "N·m/rad",
        why: "stiffer stops need solver steps too short to simulate live",
    },
    Range {
        key: "joints.stop_damping",
        min: 0.0,
        max: 50.0,
        integer: false,
        unit: "s/rad",
        why: "stronger stop damping needs solver steps too short to simulate live",
    },
    // The solver.
    Range {
        key: "solver.rtol",
        // As tight as a reference run (examples/fit_friction/truth.toml):
        // slow, but the page's frame budget keeps it responsive.
        min: 1e-13,
        max: 0.1,
        integer: false,
        unit: "",
        why: "a looser tolerance no longer gives the model's motion",
    },
    Range {
        key: "solver.atol",
        min: 1e-15,
        max: 0.1,
        integer: false,
        unit: "",
        why: "a looser tolerance no longer gives the model's motion",
    },
    Range {
        key: "solver.max_steps",
        min: 1000.0,
        // 2^53 − 1: the page's own budget (never spent in a session).
        max: 9_007_199_254_740_991.0,
        integer: true,
        unit: "",
        why: "that is the most a JavaScript number holds exactly, and the page's own budget",
    },
    Range {
        key: "solver.max_step",
        // Optional (none: no limit). Below 1e-4 s a live run crawls (and
        // the paper's 60 s would need more than its 5e6 steps' budget).
        min: 1e-4,
        max: 10.0,
        integer: false,
        unit: "s",
        why: "a smaller largest step makes a live run crawl, and one longer than 10 s limits nothing",
    },
    Range {
        key: "friction.gravity",
        min: 0.1,
        max: 100.0,
        integer: false,
        unit: "m/s²",
        why: "that spans from a small moon's gravity to ten times the Earth's",
    },
];

/// The range of `key`, if the browser build limits it.
pub fn range_of(key: &str) -> Option<&'static Range> {
    RANGES.iter().find(|r| r.key == key)
}

impl Range {
    /// Whether `v` is allowed.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.min && v <= self.max && (!self.integer || v.fract() == 0.0)
    }

    /// "an integer from 2 to 1000" / "a number from 0 to 90 °".
    pub fn describe(&self) -> String {
        let kind = if self.integer {
            "an integer"
        } else {
            "a number"
        };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{kind} from {} to {}{unit}",
            number_text(self.min),
            number_text(self.max)
        )
    }

    /// The message for the value `v` (printed as `text`) out of range, in
    /// the core's form (`source: key = value: reason`). The reason is given
    /// for values above the range (what `why` explains) and for symmetric
    /// ranges; below a lower bound of 0 or 2 links it goes without saying.
    pub fn error(&self, source_name: &str, v: f64, text: &str) -> String {
        let why = if self.explains(v) {
            format!(" ({})", self.why)
        } else {
            String::new()
        };
        format!(
            "{source_name}: {} = {text}: must be {} in the browser{why}",
            self.key,
            self.describe(),
        )
    }

    /// Whether `why` explains why `v` is refused.
    pub fn explains(&self, v: f64) -> bool {
        v >= self.min || v.is_nan() || self.min == -self.max
    }
}

/// A number as a message shows it: 2.5, 100000, 1e308 (not 309 digits).
fn number_text(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The value of a ranged key in `scenario` (its TOML table), `None` for
/// an optional key left out (no limit, no lag, …).
fn value_of(table: &toml::Table, key: &str) -> Option<f64> {
    let (section, field) = key.split_once('.')?;
    match table.get(section)?.get(field)? {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// Checks every ranged key of a scenario; the error names the first one
/// out of range. Optional keys left out are not checked.
pub fn check_scenario(scenario: &Scenario, source_name: &str) -> Result<(), String> {
    let table = toml::Table::try_from(scenario).map_err(|e| e.to_string())?;
    for range in RANGES {
        let Some(v) = value_of(&table, range.key) else {
            continue;
        };
        if !range.contains(v) {
            return Err(range.error(source_name, v, &number_text(v)));
        }
    }
    Ok(())
}

/// Checks one value given to `set` before the core reads it, so that a
/// ranged key has one message for every bad number (1, 2.5 and 5000 links
/// alike). Values that are not numbers are left to the core.
pub fn check_value(key: &str, value: &toml::Value, source_name: &str) -> Result<(), String> {
    let Some(range) = range_of(key) else {
        return Ok(());
    };
    let (v, text) = match value {
        toml::Value::Integer(i) => (*i as f64, i.to_string()),
        toml::Value::Float(f) => (*f, number_text(*f)),
        _ => return Ok(()),
    };
    if range.contains(v) {
        Ok(())
    } else {
        Err(range.error(source_name, v, &text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_scenario_is_in_range() {
        check_scenario(&Scenario::paper(), "paper").unwrap();
        // Every key of the table is a real scenario key.
        for r in RANGES {
            assert!(snake_scenario::KEYS.contains(&r.key), "{}", r.key);
            assert!(r.min < r.max && !r.why.is_empty());
        }
    }

    /// Each browser range lies inside the core's (the key registry's), so
    /// that the page never offers a value the core refuses, and its unit is
    /// the registry's.
    #[test]
    fn the_ranges_lie_inside_the_key_registry() {
        use snake_scenario::{key_doc, Allowed};
        for r in RANGES {
            let doc = key_doc(r.key).unwrap_or_else(|| panic!("{} has no KeyDoc", r.key));
            assert_eq!(r.unit, doc.unit, "{}: unit", r.key);
            match doc.allowed {
                Allowed::Number { min, max } => {
                    if let Some((lo, inclusive)) = min {
                        assert!(r.min > lo || (inclusive && r.min == lo), "{}: min", r.key);
                    }
                    if let Some((hi, inclusive)) = max {
                        assert!(r.max < hi || (inclusive && r.max == hi), "{}: max", r.key);
                    }
                    assert!(!r.integer, "{}", r.key);
                }
                Allowed::Integer { min, max } => {
                    assert!(r.integer && r.min >= min as f64, "{}", r.key);
                    assert!(max.is_none_or(|m| r.max <= m as f64), "{}", r.key);
                }
                other => panic!("{}: {other:?} has no numeric range", r.key),
            }
            // Both ends are accepted by the core itself.
            let base = Scenario::paper()
                .with_overrides_str(&["actuator.stall_torque=1.0"], "test")
                .unwrap();
            for v in [r.min, r.max] {
                let value = if r.integer {
                    toml::Value::Integer(v as i64)
                } else {
                    toml::Value::Float(v)
                };
                base.with_override(r.key, value, "test")
                    .unwrap_or_else(|e| panic!("{} = {v}: {e}", r.key));
            }
        }
    }

    #[test]
    fn optional_keys_are_checked_only_when_set() {
        let mut s = Scenario::paper();
        check_scenario(&s, "s").unwrap();
        s.controller.max_torque = Some(5000.0);
        let e = check_scenario(&s, "s").unwrap_err();
        assert!(
            e.contains("controller.max_torque = 5000") && e.contains("0.01 to 1000 N·m"),
            "{e}"
        );
        s.controller.max_torque = Some(10.0);
        check_scenario(&s, "s").unwrap();
    }

    #[test]
    fn bad_numbers_get_one_message() {
        for v in [
            toml::Value::Integer(1),
            toml::Value::Float(2.5),
            toml::Value::Integer(1001),
        ] {
            let e = check_value("robot.links", &v, "sim.set").unwrap_err();
            assert!(
                e.contains("robot.links = ") && e.contains("an integer from 2 to 1000"),
                "{e}"
            );
        }
        check_value("robot.links", &toml::Value::Integer(1000), "s").unwrap();
        let e = check_value("gait.amplitude_deg", &toml::Value::Float(1e5), "sim.set").unwrap_err();
        assert!(
            e.contains("from 0 to 90 °") && e.contains("fold back"),
            "{e}"
        );
        assert!(check_value("friction.cn", &toml::Value::Float(f64::NAN), "s").is_err());
        let e = check_value("friction.cn", &toml::Value::Float(1e308), "s").unwrap_err();
        assert!(e.contains("friction.cn = 1e308: "), "{e}");
        let e = check_value("friction.cn", &toml::Value::Integer(-1), "sim.set").unwrap_err();
        assert_eq!(
            e,
            "sim.set: friction.cn = -1: must be a number from 0 to 100 N·s/m in the browser"
        );
        // Strings and unranged keys are the core's business.
        check_value("friction.cn", &toml::Value::String("x".into()), "s").unwrap();
        check_value("simulation.duration", &toml::Value::Float(1e6), "s").unwrap();
    }
}
