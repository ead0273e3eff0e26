//! `snake_rs.fit`: the fit of `snake-cli fit` (`snake_study::run_fit`)
//! from a fit file or the same content as keyword arguments (the measured
//! data as a CSV path or as a mapping of columns), with a progress
//! callback; the estimates, their standard errors and correlations, the
//! residual RMS per column and the fitted scenario.

use std::path::PathBuf;

use numpy::IntoPyArray;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use snake_study::{fitted_scenario_toml, format_number, run_fit, FitProgress, FitResult, FitSpec};

use crate::keywords::{file_or_keywords, run_reporting, StudyText};
use crate::optimize::toml_any;
use crate::scenario::PyScenario;
use crate::sweep::{mapping_items, study_error};

/// The measured data as a CSV path: a path as given, or a mapping
/// {column: sequence} (with "t") written to a temporary CSV (NaN or None
/// is a missing sample).
fn data_path(py: Python<'_>, data: &Bound<'_, PyAny>, study: &mut StudyText) -> PyResult<String> {
    if !data.hasattr("items")? || data.is_instance_of::<PyString>() {
        let p: PathBuf = data.extract().map_err(|_| {
            PyTypeError::new_err(
                "data must be the path of a measured CSV or a mapping {column: sequence of numbers} with a \"t\" column",
            )
        })?;
        return Ok(p.display().to_string());
    }
    let np = py.import("numpy")?;
    let mut names = Vec::new();
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for (name, values) in mapping_items("data", data)? {
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", "float64")?;
        let array = np
            .call_method("asarray", (values,), Some(&kwargs))
            .map_err(|e| {
                PyValueError::new_err(format!(
                    "data[{name:?}] must be a sequence of numbers: {}",
                    e.value(py)
                ))
            })?;
        let v: Vec<f64> = array
            .call_method0("ravel")?
            .call_method0("tolist")?
            .extract()?;
        if let Some(first) = columns.first() {
            if first.len() != v.len() {
                return Err(PyValueError::new_err(format!(
                    "data[{name:?}] has {} values, data[{:?}] {}: every column needs one value per sample",
                    v.len(),
                    names[0],
                    first.len()
                )));
            }
        }
        names.push(name);
        columns.push(v);
    }
    let mut csv = names.join(",");
    csv.push('\n');
    for k in 0..columns.first().map_or(0, |c| c.len()) {
        let row: Vec<String> = columns
            .iter()
            .map(|c| {
                if c[k].is_finite() {
                    format_number(c[k])
                } else if c[k].is_nan() {
                    String::new()
                } else {
                    "inf".into()
                }
            })
            .collect();
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    let path = study.temp_path("csv");
    std::fs::write(&path, csv)
        .map_err(|e| crate::errors::io_error(&path, "writing the measured data", &e))?;
    Ok(study.keep(path))
}

/// The fit text of the keyword form, parsed by the same code as a fit
/// file (source "snake_rs.fit"; relative paths from the working
/// directory).
fn spec_from_keywords(
    py: Python<'_>,
    keywords: &[(&str, Option<&Bound<'_, PyAny>>)],
    base: &Bound<'_, PyAny>,
    data: &Bound<'_, PyAny>,
    parameters: &Bound<'_, PyAny>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<FitSpec> {
    let mut text = StudyText::new("fit", base)?;
    let data = data_path(py, data, &mut text)?;
    text.insert("data", toml::Value::String(data));
    for (name, value) in keywords {
        if let Some(v) = value.filter(|v| !v.is_none()) {
            text.insert(name, toml_any(name, v)?);
        }
    }
    text.set(set)?;
    text.parse(parameters, FitSpec::from_toml_str)
}

/// The result of `snake_rs.fit`.
///
/// `estimates`, `std_errors` and `intervals` are dicts keyed by the
/// estimated quantities (`names`: the parameter keys, then "time_offset"
/// when it is estimated), in the keys' units; a standard error is None
/// for a quantity held on a bound or not identifiable. `correlation` is
/// the correlation matrix (numpy, in `names` order), None when some
/// quantity has no standard error. `residual_rms` and `sigma` are dicts
/// per fitted column (data units). `to_csv()` gives the bytes of
/// `snake-cli fit -o`; `fitted_toml` the text of its `--best` file.
#[pyclass(name = "FitResult", module = "snake_rs", frozen)]
pub struct PyFitResult {
    result: FitResult,
    fitted_scenario: Option<PyScenario>,
    fitted_toml: Option<String>,
}

#[pymethods]
impl PyFitResult {
    /// The estimated quantities, in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.result.names.clone()
    }

    /// {name: estimate}.
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.result.names.iter().zip(&self.result.estimates) {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The estimates as a float64 array in `names` order.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.result.estimates.clone().into_pyarray(py)
    }

    /// {name: standard error or None}.
    #[getter]
    fn std_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.result.names.iter().zip(&self.result.std_errors) {
            d.set_item(k, *v)?;
        }
        Ok(d)
    }

    /// {name: (low, high) of the 95 % interval, or None}.
    #[getter]
    fn intervals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.result.names.iter().zip(&self.result.intervals) {
            d.set_item(k, *v)?;
        }
        Ok(d)
    }

    /// The correlation matrix (p × p numpy array), or None when some
    /// quantity has no standard error.
    #[getter]
    fn correlation<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, numpy::PyArray2<f64>>>> {
        let rows: Option<Vec<Vec<f64>>> = self
            .result
            .correlation
            .iter()
            .map(|r| r.iter().copied().collect::<Option<Vec<f64>>>())
            .collect();
        match rows {
            None => Ok(None),
            Some(rows) => Ok(Some(
                numpy::PyArray2::from_vec2(py, &rows)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?,
            )),
        }
    }

    /// {name: held on a bound at the optimum}.
    #[getter]
    fn at_bound<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.result.names.iter().zip(&self.result.at_bound) {
            d.set_item(k, *v)?;
        }
        Ok(d)
    }

    /// {column: residual RMS at the optimum} (the data's units).
    #[getter]
    fn residual_rms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for c in &self.result.columns {
            d.set_item(&c.name, c.rms)?;
        }
        Ok(d)
    }

    /// {column: σ used (given or estimated; None with weights)}.
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for c in &self.result.columns {
            d.set_item(&c.name, c.sigma)?;
        }
        Ok(d)
    }

    /// N: measured values fitted.
    #[getter]
    fn samples(&self) -> usize {
        self.result.samples
    }

    /// N − p.
    #[getter]
    fn dof(&self) -> usize {
        self.result.dof
    }

    /// s² of the covariance (1 with noise levels given).
    #[getter]
    fn s2(&self) -> f64 {
        self.result.s2
    }

    /// Σ r²/(N − p) of the weighted residuals.
    #[getter]
    fn reduced_chi2(&self) -> f64 {
        self.result.reduced_chi2
    }

    /// ½ Σ r² at the optimum.
    #[getter]
    fn cost(&self) -> f64 {
        self.result.cost
    }

    /// Simulations run.
    #[getter]
    fn simulations(&self) -> u64 {
        self.result.simulations
    }

    /// Levenberg–Marquardt iterations.
    #[getter]
    fn iterations(&self) -> u64 {
        self.result.iterations
    }

    /// Why the fit stopped.
    #[getter]
    fn termination(&self) -> String {
        self.result.termination.clone()
    }

    /// The fitted scenario (the base with the estimates), or None.
    #[getter]
    fn fitted_scenario(&self) -> Option<PyScenario> {
        self.fitted_scenario.clone()
    }

    /// The text of `snake-cli fit --best`.
    #[getter]
    fn fitted_toml(&self) -> Option<String> {
        self.fitted_toml.clone()
    }

    /// The estimates CSV of `snake-cli fit -o` as text; written to `path`
    /// too when given.
    #[pyo3(signature = (path = None))]
    fn to_csv(&self, path: Option<PathBuf>) -> PyResult<String> {
        let bytes = self.result.to_csv_bytes();
        if let Some(p) = path {
            std::fs::write(&p, &bytes)
                .map_err(|e| crate::errors::io_error(&p, "writing the estimates", &e))?;
        }
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }

    /// The summary lines `snake-cli fit` prints.
    fn summary(&self) -> String {
        self.result.summary_lines().join("\n")
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = (0..self.result.names.len())
            .map(|j| match self.result.std_errors[j] {
                Some(se) => format!(
                    "{} = {} ± {}",
                    self.result.names[j],
                    format_number(self.result.estimates[j]),
                    format_number(se)
                ),
                None => format!(
                    "{} = {}",
                    self.result.names[j],
                    format_number(self.result.estimates[j])
                ),
            })
            .collect();
        format!(
            "<snake_rs.FitResult: {}; {} simulations>",
            parts.join(", "),
            self.result.simulations
        )
    }
}

/// Fits scenario parameters to a measured trajectory, exactly as
/// `snake-cli fit` does, and returns a `FitResult`.
///
/// Either `path`, a fit file (TOML, see docs/fitting.md), or its content
/// as keywords:
///
/// * `base`: a `Scenario` or the path of a scenario file;
/// * `data`: the path of the measured CSV, or a mapping {column: sequence}
///   with a "t" column (NaN is a missing sample);
/// * `columns`: the fitted columns, e.g. ["t", "px", "py", "theta_3"];
/// * `parameters`: {"section.key": (min, max)} or {"section.key":
///   {"min": …, "max": …, "scale": "log"}}, or a list of {"key", "min",
///   "max", "scale"} mappings;
/// * optional `set`, `noise`, `weights`, `units` ({column: "deg"}),
///   `time_span` ([start, end]), `time_offset` (seconds, or {"min", "max",
///   "start"} to estimate it) and `fit` ({"rtol", "atol",
///   "max_iterations", "global": "cmaes", "cmaes_evaluations", "seed"}).
///
/// The Jacobian's simulations run in parallel on `threads` threads
/// (default one per core) with the interpreter lock released. `progress`,
/// if given, is called with a dict {"stage", "iteration", "simulations",
/// "cost", "values"} after every accepted step; an exception it raises
/// stops the fit. Ctrl-C stops it (KeyboardInterrupt).
///
/// Raises ScenarioError (a ValueError naming the file or keyword, key or
/// column and rule) for bad settings or data before anything runs,
/// SimulationError-like RuntimeError if a simulation fails, TypeError for
/// mixing `path` with keywords.
#[pyfunction]
#[pyo3(signature = (path = None, *, base = None, data = None, columns = None, parameters = None, set = None, noise = None, weights = None, units = None, time_span = None, time_offset = None, fit = None, title = None, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn fit(
    py: Python<'_>,
    path: Option<PathBuf>,
    base: Option<&Bound<'_, PyAny>>,
    data: Option<&Bound<'_, PyAny>>,
    columns: Option<&Bound<'_, PyAny>>,
    parameters: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
    noise: Option<&Bound<'_, PyAny>>,
    weights: Option<&Bound<'_, PyAny>>,
    units: Option<&Bound<'_, PyAny>>,
    time_span: Option<&Bound<'_, PyAny>>,
    time_offset: Option<&Bound<'_, PyAny>>,
    fit: Option<&Bound<'_, PyAny>>,
    title: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyFitResult> {
    let named = [
        ("columns", columns),
        ("noise", noise),
        ("weights", weights),
        ("units", units),
        ("time_span", time_span),
        ("time_offset", time_offset),
        ("fit", fit),
        ("title", title),
    ];
    let any_keyword = [base, data, parameters, set]
        .iter()
        .chain(named.iter().map(|(_, v)| v))
        .any(|k| k.is_some_and(|k| !k.is_none()));
    let spec = file_or_keywords(
        py,
        threads,
        path,
        any_keyword,
        ("a fit file", "base=, data=, columns=, parameters=, …"),
        FitSpec::from_file,
        || {
            let (Some(base), Some(data), Some(parameters)) = (
                base.filter(|b| !b.is_none()),
                data.filter(|d| !d.is_none()),
                parameters.filter(|p| !p.is_none()),
            ) else {
                return Err(PyTypeError::new_err(
                    "give a fit file (path) or at least base=, data=, columns= and parameters=",
                ));
            };
            spec_from_keywords(py, &named, base, data, parameters, set)
        },
    )?;
    let names = spec.names();
    let pool = snake_study::thread_pool(threads).map_err(study_error)?;
    let result = run_reporting(py, progress, "step", |reporter, cancel| {
        let mut report = |p: &FitProgress| {
            reporter.report(|py| {
                let d = PyDict::new(py);
                d.set_item("stage", p.stage)?;
                d.set_item("iteration", p.iteration)?;
                d.set_item("simulations", p.simulations)?;
                d.set_item("cost", p.cost)?;
                let values = PyDict::new(py);
                for (k, v) in names.iter().zip(p.values) {
                    values.set_item(k, v)?;
                }
                d.set_item("values", values)?;
                Ok(d)
            })
        };
        run_fit(&pool, &spec, &mut report, cancel)
    })?;
    let fitted_toml = fitted_scenario_toml(&spec, &result).ok();
    let fitted_scenario = spec
        .scenario_at(&result.estimates)
        .ok()
        .map(|s| PyScenario::new(s, format!("{} fitted", spec.source)));
    Ok(PyFitResult {
        result,
        fitted_scenario,
        fitted_toml,
    })
}
