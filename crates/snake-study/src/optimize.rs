//! Gait optimisation by CMA-ES: the optimisation file, the loop that asks
//! the strategy for candidates, evaluates each population in parallel with
//! [`evaluate_points`] and tells it their fitness, the history of every
//! evaluation and its CSV, and the best scenario as a TOML file.
//!
//! An optimisation file (TOML):
//!
//! ```toml
//! base = "paper.toml"            # base scenario, relative to this file
//! title = "…"                    # optional: title of the figures
//! maximize = "mean_forward_velocity"   # or minimize = "cost_of_transport";
//! # or a weighted sum: maximize = { mean_forward_velocity = 1.0, cost_of_transport = -0.01 }
//! constraints = ["peak_torque <= 2.0"] # optional: METRIC <= NUMBER or METRIC >= NUMBER
//!
//! [set]                          # optional: applied to the base first
//! simulation.duration = 20.0
//!
//! [[parameter]]                  # one or more of these
//! key = "gait.amplitude_deg"     # any numeric scenario key
//! min = 10.0
//! max = 90.0
//! # scale = "log"                # search ln(value) (min > 0)
//!
//! [cmaes]                        # optional
//! seed = 1                       # default 0
//! population = 8                 # λ ≥ 2; default 4 + ⌊3 ln k⌋
//! sigma0 = 0.3                   # σ₀ as a fraction of each range; default 0.3
//! max_evaluations = 200          # budget (all restarts); default 300
//! tolerance = 1e-9               # TolFun, objective units; default 1e-9
//! restarts = 0                   # IPOP restarts (λ doubles); default 0
//! ```
//!
//! The search runs in the normalised box u ∈ [0, 1]ᵏ: u = 0 is `min`,
//! u = 1 `max`, linear in the value (or in its logarithm with
//! `scale = "log"`); CMA-ES keeps u in the box by pycma's BoundTransform, so
//! every evaluated value lies in [`min`, `max`]. Integer keys
//! (`robot.links`) are rounded to the nearest whole number. The start is
//! the base scenario's value where it lies in the box, else the box centre;
//! σ₀ is the same fraction of every range.
//!
//! The ranking rule of a candidate (Deb's feasibility rules, as
//! `snake-cmaes` ranks [`Fitness`]): a run that failed, or a metric of the
//! objective or of a constraint that is missing (no cost of transport when
//! the CM did not move), ranks last; a candidate violating a constraint
//! ranks after every feasible one, by its total relative violation
//! Σⱼ max(0, gⱼ)/max(|bⱼ|, 1e-12) (gⱼ = value − bound for `<=`, bound −
//! value for `>=`); feasible candidates rank by objective.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Deserialize;
use snake_cmaes::{CmaEs, Fitness, Options, RestartStart, Restarts};
use snake_scenario::Scenario;

use crate::evaluate::{evaluate_points, PointKeys, PointResult, PointStatus};
use crate::summary::METRIC_COLUMNS;
use crate::sweep::{apply_set_table, StudyFile};
use crate::{format_number, Error};

/// Most evaluations one optimisation may ask for.
pub const MAX_EVALUATIONS: u64 = 1_000_000;
/// Largest population size accepted in an optimisation file.
pub const MAX_OPT_POPULATION: usize = 10_000;
/// Default budget of evaluations.
pub const DEFAULT_MAX_EVALUATIONS: u64 = 300;
/// Default σ₀ (fraction of each parameter's range).
pub const DEFAULT_SIGMA0: f64 = 0.3;
/// Default TolFun (objective units).
pub const DEFAULT_TOLERANCE: f64 = 1e-9;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OptFile {
    base: String,
    title: Option<String>,
    maximize: Option<toml::Value>,
    minimize: Option<toml::Value>,
    #[serde(default)]
    constraints: Vec<toml::Value>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    parameter: Vec<ParamFile>,
    #[serde(default)]
    cmaes: CmaesFile,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ParamFile {
    key: String,
    min: toml::Value,
    max: toml::Value,
    scale: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CmaesFile {
    seed: Option<toml::Value>,
    population: Option<toml::Value>,
    sigma0: Option<toml::Value>,
    max_evaluations: Option<toml::Value>,
    tolerance: Option<toml::Value>,
    restarts: Option<toml::Value>,
}

/// One optimised parameter: a scenario key searched in [`min`, `max`].
#[derive(Debug, Clone, PartialEq)]
pub struct OptParameter {
    /// `section.key`.
    pub key: String,
    /// Lower bound (in the key's units).
    pub min: f64,
    /// Upper bound (> min).
    pub max: f64,
    /// Searched in the logarithm (`scale = "log"`, min > 0).
    pub log: bool,
    /// An integer key: values rounded to whole numbers.
    pub integer: bool,
}

impl OptParameter {
    /// The value at the normalised coordinate `u` ∈ [0, 1] (clamped into
    /// [`min`, `max`]; rounded for an integer key).
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let x = if self.log {
            (self.min.ln() + u * (self.max.ln() - self.min.ln())).exp()
        } else {
            self.min + u * (self.max - self.min)
        };
        let x = x.clamp(self.min, self.max);
        if self.integer {
            x.round()
        } else {
            x
        }
    }

    /// The normalised coordinate of a value inside [`min`, `max`].
    pub fn unit(&self, x: f64) -> f64 {
        let u = if self.log {
            (x.ln() - self.min.ln()) / (self.max.ln() - self.min.ln())
        } else {
            (x - self.min) / (self.max - self.min)
        };
        u.clamp(0.0, 1.0)
    }
}

/// Which way the objective goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    /// Larger is better.
    Maximize,
    /// Smaller is better.
    Minimize,
}

/// The objective: Σ weightᵢ · metricᵢ, maximised or minimised.
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    /// Maximise or minimise.
    pub sense: Sense,
    /// (metric, weight) pairs; one metric with weight 1 for the plain form.
    pub terms: Vec<(String, f64)>,
}

impl Objective {
    /// The objective's value for a point, or the first metric that is
    /// missing.
    pub fn value(&self, point: &PointResult) -> Result<f64, String> {
        let mut sum = 0.0;
        for (metric, weight) in &self.terms {
            let v = point
                .metric(metric)
                .ok_or_else(|| format!("metric `{metric}` is missing"))?;
            sum += weight * v;
        }
        Ok(sum)
    }

    /// Text for messages and the CSV's comments: `maximize
    /// mean_forward_velocity`, `minimize 1·a + -0.1·b`.
    pub fn describe(&self) -> String {
        let sense = match self.sense {
            Sense::Maximize => "maximize",
            Sense::Minimize => "minimize",
        };
        if self.terms.len() == 1 && self.terms[0].1 == 1.0 {
            return format!("{sense} {}", self.terms[0].0);
        }
        let sum: Vec<String> = self
            .terms
            .iter()
            .map(|(m, w)| format!("{}·{m}", format_number(*w)))
            .collect();
        format!("{sense} {}", sum.join(" + "))
    }
}

/// `<=` or `>=`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    /// metric ≤ bound.
    AtMost,
    /// metric ≥ bound.
    AtLeast,
}

/// A constraint on a metric: `peak_torque <= 2.0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// A [`METRIC_COLUMNS`] name.
    pub metric: String,
    /// `<=` or `>=`.
    pub relation: Relation,
    /// The bound (the metric's units).
    pub bound: f64,
}

impl Constraint {
    /// Parses `METRIC <= NUMBER` or `METRIC >= NUMBER`.
    pub fn parse(text: &str) -> Result<Constraint, String> {
        let (relation, (lhs, rhs)) = if let Some(parts) = text.split_once("<=") {
            (Relation::AtMost, parts)
        } else if let Some(parts) = text.split_once(">=") {
            (Relation::AtLeast, parts)
        } else {
            return Err(
                "expected `METRIC <= NUMBER` or `METRIC >= NUMBER` (e.g. \"peak_torque <= 2.0\")"
                    .into(),
            );
        };
        let metric = lhs.trim();
        check_metric(metric)?;
        let rhs = rhs.trim();
        let bound: f64 = rhs
            .parse()
            .ok()
            .filter(|b: &f64| b.is_finite())
            .ok_or_else(|| {
                format!("`{rhs}` is not a finite number (expected `METRIC <= NUMBER`)")
            })?;
        Ok(Constraint {
            metric: metric.to_string(),
            relation,
            bound,
        })
    }

    /// The relative violation max(0, g)/max(|bound|, 1e-12), or the metric
    /// that is missing.
    pub fn violation(&self, point: &PointResult) -> Result<f64, String> {
        let v = point
            .metric(&self.metric)
            .ok_or_else(|| format!("metric `{}` is missing", self.metric))?;
        let g = match self.relation {
            Relation::AtMost => v - self.bound,
            Relation::AtLeast => self.bound - v,
        };
        Ok(g.max(0.0) / self.bound.abs().max(1e-12))
    }

    /// `peak_torque <= 2`.
    pub fn describe(&self) -> String {
        let op = match self.relation {
            Relation::AtMost => "<=",
            Relation::AtLeast => ">=",
        };
        format!("{} {op} {}", self.metric, format_number(self.bound))
    }
}

fn check_metric(metric: &str) -> Result<(), String> {
    if METRIC_COLUMNS.contains(&metric) {
        Ok(())
    } else {
        Err(format!(
            "unknown metric `{metric}`; metrics: {}",
            METRIC_COLUMNS.join(", ")
        ))
    }
}

/// The `[cmaes]` settings, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaesSettings {
    /// Seed of the strategy's random stream.
    pub seed: u64,
    /// λ (None: the default 4 + ⌊3 ln k⌋).
    pub population: Option<usize>,
    /// σ₀ as a fraction of each parameter's range, in (0, 1].
    pub sigma0: f64,
    /// Budget of evaluations over all restarts (the generation that
    /// reaches it is completed).
    pub max_evaluations: u64,
    /// TolFun (objective units).
    pub tolerance: f64,
    /// IPOP restarts.
    pub restarts: usize,
}

/// A parsed, validated optimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimizeSpec {
    /// Where it came from (for messages).
    pub source: String,
    /// The base scenario's path as resolved.
    pub base_path: PathBuf,
    /// Title for the figures.
    pub title: Option<String>,
    /// The base scenario, `[set]` applied.
    pub base: Scenario,
    /// The parameters (at least one).
    pub parameters: Vec<OptParameter>,
    /// The objective.
    pub objective: Objective,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// The strategy's settings.
    pub cmaes: CmaesSettings,
}

pub(crate) fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

fn integer_in(v: &toml::Value, lo: i64, hi: i64) -> Option<i64> {
    match v {
        toml::Value::Integer(i) if (lo..=hi).contains(i) => Some(*i),
        _ => None,
    }
}

impl OptimizeSpec {
    /// Reads and validates an optimisation file.
    pub fn from_file(path: &Path) -> Result<OptimizeSpec, Error> {
        let file = StudyFile::read(path, "optimisation")?;
        OptimizeSpec::from_toml_str(&file.text, &file.source, &file.dir)
    }

    /// Parses and validates optimisation text; `base` is resolved against
    /// `dir`. Every error names the file, the key and the rule.
    pub fn from_toml_str(text: &str, source: &str, dir: &Path) -> Result<OptimizeSpec, Error> {
        let bad = |message: String| Error::input(format!("{source}: {message}"));
        let file: OptFile = toml::from_str(text).map_err(|e| {
            bad(snake_scenario::plain_toml_error(
                text,
                &e,
                &["set", "cmaes"],
                &["parameter"],
            ))
        })?;

        let base_path = dir.join(&file.base);
        let base = Scenario::from_file(&base_path)
            .map_err(|e| bad(format!("base scenario `{}`: {e}", file.base)))?;
        let base = apply_set_table(base, &file.set, &format!("{source} [set]"))?;

        let objective = match (&file.maximize, &file.minimize) {
            (Some(v), None) => parse_objective(Sense::Maximize, v).map_err(|m| bad(format!("`maximize`: {m}")))?,
            (None, Some(v)) => parse_objective(Sense::Minimize, v).map_err(|m| bad(format!("`minimize`: {m}")))?,
            (Some(_), Some(_)) => {
                return Err(bad(
                    "give `maximize` or `minimize`, not both (a weighted sum takes weights of either sign)".into(),
                ))
            }
            (None, None) => {
                return Err(bad(
                    "no objective: give `maximize = \"METRIC\"` or `minimize = \"METRIC\"` (or a table of weights)".into(),
                ))
            }
        };

        let mut constraints = Vec::new();
        for (i, c) in file.constraints.iter().enumerate() {
            let what = format!("`constraints[{i}]`");
            let text = c.as_str().ok_or_else(|| {
                bad(format!(
                    "{what} = {c}: must be text such as \"peak_torque <= 2.0\""
                ))
            })?;
            constraints.push(
                Constraint::parse(text).map_err(|m| bad(format!("{what} = \"{text}\": {m}")))?,
            );
        }

        if file.parameter.is_empty() {
            return Err(bad(
                "no [[parameter]]: give at least one table with `key`, `min` and `max`".into(),
            ));
        }
        let parameters = parse_parameters(&file.parameter, &base, source)?;

        let c = &file.cmaes;
        let seed = match &c.seed {
            None => 0,
            Some(v) => integer_in(v, 0, i64::MAX)
                .ok_or_else(|| bad(format!("[cmaes] `seed` = {v}: must be an integer ≥ 0")))?
                as u64,
        };
        let population = match &c.population {
            None => None,
            Some(v) => Some(integer_in(v, 2, MAX_OPT_POPULATION as i64).ok_or_else(|| {
                bad(format!(
                    "[cmaes] `population` = {v}: must be an integer from 2 to {MAX_OPT_POPULATION}"
                ))
            })? as usize),
        };
        let sigma0 = match &c.sigma0 {
            None => DEFAULT_SIGMA0,
            Some(v) => number(v).filter(|s| *s > 0.0 && *s <= 1.0).ok_or_else(|| {
                bad(format!(
                    "[cmaes] `sigma0` = {v}: must be a number in (0, 1], a fraction of each parameter's range"
                ))
            })?,
        };
        let max_evaluations = match &c.max_evaluations {
            None => DEFAULT_MAX_EVALUATIONS,
            Some(v) => integer_in(v, 1, MAX_EVALUATIONS as i64).ok_or_else(|| {
                bad(format!(
                    "[cmaes] `max_evaluations` = {v}: must be an integer from 1 to {MAX_EVALUATIONS}"
                ))
            })? as u64,
        };
        let tolerance = match &c.tolerance {
            None => DEFAULT_TOLERANCE,
            Some(v) => number(v)
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or_else(|| {
                    bad(format!(
                        "[cmaes] `tolerance` = {v}: must be a finite number ≥ 0 (objective units)"
                    ))
                })?,
        };
        let restarts = match &c.restarts {
            None => 0,
            Some(v) => integer_in(v, 0, 20).ok_or_else(|| {
                bad(format!(
                    "[cmaes] `restarts` = {v}: must be an integer from 0 to 20"
                ))
            })? as usize,
        };
        Ok(OptimizeSpec {
            source: source.to_string(),
            base_path,
            title: file.title,
            base,
            parameters,
            objective,
            constraints,
            cmaes: CmaesSettings {
                seed,
                population,
                sigma0,
                max_evaluations,
                tolerance,
                restarts,
            },
        })
    }

    /// The parameter keys, in order.
    pub fn keys(&self) -> Vec<String> {
        self.parameters.iter().map(|p| p.key.clone()).collect()
    }

    /// The checked keys for [`evaluate_points`].
    pub fn point_keys(&self) -> Result<PointKeys, Error> {
        PointKeys::new(&self.base, &self.keys(), &self.source)
    }

    /// The scenario at parameter values `values` (one per parameter).
    pub fn scenario_at(&self, values: &[f64]) -> Result<Scenario, Error> {
        self.point_keys()?.scenario(values, 0).map_err(Error::input)
    }

    /// The strategy's options: normalised box [0, 1]ᵏ, start, σ₀, λ,
    /// budget, TolFun, IPOP restarts from a uniform point of the box.
    pub fn cmaes_options(&self) -> Options {
        let x0: Vec<f64> = self
            .parameters
            .iter()
            .map(|p| {
                let v = base_value(&self.base, &p.key);
                match v {
                    Some(x) if x >= p.min && x <= p.max => p.unit(x),
                    _ => 0.5,
                }
            })
            .collect();
        let k = x0.len();
        let mut o = Options::new(x0, self.cmaes.sigma0);
        o.bounds = Some(vec![(0.0, 1.0); k]);
        o.population = self.cmaes.population;
        o.seed = self.cmaes.seed;
        o.max_evaluations = Some(self.cmaes.max_evaluations);
        o.tolfun = self.cmaes.tolerance;
        o.restarts = Restarts {
            max_restarts: self.cmaes.restarts,
            population_factor: 2.0,
            start: RestartStart::UniformInBounds,
        };
        o
    }

    /// The rank of a point's result: its [`Fitness`] (minimised), the
    /// objective in the file's sense, the total violation, and whether it
    /// is feasible. See the module's ranking rule.
    pub fn judge(&self, point: &PointResult) -> Judgement {
        let failed = |message: String| Judgement {
            fitness: Fitness::Failed,
            objective: None,
            violation: None,
            reason: message,
        };
        if point.status == PointStatus::Failed {
            return failed(point.message.clone());
        }
        let objective = match self.objective.value(point) {
            Ok(v) => v,
            Err(m) => return failed(m),
        };
        let mut violation = 0.0;
        for c in &self.constraints {
            match c.violation(point) {
                Ok(v) => violation += v,
                Err(m) => return failed(m),
            }
        }
        let minimised = match self.objective.sense {
            Sense::Maximize => -objective,
            Sense::Minimize => objective,
        };
        let fitness = if !minimised.is_finite() || !violation.is_finite() {
            Fitness::Failed
        } else if violation > 0.0 {
            Fitness::Infeasible(violation)
        } else {
            Fitness::Value(minimised)
        };
        Judgement {
            fitness,
            objective: Some(objective),
            violation: Some(violation),
            reason: String::new(),
        }
    }
}

/// Parses `[[parameter]]` tables against `base` (after `[set]`): every
/// key a numeric scenario key, given once; `min` < `max`, both finite;
/// `scale` "linear" or "log" (then `min` > 0); whole bounds for an integer
/// key; both corners of the box valid scenarios. Shared by optimisation and
/// fit files; every error names `source`, the table and the key.
pub(crate) fn parse_parameters(
    tables: &[ParamFile],
    base: &Scenario,
    source: &str,
) -> Result<Vec<OptParameter>, Error> {
    let bad = |message: String| Error::input(format!("{source}: {message}"));
    let keys: Vec<String> = tables.iter().map(|p| p.key.clone()).collect();
    // Key names and types, checked once (unknown, text, twice).
    let plan = PointKeys::new(base, &keys, &format!("{source} [[parameter]]"))?;
    let mut parameters = Vec::new();
    for (i, p) in tables.iter().enumerate() {
        let what = format!("[[parameter]] {} (`{}`)", i + 1, p.key);
        let min = number(&p.min).filter(|x| x.is_finite()).ok_or_else(|| {
            bad(format!(
                "{what}: `min` = {}: must be a finite number",
                p.min
            ))
        })?;
        let max = number(&p.max).filter(|x| x.is_finite()).ok_or_else(|| {
            bad(format!(
                "{what}: `max` = {}: must be a finite number",
                p.max
            ))
        })?;
        if min >= max {
            return Err(bad(format!(
                "{what}: `min` = {} must be below `max` = {}",
                format_number(min),
                format_number(max)
            )));
        }
        let log = match p.scale.as_deref() {
            None | Some("linear") => false,
            Some("log") => true,
            Some(other) => {
                return Err(bad(format!(
                    "{what}: `scale` = \"{other}\": allowed values are \"linear\" and \"log\""
                )))
            }
        };
        if log && min <= 0.0 {
            return Err(bad(format!(
                "{what}: `scale` = \"log\" needs `min` > 0 (got {})",
                format_number(min)
            )));
        }
        let integer = plan.is_integer(i);
        if integer && (min.fract() != 0.0 || max.fract() != 0.0) {
            return Err(bad(format!(
                "{what}: `{}` takes integers: `min` and `max` must be whole numbers",
                p.key
            )));
        }
        parameters.push(OptParameter {
            key: p.key.clone(),
            min,
            max,
            log,
            integer,
        });
    }
    // Both corners of the box make valid scenarios (a range that
    // reaches an invalid value fails here, not after hours).
    for corner in [0.0, 1.0] {
        let values: Vec<f64> = parameters.iter().map(|p| p.value(corner)).collect();
        plan.scenario(&values, 0).map_err(|m| {
            bad(format!(
                "the box corner at every `{}` is not a valid scenario: {m}",
                if corner == 0.0 { "min" } else { "max" }
            ))
        })?;
    }

    Ok(parameters)
}

pub(crate) fn base_value(base: &Scenario, key: &str) -> Option<f64> {
    let (section, field) = key.split_once('.')?;
    let table = toml::Table::try_from(base).ok()?;
    number(table.get(section)?.get(field)?)
}

fn parse_objective(sense: Sense, v: &toml::Value) -> Result<Objective, String> {
    let terms = match v {
        toml::Value::String(metric) => {
            check_metric(metric)?;
            vec![(metric.clone(), 1.0)]
        }
        toml::Value::Table(weights) => {
            if weights.is_empty() {
                return Err("the table of weights is empty".into());
            }
            let mut terms = Vec::new();
            for (metric, w) in weights {
                check_metric(metric)?;
                let w = number(w).filter(|w| w.is_finite()).ok_or_else(|| {
                    format!("weight of `{metric}` = {w}: must be a finite number")
                })?;
                terms.push((metric.clone(), w));
            }
            terms
        }
        other => {
            return Err(format!(
                "{other}: must be a metric name (\"mean_forward_velocity\") or a table of weights ({{ mean_forward_velocity = 1.0, cost_of_transport = -0.1 }})"
            ))
        }
    };
    Ok(Objective { sense, terms })
}

/// How the ranking rule sees one evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// What the strategy is told (minimised).
    pub fitness: Fitness,
    /// The objective in the file's sense (None: failed).
    pub objective: Option<f64>,
    /// Total relative violation (0: feasible; None: failed).
    pub violation: Option<f64>,
    /// Why it failed (empty otherwise).
    pub reason: String,
}

/// One evaluation of the history.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Generation, from 1, counted over all restarts.
    pub generation: u64,
    /// Evaluation number, from 1.
    pub evaluation: u64,
    /// Which run of IPOP (0: the first).
    pub restart: usize,
    /// The parameter values evaluated (inside their bounds).
    pub values: Vec<f64>,
    /// Ok or failed.
    pub status: PointStatus,
    /// The ranking rule's view of it.
    pub judgement: Judgement,
    /// The objective of the best evaluation so far, this one included
    /// (ranking rule; None while none succeeded).
    pub best_so_far: Option<f64>,
    /// The metrics, one per [`METRIC_COLUMNS`] name.
    pub metrics: Vec<Option<f64>>,
}

impl Evaluation {
    /// Feasible: the run succeeded, every metric needed is present and
    /// every constraint holds.
    pub fn feasible(&self) -> bool {
        self.judgement.fitness.is_feasible()
    }
}

/// What the progress callback sees after each generation.
#[derive(Debug)]
pub struct Generation<'a> {
    /// Generation, from 1.
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// The IPOP run (0: the first).
    pub restart: usize,
    /// σ after the update (normalised units: a fraction of the ranges).
    pub sigma: f64,
    /// This generation's evaluations.
    pub population: &'a [Evaluation],
    /// The best evaluation so far (ranking rule).
    pub best: Option<&'a Evaluation>,
}

/// The result of an optimisation: every evaluation, and the best.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    /// The parameter keys (the CSV's parameter columns).
    pub keys: Vec<String>,
    /// Every evaluation, in order.
    pub evaluations: Vec<Evaluation>,
    /// Index in `evaluations` of the best under the ranking rule (the
    /// earliest on a tie).
    pub best: Option<usize>,
    /// Why the strategy stopped (`max_evaluations`, `tolfun`, …).
    pub termination: String,
}

/// The columns of the history CSV before the metrics.
pub const HISTORY_LEADING: &[&str] = &["generation", "evaluation", "restart"];
/// The columns between the parameters and the metrics.
pub const HISTORY_STATUS: &[&str] = &[
    "status",
    "feasible",
    "objective",
    "best_so_far",
    "violation",
];

/// Runs the optimisation on `pool`: CMA-ES asks for a population, the
/// points are evaluated in parallel ([`evaluate_points`]), judged by the
/// ranking rule and told back; `progress` is called after every
/// generation. The history is identical for a seed whatever the number of
/// threads. A set `cancel` stops it (error of kind `Interrupted`).
pub fn run_optimization(
    pool: &rayon::ThreadPool,
    spec: &OptimizeSpec,
    progress: &mut dyn FnMut(&Generation),
    cancel: &AtomicBool,
) -> Result<History, Error> {
    let keys = spec.point_keys()?;
    let mut es = CmaEs::new(spec.cmaes_options())
        .map_err(|e| Error::input(format!("{}: [cmaes]: {e}", spec.source)))?;
    let mut evaluations: Vec<Evaluation> = Vec::new();
    let mut best: Option<usize> = None;
    let interrupted = || Error::interrupted("interrupted; the optimisation was stopped");
    while es.stop().is_none() {
        if cancel.load(Ordering::Relaxed) {
            return Err(interrupted());
        }
        let restart = es.restarts();
        let xs = es.ask();
        if xs.is_empty() {
            break;
        }
        let values: Vec<Vec<f64>> = xs
            .iter()
            .map(|u| {
                spec.parameters
                    .iter()
                    .zip(u)
                    .map(|(p, &ui)| p.value(ui))
                    .collect()
            })
            .collect();
        let flat: Vec<f64> = values.concat();
        let results = evaluate_points(pool, &keys, &flat, cancel)?;
        if cancel.load(Ordering::Relaxed) {
            return Err(interrupted());
        }
        let judged: Vec<Judgement> = results.iter().map(|r| spec.judge(r)).collect();
        let fitness: Vec<Fitness> = judged.iter().map(|j| j.fitness).collect();
        let report = es
            .tell_fitness(&xs, &fitness)
            .map_err(|e| Error::runtime(format!("{}: CMA-ES: {e}", spec.source)))?;
        let first = evaluations.len() as u64;
        for (i, ((v, r), j)) in values.into_iter().zip(results).zip(judged).enumerate() {
            // The ranking rule; on a tie the earlier evaluation stays best.
            let index = evaluations.len();
            let better = match best {
                None => true,
                Some(b) => {
                    j.fitness.compare(&evaluations[b].judgement.fitness) == std::cmp::Ordering::Less
                }
            };
            if better {
                best = Some(index);
            }
            let best_so_far = best.and_then(|b| {
                if b == index {
                    j.objective
                } else {
                    evaluations[b].judgement.objective
                }
            });
            evaluations.push(Evaluation {
                generation: report.generation,
                evaluation: first + i as u64 + 1,
                restart,
                values: v,
                status: r.status,
                judgement: j,
                best_so_far,
                metrics: r.metrics,
            });
        }
        let start = first as usize;
        progress(&Generation {
            generation: report.generation,
            evaluations: report.evaluations,
            restart,
            sigma: report.sigma,
            population: &evaluations[start..],
            best: best.map(|b| &evaluations[b]),
        });
    }
    Ok(History {
        keys: spec.keys(),
        best,
        termination: es.stop().map(|t| t.name().to_string()).unwrap_or_default(),
        evaluations,
    })
}

impl History {
    /// The CSV header: `generation`, `evaluation`, `restart`, the
    /// parameter keys, `status`, `feasible`, `objective`, `best_so_far`,
    /// `violation`, the
    /// [`METRIC_COLUMNS`], `message`.
    pub fn header(&self) -> Vec<String> {
        let mut h: Vec<String> = HISTORY_LEADING.iter().map(|s| s.to_string()).collect();
        h.extend(self.keys.iter().cloned());
        h.extend(HISTORY_STATUS.iter().map(|s| s.to_string()));
        h.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
        h.push("message".into());
        h
    }

    /// The CSV row of evaluation `i` (numbers in shortest round-trip text;
    /// empty cells where a value is missing, never NaN).
    pub fn row(&self, i: usize) -> Vec<String> {
        let e = &self.evaluations[i];
        let opt = |v: Option<f64>| {
            v.filter(|x| x.is_finite())
                .map(format_number)
                .unwrap_or_default()
        };
        let mut row = vec![
            e.generation.to_string(),
            e.evaluation.to_string(),
            e.restart.to_string(),
        ];
        row.extend(e.values.iter().map(|&v| format_number(v)));
        row.push(e.status.name().to_string());
        row.push(e.feasible().to_string());
        row.push(opt(e.judgement.objective));
        row.push(opt(e.best_so_far));
        row.push(opt(e.judgement.violation));
        row.extend(e.metrics.iter().map(|&m| opt(m)));
        row.push(e.judgement.reason.clone());
        row
    }

    /// Writes the history as CSV.
    pub fn write_csv(&self, out: impl Write) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(self.header())?;
        for i in 0..self.evaluations.len() {
            w.write_record(self.row(i))?;
        }
        w.flush()?;
        Ok(())
    }

    /// The CSV as bytes.
    pub fn to_csv_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.write_csv(&mut out)
            .expect("writing to memory cannot fail");
        out
    }

    /// The best evaluation, if any.
    pub fn best_evaluation(&self) -> Option<&Evaluation> {
        self.best.map(|b| &self.evaluations[b])
    }
}

/// The best scenario of `history` as a complete scenario file (every key
/// explicit, numbers in shortest round-trip text) that `snake-cli run`
/// reproduces exactly, with a comment on where it came from. Errors when
/// no evaluation succeeded.
pub fn best_scenario_toml(spec: &OptimizeSpec, history: &History) -> Result<String, Error> {
    let best = history
        .best_evaluation()
        .filter(|e| e.status == PointStatus::Ok && e.judgement.objective.is_some())
        .ok_or_else(|| {
            Error::runtime(format!(
                "{}: no evaluation succeeded, so there is no best scenario",
                spec.source
            ))
        })?;
    let scenario = spec.scenario_at(&best.values)?;
    let mut text = format!(
        "# Best scenario of the optimisation {} ({}), evaluation {} of {}:\n",
        spec.source,
        spec.objective.describe(),
        best.evaluation,
        history.evaluations.len()
    );
    for (key, v) in history.keys.iter().zip(&best.values) {
        text.push_str(&format!("#   {key} = {}\n", format_number(*v)));
    }
    text.push_str(&format!(
        "#   objective {}{}\n",
        best.judgement
            .objective
            .map(format_number)
            .unwrap_or_default(),
        if best.feasible() {
            String::new()
        } else {
            " (INFEASIBLE: a constraint is violated)".to_string()
        }
    ));
    text.push_str(&scenario.to_toml_string());
    Ok(text)
}
