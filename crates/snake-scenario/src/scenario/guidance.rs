//! `[guidance]`: heading control and line-of-sight path following
//! (docs/model.md, "Heading control and path following").

use super::*;

use snake_core::guidance::{
    Guidance, GuidanceError, DEFAULT_HEADING_GAIN, DEFAULT_INTEGRAL_GAIN, DEFAULT_MAX_OFFSET_DEG,
};

/// Which guidance steers the snake.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GuidanceKind {
    /// No guidance: the offset is `gait.offset_deg`.
    #[default]
    None,
    /// Hold the heading `guidance.heading_deg`.
    Heading,
    /// Follow the polyline `guidance.waypoints` by LOS guidance.
    Path,
    /// `"path"` with integral LOS: the integral state y_int (gain
    /// `guidance.integral_gain`) removes a steady cross-track error.
    IntegralPath,
}

/// `[guidance]`: heading control and LOS path following (joint form only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceSection {
    /// `"none"` (default), `"heading"`, `"path"` or `"integral_path"`.
    pub kind: GuidanceKind,
    /// Heading reference θ̄_ref for `"heading"` (degrees), finite; 0.
    pub heading_deg: f64,
    /// The path for `"path"`: at least two points [x, y] (m), finite,
    /// consecutive ones distinct.
    #[serde(deserialize_with = "points")]
    pub waypoints: Vec<[f64; 2]>,
    /// Lookahead distance Δ (m), > 0; absent: the robot length 2nl.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<f64>,
    /// Heading gain k_θ (rad/rad), ≥ 0; 1.
    pub heading_gain: f64,
    /// Largest joint offset φ0_max (degrees), in (0, 90); 30.
    pub max_offset_deg: f64,
    /// End the run when the CM passes the end of the last segment
    /// (`"path"` only); false.
    pub stop_at_end: bool,
    /// ILOS integral gain σ (`"integral_path"` only), finite > 0; 0.2.
    #[serde(skip_serializing_if = "is_default_integral_gain")]
    pub integral_gain: f64,
}

fn is_default_integral_gain(v: &f64) -> bool {
    v.to_bits() == DEFAULT_INTEGRAL_GAIN.to_bits()
}

/// Reads `[[x, y], …]`, refusing a point that is not exactly two numbers
/// (a plain `[f64; 2]` would let a third coordinate pass unnoticed).
fn points<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let raw: Vec<Vec<f64>> = Vec::deserialize(d)?;
    raw.into_iter()
        .enumerate()
        .map(|(i, p)| match p[..] {
            [x, y] => Ok([x, y]),
            _ => Err(serde::de::Error::custom(format!(
                "waypoint {i} has {} coordinates: each waypoint is [x, y] (m)",
                p.len()
            ))),
        })
        .collect()
}

impl Default for GuidanceSection {
    fn default() -> Self {
        GuidanceSection {
            kind: GuidanceKind::None,
            heading_deg: 0.0,
            waypoints: Vec::new(),
            lookahead: None,
            heading_gain: DEFAULT_HEADING_GAIN,
            max_offset_deg: DEFAULT_MAX_OFFSET_DEG,
            stop_at_end: false,
            integral_gain: DEFAULT_INTEGRAL_GAIN,
        }
    }
}

impl GuidanceSection {
    /// Checks the section's keys, and that guidance (if on) has the joint
    /// form of the gait.
    pub(super) fn validate(
        &self,
        check: &Check,
        gait: &GaitSection,
        initial: &InitialSection,
        robot_length: f64,
    ) -> Result<(), ScenarioError> {
        check.finite("guidance.heading_deg", self.heading_deg)?;
        if let Some(d) = self.lookahead {
            check.positive("guidance.lookahead", d)?;
        }
        check.non_negative("guidance.heading_gain", self.heading_gain)?;
        check.positive("guidance.integral_gain", self.integral_gain)?;
        let m = self.max_offset_deg;
        if !(m.is_finite() && m > 0.0 && m < 90.0) {
            return Err(check.invalid(
                "guidance.max_offset_deg",
                fmt_f64(m),
                "must be a number > 0 and < 90 (degrees)".into(),
            ));
        }
        if self.kind == GuidanceKind::None {
            return Ok(());
        }
        if gait.applied_to == AppliedTo::Links {
            return Err(check.invalid(
                "guidance.kind",
                format!("\"{}\"", self.kind_name()),
                "guidance needs gait.applied_to = \"joints\": it steers through the joint offset γ, which cancels in the link form (\"links\")".into(),
            ));
        }
        let law = self.build(robot_length).map_err(|e| {
            let waypoints = || format!("{:?}", self.waypoints);
            match e {
                GuidanceError::TooFewWaypoints(n) => check.invalid(
                    "guidance.waypoints",
                    waypoints(),
                    format!("\"path\" needs at least two waypoints [[x, y], …], got {n}"),
                ),
                GuidanceError::NonFiniteWaypoint { index } => check.invalid(
                    "guidance.waypoints",
                    waypoints(),
                    format!("waypoint {index} has a non-finite coordinate: coordinates must be finite numbers (m)"),
                ),
                GuidanceError::RepeatedWaypoint { index } => check.invalid(
                    "guidance.waypoints",
                    waypoints(),
                    format!(
                        "waypoints {index} and {} are equal: consecutive waypoints must be distinct",
                        index + 1
                    ),
                ),
                // The ranges were checked above, with the section's units.
                GuidanceError::OutOfRange { name, value, rule } => {
                    let key = match name {
                        "heading" => "guidance.heading_deg".to_string(),
                        "max_offset" => "guidance.max_offset_deg".to_string(),
                        other => format!("guidance.{other}"),
                    };
                    check.invalid(&key, fmt_f64(value), rule.into())
                }
            }
        })?;
        self.check_start(check, law, initial)
    }

    /// With `stop_at_end`, a start at or past the end of the path would
    /// end the run where it begins (the end event's function starts at or
    /// above zero and never crosses): refused, naming the start and the
    /// end, before any simulating.
    fn check_start(
        &self,
        check: &Check,
        law: Option<Guidance>,
        initial: &InitialSection,
    ) -> Result<(), ScenarioError> {
        let Some(mut law) = law else { return Ok(()) };
        let (px, py) = (initial.px, initial.py);
        law.reset(px, py);
        if !law.stops_at(px, py) {
            return Ok(());
        }
        let beyond = law
            .active_segment()
            .map_or(0.0, |seg| seg.along_and_cross(px, py).0 - seg.length);
        let last = self.waypoints[self.waypoints.len() - 1];
        Err(check.invalid(
            "guidance.stop_at_end",
            "true".into(),
            format!(
                "the start (initial.px, initial.py) = ({}, {}) is already {} the end of the path ({} the last waypoint [{}, {}] along the last segment), so the run would end before it begins; start before the end (initial.px, initial.py), extend guidance.waypoints, or set guidance.stop_at_end = false",
                fmt_f64(px),
                fmt_f64(py),
                if beyond > 0.0 { "past" } else { "at" },
                if beyond > 0.0 {
                    format!("{beyond:.3} m beyond")
                } else {
                    "level with".to_string()
                },
                fmt_f64(last[0]),
                fmt_f64(last[1]),
            ),
        ))
    }

    pub(super) fn kind_name(&self) -> &'static str {
        match self.kind {
            GuidanceKind::None => "none",
            GuidanceKind::Heading => "heading",
            GuidanceKind::Path => "path",
            GuidanceKind::IntegralPath => "integral_path",
        }
    }

    /// The guidance law, or `None` for `"none"`; `robot_length` (2nl, m) is
    /// the default lookahead.
    pub(super) fn build(&self, robot_length: f64) -> Result<Option<Guidance>, GuidanceError> {
        let gain = self.heading_gain;
        let max_offset = self.max_offset_deg.to_radians();
        Ok(match self.kind {
            GuidanceKind::None => None,
            GuidanceKind::Heading => Some(Guidance::heading(
                wrap_degrees(self.heading_deg).to_radians(),
                gain,
                max_offset,
            )?),
            GuidanceKind::Path => Some(Guidance::path(
                &self.waypoints,
                self.lookahead.unwrap_or(robot_length),
                gain,
                max_offset,
                self.stop_at_end,
            )?),
            GuidanceKind::IntegralPath => Some(Guidance::integral_path(
                &self.waypoints,
                self.lookahead.unwrap_or(robot_length),
                gain,
                max_offset,
                self.stop_at_end,
                self.integral_gain,
            )?),
        })
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "kind" => "\"none\", \"heading\", \"path\" or \"integral_path\"",
            "heading_deg" => "a finite number",
            "waypoints" => {
                "at least two points [[x, y], …] of finite numbers, consecutive ones distinct"
            }
            "lookahead" => "a finite number > 0 (absent: the robot length 2nl)",
            "heading_gain" => "a finite number ≥ 0",
            "max_offset_deg" => "a number > 0 and < 90",
            "stop_at_end" => "true or false",
            "integral_gain" => "a finite number > 0 (\"integral_path\" only; 0.2)",
            _ => return None,
        })
    }
}
