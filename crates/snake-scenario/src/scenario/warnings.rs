//! Warnings: settings that are valid but do nothing in this scenario.

use super::*;

/// A valid setting that has no effect on the run, such as an offset γ in
/// the link form of the gait (where γ cancels). A warning never stops a
/// run; front ends print it (`warning: …` on stderr in the CLI, a
/// `UserWarning` in Python, a note on the web page).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ScenarioWarning {
    /// The key whose value does nothing, as `section.key`.
    pub key: String,
    /// The whole warning in words, starting with the key and its value,
    /// saying why it does nothing and what would make it count.
    pub message: String,
}

impl std::fmt::Display for ScenarioWarning {
    /// The message (which names the key).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl Scenario {
    /// The settings of this scenario that are valid but do nothing, in the
    /// order of [`KEYS`]; empty for the paper's scenario. A key counts as
    /// set when its value differs from the default (a value equal to the
    /// default does the same as leaving it out). The cases:
    ///
    /// - `gait.offset_deg` ≠ 0 with `gait.applied_to = "links"`: γ is
    ///   added to every link angle, so the joint angles φ = Dθ, the
    ///   torques and the motion are those of γ = 0.
    /// - `gait.offset_deg` ≠ 0 with guidance on: the guidance's offset φ0
    ///   replaces γ.
    /// - `friction.ct` or `friction.cn` with `friction.model = "coulomb"`
    ///   (`friction.link_torque = false` is not warned about: it says what
    ///   the Coulomb model does anyway); `friction.mu_t`, `friction.mu_n`
    ///   or `friction.smoothing_velocity` with `friction.model =
    ///   "viscous"`: the model does not use them. (`friction.gravity` is
    ///   never warned about: with every model it is the g of the cost of
    ///   transport.)
    ///
    /// `controller.kp` and `kd` with `controller.kind = "external"` are not
    /// warned about: the built-in law does not use them, but a caller's law
    /// may read them from the scenario.
    /// - A `[guidance]` key that the chosen `guidance.kind` does not use
    ///   (every one but `kind` with `"none"`; `waypoints`, `lookahead` and
    ///   `stop_at_end` with `"heading"`; `heading_deg` with `"path"`).
    pub fn warnings(&self) -> Vec<ScenarioWarning> {
        let mut out = Vec::new();
        let default = Scenario::default();
        let mut unused = |key: &str, value: String, why: &str| {
            out.push(ScenarioWarning {
                key: key.to_string(),
                message: format!("{key} = {value} does nothing {why}"),
            });
        };
        let num = |v: f64| fmt_f64(v);

        let f = &self.friction;
        let df = &default.friction;
        if f.model == FrictionModel::Coulomb {
            let why = "with friction.model = \"coulomb\" (only \"viscous\" and \"viscous_coulomb\" use it)";
            if f.ct != df.ct {
                unused("friction.ct", num(f.ct), why);
            }
            if f.cn != df.cn {
                unused("friction.cn", num(f.cn), why);
            }
        }
        if f.model == FrictionModel::Viscous {
            let why = "with friction.model = \"viscous\" (only \"coulomb\" and \"viscous_coulomb\" use it)";
            for (key, v, d) in [
                ("friction.mu_t", f.mu_t, df.mu_t),
                ("friction.mu_n", f.mu_n, df.mu_n),
                (
                    "friction.smoothing_velocity",
                    f.smoothing_velocity,
                    df.smoothing_velocity,
                ),
            ] {
                if v != d {
                    unused(key, num(v), why);
                }
            }
        }

        let g = &self.gait;
        if g.offset_deg != 0.0 {
            if self.guidance.kind != GuidanceKind::None {
                unused(
                    "gait.offset_deg",
                    num(g.offset_deg),
                    "while guidance is on (guidance.kind is not \"none\"): the guidance's offset replaces it",
                );
            } else if g.applied_to == AppliedTo::Links {
                unused(
                    "gait.offset_deg",
                    num(g.offset_deg),
                    "with gait.applied_to = \"links\": the offset γ cancels in the link form, so the run is identical to gait.offset_deg = 0; set gait.applied_to = \"joints\" to steer with it",
                );
            }
        }

        let gd = &self.guidance;
        let dg = &default.guidance;
        let kind = gd.kind_name();
        let why = format!("with guidance.kind = \"{kind}\"");
        let none = gd.kind == GuidanceKind::None;
        let heading = gd.kind == GuidanceKind::Heading;
        let path = matches!(gd.kind, GuidanceKind::Path | GuidanceKind::IntegralPath);
        if (none || path) && gd.heading_deg != dg.heading_deg {
            unused("guidance.heading_deg", num(gd.heading_deg), &why);
        }
        if (none || heading) && gd.waypoints != dg.waypoints {
            unused("guidance.waypoints", format!("{:?}", gd.waypoints), &why);
        }
        if (none || heading) && gd.lookahead != dg.lookahead {
            if let Some(d) = gd.lookahead {
                unused("guidance.lookahead", num(d), &why);
            }
        }
        if none && gd.heading_gain != dg.heading_gain {
            unused("guidance.heading_gain", num(gd.heading_gain), &why);
        }
        if none && gd.max_offset_deg != dg.max_offset_deg {
            unused("guidance.max_offset_deg", num(gd.max_offset_deg), &why);
        }
        if (none || heading) && gd.stop_at_end != dg.stop_at_end {
            unused("guidance.stop_at_end", gd.stop_at_end.to_string(), &why);
        }
        if gd.kind != GuidanceKind::IntegralPath && gd.integral_gain != dg.integral_gain {
            unused("guidance.integral_gain", num(gd.integral_gain), &why);
        }
        let j = &self.joints;
        if j.max_angle_deg.is_none() {
            let why = "without joints.max_angle_deg (the joints have no stops)";
            if let Some(k) = j.stop_stiffness {
                unused("joints.stop_stiffness", num(k), why);
            }
            if let Some(c) = j.stop_damping {
                unused("joints.stop_damping", num(c), why);
            }
        }
        out.sort_by_key(|w| KEYS.iter().position(|k| *k == w.key));
        out
    }
}
