//! Many snakes at once: Dormand–Prince 5(4) in lock-step over L lanes.
//!
//! The cases of a sweep, the candidates of an optimiser's generation and
//! the like are independent copies of one small system. [`run_lanes`]
//! integrates up to L of them together: their states are held as a
//! structure of arrays (component i of every lane side by side, one
//! `[f64; L]` per component), so that the stage sums, the error norm and
//! the continuous extension are one instruction stream over all lanes (L =
//! 8 with AVX-512F, 4 with AVX2, chosen at run time by [`lane_width`]).
//! Each lane has its own time, step size, error norm, acceptance or
//! rejection, step budget and typed error ([`SolverError`]); a lane that
//! finishes or fails is refilled from the queue of cases while the others
//! go on.
//!
//! Nothing is shared between lanes but the instruction stream, and each
//! lane performs exactly the floating-point operations of the scalar
//! [`DormandPrince`](crate::integrate::DormandPrince) in the same order
//! (no fused multiply–add, sums taken in the same order; padding lanes of
//! a smaller system hold exact zeros, which add nothing): a lane's steps,
//! statistics, state and metrics are those of [`Simulation::run`]
//! bit for bit (`tests/batch.rs`), unless the case asked for the
//! polynomial sin and cos.
//!
//! The physics is not written twice. Where it covers the case, the
//! right-hand side runs in the lanes (`lane_rhs`): the banded
//! elimination, friction, PD laws and gait are the scalar model's own
//! code, written once over [`lanes::Real`] whose `f64` instance is the
//! scalar path, with libm's sin and cos by default ([`LaneTrig::Libm`]:
//! bit for bit) or a vectorised polynomial ([`LaneTrig::Polynomial`]: to
//! rounding while the step decisions agree). Every other lane's
//! right-hand side is its own [`SnakeModel`]'s ([`OdeSystem::rhs`],
//! gathered from and scattered to the lane's column), and each lane's
//! metrics are its own [`MetricsAccumulator`]. docs/performance.md
//! ("Batched lanes") measures what that wins and what bounds it.
//!
//! Coverage (`BatchCase::from_scenario` in `snake-scenario`): the method `dopri5` on a model
//! without event functions (no guidance, no joint stops, no obstacles,
//! walls or friction patches), every formulation, friction model,
//! controller, actuator, gait and ramp; a run kept for its metrics (no
//! samples delivered). Anything else is [`NotBatched::Uncovered`] and runs
//! on the scalar path.
//!
//! [`Simulation::run`]: crate::Simulation::run

mod lane_rhs;
pub mod lanes;
pub mod simd_math;

use std::convert::Infallible;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::dynamics::SnakeModel;
use crate::integrate::dopri5::{next_after_accept, retry_after_reject, step_end, LANDING_SLACK};
use crate::integrate::step_core::FAC_MIN;
use crate::integrate::tableau::{A, C, DENSE, E};
use crate::integrate::{
    check_point, initial_step, next_up, validate_options, Method, OdeSystem, SolverError,
    SolverOptions, SolverStats,
};
use crate::metrics::{MetricsAccumulator, MetricsWindow, STANDARD_GRAVITY};
use crate::simulation::{RunError, RunReport, TimeGrid};
pub use lane_rhs::LaneTrig;
use lane_rhs::{LaneModel, LaneRhs};

/// The widest lane count [`run_lanes`] accepts.
pub const MAX_LANES: usize = 8;

/// The number of f64 lanes the CPU's widest vector unit holds: 8 with
/// AVX-512F, 4 with AVX2 (x86-64, detected at run time), else 2 (SSE2 or
/// any other target: two lanes still share the integrator's loops).
pub fn lane_width() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return 8;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return 4;
        }
    }
    2
}

/// Why a case does not run on the batched path. The scalar path runs it
/// instead (and reports an invalid case's error in its own words).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotBatched {
    /// A feature the batched path does not cover.
    #[error("not covered by the batched path: {0}")]
    Uncovered(&'static str),
    /// The case cannot start (invalid options or state, a metrics window
    /// outside the run).
    #[error("{0}")]
    Invalid(String),
}

/// One case for [`run_lanes`]: a model, its start, its options, its end
/// time and metrics window. Built like `Simulation::from_scenario`
/// (`snake-scenario`) builds its run.
#[derive(Debug, Clone)]
pub struct BatchCase {
    model: SnakeModel,
    t0: f64,
    y0: Vec<f64>,
    options: SolverOptions,
    t_end: f64,
    samples: u64,
    window: Option<MetricsWindow>,
    gravity: f64,
    scalar_rhs: bool,
    trig: LaneTrig,
}

impl BatchCase {
    /// The run of `model` from `state` at `t0` (s) over the output grid
    /// `times` (increasing, from `t0` on; its last time is the end), with
    /// the metrics over `window` and the cost of transport's gravity
    /// `gravity` (m/s²; a value that is not finite and > 0 means 9.81).
    pub fn new<G: TimeGrid + ?Sized>(
        model: SnakeModel,
        t0: f64,
        state: &[f64],
        options: SolverOptions,
        times: &G,
        window: Option<MetricsWindow>,
        gravity: f64,
    ) -> Result<BatchCase, NotBatched> {
        if model.event_count() > 0 {
            return Err(NotBatched::Uncovered(
                "event functions (guidance, joint stops, obstacles, walls, friction patches)",
            ));
        }
        let invalid = |e: &dyn std::fmt::Display| NotBatched::Invalid(e.to_string());
        validate_options(&options).map_err(|e| invalid(&e))?;
        if state.len() != model.layout().dimension() {
            return Err(NotBatched::Invalid(
                "the state's length must be the model's StateLayout::dimension".into(),
            ));
        }
        check_point(state.len(), t0, state).map_err(|e| invalid(&e))?;
        let count = times.count();
        if count == 0 {
            return Err(NotBatched::Invalid("no output times given".into()));
        }
        let mut previous = times.at(0);
        if !previous.is_finite() || previous < t0 {
            return Err(NotBatched::Invalid("output times before the start".into()));
        }
        for i in 1..count {
            let t = times.at(i);
            if !(t >= previous && t.is_finite()) {
                return Err(NotBatched::Invalid(
                    "output times must be finite and non-decreasing".into(),
                ));
            }
            previous = t;
        }
        if let Some(w) = window {
            w.check_inside(t0, previous).map_err(|e| invalid(&e))?;
        }
        let mut model = model;
        model.reset_guidance(state);
        Ok(BatchCase {
            model,
            t0,
            y0: state.to_vec(),
            options,
            t_end: previous,
            samples: count,
            window,
            gravity: if gravity.is_finite() && gravity > 0.0 {
                gravity
            } else {
                STANDARD_GRAVITY
            },
            scalar_rhs: false,
            trig: LaneTrig::Libm,
        })
    }

    /// The case with its lane evaluating its own scalar
    /// [`SnakeModel::rhs`] even where the lane right-hand side covers it:
    /// every lane operation is then the scalar run's, and the case's
    /// results are [`Simulation::run`]'s bit for bit (the lane
    /// right-hand side's sin and cos agree with libm to rounding only).
    ///
    /// [`Simulation::run`]: crate::Simulation::run
    pub fn with_scalar_rhs(mut self) -> BatchCase {
        self.scalar_rhs = true;
        self
    }

    /// The case with the lane right-hand side's sin and cos from `trig`
    /// ([`LaneTrig::Libm`] by default: bit for bit with the scalar path).
    pub fn with_trig(mut self, trig: LaneTrig) -> BatchCase {
        self.trig = trig;
        self
    }

    /// Whether the batched path evaluates this case's right-hand side in
    /// the lanes (the paper's gait, PD controllers, viscous friction, the
    /// banded joint-force form: see docs/performance.md, "Batched lanes"),
    /// or `Err` with the feature that keeps it on its own scalar
    /// right-hand side.
    pub fn lane_rhs(&self) -> Result<(), &'static str> {
        if self.scalar_rhs {
            return Err("with_scalar_rhs");
        }
        LaneModel::of(&self.model, self.trig).map(|_| ())
    }

    /// Length of the case's state vector.
    pub fn dimension(&self) -> usize {
        self.y0.len()
    }
}

/// How one lane's case ended: the report [`Simulation::run`] would give,
/// or its error (a [`RunError::Solver`] at the same time as the scalar
/// path's, or [`RunError::Cancelled`]), and the integrator's work up to
/// the end either way.
///
/// [`Simulation::run`]: crate::Simulation::run
#[derive(Debug)]
pub struct LaneResult {
    /// The run's report, or why it failed.
    pub outcome: Result<RunReport, RunError<Infallible>>,
    /// Integrator work (also for a failed case, up to the failure).
    pub stats: SolverStats,
    /// The time (s) and state reached: the end, or the last accepted
    /// point before a failure (where the scalar stepper stays).
    pub time: f64,
    /// See [`time`](Self::time).
    pub state: Vec<f64>,
}

/// What a batch did: the lane width and how full the lanes were.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BatchStats {
    /// Lanes per lock-step iteration.
    pub lane_width: usize,
    /// Lock-step step attempts (each one: six stages over all lanes).
    pub iterations: u64,
    /// Step attempts of occupied lanes, summed over the iterations
    /// (`lane_attempts / (iterations · lane_width)` is the occupancy).
    pub lane_attempts: u64,
    /// Cases run.
    pub cases: u64,
    /// Right-hand-side evaluations (one per lane and stage) done in the
    /// lanes' own vectorised right-hand side; the others
    /// (`6 · lane_attempts` minus these, plus each case's first one or
    /// two) ran the lane's scalar [`SnakeModel::rhs`].
    pub lane_rhs_evaluations: u64,
}

/// Runs every case that `next` hands out (`(id, case)`, `None` once the
/// queue is empty) in lock-step over `L` lanes (1 to [`MAX_LANES`]), and
/// hands each result to `done` with its id as soon as its lane finishes
/// (in the order the cases end). `max_dim` is the largest
/// [`BatchCase::dimension`] `next` may hand out (smaller systems are padded
/// with exact zeros); a larger case is reported as an error. A set
/// `cancel` ends every running case with [`RunError::Cancelled`] and
/// starts no more.
///
/// The results do not depend on `L` (bit for bit), only the speed does.
/// This is the lane loop only, compiled for the target's baseline
/// instruction set; it is inlined into its caller, so a caller compiled
/// for a wider vector unit (`#[target_feature(enable = "avx2")]`) gets
/// the loop in those instructions. The CPU dispatch (AVX2, AVX-512F, found
/// at run time by [`lane_width`]) is `snake_study::lanes::run_batch`: the
/// core has no `unsafe`.
#[inline(always)]
pub fn run_lanes<const L: usize>(
    max_dim: usize,
    next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
    done: &mut dyn FnMut(usize, LaneResult),
    cancel: Option<&AtomicBool>,
) -> BatchStats {
    const { assert!(L >= 1 && L <= MAX_LANES) };
    Batch::<L>::new(max_dim).run(next, done, cancel)
}

/// One component of every lane.
type V<const L: usize> = [f64; L];

/// The per-lane scalars of a running case.
#[derive(Debug)]
struct Lane {
    id: usize,
    model: SnakeModel,
    options: SolverOptions,
    h_max: f64,
    dim: usize,
    /// Current time (s) and the step to try next (s).
    t: f64,
    h: f64,
    /// PI controller memory and the last attempt's fate.
    err_old: f64,
    last_rejected: bool,
    stats: SolverStats,
    t_end: f64,
    samples: u64,
    /// Start and length (s) of the last accepted step (its dense output
    /// is valid on [t_start, t]).
    dense_t_start: f64,
    dense_h: f64,
    metrics: Option<MetricsAccumulator>,
    start: (f64, f64),
    max_abs_py: f64,
    gravity: f64,
    /// The attempt under way: its step, the controller's proposal before
    /// any cut, whether it lands on the end, the smallest step allowed.
    h_try: f64,
    proposal: f64,
    lands: bool,
    min_step: f64,
}

/// L lanes: the structure-of-arrays state and stages, the continuous
/// extension, and the lanes' scalars.
struct Batch<const L: usize> {
    dim: usize,
    y: Vec<V<L>>,
    y_stage: Vec<V<L>>,
    k: [Vec<V<L>>; 7],
    r: [Vec<V<L>>; 5],
    lanes: Vec<Option<Lane>>,
    /// One lane's state, derivative and a trial pair (gathered columns).
    col_y: Vec<f64>,
    col_f: Vec<f64>,
    col_a: Vec<f64>,
    col_b: Vec<f64>,
    stats: BatchStats,
    /// The queue ran dry: no refills any more.
    drained: bool,
    /// The right-hand side of the covered lanes, in the lanes.
    rhs: LaneRhs<L>,
}

impl<const L: usize> Batch<L> {
    fn new(max_dim: usize) -> Self {
        let v = || vec![[0.0; L]; max_dim];
        Batch {
            dim: max_dim,
            y: v(),
            y_stage: v(),
            k: std::array::from_fn(|_| v()),
            r: std::array::from_fn(|_| v()),
            lanes: (0..L).map(|_| None).collect(),
            col_y: vec![0.0; max_dim],
            col_f: vec![0.0; max_dim],
            col_a: vec![0.0; max_dim],
            col_b: vec![0.0; max_dim],
            stats: BatchStats {
                lane_width: L,
                ..BatchStats::default()
            },
            drained: false,
            rhs: LaneRhs::new(max_dim),
        }
    }

    #[inline(always)]
    fn run(
        mut self,
        next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
        done: &mut dyn FnMut(usize, LaneResult),
        cancel: Option<&AtomicBool>,
    ) -> BatchStats {
        let mut h = [0.0; L];
        let mut err = [0.0; L];
        loop {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                self.drained = true;
                for l in 0..L {
                    if let Some(lane) = self.lanes[l].take() {
                        let time = lane.t;
                        let state = (0..lane.dim).map(|i| self.y[i][l]).collect();
                        self.clear_column(l);
                        done(
                            lane.id,
                            LaneResult {
                                outcome: Err(RunError::Cancelled { time }),
                                stats: lane.stats,
                                time,
                                state,
                            },
                        );
                    }
                }
                return self.stats;
            }
            // Fill the empty lanes, then set up each lane's attempt.
            let mut active = 0;
            for l in 0..L {
                loop {
                    if self.lanes[l].is_none() && !self.fill(l, next, done) {
                        break;
                    }
                    let lane = self.lanes[l].as_mut().expect("filled");
                    match lane.prepare_attempt() {
                        Ok(()) => break,
                        Err(e) => self.finish(l, Err(e), done),
                    }
                }
                h[l] = self.lanes[l].as_ref().map_or(0.0, |lane| lane.h_try);
                active += usize::from(self.lanes[l].is_some());
            }
            if active == 0 {
                return self.stats;
            }
            self.stats.iterations += 1;
            self.stats.lane_attempts += active as u64;
            self.attempt(&h, &mut err);
            for l in 0..L {
                let Some(lane) = self.lanes[l].as_mut() else {
                    continue;
                };
                match lane.conclude(err[l]) {
                    Err(e) => {
                        self.finish(l, Err(e), done);
                        continue;
                    }
                    Ok(false) => continue,
                    Ok(true) => {}
                }
                let h_taken = lane.t - lane.dense_t_start;
                lane.dense_h = h_taken;
                accept_column(&self.y, &self.y_stage, &self.k, &mut self.r, l, h_taken);
                // Move to the step's end (FSAL: f there becomes k₀).
                for i in 0..self.dim {
                    self.y[i][l] = self.y_stage[i][l];
                    self.k[0][i][l] = self.k[6][i][l];
                }
                if let Err(e) = self.after_step(l) {
                    self.finish(l, Err(e), done);
                } else if self.lanes[l]
                    .as_ref()
                    .is_some_and(|lane| lane.t >= lane.t_end)
                {
                    self.finish(l, Ok(()), done);
                }
            }
        }
    }

    /// Loads the next case into the empty lane `l`: its start, f there
    /// and its initial step. Returns `false` once the queue is empty.
    /// A case that fails or ends at once is reported and the next one
    /// taken.
    fn fill(
        &mut self,
        l: usize,
        next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
        done: &mut dyn FnMut(usize, LaneResult),
    ) -> bool {
        loop {
            if self.drained {
                return false;
            }
            let Some((id, case)) = next() else {
                self.drained = true;
                return false;
            };
            self.stats.cases += 1;
            let dim = case.y0.len();
            if dim > self.dim {
                done(
                    id,
                    LaneResult {
                        outcome: Err(RunError::Solver(SolverError::DimensionMismatch {
                            expected: self.dim,
                            found: dim,
                        })),
                        stats: SolverStats::default(),
                        time: case.t0,
                        state: case.y0,
                    },
                );
                continue;
            }
            self.clear_column(l);
            for i in 0..dim {
                self.y[i][l] = case.y0[i];
            }
            let layout = case.model.layout();
            let start = (case.y0[layout.px()], case.y0[layout.py()]);
            let h_max = case.options.max_step.unwrap_or(f64::INFINITY);
            let mut lane = Lane {
                id,
                metrics: case.window.map(|w| {
                    MetricsAccumulator::new(
                        w,
                        case.model.links(),
                        false,
                        case.model.gait().period(),
                    )
                }),
                model: case.model,
                options: case.options,
                h_max,
                dim,
                t: case.t0,
                h: case.options.initial_step.map_or(0.0, |h| h.min(h_max)),
                err_old: 1e-4,
                last_rejected: false,
                stats: SolverStats::default(),
                t_end: case.t_end,
                samples: case.samples,
                dense_t_start: case.t0,
                dense_h: 0.0,
                start,
                max_abs_py: start.1.abs(),
                gravity: case.gravity,
                h_try: 0.0,
                proposal: 0.0,
                lands: false,
                min_step: 0.0,
            };
            if let Some(acc) = lane.metrics.as_mut() {
                acc.start(&mut lane.model, case.t0, &case.y0, &mut |_, _, _| {});
            }
            let lane_model = (!case.scalar_rhs)
                .then(|| LaneModel::of(&lane.model, case.trig).ok())
                .flatten();
            self.lanes[l] = Some(lane);
            self.rhs.set_lane(l, lane_model);
            if case.t0 >= case.t_end {
                self.finish(l, Ok(()), done);
                continue;
            }
            // f(t0, y0): the first step's k₀.
            let lane = self.lanes[l].as_mut().expect("just filled");
            let (y, f) = (&mut self.col_y[..dim], &mut self.col_f[..dim]);
            y.copy_from_slice(&case.y0);
            lane.stats.rhs_evaluations += 1;
            lane.model.rhs(lane.t, y, f);
            if f.iter().any(|v| !v.is_finite()) {
                let time = lane.t;
                self.finish(l, Err(SolverError::NonFiniteState { time }), done);
                continue;
            }
            for i in 0..dim {
                self.k[0][i][l] = f[i];
            }
            if lane.h <= 0.0 {
                lane.h = initial_step(
                    &mut lane.model,
                    lane.t,
                    y,
                    f,
                    &lane.options,
                    Some(lane.t_end),
                    &mut self.col_a[..dim],
                    &mut self.col_b[..dim],
                );
                lane.stats.rhs_evaluations += 1;
            }
            return true;
        }
    }

    /// Zeroes lane `l`'s column everywhere (padding stays exact zeros).
    fn clear_column(&mut self, l: usize) {
        for i in 0..self.dim {
            self.y[i][l] = 0.0;
            self.y_stage[i][l] = 0.0;
            for k in &mut self.k {
                k[i][l] = 0.0;
            }
            for r in &mut self.r {
                r[i][l] = 0.0;
            }
        }
    }

    /// Ends lane `l`'s case (its report on `Ok`) and empties the lane.
    fn finish(
        &mut self,
        l: usize,
        result: Result<(), SolverError>,
        done: &mut dyn FnMut(usize, LaneResult),
    ) {
        let Some(lane) = self.lanes[l].take() else {
            return;
        };
        self.rhs.set_lane(l, None);
        let state: Vec<f64> = (0..lane.dim).map(|i| self.y[i][l]).collect();
        let outcome = match result {
            Ok(()) => {
                let y = &state;
                let metrics = lane.metrics.as_ref().and_then(|acc| {
                    acc.metrics(
                        &lane.model,
                        lane.start,
                        lane.t,
                        y,
                        lane.max_abs_py,
                        lane.gravity,
                    )
                });
                Ok(RunReport {
                    stats: lane.stats,
                    metrics,
                    samples: lane.samples,
                    stopped_at: None,
                })
            }
            Err(e) => Err(RunError::Solver(e)),
        };
        self.clear_column(l);
        done(
            lane.id,
            LaneResult {
                outcome,
                stats: lane.stats,
                time: lane.t,
                state,
            },
        );
    }

    /// One trial step of every lane (`h[l]` its step; 0 for an empty
    /// lane): the six stages, each lane's f at them, and the lanes' scaled
    /// RMS error norms (+∞ where a stage, the candidate or f at it is not
    /// finite).
    #[inline(always)]
    fn attempt(&mut self, h: &V<L>, err: &mut V<L>) {
        let dim = self.dim;
        for stage in 1..7 {
            let (done, rest) = self.k.split_at_mut(stage);
            let (y, y_stage) = (&self.y[..], &mut self.y_stage[..]);
            match stage {
                1 => stage_state::<L, 1>(y, done, &A[1], h, y_stage),
                2 => stage_state::<L, 2>(y, done, &A[2], h, y_stage),
                3 => stage_state::<L, 3>(y, done, &A[3], h, y_stage),
                4 => stage_state::<L, 4>(y, done, &A[4], h, y_stage),
                5 => stage_state::<L, 5>(y, done, &A[5], h, y_stage),
                _ => stage_state::<L, 6>(y, done, &A[6], h, y_stage),
            }
            // The covered lanes at once; stage 7 at t + h exactly (c₇ = 1).
            let mut t_stage = [0.0; L];
            for (l, slot) in self.lanes.iter().enumerate() {
                if let Some(lane) = slot.as_ref() {
                    let hl = lane.h_try;
                    t_stage[l] = if stage == 6 {
                        lane.t + hl
                    } else {
                        lane.t + C[stage] * hl
                    };
                }
            }
            self.rhs
                .evaluate(&t_stage, &self.y_stage[..dim], &mut rest[0][..dim]);
            for (l, slot) in self.lanes.iter_mut().enumerate() {
                let Some(lane) = slot.as_mut() else {
                    continue;
                };
                if self.rhs.covers(l) {
                    continue;
                }
                let n = lane.dim;
                let (ys, f) = (&mut self.col_y[..n], &mut self.col_f[..n]);
                for (i, v) in ys.iter_mut().enumerate() {
                    *v = self.y_stage[i][l];
                }
                lane.model.rhs(t_stage[l], ys, f);
                let k = &mut rest[0];
                for (i, v) in f.iter().enumerate() {
                    k[i][l] = *v;
                }
            }
        }
        self.stats.lane_rhs_evaluations += 6 * self.rhs.count();
        let mut sum = [0.0; L];
        let mut finite = [true; L];
        let mut atol = [0.0; L];
        let mut rtol = [0.0; L];
        for (l, slot) in self.lanes.iter_mut().enumerate() {
            if let Some(lane) = slot.as_mut() {
                lane.stats.rhs_evaluations += 6;
                atol[l] = lane.options.atol;
                rtol[l] = lane.options.rtol;
            } else {
                atol[l] = 1.0;
            }
        }
        error_sums(
            &self.y[..dim],
            &self.y_stage[..dim],
            &self.k,
            h,
            &atol,
            &rtol,
            &mut sum,
            &mut finite,
        );
        for l in 0..L {
            let n = self.lanes[l].as_ref().map_or(1, |lane| lane.dim);
            let e = (sum[l] / n as f64).sqrt();
            err[l] = if finite[l] && !e.is_nan() {
                e
            } else {
                f64::INFINITY
            };
        }
    }

    /// After lane `l`'s accepted step: the largest |py| and the metrics
    /// over the step (from the lane's continuous extension).
    fn after_step(&mut self, l: usize) -> Result<(), SolverError> {
        let lane = self.lanes[l].as_mut().expect("occupied");
        let n = lane.dim;
        let layout = lane.model.layout();
        lane.max_abs_py = lane.max_abs_py.max(self.y[layout.py()][l].abs());
        let Some(acc) = lane.metrics.as_mut() else {
            return Ok(());
        };
        let end = &mut self.col_y[..n];
        for (i, v) in end.iter_mut().enumerate() {
            *v = self.y[i][l];
        }
        let (t0, t1, h) = (lane.dense_t_start, lane.t, lane.dense_h);
        let (y, r) = (&self.y, &self.r);
        acc.add_step(
            &mut lane.model,
            t0,
            t1,
            |t, out| dense_eval(y, r, l, t0, t1, h, t, out),
            end,
            &mut self.col_f[..n],
            &mut |_, _, _| {},
        )
    }
}

impl Lane {
    /// The head of one attempt of the scalar stepper's loop: the step
    /// budget, the smallest step, the controller's proposal and the
    /// landing on the end time.
    fn prepare_attempt(&mut self) -> Result<(), SolverError> {
        if self.stats.accepted_steps + self.stats.rejected_steps >= self.options.max_steps {
            return Err(SolverError::StepBudgetExhausted {
                time: self.t,
                max_steps: self.options.max_steps,
                method: Method::Dopri5,
            });
        }
        let h_max = self.h_max;
        self.min_step = 10.0 * (next_up(self.t.abs()) - self.t.abs());
        self.proposal = self.h.min(h_max);
        let mut h = self.proposal;
        self.lands = false;
        let limit = self.t_end;
        if self.t + 1.01 * h >= limit {
            let remaining = limit - self.t;
            let slack = LANDING_SLACK * h_max + 4.0 * f64::EPSILON * limit.abs();
            if remaining <= h_max + slack {
                h = remaining;
                self.lands = true;
            } else {
                h = 0.5 * remaining;
            }
        }
        if h < self.min_step && !self.lands {
            return Err(SolverError::StepSizeTooSmall {
                time: self.t,
                step: h,
            });
        }
        self.h_try = h;
        Ok(())
    }

    /// The tail of the attempt: the controller after an acceptance (the
    /// lane's time moves to the step's end; its start is kept in
    /// `dense_t_start`; `Ok(true)`) or a rejection (`Ok(false)`, or the
    /// error when the step cannot shrink).
    fn conclude(&mut self, err: f64) -> Result<bool, SolverError> {
        let h = self.h_try;
        let h_max = self.h_max;
        if err <= 1.0 {
            let h_new = next_after_accept(
                self.options.controller,
                h,
                err,
                &mut self.err_old,
                self.last_rejected,
                self.proposal,
            );
            self.last_rejected = false;
            self.stats.accepted_steps += 1;
            let t_new = if self.lands {
                self.t_end
            } else {
                step_end(self.t, h, h_max)
            };
            self.dense_t_start = self.t;
            self.t = t_new;
            self.h = h_new.min(h_max);
            return Ok(true);
        }
        self.stats.rejected_steps += 1;
        self.last_rejected = true;
        if err.is_infinite() {
            self.h = h * FAC_MIN;
            if self.h < self.min_step {
                return Err(SolverError::NonFiniteState { time: self.t });
            }
        } else {
            self.h = retry_after_reject(self.options.controller, h, err);
        }
        Ok(false)
    }
}

/// Each lane's y + h Σ_(j<S) a_j k_j into `out`, the sum taken from 0 in
/// the order j = 0, 1, … (the scalar stepper's rounding, lane by lane).
#[inline(always)]
fn stage_state<const L: usize, const S: usize>(
    y: &[V<L>],
    k: &[Vec<V<L>>],
    a: &[f64; 7],
    h: &V<L>,
    out: &mut [V<L>],
) {
    let dim = y.len();
    let k: [&[V<L>]; S] = std::array::from_fn(|j| &k[j][..dim]);
    let out = &mut out[..dim];
    for i in 0..dim {
        let mut acc = [0.0; L];
        for j in 0..S {
            let kj = &k[j][i];
            for l in 0..L {
                acc[l] += a[j] * kj[l];
            }
        }
        for l in 0..L {
            out[i][l] = y[i][l] + h[l] * acc[l];
        }
    }
}

/// Each lane's Σ_i (h e_i / (atol + rtol max(|y_i|, |ŷ_i|)))² with
/// e_i = Σ_j E_j k_j,i, in the order i = 0, 1, … (the scalar stepper's),
/// and whether the candidate and f at it are finite.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn error_sums<const L: usize>(
    y: &[V<L>],
    y_stage: &[V<L>],
    k: &[Vec<V<L>>; 7],
    h: &V<L>,
    atol: &V<L>,
    rtol: &V<L>,
    sum: &mut V<L>,
    finite: &mut [bool; L],
) {
    let dim = y.len();
    let k: [&[V<L>]; 7] = std::array::from_fn(|j| &k[j][..dim]);
    for i in 0..dim {
        let mut e = [0.0; L];
        for j in 0..7 {
            let kj = &k[j][i];
            for l in 0..L {
                e[l] += E[j] * kj[l];
            }
        }
        for l in 0..L {
            finite[l] &= y_stage[i][l].is_finite() & k[6][i][l].is_finite();
            let scale = atol[l] + rtol[l] * y[i][l].abs().max(y_stage[i][l].abs());
            let r = h[l] * e[l] / scale;
            sum[l] += r * r;
        }
    }
}

/// The continuous extension of lane `l`'s accepted step of length `h`
/// (Hairer's `CONTD5` coefficients r₁…r₅), formed from its start `y`, end
/// `y_stage` and stages as the scalar stepper forms it.
#[inline(always)]
fn accept_column<const L: usize>(
    y: &[V<L>],
    y_stage: &[V<L>],
    k: &[Vec<V<L>>; 7],
    r: &mut [Vec<V<L>>; 5],
    l: usize,
    h: f64,
) {
    for i in 0..y.len() {
        let (y0, y1) = (y[i][l], y_stage[i][l]);
        let (k_start, k_end) = (k[0][i][l], k[6][i][l]);
        let dy = y1 - y0;
        let bspl = h * k_start - dy;
        r[0][i][l] = y0;
        r[1][i][l] = dy;
        r[2][i][l] = bspl;
        r[3][i][l] = dy - h * k_end - bspl;
        r[4][i][l] = h
            * (DENSE[0] * k_start
                + DENSE[2] * k[2][i][l]
                + DENSE[3] * k[3][i][l]
                + DENSE[4] * k[4][i][l]
                + DENSE[5] * k[5][i][l]
                + DENSE[6] * k_end);
    }
}

/// Lane `l`'s continuous extension at `t` on its last step [t0, t1] of
/// length `h` (the end state is `y`'s column), with the scalar stepper's
/// rules at and just outside the ends.
#[allow(clippy::too_many_arguments)]
fn dense_eval<const L: usize>(
    y: &[V<L>],
    r: &[Vec<V<L>>; 5],
    l: usize,
    t0: f64,
    t1: f64,
    h: f64,
    t: f64,
    out: &mut [f64],
) -> Result<(), SolverError> {
    let n = out.len();
    let end = |out: &mut [f64]| {
        for (i, v) in out.iter_mut().enumerate() {
            *v = y[i][l];
        }
    };
    let start = |out: &mut [f64]| {
        for (i, v) in out.iter_mut().enumerate() {
            *v = r[0][i][l];
        }
    };
    if t == t1 {
        end(out);
        return Ok(());
    }
    if t == t0 {
        start(out);
        return Ok(());
    }
    let slack = 4.0 * f64::EPSILON * t0.abs().max(t1.abs());
    if !(t >= t0 - slack && t <= t1 + slack) {
        return Err(SolverError::OutsideLastStep {
            requested: t,
            start: t0,
            end: t1,
        });
    }
    if t > t1 {
        end(out);
        return Ok(());
    }
    if t < t0 || h == 0.0 {
        start(out);
        return Ok(());
    }
    let theta = (t - t0) / h;
    let theta1 = 1.0 - theta;
    for i in 0..n {
        let [r1, r2, r3, r4, r5] = [r[0][i][l], r[1][i][l], r[2][i][l], r[3][i][l], r[4][i][l]];
        out[i] = r1 + theta * (r2 + theta1 * (r3 + theta * (r4 + theta1 * r5)));
    }
    Ok(())
}
