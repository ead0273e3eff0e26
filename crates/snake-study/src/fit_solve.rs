//! The fit itself: the residual vector of a [`FitSpec`], its
//! finite-difference Jacobian run in parallel, Levenberg–Marquardt with
//! bounds in the scaled parameter space, an optional CMA-ES first stage,
//! the reweighting of columns whose noise is estimated, and the
//! uncertainty of the estimates from the Jacobian at the optimum.
//!
//! **Scaled space.** Every estimated quantity j lives in uⱼ ∈ [0, 1]:
//! linear in the value between `min` and `max`, or in its logarithm with
//! `scale = "log"` (as the optimisation file's search box). The bounds are
//! the box; Levenberg–Marquardt steps are clipped into it, and a quantity
//! on a bound whose gradient points outwards is held there (it leaves the
//! step's linear system; it is reported `at_bound`, without an error bar).
//!
//! **Residuals.** For fitted column c and a measured sample at data time
//! tₖ present in the data, dₖ = y_meas − y_sim(tₖ − offset), read from the
//! integrator's continuous extension at exactly that time (no resampling);
//! an angle's difference is wrapped into (−π, π]. The weighted residual is
//! rₖ = dₖ/σ_c (noise given or estimated) or √w_c·dₖ (weights).
//!
//! **Jacobian.** Forward differences in u with step h = 1e-5 (backwards
//! on the upper bound), the k + 1 simulations run in parallel on the
//! caller's pool. The solver runs with the fit's tolerances (rtol 1e-8,
//! atol 1e-10 unless the scenario or `[fit]` says tighter or otherwise),
//! so the simulation's own error (≈ rtol) stays far below h × the
//! sensitivity.
//!
//! **Levenberg–Marquardt** (Moré 1978, with Nielsen's damping update):
//! (JᵀJ + λ D) δ = −Jᵀr, D the running maximum of diag(JᵀJ); a step is
//! accepted when it lowers ½‖r‖²; λ shrinks by max(1/3, 1 − (2ρ − 1)³)
//! on success and doubles (then quadruples …) on failure. It stops when
//! the relative decrease of the cost is below 1e-12, the step below 1e-10
//! (in u), the projected gradient is zero, or after `max_iterations`.
//!
//! **Uncertainty.** At the optimum, C_u = s² (JᵀJ)⁻¹ over the free
//! quantities, mapped to the parameters' units by the derivative of the
//! scaling (C = G C_u G, G = diag(dθ/du)); standard errors are √diag C,
//! correlations C_ij/√(C_ii C_jj), 95 % intervals ±1.96 standard errors
//! (in ln θ for a log-scaled parameter, so they stay positive). With
//! `noise` given, s² = 1 (σ known; the reduced χ² is reported); otherwise
//! s² = Σr²/(N − p). These are the usual asymptotic (linearised) errors:
//! they assume independent Gaussian noise of the stated or estimated σ
//! per column, a model that can represent the data, and a cost that is
//! close to quadratic within a few standard errors.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use snake_cmaes::{CmaEs, Fitness, Options};
use snake_core::{Observation, SampleSink, Simulation};
use snake_io::record::column_count;

use crate::fit::{ColumnKind, FitSpec, TimeOffset, Weighting};
use crate::{format_number, Error};
use snake_io::record::TableRow;
use snake_scenario::FromScenario;

/// Forward-difference step in the scaled space.
pub const FD_STEP: f64 = 1e-5;
/// The normal quantile of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;
/// Most rounds of reweighting (estimated noise).
const MAX_ROUNDS: usize = 6;

/// One fitted column's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnFit {
    /// Column name.
    pub name: String,
    /// The data's unit of the column.
    pub unit: String,
    /// Samples present.
    pub samples: usize,
    /// Root mean square of the residuals at the optimum (data unit).
    pub rms: f64,
    /// The σ used (data unit): given, estimated, or None with weights.
    pub sigma: Option<f64>,
    /// Whether σ was estimated from the residuals.
    pub sigma_estimated: bool,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    /// The estimated quantities (parameter keys, then `time_offset`).
    pub names: Vec<String>,
    /// Their start values.
    pub start: Vec<f64>,
    /// Their bounds (min, max) and whether each is log-scaled.
    pub bounds: Vec<(f64, f64, bool)>,
    /// The estimates.
    pub estimates: Vec<f64>,
    /// Standard errors (None: on a bound, or not identifiable).
    pub std_errors: Vec<Option<f64>>,
    /// 95 % intervals (None where there is no standard error).
    pub intervals: Vec<Option<(f64, f64)>>,
    /// Correlation matrix (None where there is no standard error).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Held on a bound at the optimum.
    pub at_bound: Vec<bool>,
    /// Per column.
    pub columns: Vec<ColumnFit>,
    /// N: measured values fitted.
    pub samples: usize,
    /// N − p (p: the free quantities).
    pub dof: usize,
    /// ½ Σ r² (weighted) at the optimum.
    pub cost: f64,
    /// s² used for the covariance (1 with noise given).
    pub s2: f64,
    /// Σ r²/(N − p) (the reduced χ² with noise given).
    pub reduced_chi2: f64,
    /// Condition number of the scaled JᵀJ at the optimum.
    pub condition: f64,
    /// Simulations run (all stages).
    pub simulations: u64,
    /// Levenberg–Marquardt iterations (all rounds).
    pub iterations: u64,
    /// Rounds of reweighting.
    pub rounds: usize,
    /// Why the last Levenberg–Marquardt round stopped.
    pub termination: String,
    /// The weighting used.
    pub weighting: Weighting,
}

/// What the progress callback sees.
#[derive(Debug)]
pub struct FitProgress<'a> {
    /// `cmaes` or `lm`.
    pub stage: &'static str,
    /// Iteration of the stage (generation for CMA-ES).
    pub iteration: u64,
    /// Simulations so far.
    pub simulations: u64,
    /// ½ Σ r² of the current point.
    pub cost: f64,
    /// The current values (names as [`FitResult::names`]).
    pub values: &'a [f64],
}

/// Collects the fitted columns' values of every sample.
struct Pick<'a> {
    indices: &'a [usize],
    row: Vec<f64>,
    out: Vec<f64>,
}

impl SampleSink for Pick<'_> {
    type Error = std::convert::Infallible;
    fn sample(&mut self, observation: &Observation) -> Result<(), Self::Error> {
        for (slot, v) in self.row.iter_mut().zip(observation.row_values()) {
            *slot = v;
        }
        for &i in self.indices {
            self.out.push(self.row[i]);
        }
        Ok(())
    }
}

/// Wraps an angle difference into (−π, π].
fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let w = a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// The residual problem of a fit.
pub(crate) struct Problem<'a> {
    spec: &'a FitSpec,
    /// (column, sample) of every present measured value, column-major.
    entries: Vec<(usize, usize)>,
    indices: Vec<usize>,
    simulations: AtomicU64,
    cancel: &'a AtomicBool,
}

impl<'a> Problem<'a> {
    pub(crate) fn new(spec: &'a FitSpec, cancel: &'a AtomicBool) -> Problem<'a> {
        let mut entries = Vec::new();
        for (c, column) in spec.data.values.iter().enumerate() {
            for (k, v) in column.iter().enumerate() {
                if !v.is_nan() {
                    entries.push((c, k));
                }
            }
        }
        Problem {
            spec,
            entries,
            indices: spec.columns.iter().map(|c| c.index).collect(),
            simulations: AtomicU64::new(0),
            cancel,
        }
    }

    /// Number of estimated quantities.
    fn dim(&self) -> usize {
        self.spec.parameters.len() + usize::from(self.spec.estimates_offset())
    }

    /// The value of quantity j at scaled coordinate u.
    fn value(&self, j: usize, u: f64) -> f64 {
        match self.spec.parameters.get(j) {
            Some(p) => p.value(u),
            None => match self.spec.time_offset {
                TimeOffset::Estimate { min, max, .. } => {
                    (min + u.clamp(0.0, 1.0) * (max - min)).clamp(min, max)
                }
                TimeOffset::Given(t) => t,
            },
        }
    }

    fn values(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .enumerate()
            .map(|(j, &x)| self.value(j, x))
            .collect()
    }

    /// The scaled coordinate of a value.
    fn unit(&self, j: usize, x: f64) -> f64 {
        match self.spec.parameters.get(j) {
            Some(p) => p.unit(x),
            None => match self.spec.time_offset {
                TimeOffset::Estimate { min, max, .. } => ((x - min) / (max - min)).clamp(0.0, 1.0),
                TimeOffset::Given(_) => 0.0,
            },
        }
    }

    /// dθ/du of quantity j at value x.
    fn slope(&self, j: usize, x: f64) -> f64 {
        match self.spec.parameters.get(j) {
            Some(p) if p.log => x * (p.max.ln() - p.min.ln()),
            Some(p) => p.max - p.min,
            None => match self.spec.time_offset {
                TimeOffset::Estimate { min, max, .. } => max - min,
                TimeOffset::Given(_) => 0.0,
            },
        }
    }

    fn offset(&self, values: &[f64]) -> f64 {
        match self.spec.time_offset {
            TimeOffset::Given(t) => t,
            TimeOffset::Estimate { .. } => values[self.spec.parameters.len()],
        }
    }

    /// The simulated fitted columns at data times `times` for `values`:
    /// `out[k * columns + c]` (SI units).
    pub(crate) fn simulate(&self, values: &[f64], times: &[f64]) -> Result<Vec<f64>, String> {
        let offset = self.offset(values);
        let sim_times: Vec<f64> = times.iter().map(|t| t - offset).collect();
        let scenario = self
            .spec
            .keys
            .scenario(&values[..self.spec.parameters.len()], 0)?;
        let valid = scenario
            .to_valid(&self.spec.source)
            .map_err(|e| e.to_string())?;
        let mut sim = Simulation::from_scenario(&valid).map_err(|e| e.to_string())?;
        let links = scenario.robot.links as usize;
        let mut sink = Pick {
            indices: &self.indices,
            row: vec![0.0; column_count(links)],
            out: Vec::with_capacity(sim_times.len() * self.indices.len()),
        };
        self.simulations.fetch_add(1, Ordering::Relaxed);
        let report = sim
            .run_cancellable(&sim_times[..], None, &mut sink, Some(self.cancel))
            .map_err(|e| format!("the simulation failed: {e}"))?;
        if report.samples as usize != sim_times.len() {
            return Err(format!(
                "the simulation stopped at t = {} s, before the last measured sample",
                format_number(report.stopped_at.unwrap_or(f64::NAN))
            ));
        }
        Ok(sink.out)
    }

    /// d = measured − simulated for every present value (SI; angles
    /// wrapped), at scaled point u.
    fn differences(&self, u: &[f64]) -> Result<Vec<f64>, String> {
        let values = self.values(u);
        let sim = self.simulate(&values, &self.spec.data.times)?;
        let m = self.indices.len();
        Ok(self
            .entries
            .iter()
            .map(|&(c, k)| {
                let d = self.spec.data.values[c][k] - sim[k * m + c];
                if self.spec.columns[c].kind == ColumnKind::Angle {
                    wrap(d)
                } else {
                    d
                }
            })
            .collect())
    }

    /// The Jacobian of d at u (N × n, column j = ∂d/∂uⱼ), its n
    /// simulations run in parallel on `pool`.
    fn jacobian(
        &self,
        pool: &rayon::ThreadPool,
        u: &[f64],
        d: &[f64],
    ) -> Result<DMatrix<f64>, String> {
        let n = self.dim();
        let columns: Vec<Result<Vec<f64>, String>> = pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|j| {
                    let h = if u[j] + FD_STEP <= 1.0 {
                        FD_STEP
                    } else {
                        -FD_STEP
                    };
                    let mut v = u.to_vec();
                    v[j] += h;
                    let dj = self.differences(&v)?;
                    Ok(dj.iter().zip(d).map(|(a, b)| (a - b) / h).collect())
                })
                .collect()
        });
        let mut jac = DMatrix::zeros(d.len(), n);
        for (j, col) in columns.into_iter().enumerate() {
            let col = col?;
            jac.set_column(j, &DVector::from_vec(col));
        }
        Ok(jac)
    }
}

/// ½ Σ (w_c d)².
fn cost(weights: &[f64], d: &[f64]) -> f64 {
    0.5 * d
        .iter()
        .zip(weights)
        .map(|(x, w)| (x * w) * (x * w))
        .sum::<f64>()
}

/// One Levenberg–Marquardt run from u (with d and J there); returns the
/// termination reason. `u`, `d`, `jd` hold the final point.
#[allow(clippy::too_many_arguments)]
fn levenberg_marquardt(
    problem: &Problem,
    pool: &rayon::ThreadPool,
    weights: &[f64],
    u: &mut Vec<f64>,
    d: &mut Vec<f64>,
    jd: &mut DMatrix<f64>,
    max_iterations: u64,
    iterations: &mut u64,
    progress: &mut dyn FnMut(&FitProgress),
) -> Result<String, Error> {
    let n = u.len();
    let w = DVector::from_column_slice(weights);
    let mut f = cost(weights, d);
    let mut lambda: Option<f64> = None;
    let mut nu = 2.0;
    let mut scale = vec![0.0f64; n];
    let fail = |m: String| Error::runtime(format!("{}: {m}", problem.spec.source));
    for _ in 0..max_iterations {
        if problem.cancel.load(Ordering::Relaxed) {
            return Err(Error::interrupted("interrupted; the fit was stopped"));
        }
        *iterations += 1;
        if f == 0.0 {
            return Ok("zero residual".into());
        }
        // J of the weighted residuals, gradient and normal matrix.
        let mut jr = jd.clone();
        for (i, mut row) in jr.row_iter_mut().enumerate() {
            row *= w[i];
        }
        let r = DVector::from_iterator(d.len(), d.iter().zip(weights).map(|(x, w)| x * w));
        let g = jr.transpose() * &r;
        let a = jr.transpose() * &jr;
        for j in 0..n {
            scale[j] = scale[j].max(a[(j, j)]).max(f64::MIN_POSITIVE);
        }
        // Free quantities: not held on a bound by an outward gradient.
        let free: Vec<usize> = (0..n)
            .filter(|&j| !((u[j] <= 0.0 && g[j] > 0.0) || (u[j] >= 1.0 && g[j] < 0.0)))
            .collect();
        if free.is_empty() || free.iter().all(|&j| g[j] == 0.0) {
            return Ok("gradient zero".into());
        }
        // D already carries the scale of JᵀJ: λ is dimensionless.
        let mut lam = *lambda.get_or_insert(1e-3);
        loop {
            let k = free.len();
            let mut m = DMatrix::zeros(k, k);
            let mut rhs = DVector::zeros(k);
            for (a_i, &i) in free.iter().enumerate() {
                rhs[a_i] = -g[i];
                for (b_i, &j) in free.iter().enumerate() {
                    m[(a_i, b_i)] = a[(i, j)];
                }
                m[(a_i, a_i)] += lam * scale[i];
            }
            let Some(delta) = m.cholesky().map(|c| c.solve(&rhs)) else {
                lam *= nu;
                nu *= 2.0;
                if lam > 1e30 {
                    return Ok("no further progress (singular system)".into());
                }
                continue;
            };
            let mut trial = u.clone();
            for (a_i, &i) in free.iter().enumerate() {
                trial[i] = (u[i] + delta[a_i]).clamp(0.0, 1.0);
            }
            let step = DVector::from_iterator(n, trial.iter().zip(u.iter()).map(|(a, b)| a - b));
            let step_norm = step.amax();
            if step_norm <= 1e-10 {
                return Ok("step below 1e-10 (scaled)".into());
            }
            let predicted = -(g.dot(&step) + 0.5 * step.dot(&(&a * &step)));
            let outcome = problem.differences(&trial);
            let accepted = match outcome {
                Ok(d_new) => {
                    let f_new = cost(weights, &d_new);
                    let rho = if predicted > 0.0 {
                        (f - f_new) / predicted
                    } else {
                        -1.0
                    };
                    if f_new < f && rho > 1e-4 {
                        let decrease = f - f_new;
                        *u = trial;
                        *d = d_new;
                        let previous = f;
                        f = f_new;
                        lam *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                        nu = 2.0;
                        *jd = problem.jacobian(pool, u, d).map_err(fail)?;
                        progress(&FitProgress {
                            stage: "lm",
                            iteration: *iterations,
                            simulations: problem.simulations.load(Ordering::Relaxed),
                            cost: f,
                            values: &problem.values(u),
                        });
                        if decrease <= 1e-12 * previous {
                            return Ok("relative decrease of the cost below 1e-12".into());
                        }
                        true
                    } else {
                        false
                    }
                }
                Err(_) => false,
            };
            if accepted {
                break;
            }
            lam *= nu;
            nu *= 2.0;
            if lam > 1e30 {
                return Ok("no further progress (damping at its limit)".into());
            }
        }
        lambda = Some(lam);
    }
    Ok(format!("max_iterations ({max_iterations}) reached"))
}

/// The per-column σ from residuals d (SI), with p quantities fitted.
fn column_sigmas(problem: &Problem, d: &[f64], p: usize) -> Vec<f64> {
    let m = problem.spec.columns.len();
    let mut ss = vec![0.0; m];
    let mut count = vec![0usize; m];
    for (&(c, _), x) in problem.entries.iter().zip(d) {
        ss[c] += x * x;
        count[c] += 1;
    }
    let total = problem.entries.len() as f64;
    (0..m)
        .map(|c| {
            let nc = count[c] as f64;
            // The column's share of the p degrees of freedom.
            let dof = (nc - p as f64 * nc / total).max(1.0);
            let scale = problem.spec.data.values[c]
                .iter()
                .filter(|v| !v.is_nan())
                .map(|v| v * v)
                .sum::<f64>()
                / nc.max(1.0);
            let floor = 1e-12 * scale.sqrt() + 1e-300;
            (ss[c] / dof).sqrt().max(floor)
        })
        .collect()
}

/// Runs the fit of `spec` on `pool`: optional CMA-ES stage, then
/// Levenberg–Marquardt (rounds of reweighting when the noise is
/// estimated), then the uncertainty at the optimum. `progress` is called
/// after every generation and every accepted step; a set `cancel` stops it
/// (error of kind `Interrupted`).
pub fn run_fit(
    pool: &rayon::ThreadPool,
    spec: &FitSpec,
    progress: &mut dyn FnMut(&FitProgress),
    cancel: &AtomicBool,
) -> Result<FitResult, Error> {
    let problem = Problem::new(spec, cancel);
    let n = problem.dim();
    let fail = |m: String| Error::runtime(format!("{}: {m}", spec.source));
    let interrupted = || Error::interrupted("interrupted; the fit was stopped");
    let mut start = spec.start.clone();
    if let TimeOffset::Estimate { start: s, .. } = spec.time_offset {
        start.push(s);
    }
    let mut u: Vec<f64> = (0..n).map(|j| problem.unit(j, start[j])).collect();
    let mut d = problem.differences(&u).map_err(|m| {
        if cancel.load(Ordering::Relaxed) {
            interrupted()
        } else {
            fail(format!("at the start: {m}"))
        }
    })?;
    let entry_column: Vec<usize> = problem.entries.iter().map(|&(c, _)| c).collect();
    let expand =
        |per_column: &[f64]| -> Vec<f64> { entry_column.iter().map(|&c| per_column[c]).collect() };
    let mut sigmas: Vec<f64> = match spec.weighting {
        Weighting::Noise => spec
            .columns
            .iter()
            .map(|c| c.noise.unwrap_or(1.0))
            .collect(),
        Weighting::Weights => spec
            .columns
            .iter()
            .map(|c| 1.0 / c.weight.unwrap_or(1.0).sqrt())
            .collect(),
        // The start's residuals set the first round's scale of each column.
        Weighting::Estimated => column_sigmas(&problem, &d, 0),
    };
    let mut weights = expand(&sigmas.iter().map(|s| 1.0 / s).collect::<Vec<_>>());

    // Optional global stage.
    if let Some(budget) = spec.settings.cmaes_evaluations {
        let mut options = Options::new(u.clone(), 0.3);
        options.bounds = Some(vec![(0.0, 1.0); n]);
        options.seed = spec.settings.seed;
        options.max_evaluations = Some(budget);
        let mut es = CmaEs::new(options)
            .map_err(|e| Error::input(format!("{}: [fit]: {e}", spec.source)))?;
        let mut best = (cost(&weights, &d), u.clone());
        while es.stop().is_none() {
            if cancel.load(Ordering::Relaxed) {
                return Err(interrupted());
            }
            let xs = es.ask();
            if xs.is_empty() {
                break;
            }
            let costs: Vec<Fitness> = pool.install(|| {
                xs.par_iter()
                    .map(|x| match problem.differences(x) {
                        Ok(dx) => Fitness::from(cost(&weights, &dx)),
                        Err(_) => Fitness::Failed,
                    })
                    .collect()
            });
            if cancel.load(Ordering::Relaxed) {
                return Err(interrupted());
            }
            for (x, c) in xs.iter().zip(&costs) {
                if let Some(v) = c.value() {
                    if v < best.0 {
                        best = (v, x.clone());
                    }
                }
            }
            let report = es
                .tell_fitness(&xs, &costs)
                .map_err(|e| fail(format!("CMA-ES: {e}")))?;
            progress(&FitProgress {
                stage: "cmaes",
                iteration: report.generation,
                simulations: problem.simulations.load(Ordering::Relaxed),
                cost: best.0,
                values: &problem.values(&best.1),
            });
        }
        u = best.1;
        d = problem.differences(&u).map_err(fail)?;
    }

    let mut jd = problem.jacobian(pool, &u, &d).map_err(|m| {
        if cancel.load(Ordering::Relaxed) {
            interrupted()
        } else {
            fail(m)
        }
    })?;
    let mut iterations = 0;
    let mut termination = String::new();
    let mut rounds = 0;
    for round in 0..MAX_ROUNDS {
        rounds = round + 1;
        termination = levenberg_marquardt(
            &problem,
            pool,
            &weights,
            &mut u,
            &mut d,
            &mut jd,
            spec.settings.max_iterations,
            &mut iterations,
            progress,
        )
        .map_err(|e| {
            if cancel.load(Ordering::Relaxed) {
                interrupted()
            } else {
                e
            }
        })?;
        if spec.weighting != Weighting::Estimated {
            break;
        }
        let new = column_sigmas(&problem, &d, n);
        let change = new
            .iter()
            .zip(&sigmas)
            .map(|(a, b)| (a / b - 1.0).abs())
            .fold(0.0, f64::max);
        sigmas = new;
        weights = expand(&sigmas.iter().map(|s| 1.0 / s).collect::<Vec<_>>());
        if change < 1e-3 {
            break;
        }
    }
    if cancel.load(Ordering::Relaxed) {
        return Err(interrupted());
    }
    Ok(uncertainty(
        &problem,
        spec,
        &u,
        &d,
        &jd,
        &weights,
        &sigmas,
        iterations,
        rounds,
        termination,
    ))
}

#[allow(clippy::too_many_arguments)]
fn uncertainty(
    problem: &Problem,
    spec: &FitSpec,
    u: &[f64],
    d: &[f64],
    jd: &DMatrix<f64>,
    weights: &[f64],
    sigmas: &[f64],
    iterations: u64,
    rounds: usize,
    termination: String,
) -> FitResult {
    let n = u.len();
    let nres = d.len();
    let mut jr = jd.clone();
    for (i, mut row) in jr.row_iter_mut().enumerate() {
        row *= weights[i];
    }
    let r = DVector::from_iterator(nres, d.iter().zip(weights).map(|(x, w)| x * w));
    let g = jr.transpose() * &r;
    let a = jr.transpose() * &jr;
    let at_bound: Vec<bool> = (0..n)
        .map(|j| (u[j] <= 0.0 && g[j] > 0.0) || (u[j] >= 1.0 && g[j] < 0.0))
        .collect();
    let free: Vec<usize> = (0..n).filter(|&j| !at_bound[j]).collect();
    let k = free.len();
    let ssr = r.norm_squared();
    let dof = nres.saturating_sub(k).max(1);
    let reduced_chi2 = ssr / dof as f64;
    let s2 = if spec.weighting == Weighting::Noise {
        1.0
    } else {
        reduced_chi2
    };
    let values = problem.values(u);
    let mut std_errors = vec![None; n];
    let mut correlation = vec![vec![None; n]; n];
    let mut condition = f64::INFINITY;
    if k > 0 {
        // Equilibrate, then invert through the eigendecomposition.
        let dscale: Vec<f64> = free.iter().map(|&j| a[(j, j)].sqrt()).collect();
        if dscale.iter().all(|s| *s > 0.0 && s.is_finite()) {
            let mut m = DMatrix::zeros(k, k);
            for (ai, &i) in free.iter().enumerate() {
                for (bi, &j) in free.iter().enumerate() {
                    m[(ai, bi)] = a[(i, j)] / (dscale[ai] * dscale[bi]);
                }
            }
            let eig = m.clone().symmetric_eigen();
            let max = eig.eigenvalues.amax();
            let min = eig
                .eigenvalues
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            condition = if min > 0.0 { max / min } else { f64::INFINITY };
            if min > 1e-14 * max {
                let inv_diag = DMatrix::from_diagonal(&eig.eigenvalues.map(|e| 1.0 / e));
                let minv = &eig.eigenvectors * inv_diag * eig.eigenvectors.transpose();
                let minv = (&minv + minv.transpose()) * 0.5;
                let mut cov = DMatrix::zeros(k, k);
                for ai in 0..k {
                    for bi in 0..k {
                        let cu = s2 * minv[(ai, bi)] / (dscale[ai] * dscale[bi]);
                        let (i, j) = (free[ai], free[bi]);
                        cov[(ai, bi)] =
                            cu * problem.slope(i, values[i]) * problem.slope(j, values[j]);
                    }
                }
                for (ai, &i) in free.iter().enumerate() {
                    let v = cov[(ai, ai)];
                    if v.is_finite() && v >= 0.0 {
                        std_errors[i] = Some(v.sqrt());
                    }
                }
                for (ai, &i) in free.iter().enumerate() {
                    for (bi, &j) in free.iter().enumerate() {
                        let c = cov[(ai, bi)] / (cov[(ai, ai)] * cov[(bi, bi)]).sqrt();
                        if c.is_finite() {
                            correlation[i][j] = Some(c.clamp(-1.0, 1.0));
                        }
                    }
                }
            }
        }
    }
    let intervals = (0..n)
        .map(|j| {
            let se = std_errors[j]?;
            let x = values[j];
            let log = spec.parameters.get(j).is_some_and(|p| p.log);
            Some(if log && x > 0.0 {
                let s = se / x;
                (x * (-Z95 * s).exp(), x * (Z95 * s).exp())
            } else {
                (x - Z95 * se, x + Z95 * se)
            })
        })
        .collect();
    // Per column.
    let m = spec.columns.len();
    let mut ss = vec![0.0; m];
    let mut count = vec![0usize; m];
    for (&(c, _), x) in problem.entries.iter().zip(d) {
        ss[c] += x * x;
        count[c] += 1;
    }
    let columns = spec
        .columns
        .iter()
        .enumerate()
        .map(|(c, col)| ColumnFit {
            name: col.name.clone(),
            unit: col.unit.clone(),
            samples: count[c],
            rms: (ss[c] / count[c].max(1) as f64).sqrt() / col.to_si,
            sigma: match spec.weighting {
                Weighting::Weights => None,
                _ => Some(sigmas[c] / col.to_si),
            },
            sigma_estimated: spec.weighting == Weighting::Estimated,
        })
        .collect();
    let mut start = spec.start.clone();
    let mut bounds: Vec<(f64, f64, bool)> = spec
        .parameters
        .iter()
        .map(|p| (p.min, p.max, p.log))
        .collect();
    if let TimeOffset::Estimate { min, max, start: s } = spec.time_offset {
        start.push(s);
        bounds.push((min, max, false));
    }
    FitResult {
        names: spec.names(),
        start,
        bounds,
        estimates: values,
        std_errors,
        intervals,
        correlation,
        at_bound,
        columns,
        samples: nres,
        dof,
        cost: 0.5 * ssr,
        s2,
        reduced_chi2,
        condition,
        simulations: problem.simulations.load(Ordering::Relaxed),
        iterations,
        rounds,
        termination,
        weighting: spec.weighting,
    }
}

/// The fitted (or any) values' simulated columns at data times `times`
/// (data units, `out[c][k]`), e.g. for a figure: `values` as
/// [`FitResult::estimates`].
pub fn simulate_columns(
    spec: &FitSpec,
    values: &[f64],
    times: &[f64],
) -> Result<Vec<Vec<f64>>, Error> {
    spec.check_values(values)?;
    let cancel = AtomicBool::new(false);
    let problem = Problem::new(spec, &cancel);
    let offset = problem.offset(values);
    let times: Vec<f64> = times.iter().copied().filter(|t| *t >= offset).collect();
    if times.is_empty() {
        return Ok(vec![Vec::new(); spec.columns.len()]);
    }
    let flat = problem
        .simulate(values, &times)
        .map_err(|m| Error::runtime(format!("{}: {m}", spec.source)))?;
    let m = spec.columns.len();
    Ok((0..m)
        .map(|c| {
            (0..times.len())
                .map(|k| flat[k * m + c] / spec.columns[c].to_si)
                .collect()
        })
        .collect())
}

impl FitResult {
    /// The estimates CSV header: `key, estimate, std_error, ci_low,
    /// ci_high, start, min, max, scale, at_bound`, then `corr_KEY` for
    /// every estimated quantity.
    pub fn header(&self) -> Vec<String> {
        let mut h: Vec<String> = [
            "key",
            "estimate",
            "std_error",
            "ci_low",
            "ci_high",
            "start",
            "min",
            "max",
            "scale",
            "at_bound",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        h.extend(self.names.iter().map(|k| format!("corr_{k}")));
        h
    }

    /// The rows of the estimates CSV (empty cells where a value is
    /// missing, never NaN).
    pub fn rows(&self) -> Vec<Vec<String>> {
        let opt = |v: Option<f64>| {
            v.filter(|x| x.is_finite())
                .map(format_number)
                .unwrap_or_default()
        };
        (0..self.names.len())
            .map(|j| {
                let mut row = vec![
                    self.names[j].clone(),
                    format_number(self.estimates[j]),
                    opt(self.std_errors[j]),
                    opt(self.intervals[j].map(|i| i.0)),
                    opt(self.intervals[j].map(|i| i.1)),
                    format_number(self.start[j]),
                    format_number(self.bounds[j].0),
                    format_number(self.bounds[j].1),
                    if self.bounds[j].2 { "log" } else { "linear" }.to_string(),
                    self.at_bound[j].to_string(),
                ];
                row.extend(self.correlation[j].iter().map(|&c| opt(c)));
                row
            })
            .collect()
    }

    /// The estimates CSV as bytes.
    pub fn to_csv_bytes(&self) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        // Writing to memory cannot fail.
        let _ = w.write_record(self.header());
        for row in self.rows() {
            let _ = w.write_record(row);
        }
        w.into_inner().unwrap_or_default()
    }

    /// A few lines for a person: estimates ± standard errors, the residual
    /// RMS per column, s², the work done.
    pub fn summary_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for j in 0..self.names.len() {
            let se = match self.std_errors[j] {
                Some(s) => format!(" ± {}", short(s)),
                None if self.at_bound[j] => " (on a bound)".to_string(),
                None => " (no error bar: not identifiable)".to_string(),
            };
            lines.push(format!(
                "{} = {}{se} (start {})",
                self.names[j],
                format_number(self.estimates[j]),
                format_number(self.start[j])
            ));
        }
        for c in &self.columns {
            let sigma = match c.sigma {
                Some(s) => format!(
                    ", σ {} {}",
                    if c.sigma_estimated {
                        "estimated"
                    } else {
                        "given"
                    },
                    short(s)
                ),
                None => String::new(),
            };
            lines.push(format!(
                "column {}: {} samples, residual RMS {} {}{sigma}",
                c.name,
                c.samples,
                short(c.rms),
                c.unit
            ));
        }
        lines.push(format!(
            "N = {} values, N − p = {}, reduced χ² = {}, s² = {}, condition of JᵀJ = {}",
            self.samples,
            self.dof,
            short(self.reduced_chi2),
            short(self.s2),
            short(self.condition)
        ));
        lines.push(format!(
            "{} simulations, {} Levenberg–Marquardt iterations in {} round(s), stopped: {}",
            self.simulations, self.iterations, self.rounds, self.termination
        ));
        lines
    }
}

/// Four significant digits.
fn short(v: f64) -> String {
    if !v.is_finite() {
        return "inf".into();
    }
    format!("{v:.4e}")
        .parse::<f64>()
        .map(format_number)
        .unwrap_or_else(|_| v.to_string())
}

/// The fitted scenario as a complete scenario file (every key explicit,
/// the fit's solver tolerances), with comments on the fit: estimates,
/// standard errors, time offset, residuals.
pub fn fitted_scenario_toml(spec: &FitSpec, result: &FitResult) -> Result<String, Error> {
    let scenario = spec.scenario_at(&result.estimates)?;
    let mut text = format!(
        "# Fitted scenario of {} (data {}):\n",
        spec.source,
        spec.data_path.display()
    );
    for line in result.summary_lines() {
        text.push_str(&format!("#   {line}\n"));
    }
    if let TimeOffset::Given(t) = spec.time_offset {
        text.push_str(&format!(
            "#   time_offset = {} s (given): the data's t = simulation t + offset\n",
            format_number(t)
        ));
    }
    text.push_str(&scenario.to_toml_string());
    Ok(text)
}
