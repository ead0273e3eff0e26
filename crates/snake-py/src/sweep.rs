//! `snake_rs.Sweep`, `SweepResult` and `run_many`: the study engine
//! (`snake-study`) from Python. Cases run on a bounded rayon pool with the
//! interpreter lock released; Ctrl-C stops them; the table's CSV is the
//! bytes of `snake-cli sweep`. The Dask and Ray engines
//! (`python/snake_rs/distributed.py`) send chunks of cases to workers,
//! which run them with `_run_chunk` and send back their rows.

use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use numpy::IntoPyArray;
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use snake_io::output::OutputFile;
use snake_study::{Chunk, Design, ErrorKind, KeyKind, Summary, Sweep};

use crate::errors::{io_error, output_error, ScenarioError};
use crate::scenario::{resolve, PyScenario};

/// The source of a sweep built from keywords (`Sweep(base, parameters)`),
/// which its messages start with.
const KEYWORD_SOURCE: &str = "Sweep";

/// How often a waiting run looks for Ctrl-C.
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// A study error as a Python exception: bad input is a `ScenarioError`
/// (a ValueError), the rest a RuntimeError.
pub(crate) fn study_error(e: snake_study::Error) -> PyErr {
    match e.kind {
        ErrorKind::Input => ScenarioError::new_err(e.message),
        _ => pyo3::exceptions::PyRuntimeError::new_err(e.message),
    }
}

/// Runs `work` on a separate thread with the interpreter lock released,
/// while this thread looks for Ctrl-C every 50 ms; on KeyboardInterrupt
/// (or any signal handler's exception) it sets `cancel`, waits for the
/// work to stop and raises. `tick` is called at every look (for progress).
pub(crate) fn run_interruptible<T: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    work: impl FnOnce() -> T + Send,
    tick: &(dyn Fn() + Sync),
) -> PyResult<T> {
    py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel();
            let handle = scope.spawn(move || {
                let out = work();
                let _ = tx.send(());
                out
            });
            let mut raised = None;
            loop {
                match rx.recv_timeout(SIGNAL_CHECK_INTERVAL) {
                    Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        tick();
                        if raised.is_none() {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                cancel.store(true, Ordering::SeqCst);
                                raised = Some(e);
                            }
                        }
                    }
                }
            }
            let out = handle.join().expect("the study engine does not panic");
            match raised {
                Some(e) => Err(e),
                None => Ok(out),
            }
        })
    })
}

/// A Python value as a TOML value: bool, int, float (or anything with
/// `__index__` / `__float__`, e.g. numpy scalars) and str.
pub(crate) fn toml_value(key: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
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
            .map_err(|_| ScenarioError::new_err(format!("{key}: integer {value} out of range")));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_cow()?.into_owned()));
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
    Err(PyTypeError::new_err(format!(
        "{key}: unsupported value {value} of type {}: use bool, int, float or str",
        value.get_type().name()?
    )))
}

/// Reads a mapping of key → value (or key → sequence of values).
pub(crate) fn mapping_items<'py>(
    what: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let items = obj.call_method0("items").map_err(|_| {
        PyTypeError::new_err(format!(
            "{what} must be a mapping of \"section.key\" strings"
        ))
    })?;
    let mut out = Vec::new();
    for item in items.try_iter()? {
        let (k, v): (Bound<'py, PyAny>, Bound<'py, PyAny>) = item?.extract()?;
        let key: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!("{what}: keys must be \"section.key\" strings"))
        })?;
        out.push((key, v));
    }
    Ok(out)
}

fn parse_design(design: &str) -> PyResult<Design> {
    match design {
        "grid" => Ok(Design::Grid),
        "zip" => Ok(Design::Zip),
        other => Err(PyValueError::new_err(format!(
            "design = {other:?}: must be \"grid\" or \"zip\" (Latin hypercube and random designs come from sweep files: Sweep.from_toml)"
        ))),
    }
}

/// A study: a base scenario run over parameters, one case per row of the
/// result.
///
/// `Sweep(base, parameters, fixed=None, design="grid", periods=None)`:
/// `base` is a `Scenario` or the path of a scenario file; `parameters` a
/// mapping {"section.key": sequence of values}; two or more keys make a
/// full grid (the last key varies fastest), or, with `design="zip"`, are
/// varied together. `fixed` (a mapping {"section.key": value}) is applied
/// to the base first; `periods` (K) averages the metrics over the last K
/// gait periods. `Sweep.from_toml(path)` reads a `snake-cli sweep` file
/// (any design, including Latin hypercube and random samples).
///
/// Every case is built and validated at once: a bad key or value raises
/// ScenarioError (a ValueError) naming it. Picklable.
#[pyclass(name = "Sweep", module = "snake_rs", frozen)]
pub struct PySweep {
    inner: Sweep,
}

#[pymethods]
impl PySweep {
    #[new]
    #[pyo3(signature = (base, parameters, fixed = None, design = "grid", periods = None))]
    fn new(
        py: Python<'_>,
        base: &Bound<'_, PyAny>,
        parameters: &Bound<'_, PyAny>,
        fixed: Option<&Bound<'_, PyAny>>,
        design: &str,
        periods: Option<u32>,
    ) -> PyResult<Self> {
        let design = parse_design(design)?;
        if periods == Some(0) {
            return Err(PyValueError::new_err("periods = 0: must be an integer ≥ 1"));
        }
        let base_path = match base.extract::<PathBuf>() {
            Ok(p) if !base.is_instance_of::<PyScenario>() => p,
            _ => PathBuf::new(),
        };
        let scenario = resolve(py, base, None)?;
        let mut params = Vec::new();
        for (key, values) in mapping_items("parameters", parameters)? {
            if values.is_instance_of::<PyString>() {
                return Err(PyTypeError::new_err(format!(
                    "parameters[{key:?}] must be a sequence of values, not a str"
                )));
            }
            let mut list = Vec::new();
            for v in values.try_iter().map_err(|_| {
                PyTypeError::new_err(format!("parameters[{key:?}] must be a sequence of values"))
            })? {
                list.push(toml_value(&key, &v?)?);
            }
            params.push((key, list));
        }
        let mut set = Vec::new();
        if let Some(f) = fixed.filter(|f| !f.is_none()) {
            for (key, v) in mapping_items("fixed", f)? {
                set.push((key.clone(), toml_value(&key, &v)?));
            }
        }
        let inner = Sweep::from_parts(
            scenario.inner,
            base_path,
            KEYWORD_SOURCE,
            params,
            &set,
            design,
            periods,
        )
        .map_err(study_error)?;
        Ok(PySweep { inner })
    }

    /// Reads a sweep file exactly as `snake-cli sweep` does (`base`,
    /// `[set]`, `[[parameter]]` tables, `design`, `samples`, `seed`,
    /// `[metrics] periods`); `periods` overrides the file's, like the
    /// CLI's `--periods`. Raises ScenarioError (a ValueError naming the
    /// file and key) for a bad file.
    #[staticmethod]
    #[pyo3(signature = (path, periods = None))]
    fn from_toml(path: PathBuf, periods: Option<u32>) -> PyResult<Self> {
        if periods == Some(0) {
            return Err(PyValueError::new_err("periods = 0: must be an integer ≥ 1"));
        }
        let inner = Sweep::from_file(&path, periods).map_err(study_error)?;
        Ok(PySweep { inner })
    }

    /// Number of cases.
    fn __len__(&self) -> usize {
        self.inner.cases.len()
    }

    /// The parameters as a dict {"section.key": list of values} (for a
    /// sampled or zipped design, one value per case).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for p in &self.inner.parameters {
            let list = PyList::empty(py);
            for v in &p.values {
                list.append(py_value(py, v)?)?;
            }
            dict.set_item(&p.key, list)?;
        }
        Ok(dict)
    }

    /// "grid", "zip", "latin_hypercube" or "random".
    #[getter]
    fn design(&self) -> &'static str {
        self.inner.design.name()
    }

    /// The scenario of case `index` (from 0).
    fn scenario(&self, index: usize) -> PyResult<PyScenario> {
        let case = self.inner.cases.get(index).ok_or_else(|| {
            PyIndexError::new_err(format!(
                "case {index}: the sweep has cases 0 to {}",
                self.inner.cases.len() - 1
            ))
        })?;
        Ok(PyScenario::new(
            case.scenario.clone(),
            format!("{} case {index}", self.inner.source),
        ))
    }

    /// Runs every case and returns the table (`SweepResult`), rows in case
    /// order whatever the engine.
    ///
    /// Locally (`engine=None`): on a pool of `threads` threads (default one
    /// per core), the interpreter lock released; Ctrl-C stops the run
    /// (KeyboardInterrupt). `engine="dask"` with `client` (a
    /// `dask.distributed.Client`) or `engine="ray"` (after `ray.init`)
    /// sends chunks of `chunk_size` cases (default: chosen for about a
    /// second of work each, at least ~100 ms) to the workers, retried up to
    /// `retries` times if a worker is lost; see `snake_rs.distributed`.
    /// `progress` prints a progress line on standard error (default: when
    /// it is a terminal). A failing case is reported in its row (status
    /// "failed", its message) and in `failed`; it does not raise.
    #[pyo3(signature = (threads = None, engine = None, client = None, chunk_size = None, retries = 3, progress = None))]
    #[allow(clippy::too_many_arguments)]
    fn run(
        slf: &Bound<'_, Self>,
        py: Python<'_>,
        threads: Option<usize>,
        engine: Option<&str>,
        client: Option<&Bound<'_, PyAny>>,
        chunk_size: Option<usize>,
        retries: u32,
        progress: Option<bool>,
    ) -> PyResult<Py<PyAny>> {
        if threads == Some(0) {
            return Err(PyValueError::new_err("threads = 0: must be at least 1"));
        }
        if let Some(engine) = engine {
            let module = py.import("snake_rs.distributed")?;
            let kwargs = PyDict::new(py);
            kwargs.set_item("engine", engine)?;
            kwargs.set_item("client", client)?;
            kwargs.set_item("chunk_size", chunk_size)?;
            kwargs.set_item("retries", retries)?;
            kwargs.set_item("progress", progress)?;
            kwargs.set_item("threads", threads)?;
            return Ok(module.getattr("run")?.call((slf,), Some(&kwargs))?.unbind());
        }
        if client.is_some() || chunk_size.is_some() {
            return Err(PyValueError::new_err(
                "client and chunk_size are for engine=\"dask\" or \"ray\"",
            ));
        }
        let sweep = &slf.get().inner;
        let terminal = py
            .import("sys")?
            .getattr("stderr")?
            .call_method0("isatty")
            .and_then(|r| r.extract())
            .unwrap_or(false);
        let show = progress.unwrap_or(terminal);
        // On a terminal one line redrawn in place; elsewhere (a log file, a
        // notebook's captured stderr) whole lines, so that none runs into
        // the next output.
        let line = |text: String| {
            if terminal {
                eprint!("\r{text}");
            } else {
                eprintln!("{text}");
            }
        };
        let pool = snake_study::thread_pool(threads).map_err(study_error)?;
        let cancel = AtomicBool::new(false);
        let done = AtomicUsize::new(0);
        let total = sweep.cases.len();
        let started = Instant::now();
        let last = std::sync::Mutex::new(Instant::now());
        let tick = || {
            if show {
                let mut last = last.lock().expect("not poisoned");
                if last.elapsed() >= Duration::from_millis(500) {
                    *last = Instant::now();
                    line(format!(
                        "snake_rs: {}/{total} cases, {:.1} s",
                        done.load(Ordering::Relaxed),
                        started.elapsed().as_secs_f64()
                    ));
                }
            }
        };
        let results = run_interruptible(
            py,
            &cancel,
            || {
                snake_study::run_all(&pool, sweep, None, &cancel, &|_| {
                    done.fetch_add(1, Ordering::Relaxed);
                })
            },
            &tick,
        )?;
        if show {
            line(format!(
                "snake_rs: {total}/{total} cases, {:.1} s",
                started.elapsed().as_secs_f64()
            ));
            if terminal {
                eprintln!();
            }
        }
        let table = snake_study::summary(sweep, &results);
        let result = PySweepResult::new(table, column_kinds(sweep));
        Ok(Py::new(py, result)?.into_any())
    }

    /// The cases `indices` as a self-contained chunk (text) for a worker
    /// (`_run_chunk`). Internal to the Dask and Ray engines.
    fn _chunk(&self, indices: Vec<usize>) -> PyResult<String> {
        if let Some(&bad) = indices.iter().find(|&&i| i >= self.inner.cases.len()) {
            return Err(PyIndexError::new_err(format!("case {bad} out of range")));
        }
        Ok(self.inner.chunk(&indices).to_state())
    }

    /// Seconds of work of one case, run here (the engines size their
    /// chunks with it).
    fn _time_case(&self, py: Python<'_>, index: usize) -> PyResult<f64> {
        let case = self
            .inner
            .cases
            .get(index)
            .ok_or_else(|| PyIndexError::new_err(format!("case {index} out of range")))?;
        let periods = self.inner.periods;
        let scenario = case.scenario.clone();
        Ok(py.detach(|| {
            snake_study::run_case(&scenario, periods, None, &AtomicBool::new(false)).wall
        }))
    }

    /// Builds the result from rows computed by `_run_chunk`, which must be
    /// exactly the cases 0, 1, …, len − 1 in order (each once).
    fn _result(&self, rows: Vec<Vec<String>>) -> PyResult<PySweepResult> {
        let n = self.inner.cases.len();
        if rows.len() != n
            || rows
                .iter()
                .enumerate()
                .any(|(i, r)| r.first().map(String::as_str) != Some(i.to_string().as_str()))
        {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "the engine returned {} rows for {n} cases, not each case once in order",
                rows.len()
            )));
        }
        let header = snake_study::header(&self.inner);
        if let Some(r) = rows.iter().find(|r| r.len() != header.len()) {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "a row of case {} has {} cells, not {}",
                r[0],
                r.len(),
                header.len()
            )));
        }
        Ok(PySweepResult::new(
            Summary { header, rows },
            column_kinds(&self.inner),
        ))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("snake_rs._pickle")?.getattr("sweep")?;
        (rebuild, (self.inner.to_state(),)).into_pyobject(py)
    }

    /// Reads `__reduce__`'s state (pickling).
    #[staticmethod]
    fn _from_state(state: &str) -> PyResult<Self> {
        Ok(PySweep {
            inner: Sweep::from_state(state).map_err(study_error)?,
        })
    }

    /// Two sweeps are equal when their parameters, design, base scenario
    /// and cases are.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PySweep>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    /// `<snake_rs.Sweep from "file.toml": …>` for a sweep file;
    /// `<snake_rs.Sweep: …>` for one built from keywords.
    fn __repr__(&self) -> String {
        let from = if self.inner.source == KEYWORD_SOURCE {
            String::new()
        } else {
            format!(" from {:?}", self.inner.source)
        };
        format!(
            "<snake_rs.Sweep{from}: {} cases over {} ({})>",
            self.inner.cases.len(),
            self.inner
                .parameters
                .iter()
                .map(|p| p.key.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            self.inner.design.name()
        )
    }
}

/// Runs one chunk (text from `Sweep._chunk`) on `threads` threads and
/// returns its summary rows. What a Dask or Ray worker runs.
#[pyfunction]
#[pyo3(signature = (chunk, threads = 1))]
pub fn _run_chunk(py: Python<'_>, chunk: &str, threads: usize) -> PyResult<Vec<Vec<String>>> {
    let chunk = Chunk::from_state(chunk).map_err(study_error)?;
    let pool = snake_study::thread_pool(Some(threads.max(1))).map_err(study_error)?;
    let cancel = AtomicBool::new(false);
    run_interruptible(
        py,
        &cancel,
        || snake_study::run_chunk(&pool, &chunk, &cancel, &|_| {}),
        &|| {},
    )
}

/// Runs many scenarios (each a `Scenario` or a path), each exactly as
/// `snake_rs.run` / `snake-cli run` would, in parallel on `threads`
/// threads (default one per core), and returns one row per scenario as a
/// `SweepResult` (no parameter columns; `case` is the position in the
/// list). The interpreter lock is released; Ctrl-C stops it. A failing
/// scenario is reported in its row, not raised.
#[pyfunction]
#[pyo3(signature = (scenarios, threads = None))]
pub fn run_many(
    py: Python<'_>,
    scenarios: &Bound<'_, PyAny>,
    threads: Option<usize>,
) -> PyResult<PySweepResult> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads = 0: must be at least 1"));
    }
    let mut list = Vec::new();
    for s in scenarios.try_iter()? {
        list.push(resolve(py, &s?, None)?.inner);
    }
    let pool = snake_study::thread_pool(threads).map_err(study_error)?;
    let cancel = AtomicBool::new(false);
    let results = run_interruptible(
        py,
        &cancel,
        || snake_study::run_scenarios(&pool, &list, &cancel),
        &|| {},
    )?;
    let table = snake_study::scenarios_summary(&list, &results);
    let kinds = kinds_for(&table.header, &[]);
    Ok(PySweepResult::new(table, kinds))
}

/// Type of a result column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ColumnKind {
    Int,
    Float,
    Text,
}

pub(crate) fn kinds_for(header: &[String], parameters: &[(String, KeyKind)]) -> Vec<ColumnKind> {
    header
        .iter()
        .map(|h| match h.as_str() {
            "case" | "window_periods" | "accepted_steps" | "rejected_steps" | "rhs_evaluations" => {
                ColumnKind::Int
            }
            "status" | "message" => ColumnKind::Text,
            other => match parameters.iter().find(|(k, _)| k == other) {
                Some((_, KeyKind::Integer)) => ColumnKind::Int,
                Some((_, KeyKind::String)) => ColumnKind::Text,
                _ => ColumnKind::Float,
            },
        })
        .collect()
}

pub(crate) fn column_kinds(sweep: &Sweep) -> Vec<ColumnKind> {
    let params: Vec<(String, KeyKind)> = sweep
        .parameters
        .iter()
        .map(|p| {
            (
                p.key.clone(),
                snake_study::key_kind(&sweep.base, &p.key).unwrap_or(KeyKind::Float),
            )
        })
        .collect();
    kinds_for(&snake_study::header(sweep), &params)
}

/// A TOML value as a Python object.
fn py_value<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        other => other.to_string().into_pyobject(py)?.into_any(),
    })
}

/// The table of a sweep: one row per case, in case order.
///
/// `columns` gives every column as a numpy array (int64 for `case`, the
/// step counts, `window_periods` and integer parameters; float64 for the
/// metrics and number parameters; str for `status`, `message` and text
/// parameters). Cells a failed case leaves empty are masked: such a column
/// is a `numpy.ma.MaskedArray` (no NaN stands in for a missing value).
/// `to_pandas()` gives a DataFrame (pandas nullable dtypes where cells are
/// missing; pandas is imported only then); `to_csv(path)` writes the bytes
/// of `snake-cli sweep`; `failed` lists the failed cases with their
/// messages. Picklable; equal when the tables are.
#[pyclass(name = "SweepResult", module = "snake_rs", frozen)]
pub struct PySweepResult {
    table: Summary,
    kinds: Vec<ColumnKind>,
}

impl PySweepResult {
    pub(crate) fn new(table: Summary, kinds: Vec<ColumnKind>) -> Self {
        PySweepResult { table, kinds }
    }

    fn kind_name(k: ColumnKind) -> &'static str {
        match k {
            ColumnKind::Int => "int",
            ColumnKind::Float => "float",
            ColumnKind::Text => "str",
        }
    }

    /// Column `c` as a numpy array, masked where cells are empty.
    fn column<'py>(&self, py: Python<'py>, c: usize) -> PyResult<Bound<'py, PyAny>> {
        let cells: Vec<&str> = self.table.rows.iter().map(|r| r[c].as_str()).collect();
        let name = &self.table.header[c];
        let bad =
            |cell: &str| PyValueError::new_err(format!("column {name}: {cell:?} is not a number"));
        let (array, mask): (Bound<'py, PyAny>, Vec<bool>) = match self.kinds[c] {
            ColumnKind::Text => {
                let list = PyList::new(py, &cells)?;
                let np = py.import("numpy")?;
                let kwargs = PyDict::new(py);
                kwargs.set_item("dtype", "str")?;
                return np.call_method("array", (list,), Some(&kwargs));
            }
            ColumnKind::Int => {
                let mut mask = Vec::with_capacity(cells.len());
                let mut values = Vec::with_capacity(cells.len());
                for cell in &cells {
                    mask.push(cell.is_empty());
                    values.push(if cell.is_empty() {
                        0
                    } else {
                        cell.parse::<i64>().map_err(|_| bad(cell))?
                    });
                }
                (values.into_pyarray(py).into_any(), mask)
            }
            ColumnKind::Float => {
                let mut mask = Vec::with_capacity(cells.len());
                let mut values = Vec::with_capacity(cells.len());
                for cell in &cells {
                    // A non-finite metric (a diverged run fails instead) is
                    // masked too: no NaN reaches Python.
                    let v = if cell.is_empty() {
                        None
                    } else {
                        Some(cell.parse::<f64>().map_err(|_| bad(cell))?)
                    };
                    match v {
                        Some(v) if v.is_finite() => {
                            mask.push(false);
                            values.push(v);
                        }
                        _ => {
                            mask.push(true);
                            values.push(0.0);
                        }
                    }
                }
                (values.into_pyarray(py).into_any(), mask)
            }
        };
        if mask.iter().any(|&m| m) {
            let ma = py.import("numpy.ma")?;
            let kwargs = PyDict::new(py);
            kwargs.set_item("mask", mask.into_pyarray(py))?;
            ma.call_method("masked_array", (array,), Some(&kwargs))
        } else {
            Ok(array)
        }
    }

    fn write<W: std::io::Write>(&self, out: W) -> std::io::Result<()> {
        self.table
            .write_csv(out)
            .map_err(|e| std::io::Error::other(e.to_string()))
    }
}

#[pymethods]
impl PySweepResult {
    /// Number of rows (cases).
    fn __len__(&self) -> usize {
        self.table.rows.len()
    }

    /// The column names, in CSV order.
    #[getter]
    fn header(&self) -> Vec<String> {
        self.table.header.clone()
    }

    /// The rows as lists of text cells, exactly as the CSV holds them.
    #[getter]
    fn rows(&self) -> Vec<Vec<String>> {
        self.table.rows.clone()
    }

    /// Every column as a dict {name: numpy array}, in CSV order (see the
    /// class docs for the dtypes and masking).
    #[getter]
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (c, name) in self.table.header.iter().enumerate() {
            dict.set_item(name, self.column(py, c)?)?;
        }
        Ok(dict)
    }

    /// One column as a numpy array; KeyError for an unknown name.
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let c = self.table.column(name).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no column {name:?}; columns: {}",
                self.table.header.join(", ")
            ))
        })?;
        self.column(py, c)
    }

    /// The failed cases as a list of (case, message) pairs, in case order.
    #[getter]
    fn failed(&self) -> Vec<(usize, String)> {
        let status = self.table.column("status").expect("a summary has a status");
        self.table
            .rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r[status] != "ok")
            .map(|(i, r)| (i, r.last().cloned().unwrap_or_default()))
            .collect()
    }

    /// The table as a pandas DataFrame, one row per case, columns in CSV
    /// order; missing cells (of failed cases) are `pd.NA` in nullable
    /// `Int64` / `Float64` columns. Imports pandas (`pip install
    /// "snake_rs[pandas]"`).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "SweepResult.to_pandas needs pandas: pip install \"snake_rs[pandas]\" ({e})"
            ))
        })?;
        let data = PyDict::new(py);
        for (c, name) in self.table.header.iter().enumerate() {
            let column = self.column(py, c)?;
            let masked = column.hasattr("mask")?
                && column
                    .getattr("mask")?
                    .call_method0("any")?
                    .extract::<bool>()?;
            let value = if masked {
                let dtype = match self.kinds[c] {
                    ColumnKind::Int => "Int64",
                    _ => "Float64",
                };
                let list = column.call_method0("tolist")?; // masked → None
                let kwargs = PyDict::new(py);
                kwargs.set_item("dtype", dtype)?;
                pd.call_method("array", (list,), Some(&kwargs))?
            } else {
                column
            };
            data.set_item(name, value)?;
        }
        pd.call_method1("DataFrame", (data,))
    }

    /// Writes the table as CSV, the bytes of `snake-cli sweep` (the same
    /// writer, through an output file that appears only when complete).
    /// With `path` None, returns the CSV text instead.
    #[pyo3(signature = (path = None))]
    fn to_csv(&self, py: Python<'_>, path: Option<PathBuf>) -> PyResult<Option<String>> {
        match path {
            None => Ok(Some(
                String::from_utf8(self.table.to_csv_bytes()).expect("the summary is UTF-8"),
            )),
            Some(path) => {
                py.detach(|| {
                    let (output, file) = OutputFile::create(&path).map_err(output_error)?;
                    let mut out = BufWriter::with_capacity(1 << 16, file);
                    self.write(&mut out)
                        .and_then(|()| out.into_inner().map(drop).map_err(|e| e.into_error()))
                        .map_err(|e| io_error(&path, "writing CSV", &e))?;
                    output.commit().map(drop).map_err(output_error)
                })?;
                Ok(None)
            }
        }
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("snake_rs._pickle")?.getattr("sweep_result")?;
        let kinds: Vec<&str> = self.kinds.iter().map(|&k| Self::kind_name(k)).collect();
        (
            rebuild,
            (self.table.header.clone(), self.table.rows.clone(), kinds),
        )
            .into_pyobject(py)
    }

    /// Rebuilds a result from `__reduce__`'s state (pickling).
    #[staticmethod]
    fn _from_state(
        header: Vec<String>,
        rows: Vec<Vec<String>>,
        kinds: Vec<String>,
    ) -> PyResult<Self> {
        if kinds.len() != header.len() || rows.iter().any(|r| r.len() != header.len()) {
            return Err(PyValueError::new_err("not a SweepResult state"));
        }
        let kinds = kinds
            .iter()
            .map(|k| match k.as_str() {
                "int" => Ok(ColumnKind::Int),
                "float" => Ok(ColumnKind::Float),
                "str" => Ok(ColumnKind::Text),
                other => Err(PyValueError::new_err(format!(
                    "unknown column kind {other:?}"
                ))),
            })
            .collect::<PyResult<Vec<_>>>()?;
        // A sweep's table starts with `case`, an optimisation history
        // (`OptimizationResult.history`) with `generation`.
        if !matches!(
            header.first().map(String::as_str),
            Some("case" | "generation")
        ) || !header.iter().any(|h| h == "status")
        {
            return Err(PyValueError::new_err("not a SweepResult state"));
        }
        Ok(PySweepResult::new(Summary { header, rows }, kinds))
    }

    /// Equal when the tables (and column types) are.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PySweepResult>()
            .map(|o| o.get().table == self.table && o.get().kinds == self.kinds)
            .unwrap_or(false)
    }

    fn __repr__(&self) -> String {
        format!(
            "<snake_rs.SweepResult: {} cases ({} failed), {} columns>",
            self.table.rows.len(),
            self.failed().len(),
            self.table.header.len()
        )
    }
}

/// `copyreg` reducer of `Scenario`: rebuilt from its TOML text (every key
/// explicit; reading it back gives an equal scenario) and its source.
#[pyfunction]
pub fn _reduce_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
) -> PyResult<Bound<'py, PyTuple>> {
    let rebuild = py.import("snake_rs._pickle")?.getattr("scenario")?;
    let source: String = scenario.getattr("source")?.extract()?;
    (rebuild, (scenario.get().inner.to_toml_string(), source)).into_pyobject(py)
}
