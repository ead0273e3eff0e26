//! Fitting the model to a measured trajectory: the fit file, the measured
//! data it points to, and the samples the objective compares.
//!
//! A fit file (TOML) is laid out like an optimisation file (its `base`,
//! `[set]` and `[[parameter]]` tables are parsed by the same code):
//!
//! ```toml
//! base = "robot.toml"               # base scenario, relative to this file
//! data = "measured.csv"             # measured CSV, relative to this file
//! columns = ["t", "px", "py", "theta_3"]   # `t` is the time column; the others are fitted
//! title = "…"                       # optional: title of the figure
//! time_span = [0.5, 12.0]           # optional: data times used (s, the data's clock)
//! time_offset = 0.0                 # optional: data time of the simulation's t = 0 (s);
//! # time_offset = { min = -0.2, max = 0.2 }   # or estimated within a box (start: its middle)
//! # time_offset = { min = -0.2, max = 0.2, start = 0.05 }
//! units = { theta_3 = "deg" }       # optional: "rad" (default) or "deg"; "rad/s" or "deg/s" for dtheta_i
//! noise = { px = 0.002, py = 0.002, theta_3 = 0.5 }   # optional: σ per column, data units
//! # weights = { px = 1.0, theta_3 = 0.01 }            # or: relative weights (not with noise)
//!
//! [set]                             # optional: applied to the base first
//! simulation.duration = 12.0
//!
//! [[parameter]]                     # one or more: continuous scenario keys
//! key = "friction.cn"
//! min = 0.5
//! max = 20.0
//! scale = "log"                     # optional: fit ln(value)
//!
//! [fit]                             # optional settings
//! rtol = 1e-8                       # solver tolerances during the fit (default: the
//! atol = 1e-10                      # scenario's, tightened to at most these)
//! max_iterations = 100              # Levenberg–Marquardt iterations
//! global = "cmaes"                  # optional CMA-ES first stage ("none" by default)
//! cmaes_evaluations = 200           # its budget
//! seed = 0                          # its seed
//! ```
//!
//! The fitted columns are the simulator's own CSV columns (names and SI
//! units: `px, py` m, `vt` m/s, `theta_i`, `phi_i` rad, `x_i, y_i` m, and
//! the rest of the trajectory table); the measured CSV has a header row
//! and a `t` column, strictly increasing; other columns are ignored. An
//! empty cell, `NaN` or `NA` is a missing sample; a row may be absent.
//! The start of every parameter is its value in the base scenario after
//! `[set]`, and it must lie inside [`min`, `max`].

use std::path::{Path, PathBuf};

use serde::Deserialize;
use snake_io::record::column_names;
use snake_scenario::Scenario;

use crate::evaluate::PointKeys;
use crate::optimize::{base_value, number, parse_parameters, ParamFile};
use crate::sweep::{apply_set_table, StudyFile};
use crate::{format_number, Error, OptParameter};

/// Largest measured CSV read (bytes).
pub const MAX_DATA_BYTES: u64 = 256 << 20;
/// Default tightest relative tolerance of the solver during a fit.
pub const DEFAULT_FIT_RTOL: f64 = 1e-8;
/// Default tightest absolute tolerance of the solver during a fit.
pub const DEFAULT_FIT_ATOL: f64 = 1e-10;
/// Default number of Levenberg–Marquardt iterations.
pub const DEFAULT_MAX_ITERATIONS: u64 = 100;
/// Default budget of the CMA-ES stage.
pub const DEFAULT_CMAES_EVALUATIONS: u64 = 200;
/// The name of the estimated time offset in the results.
pub const TIME_OFFSET_KEY: &str = "time_offset";

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitFile {
    base: String,
    data: String,
    columns: Vec<String>,
    title: Option<String>,
    time_span: Option<toml::Value>,
    time_offset: Option<toml::Value>,
    #[serde(default)]
    units: toml::Table,
    #[serde(default)]
    noise: toml::Table,
    #[serde(default)]
    weights: toml::Table,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    parameter: Vec<ParamFile>,
    #[serde(default)]
    fit: FitSection,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitSection {
    rtol: Option<toml::Value>,
    atol: Option<toml::Value>,
    max_iterations: Option<toml::Value>,
    global: Option<String>,
    cmaes_evaluations: Option<toml::Value>,
    seed: Option<toml::Value>,
}

/// What kind of quantity a fitted column is (for units and residuals).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// An angle (rad): `theta_i`, `phi_i`, `phi_ref_i`, `heading`; its
    /// residual is wrapped into (−π, π] (measured angles may be wrapped).
    Angle,
    /// An angular rate (rad/s): `dtheta_i`.
    Rate,
    /// Anything else (m, m/s, N·m, W): no unit choice.
    Plain,
}

/// One fitted column.
#[derive(Debug, Clone, PartialEq)]
pub struct FitColumn {
    /// The simulator's column name (`px`, `theta_3`).
    pub name: String,
    /// Its position in the simulator's trajectory row.
    pub index: usize,
    /// Angle, rate or plain.
    pub kind: ColumnKind,
    /// Multiplies a measured value into the simulator's unit (π/180 for
    /// degrees, else 1).
    pub to_si: f64,
    /// The data's unit as declared (`rad`, `deg`, or the SI unit).
    pub unit: String,
    /// Its noise level σ in SI units, when given.
    pub noise: Option<f64>,
    /// Its relative weight, when given (`weights`).
    pub weight: Option<f64>,
}

/// The time offset: given, or estimated within a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeOffset {
    /// The data time (s) at which the simulation starts.
    Given(f64),
    /// Estimated in [`min`, `max`] (s) from `start`.
    Estimate {
        /// Lower bound (s).
        min: f64,
        /// Upper bound (s).
        max: f64,
        /// Start value (s).
        start: f64,
    },
}

impl TimeOffset {
    /// The largest offset the fit may use (s).
    pub fn largest(&self) -> f64 {
        match *self {
            TimeOffset::Given(t) => t,
            TimeOffset::Estimate { max, .. } => max,
        }
    }
}

/// How the residuals are weighted, and so where σ² comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weighting {
    /// `noise` given for every column: residuals divided by σ, the
    /// covariance (JᵀJ)⁻¹ with no rescaling (σ known).
    Noise,
    /// `weights` given: residuals times √w, one σ² for all estimated from
    /// the residuals, s² = Σ w r²/(N − p).
    Weights,
    /// Neither: each column's σ estimated from its own residuals at the
    /// optimum (iteratively reweighted), then s² = Σ (r/σ)²/(N − p).
    Estimated,
}

/// The `[fit]` settings, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// Relative tolerance of the solver during the fit.
    pub rtol: f64,
    /// Absolute tolerance of the solver during the fit.
    pub atol: f64,
    /// Most Levenberg–Marquardt iterations (each round of reweighting).
    pub max_iterations: u64,
    /// The CMA-ES first stage's budget (None: no global stage).
    pub cmaes_evaluations: Option<u64>,
    /// The CMA-ES stage's seed.
    pub seed: u64,
}

/// The measured samples used by the fit, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct FitData {
    /// Data times (s, the data's clock) of the rows used, increasing.
    pub times: Vec<f64>,
    /// `values[c][k]`: column c at `times[k]` (SI units; NaN: missing).
    pub values: Vec<Vec<f64>>,
    /// Rows in the file.
    pub rows_read: usize,
    /// Rows left out: outside the time span, before the simulation's
    /// start, or with every fitted cell missing.
    pub rows_left_out: usize,
}

impl FitData {
    /// The number of samples present (the residuals).
    pub fn samples(&self) -> usize {
        self.values
            .iter()
            .map(|c| c.iter().filter(|v| !v.is_nan()).count())
            .sum()
    }
}

/// A parsed, validated fit.
#[derive(Debug, Clone)]
pub struct FitSpec {
    /// Where it came from (for messages).
    pub source: String,
    /// The base scenario's path as resolved.
    pub base_path: PathBuf,
    /// The measured CSV's path as resolved.
    pub data_path: PathBuf,
    /// Title for the figure.
    pub title: Option<String>,
    /// The base scenario: `[set]` applied, solver tolerances of the fit.
    pub base: Scenario,
    /// The fitted scenario parameters (at least one).
    pub parameters: Vec<OptParameter>,
    /// Their start values (the base's).
    pub start: Vec<f64>,
    /// The time offset.
    pub time_offset: TimeOffset,
    /// The fitted columns.
    pub columns: Vec<FitColumn>,
    /// How residuals are weighted.
    pub weighting: Weighting,
    /// The measured samples used.
    pub data: FitData,
    /// The settings.
    pub settings: FitSettings,
    pub(crate) keys: PointKeys,
}

fn positive(v: &toml::Value) -> Option<f64> {
    number(v).filter(|x| x.is_finite() && *x > 0.0)
}

fn integer_in(v: &toml::Value, lo: i64, hi: i64) -> Option<i64> {
    match v {
        toml::Value::Integer(i) if (lo..=hi).contains(i) => Some(*i),
        _ => None,
    }
}

/// The kind and valid units of a trajectory column.
fn column_kind(name: &str) -> ColumnKind {
    let group = name.rsplit_once('_').map(|(g, _)| g).unwrap_or(name);
    match (name, group) {
        ("heading", _) | (_, "theta") | (_, "phi") | (_, "phi_ref") => ColumnKind::Angle,
        (_, "dtheta") => ColumnKind::Rate,
        _ => ColumnKind::Plain,
    }
}

fn si_unit(name: &str) -> &'static str {
    let group = name.rsplit_once('_').map(|(g, _)| g).unwrap_or(name);
    match (name, group) {
        ("px" | "py", _) | (_, "x" | "y") => "m",
        ("vx" | "vy" | "vt", _) => "m/s",
        ("power", _) => "W",
        (_, "u") => "N·m",
        _ => match column_kind(name) {
            ColumnKind::Angle => "rad",
            ColumnKind::Rate => "rad/s",
            ColumnKind::Plain => "",
        },
    }
}

impl FitSpec {
    /// Reads and validates a fit file and its measured CSV.
    pub fn from_file(path: &Path) -> Result<FitSpec, Error> {
        let file = StudyFile::read(path, "fit")?;
        FitSpec::from_toml_str(&file.text, &file.source, &file.dir)
    }

    /// Parses and validates fit text; `base` and `data` are resolved
    /// against `dir`. Every error names the file, the key or column and
    /// the rule; nothing runs before all of it is checked.
    pub fn from_toml_str(text: &str, source: &str, dir: &Path) -> Result<FitSpec, Error> {
        let bad = |message: String| Error::input(format!("{source}: {message}"));
        let file: FitFile = toml::from_str(text).map_err(|e| {
            bad(snake_scenario::plain_toml_error(
                text,
                &e,
                &["set", "fit", "units", "noise", "weights"],
                &["parameter"],
            ))
        })?;
        let base_path = dir.join(&file.base);
        let base = Scenario::from_file(&base_path)
            .map_err(|e| bad(format!("base scenario `{}`: {e}", file.base)))?;
        let mut base = apply_set_table(base, &file.set, &format!("{source} [set]"))?;

        // Settings, and the solver tolerances the fit runs with.
        let f = &file.fit;
        let tol = |v: &Option<toml::Value>, name: &str, default: f64, current: f64| match v {
            None => Ok(current.min(default)),
            Some(v) => positive(v)
                .filter(|x| *x <= 1.0)
                .ok_or_else(|| bad(format!("[fit] `{name}` = {v}: must be a number in (0, 1]"))),
        };
        let rtol = tol(&f.rtol, "rtol", DEFAULT_FIT_RTOL, base.solver.rtol)?;
        let atol = tol(&f.atol, "atol", DEFAULT_FIT_ATOL, base.solver.atol)?;
        let solver = vec![
            ("solver.rtol".to_string(), toml::Value::Float(rtol)),
            ("solver.atol".to_string(), toml::Value::Float(atol)),
        ];
        base = crate::sweep::apply_set(base, &solver, &format!("{source} [fit]"))?;
        let max_iterations = match &f.max_iterations {
            None => DEFAULT_MAX_ITERATIONS,
            Some(v) => integer_in(v, 1, 100_000).ok_or_else(|| {
                bad(format!(
                    "[fit] `max_iterations` = {v}: must be an integer from 1 to 100000"
                ))
            })? as u64,
        };
        let global = match f.global.as_deref() {
            None | Some("none") => false,
            Some("cmaes") => true,
            Some(other) => {
                return Err(bad(format!(
                    "[fit] `global` = \"{other}\": allowed values are \"none\" and \"cmaes\""
                )))
            }
        };
        let evaluations = match &f.cmaes_evaluations {
            None => DEFAULT_CMAES_EVALUATIONS,
            Some(v) => integer_in(v, 1, crate::MAX_EVALUATIONS as i64).ok_or_else(|| {
                bad(format!(
                    "[fit] `cmaes_evaluations` = {v}: must be an integer from 1 to {}",
                    crate::MAX_EVALUATIONS
                ))
            })? as u64,
        };
        if !global && f.cmaes_evaluations.is_some() {
            return Err(bad(
                "[fit] `cmaes_evaluations` is set but `global` is not \"cmaes\"".into(),
            ));
        }
        let seed = match &f.seed {
            None => 0,
            Some(v) => integer_in(v, 0, i64::MAX)
                .ok_or_else(|| bad(format!("[fit] `seed` = {v}: must be an integer ≥ 0")))?
                as u64,
        };

        // Parameters: the optimisation file's parsing, then what a fit
        // needs more (continuous keys, a start inside the box).
        if file.parameter.is_empty() {
            return Err(bad(
                "no [[parameter]]: give at least one table with `key`, `min` and `max`".into(),
            ));
        }
        let parameters = parse_parameters(&file.parameter, &base, source)?;
        let mut start = Vec::new();
        for (i, p) in parameters.iter().enumerate() {
            let what = format!("[[parameter]] {} (`{}`)", i + 1, p.key);
            if p.integer {
                return Err(bad(format!(
                    "{what}: `{}` takes whole numbers; a fit needs continuous parameters (set it in the base scenario)",
                    p.key
                )));
            }
            if ["solver.", "simulation.", "metrics."]
                .iter()
                .any(|s| p.key.starts_with(s))
            {
                return Err(bad(format!(
                    "{what}: `{}` is a run setting, not a model parameter; a fit estimates robot, friction, gait, controller, initial or guidance keys (the solver's tolerances are [fit] rtol and atol)",
                    p.key
                )));
            }
            let x = base_value(&base, &p.key).ok_or_else(|| {
                bad(format!(
                    "{what}: the base scenario has no value for `{}` to start from; set one in [set]",
                    p.key
                ))
            })?;
            if !(x >= p.min && x <= p.max) {
                return Err(bad(format!(
                    "{what}: the start `{}` = {} (the base scenario's value after [set]) lies outside [min, max] = [{}, {}]; move the bounds or set a start in [set]",
                    p.key,
                    format_number(x),
                    format_number(p.min),
                    format_number(p.max)
                )));
            }
            start.push(x);
        }
        let keys = PointKeys::new(
            &base,
            &parameters.iter().map(|p| p.key.clone()).collect::<Vec<_>>(),
            source,
        )?;

        // Time offset.
        let time_offset = match &file.time_offset {
            None => TimeOffset::Given(0.0),
            Some(v) => parse_offset(v).map_err(|m| bad(format!("`time_offset` = {v}: {m}")))?,
        };
        let span = match &file.time_span {
            None => None,
            Some(v) => {
                let pair = v.as_array().filter(|a| a.len() == 2).and_then(|a| {
                    Some((number(&a[0])?, number(&a[1])?))
                        .filter(|(a, b)| a.is_finite() && b.is_finite() && a < b)
                });
                Some(pair.ok_or_else(|| {
                    bad(format!(
                        "`time_span` = {v}: must be [start, end] in seconds of the data's clock, start < end, both finite"
                    ))
                })?)
            }
        };

        // Columns.
        let names = column_names(base.robot.links as usize);
        let mut columns: Vec<FitColumn> = Vec::new();
        for name in &file.columns {
            if name == "t" {
                continue;
            }
            let index = names.iter().position(|n| n == name).ok_or_else(|| {
                let hint = if name.contains('_') {
                    format!(
                        " (the robot has {} links: per-link columns run from _1 to _{}, per-joint ones to _{})",
                        base.robot.links,
                        base.robot.links,
                        base.robot.links - 1
                    )
                } else {
                    String::new()
                };
                bad(format!(
                    "`columns`: unknown column `{name}`{hint}; columns are the simulator's CSV names: px, py, vx, vy, vt, heading, theta_i, dtheta_i, phi_i, phi_ref_i, u_i, x_i, y_i, power"
                ))
            })?;
            if columns.iter().any(|c| &c.name == name) {
                return Err(bad(format!("`columns`: `{name}` is given twice")));
            }
            let kind = column_kind(name);
            columns.push(FitColumn {
                name: name.clone(),
                index,
                kind,
                to_si: 1.0,
                unit: si_unit(name).to_string(),
                noise: None,
                weight: None,
            });
        }
        if columns.is_empty() {
            return Err(bad(
                "`columns` names no fitted column: give `t` and at least one of px, py, theta_i, x_i, y_i, phi_i, vt, …".into(),
            ));
        }
        let find = |columns: &[FitColumn], table: &str, name: &str| -> Result<usize, Error> {
            columns.iter().position(|c| c.name == name).ok_or_else(|| {
                bad(format!(
                    "`{table}.{name}`: `{name}` is not a fitted column (columns: {})",
                    columns
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
        };
        for (name, v) in &file.units {
            let i = find(&columns, "units", name)?;
            let unit = v.as_str().unwrap_or("");
            let c = &mut columns[i];
            c.to_si = match (c.kind, unit) {
                (ColumnKind::Angle, "rad") | (ColumnKind::Rate, "rad/s") => 1.0,
                (ColumnKind::Angle, "deg") | (ColumnKind::Rate, "deg/s") => {
                    std::f64::consts::PI / 180.0
                }
                (ColumnKind::Angle, _) => {
                    return Err(bad(format!(
                        "`units.{name}` = {v}: allowed values are \"rad\" and \"deg\""
                    )))
                }
                (ColumnKind::Rate, _) => {
                    return Err(bad(format!(
                        "`units.{name}` = {v}: allowed values are \"rad/s\" and \"deg/s\""
                    )))
                }
                (ColumnKind::Plain, _) => {
                    return Err(bad(format!(
                        "`units.{name}`: `{name}` is in {} (the simulator's unit); only angle columns (theta_i, phi_i, heading) and rates (dtheta_i) take a unit",
                        c.unit
                    )))
                }
            };
            c.unit = unit.to_string();
        }
        if !file.noise.is_empty() && !file.weights.is_empty() {
            return Err(bad(
                "give `noise` (σ per column) or `weights`, not both".into()
            ));
        }
        for (name, v) in &file.noise {
            let i = find(&columns, "noise", name)?;
            let s = positive(v).ok_or_else(|| {
                bad(format!(
                    "`noise.{name}` = {v}: must be a number > 0 (σ in the column's data unit, {})",
                    columns[i].unit
                ))
            })?;
            columns[i].noise = Some(s * columns[i].to_si);
        }
        for (name, v) in &file.weights {
            let i = find(&columns, "weights", name)?;
            let w = positive(v)
                .ok_or_else(|| bad(format!("`weights.{name}` = {v}: must be a number > 0")))?;
            columns[i].weight = Some(w);
        }
        let weighting = if !file.noise.is_empty() {
            if let Some(c) = columns.iter().find(|c| c.noise.is_none()) {
                return Err(bad(format!(
                    "`noise`: no σ for the fitted column `{}`; give one for every column, or none (then each column's σ is estimated)",
                    c.name
                )));
            }
            Weighting::Noise
        } else if !file.weights.is_empty() {
            for c in &mut columns {
                c.weight.get_or_insert(1.0);
            }
            Weighting::Weights
        } else {
            Weighting::Estimated
        };

        // The measured data.
        let data_path = dir.join(&file.data);
        let data = read_data(&data_path, &file.data, source, &columns, span, &time_offset)?;
        let p = parameters.len() + usize::from(matches!(time_offset, TimeOffset::Estimate { .. }));
        let samples = data.samples();
        if samples <= p {
            return Err(bad(format!(
                "data `{}`: {samples} measured values for {p} parameters; a fit needs more values than parameters",
                file.data
            )));
        }
        Ok(FitSpec {
            source: source.to_string(),
            base_path,
            data_path,
            title: file.title,
            base,
            parameters,
            start,
            time_offset,
            columns,
            weighting,
            data,
            settings: FitSettings {
                rtol,
                atol,
                max_iterations,
                cmaes_evaluations: global.then_some(evaluations),
                seed,
            },
            keys,
        })
    }

    /// The names of the estimated quantities, in order: the parameter
    /// keys, then [`TIME_OFFSET_KEY`] when it is estimated.
    pub fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.parameters.iter().map(|p| p.key.clone()).collect();
        if self.estimates_offset() {
            names.push(TIME_OFFSET_KEY.to_string());
        }
        names
    }

    /// Whether the time offset is estimated.
    pub fn estimates_offset(&self) -> bool {
        matches!(self.time_offset, TimeOffset::Estimate { .. })
    }

    /// The start values of [`names`](Self::names), in order.
    pub fn start_values(&self) -> Vec<f64> {
        let mut v = self.start.clone();
        if let TimeOffset::Estimate { start, .. } = self.time_offset {
            v.push(start);
        }
        v
    }

    /// The values of [`names`](Self::names) read from an estimates CSV
    /// (`snake-cli fit -o`: columns `key` and `estimate`); every name must
    /// have a row, with a finite estimate.
    pub fn read_estimates(&self, path: &Path) -> Result<Vec<f64>, Error> {
        let shown = path.display();
        let bad = |m: String| Error::input(format!("{shown}: {m}"));
        let bytes = snake_scenario::read_bounded(path, MAX_DATA_BYTES)
            .map_err(|e| bad(format!("cannot read the estimates: {e}")))?;
        let mut reader = csv::Reader::from_reader(bytes.as_slice());
        let header = reader
            .headers()
            .map_err(|e| bad(format!("cannot read its header: {e}")))?
            .clone();
        let col = |name: &str| {
            header.iter().position(|h| h == name).ok_or_else(|| {
                bad(format!(
                    "no `{name}` column: this is not an estimates CSV of `snake-cli fit -o`"
                ))
            })
        };
        let (k, e) = (col("key")?, col("estimate")?);
        let mut found: Vec<(String, f64)> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| bad(e.to_string()))?;
            let key = record.get(k).unwrap_or("").to_string();
            let v = record
                .get(e)
                .and_then(|x| x.trim().parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("the estimate of `{key}` is not a finite number")))?;
            found.push((key, v));
        }
        self.names()
            .iter()
            .map(|name| {
                found
                    .iter()
                    .find(|(k, _)| k == name)
                    .map(|(_, v)| *v)
                    .ok_or_else(|| {
                        bad(format!(
                            "no row for `{name}`, a quantity of the fit {}",
                            self.source
                        ))
                    })
            })
            .collect()
    }

    /// Checks that `values` has one value per [`names`](Self::names).
    pub fn check_values(&self, values: &[f64]) -> Result<(), Error> {
        let names = self.names();
        if values.len() == names.len() {
            Ok(())
        } else {
            Err(Error::input(format!(
                "{}: {} values for the {} quantities of the fit ({})",
                self.source,
                values.len(),
                names.len(),
                names.join(", ")
            )))
        }
    }

    /// The scenario at values `values` (as [`names`](Self::names): one per
    /// parameter, then the time offset when it is estimated, which does not
    /// enter the scenario).
    pub fn scenario_at(&self, values: &[f64]) -> Result<Scenario, Error> {
        self.check_values(values)?;
        self.keys
            .scenario(&values[..self.parameters.len()], 0)
            .map_err(Error::input)
    }
}

fn parse_offset(v: &toml::Value) -> Result<TimeOffset, String> {
    if let Some(t) = number(v) {
        return if t.is_finite() {
            Ok(TimeOffset::Given(t))
        } else {
            Err("must be a finite number of seconds".into())
        };
    }
    let Some(table) = v.as_table() else {
        return Err("must be a number of seconds, or { min = …, max = … } to estimate it".into());
    };
    for k in table.keys() {
        if !["min", "max", "start"].contains(&k.as_str()) {
            return Err(format!(
                "unknown key `{k}`; an estimated offset takes `min`, `max` and optionally `start`"
            ));
        }
    }
    let get = |k: &str| table.get(k).and_then(number).filter(|x| x.is_finite());
    let (Some(min), Some(max)) = (get("min"), get("max")) else {
        return Err("an estimated offset needs finite `min` and `max` (s)".into());
    };
    if min >= max {
        return Err(format!(
            "`min` = {} must be below `max` = {}",
            format_number(min),
            format_number(max)
        ));
    }
    let start = match table.get("start") {
        None => 0.5 * (min + max),
        Some(s) => get("start")
            .filter(|s| *s >= min && *s <= max)
            .ok_or_else(|| format!("`start` = {s} must be a number in [min, max]"))?,
    };
    Ok(TimeOffset::Estimate { min, max, start })
}

/// A measured cell: a number, or missing (empty, NaN, NA).
fn cell(text: &str) -> Option<Option<f64>> {
    let t = text.trim();
    if t.is_empty() || t.eq_ignore_ascii_case("nan") || t.eq_ignore_ascii_case("na") {
        return Some(None);
    }
    let v: f64 = t.parse().ok()?;
    if v.is_finite() {
        Some(Some(v))
    } else {
        None
    }
}

fn read_data(
    path: &Path,
    shown: &str,
    source: &str,
    columns: &[FitColumn],
    span: Option<(f64, f64)>,
    offset: &TimeOffset,
) -> Result<FitData, Error> {
    let bad = |message: String| Error::input(format!("{source}: data `{shown}`: {message}"));
    let bytes = snake_scenario::read_bounded(path, MAX_DATA_BYTES)
        .map_err(|e| bad(format!("cannot read it: {e}")))?;
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes));
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(format!("cannot read its header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let position = |name: &str| header.iter().position(|h| h == name);
    let t_col = position("t").ok_or_else(|| {
        bad(format!(
            "no time column `t` in its header ({})",
            header.join(",")
        ))
    })?;
    let mut cols = Vec::new();
    for c in columns {
        cols.push(position(&c.name).ok_or_else(|| {
            bad(format!(
                "no column `{}` in its header ({})",
                c.name,
                header.join(",")
            ))
        })?);
    }
    let earliest = offset.largest();
    let mut times = Vec::new();
    let mut values = vec![Vec::new(); columns.len()];
    let mut rows_read = 0usize;
    let mut previous: Option<f64> = None;
    for (i, record) in reader.records().enumerate() {
        let line = i + 2;
        let record = record.map_err(|e| bad(format!("row {line}: {e}")))?;
        rows_read += 1;
        let t = match record.get(t_col).and_then(cell) {
            Some(Some(t)) => t,
            _ => {
                return Err(bad(format!(
                    "row {line}: `t` = \"{}\" is not a finite number",
                    record.get(t_col).unwrap_or("")
                )))
            }
        };
        if let Some(p) = previous {
            if t <= p {
                return Err(bad(format!(
                    "row {line}: `t` = {} does not increase (the previous row's is {}); the time column must be strictly increasing",
                    format_number(t),
                    format_number(p)
                )));
            }
        }
        previous = Some(t);
        let mut row = Vec::with_capacity(cols.len());
        for (c, &j) in columns.iter().zip(&cols) {
            let text = record.get(j).unwrap_or("");
            let v = cell(text).ok_or_else(|| {
                bad(format!(
                    "row {line}: `{}` = \"{text}\" is not a number (a missing sample is an empty cell or NaN)",
                    c.name
                ))
            })?;
            row.push(v.map(|v| v * c.to_si).unwrap_or(f64::NAN));
        }
        let inside = span.is_none_or(|(a, b)| t >= a && t <= b) && t >= earliest;
        if inside && row.iter().any(|v| !v.is_nan()) {
            times.push(t);
            for (column, v) in values.iter_mut().zip(row) {
                column.push(v);
            }
        }
    }
    if rows_read == 0 {
        return Err(bad("it has no data rows".into()));
    }
    if !times.is_empty() {
        if let Some((c, _)) = columns
            .iter()
            .zip(&values)
            .find(|(_, v)| v.iter().all(|x| x.is_nan()))
        {
            return Err(bad(format!(
                "column `{}` has no measured sample in the fit's time range (every cell is missing)",
                c.name
            )));
        }
    }
    if times.is_empty() {
        return Err(bad(format!(
            "no measured sample overlaps the fit's time range: the simulation starts at data time {} s{}, and the data run from t = {} to {} s",
            format_number(earliest),
            match span {
                Some((a, b)) => format!(", `time_span` = [{}, {}]", format_number(a), format_number(b)),
                None => String::new(),
            },
            format_number(first_time(&bytes).unwrap_or(f64::NAN)),
            format_number(previous.unwrap_or(f64::NAN)),
        )));
    }
    let rows_left_out = rows_read - times.len();
    Ok(FitData {
        times,
        values,
        rows_read,
        rows_left_out,
    })
}

/// The first row's time (for a message).
fn first_time(bytes: &[u8]) -> Option<f64> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let t = reader.headers().ok()?.iter().position(|h| h == "t")?;
    let record = reader.records().next()?.ok()?;
    cell(record.get(t)?)?
}
