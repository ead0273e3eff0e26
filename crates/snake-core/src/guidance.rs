//! Heading control and line-of-sight (LOS) path following (Liljebäck et
//! al., ch. 8; docs/model.md, "Guidance").
//!
//! Guidance steers through the joint offset φ0 of the joint-form gait
//! (φ_i,ref = α g(i, n) sin(ωt + (i−1)β) + φ0), from a heading reference
//! θ̄_ref:
//!
//! ```text
//! φ0 = clamp( k_θ · wrap(θ̄ − θ̄_ref), −φ0_max, φ0_max ),   wrap into (−π, π]
//! ```
//!
//! so a positive offset turns the snake clockwise (θ̄ falls). The heading
//! reference is either constant ([`GuidanceLaw::Heading`]) or comes from a
//! polyline by LOS ([`GuidanceLaw::Path`]): on segment k from P_k to
//! P_(k+1), with direction ψ_k,
//!
//! ```text
//! e = −(px − x_k) sin ψ_k + (py − y_k) cos ψ_k     cross-track error, > 0 left of the path
//! s =  (px − x_k) cos ψ_k + (py − y_k) sin ψ_k     along-track position
//! θ̄_ref = ψ_k − arctan(e / Δ)                      Δ the lookahead distance
//! ```
//!
//! The active segment is discrete state: it moves to k + 1 at the exact
//! time at which s reaches the segment's length L_k, located by the
//! integrator as the rising root of the event function s − L_k
//! ([`Guidance::event_value`], [`Guidance::handle_event`]); the last segment
//! extends beyond its end. Optionally ([`Guidance::stop_at_end`]) the run
//! ends when the CM passes the end of the last segment, also an event.
//!
//! Integral LOS ([`Guidance::integral_path`], Børhaug, Pavlov and
//! Pettersen 2008) adds an ODE state y_int that removes the steady
//! cross-track error a constant side force (a slope) leaves:
//!
//! ```text
//! θ̄_ref = ψ_k − arctan((e + σ y_int) / Δ)
//! ẏ_int = Δ e / ((e + σ y_int)² + Δ²),   y_int(0) = 0
//! ```
//!
//! with σ the integral gain; y_int keeps its value across segment
//! switches.

use thiserror::Error;

use crate::display::Compact;

/// Default heading gain k_θ (rad/rad).
pub const DEFAULT_HEADING_GAIN: f64 = 1.0;
/// Default largest offset φ0_max (degrees).
pub const DEFAULT_MAX_OFFSET_DEG: f64 = 30.0;
/// Default ILOS integral gain σ (dimensionless).
pub const DEFAULT_INTEGRAL_GAIN: f64 = 0.2;

/// Wraps an angle into (−π, π] (rad).
pub fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut a = angle % TAU;
    if a > PI {
        a -= TAU;
    } else if a <= -PI {
        a += TAU;
    }
    a
}

/// What is wrong with a guidance setting (the scenario reports it with
/// the key).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GuidanceError {
    /// Fewer than two waypoints.
    #[error("needs at least two waypoints, got {0}")]
    TooFewWaypoints(usize),
    /// A waypoint coordinate is NaN or infinite.
    #[error("waypoint {index} has a non-finite coordinate")]
    NonFiniteWaypoint {
        /// Index of the waypoint (from 0).
        index: usize,
    },
    /// Two consecutive waypoints are equal.
    #[error("waypoints {index} and {} are equal: consecutive points must be distinct", .index + 1)]
    RepeatedWaypoint {
        /// Index of the first of the two (from 0).
        index: usize,
    },
    /// A parameter out of its range.
    #[error("{name} = {}: {rule}", Compact(*.value))]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        rule: &'static str,
    },
}

/// One straight segment of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start point P_k (m).
    pub start: [f64; 2],
    /// Direction ψ_k (rad).
    pub angle: f64,
    /// (cos ψ_k, sin ψ_k).
    pub direction: [f64; 2],
    /// Length L_k = |P_(k+1) − P_k| (m).
    pub length: f64,
}

impl Segment {
    /// (s, e): along-track position and cross-track error (m) of the point
    /// (px, py) relative to this segment.
    pub fn along_and_cross(&self, px: f64, py: f64) -> (f64, f64) {
        let (dx, dy) = (px - self.start[0], py - self.start[1]);
        let [c, s] = self.direction;
        (dx * c + dy * s, -dx * s + dy * c)
    }
}

/// Where the heading reference comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum GuidanceLaw {
    /// A constant heading reference θ̄_ref (rad).
    Heading {
        /// θ̄_ref (rad).
        heading: f64,
    },
    /// LOS guidance along a polyline.
    Path {
        /// The segments, in order.
        segments: Vec<Segment>,
        /// Lookahead distance Δ (m), > 0.
        lookahead: f64,
        /// ILOS integral gain σ (> 0), or `None` for plain LOS.
        integral_gain: Option<f64>,
    },
}

/// The guidance law's outputs at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceOutput {
    /// Joint offset φ0 (rad).
    pub offset: f64,
    /// Heading reference θ̄_ref (rad).
    pub heading_ref: f64,
    /// Cross-track error e on the active segment (m); 0 for heading
    /// control.
    pub cross_track_error: f64,
    /// Active segment k (from 0); 0 for heading control.
    pub segment: usize,
}

/// A heading controller with its reference (constant or LOS), and the
/// active segment as discrete state.
#[derive(Debug, Clone, PartialEq)]
pub struct Guidance {
    law: GuidanceLaw,
    gain: f64,
    max_offset: f64,
    stop_at_end: bool,
    segment: usize,
}

impl Guidance {
    /// Heading control: hold θ̄_ref = `heading` (rad) with gain `gain`
    /// (≥ 0, rad/rad) and largest offset `max_offset` (rad, in (0, π/2)).
    pub fn heading(heading: f64, gain: f64, max_offset: f64) -> Result<Guidance, GuidanceError> {
        if !heading.is_finite() {
            return Err(GuidanceError::OutOfRange {
                name: "heading",
                value: heading,
                rule: "must be finite",
            });
        }
        check_controller(gain, max_offset)?;
        Ok(Guidance {
            law: GuidanceLaw::Heading { heading },
            gain,
            max_offset,
            stop_at_end: false,
            segment: 0,
        })
    }

    /// LOS path following along `waypoints` (at least two, consecutive
    /// ones distinct; m) with lookahead `lookahead` (m, > 0); optionally
    /// ending the run when the CM passes the end of the last segment.
    pub fn path(
        waypoints: &[[f64; 2]],
        lookahead: f64,
        gain: f64,
        max_offset: f64,
        stop_at_end: bool,
    ) -> Result<Guidance, GuidanceError> {
        if waypoints.len() < 2 {
            return Err(GuidanceError::TooFewWaypoints(waypoints.len()));
        }
        if let Some(index) = waypoints
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(GuidanceError::NonFiniteWaypoint { index });
        }
        if !(lookahead.is_finite() && lookahead > 0.0) {
            return Err(GuidanceError::OutOfRange {
                name: "lookahead",
                value: lookahead,
                rule: "must be a finite number > 0 (m)",
            });
        }
        check_controller(gain, max_offset)?;
        let mut segments = Vec::with_capacity(waypoints.len() - 1);
        for (index, pair) in waypoints.windows(2).enumerate() {
            let (dx, dy) = (pair[1][0] - pair[0][0], pair[1][1] - pair[0][1]);
            let length = dx.hypot(dy);
            if length == 0.0 || !length.is_finite() {
                return Err(GuidanceError::RepeatedWaypoint { index });
            }
            segments.push(Segment {
                start: pair[0],
                angle: dy.atan2(dx),
                direction: [dx / length, dy / length],
                length,
            });
        }
        Ok(Guidance {
            law: GuidanceLaw::Path {
                segments,
                lookahead,
                integral_gain: None,
            },
            gain,
            max_offset,
            stop_at_end,
            segment: 0,
        })
    }

    /// Integral LOS path following ([`Guidance::path`]'s rules, with the
    /// integral state y_int of the module's law) with integral gain
    /// `integral_gain` σ (finite, > 0).
    pub fn integral_path(
        waypoints: &[[f64; 2]],
        lookahead: f64,
        gain: f64,
        max_offset: f64,
        stop_at_end: bool,
        integral_gain: f64,
    ) -> Result<Guidance, GuidanceError> {
        if !(integral_gain.is_finite() && integral_gain > 0.0) {
            return Err(GuidanceError::OutOfRange {
                name: "integral_gain",
                value: integral_gain,
                rule: "must be a finite number > 0",
            });
        }
        let mut g = Guidance::path(waypoints, lookahead, gain, max_offset, stop_at_end)?;
        if let GuidanceLaw::Path {
            integral_gain: slot,
            ..
        } = &mut g.law
        {
            *slot = Some(integral_gain);
        }
        Ok(g)
    }

    /// Whether this is integral LOS (it has the integral state y_int).
    pub fn is_integral(&self) -> bool {
        self.integral_gain().is_some()
    }

    /// The ILOS integral gain σ, for integral LOS.
    pub fn integral_gain(&self) -> Option<f64> {
        match self.law {
            GuidanceLaw::Path { integral_gain, .. } => integral_gain,
            GuidanceLaw::Heading { .. } => None,
        }
    }

    /// ẏ_int = Δ e / ((e + σ y_int)² + Δ²) (m/s) on the active segment at
    /// CM (px, py) (m) and integral state `integral` (m); 0 unless this
    /// is integral LOS.
    pub fn integral_rate(&self, px: f64, py: f64, integral: f64) -> f64 {
        match &self.law {
            GuidanceLaw::Path {
                segments,
                lookahead,
                integral_gain: Some(sigma),
            } => {
                let (_, e) = segments[self.segment].along_and_cross(px, py);
                let shifted = e + sigma * integral;
                lookahead * e / (shifted * shifted + lookahead * lookahead)
            }
            _ => 0.0,
        }
    }

    /// The law.
    pub fn law(&self) -> &GuidanceLaw {
        &self.law
    }

    /// Heading gain k_θ (rad/rad).
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// Largest offset φ0_max (rad).
    pub fn max_offset(&self) -> f64 {
        self.max_offset
    }

    /// Whether the run ends when the CM passes the end of the path.
    pub fn stop_at_end(&self) -> bool {
        self.stop_at_end
    }

    /// Whether this is path following (it has segments and events).
    pub fn is_path(&self) -> bool {
        matches!(self.law, GuidanceLaw::Path { .. })
    }

    /// The active segment k (from 0).
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// Makes segment `segment` the active one (clamped to the last), e.g.
    /// to observe a step with the segment it was taken with.
    pub fn set_segment(&mut self, segment: usize) {
        if let GuidanceLaw::Path { segments, .. } = &self.law {
            self.segment = segment.min(segments.len() - 1);
        }
    }

    /// The active segment, for path following.
    pub fn active_segment(&self) -> Option<&Segment> {
        match &self.law {
            GuidanceLaw::Path { segments, .. } => segments.get(self.segment),
            GuidanceLaw::Heading { .. } => None,
        }
    }

    /// φ0, θ̄_ref, e and k at heading θ̄ (rad) and CM (px, py) (m), with
    /// the integral state at 0 (see [`evaluate_integral`](Self::evaluate_integral)).
    pub fn evaluate(&self, heading: f64, px: f64, py: f64) -> GuidanceOutput {
        self.evaluate_integral(heading, px, py, 0.0)
    }

    /// φ0, θ̄_ref, e and k at heading θ̄ (rad), CM (px, py) (m) and, for
    /// integral LOS, integral state y_int = `integral` (m; unused
    /// otherwise).
    pub fn evaluate_integral(
        &self,
        heading: f64,
        px: f64,
        py: f64,
        integral: f64,
    ) -> GuidanceOutput {
        let (heading_ref, cross_track_error) = match &self.law {
            GuidanceLaw::Heading { heading } => (*heading, 0.0),
            GuidanceLaw::Path {
                segments,
                lookahead,
                integral_gain,
            } => {
                let seg = &segments[self.segment];
                let (_, e) = seg.along_and_cross(px, py);
                let aim = match integral_gain {
                    Some(sigma) => e + sigma * integral,
                    None => e,
                };
                (seg.angle - (aim / lookahead).atan(), e)
            }
        };
        let offset = (self.gain * wrap_angle(heading - heading_ref))
            .clamp(-self.max_offset, self.max_offset);
        GuidanceOutput {
            offset,
            heading_ref,
            cross_track_error,
            segment: self.segment,
        }
    }

    /// Starts (or restarts) on the first segment, then moves on while the
    /// CM at (px, py) is already past the active segment's end and it is
    /// not the last (a start past a segment's end).
    pub fn reset(&mut self, px: f64, py: f64) {
        self.segment = 0;
        self.skip_passed(px, py);
    }

    fn skip_passed(&mut self, px: f64, py: f64) {
        if let GuidanceLaw::Path { segments, .. } = &self.law {
            while self.segment + 1 < segments.len() {
                let seg = &segments[self.segment];
                let (s, _) = seg.along_and_cross(px, py);
                if s >= seg.length {
                    self.segment += 1;
                } else {
                    break;
                }
            }
        }
    }

    /// Number of event functions: one (the end of the active segment) for
    /// path following, none for heading control.
    pub fn event_count(&self) -> usize {
        usize::from(self.is_path())
    }

    /// The event function s − L_k (m) on the active segment, rising at the
    /// segment's end. On the last segment it is that segment's s − L when
    /// the run stops at the end, and a constant −1 otherwise (never
    /// crosses: the last segment extends beyond its end).
    pub fn event_value(&self, px: f64, py: f64) -> f64 {
        match &self.law {
            GuidanceLaw::Heading { .. } => -1.0,
            GuidanceLaw::Path { segments, .. } => {
                let last = self.segment + 1 == segments.len();
                if last && !self.stop_at_end {
                    return -1.0;
                }
                let seg = &segments[self.segment];
                seg.along_and_cross(px, py).0 - seg.length
            }
        }
    }

    /// The CM reached the end of the active segment at (px, py): move to
    /// the next one (and past any it is already beyond). Returns `true` if
    /// the run should stop (with [`stop_at_end`](Self::stop_at_end)): the
    /// end of the last segment, or a switch that lands on the last segment
    /// with the CM already at or past its end (its event function would
    /// start at or above zero and never cross).
    pub fn handle_event(&mut self, px: f64, py: f64) -> bool {
        let GuidanceLaw::Path { segments, .. } = &self.law else {
            return false;
        };
        if self.segment + 1 < segments.len() {
            self.segment += 1;
            self.skip_passed(px, py);
            self.stops_at(px, py)
        } else {
            self.stop_at_end
        }
    }

    /// Whether the CM at (px, py) is at or past the end of the path: the
    /// active segment is the last one and s ≥ L there. Always `false` for
    /// heading control.
    pub fn at_end(&self, px: f64, py: f64) -> bool {
        match &self.law {
            GuidanceLaw::Heading { .. } => false,
            GuidanceLaw::Path { segments, .. } => {
                let seg = &segments[self.segment];
                self.segment + 1 == segments.len() && seg.along_and_cross(px, py).0 >= seg.length
            }
        }
    }

    /// Whether a run ends with the CM at (px, py): it is
    /// [`at_end`](Self::at_end) and the run stops at the end
    /// ([`stop_at_end`](Self::stop_at_end)). A run that starts so ends
    /// where it begins (the scenario refuses such a start).
    pub fn stops_at(&self, px: f64, py: f64) -> bool {
        self.stop_at_end && self.at_end(px, py)
    }
}

fn check_controller(gain: f64, max_offset: f64) -> Result<(), GuidanceError> {
    if !(gain.is_finite() && gain >= 0.0) {
        return Err(GuidanceError::OutOfRange {
            name: "heading_gain",
            value: gain,
            rule: "must be a finite number ≥ 0 (rad/rad)",
        });
    }
    if !(max_offset > 0.0 && max_offset < std::f64::consts::FRAC_PI_2) {
        return Err(GuidanceError::OutOfRange {
            name: "max_offset",
            value: max_offset.to_degrees(),
            rule: "must be > 0 and < 90 (degrees)",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn wrap_lands_in_the_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap_angle(-0.1) + 0.1).abs() < 1e-15);
        for k in -50..50 {
            let a = k as f64 * 0.7391;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            let turns = (a - w) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-9, "{a} -> {w}");
        }
    }

    #[test]
    fn offset_is_clamped_signed_and_zero_without_gain() {
        let max = 30f64.to_radians();
        let g = Guidance::heading(0.0, 1.0, max).unwrap();
        // Heading above the reference: a positive offset (turns clockwise).
        assert!((g.evaluate(0.2, 0.0, 0.0).offset - 0.2).abs() < 1e-15);
        assert_eq!(g.evaluate(1.0, 0.0, 0.0).offset, max);
        assert_eq!(g.evaluate(-1.0, 0.0, 0.0).offset, -max);
        // Wrapped: θ̄ = 2π + 0.1 is 0.1 above a reference of 0.
        assert!((g.evaluate(2.0 * PI + 0.1, 0.0, 0.0).offset - 0.1).abs() < 1e-12);
        let none = Guidance::heading(FRAC_PI_2, 0.0, max).unwrap();
        assert_eq!(none.evaluate(-2.0, 3.0, 4.0).offset, 0.0);
    }

    #[test]
    fn los_on_the_x_axis_is_the_books_law() {
        let delta = 1.4;
        let g = Guidance::path(&[[0.0, 0.0], [100.0, 0.0]], delta, 1.0, 0.5, false).unwrap();
        for py in [-2.0, -0.3, 0.0, 0.7, 5.0] {
            let out = g.evaluate(0.0, 3.0, py);
            assert!((out.heading_ref + (py / delta).atan()).abs() < 1e-15);
            assert_eq!(out.cross_track_error, py);
        }
    }

    #[test]
    fn cross_track_error_is_positive_left_of_the_path() {
        // A path heading north (ψ = 90°): left of it is west (x < 0).
        let g = Guidance::path(&[[0.0, 0.0], [0.0, 10.0]], 1.0, 1.0, 0.5, false).unwrap();
        assert!(g.evaluate(0.0, -1.0, 5.0).cross_track_error > 0.0);
        let seg = g.active_segment().unwrap();
        let (s, e) = seg.along_and_cross(-1.0, 5.0);
        assert!((s - 5.0).abs() < 1e-15 && (e - 1.0).abs() < 1e-15);
    }

    #[test]
    fn segments_advance_at_their_ends_and_at_a_start_past_them() {
        let pts = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        let mut g = Guidance::path(&pts, 1.0, 1.0, 0.5, true).unwrap();
        g.reset(0.5, 0.0);
        assert_eq!(g.segment(), 0);
        assert!((g.event_value(0.5, 0.0) + 1.5).abs() < 1e-15);
        assert!(!g.handle_event(2.0, 0.0));
        assert_eq!(g.segment(), 1);
        // Starting beyond the first two segments' ends.
        g.reset(2.5, 2.5);
        assert_eq!(g.segment(), 2);
        // The last segment: the end stops the run when asked to.
        assert!(g.handle_event(0.0, 2.0));
        let mut open = Guidance::path(&pts, 1.0, 1.0, 0.5, false).unwrap();
        open.reset(2.5, 2.5);
        assert_eq!(open.event_value(-50.0, 2.0), -1.0);
        assert!(!open.handle_event(-50.0, 2.0));
        assert_eq!(open.segment(), 2);
    }

    /// A start past the end of the path, and a switch that lands past
    /// it: the end is reached (and the run stops) only with stop_at_end.
    #[test]
    fn the_end_of_the_path_is_seen_at_a_start_or_a_switch_past_it() {
        let pts = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]];
        let mut g = Guidance::path(&pts, 1.0, 1.0, 0.5, true).unwrap();
        // Before the end of the last segment, on it, and past it.
        g.reset(2.5, 0.5);
        assert_eq!(g.segment(), 1);
        assert!(!g.at_end(2.5, 0.5) && !g.stops_at(2.5, 0.5));
        g.reset(2.5, 1.0);
        assert_eq!(g.segment(), 1);
        assert!(g.at_end(2.5, 1.0) && g.stops_at(2.5, 1.0));
        g.reset(3.0, 2.0);
        assert_eq!(g.segment(), 1);
        assert!(g.stops_at(3.0, 2.0));
        // Level with the last waypoint but short of segment 0's end: the
        // start is on segment 0, the end far ahead.
        g.reset(1.0, 3.0);
        assert_eq!(g.segment(), 0);
        assert!(!g.stops_at(1.0, 3.0));
        // On the first segment, however far along the x axis.
        g.reset(1.0, -5.0);
        assert_eq!(g.segment(), 0);
        assert!(!g.at_end(1.0, -5.0));
        // The end of segment 0 reached 1.5 m left of it: the last segment
        // (1 m long) is already passed by 0.5 m, so the run stops there.
        g.reset(0.0, 0.0);
        assert!(g.handle_event(2.0, 1.5));
        assert_eq!(g.segment(), 1);
        // Reached 0.5 m left of it: the last segment is still ahead.
        g.reset(0.0, 0.0);
        assert!(!g.handle_event(2.0, 0.5));
        // Without stop_at_end the end is seen but never stops the run.
        let mut open = Guidance::path(&pts, 1.0, 1.0, 0.5, false).unwrap();
        open.reset(2.5, 1.0);
        assert!(open.at_end(2.5, 1.0) && !open.stops_at(2.5, 1.0));
        assert!(!open.handle_event(2.5, 1.0));
        let heading = Guidance::heading(0.0, 1.0, 0.5).unwrap();
        assert!(!heading.at_end(1e9, 0.0));
    }

    /// ILOS by hand on a frozen state: the x axis as the path, Δ = 2,
    /// σ = 0.5, e = 0.3, y_int = −0.4: e + σ y_int = 0.1, so
    /// ẏ_int = 2·0.3/(0.01 + 4) and θ̄_ref = −arctan(0.05); LOS is σ = 0.
    #[test]
    fn ilos_rate_and_reference_on_a_frozen_state() {
        let pts = [[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]];
        let g = Guidance::integral_path(&pts, 2.0, 1.0, 0.5, false, 0.5).unwrap();
        assert!(g.is_integral() && g.is_path());
        let rate = g.integral_rate(3.0, 0.3, -0.4);
        assert!((rate - 0.6 / 4.01).abs() < 1e-15, "{rate}");
        let out = g.evaluate_integral(0.0, 3.0, 0.3, -0.4);
        assert!((out.heading_ref + 0.05f64.atan()).abs() < 1e-15);
        assert_eq!(out.cross_track_error, 0.3);
        // With y_int = 0 it is the LOS law.
        let los = Guidance::path(&pts, 2.0, 1.0, 0.5, false).unwrap();
        assert_eq!(
            g.evaluate_integral(0.1, 3.0, 0.3, 0.0),
            los.evaluate(0.1, 3.0, 0.3)
        );
        assert_eq!(los.integral_rate(3.0, 0.3, 1.0), 0.0);
        // On the second segment (north): e is −(px − 10), the rate's sign
        // follows it.
        let mut g2 = g.clone();
        g2.set_segment(1);
        assert!((g2.integral_rate(10.5, 2.0, 0.0) - 2.0 * -0.5 / 4.25).abs() < 1e-15);
        assert!(Guidance::integral_path(&pts, 2.0, 1.0, 0.5, false, 0.0).is_err());
        assert!(Guidance::integral_path(&pts, 2.0, 1.0, 0.5, false, f64::NAN).is_err());
    }

    #[test]
    fn bad_settings_are_errors() {
        let ok = 0.5;
        assert_eq!(
            Guidance::path(&[[0.0, 0.0]], 1.0, 1.0, ok, false),
            Err(GuidanceError::TooFewWaypoints(1))
        );
        assert_eq!(
            Guidance::path(&[[0.0, 0.0], [0.0, 0.0]], 1.0, 1.0, ok, false),
            Err(GuidanceError::RepeatedWaypoint { index: 0 })
        );
        assert!(matches!(
            Guidance::path(&[[0.0, f64::NAN], [1.0, 0.0]], 1.0, 1.0, ok, false),
            Err(GuidanceError::NonFiniteWaypoint { index: 0 })
        ));
        assert!(Guidance::path(&[[0.0, 0.0], [1.0, 0.0]], 0.0, 1.0, ok, false).is_err());
        assert!(Guidance::heading(0.0, -1.0, ok).is_err());
        assert!(Guidance::heading(0.0, 1.0, 0.0).is_err());
        assert!(Guidance::heading(0.0, 1.0, FRAC_PI_2).is_err());
        assert!(Guidance::heading(f64::INFINITY, 1.0, ok).is_err());
    }
}
