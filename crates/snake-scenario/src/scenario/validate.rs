//! Validation: every key against its allowed range, in words.

use super::*;

/// The range checks of one validation, with the source in every error.
pub(super) struct Check<'a> {
    pub(super) source_name: &'a str,
}

impl Check<'_> {
    /// The error for `key` = `value`.
    pub(super) fn invalid(&self, key: &str, value: String, reason: String) -> ScenarioError {
        ScenarioError::Invalid {
            source_name: self.source_name.to_string(),
            key: key.to_string(),
            value,
            reason,
        }
    }

    /// `v` must be finite and > 0.
    pub(super) fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(key, fmt_f64(v), "must be a finite number > 0".into()))
        }
    }

    /// `v` must be finite and ≥ 0.
    pub(super) fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(key, fmt_f64(v), "must be a finite number ≥ 0".into()))
        }
    }

    /// `v` must be finite, ≥ 0 and at most `max` (`unit` in the message:
    /// "s/m", or "" for a coefficient).
    pub(super) fn at_most(
        &self,
        key: &str,
        v: f64,
        max: f64,
        unit: &str,
    ) -> Result<(), ScenarioError> {
        if v.is_finite() && (0.0..=max).contains(&v) {
            Ok(())
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" ({unit})")
            };
            Err(self.invalid(
                key,
                fmt_f64(v),
                format!("must be a number ≥ 0 and at most {max}{unit}"),
            ))
        }
    }

    /// `v` must be finite.
    pub(super) fn finite(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.invalid(key, fmt_f64(v), "must be a finite number".into()))
        }
    }
}

impl Scenario {
    /// Checks every value against its allowed range: each section's own
    /// keys (in its file), then the rules that join sections.
    pub fn validate(&self, source_name: &str) -> Result<(), ScenarioError> {
        let check = Check { source_name };
        let invalid = |key: &str, value: String, reason: String| check.invalid(key, value, reason);
        let positive = |key: &str, v: f64| check.positive(key, v);
        self.robot.validate(&check)?;
        self.friction.validate(&check)?;
        self.gait.validate(&check)?;
        self.controller.validate(&check)?;
        self.actuator.validate(&check)?;
        self.joints.validate(&check)?;
        self.initial.validate(&check)?;
        self.guidance
            .validate(&check, &self.gait, &self.initial, self.robot_length())?;
        self.validate_world(&check)?;
        let r = &self.robot;
        let s = &self.solver;
        if !(s.rtol.is_finite() && (MIN_RTOL..=1.0).contains(&s.rtol)) {
            return Err(invalid(
                "solver.rtol",
                fmt_f64(s.rtol),
                format!("must be a number from {MIN_RTOL:e} to 1"),
            ));
        }
        positive("solver.atol", s.atol)?;
        if s.dynamics == DynamicsName::Reduced && r.links > MAX_REDUCED_LINKS {
            return Err(invalid(
                "solver.dynamics",
                "\"reduced\"".into(),
                format!(
                    "the dense reduced form is limited to {MAX_REDUCED_LINKS} links (its n×n solve costs O(n³) per evaluation); robot.links = {} needs \"banded\" or \"auto\"",
                    r.links
                ),
            ));
        }
        if s.method != MethodName::Dopri5 && r.links > MAX_REDUCED_LINKS {
            return Err(invalid(
                "solver.method",
                format!("\"{:?}\"", s.method).to_lowercase(),
                format!(
                    "the stiff method is limited to {MAX_REDUCED_LINKS} links (its dense (2n+4)² Jacobian and LU take 2 × 8·(2n+4)² bytes, O(n³) work per step); robot.links = {} needs \"dopri5\"",
                    r.links
                ),
            ));
        }
        if let Some(h) = s.max_step {
            positive("solver.max_step", h)?;
            let needed = self.simulation.duration / h;
            if needed > s.max_steps as f64 {
                return Err(invalid(
                    "solver.max_step",
                    fmt_f64(h),
                    format!(
                        "needs at least {} steps over simulation.duration = {}, more than solver.max_steps = {}",
                        Count(needed),
                        fmt_f64(self.simulation.duration),
                        s.max_steps
                    ),
                ));
            }
        }
        if s.max_steps < 1 {
            return Err(invalid(
                "solver.max_steps",
                s.max_steps.to_string(),
                "must be an integer ≥ 1".into(),
            ));
        }
        if let Some(k) = self.metrics.periods {
            check_periods(k).map_err(|reason| invalid("metrics.periods", k.to_string(), reason))?;
        }
        let sim = &self.simulation;
        positive("simulation.duration", sim.duration)?;
        positive("simulation.output_interval", sim.output_interval)?;
        if sim.output_interval > sim.duration {
            return Err(invalid(
                "simulation.output_interval",
                fmt_f64(sim.output_interval),
                format!("must be ≤ simulation.duration = {}", fmt_f64(sim.duration)),
            ));
        }
        if let Err(OutputTimesError::TooMany(samples)) =
            OutputTimes::new(sim.duration, sim.output_interval)
        {
            // Too many even to count (beyond 2⁵³ the grid's times cannot
            // be told apart).
            return Err(invalid(
                "simulation.output_interval",
                fmt_f64(sim.output_interval),
                format!(
                    "gives about {} samples over simulation.duration = {}, too many to count; raise simulation.output_interval to at least {}",
                    Count(samples),
                    fmt_f64(sim.duration),
                    fmt_f64(interval_for(sim.duration, MAX_GRID_SAMPLES as f64))
                ),
            ));
        }
        Ok(())
    }
}

/// The smallest round output interval (two significant digits, rounded
/// up) at which a run of `duration` has at most `samples` samples
/// (⌊T/Δt⌋ + 2, the most [`OutputTimes`] gives).
fn interval_for(duration: f64, samples: f64) -> f64 {
    let exact = duration / (samples - 2.0).max(1.0);
    let scale = 10f64.powf(exact.log10().floor() - 1.0);
    let mut dt = (exact / scale).ceil() * scale;
    // Rounding may leave it a hair short; step up until it fits.
    while (duration / dt).floor() + 2.0 > samples {
        dt += scale;
    }
    dt.min(duration)
}

impl Scenario {
    /// Checks that the trajectory this scenario writes (a CSV of every
    /// column, or in-memory arrays) is within the limits: at most
    /// [`MAX_SAMPLES`] samples and [`MAX_OUTPUT_VALUES`] values (samples ×
    /// columns). Only what is written is limited: a run that keeps only
    /// its summary (a sweep without `--keep`) need not call it. The error
    /// names the output interval that would fit.
    pub fn check_output_size(&self, source_name: &str) -> Result<(), ScenarioError> {
        let mut columns = column_count_with(self.robot.links as usize, self.guidance_columns());
        if self.has_contacts() {
            columns += self.robot.links as usize; // contact_fn_*
        }
        if self.joints.max_angle_deg.is_some() {
            columns += self.robot.links.saturating_sub(1) as usize; // stop_torque_*
        }
        self.check_output_size_with(columns, source_name)
    }

    /// [`Scenario::check_output_size`] for a trajectory of `columns`
    /// columns per sample (a selection of the CSV's columns).
    pub fn check_output_size_with(
        &self,
        columns: usize,
        source_name: &str,
    ) -> Result<(), ScenarioError> {
        let check = Check { source_name };
        let sim = &self.simulation;
        let samples = self.output_times().len() as f64;
        // The most samples both limits allow: what the suggestion must meet.
        let most = (MAX_SAMPLES as f64).min((MAX_OUTPUT_VALUES / columns.max(1) as u64) as f64);
        let raise = |most_samples: f64| {
            format!(
                "; raise simulation.output_interval to at least {} (or shorten simulation.duration)",
                fmt_f64(interval_for(sim.duration, most_samples))
            )
        };
        if samples > MAX_SAMPLES as f64 {
            return Err(check.invalid(
                "simulation.output_interval",
                fmt_f64(sim.output_interval),
                format!(
                    "gives {} samples over simulation.duration = {}; at most {MAX_SAMPLES} can be written{}",
                    Count(samples),
                    fmt_f64(sim.duration),
                    raise(most)
                ),
            ));
        }
        let values = samples * columns.max(1) as f64;
        if values > MAX_OUTPUT_VALUES as f64 {
            return Err(check.invalid(
                "simulation.output_interval",
                fmt_f64(sim.output_interval),
                format!(
                    "gives {} output values ({} samples × {columns} columns for {} links); at most {MAX_OUTPUT_VALUES} can be written{}",
                    Count(values),
                    Count(samples),
                    self.robot.links,
                    raise(most)
                ),
            ));
        }
        Ok(())
    }
}

/// What each key accepts, in words (as in the README's table).
pub fn allowed_values(key: &str) -> Option<&'static str> {
    if let Some(allowed) = world::allowed(key) {
        return Some(allowed);
    }
    let (section, field) = key.split_once('.')?;
    Some(match section {
        "robot" => RobotSection::allowed(field)?,
        "friction" => FrictionSection::allowed(field)?,
        "gait" => GaitSection::allowed(field)?,
        "controller" => ControllerSection::allowed(field)?,
        "initial" => InitialSection::allowed(field)?,
        "guidance" => GuidanceSection::allowed(field)?,
        "actuator" => ActuatorSection::allowed(field)?,
        "joints" => JointsSection::allowed(field)?,
        _ => match key {
            "solver.rtol" => "a number from 2.2e-14 to 1",
            "solver.atol" | "solver.max_step" => "a finite number > 0",
            "solver.max_steps" => "an integer ≥ 1",
            "solver.step_controller" => "\"pi\" or \"integral\"",
            "solver.dynamics" => "\"auto\", \"reduced\" or \"banded\"",
            "solver.method" => "\"dopri5\", \"stiff\" (or \"rodas5p\") or \"auto\"",
            "simulation.duration" => "a finite number > 0",
            "simulation.output_interval" => "a finite number > 0, at most simulation.duration",
            "metrics.periods" => "an integer from 1 to 1000000",
            _ => return None,
        },
    })
}
