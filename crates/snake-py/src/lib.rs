//! # snake-py: the Python package `snake_rs`
//!
//! A thin pyo3 layer over `snake-core`: the scenario (`Scenario`), the CLI's
//! run collected into numpy arrays (`run` → `Result`, whose `to_csv` writes
//! the CLI's CSV byte for byte through `snake_io::record::CsvWriter`), and
//! the resumable stepper with external joint control (`Simulator`). No
//! physics and no number formatting live here: every number comes from the
//! core.
//!
//! Build with maturin (`pip install ./crates/snake-py` or
//! `maturin develop --release -m crates/snake-py/Cargo.toml`); the type
//! stubs are `python/snake_rs/__init__.pyi`. The compiled module is
//! `snake_rs._native`; `python/snake_rs/__init__.py` re-exports it.

use pyo3::prelude::*;

mod envcore;
mod errors;
mod fit;
mod keywords;
mod optimize;
mod render;
mod run;
mod scenario;
mod simulator;
mod sweep;
mod vecenv;

/// The CSV column names for `links` links, in order: `t, px, py, vx, vy,
/// vt, heading, theta_1..theta_n, dtheta_1..dtheta_n, phi_1..phi_(n-1),
/// phi_ref_1..phi_ref_(n-1), u_1..u_(n-1), x_1..x_n, y_1..y_n`.
#[pyfunction]
fn column_names(links: usize) -> PyResult<Vec<String>> {
    let max = snake_scenario::MAX_LINKS as usize;
    if !(2..=max).contains(&links) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "links must be an integer from 2 to {max}, got {links}"
        )));
    }
    Ok(snake_io::record::column_names(links))
}

/// snake_rs: the planar wheel-less snake robot of Baysal & Altas (2020)
/// simulated by the snake-rs Rust core.
///
/// * `Scenario`: a validated scenario (TOML, the CLI's keys and checks).
/// * `run(scenario_or_path, overrides=None) -> Result`: a whole run as numpy
///   arrays, with metrics, solver statistics and the CLI's CSV.
/// * `Simulator(scenario)`: the resumable stepper, with external joint
///   torques for Python controllers.
/// * `evaluate_many(scenario, keys, X) -> SweepResult`: N points of k
///   numeric keys run in parallel (for optimisers driven from Python);
///   `optimize(path or keywords) -> OptimizationResult`: the CMA-ES
///   optimisation of `snake-cli optimize`.
/// * `EnvStepper`, `VecEnvStepper`: the reinforcement-learning engines of
///   `snake_rs.gym` (one snake; many in parallel).
/// * `ScenarioError` (a ValueError) and `SimulationError` (a RuntimeError).
#[pymodule]
#[pyo3(name = "_native")]
fn snake_rs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<run::PyRunResult>()?;
    m.add_class::<run::PyMetrics>()?;
    m.add_class::<run::PyEarlyEnd>()?;
    m.add_class::<run::PySolverStats>()?;
    m.add_class::<simulator::PySimulator>()?;
    m.add_class::<simulator::PyContact>()?;
    m.add_class::<vecenv::PyEnvStepper>()?;
    m.add_class::<vecenv::PyVecEnvStepper>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(column_names, m)?)?;
    m.add_function(wrap_pyfunction!(render::_render_frame, m)?)?;
    m.add_class::<sweep::PySweep>()?;
    m.add_class::<sweep::PySweepResult>()?;
    m.add_function(wrap_pyfunction!(sweep::run_many, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_run_chunk, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::evaluate_many, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::optimize, m)?)?;
    m.add_class::<optimize::PyOptimizationResult>()?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_class::<fit::PyFitResult>()?;
    // Scenario pickles as its TOML text (snake_rs._pickle rebuilds it).
    py.import("copyreg")?.call_method1(
        "pickle",
        (
            py.get_type::<scenario::PyScenario>(),
            wrap_pyfunction!(sweep::_reduce_scenario, m)?,
        ),
    )?;
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    m.add(
        "__all__",
        [
            "__version__",
            "Contact",
            "EarlyEnd",
            "EnvStepper",
            "FitResult",
            "Metrics",
            "OptimizationResult",
            "Result",
            "Scenario",
            "ScenarioError",
            "SimulationError",
            "Simulator",
            "SolverStats",
            "Sweep",
            "SweepResult",
            "VecEnvStepper",
            "column_names",
            "evaluate_many",
            "fit",
            "optimize",
            "run",
            "run_many",
        ],
    )?;
    Ok(())
}
