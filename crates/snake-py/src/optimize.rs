//! `snake_rs.evaluate_many`: a batch of points (an N × k array of values
//! of k numeric scenario keys) run in parallel on the study engine, for
//! optimisers driven from Python (pycma, `cmaes`, Optuna's CmaEsSampler).
//! The table it returns is a `SweepResult`: the same columns, masking,
//! `to_pandas` and CSV as a sweep's.
//!
//! `snake_rs.optimize`: the CMA-ES optimisation of `snake-cli optimize`
//! (`snake_study::run_optimization`), from an optimisation file or the
//! same content as keyword arguments, with a per-generation callback; the
//! history is the CLI's CSV table and the best scenario its `--best` file.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use numpy::{IntoPyArray, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use snake_study::{
    best_scenario_toml, evaluate_points, run_optimization, Generation, History, KeyKind,
    OptimizeSpec, PointKeys, PointResult, Summary, HISTORY_LEADING, HISTORY_STATUS, METRIC_COLUMNS,
    TRAILING_COLUMNS,
};

use crate::keywords::{file_or_keywords, run_reporting, StudyText};
use crate::scenario::{resolve, PyScenario};
use crate::sweep::{
    kinds_for, mapping_items, run_interruptible, study_error, toml_value, ColumnKind, PySweepResult,
};

/// The keys as a list of strings (their names and types are checked by
/// the study engine, `snake_study::PointKeys`).
fn key_list(keys: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if keys.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "keys must be a sequence of \"section.key\" strings, not a str (write [\"gait.amplitude_deg\"])",
        ));
    }
    let mut out = Vec::new();
    for k in keys
        .try_iter()
        .map_err(|_| PyTypeError::new_err("keys must be a sequence of \"section.key\" strings"))?
    {
        let k = k?;
        out.push(k.extract::<String>().map_err(|_| {
            PyTypeError::new_err(format!("keys: {k} is not a \"section.key\" string"))
        })?);
    }
    Ok(out)
}

/// `X` as a row-major float64 N × k matrix, checked: two dimensions, k
/// columns, at least one row, every value finite.
fn points(py: Python<'_>, x: &Bound<'_, PyAny>, keys: &[String]) -> PyResult<Vec<f64>> {
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let k = keys.len();
    let array = np
        .call_method("ascontiguousarray", (x,), Some(&kwargs))
        .map_err(|e| {
            PyValueError::new_err(format!(
                "X must be an N × {k} array of numbers: {}",
                e.value(py)
            ))
        })?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != k {
        let shape_text = shape
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        return Err(PyValueError::new_err(format!(
            "X has shape ({shape_text}); it must be N × {k}: one row per point, one column per key ({})",
            keys.join(", ")
        )));
    }
    if shape[0] == 0 {
        return Err(PyValueError::new_err(format!(
            "X has no rows: give at least one point (an N × {k} array)"
        )));
    }
    let array: PyReadonlyArray2<f64> = array.extract()?;
    debug_assert_eq!(array.shape(), [shape[0], k]);
    let values = array.as_slice()?.to_vec();
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "X[{}, {}] = {} (`{}`): every value must be finite",
            i / k,
            i % k,
            values[i],
            keys[i % k]
        )));
    }
    Ok(values)
}

/// The table of point results: the sweep summary's header with the keys
/// as parameter columns, one row per point.
fn points_table(plan: &PointKeys, results: Vec<PointResult>) -> PySweepResult {
    let k = plan.keys().len();
    let fixed = k + 2 + METRIC_COLUMNS.len() + TRAILING_COLUMNS.len();
    let joints = results
        .first()
        .map(|r| r.row.len() - fixed)
        .unwrap_or_else(|| plan.base_joints());
    let header = plan.header(joints);
    // An integer key's column is int64 unless a failed point holds a
    // fractional value there (then float64, the value as given).
    let kinds: Vec<(String, KeyKind)> = plan
        .keys()
        .iter()
        .enumerate()
        .map(|(i, key)| {
            let whole = results.iter().all(|r| r.row[1 + i].parse::<i64>().is_ok());
            let kind = if plan.is_integer(i) && whole {
                KeyKind::Integer
            } else {
                KeyKind::Float
            };
            (key.clone(), kind)
        })
        .collect();
    let kinds = kinds_for(&header, &kinds);
    let rows = results.into_iter().map(|r| r.row).collect();
    PySweepResult::new(Summary { header, rows }, kinds)
}

/// Runs the scenario at each row of `X` (the values of `keys`) and returns
/// one row of metrics per point, in the order of `X`.
///
/// `scenario` is a `Scenario` or the path of a scenario file;
/// `overrides` (a mapping {"section.key": value}) is applied to it first.
/// `keys` are k distinct numeric scenario keys ("gait.amplitude_deg",
/// …; integer keys take whole numbers); `X` is an N × k array (anything
/// `numpy.asarray` makes one of): row i sets key j to `X[i, j]`. Each
/// point runs exactly as `snake_rs.run` / `snake-cli run` would run that
/// scenario (the same metrics window), on `threads` threads (default one
/// per core) with the interpreter lock released; Ctrl-C stops it
/// (KeyboardInterrupt). The numbers do not depend on `threads`.
///
/// Returns a `SweepResult` with the columns of a sweep table: `case` (the
/// row of `X`), one column per key, `status` ("ok" or "failed"), the
/// metrics (`mean_forward_velocity` in m/s, `cost_of_transport`,
/// `peak_torque` in N·m, …), the per-joint tracking errors, the window,
/// solver counts and `message`. A point whose run fails is reported in its
/// row (masked metric cells, see `SweepResult`), not raised: no NaN stands
/// in for a missing value.
///
/// A point whose values make an invalid scenario (a negative amplitude, a
/// fractional value of an integer key such as `robot.links`) is a failed
/// row too, with the reason in `message`, so an optimiser may propose any
/// point. Raises before running anything: TypeError or ValueError for `X`
/// not an N × k array of finite numbers (naming the row, column and key),
/// ScenarioError (a ValueError) for an unknown, text or repeated key.
#[pyfunction]
#[pyo3(signature = (scenario, keys, X, *, overrides = None, threads = None))]
#[allow(non_snake_case)] // `X`: the N × k design matrix, named as in scikit-learn
pub fn evaluate_many(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    keys: &Bound<'_, PyAny>,
    X: &Bound<'_, PyAny>,
    overrides: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
) -> PyResult<PySweepResult> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads = 0: must be at least 1"));
    }
    let base: PyScenario = resolve(py, scenario, overrides)?;
    let keys = key_list(keys)?;
    let plan = PointKeys::new(&base.inner, &keys, "evaluate_many").map_err(study_error)?;
    let values = points(py, X, &keys)?;
    let pool = snake_study::thread_pool(threads).map_err(study_error)?;
    let cancel = AtomicBool::new(false);
    let results = run_interruptible(
        py,
        &cancel,
        || evaluate_points(&pool, &plan, &values, &cancel),
        &|| {},
    )?
    .map_err(study_error)?;
    Ok(points_table(&plan, results))
}

/// A Python value as TOML for the optimisation text: a mapping becomes a
/// table, a sequence (not a str) an array, anything else a scalar.
pub(crate) fn toml_any(what: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if value.hasattr("items")? && !value.is_instance_of::<PyString>() {
        let mut table = toml::Table::new();
        for (k, v) in mapping_items(what, value)? {
            let inner = toml_any(&format!("{what}[{k:?}]"), &v)?;
            table.insert(k, inner);
        }
        return Ok(toml::Value::Table(table));
    }
    if (value.is_instance_of::<PyList>() || value.is_instance_of::<pyo3::types::PyTuple>())
        && !value.is_instance_of::<PyString>()
    {
        let mut array = Vec::new();
        for (i, v) in value.try_iter()?.enumerate() {
            array.push(toml_any(&format!("{what}[{i}]"), &v?)?);
        }
        return Ok(toml::Value::Array(array));
    }
    toml_value(what, value)
}

/// `parameters` as `[[parameter]]` tables: a sequence of mappings
/// {"key", "min", "max", optional "scale"}, or a mapping {key: (min, max)}
/// or {key: {"min", "max", "scale"}}.
pub(crate) fn parameter_tables(parameters: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let mut tables = Vec::new();
    if parameters.hasattr("items")? {
        for (key, spec) in mapping_items("parameters", parameters)? {
            let what = format!("parameters[{key:?}]");
            let mut table = match toml_any(&what, &spec)? {
                toml::Value::Table(t) => t,
                toml::Value::Array(a) if a.len() == 2 => {
                    let mut t = toml::Table::new();
                    t.insert("min".into(), a[0].clone());
                    t.insert("max".into(), a[1].clone());
                    t
                }
                _ => {
                    return Err(PyTypeError::new_err(format!(
                        "{what} must be (min, max) or a mapping {{\"min\": …, \"max\": …, \"scale\": \"log\"}}"
                    )))
                }
            };
            table.insert("key".into(), toml::Value::String(key));
            tables.push(toml::Value::Table(table));
        }
    } else {
        match toml_any("parameters", parameters)? {
            toml::Value::Array(a) => tables = a,
            _ => {
                return Err(PyTypeError::new_err(
                    "parameters must be a mapping {key: (min, max)} or a list of mappings {\"key\", \"min\", \"max\"}",
                ))
            }
        }
    }
    Ok(toml::Value::Array(tables))
}

/// Removes a temporary file when dropped.
pub(crate) struct TempFile(pub(crate) PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// The optimisation text of the keyword form, parsed by the same code as
/// an optimisation file (source "snake_rs.optimize"; relative paths from
/// the working directory). A `Scenario` base is passed through a
/// temporary scenario file, removed once parsed.
#[allow(clippy::too_many_arguments)]
fn spec_from_keywords(
    base: &Bound<'_, PyAny>,
    parameters: &Bound<'_, PyAny>,
    maximize: Option<&Bound<'_, PyAny>>,
    minimize: Option<&Bound<'_, PyAny>>,
    constraints: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
    cmaes: Option<&Bound<'_, PyAny>>,
    title: Option<&str>,
) -> PyResult<OptimizeSpec> {
    let mut text = StudyText::new("optimize", base)?;
    if let Some(t) = title {
        text.insert("title", toml::Value::String(t.to_string()));
    }
    for (name, value) in [
        ("maximize", maximize),
        ("minimize", minimize),
        ("constraints", constraints),
        ("cmaes", cmaes),
    ] {
        if let Some(v) = value.filter(|v| !v.is_none()) {
            if name == "constraints" && v.is_instance_of::<PyString>() {
                text.insert(name, toml::Value::Array(vec![toml_value(name, v)?]));
            } else {
                text.insert(name, toml_any(name, v)?);
            }
        }
    }
    text.set(set)?;
    text.parse(parameters, OptimizeSpec::from_toml_str)
}

/// One generation as the progress callback's dict.
fn generation_dict<'py>(
    py: Python<'py>,
    g: &Generation,
    keys: &[String],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("generation", g.generation)?;
    d.set_item("evaluations", g.evaluations)?;
    d.set_item("restart", g.restart)?;
    d.set_item("sigma", g.sigma)?;
    let objectives: Vec<Option<f64>> = g.population.iter().map(|e| e.judgement.objective).collect();
    d.set_item("objectives", objectives)?;
    match g.best {
        Some(b) => {
            d.set_item("best_objective", b.judgement.objective)?;
            d.set_item("best_feasible", b.feasible())?;
            let params = PyDict::new(py);
            for (k, v) in keys.iter().zip(&b.values) {
                params.set_item(k, v)?;
            }
            d.set_item("best_parameters", params)?;
        }
        None => {
            d.set_item("best_objective", py.None())?;
            d.set_item("best_feasible", false)?;
            d.set_item("best_parameters", py.None())?;
        }
    }
    Ok(d)
}

/// The history as a table: the CSV's header and rows, typed columns.
fn history_table(history: &History, spec: &OptimizeSpec) -> PySweepResult {
    let header = history.header();
    let rows: Vec<Vec<String>> = (0..history.evaluations.len())
        .map(|i| history.row(i))
        .collect();
    let kinds = header
        .iter()
        .map(|h| {
            if HISTORY_LEADING.contains(&h.as_str()) {
                ColumnKind::Int
            } else if matches!(h.as_str(), "status" | "feasible" | "message") {
                ColumnKind::Text
            } else if let Some(p) = spec.parameters.iter().find(|p| &p.key == h) {
                if p.integer {
                    ColumnKind::Int
                } else {
                    ColumnKind::Float
                }
            } else {
                ColumnKind::Float
            }
        })
        .collect();
    debug_assert!(HISTORY_STATUS.iter().all(|s| header.iter().any(|h| h == s)));
    PySweepResult::new(Summary { header, rows }, kinds)
}

/// The result of `snake_rs.optimize`: every evaluation and the best.
///
/// `history` is the table of `snake-cli optimize -o history.csv` (a
/// `SweepResult`: numpy columns, `to_pandas()`, `to_csv()` writes the
/// CLI's bytes): `generation`, `evaluation`, `restart`, one column per
/// parameter, `status`, `feasible` ("true"/"false"), `objective`,
/// `best_so_far`, `violation`, the metrics and `message`; missing cells
/// (failed runs) are masked, never NaN. The best evaluation (the ranking
/// rule of docs/optimization.md: feasible ones by objective, then
/// infeasible by total violation, failed last) is in `best_parameters`,
/// `best_objective`, `best_metrics`, `best_scenario` and `best_toml`
/// (the text of the CLI's `--best` file). All `best_*` are None when no
/// evaluation succeeded.
/// (Picklable: it pickles as its history table and its best evaluation.)
#[pyclass(name = "OptimizationResult", module = "snake_rs", frozen)]
pub struct PyOptimizationResult {
    history: Py<PySweepResult>,
    keys: Vec<String>,
    best: Option<Best>,
    best_scenario: Option<PyScenario>,
    best_toml: Option<String>,
    termination: String,
    objective: String,
    evaluations: usize,
    generations: u64,
}

/// What an `OptimizationResult` keeps of its best evaluation.
#[derive(Debug, Clone, PartialEq)]
struct Best {
    /// The parameter values, in key order.
    values: Vec<f64>,
    /// Its objective (None for a failed run).
    objective: Option<f64>,
    /// Whether it meets every constraint.
    feasible: bool,
    /// Its metrics, one per `METRIC_COLUMNS` name.
    metrics: Vec<Option<f64>>,
}

impl From<&snake_study::Evaluation> for Best {
    fn from(e: &snake_study::Evaluation) -> Self {
        Best {
            values: e.values.clone(),
            objective: e.judgement.objective,
            feasible: e.feasible(),
            metrics: e.metrics.clone(),
        }
    }
}

#[pymethods]
impl PyOptimizationResult {
    /// Every evaluation, in order (see the class docs for the columns).
    #[getter]
    fn history(&self, py: Python<'_>) -> Py<PySweepResult> {
        self.history.clone_ref(py)
    }

    /// The parameter keys, in the history's column order.
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.keys.clone()
    }

    /// The best parameters as a dict {key: value} (values inside their
    /// bounds, in the keys' units), or None.
    #[getter]
    fn best_parameters<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(b) = &self.best else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        for (k, v) in self.keys.iter().zip(&b.values) {
            d.set_item(k, v)?;
        }
        Ok(Some(d))
    }

    /// The best parameters as a float64 array in key order, or None.
    #[getter]
    fn best_x<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray1<f64>>> {
        self.best
            .as_ref()
            .map(|b| b.values.clone().into_pyarray(py))
    }

    /// The objective of the best evaluation (the metric or weighted sum,
    /// in its own units and sense: larger is better for `maximize`), or
    /// None.
    #[getter]
    fn best_objective(&self) -> Option<f64> {
        self.best.as_ref().and_then(|b| b.objective)
    }

    /// Whether the best evaluation meets every constraint.
    #[getter]
    fn best_feasible(&self) -> bool {
        self.best.as_ref().is_some_and(|b| b.feasible)
    }

    /// The metrics of the best evaluation as a dict {metric: value or
    /// None} (sweep-summary names and units), or None.
    #[getter]
    fn best_metrics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(b) = &self.best else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        for (name, v) in METRIC_COLUMNS.iter().zip(&b.metrics) {
            d.set_item(*name, *v)?;
        }
        Ok(Some(d))
    }

    /// The best scenario (the base with the best parameters), or None.
    /// `snake_rs.run(result.best_scenario)` reproduces its metrics.
    #[getter]
    fn best_scenario(&self) -> Option<PyScenario> {
        self.best_scenario.clone()
    }

    /// The best scenario as the text of `snake-cli optimize --best`
    /// (every key explicit, with a comment on where it came from), or
    /// None.
    #[getter]
    fn best_toml(&self) -> Option<String> {
        self.best_toml.clone()
    }

    /// Why the strategy stopped (`max_evaluations`, `tolfun`, …).
    #[getter]
    fn termination(&self) -> String {
        self.termination.clone()
    }

    /// The objective in words: `maximize mean_forward_velocity`.
    #[getter]
    fn objective(&self) -> String {
        self.objective.clone()
    }

    /// Number of evaluations (rows of the history).
    #[getter]
    fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Number of generations (over all restarts).
    #[getter]
    fn generations(&self) -> u64 {
        self.generations
    }

    /// The history as a pandas DataFrame (`history.to_pandas()`).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.history.bind(py).call_method0("to_pandas")
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py
            .import("snake_rs._pickle")?
            .getattr("optimization_result")?;
        let best = self
            .best
            .as_ref()
            .map(|b| (b.values.clone(), b.objective, b.feasible, b.metrics.clone()));
        let state = (
            self.history.clone_ref(py),
            self.keys.clone(),
            best,
            self.best_scenario.clone(),
            self.best_toml.clone(),
            self.termination.clone(),
            self.objective.clone(),
            self.evaluations,
            self.generations,
        );
        (rebuild, (state,)).into_pyobject(py)
    }

    /// Rebuilds a result from `__reduce__`'s state (pickling).
    #[staticmethod]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn _from_state(
        history: Py<PySweepResult>,
        keys: Vec<String>,
        best: Option<(Vec<f64>, Option<f64>, bool, Vec<Option<f64>>)>,
        best_scenario: Option<PyRef<'_, PyScenario>>,
        best_toml: Option<String>,
        termination: String,
        objective: String,
        evaluations: usize,
        generations: u64,
    ) -> PyResult<Self> {
        let bad = |what: &str| {
            PyValueError::new_err(format!(
                "cannot unpickle a snake_rs.OptimizationResult: {what}"
            ))
        };
        let best = match best {
            None => None,
            Some((values, objective, feasible, metrics)) => {
                if values.len() != keys.len() || values.iter().any(|v| !v.is_finite()) {
                    return Err(bad("the best parameters do not match the keys"));
                }
                if metrics.len() != METRIC_COLUMNS.len()
                    || metrics
                        .iter()
                        .flatten()
                        .chain(&objective)
                        .any(|v| !v.is_finite())
                {
                    return Err(bad("the best metrics are malformed"));
                }
                Some(Best {
                    values,
                    objective,
                    feasible,
                    metrics,
                })
            }
        };
        Ok(PyOptimizationResult {
            history,
            keys,
            best,
            best_scenario: best_scenario.map(|s| s.clone()),
            best_toml,
            termination,
            objective,
            evaluations,
            generations,
        })
    }

    fn __repr__(&self) -> String {
        let best = match self.best_objective() {
            Some(v) => format!("best objective {v}"),
            None => "no successful evaluation".to_string(),
        };
        format!(
            "<snake_rs.OptimizationResult: {}, {} evaluations in {} generations, {best}, stopped by {}>",
            self.objective,
            self.evaluations,
            self.generations,
            self.termination
        )
    }
}

/// Optimises gait or controller parameters with CMA-ES, exactly as
/// `snake-cli optimize` does, and returns an `OptimizationResult`.
///
/// Either `path`, an optimisation file (TOML; `base`, `[set]`,
/// `[[parameter]]`, `maximize`/`minimize`, `constraints`, `[cmaes]`, see
/// docs/optimization.md), or its content as keywords:
///
/// * `base`: a `Scenario` or the path of a scenario file;
/// * `parameters`: {"section.key": (min, max)} or {"section.key":
///   {"min": …, "max": …, "scale": "log"}}, or a list of
///   {"key", "min", "max", "scale"} mappings (any numeric key);
/// * `maximize` or `minimize`: a metric name ("mean_forward_velocity",
///   "cost_of_transport", …) or a mapping {metric: weight} (a weighted
///   sum);
/// * `constraints`: a list of "METRIC <= NUMBER" / "METRIC >= NUMBER";
/// * `set`: {"section.key": value} applied to the base first;
/// * `cmaes`: {"seed", "population", "sigma0", "max_evaluations",
///   "tolerance", "restarts"} (σ₀ a fraction of each range).
///
/// Each population runs in parallel on `threads` threads (default one per
/// core) with the interpreter lock released; the result is the same for a
/// seed whatever `threads`, and the same as the CLI's for the same file.
/// `progress`, if given, is called after each generation with a dict
/// {"generation", "evaluations", "restart", "sigma", "objectives" (this
/// generation's, None for a failed run), "best_objective",
/// "best_feasible", "best_parameters"} (from the engine's thread, with the
/// interpreter lock held); an exception it raises stops the optimisation
/// and is raised. Ctrl-C stops it (KeyboardInterrupt).
///
/// Raises ScenarioError (a ValueError naming the file or keyword, key and
/// rule) for bad settings (min ≥ max, unknown metric or key, a text key,
/// constraint syntax, population < 2, …) before anything runs, TypeError
/// for mixing `path` with the keyword form.
#[pyfunction]
#[pyo3(signature = (path = None, *, base = None, parameters = None, maximize = None, minimize = None, constraints = None, set = None, cmaes = None, title = None, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn optimize(
    py: Python<'_>,
    path: Option<PathBuf>,
    base: Option<&Bound<'_, PyAny>>,
    parameters: Option<&Bound<'_, PyAny>>,
    maximize: Option<&Bound<'_, PyAny>>,
    minimize: Option<&Bound<'_, PyAny>>,
    constraints: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
    cmaes: Option<&Bound<'_, PyAny>>,
    title: Option<&str>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyOptimizationResult> {
    let keywords = [
        base,
        parameters,
        maximize,
        minimize,
        constraints,
        set,
        cmaes,
    ]
    .iter()
    .any(|k| k.is_some_and(|k| !k.is_none()))
        || title.is_some();
    let spec = file_or_keywords(
        py,
        threads,
        path,
        keywords,
        ("an optimisation file", "base=, parameters=, …"),
        OptimizeSpec::from_file,
        || {
            let (Some(base), Some(parameters)) = (
                base.filter(|b| !b.is_none()),
                parameters.filter(|p| !p.is_none()),
            ) else {
                return Err(PyTypeError::new_err(
                    "give an optimisation file (path) or at least base= and parameters= (and maximize= or minimize=)",
                ));
            };
            spec_from_keywords(
                base,
                parameters,
                maximize,
                minimize,
                constraints,
                set,
                cmaes,
                title,
            )
        },
    )?;
    let keys = spec.keys();
    let pool = snake_study::thread_pool(threads).map_err(study_error)?;
    let history = run_reporting(py, progress, "generation", |reporter, cancel| {
        let mut report = |g: &Generation| reporter.report(|py| generation_dict(py, g, &keys));
        run_optimization(&pool, &spec, &mut report, cancel)
    })?;
    let best = history.best_evaluation().map(Best::from);
    let best_toml = best_scenario_toml(&spec, &history).ok();
    let best_scenario = match &best {
        Some(b) if best_toml.is_some() => spec
            .scenario_at(&b.values)
            .ok()
            .map(|s| PyScenario::new(s, format!("{} best", spec.source))),
        _ => None,
    };
    let generations = history.evaluations.last().map_or(0, |e| e.generation);
    Ok(PyOptimizationResult {
        history: Py::new(py, history_table(&history, &spec))?,
        keys,
        best,
        best_scenario,
        best_toml,
        termination: history.termination.clone(),
        objective: spec.objective.describe(),
        evaluations: history.evaluations.len(),
        generations,
    })
}
