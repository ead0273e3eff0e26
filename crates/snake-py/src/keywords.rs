//! What `snake_rs.optimize` and `snake_rs.fit` share, in one place:
//!
//! * their keyword forms ([`StudyText`]): keyword arguments written as the
//!   TOML text of a study file (an optimisation file, a fit file) and
//!   parsed by that file's own parser, so that the keyword form validates
//!   exactly like the file: the `base` entry (a `Scenario` passed through
//!   a temporary scenario file), the `[set]` table, the `[[parameter]]`
//!   tables, the temporary files (removed once parsed) and the parse
//!   errors (a TOML error quotes the generated text; the user wrote
//!   keywords, so only what it says is kept);
//! * their two forms ([`file_or_keywords`]): a study file or its content
//!   as keywords, never both, and a thread count of at least one;
//! * their runs ([`run_reporting`]): the study engine on its pool with the
//!   interpreter lock released, a Python progress callback, Ctrl-C.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use pyo3::exceptions::{PyKeyboardInterrupt, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use snake_study::ErrorKind;

use crate::optimize::{parameter_tables, TempFile};
use crate::scenario::PyScenario;
use crate::sweep::{mapping_items, run_interruptible, study_error, toml_value};

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The text of a study file being built from keyword arguments.
pub(crate) struct StudyText {
    /// "optimize" or "fit": the function, in file names and messages.
    what: &'static str,
    table: toml::Table,
    /// Removed when the text is dropped (after parsing).
    temps: Vec<TempFile>,
}

impl StudyText {
    /// The text with its `base`: a `Scenario` (written to a temporary
    /// scenario file) or the path of a scenario file.
    pub(crate) fn new(what: &'static str, base: &Bound<'_, PyAny>) -> PyResult<StudyText> {
        let mut text = StudyText {
            what,
            table: toml::Table::new(),
            temps: Vec::new(),
        };
        let base_text = if let Ok(s) = base.cast::<PyScenario>() {
            let path = text.temp_path("toml");
            std::fs::write(&path, s.get().inner.to_toml_string())
                .map_err(|e| crate::errors::io_error(&path, "writing the base scenario", &e))?;
            text.keep(path)
        } else if let Ok(p) = base.extract::<PathBuf>() {
            p.display().to_string()
        } else {
            return Err(PyTypeError::new_err(
                "base must be a snake_rs.Scenario or the path of a scenario file",
            ));
        };
        text.insert("base", toml::Value::String(base_text));
        Ok(text)
    }

    /// A fresh temporary file name with extension `ext` (not created).
    pub(crate) fn temp_path(&self, ext: &str) -> PathBuf {
        std::env::temp_dir().join(format!(
            "snake_rs-{}-{}-{}.{ext}",
            self.what,
            std::process::id(),
            TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ))
    }

    /// Removes the file at `path` once the text is parsed; returns the
    /// path as text, for the study file.
    pub(crate) fn keep(&mut self, path: PathBuf) -> String {
        let shown = path.display().to_string();
        self.temps.push(TempFile(path));
        shown
    }

    /// Sets the top-level entry `key`.
    pub(crate) fn insert(&mut self, key: &str, value: toml::Value) {
        self.table.insert(key.to_string(), value);
    }

    /// The `[set]` table of fixed scenario keys, from a mapping {key: value}
    /// (None: no table).
    pub(crate) fn set(&mut self, set: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(s) = set.filter(|s| !s.is_none()) {
            let mut fixed = toml::Table::new();
            for (key, v) in mapping_items("set", s)? {
                let value = toml_value(&key, &v)?;
                fixed.insert(key, value);
            }
            self.insert("set", toml::Value::Table(fixed));
        }
        Ok(())
    }

    /// Adds the `[[parameter]]` tables and parses the text with `parse`
    /// (a study file's `from_toml_str`: text, source, directory), as
    /// source "snake_rs.<what>" with relative paths from the working
    /// directory. The temporary files are removed after parsing.
    pub(crate) fn parse<T>(
        mut self,
        parameters: &Bound<'_, PyAny>,
        parse: impl FnOnce(&str, &str, &Path) -> Result<T, snake_study::Error>,
    ) -> PyResult<T> {
        self.insert("parameter", parameter_tables(parameters)?);
        let source = format!("snake_rs.{}", self.what);
        let text = toml::to_string(&self.table).map_err(|e| {
            PyValueError::new_err(format!("{source}: cannot write the settings as TOML: {e}"))
        })?;
        parse(&text, &source, Path::new("")).map_err(|mut e| {
            if e.message.contains("TOML parse error") {
                if let Some(last) = e.message.lines().rev().find(|l| !l.trim().is_empty()) {
                    e.message = format!("{source}: {}", last.trim());
                }
            }
            study_error(e)
        })
    }
}

/// The spec of a study given either as a file (`path`, read by
/// `from_file` with the interpreter lock released) or as keywords
/// (`from_keywords`, when `any_keyword` says some were given), never both:
/// TypeError says so, naming the file (`file`: "a fit file") and the
/// keywords (`keywords`: "base=, parameters=, …"). `threads = 0` is a
/// ValueError.
pub(crate) fn file_or_keywords<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    path: Option<PathBuf>,
    any_keyword: bool,
    (file, keywords): (&str, &str),
    from_file: impl FnOnce(&Path) -> Result<T, snake_study::Error> + Send,
    from_keywords: impl FnOnce() -> PyResult<T>,
) -> PyResult<T> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads = 0: must be at least 1"));
    }
    match (path, any_keyword) {
        (Some(_), true) => Err(PyTypeError::new_err(format!(
            "give {file} (path) or its content as keywords ({keywords}), not both"
        ))),
        (Some(path), false) => py.detach(|| from_file(&path)).map_err(study_error),
        (None, _) => from_keywords(),
    }
}

/// The progress callback of a study run (see [`run_reporting`]).
pub(crate) struct Reporter<'a> {
    callback: Option<Py<PyAny>>,
    /// The first exception the callback raised.
    raised: Mutex<Option<PyErr>>,
    cancel: &'a AtomicBool,
}

impl Reporter<'_> {
    /// Calls the callback (if any) with the dict `to_dict` makes; an
    /// exception it raises is kept and cancels the run.
    pub(crate) fn report(
        &self,
        to_dict: impl for<'py> FnOnce(Python<'py>) -> PyResult<Bound<'py, PyDict>>,
    ) {
        let Some(cb) = &self.callback else { return };
        Python::attach(|py| {
            let called = to_dict(py).and_then(|d| cb.bind(py).call1((d,)).map(drop));
            if let Err(e) = called {
                *self.raised.lock().expect("not poisoned") = Some(e);
                self.cancel.store(true, Ordering::SeqCst);
            }
        });
    }
}

/// Runs a study (`run(reporter, cancel)`: `run_optimization`, `run_fit`)
/// with the interpreter lock released; its reports go to `progress`
/// (None, or a callable taking one dict per report; `per` names what a
/// report is, for the message) through [`Reporter::report`]. An exception
/// the callback raises stops the run and is raised; Ctrl-C raises
/// KeyboardInterrupt; a study error is raised as `study_error` maps it.
pub(crate) fn run_reporting<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    per: &str,
    run: impl FnOnce(&Reporter<'_>, &AtomicBool) -> Result<T, snake_study::Error> + Send,
) -> PyResult<T> {
    let callback = match progress.filter(|p| !p.is_none()) {
        Some(p) if !p.is_callable() => {
            return Err(PyTypeError::new_err(format!(
                "progress must be a callable taking one dict per {per}"
            )))
        }
        p => p.map(|p| p.clone().unbind()),
    };
    let cancel = AtomicBool::new(false);
    let reporter = Reporter {
        callback,
        raised: Mutex::new(None),
        cancel: &cancel,
    };
    let outcome = run_interruptible(py, &cancel, || run(&reporter, &cancel), &|| {})?;
    if let Some(e) = reporter.raised.lock().expect("not poisoned").take() {
        return Err(e);
    }
    match outcome {
        Ok(out) => Ok(out),
        Err(e) if e.kind == ErrorKind::Interrupted => Err(PyKeyboardInterrupt::new_err(e.message)),
        Err(e) => Err(study_error(e)),
    }
}
