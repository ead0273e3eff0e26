//! The Python exceptions of `snake_rs` and the conversions of the core's
//! errors into them.

use std::path::Path;

use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyRuntimeError,
    PyValueError,
};
use pyo3::prelude::*;
use snake_core::SolverError;
use snake_scenario::ScenarioError as CoreScenarioError;

pyo3::create_exception!(
    snake_rs,
    ScenarioError,
    PyValueError,
    "A scenario is invalid: a TOML syntax error, an unknown key, or a value of the wrong type or \
out of range. A subclass of ValueError; the message names the key, the value and what is allowed. \
Attributes: `key` (the `section.key`, or None for a syntax error), `value` (the value as given, or \
None) and `source` (where the input came from: a file path, `<string>`, `with_overrides` ...)."
);

pyo3::create_exception!(
    snake_rs,
    SimulationError,
    PyRuntimeError,
    "The integrator failed: the step size became too small, the state diverged (NaN or infinity), \
or the step budget (`solver.max_steps`) ran out. A subclass of RuntimeError; the message says \
why. Attributes: `time` (the simulated time reached, s, or None) and `kind` (one of \
`step_size_too_small`, `non_finite_state`, `step_budget_exhausted`, `invalid_options`)."
);

/// A core scenario error as a `snake_rs.ScenarioError` (a `ValueError`).
pub fn scenario_error(py: Python<'_>, error: &CoreScenarioError) -> PyErr {
    let (key, value, source): (Option<&str>, Option<&str>, &str) = match error {
        CoreScenarioError::Read { source_name, .. } => (None, None, source_name),
        CoreScenarioError::Parse { source_name, .. } => (None, None, source_name),
        CoreScenarioError::UnknownKey {
            source_name, key, ..
        } => (Some(key), None, source_name),
        CoreScenarioError::MalformedOverride { source_name, text } => {
            (None, Some(text), source_name)
        }
        CoreScenarioError::Invalid {
            source_name,
            key,
            value,
            ..
        } => (Some(key), Some(value), source_name),
    };
    let err = ScenarioError::new_err(error.to_string());
    let instance = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail in practice;
    // if it did, the message still names everything.
    let _ = instance.setattr("key", key);
    let _ = instance.setattr("value", value);
    let _ = instance.setattr("source", source);
    err
}

/// A `ScenarioError` for a key whose Python value cannot become a TOML value.
pub fn scenario_value_error(
    py: Python<'_>,
    source: &str,
    key: &str,
    value: String,
    reason: &str,
) -> PyErr {
    scenario_error(
        py,
        &CoreScenarioError::Invalid {
            source_name: source.to_string(),
            key: key.to_string(),
            value,
            reason: reason.to_string(),
        },
    )
}

/// A solver error as a `snake_rs.SimulationError` (a `RuntimeError`), or a
/// `ValueError` for a requested time in the past (a caller's mistake).
pub fn simulation_error(py: Python<'_>, error: &SolverError) -> PyErr {
    let (kind, time) = match *error {
        SolverError::StepSizeTooSmall { time, .. } => ("step_size_too_small", Some(time)),
        SolverError::NonFiniteState { time } => ("non_finite_state", Some(time)),
        SolverError::StepBudgetExhausted { time, .. } => ("step_budget_exhausted", Some(time)),
        SolverError::InvalidOptions(_) => ("invalid_options", None),
        SolverError::TimeInPast { .. }
        | SolverError::OutsideLastStep { .. }
        | SolverError::DimensionMismatch { .. } => return PyValueError::new_err(error.to_string()),
        SolverError::NonFiniteEvent { time, .. } => ("non_finite_state", Some(time)),
        SolverError::Stopped { time } => ("stopped", Some(time)),
        SolverError::Unreachable { .. } => return PyValueError::new_err(error.to_string()),
    };
    let err = SimulationError::new_err(format!("simulation failed: {error}"));
    let instance = err.value(py);
    let _ = instance.setattr("kind", kind);
    let _ = instance.setattr("time", time);
    err
}

/// An I/O error on `path` as the matching `OSError` subclass, naming the path.
pub fn io_error(path: &Path, what: &str, error: &std::io::Error) -> PyErr {
    os_error(error.kind(), format!("{}: {what}: {error}", path.display()))
}

/// An output that could not be opened or put in place (its message names
/// the path already).
pub fn output_error(error: snake_io::output::OutputError) -> PyErr {
    os_error(error.kind(), error.to_string())
}

fn os_error(kind: std::io::ErrorKind, message: String) -> PyErr {
    match kind {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        std::io::ErrorKind::IsADirectory => PyIsADirectoryError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}
