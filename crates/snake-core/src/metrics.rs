//! Steady-state metrics of a run, one definition for every front end.
//!
//! The averages are integrals over a window [t_a, t_b] of whole gait
//! periods ending at the end of the run, computed step by step from the
//! integrator's continuous extension with three-point Gauss–Legendre
//! quadrature, so they do not depend on the output interval.

use crate::actuator::RunExtremes;
use crate::display::Compact;
use crate::dynamics::SnakeModel;
use crate::integrate::SolverError;

/// Standard gravity g (m/s²), the default of `friction.gravity`, used by
/// the cost of transport when the scenario gives no other.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// The averaging window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsWindow {
    /// Start t_a (s).
    pub start: f64,
    /// End t_b (s).
    pub end: f64,
    /// Whole gait periods in the window; 0 when the window is not made of
    /// periods (see [`MetricsWindow::last_periods`]).
    pub periods: u32,
}

impl MetricsWindow {
    /// The last `periods` whole gait periods of a run of `duration` seconds
    /// starting at `start_time`, or by default (`None`) the whole periods
    /// that fit in its last third, at least one if one fits in the run.
    /// When no whole period fits (or the gait is static, period = ∞), the
    /// window is the last third of the run and `periods` is 0. A requested
    /// count larger than fits is reduced to what fits.
    pub fn last_periods(start_time: f64, duration: f64, period: f64, periods: Option<u32>) -> Self {
        let end = start_time + duration;
        let fit = if period.is_finite() && period > 0.0 {
            (duration / period * (1.0 + 1e-12))
                .floor()
                .min(u32::MAX as f64) as u32
        } else {
            0
        };
        let k = match periods {
            Some(k) => k.min(fit),
            None => {
                let in_last_third = (duration / 3.0 / period * (1.0 + 1e-12)).floor();
                let in_last_third = if in_last_third.is_finite() {
                    in_last_third as u32
                } else {
                    0
                };
                in_last_third.max(fit.min(1))
            }
        };
        if k == 0 {
            MetricsWindow {
                start: end - duration / 3.0,
                end,
                periods: 0,
            }
        } else {
            MetricsWindow {
                start: (end - k as f64 * period).max(start_time),
                end,
                periods: k,
            }
        }
    }
}

/// Why a metrics window cannot be used for a run.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MetricsWindowError {
    /// More whole gait periods were asked for than fit in the run.
    #[error("metrics.periods = {requested}: only {fit} whole gait period(s) of {} s fit in the run of {} s", Compact(*.period), Compact(*.duration))]
    TooManyPeriods {
        /// Periods asked for.
        requested: u32,
        /// Whole periods that fit.
        fit: u32,
        /// Gait period 2π/ω (s).
        period: f64,
        /// Length of the run (s).
        duration: f64,
    },
    /// The window does not lie inside the span the run covers.
    #[error("metrics window [{}, {}] s is not inside the run's span [{}, {}] s", Compact(*.start), Compact(*.end), Compact(*.run_start), Compact(*.run_end))]
    OutsideRun {
        /// Window start (s).
        start: f64,
        /// Window end (s).
        end: f64,
        /// Time the run starts at (s).
        run_start: f64,
        /// Time the run ends at (s).
        run_end: f64,
    },
}

impl MetricsWindow {
    /// Like [`last_periods`](Self::last_periods), but a requested count
    /// larger than fits in the run is an error naming how many fit (instead
    /// of being reduced, which would let the start-up transient into the
    /// average).
    pub fn try_last_periods(
        start_time: f64,
        duration: f64,
        period: f64,
        periods: Option<u32>,
    ) -> Result<Self, MetricsWindowError> {
        let window = Self::last_periods(start_time, duration, period, periods);
        match periods {
            Some(k) if k > window.periods => Err(MetricsWindowError::TooManyPeriods {
                requested: k,
                fit: window.periods,
                period,
                duration,
            }),
            _ => Ok(window),
        }
    }

    /// Checks that the window lies inside the run's span
    /// [`run_start`, `run_end`] (to rounding) and is not empty.
    pub fn check_inside(&self, run_start: f64, run_end: f64) -> Result<(), MetricsWindowError> {
        let slack = 1e-9 * run_start.abs().max(run_end.abs()).max(1.0);
        let inside = self.start.is_finite()
            && self.end.is_finite()
            && self.end > self.start
            && self.start >= run_start - slack
            && self.end <= run_end + slack;
        if inside {
            Ok(())
        } else {
            Err(MetricsWindowError::OutsideRun {
                start: self.start,
                end: self.end,
                run_start,
                run_end,
            })
        }
    }
}

/// Metrics of one run.
///
/// * `mean_forward_velocity` = (1/(t_b − t_a)) ∫ v_t dt over the window (m/s);
/// * `rms_tracking_error[i]` = √((1/(t_b − t_a)) ∫ (φ_i,ref − φ_i)² dt) (rad),
///   φ_ref with the guidance's offset φ0 when guidance is on;
/// * with path following, `cross_track_error_rms` = √((1/(t_b − t_a)) ∫ e² dt)
///   and `cross_track_error_final` = e(T) (m);
/// * `distance` = |p(T) − p(0)|, `displacement_x` = px(T) − px(0) (m);
/// * `final_heading` = θ̄(T) (rad);
/// * `max_abs_py` = max |py| over the run's steps (m);
/// * the energy metrics over the window, with joint power P_i = u_i φ̇_i:
///   `mean_power` = (1/(t_b − t_a)) ∫ Σ P_i dt (W),
///   `mean_absolute_power` = (1/(t_b − t_a)) ∫ Σ |P_i| dt (W),
///   `energy` = ∫ Σ |P_i| dt (J),
///   `cost_of_transport` = energy / (n m g |p(t_b) − p(t_a)|) (none when
///   the CM did not move over the window),
///   `rms_torque` = √((1/(t_b − t_a)) ∫ (1/(n−1)) Σ u_i² dt) (N·m),
///   `peak_torque` = max of max_i |u_i| over the window's step ends and
///   quadrature points (N·m).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The window averaged over.
    pub window: MetricsWindow,
    /// Mean forward velocity over the window (m/s).
    pub mean_forward_velocity: f64,
    /// RMS joint tracking error per joint over the window (rad).
    pub rms_tracking_error: Vec<f64>,
    /// Straight-line distance of the CM from start to end (m).
    pub distance: f64,
    /// CM displacement along x from start to end (m).
    pub displacement_x: f64,
    /// Heading at the end (rad).
    pub final_heading: f64,
    /// Largest |py| at any step end (m).
    pub max_abs_py: f64,
    /// Mean net mechanical power of the joints over the window (W).
    pub mean_power: f64,
    /// Mean of Σ|u_i φ̇_i| over the window (W).
    pub mean_absolute_power: f64,
    /// ∫ Σ|u_i φ̇_i| dt over the window (J).
    pub energy: f64,
    /// energy / (n m g · distance over the window) (dimensionless); `None`
    /// when the CM did not move over the window (never inf or NaN).
    pub cost_of_transport: Option<f64>,
    /// RMS joint torque over the window and the joints (N·m).
    pub rms_torque: f64,
    /// Largest |u_i| over the window (N·m).
    pub peak_torque: f64,
    /// RMS of the cross-track error e over the window (m), with path
    /// following (`guidance.kind = "path"`); `None` otherwise.
    pub cross_track_error_rms: Option<f64>,
    /// The cross-track error e at the end of the run (m), with path
    /// following; `None` otherwise.
    pub cross_track_error_final: Option<f64>,
    /// Largest |u_i| over the whole run, start-up included (N·m): what
    /// the motors must deliver (see [`RunExtremes`]).
    pub peak_torque_run: f64,
    /// Largest joint power |u_i φ̇_i| over the whole run (W).
    pub peak_power_run: f64,
    /// Largest |φ_i| over the whole run (rad).
    pub max_joint_angle_run: f64,
    /// Time of the whole run during which at least one torque was limited
    /// (by `controller.max_torque` or `[actuator]`) (s).
    pub time_at_torque_limit: f64,
    /// Energy the joint stops took over the window, −∫ Σ τ_s,i φ̇_i dt (J):
    /// their dissipation plus the change of their elastic energy; 0
    /// without joint limits. Joint work = ΔKE + ground losses + this.
    pub stop_loss: f64,
}

impl Metrics {
    /// The largest of the per-joint RMS tracking errors (rad).
    pub fn rms_tracking_error_max(&self) -> f64 {
        self.rms_tracking_error.iter().fold(0.0, |a, &e| a.max(e))
    }
}

/// Accumulates the window integrals of [`Metrics`] step by step from the
/// integrator's continuous extension (three-point Gauss–Legendre per step
/// inside the window). One definition for every run path. Allocates only
/// in [`MetricsAccumulator::new`].
#[derive(Debug, Clone)]
pub(crate) struct MetricsAccumulator {
    window: MetricsWindow,
    vt: f64,
    tracking: Vec<f64>,
    power: f64,
    abs_power: f64,
    torque_sq: f64,
    peak_torque: f64,
    /// CM at the window start, once the run has passed it.
    start_position: Option<(f64, f64)>,
    /// ∫ e² dt over the window, with path following.
    cross_track_sq: Option<f64>,
    phi_ref: Vec<f64>,
    torques: Vec<f64>,
    /// Whole-run extremes (every step, not only the window's).
    run: RunExtremes,
    /// −∫ Σ τ_s φ̇ dt over the window, with joint stops.
    stop_loss: f64,
    /// φ and φ̇ of one point, for the whole-run extremes.
    phi: Vec<f64>,
    phi_rate: Vec<f64>,
}

impl MetricsAccumulator {
    pub(crate) fn new(window: MetricsWindow, links: usize) -> Self {
        let joints = links - 1;
        MetricsAccumulator {
            window,
            vt: 0.0,
            tracking: vec![0.0; joints],
            power: 0.0,
            abs_power: 0.0,
            torque_sq: 0.0,
            peak_torque: 0.0,
            start_position: None,
            cross_track_sq: None,
            phi_ref: vec![0.0; joints],
            torques: vec![0.0; joints],
            run: RunExtremes::default(),
            stop_loss: 0.0,
            phi: vec![0.0; joints],
            phi_rate: vec![0.0; joints],
        }
    }

    /// Takes the point (t, state) into the whole-run extremes; returns
    /// whether a torque limit binds there.
    fn run_point(
        &mut self,
        model: &mut SnakeModel,
        t: f64,
        state: &[f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
    ) -> bool {
        prepare(model, t, state);
        model.joint_torques(t, state, &mut self.torques);
        self.take_run_point(model, state)
    }

    /// Takes the torques just computed at `state` (in `self.torques`)
    /// into the whole-run extremes; returns whether a limit binds there.
    fn take_run_point(&mut self, model: &SnakeModel, state: &[f64]) -> bool {
        let layout = model.layout();
        let theta = &state[layout.theta()];
        let rate = &state[layout.theta_rate()];
        for (((p, w), th), r) in self
            .phi
            .iter_mut()
            .zip(&mut self.phi_rate)
            .zip(theta.windows(2))
            .zip(rate.windows(2))
        {
            *p = th[0] - th[1];
            *w = r[0] - r[1];
        }
        self.run.add_point(&self.torques, &self.phi, &self.phi_rate);
        model.last_limited_joints() > 0
    }

    /// Called once at the run's start with the initial state.
    /// `prepare(model, t, state)` runs before every evaluation of the
    /// model's torques (it sets the torques of an outside law).
    pub(crate) fn start(
        &mut self,
        model: &mut SnakeModel,
        t: f64,
        state: &[f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
    ) {
        self.run_point(model, t, state, prepare);
        if t >= self.window.start {
            let layout = model.layout();
            self.start_position = Some((state[layout.px()], state[layout.py()]));
            prepare(model, t, state);
            self.peak_at(model, t, state);
        }
    }

    /// Adds the accepted step [`t0`, `t1`]; `dense(t, out)` writes the
    /// continuous extension at t ∈ [t0, t1]; `scratch` is state-sized.
    pub(crate) fn add_step(
        &mut self,
        model: &mut SnakeModel,
        t0: f64,
        t1: f64,
        mut dense: impl FnMut(f64, &mut [f64]) -> Result<(), SolverError>,
        scratch: &mut [f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
    ) -> Result<(), SolverError> {
        let w = self.window;
        let layout = model.layout();
        // The whole run: extremes at the step's quadrature points and end,
        // and the time at a torque limit by quadrature of its indicator
        // (for a step inside the window, from the window's own points).
        let inside = t0 >= w.start && t1 <= w.end;
        if t1 > t0 && !inside {
            let mut limited = 0.0;
            for (node, weight) in GAUSS3 {
                let t = t0 + node * (t1 - t0);
                dense(t, scratch)?;
                if self.run_point(model, t, scratch, prepare) {
                    limited += weight;
                }
            }
            self.run.time_at_torque_limit += limited * (t1 - t0);
            dense(t1, scratch)?;
            self.run_point(model, t1, scratch, prepare);
        }
        if self.start_position.is_none() && t0 <= w.start && w.start <= t1 {
            dense(w.start, scratch)?;
            self.start_position = Some((scratch[layout.px()], scratch[layout.py()]));
        }
        let a = t0.max(w.start);
        let b = t1.min(w.end);
        if b <= a {
            return Ok(());
        }
        let joints = self.tracking.len();
        for (node, weight) in GAUSS3 {
            let t = a + node * (b - a);
            let wt = weight * (b - a);
            dense(t, scratch)?;
            self.vt += wt * model.forward_velocity(scratch);
            prepare(model, t, scratch);
            if model.guidance_segment().is_some() {
                let e = model
                    .guidance_output(scratch)
                    .map_or(0.0, |g| g.cross_track_error);
                *self.cross_track_sq.get_or_insert(0.0) += wt * e * e;
            }
            // The torques and the references they were computed from, from
            // one evaluation of the gait.
            model.joint_torques_and_references(t, scratch, &mut self.torques, &mut self.phi_ref);
            if inside && self.take_run_point(model, scratch) {
                self.run.time_at_torque_limit += wt;
            }
            let theta = &scratch[layout.theta()];
            let rate = &scratch[layout.theta_rate()];
            if model.joint_stops().is_some() {
                let stop_power: f64 = model
                    .last_stop_torques()
                    .iter()
                    .zip(rate.windows(2))
                    .map(|(tau, r)| tau * (r[0] - r[1]))
                    .sum();
                self.stop_loss -= wt * stop_power;
            }
            let (mut p, mut abs_p, mut u2, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
            for ((((tracking, phi_ref), &u), theta), rate) in self
                .tracking
                .iter_mut()
                .zip(&self.phi_ref)
                .zip(&self.torques)
                .zip(theta.windows(2))
                .zip(rate.windows(2))
            {
                let e = phi_ref - (theta[0] - theta[1]);
                *tracking += wt * e * e;
                let pi = u * (rate[0] - rate[1]);
                p += pi;
                abs_p += pi.abs();
                u2 += u * u;
                peak = peak.max(u.abs());
            }
            self.power += wt * p;
            self.abs_power += wt * abs_p;
            self.torque_sq += wt * u2 / joints as f64;
            self.peak_torque = self.peak_torque.max(peak);
        }
        // The step's end inside the window (step ends are where the
        // discrete state may change, e.g. after an event).
        if t1 <= w.end {
            dense(t1, scratch)?;
            prepare(model, t1, scratch);
            self.peak_at(model, t1, scratch);
            if inside {
                self.take_run_point(model, scratch);
            }
        }
        Ok(())
    }

    /// Whether a run that ended at `t_end` (s) covered part of the window;
    /// if it ended inside the window, the window is shortened to end there
    /// (the averages divide by what was covered).
    pub(crate) fn covered_until(&mut self, t_end: f64) -> bool {
        if t_end <= self.window.start {
            return false;
        }
        if t_end < self.window.end {
            self.window.end = t_end;
            self.window.periods = 0;
        }
        true
    }

    fn peak_at(&mut self, model: &mut SnakeModel, t: f64, state: &[f64]) {
        model.joint_torques(t, state, &mut self.torques);
        for &u in &self.torques {
            self.peak_torque = self.peak_torque.max(u.abs());
        }
    }

    /// The metrics, given the run's start and end positions, its final
    /// state, the largest |py| and the gravity g used for the cost of
    /// transport (m/s²).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn finish(
        &self,
        model: &SnakeModel,
        start: (f64, f64),
        final_state: &[f64],
        max_abs_py: f64,
        gravity: f64,
    ) -> Metrics {
        let w = self.window;
        let span = w.end - w.start;
        let layout = model.layout();
        let end = (final_state[layout.px()], final_state[layout.py()]);
        let (dx, dy) = (end.0 - start.0, end.1 - start.1);
        let p = model.robot().params();
        let window_start = self.start_position.unwrap_or(start);
        let moved = (end.0 - window_start.0).hypot(end.1 - window_start.1);
        let weight = p.links as f64 * p.mass * gravity;
        let cost_of_transport = Some(self.abs_power / (weight * moved)).filter(|c| c.is_finite());
        Metrics {
            window: w,
            mean_forward_velocity: self.vt / span,
            rms_tracking_error: self.tracking.iter().map(|v| (v / span).sqrt()).collect(),
            distance: dx.hypot(dy),
            displacement_x: dx,
            final_heading: model.heading(final_state),
            max_abs_py,
            mean_power: self.power / span,
            mean_absolute_power: self.abs_power / span,
            energy: self.abs_power,
            cost_of_transport,
            rms_torque: (self.torque_sq / span).sqrt(),
            peak_torque: self.peak_torque,
            cross_track_error_rms: self.cross_track_sq.map(|v| (v / span).sqrt()),
            cross_track_error_final: model
                .guidance_segment()
                .and_then(|_| model.guidance_output(final_state))
                .map(|g| g.cross_track_error),
            peak_torque_run: self.run.peak_torque,
            peak_power_run: self.run.peak_power,
            max_joint_angle_run: self.run.max_joint_angle,
            time_at_torque_limit: self.run.time_at_torque_limit,
            stop_loss: self.stop_loss,
        }
    }
}

/// Gauss–Legendre nodes on [0, 1] and weights (summing to 1).
pub(crate) const GAUSS3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];
