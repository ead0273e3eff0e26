//! `snake_rs.Scenario`: a validated scenario, the same TOML format, keys and
//! validation as the CLI (`snake_scenario::Scenario`).

use std::path::{Path, PathBuf};

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use snake_scenario::{parse_override, KEYS};
use snake_scenario::{Scenario, ScenarioError as CoreScenarioError};

use crate::errors::{io_error, scenario_error, scenario_value_error};

/// Source name used in error messages for `Scenario.with_overrides`.
const OVERRIDE_SOURCE: &str = "with_overrides";

/// A complete, validated description of one run (robot, friction, gait,
/// controller, solver and output grid), read from TOML like the CLI's
/// scenario files. Keys left out take the paper's values. Immutable:
/// `with_overrides` returns a new scenario.
#[pyclass(name = "Scenario", module = "snake_rs", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
    pub(crate) source: String,
}

impl PyScenario {
    pub(crate) fn new(inner: Scenario, source: impl Into<String>) -> Self {
        PyScenario {
            inner,
            source: source.into(),
        }
    }

    /// Reads a scenario file exactly as `snake-cli run` does
    /// (`Scenario::from_file`), but reports a missing file as
    /// `FileNotFoundError` rather than a `ValueError`.
    pub(crate) fn load(py: Python<'_>, path: &Path) -> PyResult<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| io_error(path, "cannot read scenario file", &e))?;
        let inner = Scenario::from_toml_str(&text, &name).map_err(|e| scenario_error(py, &e))?;
        Ok(PyScenario::new(inner, name))
    }

    /// A copy with `overrides` applied (see `with_overrides`).
    pub(crate) fn apply_overrides(
        &self,
        py: Python<'_>,
        overrides: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let pending = collect_overrides(py, overrides)?;
        let scenario = apply_all(&self.inner, pending).map_err(|e| scenario_error(py, &e))?;
        Ok(PyScenario::new(scenario, self.source.clone()))
    }

    /// The scenario as a table of sections, every key present (an absent
    /// optional key, i.e. `solver.max_step`, is `None`).
    fn table(&self) -> toml::Table {
        toml::Table::try_from(&self.inner).expect("a scenario always serialises")
    }
}

/// Emits each of the scenario's warnings (settings that do nothing,
/// `Scenario::warnings` in the core) as a Python `UserWarning`, attributed
/// to the caller's line.
pub(crate) fn warn_settings(py: Python<'_>, scenario: &Scenario) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    for w in scenario.warnings() {
        let message = std::ffi::CString::new(w.to_string().replace('\0', " "))
            .expect("no NUL bytes are left");
        PyErr::warn(py, category.as_any(), &message, 1)?;
    }
    Ok(())
}

/// One override, converted but not yet applied.
enum Override {
    /// `section.key=value` text, read exactly as the CLI's `--set` reads it.
    Text(String),
    /// A key and a TOML value; `None` resets the key to its default.
    Value(String, Option<toml::Value>),
}

/// Reads the `overrides` argument: a str, a mapping or a sequence of str.
fn collect_overrides(py: Python<'_>, overrides: &Bound<'_, PyAny>) -> PyResult<Vec<Override>> {
    let mut pending = Vec::new();
    if let Ok(text) = overrides.cast::<PyString>() {
        pending.push(Override::Text(text.to_cow()?.into_owned()));
    } else if let Ok(dict) = overrides.cast::<PyDict>() {
        for (key, value) in dict.iter() {
            pending.push(override_item(py, &key, &value)?);
        }
    } else if overrides.hasattr("items")? {
        for item in overrides.call_method0("items")?.try_iter()? {
            let (key, value): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item?.extract()?;
            pending.push(override_item(py, &key, &value)?);
        }
    } else {
        let iter = overrides.try_iter().map_err(|_| {
            PyTypeError::new_err(
                "overrides must be a mapping {\"section.key\": value} or a sequence of \"section.key=value\" strings",
            )
        })?;
        for item in iter {
            let item = item?;
            let text = item.cast::<PyString>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "a sequence of overrides must hold \"section.key=value\" strings, not {}",
                    type_name(&item)
                ))
            })?;
            pending.push(Override::Text(text.to_cow()?.into_owned()));
        }
    }
    Ok(pending)
}

/// Applies the overrides together through the core's one implementation
/// ([`Scenario::with_values`]): every value in order (the last of several
/// for one key wins; `None` resets the key to its default), then one
/// validation, so only the final scenario must be valid. Text overrides are
/// read exactly as the CLI's `--set` reads them.
fn apply_all(base: &Scenario, pending: Vec<Override>) -> Result<Scenario, CoreScenarioError> {
    let mut assignments: Vec<(String, Option<toml::Value>)> = Vec::with_capacity(pending.len());
    for item in pending {
        assignments.push(match item {
            Override::Text(text) => {
                let (key, value) = parse_override(&text, OVERRIDE_SOURCE)?;
                (key, Some(value))
            }
            Override::Value(key, value) => (key, value),
        });
    }
    base.with_values(&assignments, OVERRIDE_SOURCE)
}

/// Converts one `key: value` pair of a mapping.
fn override_item(
    py: Python<'_>,
    key: &Bound<'_, PyAny>,
    value: &Bound<'_, PyAny>,
) -> PyResult<Override> {
    let key = key.cast::<PyString>().map_err(|_| {
        PyTypeError::new_err(format!(
            "override keys must be \"section.key\" strings, not {}",
            type_name(key)
        ))
    })?;
    let key = key.to_cow()?.into_owned();
    if value.is_none() {
        return Ok(Override::Value(key, None));
    }
    let value = toml_value(py, &key, value)?;
    Ok(Override::Value(key, Some(value)))
}

/// A Python value as a TOML value: bool, int, float (or anything with
/// `__index__` / `__float__`, e.g. numpy scalars) and str.
fn toml_value(py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract::<f64>()?));
    }
    if value.is_instance_of::<PyInt>() {
        return value
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| {
                scenario_value_error(
                    py,
                    OVERRIDE_SOURCE,
                    key,
                    repr(value),
                    "integer out of range",
                )
            });
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_cow()?.into_owned()));
    }
    // Sequences (lists, tuples, numpy arrays) become TOML arrays, e.g.
    // `guidance.waypoints = [[0, 0], [5, 0]]` or an (N, 2) numpy array.
    if value.hasattr("ndim")? && value.hasattr("tolist")? {
        let ndim: usize = value.getattr("ndim")?.extract().unwrap_or(0);
        if ndim > 0 {
            return toml_value(py, key, &value.call_method0("tolist")?);
        }
    }
    if value.is_instance_of::<pyo3::types::PyList>()
        || value.is_instance_of::<pyo3::types::PyTuple>()
    {
        let mut items = Vec::new();
        for item in value.try_iter()? {
            items.push(toml_value(py, key, &item?)?);
        }
        return Ok(toml::Value::Array(items));
    }
    if value.hasattr("__index__")? {
        if let Ok(i) = value.extract::<i64>() {
            return Ok(toml::Value::Integer(i));
        }
    }
    if value.hasattr("__float__")? {
        if let Ok(f) = value.extract::<f64>() {
            return Ok(toml::Value::Float(f));
        }
    }
    Err(scenario_value_error(
        py,
        OVERRIDE_SOURCE,
        key,
        repr(value),
        &format!(
            "unsupported value type {}: use a bool, int, float, str, a list of those, or None to reset the key",
            type_name(value)
        ),
    ))
}

fn repr(value: &Bound<'_, PyAny>) -> String {
    value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<unrepresentable>".into())
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A TOML value as a Python object.
fn py_value<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(items) => {
            let list = pyo3::types::PyList::empty(py);
            for item in items {
                list.append(py_value(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, py_value(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// Resolves a `Scenario` or a path (str or os.PathLike) and applies the
/// overrides, if any.
pub(crate) fn resolve(
    py: Python<'_>,
    scenario_or_path: &Bound<'_, PyAny>,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyScenario> {
    let base = if let Ok(s) = scenario_or_path.cast::<PyScenario>() {
        s.get().clone()
    } else if let Ok(path) = scenario_or_path.extract::<PathBuf>() {
        PyScenario::load(py, &path)?
    } else {
        return Err(PyTypeError::new_err(format!(
            "expected a snake_rs.Scenario or a path to a scenario file (str or os.PathLike), not {}",
            type_name(scenario_or_path)
        )));
    };
    match overrides {
        Some(o) if !o.is_none() => base.apply_overrides(py, o),
        _ => Ok(base),
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file (TOML), exactly as `snake-cli run`
    /// does; a setting that does nothing (e.g. `gait.offset_deg` with
    /// `gait.applied_to = "links"`) gives a UserWarning. Raises FileNotFoundError (or another OSError) if the file cannot
    /// be read and ScenarioError (a ValueError naming the key) if it is
    /// invalid.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scenario = PyScenario::load(py, &path)?;
        warn_settings(py, &scenario.inner)?;
        Ok(scenario)
    }

    /// Parses and validates scenario TOML text (a UserWarning for each
    /// setting that does nothing). `source` names the text in error
    /// messages. Raises ScenarioError (a ValueError naming the key).
    #[staticmethod]
    #[pyo3(name = "from_str", signature = (text, source = "<string>"))]
    fn from_text(py: Python<'_>, text: &str, source: &str) -> PyResult<Self> {
        let inner = Scenario::from_toml_str(text, source).map_err(|e| scenario_error(py, &e))?;
        warn_settings(py, &inner)?;
        Ok(PyScenario::new(inner, source))
    }

    /// The paper's scenario (Baysal & Altas 2020, Tables I and II): 5 links,
    /// ct = 0.5, cn = 3, the serpenoid on the link angles, PD kp = 100,
    /// kd = 1, ode45's tolerances, 60 s at 0.01 s output.
    #[staticmethod]
    fn paper() -> Self {
        PyScenario::new(Scenario::paper(), "paper")
    }

    /// Every key a scenario accepts, as "section.key" strings (the keys of
    /// `with_overrides` and of the CLI's `--set`).
    #[staticmethod]
    fn keys() -> Vec<&'static str> {
        KEYS.to_vec()
    }

    /// A new scenario with keys changed, validated like the CLI's `--set`.
    ///
    /// `overrides` is a mapping {"section.key": value} (values bool, int,
    /// float or str; None resets a key to its default, e.g. removes
    /// `solver.max_step`), or a sequence of "section.key=value" strings (or
    /// one such string) read exactly as `--set` reads them. The overrides
    /// are taken together: only the final scenario must be valid, so
    /// `{"simulation.duration": 1e4, "simulation.output_interval": 1.0}`
    /// works in either order; overrides of one key apply in order. Raises ScenarioError (a ValueError) naming the key on an
    /// unknown key or a bad value, and TypeError on a malformed argument.
    fn with_overrides(&self, py: Python<'_>, overrides: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.apply_overrides(py, overrides)
    }

    /// A new scenario with its obstacles and/or walls replaced, validated
    /// like a scenario file (a start that penetrates an obstacle or a wall
    /// is refused, naming both).
    ///
    /// `obstacles`: a lattice, a mapping with the keys of
    /// `[obstacles.lattice]` (`spacing`, `radius` in m, `x = (x_min,
    /// x_max)`, `y = (y_min, y_max)` in m, optional `stagger`), or a list of
    /// pegs, each a mapping `{"center": (x, y), "radius": R}` (m), or an
    /// empty list for none; it replaces both the `[[obstacle]]` list and the
    /// lattice. `walls`: a list of mappings `{"point": (x, y), "normal":
    /// (nx, ny)}` (free space on the side the normal points to), replacing
    /// `[[wall]]`. An argument left out (or None) keeps the scenario's.
    /// Raises ScenarioError naming the key for a bad or missing entry.
    #[pyo3(signature = (*, obstacles = None, walls = None))]
    fn with_world(
        &self,
        py: Python<'_>,
        obstacles: Option<&Bound<'_, PyAny>>,
        walls: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        const SOURCE: &str = "with_world";
        let bad = |key: &str, value: &Bound<'_, PyAny>, allowed: String| {
            let shown = value
                .repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "?".into());
            scenario_value_error(py, SOURCE, key, shown, &allowed)
        };
        let mut inner = self.inner.clone();
        if let Some(o) = obstacles.filter(|o| !o.is_none()) {
            let value = crate::optimize::toml_any("obstacles", o)?;
            match value {
                toml::Value::Table(_) => {
                    let lattice: snake_scenario::LatticeSection =
                        value.try_into().map_err(|e| {
                            bad(
                                "obstacles.lattice",
                                o,
                                format!(
                                    "a lattice {{spacing, radius, x: [x_min, x_max], y: [y_min, y_max], stagger}} ({e})"
                                ),
                            )
                        })?;
                    inner.obstacle.clear();
                    inner.obstacles.lattice = Some(lattice);
                }
                toml::Value::Array(entries) => {
                    let mut pegs = Vec::with_capacity(entries.len());
                    for (i, entry) in entries.into_iter().enumerate() {
                        let peg: snake_scenario::ObstacleEntry = entry.try_into().map_err(|e| {
                            bad(
                                &format!("obstacle.{i}"),
                                o,
                                format!("a peg {{center: [x, y], radius}} ({e})"),
                            )
                        })?;
                        pegs.push(peg);
                    }
                    inner.obstacle = pegs;
                    inner.obstacles.lattice = None;
                }
                _ => {
                    return Err(bad(
                        "obstacles",
                        o,
                        "a lattice mapping or a list of pegs".into(),
                    ))
                }
            }
        }
        if let Some(w) = walls.filter(|w| !w.is_none()) {
            let toml::Value::Array(entries) = crate::optimize::toml_any("walls", w)? else {
                return Err(bad(
                    "wall",
                    w,
                    "a list of walls {point: [x, y], normal: [nx, ny]}".into(),
                ));
            };
            let mut list = Vec::with_capacity(entries.len());
            for (i, entry) in entries.into_iter().enumerate() {
                let wall: snake_scenario::WallEntry = entry.try_into().map_err(|e| {
                    bad(
                        &format!("wall.{i}"),
                        w,
                        format!("a wall {{point: [x, y], normal: [nx, ny]}} ({e})"),
                    )
                })?;
                list.push(wall);
            }
            inner.wall = list;
        }
        inner.to_valid(SOURCE).map_err(|e| scenario_error(py, &e))?;
        Ok(PyScenario::new(inner, self.source.clone()))
    }

    /// The scenario as a dict of sections, e.g.
    /// `{"robot": {"links": 5, ...}, "friction": {...}, ...}`, with every key
    /// present (`solver.max_step` is None when there is no limit).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let table = self.table();
        let dict = PyDict::new(py);
        for key in KEYS {
            let (section, field) = key.split_once('.').expect("keys are section.key");
            let section_dict = match dict.get_item(section)? {
                Some(d) => d.cast_into::<PyDict>().map_err(PyErr::from)?,
                None => {
                    let d = PyDict::new(py);
                    dict.set_item(section, &d)?;
                    d
                }
            };
            let value = match table.get(section).and_then(|s| s.get(field)) {
                Some(v) => py_value(py, v)?,
                None => py.None().into_bound(py),
            };
            section_dict.set_item(field, value)?;
        }
        Ok(dict)
    }

    /// The value of one "section.key" (None for an unset optional key).
    /// Raises ScenarioError (a ValueError) for an unknown key.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        match key.split_once('.') {
            Some((section, field)) if KEYS.contains(&key) => {
                let table = self.table();
                match table.get(section).and_then(|s| s.get(field)) {
                    Some(v) => py_value(py, v),
                    None => Ok(py.None().into_bound(py)),
                }
            }
            // A world key inside a list or the lattice (`terrain.patch.0.mu_n`).
            _ if snake_scenario::is_nested_key(key) => {
                match snake_scenario::nested_value(&self.inner, key) {
                    Some(v) => py_value(py, &v),
                    None => Ok(py.None().into_bound(py)),
                }
            }
            _ => {
                let error = self
                    .inner
                    .with_override(key, toml::Value::Boolean(false), "Scenario.get")
                    .expect_err("an unknown key is refused");
                Err(scenario_error(py, &error))
            }
        }
    }

    /// `scenario["friction.cn"]`: the same as `get`.
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, key)
    }

    /// The scenario as TOML text with every key explicit; reading it back
    /// with `Scenario.from_str` gives an equal scenario.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// Where the scenario came from: a file path, "<string>" or "paper".
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// Number of links n.
    #[getter]
    fn links(&self) -> usize {
        self.inner.robot.links as usize
    }

    /// Simulated time T (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.simulation.duration
    }

    /// The gait period 2π/ω (s); infinite for a static gait (ω = 0).
    #[getter]
    fn gait_period(&self) -> f64 {
        self.inner.serpenoid().period()
    }

    /// The output times of a run (s): 0, Δt, 2Δt, ... and T itself, the
    /// times of the rows of `run(...)` and of the CLI's CSV.
    ///
    /// Raises ScenarioError (a ValueError) for more than 10,000,000 times,
    /// naming the `simulation.output_interval` that would fit.
    fn output_times<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.inner
            .check_output_size_with(1, &self.source)
            .map_err(|e| scenario_error(py, &e))?;
        let times: Vec<f64> = self.inner.output_times().iter().collect();
        Ok(times.into_pyarray(py))
    }

    /// Two scenarios are equal when every value is (the source is ignored).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyScenario>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    fn __repr__(&self) -> String {
        format!(
            "<snake_rs.Scenario from {:?}: {} links, ct = {}, cn = {}, controller {}, {} s>",
            self.source,
            self.inner.robot.links,
            self.inner.friction.ct,
            self.inner.friction.cn,
            self.table()
                .get("controller")
                .and_then(|c| c.get("kind"))
                .map(|k| k.to_string())
                .unwrap_or_default(),
            self.inner.simulation.duration
        )
    }
}
