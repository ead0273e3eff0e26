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
///   `cost_of_transport` = energy / (n m g |p(t_b) − p(t_a)|), with the CM
///   p at the window's own two ends and g the simulation's gravity (none
///   when the CM did not move over the window),
///   `rms_torque` = √((1/(t_b − t_a)) ∫ (1/(n−1)) Σ u_i² dt) (N·m),
///   `peak_torque` = max of max_i |u_i| over the window's step ends and
///   quadrature points (N·m).
///
/// T is the time the run actually ended, p(0) the CM where it began.
/// A run that ended before its scheduled window did (an event with
/// [`EventAction::Stop`](crate::integrate::EventAction), e.g. the end of a
/// course with `guidance.stop_at_end`) is averaged by the rule of
/// [`EarlyEnd`], which `early_end` reports.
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
    /// energy / (n m g · |p(t_b) − p(t_a)|) (dimensionless); `None` when
    /// the CM did not move over the window (never inf or NaN).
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
    /// Set when the run ended before the end of its scheduled window: the
    /// scheduled window, the end and how `window` was chosen instead.
    pub early_end: Option<EarlyEnd>,
    /// Obstacles, walls, slope: `contact_impulse`,
    /// `contact_time_fraction` (over the same window as the other metrics),
    /// `max_penetration` (whole run), `work_against_gravity`
    /// ([`crate::world::WorldMetrics`]); `None` without a world.
    pub world: Option<crate::world::WorldMetrics>,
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

/// How the metrics of a run that ended early (at an event that stops it)
/// are averaged, the one rule of every front end.
///
/// The scheduled window is the last K whole gait periods before the
/// scheduled end t_E (see [`MetricsWindow::last_periods`]). The run keeps
/// the integrals of every whole period of the grid t_E − jT (j = 0, 1, …)
/// it passes (a run whose model has event functions, the only kind that
/// can end early), so that when it ends at t_s < t_E:
///
/// * the window is the last K' = min(K, whole periods passed) whole
///   periods of that grid before t_s (`window.periods` = K' ≤ K: cases of a
///   sweep that end at different times are still averaged over the same
///   number of periods when they can be; up to one period before t_s is
///   not in it);
/// * if no whole period of the grid fits before t_s (the run is shorter
///   than one period, or K = 0 for a gait with no period), the window is
///   the whole run [t_0, t_s] with `window.periods` = 0, or, with K = 0,
///   the part of the scheduled window the run covered if it reached it;
///   [`shorter_than_one_period`](Self::shorter_than_one_period) says so.
///
/// A run that ends where it starts has no window and no metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarlyEnd {
    /// The window the run was scheduled to average over.
    pub scheduled: MetricsWindow,
    /// The time the run ended (s).
    pub ended_at: f64,
}

impl EarlyEnd {
    /// Whether the window holds no whole gait period (see the rule above).
    pub fn shorter_than_one_period(&self, window: &MetricsWindow) -> bool {
        window.periods == 0
    }

    /// The rule's outcome in words, for a summary (times to the
    /// millisecond): e.g. "the run ended at t = 84.728 s, before the end of
    /// its scheduled metrics window [101.829, 150] s: averaged over the
    /// last 23 whole gait period(s) before the end, [34.808, 82.979] s".
    pub fn describe(&self, window: &MetricsWindow) -> String {
        let s = self.scheduled;
        let how = if window.periods > 0 {
            format!(
                "averaged over the last {} whole gait period(s) before the end, [{}, {}] s{}",
                window.periods,
                Ms(window.start),
                Ms(window.end),
                if window.periods < s.periods {
                    format!(" (fewer than the {} scheduled: no more fit)", s.periods)
                } else {
                    String::new()
                }
            )
        } else {
            format!(
                "no whole gait period fits: averaged over [{}, {}] s",
                Ms(window.start),
                Ms(window.end)
            )
        };
        format!(
            "the run ended at t = {} s, before the end of its scheduled metrics window [{}, {}] s: {how}",
            Ms(self.ended_at),
            Ms(s.start),
            Ms(s.end)
        )
    }
}

/// A time in seconds to the millisecond, trailing zeros dropped.
struct Ms(f64);

impl std::fmt::Display for Ms {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text = format!("{:.3}", self.0);
        let text = text.trim_end_matches('0').trim_end_matches('.');
        f.write_str(text)
    }
}

impl Metrics {
    /// The largest of the per-joint RMS tracking errors (rad).
    pub fn rms_tracking_error_max(&self) -> f64 {
        self.rms_tracking_error.iter().fold(0.0, |a, &e| a.max(e))
    }
}

/// The integrals of one stretch of time (the window, one gait period, the
/// whole run): ∫ v_t, ∫ e_i², ∫ Σ P_i, ∫ Σ |P_i|, ∫ mean u², max |u|,
/// ∫ e_ct². Every metric is a field here, added point by point in
/// [`Integrals::add_point`]: a new window metric is one field and one
/// line there (and its formula in [`MetricsAccumulator::metrics`]).
#[derive(Debug, Clone, PartialEq)]
struct Integrals {
    vt: f64,
    tracking: Vec<f64>,
    power: f64,
    abs_power: f64,
    torque_sq: f64,
    peak_torque: f64,
    cross_track_sq: Option<f64>,
    /// ∫ Σ f_n dt (N·s), with a world.
    contact_impulse: f64,
    /// Time with at least one contact (s), with a world.
    contact_time: f64,
    /// −∫ Σ τ_s φ̇ dt (J), with joint stops.
    stop_loss: f64,
}

/// The integrands at one quadrature point.
#[derive(Debug, Clone)]
struct Point {
    forward_velocity: f64,
    /// φ_ref,i − φ_i (rad).
    errors: Vec<f64>,
    power: f64,
    abs_power: f64,
    torque_sq: f64,
    peak: f64,
    cross_track: Option<f64>,
    /// Σ f_n over every contact (N), with a world.
    contact_force: f64,
    /// Whether anything touches.
    touching: bool,
    /// Σ τ_s,i φ̇_i (W), with joint stops.
    stop_power: f64,
}

impl Integrals {
    fn new(joints: usize) -> Self {
        Integrals {
            vt: 0.0,
            tracking: vec![0.0; joints],
            power: 0.0,
            abs_power: 0.0,
            torque_sq: 0.0,
            peak_torque: 0.0,
            cross_track_sq: None,
            contact_impulse: 0.0,
            contact_time: 0.0,
            stop_loss: 0.0,
        }
    }

    fn clear(&mut self) {
        self.vt = 0.0;
        self.tracking.fill(0.0);
        self.power = 0.0;
        self.abs_power = 0.0;
        self.torque_sq = 0.0;
        self.peak_torque = 0.0;
        self.cross_track_sq = None;
        self.contact_impulse = 0.0;
        self.contact_time = 0.0;
        self.stop_loss = 0.0;
    }

    /// Adds the point's integrands with quadrature weight `wt` (s).
    fn add_point(&mut self, wt: f64, p: &Point) {
        self.vt += wt * p.forward_velocity;
        if let Some(e) = p.cross_track {
            *self.cross_track_sq.get_or_insert(0.0) += wt * e * e;
        }
        for (tracking, e) in self.tracking.iter_mut().zip(&p.errors) {
            *tracking += wt * e * e;
        }
        self.power += wt * p.power;
        self.abs_power += wt * p.abs_power;
        self.torque_sq += wt * p.torque_sq / p.errors.len() as f64;
        self.peak_torque = self.peak_torque.max(p.peak);
        self.contact_impulse += wt * p.contact_force;
        if p.touching {
            self.contact_time += wt;
        }
        self.stop_loss -= wt * p.stop_power;
    }

    /// Becomes a copy of `other` (of the same joints), without allocating.
    fn copy_from(&mut self, other: &Integrals) {
        self.vt = other.vt;
        self.tracking.copy_from_slice(&other.tracking);
        self.power = other.power;
        self.abs_power = other.abs_power;
        self.torque_sq = other.torque_sq;
        self.peak_torque = other.peak_torque;
        self.cross_track_sq = other.cross_track_sq;
        self.contact_impulse = other.contact_impulse;
        self.contact_time = other.contact_time;
        self.stop_loss = other.stop_loss;
    }

    /// Adds another stretch's integrals (a later, adjacent one).
    fn add(&mut self, other: &Integrals) {
        self.vt += other.vt;
        for (a, b) in self.tracking.iter_mut().zip(&other.tracking) {
            *a += b;
        }
        self.power += other.power;
        self.abs_power += other.abs_power;
        self.torque_sq += other.torque_sq;
        self.peak_torque = self.peak_torque.max(other.peak_torque);
        if let Some(c) = other.cross_track_sq {
            *self.cross_track_sq.get_or_insert(0.0) += c;
        }
        self.contact_impulse += other.contact_impulse;
        self.contact_time += other.contact_time;
        self.stop_loss += other.stop_loss;
    }
}

/// One whole gait period of the grid t_E − jT passed by a run that may end
/// early, with its CM at both ends.
#[derive(Debug, Clone)]
struct Period {
    integrals: Integrals,
    start: f64,
    end: f64,
    start_position: (f64, f64),
    end_position: (f64, f64),
}

/// What a run that may end early keeps (see [`EarlyEnd`]).
#[derive(Debug, Clone)]
struct History {
    /// Time and CM the run started at.
    t_start: f64,
    start_position: (f64, f64),
    /// Everything since the start.
    total: Integrals,
    /// The current, unfinished period.
    current: Integrals,
    /// The gait period T (s); the grid is `window.end − j T`.
    period: f64,
    /// j of the next grid boundary (counting down to 0 at the scheduled
    /// end); `None` when the gait has no period (K = 0) or past the end.
    next: Option<u32>,
    /// The last grid boundary passed and the CM there.
    last_boundary: Option<(f64, (f64, f64))>,
    /// The last K whole periods, a ring of K slots allocated up front:
    /// `periods[(first + i) % K]` for i < `count`.
    periods: Vec<Period>,
    first: usize,
    count: usize,
}

impl History {
    fn boundary(&self, window: &MetricsWindow, j: u32) -> f64 {
        if j == window.periods {
            // Bit for bit the window's start.
            window.start
        } else {
            window.end - j as f64 * self.period
        }
    }

    /// The next grid boundary (s), if any.
    fn next_boundary(&self, window: &MetricsWindow) -> Option<f64> {
        self.next.map(|j| self.boundary(window, j))
    }

    /// Closes the current period at the boundary `t` with the CM at
    /// `position`.
    fn pass_boundary(&mut self, t: f64, position: (f64, f64)) {
        let capacity = self.periods.len();
        if let (Some((start, start_position)), true) = (self.last_boundary, capacity > 0) {
            // The oldest slot when the ring is full, else the next free one;
            // copied into, so nothing is allocated.
            let index = if self.count < capacity {
                self.count += 1;
                (self.first + self.count - 1) % capacity
            } else {
                let i = self.first;
                self.first = (self.first + 1) % capacity;
                i
            };
            let slot = &mut self.periods[index];
            slot.integrals.copy_from(&self.current);
            slot.start = start;
            slot.end = t;
            slot.start_position = start_position;
            slot.end_position = position;
        }
        self.current.clear();
        self.last_boundary = Some((t, position));
        self.next = match self.next {
            Some(0) | None => None,
            Some(j) => Some(j - 1),
        };
    }
}

/// Accumulates the window integrals of [`Metrics`] step by step from the
/// integrator's continuous extension (three-point Gauss–Legendre per step
/// inside the window, each step cut at the window's ends and, for a run
/// that may end early, at the gait-period grid of [`EarlyEnd`]). The one
/// definition of every metric and window, for every run path. Allocates
/// only in [`MetricsAccumulator::new`].
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    window: MetricsWindow,
    in_window: Integrals,
    /// CM at the window's start and end, once the run has passed them.
    start_position: Option<(f64, f64)>,
    end_position: Option<(f64, f64)>,
    history: Option<History>,
    point: Point,
    phi_ref: Vec<f64>,
    torques: Vec<f64>,
    /// The largest penetration δ so far over the whole run (m), with a
    /// world.
    max_penetration: Option<f64>,
    /// Whole-run extremes (every step, not only the window's).
    run: RunExtremes,
    /// φ and φ̇ of one point, for the whole-run extremes.
    phi: Vec<f64>,
    phi_rate: Vec<f64>,
}

impl MetricsAccumulator {
    /// An accumulator for `window` on a model of `links` links. With
    /// `may_end_early` (the model has event functions, one of which may end
    /// the run) it also keeps the integrals of the last `window.periods`
    /// whole gait periods of period `period` (s), for the rule of
    /// [`EarlyEnd`].
    pub fn new(window: MetricsWindow, links: usize, may_end_early: bool, period: f64) -> Self {
        let joints = links - 1;
        let history = may_end_early.then(|| {
            let k = window.periods as usize;
            let with_periods = k > 0 && period.is_finite() && period > 0.0;
            History {
                t_start: f64::NAN,
                start_position: (0.0, 0.0),
                total: Integrals::new(joints),
                current: Integrals::new(joints),
                period,
                next: None,
                last_boundary: None,
                periods: vec![
                    Period {
                        integrals: Integrals::new(joints),
                        start: 0.0,
                        end: 0.0,
                        start_position: (0.0, 0.0),
                        end_position: (0.0, 0.0),
                    };
                    if with_periods { k } else { 0 }
                ],
                first: 0,
                count: 0,
            }
        });
        MetricsAccumulator {
            window,
            in_window: Integrals::new(joints),
            start_position: None,
            end_position: None,
            history,
            point: Point {
                forward_velocity: 0.0,
                errors: vec![0.0; joints],
                power: 0.0,
                abs_power: 0.0,
                torque_sq: 0.0,
                peak: 0.0,
                cross_track: None,
                contact_force: 0.0,
                touching: false,
                stop_power: 0.0,
            },
            phi_ref: vec![0.0; joints],
            torques: vec![0.0; joints],
            max_penetration: None,
            run: RunExtremes::default(),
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

    /// Keeps the largest penetration of the world at `state`.
    fn sample_penetration(&mut self, model: &mut SnakeModel, state: &[f64]) {
        if let (Some(max), Some(world)) = (self.max_penetration.as_mut(), model.world_at(state)) {
            *max = max.max(world.max_penetration());
        }
    }

    /// The window the accumulator was made for.
    pub fn window(&self) -> MetricsWindow {
        self.window
    }

    /// Called once at the run's start with the initial state.
    /// `prepare(model, t, state)` runs before every evaluation of the
    /// model's torques (it sets the torques of an outside law).
    pub fn start(
        &mut self,
        model: &mut SnakeModel,
        t: f64,
        state: &[f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
    ) {
        let layout = model.layout();
        let position = (state[layout.px()], state[layout.py()]);
        let window = self.window;
        self.max_penetration = model.world().map(|_| 0.0);
        self.sample_penetration(model, state);
        self.run_point(model, t, state, prepare);
        if let Some(h) = self.history.as_mut() {
            h.t_start = t;
            h.start_position = position;
            if !h.periods.is_empty() {
                // The first boundary of the grid at or after the start.
                let span = (window.end - t).max(0.0);
                let fit = (span / h.period * (1.0 + 1e-12)).floor();
                let mut j = fit.min(u32::MAX as f64) as u32;
                while j > 0 && h.boundary(&window, j) < t {
                    j -= 1;
                }
                h.next = Some(j);
                if h.boundary(&window, j) <= t {
                    h.pass_boundary(t, position);
                }
            }
        }
        if t >= self.window.start {
            self.start_position = Some(position);
            prepare(model, t, state);
            let peak = self.peak_at(model, t, state);
            self.in_window.peak_torque = self.in_window.peak_torque.max(peak);
            if let Some(h) = self.history.as_mut() {
                h.total.peak_torque = h.total.peak_torque.max(peak);
            }
        }
    }

    /// Adds the accepted step [`t0`, `t1`]; `dense(t, out)` writes the
    /// continuous extension at t ∈ [t0, t1], `end_state` is the state at
    /// `t1` itself; `scratch` is state-sized.
    #[allow(clippy::too_many_arguments)]
    pub fn add_step(
        &mut self,
        model: &mut SnakeModel,
        t0: f64,
        t1: f64,
        mut dense: impl FnMut(f64, &mut [f64]) -> Result<(), SolverError>,
        end_state: &[f64],
        scratch: &mut [f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
    ) -> Result<(), SolverError> {
        let w = self.window;
        let layout = model.layout();
        if self.max_penetration.is_some() {
            // The largest penetration over the whole run, at the step's
            // quadrature points and end.
            for (node, _) in GAUSS3 {
                dense(t0 + node * (t1 - t0), scratch)?;
                self.sample_penetration(model, scratch);
            }
            self.sample_penetration(model, end_state);
        }
        // The whole run: extremes at the step's quadrature points and end,
        // and the time at a torque limit by quadrature of its indicator.
        if t1 > t0 {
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
        {
            // The window's start from the continuous extension, its end from
            // the step's own end state when it falls there.
            let mut position_at =
                |t: f64, scratch: &mut [f64]| -> Result<(f64, f64), SolverError> {
                    if t == t1 && t != w.start {
                        Ok((end_state[layout.px()], end_state[layout.py()]))
                    } else {
                        dense(t, scratch)?;
                        Ok((scratch[layout.px()], scratch[layout.py()]))
                    }
                };
            if self.start_position.is_none() && t0 <= w.start && w.start <= t1 {
                self.start_position = Some(position_at(w.start, scratch)?);
            }
            if self.end_position.is_none() && t0 <= w.end && w.end <= t1 {
                self.end_position = Some(position_at(w.end, scratch)?);
            }
        }
        if self.history.is_none() {
            // The window alone: one piece per step.
            let a = t0.max(w.start);
            let b = t1.min(w.end);
            if b > a {
                self.add_piece(model, a, b, true, false, &mut dense, scratch, prepare)?;
                if t1 <= w.end {
                    self.end_peak(model, t1, &mut dense, scratch, prepare, true, false)?;
                }
            }
            return Ok(());
        }
        // A run that may end early: the step cut at the window's ends and
        // at the period grid, every piece added to the run's total, the
        // current period and (inside the window) the window.
        let mut a = t0;
        while a < t1 {
            let h = self.history.as_ref().expect("history");
            let mut b = t1;
            let boundary = h.next_boundary(&w).filter(|&tb| tb > a && tb <= t1);
            if let Some(tb) = boundary {
                b = tb;
            }
            for cut in [w.start, w.end] {
                if cut > a && cut < b {
                    b = cut;
                }
            }
            let in_window = a >= w.start && b <= w.end;
            self.add_piece(model, a, b, in_window, true, &mut dense, scratch, prepare)?;
            if b == t1 {
                self.end_peak(model, t1, &mut dense, scratch, prepare, in_window, true)?;
            }
            if let Some(tb) = boundary.filter(|&tb| tb == b) {
                let position = if tb == t1 {
                    (end_state[layout.px()], end_state[layout.py()])
                } else {
                    dense(tb, scratch)?;
                    (scratch[layout.px()], scratch[layout.py()])
                };
                self.history
                    .as_mut()
                    .expect("history")
                    .pass_boundary(tb, position);
            }
            a = b;
        }
        Ok(())
    }

    /// The peak torque at a step's end `t1` (where the discrete state may
    /// change, e.g. after an event), for the window and the history.
    #[allow(clippy::too_many_arguments)]
    fn end_peak(
        &mut self,
        model: &mut SnakeModel,
        t1: f64,
        dense: &mut impl FnMut(f64, &mut [f64]) -> Result<(), SolverError>,
        scratch: &mut [f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
        in_window: bool,
        history: bool,
    ) -> Result<(), SolverError> {
        dense(t1, scratch)?;
        prepare(model, t1, scratch);
        let peak = self.peak_at(model, t1, scratch);
        if in_window {
            self.in_window.peak_torque = self.in_window.peak_torque.max(peak);
        }
        if let (true, Some(h)) = (history, self.history.as_mut()) {
            h.total.peak_torque = h.total.peak_torque.max(peak);
            h.current.peak_torque = h.current.peak_torque.max(peak);
        }
        Ok(())
    }

    /// Three-point Gauss–Legendre on [a, b] into the window's integrals
    /// (`in_window`) and the history's (`history`).
    #[allow(clippy::too_many_arguments)]
    fn add_piece(
        &mut self,
        model: &mut SnakeModel,
        a: f64,
        b: f64,
        in_window: bool,
        history: bool,
        dense: &mut impl FnMut(f64, &mut [f64]) -> Result<(), SolverError>,
        scratch: &mut [f64],
        prepare: &mut impl FnMut(&mut SnakeModel, f64, &[f64]),
    ) -> Result<(), SolverError> {
        let layout = model.layout();
        for (node, weight) in GAUSS3 {
            let t = a + node * (b - a);
            let wt = weight * (b - a);
            dense(t, scratch)?;
            if let Some(world) = model.world_at(scratch) {
                self.point.contact_force = world.normal_force_sums().iter().sum::<f64>();
                self.point.touching = world.touching();
            }
            let p = &mut self.point;
            p.forward_velocity = model.forward_velocity(scratch);
            prepare(model, t, scratch);
            p.cross_track = model.guidance_segment().map(|_| {
                model
                    .guidance_output(scratch)
                    .map_or(0.0, |g| g.cross_track_error)
            });
            // The torques and the references they were computed from, from
            // one evaluation of the gait.
            model.joint_torques_and_references(t, scratch, &mut self.torques, &mut self.phi_ref);
            let theta = &scratch[layout.theta()];
            let rate = &scratch[layout.theta_rate()];
            p.stop_power = if model.joint_stops().is_some() {
                model
                    .last_stop_torques()
                    .iter()
                    .zip(rate.windows(2))
                    .map(|(tau, r)| tau * (r[0] - r[1]))
                    .sum()
            } else {
                0.0
            };
            let (mut power, mut abs_p, mut u2, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
            for ((((error, phi_ref), &u), theta), rate) in p
                .errors
                .iter_mut()
                .zip(&self.phi_ref)
                .zip(&self.torques)
                .zip(theta.windows(2))
                .zip(rate.windows(2))
            {
                *error = phi_ref - (theta[0] - theta[1]);
                let pi = u * (rate[0] - rate[1]);
                power += pi;
                abs_p += pi.abs();
                u2 += u * u;
                peak = peak.max(u.abs());
            }
            p.power = power;
            p.abs_power = abs_p;
            p.torque_sq = u2;
            p.peak = peak;
            if in_window {
                self.in_window.add_point(wt, &self.point);
            }
            if let (true, Some(h)) = (history, self.history.as_mut()) {
                h.total.add_point(wt, &self.point);
                h.current.add_point(wt, &self.point);
            }
        }
        Ok(())
    }

    fn peak_at(&mut self, model: &mut SnakeModel, t: f64, state: &[f64]) -> f64 {
        model.joint_torques(t, state, &mut self.torques);
        self.torques.iter().fold(0.0, |a, &u| a.max(u.abs()))
    }

    /// The metrics of a run that started with the CM at `start` and ended
    /// in `final_state` at `t_end` (s), with the largest |py| and the
    /// gravity g of the cost of transport (m/s²); `None` when the run
    /// covered no time at all. A run that ended before the window's end is
    /// averaged by the rule of [`EarlyEnd`].
    pub fn metrics(
        &self,
        model: &SnakeModel,
        start: (f64, f64),
        t_end: f64,
        final_state: &[f64],
        max_abs_py: f64,
        gravity: f64,
    ) -> Option<Metrics> {
        let layout = model.layout();
        let end = (final_state[layout.px()], final_state[layout.py()]);
        let w = self.window;
        let slack = 1e-9 * w.start.abs().max(w.end.abs()).max(1.0);
        let chosen: (
            MetricsWindow,
            std::borrow::Cow<'_, Integrals>,
            (f64, f64),
            (f64, f64),
        );
        let mut early_end = None;
        if t_end >= w.end - slack {
            chosen = (
                w,
                std::borrow::Cow::Borrowed(&self.in_window),
                self.start_position.unwrap_or(start),
                self.end_position.unwrap_or(end),
            );
        } else {
            early_end = Some(EarlyEnd {
                scheduled: w,
                ended_at: t_end,
            });
            match &self.history {
                Some(h) if h.count > 0 => {
                    let (k, capacity) = (h.count, h.periods.len());
                    let mut sum = Integrals::new(self.point.errors.len());
                    for i in 0..k {
                        sum.add(&h.periods[(h.first + i) % capacity].integrals);
                    }
                    let oldest = &h.periods[h.first];
                    let newest = &h.periods[(h.first + k - 1) % capacity];
                    chosen = (
                        MetricsWindow {
                            start: oldest.start,
                            end: newest.end,
                            periods: k as u32,
                        },
                        std::borrow::Cow::Owned(sum),
                        oldest.start_position,
                        newest.end_position,
                    );
                }
                Some(h) if w.periods > 0 || t_end <= w.start => {
                    chosen = (
                        MetricsWindow {
                            start: h.t_start,
                            end: t_end,
                            periods: 0,
                        },
                        std::borrow::Cow::Borrowed(&h.total),
                        h.start_position,
                        end,
                    )
                }
                _ => {
                    // No history (a run that cannot end early did), or a
                    // gait without a period that reached its window: the
                    // part of the window covered.
                    if t_end <= w.start {
                        return None;
                    }
                    chosen = (
                        MetricsWindow {
                            start: w.start,
                            end: t_end,
                            periods: 0,
                        },
                        std::borrow::Cow::Borrowed(&self.in_window),
                        self.start_position.unwrap_or(start),
                        end,
                    );
                }
            }
        }
        let (window, integrals, window_start, window_end) = chosen;
        let span = window.end - window.start;
        if span.is_nan() || span <= 0.0 {
            return None;
        }
        let (dx, dy) = (end.0 - start.0, end.1 - start.1);
        let p = model.robot().params();
        let moved = (window_end.0 - window_start.0).hypot(window_end.1 - window_start.1);
        let weight = p.links as f64 * p.mass * gravity;
        let i = &*integrals;
        let cost_of_transport = Some(i.abs_power / (weight * moved)).filter(|c| c.is_finite());
        Some(Metrics {
            window,
            mean_forward_velocity: i.vt / span,
            rms_tracking_error: i.tracking.iter().map(|v| (v / span).sqrt()).collect(),
            distance: dx.hypot(dy),
            displacement_x: dx,
            final_heading: model.heading(final_state),
            max_abs_py,
            mean_power: i.power / span,
            mean_absolute_power: i.abs_power / span,
            energy: i.abs_power,
            cost_of_transport,
            rms_torque: (i.torque_sq / span).sqrt(),
            peak_torque: i.peak_torque,
            cross_track_error_rms: i.cross_track_sq.map(|v| (v / span).sqrt()),
            cross_track_error_final: model
                .guidance_segment()
                .and_then(|_| model.guidance_output(final_state))
                .map(|g| g.cross_track_error),
            early_end,
            world: model.world().map(|w| {
                // Work against gravity: −n m g sin σ (cos ψ, sin ψ)·(p(t_b) − p(t_a)).
                let (gx, gy) = w.gravity_force(p.mass);
                let moved = (window_end.0 - window_start.0, window_end.1 - window_start.1);
                crate::world::WorldMetrics {
                    contact_impulse: i.contact_impulse,
                    contact_time_fraction: i.contact_time / span,
                    max_penetration: self.max_penetration.unwrap_or(0.0),
                    // (+ 0.0: level ground gives +0, not −0.)
                    work_against_gravity: -(p.links as f64) * (gx * moved.0 + gy * moved.1) + 0.0,
                }
            }),
            peak_torque_run: self.run.peak_torque,
            peak_power_run: self.run.peak_power,
            max_joint_angle_run: self.run.max_joint_angle,
            time_at_torque_limit: self.run.time_at_torque_limit,
            stop_loss: i.stop_loss,
        })
    }
}

/// Gauss–Legendre nodes on [0, 1] and weights (summing to 1).
pub(crate) const GAUSS3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];
