//! Sweep files, their parameters and designs, and the expansion into
//! cases.
//!
//! A sweep file (TOML):
//!
//! ```toml
//! base = "paper.toml"          # base scenario, relative to this file
//! title = "…"                  # optional: title of the figures
//! design = "grid"              # optional: "grid" (default), "zip",
//!                              # "latin_hypercube" or "random"
//! # samples = 100              # sampled designs: number of cases
//! # seed = 1                   # sampled designs: the generator's seed (default 0)
//!
//! [set]                        # optional: applied to every case first
//! friction.ct = 1.0
//!
//! [[parameter]]                # one or more of these
//! key = "friction.cn"
//! values = [1, 2, 5]           # an explicit list, or:
//! # start = 1.0
//! # stop = 20.0
//! # count = 20               # or, as MATLAB's start:step:stop,
//! # step = 1.0                # (stop is included when a whole number
//!                              # of steps reaches it; negative to count down)
//! # spacing = "linear"         # or "log"
//! # min = 1.0                  # sampled designs: the range instead
//! # max = 20.0
//!
//! [metrics]                    # optional
//! periods = 5                  # K: average over the last K gait periods
//! ```
//!
//! Grid cases are numbered row-major: the last parameter varies fastest.
//! Every case is built and validated before any runs, so a bad sweep file
//! fails at once.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use snake_scenario::Scenario;
use snake_scenario::{read_text_bounded, MAX_INPUT_BYTES};

use crate::design::{scale, unit_samples, Design};
use crate::{format_number, Error};

/// Most cases one sweep may have.
pub const MAX_CASES: usize = 100_000;

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    base: String,
    title: Option<String>,
    design: Option<Design>,
    #[serde(default, deserialize_with = "snake_scenario::optional_integer")]
    samples: Option<i64>,
    #[serde(default, deserialize_with = "snake_scenario::optional_integer")]
    seed: Option<i64>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    parameter: Vec<ParameterFile>,
    #[serde(default)]
    metrics: MetricsFile,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterFile {
    key: String,
    values: Option<Vec<toml::Value>>,
    start: Option<toml::Value>,
    stop: Option<toml::Value>,
    #[serde(default, deserialize_with = "snake_scenario::optional_integer")]
    count: Option<i64>,
    step: Option<toml::Value>,
    spacing: Option<Spacing>,
    min: Option<toml::Value>,
    max: Option<toml::Value>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricsFile {
    #[serde(default, deserialize_with = "snake_scenario::optional_integer")]
    periods: Option<i64>,
}

/// How start/stop/count values (or sampled values) are spaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Evenly spaced values.
    #[default]
    Linear,
    /// Evenly spaced logarithms (start and stop > 0).
    Log,
}

/// One swept parameter, its values typed as the scenario key wants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// `section.key`.
    pub key: String,
    /// The values, in order (for a sampled design: one per case).
    pub values: Vec<toml::Value>,
    /// Log spacing (for plots); false for explicit lists and linear spacing.
    pub log: bool,
}

/// One case: its index, its parameter values and its scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Position in the sweep (row of the summary), from 0.
    pub index: usize,
    /// One value per parameter.
    pub values: Vec<toml::Value>,
    /// The base scenario with the case's values applied.
    pub scenario: Scenario,
}

/// A parsed, validated sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Where it came from (for messages).
    pub source: String,
    /// The base scenario's path as resolved.
    pub base_path: PathBuf,
    /// Title for the figures (`title = "…"`), if given.
    pub title: Option<String>,
    /// How the parameters combine.
    pub design: Design,
    /// The base scenario, `[set]` applied.
    pub base: Scenario,
    /// The parameters (at least one).
    pub parameters: Vec<Parameter>,
    /// K, the number of whole gait periods averaged over (None: default).
    pub periods: Option<u32>,
    /// Every case, in order.
    pub cases: Vec<Case>,
}

/// Text of a TOML value for messages, file names and the summary.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format_number(*f),
        other => other.to_string(),
    }
}

fn as_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// What type a scenario key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyKind {
    /// An integer (`robot.links`, `solver.max_steps`).
    Integer,
    /// A number.
    Float,
    /// Text (`controller.kind`, …).
    String,
}

/// The type of a scenario key, or None for an unknown key.
pub fn key_kind(scenario: &Scenario, key: &str) -> Option<KeyKind> {
    if snake_scenario::is_nested_key(key) {
        // A world key by its path (`obstacles.lattice.spacing`,
        // `terrain.patch.0.mu_n`): its entry must exist in the base.
        return match snake_scenario::nested_value(scenario, key) {
            Some(toml::Value::Integer(_)) => Some(KeyKind::Integer),
            Some(toml::Value::String(_)) => Some(KeyKind::String),
            Some(_) => Some(KeyKind::Float),
            None if key.starts_with("terrain.patch.") => Some(KeyKind::Float),
            None => None,
        };
    }
    if !snake_scenario::KEYS.contains(&key) {
        return None;
    }
    let (section, field) = key.split_once('.')?;
    let table = toml::Table::try_from(scenario).ok()?;
    match table.get(section).and_then(|s| s.get(field)) {
        Some(toml::Value::Integer(_)) => Some(KeyKind::Integer),
        Some(toml::Value::String(_)) => Some(KeyKind::String),
        // Floats, and optional floats left out (solver.max_step).
        _ => Some(KeyKind::Float),
    }
}

pub(crate) fn unknown_key(key: &str) -> String {
    let hint = match snake_scenario::nearest_key(key) {
        Some(k) => format!(" (did you mean `{k}`?)"),
        None => format!("; valid keys: {}", snake_scenario::KEYS.join(", ")),
    };
    format!("unknown scenario key `{key}`{hint}")
}

/// Types raw values as `key` wants them (numbers as floats, whole numbers
/// for integer keys, text for text keys).
pub fn typed_values(
    base: &Scenario,
    key: &str,
    raw: Vec<toml::Value>,
    source: &str,
) -> Result<Vec<toml::Value>, Error> {
    let bad = |message: String| Error::input(format!("{source}: {message}"));
    let kind = key_kind(base, key).ok_or_else(|| bad(unknown_key(key)))?;
    let mut values = Vec::with_capacity(raw.len());
    for v in raw {
        let typed = match (kind, &v) {
            (KeyKind::String, toml::Value::String(_)) => v.clone(),
            (KeyKind::Float, _) if as_number(&v).is_some() => {
                toml::Value::Float(as_number(&v).unwrap())
            }
            (KeyKind::Integer, toml::Value::Integer(_)) => v.clone(),
            (KeyKind::Integer, toml::Value::Float(f)) => match snake_scenario::integral_float(*f) {
                Ok(i) => toml::Value::Integer(i),
                Err(reason) => return Err(bad(format!("value {v}: {key} {reason}"))),
            },
            (KeyKind::Integer, _) => {
                return Err(bad(format!("value {v}: {key} must be an integer")))
            }
            (KeyKind::Float, _) => return Err(bad(format!("value {v}: `{key}` takes numbers"))),
            (KeyKind::String, _) => {
                return Err(bad(format!("value {v}: `{key}` takes text values")))
            }
        };
        values.push(typed);
    }
    Ok(values)
}

/// Applies `[set]`-style assignments (`section.key` → value) to `base`:
/// all of them first, then one validation (as `--set` and Python's
/// `with_overrides` do), so related keys (a longer duration and a coarser
/// output interval; more links and banded dynamics) may be given together
/// in any order.
pub fn apply_set(
    base: Scenario,
    set: &[(String, toml::Value)],
    source: &str,
) -> Result<Scenario, Error> {
    // The core's apply-then-validate path takes `key=value` text; a TOML
    // value's Display is TOML, which `parse_override` reads back.
    let assignments: Vec<String> = set.iter().map(|(k, v)| format!("{k}={v}")).collect();
    base.with_overrides_str(&assignments, source)
        .map_err(Error::input)
}

/// A study file (sweep or optimisation) read for parsing: its text, its
/// name for messages, and the directory its `base` is relative to.
pub(crate) struct StudyFile {
    pub text: String,
    pub source: String,
    pub dir: PathBuf,
}

impl StudyFile {
    /// Reads `path` (bounded, as scenario files are); `kind` names the
    /// file in the error ("sweep", "optimisation").
    pub fn read(path: &Path, kind: &str) -> Result<StudyFile, Error> {
        let source = path.display().to_string();
        let text = read_text_bounded(path, MAX_INPUT_BYTES)
            .map_err(|e| Error::input(format!("{source}: cannot read {kind} file: {e}")))?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(StudyFile { text, source, dir })
    }
}

/// Applies a file's `[set]` table to `base` with [`apply_set`]: section
/// tables (`[set] friction.ct = 1`, i.e. `{ friction = { ct = 1 } }`) or
/// quoted full keys (`"friction.ct" = 1`). Sweep and optimisation files
/// share it.
pub fn apply_set_table(base: Scenario, set: &toml::Table, source: &str) -> Result<Scenario, Error> {
    let mut assignments = Vec::new();
    for (name, value) in set {
        match value {
            toml::Value::Table(fields) => assignments.extend(
                fields
                    .iter()
                    .map(|(f, v)| (format!("{name}.{f}"), v.clone())),
            ),
            other => assignments.push((name.clone(), other.clone())),
        }
    }
    apply_set(base, &assignments, source)
}

impl Sweep {
    /// Reads and validates a sweep file; `periods` (from the command line)
    /// overrides the file's `[metrics] periods`.
    pub fn from_file(path: &Path, periods: Option<u32>) -> Result<Sweep, Error> {
        let file = StudyFile::read(path, "sweep")?;
        Sweep::from_toml_str(&file.text, &file.source, &file.dir, periods)
    }

    /// Parses and validates sweep text; `base` is resolved against `dir`.
    pub fn from_toml_str(
        text: &str,
        source: &str,
        dir: &Path,
        periods: Option<u32>,
    ) -> Result<Sweep, Error> {
        let bad = |message: String| Error::input(format!("{source}: {message}"));
        let file: SweepFile = toml::from_str(text).map_err(|e| {
            bad(snake_scenario::plain_toml_error(
                text,
                &e,
                &["set", "metrics"],
                &["parameter"],
            ))
        })?;

        let base_path = dir.join(&file.base);
        let base = Scenario::from_file(&base_path)
            .map_err(|e| bad(format!("base scenario `{}`: {e}", file.base)))?;

        let base = apply_set_table(base, &file.set, &format!("{source} [set]"))?;

        let design = file.design.unwrap_or_default();
        if file.parameter.is_empty() {
            return Err(bad(
                "no [[parameter]]: a sweep needs at least one parameter (one is a line, two a grid)"
                    .into(),
            ));
        }
        let sampled = if design.is_sampled() {
            let samples = file.samples.ok_or_else(|| {
                bad(format!(
                    "design = \"{}\" needs `samples` (from 1 to {MAX_CASES})",
                    design.name()
                ))
            })?;
            if !(1..=MAX_CASES as i64).contains(&samples) {
                return Err(bad(format!(
                    "`samples` = {samples}: must be an integer from 1 to {MAX_CASES}"
                )));
            }
            let seed = file.seed.unwrap_or(0);
            if seed < 0 {
                return Err(bad(format!("`seed` = {seed}: must be an integer ≥ 0")));
            }
            Some((samples as usize, seed as u64))
        } else {
            for (name, given) in [
                ("samples", file.samples.is_some()),
                ("seed", file.seed.is_some()),
            ] {
                if given {
                    return Err(bad(format!(
                        "`{name}` is for design = \"latin_hypercube\" or \"random\", not \"{}\"",
                        design.name()
                    )));
                }
            }
            None
        };

        let mut parameters: Vec<Parameter> = Vec::new();
        let mut ranges = Vec::new();
        for (i, p) in file.parameter.iter().enumerate() {
            let what = format!("{source} [[parameter]] {} (`{}`)", i + 1, p.key);
            if parameters.iter().any(|q| q.key == p.key) {
                return Err(bad(format!("parameter `{}` is given twice", p.key)));
            }
            match sampled {
                None => parameters.push(resolve_parameter(p, &base, &what)?),
                Some(_) => {
                    let range = resolve_range(p, &base, &what)?;
                    parameters.push(Parameter {
                        key: p.key.clone(),
                        values: Vec::new(),
                        log: range.log,
                    });
                    ranges.push(range);
                }
            }
        }
        if let Some((samples, seed)) = sampled {
            let units = unit_samples(design, samples, ranges.len(), seed);
            for (d, (p, r)) in parameters.iter_mut().zip(&ranges).enumerate() {
                p.values = units
                    .iter()
                    .map(|u| {
                        let x = scale(u[d], r.min, r.max, r.log, r.integer);
                        if r.integer {
                            toml::Value::Integer(x as i64)
                        } else {
                            toml::Value::Float(x)
                        }
                    })
                    .collect();
            }
        }

        // `--periods` and `[metrics] periods` have the one range of the
        // scenario's `metrics.periods`.
        let check = |name: &str, k: i64| {
            snake_scenario::check_periods(k)
                .map_err(|reason| bad(format!("{name} = {k}: {reason}")))
        };
        let periods = match (periods, file.metrics.periods) {
            (Some(k), _) => Some(check("--periods", i64::from(k))?),
            (None, Some(k)) => Some(check("metrics.periods", k)?),
            (None, None) => None,
        };
        Sweep::assemble(
            source, base_path, file.title, design, base, parameters, periods,
        )
    }

    /// A sweep built in code: `base` (with `fixed` applied first), the
    /// parameters as key → values (typed as each key wants; numbers for
    /// number keys, whole numbers for integer keys), combined by `design`
    /// (`Grid` or `Zip`; sampled designs come from sweep files, or pass
    /// their drawn values with `Zip`).
    pub fn from_parts(
        base: Scenario,
        base_path: PathBuf,
        source: &str,
        parameters: Vec<(String, Vec<toml::Value>)>,
        fixed: &[(String, toml::Value)],
        design: Design,
        periods: Option<u32>,
    ) -> Result<Sweep, Error> {
        let bad = |message: String| Error::input(format!("{source}: {message}"));
        if design.is_sampled() {
            return Err(bad(format!(
                "design \"{}\" is drawn from `min`/`max` in a sweep file; here give the values and design \"zip\"",
                design.name()
            )));
        }
        let base = apply_set(base, fixed, &format!("{source} fixed"))?;
        if parameters.is_empty() {
            return Err(bad("no parameters: a sweep needs at least one".into()));
        }
        let mut params: Vec<Parameter> = Vec::new();
        for (key, raw) in parameters {
            let what = format!("{source} parameter `{key}`");
            if params.iter().any(|q| q.key == key) {
                return Err(bad(format!("parameter `{key}` is given twice")));
            }
            if raw.is_empty() {
                return Err(Error::input(format!("{what}: no values")));
            }
            let values = typed_values(&base, &key, raw, &what)?;
            params.push(Parameter {
                key,
                values,
                log: false,
            });
        }
        if let Some(k) = periods {
            snake_scenario::check_periods(i64::from(k))
                .map_err(|reason| bad(format!("periods = {k}: {reason}")))?;
        }
        Sweep::assemble(source, base_path, None, design, base, params, periods)
    }

    /// Checks the case count and builds and validates every case.
    pub fn assemble(
        source: &str,
        base_path: PathBuf,
        title: Option<String>,
        design: Design,
        base: Scenario,
        parameters: Vec<Parameter>,
        periods: Option<u32>,
    ) -> Result<Sweep, Error> {
        let mut sweep = Sweep {
            source: source.to_string(),
            base_path,
            title,
            design,
            base,
            parameters,
            periods,
            cases: Vec::new(),
        };
        sweep.cases = sweep.expand()?;
        Ok(sweep)
    }

    /// Number of cases the design gives.
    fn case_count(&self) -> Result<usize, Error> {
        let bad = |message: String| Error::input(format!("{}: {message}", self.source));
        let counts: Vec<usize> = self.parameters.iter().map(|p| p.values.len()).collect();
        let total = match self.design {
            Design::Grid => counts
                .iter()
                .try_fold(1usize, |a, &n| a.checked_mul(n))
                .unwrap_or(usize::MAX),
            _ => {
                let first = counts[0];
                if let Some((p, n)) = self
                    .parameters
                    .iter()
                    .zip(&counts)
                    .find(|(_, &n)| n != first)
                {
                    return Err(bad(format!(
                        "design = \"zip\": every parameter needs the same number of values; `{}` has {first}, `{}` has {n}",
                        self.parameters[0].key, p.key
                    )));
                }
                first
            }
        };
        if total > MAX_CASES {
            return Err(bad(format!(
                "{total} cases: at most {MAX_CASES} are allowed"
            )));
        }
        Ok(total)
    }

    /// The values of case `index`.
    fn case_values(&self, index: usize) -> Vec<toml::Value> {
        match self.design {
            Design::Grid => {
                let mut values = Vec::with_capacity(self.parameters.len());
                let mut rest = index;
                for p in self.parameters.iter().rev() {
                    values.push(p.values[rest % p.values.len()].clone());
                    rest /= p.values.len();
                }
                values.reverse();
                values
            }
            _ => self
                .parameters
                .iter()
                .map(|p| p.values[index].clone())
                .collect(),
        }
    }

    /// Builds and validates every case.
    fn expand(&self) -> Result<Vec<Case>, Error> {
        let total = self.case_count()?;
        let mut cases = Vec::with_capacity(total);
        for index in 0..total {
            let values = self.case_values(index);
            let what = format!(
                "{}: case {index} ({})",
                self.source,
                describe(&self.parameters, &values)
            );
            let assignments: Vec<(String, toml::Value)> = self
                .parameters
                .iter()
                .zip(&values)
                .map(|(p, v)| (p.key.clone(), v.clone()))
                .collect();
            let scenario = apply_set(self.base.clone(), &assignments, &what)?;
            cases.push(Case {
                index,
                values,
                scenario,
            });
        }
        Ok(cases)
    }

    /// The sweep as TOML text (every case's scenario is rebuilt from the
    /// base and the parameters); [`Sweep::from_state`] reads it back to an
    /// equal sweep. Used to send a sweep to other processes (pickling).
    pub fn to_state(&self) -> String {
        let state = State {
            source: self.source.clone(),
            base_path: self.base_path.display().to_string(),
            title: self.title.clone(),
            design: self.design,
            periods: self.periods,
            base: toml::Table::try_from(&self.base).expect("a scenario always serialises"),
            parameter: self.parameters.clone(),
        };
        toml::to_string(&state).expect("a sweep always serialises")
    }

    /// Reads [`Sweep::to_state`]'s text.
    pub fn from_state(text: &str) -> Result<Sweep, Error> {
        let state: State = toml::from_str(text).map_err(|e| {
            Error::input(format!("not a sweep state: {}", e.to_string().trim_end()))
        })?;
        let base: Scenario = toml::Value::Table(state.base)
            .try_into()
            .map_err(|e: toml::de::Error| Error::input(format!("not a sweep state: {e}")))?;
        Sweep::assemble(
            &state.source,
            PathBuf::from(state.base_path),
            state.title,
            state.design,
            base,
            state.parameter,
            state.periods,
        )
    }

    /// Most joints of any case (the number of per-joint columns).
    pub fn max_joints(&self) -> usize {
        self.cases
            .iter()
            .map(|c| c.scenario.robot.links as usize - 1)
            .max()
            .unwrap_or(0)
    }

    /// Checks that every case's trajectory can be written (`--keep`): the
    /// size limits of [`Scenario::check_output_size`], which a summary-only
    /// sweep does not have. The error names the first case that is too
    /// large, so a sweep fails before its first case runs.
    pub fn check_keep(&self) -> Result<(), Error> {
        for case in &self.cases {
            let what = format!(
                "{} case {} ({}) with --keep",
                self.source,
                case.index,
                describe(&self.parameters, &case.values)
            );
            case.scenario
                .check_output_size(&what)
                .map_err(Error::input)?;
        }
        Ok(())
    }

    /// The settings that do nothing ([`Scenario::warnings`]) in the base
    /// scenario or any case, once per key, in the order first met; a
    /// warning that holds in only some cases says in how many.
    pub fn warnings(&self) -> Vec<snake_scenario::ScenarioWarning> {
        let mut found: Vec<(snake_scenario::ScenarioWarning, usize)> = Vec::new();
        for case in &self.cases {
            for w in case.scenario.warnings() {
                match found.iter_mut().find(|(f, _)| f.key == w.key) {
                    Some((_, n)) => *n += 1,
                    None => found.push((w, 1)),
                }
            }
        }
        let total = self.cases.len();
        found
            .into_iter()
            .map(|(mut w, n)| {
                if n < total {
                    w.message.push_str(&format!(" (in {n} of {total} cases)"));
                }
                w
            })
            .collect()
    }
}

/// What [`Sweep::to_state`] writes.
#[derive(Serialize, Deserialize)]
struct State {
    source: String,
    base_path: String,
    title: Option<String>,
    design: Design,
    periods: Option<u32>,
    base: toml::Table,
    parameter: Vec<Parameter>,
}

/// `friction.cn = 3, robot.links = 5`.
pub fn describe(parameters: &[Parameter], values: &[toml::Value]) -> String {
    parameters
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{} = {}", p.key, value_text(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn resolve_parameter(p: &ParameterFile, base: &Scenario, source: &str) -> Result<Parameter, Error> {
    let bad = |message: String| Error::input(format!("{source}: {message}"));
    let kind = key_kind(base, &p.key).ok_or_else(|| bad(unknown_key(&p.key)))?;
    if p.min.is_some() || p.max.is_some() {
        return Err(bad(
            "`min`/`max` are for design = \"latin_hypercube\" or \"random\"; a grid or zip takes `values` or `start`/`stop`/`count`".into(),
        ));
    }
    let range_given = p.start.is_some()
        || p.stop.is_some()
        || p.count.is_some()
        || p.step.is_some()
        || p.spacing.is_some();
    let (raw, log): (Vec<toml::Value>, bool) = match (&p.values, range_given) {
        (Some(_), true) => {
            return Err(bad(
                "give either `values` or `start`/`stop`/`count` (or `step`), not both".into(),
            ))
        }
        (Some(values), false) => {
            if values.is_empty() {
                return Err(bad("`values` is empty".into()));
            }
            (values.clone(), false)
        }
        (None, false) => {
            return Err(bad(
                "no values: give `values = [...]` or `start`, `stop` and `count`".into(),
            ))
        }
        (None, true) => {
            if kind == KeyKind::String {
                return Err(bad("a text key takes an explicit `values` list".into()));
            }
            let start = finite(&p.start, "start", &bad)?;
            let stop = finite(&p.stop, "stop", &bad)?;
            if p.step.is_some() {
                if p.count.is_some() {
                    return Err(bad("give `count` or `step`, not both".into()));
                }
                if p.spacing == Some(Spacing::Log) {
                    return Err(bad(
                        "`step` is for linear spacing; log spacing takes `count`".into(),
                    ));
                }
                let step = finite(&p.step, "step", &bad)?;
                let values = stepped(start, stop, step).map_err(bad)?;
                let values = values.into_iter().map(toml::Value::Float).collect();
                return Ok(Parameter {
                    key: p.key.clone(),
                    values: typed_values(base, &p.key, values, source)?,
                    log: false,
                });
            }
            let count = p.count.ok_or_else(|| {
                bad(
                    "`count` (or `step`) is missing: give `start`, `stop` and `count` or `step`"
                        .into(),
                )
            })?;
            if !(1..=MAX_CASES as i64).contains(&count) {
                return Err(bad(format!(
                    "`count` = {count}: must be an integer from 1 to {MAX_CASES}"
                )));
            }
            let spacing = p.spacing.unwrap_or_default();
            if spacing == Spacing::Log && !(start > 0.0 && stop > 0.0) {
                return Err(bad("log spacing needs `start` > 0 and `stop` > 0".into()));
            }
            let values = spaced(start, stop, count as usize, spacing)
                .into_iter()
                .map(toml::Value::Float)
                .collect();
            (values, spacing == Spacing::Log)
        }
    };
    Ok(Parameter {
        key: p.key.clone(),
        values: typed_values(base, &p.key, raw, source)?,
        log,
    })
}

fn finite(
    v: &Option<toml::Value>,
    name: &str,
    bad: &dyn Fn(String) -> Error,
) -> Result<f64, Error> {
    let v = v
        .as_ref()
        .ok_or_else(|| bad(format!("`{name}` is missing")))?;
    as_number(v)
        .filter(|x| x.is_finite())
        .ok_or_else(|| bad(format!("`{name}` = {v}: must be a finite number")))
}

/// A sampled parameter's range.
struct Range {
    min: f64,
    max: f64,
    log: bool,
    integer: bool,
}

fn resolve_range(p: &ParameterFile, base: &Scenario, source: &str) -> Result<Range, Error> {
    let bad = |message: String| Error::input(format!("{source}: {message}"));
    let kind = key_kind(base, &p.key).ok_or_else(|| bad(unknown_key(&p.key)))?;
    if p.values.is_some()
        || p.start.is_some()
        || p.stop.is_some()
        || p.count.is_some()
        || p.step.is_some()
    {
        return Err(bad(
            "a sampled design (latin_hypercube, random) takes `min` and `max` (and optionally `spacing`), not `values` or `start`/`stop`/`count`/`step`".into(),
        ));
    }
    if kind == KeyKind::String {
        return Err(bad(
            "a text key cannot be sampled; use design = \"grid\" or \"zip\" with `values`".into(),
        ));
    }
    let min = finite(&p.min, "min", &bad)?;
    let max = finite(&p.max, "max", &bad)?;
    if min > max {
        return Err(bad(format!(
            "`min` = {} is above `max` = {}",
            format_number(min),
            format_number(max)
        )));
    }
    let integer = kind == KeyKind::Integer;
    if integer && (min.fract() != 0.0 || max.fract() != 0.0) {
        return Err(bad(format!(
            "`{}` takes integers: `min` and `max` must be whole numbers",
            p.key
        )));
    }
    let log = p.spacing.unwrap_or_default() == Spacing::Log;
    if log && min <= 0.0 {
        return Err(bad("log spacing needs `min` > 0 and `max` > 0".into()));
    }
    Ok(Range {
        min,
        max,
        log,
        integer,
    })
}

/// `count` values from `start` to `stop` inclusive; the ends are exact.
pub fn spaced(start: f64, stop: f64, count: usize, spacing: Spacing) -> Vec<f64> {
    if count == 1 {
        return vec![start];
    }
    let last = (count - 1) as f64;
    (0..count)
        .map(|i| {
            if i == 0 {
                start
            } else if i == count - 1 {
                stop
            } else {
                // Multiply before dividing, so that integer steps come out
                // exact (1 + 19·3/19 = 4, not 3.9999999999999996).
                let i = i as f64;
                match spacing {
                    Spacing::Linear => start + (stop - start) * i / last,
                    Spacing::Log => (start.ln() + (stop.ln() - start.ln()) * i / last).exp(),
                }
            }
        })
        .collect()
}

/// `start`, `start + step`, … up to `stop` (MATLAB's `start:step:stop`):
/// `stop` is included when a whole number of steps reaches it (to a
/// relative 1e-9 of a step, and then it is exactly `stop`). Errors: a zero
/// step, a step away from `stop`, more than [`MAX_CASES`] values.
pub fn stepped(start: f64, stop: f64, step: f64) -> Result<Vec<f64>, String> {
    let shown = format_number(step);
    if step == 0.0 {
        return Err(format!("`step` = {shown}: must not be 0"));
    }
    if (stop - start) * step < 0.0 {
        let (dir, need) = if stop > start {
            ("above", "positive")
        } else {
            ("below", "negative")
        };
        return Err(format!(
            "`step` = {shown}: `stop` = {} is {dir} `start` = {}, so `step` must be {need}",
            format_number(stop),
            format_number(start)
        ));
    }
    let steps = ((stop - start) / step * (1.0 + 1e-12) + 1e-9).floor();
    if !steps.is_finite() || steps >= MAX_CASES as f64 {
        return Err(format!(
            "`step` = {shown} from {} to {} gives {} values: at most {MAX_CASES} are allowed (use a larger `step`)",
            format_number(start),
            format_number(stop),
            if steps.is_finite() { format!("{}", steps + 1.0) } else { "too many".into() }
        ));
    }
    let n = steps as usize + 1;
    Ok((0..n)
        .map(|i| {
            let x = start + i as f64 * step;
            if i + 1 == n && ((x - stop) / step).abs() < 1e-9 {
                stop
            } else {
                x
            }
        })
        .collect())
}

/// File name of a kept case: `case_003_cn=3.csv`.
pub fn case_file_name(parameters: &[Parameter], case: &Case) -> String {
    let mut name = format!("case_{:03}", case.index);
    for (p, v) in parameters.iter().zip(&case.values) {
        let field = p.key.rsplit('.').next().unwrap_or(&p.key);
        let text: String = value_text(v)
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "+-._".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        name.push_str(&format!("_{field}={text}"));
    }
    name.push_str(".csv");
    name
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_spacing_hits_integers_exactly() {
        let v = spaced(1.0, 20.0, 20, Spacing::Linear);
        assert_eq!(v, (1..=20).map(f64::from).collect::<Vec<_>>());
        assert_eq!(spaced(2.0, 5.0, 1, Spacing::Linear), vec![2.0]);
    }

    #[test]
    fn steps_match_matlab_colon() {
        // 0:0.1:1 has 11 values, the last exactly 1; 1:2:8 stops at 7.
        let v = stepped(0.0, 1.0, 0.1).unwrap();
        assert_eq!(v.len(), 11);
        assert_eq!((v[0], v[10]), (0.0, 1.0));
        assert_eq!(stepped(1.0, 8.0, 2.0).unwrap(), vec![1.0, 3.0, 5.0, 7.0]);
        assert_eq!(stepped(10.0, 1.0, -3.0).unwrap(), vec![10.0, 7.0, 4.0, 1.0]);
        assert_eq!(stepped(2.0, 2.0, 1.0).unwrap(), vec![2.0]);
        // Each value is one step from the last (to rounding).
        for w in v.windows(2) {
            assert!((w[1] - w[0] - 0.1).abs() < 1e-12, "{v:?}");
        }
        assert!(stepped(0.0, 1.0, 0.0)
            .unwrap_err()
            .contains("must not be 0"));
        assert!(stepped(0.0, 1.0, -0.1)
            .unwrap_err()
            .contains("must be positive"));
        assert!(stepped(1.0, 0.0, 0.1)
            .unwrap_err()
            .contains("must be negative"));
        assert!(stepped(0.0, 1.0, 1e-9).unwrap_err().contains("at most"));
    }

    #[test]
    fn log_spacing_is_geometric_with_exact_ends() {
        let v = spaced(1e-6, 1e-2, 5, Spacing::Log);
        assert_eq!((v[0], v[4]), (1e-6, 1e-2));
        for w in v.windows(2) {
            assert!((w[1] / w[0] / 10.0 - 1.0).abs() < 1e-12, "{v:?}");
        }
    }
}

/// Some cases of a sweep, self-contained: what a remote worker needs to
/// compute their summary rows (the rows equal those of the whole sweep).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chunk {
    /// The sweep's K (see [`Sweep::periods`]).
    pub periods: Option<u32>,
    /// The sweep's per-joint column count ([`Sweep::max_joints`]).
    pub joints: usize,
    /// The cases, in order.
    pub case: Vec<Case>,
}

impl Sweep {
    /// The cases `indices` as a [`Chunk`]. Panics if an index is out of
    /// range.
    pub fn chunk(&self, indices: &[usize]) -> Chunk {
        Chunk {
            periods: self.periods,
            joints: self.max_joints(),
            case: indices.iter().map(|&i| self.cases[i].clone()).collect(),
        }
    }
}

impl Chunk {
    /// The chunk as TOML text ([`Chunk::from_state`] reads it back).
    pub fn to_state(&self) -> String {
        toml::to_string(self).expect("a chunk always serialises")
    }

    /// Reads [`Chunk::to_state`]'s text; every scenario is validated again.
    pub fn from_state(text: &str) -> Result<Chunk, Error> {
        let chunk: Chunk = toml::from_str(text).map_err(|e| {
            Error::input(format!("not a sweep chunk: {}", e.to_string().trim_end()))
        })?;
        for c in &chunk.case {
            c.scenario
                .validate(&format!("sweep chunk case {}", c.index))
                .map_err(Error::input)?;
        }
        Ok(chunk)
    }
}
