//! `snake_rs.run` and its `Result`: the CLI's run (same stepper, same
//! metrics window, same CSV writer), collected in memory.

use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use snake_core::guidance::GuidanceOutput;
use snake_core::{EarlyEnd, Metrics, Observation, RunError, SampleSink, SolverStats};
use snake_io::output::OutputFile;
use snake_io::record::{CsvWriter, GuidanceColumns};
use snake_scenario::run::{run_scenario, RunOptions};

use crate::errors::{
    io_error, output_error, scenario_error, scenario_value_error, simulation_error,
};
use crate::scenario::{resolve, PyScenario};

/// The scalar columns at the start of every row, in CSV order.
const SCALARS: [&str; 7] = ["t", "px", "py", "vx", "vy", "vt", "heading"];

/// The scalar columns after the groups, in CSV order.
const TRAILING: [&str; 1] = ["power"];

use snake_io::record::TableRow;
use snake_io::record::COLUMN_GROUPS as GROUPS;
use snake_scenario::FromScenario;

fn group_len(per_link: bool, links: usize) -> usize {
    if per_link {
        links
    } else {
        links - 1
    }
}

/// The name of the group of contact columns (`contact_fn_1 … contact_fn_n`,
/// Σ f_n on each link, N), present when the scenario has obstacles or walls.
const CONTACT_GROUP: &str = "contact_fn";

/// The name of the group of joint-stop columns (`stop_torque_1 …
/// stop_torque_(n-1)`, the stops' torques τ_s, N·m), present when the
/// scenario has `[joints]` stops.
const STOP_GROUP: &str = "stop_torque";

/// Whether a scenario's table ends with the stop-torque columns.
fn has_stops(scenario: &snake_scenario::Scenario) -> bool {
    scenario.joints.max_angle_deg.is_some()
}

/// The columns of a result of `scenario`: the CSV's that `snake-cli run`
/// writes (`snake_study::trajectory_columns`: the guidance columns, then
/// `contact_fn_*` with obstacles or walls, then `stop_torque_*` with joint
/// stops).
pub(crate) fn result_columns(scenario: &snake_scenario::Scenario) -> Vec<String> {
    snake_study::trajectory_columns(scenario, None)
        .expect("the whole table is always a valid selection")
        .names()
        .to_vec()
}

/// The inverse of `Observation::append_row` (and of the contact columns
/// after it, if the row has them): refills `obs` from one row.
fn fill_observation(row: &[f64], guidance: GuidanceColumns, stops: bool, obs: &mut Observation) {
    obs.joint_stops = stops;
    let (scalars, mut rest) = row.split_at(SCALARS.len());
    obs.t = scalars[0];
    obs.px = scalars[1];
    obs.py = scalars[2];
    obs.vx = scalars[3];
    obs.vy = scalars[4];
    obs.forward_velocity = scalars[5];
    obs.heading = scalars[6];
    for group in [
        &mut obs.theta,
        &mut obs.theta_rate,
        &mut obs.phi,
        &mut obs.phi_ref,
        &mut obs.torques,
        &mut obs.x,
        &mut obs.y,
    ] {
        let (head, tail) = rest.split_at(group.len());
        group.copy_from_slice(head);
        rest = tail;
    }
    // The scalars after the groups, in CSV order.
    let (trailing, rest) = rest.split_at(TRAILING.len());
    obs.power = trailing[0];
    // Not a column: Σ |u_i φ̇_i| from the row's torques and link rates
    // (φ̇_i = θ̇_i − θ̇_(i+1)), as the model computes it.
    obs.absolute_power = obs
        .torques
        .iter()
        .zip(obs.theta_rate.windows(2))
        .map(|(u, w)| (u * (w[0] - w[1])).abs())
        .sum();
    // The guidance columns, when the run had guidance.
    obs.guidance_path = matches!(
        guidance,
        GuidanceColumns::Path | GuidanceColumns::IntegralPath
    );
    obs.integral_state = (guidance == GuidanceColumns::IntegralPath).then(|| rest[4]);
    let (rest, contact) = rest.split_at(guidance.names().len());
    obs.guidance = match guidance {
        GuidanceColumns::None => None,
        GuidanceColumns::Heading | GuidanceColumns::Path | GuidanceColumns::IntegralPath => {
            Some(GuidanceOutput {
                offset: rest[0],
                heading_ref: rest[1],
                cross_track_error: rest.get(2).copied().unwrap_or(0.0),
                segment: rest.get(3).map_or(0, |&k| k as usize),
            })
        }
    };
    // The contact columns, when the scenario has obstacles or walls, then
    // the stop torques, when it has joint stops.
    let (contact, stops) = contact.split_at(
        contact.len()
            - if obs.joint_stops {
                obs.stop_torques.len()
            } else {
                0
            },
    );
    obs.contact_normal.clear();
    obs.contact_normal.extend_from_slice(contact);
    if obs.joint_stops {
        obs.stop_torques.copy_from_slice(stops);
    }
}

/// How often a long run looks for Ctrl-C (it re-attaches to the interpreter
/// to do so).
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// Collects samples into a row-major table; every so often re-attaches to
/// Python to let Ctrl-C (KeyboardInterrupt) stop the run.
pub(crate) struct TableSink {
    pub(crate) data: Vec<f64>,
    /// Whether each row also gets the contact columns (Σ f_n per link).
    contacts: bool,
    /// Whether each row also gets the stop-torque columns (joint stops).
    stops: bool,
    last_check: Instant,
}

impl SampleSink for TableSink {
    type Error = PyErr;

    fn sample(&mut self, observation: &Observation) -> Result<(), PyErr> {
        observation.append_row(&mut self.data);
        if self.contacts {
            self.data.extend_from_slice(&observation.contact_normal);
        }
        if self.stops {
            self.data.extend_from_slice(&observation.stop_torques);
        }
        Ok(())
    }

    /// Looks at the clock after every step (a few tens of nanoseconds, next
    /// to a step's microseconds at least), so that slow steps (the stiff
    /// method on a long snake) do not delay Ctrl-C by a batch of them.
    fn step_done(&mut self, _t: f64) -> Result<(), PyErr> {
        if self.last_check.elapsed() >= SIGNAL_CHECK_INTERVAL {
            self.last_check = Instant::now();
            Python::attach(|py| py.check_signals())?;
        }
        Ok(())
    }
}

/// Runs a validated scenario the way `snake-cli run` does. Returns the
/// table, the report and the final state.
fn simulate(
    scenario: &snake_scenario::ValidScenario,
) -> Result<(Vec<f64>, snake_core::RunReport, GuidanceColumns), RunError<PyErr>> {
    let times = scenario.output_times();
    let mut sink = table_sink(times.len(), scenario);
    let done = run_scenario(scenario, &RunOptions::default(), &mut sink)?;
    let guidance = GuidanceColumns::of(done.simulation.model());
    Ok((sink.data, done.report, guidance))
}

/// A table collector for `rows` expected samples of `scenario` (with the
/// contact columns when it has obstacles or walls).
pub(crate) fn table_sink(rows: u64, scenario: &snake_scenario::Scenario) -> TableSink {
    let columns = result_columns(scenario).len();
    TableSink {
        data: Vec::with_capacity((rows as usize).saturating_mul(columns).min(1 << 27)),
        contacts: scenario.has_contacts(),
        stops: has_stops(scenario),
        last_check: Instant::now(),
    }
}

/// A core run error as the Python exception a user expects.
pub(crate) fn run_error(py: Python<'_>, e: RunError<PyErr>) -> PyErr {
    match e {
        RunError::Solver(e) => simulation_error(py, &e),
        RunError::Sink(e) => e,
        RunError::Window(e) => match e {
            snake_core::MetricsWindowError::TooManyPeriods { requested, fit, .. } => {
                scenario_value_error(
                    py,
                    "run",
                    "metrics.periods",
                    requested.to_string(),
                    &format!("only {fit} whole gait period(s) fit in the run"),
                )
            }
            other => pyo3::exceptions::PyValueError::new_err(other.to_string()),
        },
        RunError::Cancelled { .. } => pyo3::exceptions::PyKeyboardInterrupt::new_err("cancelled"),
    }
}

impl PyRunResult {
    /// The result of a finished run: its table (row-major, the CSV's
    /// columns) and report, which must carry metrics.
    pub(crate) fn from_table(
        scenario: PyScenario,
        data: Vec<f64>,
        report: snake_core::RunReport,
        guidance: GuidanceColumns,
    ) -> PyResult<PyRunResult> {
        let links = scenario.inner.robot.links as usize;
        let columns = result_columns(&scenario.inner);
        let rows = data.len() / columns.len();
        debug_assert_eq!(rows as u64, report.samples);
        let metrics = report.metrics.as_ref().map(PyMetrics::from);
        Ok(PyRunResult {
            scenario,
            links,
            guidance,
            columns,
            rows,
            data,
            metrics,
            stopped_at: report.stopped_at,
            stats: PySolverStats::from(report.stats),
        })
    }
}

/// Simulates a scenario from rest and returns the whole trajectory.
///
/// `scenario_or_path` is a `Scenario` or the path of a scenario file (str or
/// os.PathLike); `overrides` (optional) are applied first, as in
/// `Scenario.with_overrides` (a mapping {"section.key": value} or a sequence
/// of "section.key=value" strings, like the CLI's `--set`).
///
/// The run is exactly `snake-cli run`'s: the same stepper, output times,
/// metrics window and numbers, so `run(path).to_csv(out)` writes the CLI's
/// CSV byte for byte. The interpreter lock is released while it runs;
/// Ctrl-C interrupts it (KeyboardInterrupt).
///
/// `torque_fn` (optional, with `controller.kind = "external"`): a callable
/// `f(t, state) -> torques` evaluated at every right-hand-side evaluation
/// (see `Simulator`); the samples' torques and the energy metrics are its
/// torques. The interpreter lock is then held while the run goes on.
///
/// A setting that does nothing (e.g. `gait.offset_deg` with
/// `gait.applied_to = "links"`) gives a UserWarning.
///
/// Raises ScenarioError (a ValueError naming the key) for a bad scenario
/// or a trajectory too large to hold (more than 10,000,000 samples or
/// 200,000,000 values; the message names the `simulation.output_interval`
/// that fits), OSError if the file cannot be read, and SimulationError (a RuntimeError,
/// with the simulated `time` reached) if the integrator fails.
#[pyfunction]
#[pyo3(signature = (scenario_or_path, overrides = None, torque_fn = None))]
pub fn run(
    py: Python<'_>,
    scenario_or_path: &Bound<'_, PyAny>,
    overrides: Option<&Bound<'_, PyAny>>,
    torque_fn: Option<Bound<'_, PyAny>>,
) -> PyResult<PyRunResult> {
    let scenario = resolve(py, scenario_or_path, overrides)?;
    crate::scenario::warn_settings(py, &scenario.inner)?;
    // The arrays hold every sample: their size is limited.
    scenario
        .inner
        .check_output_size(&scenario.source)
        .map_err(|e| crate::errors::scenario_error(py, &e))?;
    let core = scenario.inner.clone();
    let (data, report, guidance) = match torque_fn.filter(|f| !f.is_none()) {
        None => {
            let valid = core.to_valid("run").map_err(|e| scenario_error(py, &e))?;
            py.detach(move || simulate(&valid))
                .map_err(|e| run_error(py, e))?
        }
        Some(f) => {
            let valid = core.to_valid("run").map_err(|e| scenario_error(py, &e))?;
            let mut sim = snake_core::Simulation::from_scenario(&valid)
                .map_err(|e| simulation_error(py, &e))?;
            let f = crate::simulator::check_torque_fn(&sim, Some(f))?
                .map(|f| f.into_bound(py))
                .ok_or_else(|| PyValueError::new_err("torque_fn is None"))?;
            let window = snake_scenario::run::metrics_window(&core, 0.0, None)
                .map_err(|e| run_error(py, e.into()))?;
            let times = core.output_times();
            let mut sink = table_sink(times.len(), &core);
            let mut law = crate::simulator::PyTorqueLaw::new(py, &f, sim.model().links() - 1);
            let result = sim.run_with(&times, Some(window), &mut sink, None, &mut law);
            let report = match (law.take_error(), result) {
                (Some(e), _) => return Err(e),
                (None, r) => r.map_err(|e| run_error(py, e))?,
            };
            (sink.data, report, GuidanceColumns::of(sim.model()))
        }
    };
    PyRunResult::from_table(scenario, data, report, guidance)
}

/// The trajectory and summary of one run (`snake_rs.run`).
///
/// Indexing by a CSV column name gives that column as a 1-D numpy array
/// (`result["px"]`, `result["theta_1"]`); indexing by a group name
/// (`theta`, `dtheta`, `phi`, `phi_ref`, `u`, `x`, `y`, `contact_fn`
/// with obstacles or walls, `stop_torque` with joint stops) gives a
/// (samples × n) or (samples × (n − 1)) array. Every array is a fresh
/// copy. With obstacles or walls the table ends with `contact_fn_1 …
/// contact_fn_n`: the sum of the normal contact forces f_n on each link
/// (N); with `[joints]` stops, then with `stop_torque_1 …
/// stop_torque_(n-1)` (the stops' torques, N·m): the columns of
/// `snake-cli run`'s CSV.
/// `metrics` and `stats` hold the summary metrics and the solver's work;
/// `to_csv` writes the CLI's exact CSV.
#[pyclass(name = "Result", module = "snake_rs", frozen)]
pub struct PyRunResult {
    scenario: PyScenario,
    links: usize,
    /// The guidance columns after `power`, if the run had guidance.
    guidance: GuidanceColumns,
    columns: Vec<String>,
    rows: usize,
    /// Row-major, `rows × columns.len()`.
    data: Vec<f64>,
    /// None when the run ended (at an event) before its metrics window.
    metrics: Option<PyMetrics>,
    /// When an event ended the run early (s).
    stopped_at: Option<f64>,
    stats: PySolverStats,
}

impl PyRunResult {
    fn width(&self) -> usize {
        self.columns.len()
    }

    /// Copies columns `start..start + count` into a (rows × count) array.
    fn block(&self, start: usize, count: usize) -> Array2<f64> {
        let width = self.width();
        Array2::from_shape_fn((self.rows, count), |(r, c)| {
            self.data[r * width + start + c]
        })
    }

    /// Where a group starts and how many columns it has.
    fn group(&self, name: &str) -> Option<(usize, usize)> {
        let mut start = SCALARS.len();
        for (group, per_link) in GROUPS {
            let len = group_len(per_link, self.links);
            if group == name {
                return Some((start, len));
            }
            start += len;
        }
        // The trailing groups: `contact_fn` (n) then `stop_torque` (n − 1),
        // each present or not.
        let stops = if has_stops(&self.scenario.inner) {
            self.links - 1
        } else {
            0
        };
        let contacts = if self.scenario.inner.has_contacts() {
            self.links
        } else {
            0
        };
        if name == CONTACT_GROUP && contacts > 0 {
            return Some((self.width() - stops - contacts, contacts));
        }
        if name == STOP_GROUP && stops > 0 {
            return Some((self.width() - stops, stops));
        }
        None
    }

    /// The group names, then `contact_fn` when the table has contact
    /// columns and `stop_torque` when it has joint-stop columns.
    fn group_names(&self) -> Vec<String> {
        let mut names: Vec<String> = GROUPS.iter().map(|(g, _)| g.to_string()).collect();
        if self.scenario.inner.has_contacts() {
            names.push(CONTACT_GROUP.to_string());
        }
        if has_stops(&self.scenario.inner) {
            names.push(STOP_GROUP.to_string());
        }
        names
    }

    fn write_csv<W: Write>(&self, out: W) -> std::io::Result<W> {
        let columns = snake_study::trajectory_columns(&self.scenario.inner, None)
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let mut writer = CsvWriter::with_columns(out, &columns)?;
        let mut obs = Observation::new(self.links);
        let stops = has_stops(&self.scenario.inner);
        for row in self.data.chunks_exact(self.width()) {
            fill_observation(row, self.guidance, stops, &mut obs);
            writer.write(&obs)?;
        }
        writer.finish()
    }
}

#[pymethods]
impl PyRunResult {
    /// A column (1-D array) or a group of columns (2-D array, samples × n or
    /// samples × (n − 1)) as a new numpy array. Raises KeyError for an
    /// unknown name.
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        if let Some(index) = self.columns.iter().position(|c| c == key) {
            let width = self.width();
            let column: Vec<f64> = (0..self.rows)
                .map(|r| self.data[r * width + index])
                .collect();
            return Ok(column.into_pyarray(py).into_any());
        }
        if let Some((start, count)) = self.group(key) {
            return Ok(self.block(start, count).into_pyarray(py).into_any());
        }
        Err(PyKeyError::new_err(format!(
            "no column or group {key:?}; columns: {}; groups: {}",
            self.columns.join(", "),
            self.group_names().join(", ")
        )))
    }

    /// Whether `key` is a column or group name.
    fn __contains__(&self, key: &str) -> bool {
        self.columns.iter().any(|c| c == key) || self.group(key).is_some()
    }

    /// Number of samples (CSV rows, without the header).
    fn __len__(&self) -> usize {
        self.rows
    }

    /// The CSV column names, in order (`t, px, py, vx, vy, vt, heading,
    /// theta_1..theta_n, dtheta_1..dtheta_n, phi_1.., phi_ref_1.., u_1..,
    /// x_1..x_n, y_1..y_n, power`, the guidance columns if the run had
    /// guidance, `contact_fn_1..contact_fn_n` (Σ f_n on each link, N) if
    /// the scenario has obstacles or walls, and
    /// `stop_torque_1..stop_torque_(n-1)` (N·m) if it has joint stops, as
    /// `snake-cli run` writes them).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.clone()
    }

    /// The column names followed by the group names; every one is a valid
    /// index.
    fn keys(&self) -> Vec<String> {
        let mut keys = self.columns.clone();
        keys.extend(self.group_names());
        keys
    }

    /// The whole table as a new (samples × columns) array, columns in CSV
    /// order.
    fn to_numpy<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        Array2::from_shape_vec((self.rows, self.width()), self.data.clone())
            .expect("the table is rows × columns")
            .into_pyarray(py)
    }

    /// Every column as a dict {name: 1-D array}, in CSV order.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for name in &self.columns {
            dict.set_item(name, self.__getitem__(py, name)?)?;
        }
        Ok(dict)
    }

    /// Writes the trajectory as CSV in exactly the CLI's format (the same
    /// writer: header row, shortest round-trip numbers). With `path` None,
    /// returns the CSV text instead.
    #[pyo3(signature = (path = None))]
    fn to_csv(&self, py: Python<'_>, path: Option<PathBuf>) -> PyResult<Option<String>> {
        match path {
            None => {
                let bytes = py
                    .detach(|| self.write_csv(Vec::new()))
                    .map_err(|e| PyValueError::new_err(format!("writing CSV: {e}")))?;
                Ok(Some(String::from_utf8(bytes).expect("CSV is ASCII")))
            }
            Some(path) => {
                let committed = py.detach(|| {
                    // As the CLI: a temporary file beside `path`, moved into
                    // place when complete (an existing file is replaced
                    // atomically, or kept as it was on failure); an existing
                    // device or FIFO such as /dev/null is written in place.
                    let (output, file) = OutputFile::create(&path).map_err(output_error)?;
                    let out = BufWriter::with_capacity(1 << 16, file);
                    self.write_csv(out)
                        .and_then(|w| w.into_inner().map_err(|e| e.into_error()))
                        .map_err(|e| io_error(&path, "writing CSV", &e))?;
                    output.commit().map_err(output_error)
                })?;
                if let Some(warning) = committed.warning {
                    PyErr::warn(
                        py,
                        &py.get_type::<pyo3::exceptions::PyUserWarning>(),
                        &std::ffi::CString::new(warning).unwrap_or_default(),
                        1,
                    )?;
                }
                Ok(None)
            }
        }
    }

    /// The scenario that was run (overrides applied).
    #[getter]
    fn scenario(&self) -> PyScenario {
        self.scenario.clone()
    }

    /// Number of links n.
    #[getter]
    fn links(&self) -> usize {
        self.links
    }

    /// Summary metrics over the CLI's window (the whole gait periods in the
    /// last third of the run; over the part of it covered when an event
    /// ended the run early). A run has them unless an event
    /// (`guidance.stop_at_end`) ended it before its metrics window began;
    /// then reading `metrics` raises AttributeError saying so (check
    /// `has_metrics` first, or use `getattr(result, "metrics", None)`).
    #[getter]
    fn metrics(&self) -> PyResult<PyMetrics> {
        self.metrics.clone().ok_or_else(|| {
            pyo3::exceptions::PyAttributeError::new_err(format!(
                "this run has no metrics: an event ended it at t = {} s, before its metrics \
                 window began (the window is placed at the end of simulation.duration; a \
                 duration closer to the stop puts it inside the run). Check \
                 result.has_metrics first, or use getattr(result, \"metrics\", None)",
                self.stopped_at.map_or("?".to_string(), |t| t.to_string())
            ))
        })
    }

    /// Whether the run has metrics (False only when an event ended it
    /// before its metrics window began).
    #[getter]
    fn has_metrics(&self) -> bool {
        self.metrics.is_some()
    }

    /// The time (s) at which an event ended the run early
    /// (`guidance.stop_at_end`), or None when it ran to the end.
    #[getter]
    fn stopped_at(&self) -> Option<f64> {
        self.stopped_at
    }

    /// The integrator's work over the run.
    #[getter]
    fn stats(&self) -> PySolverStats {
        self.stats.clone()
    }

    /// Two results are equal when they hold the same run: scenario, table
    /// (every value), metrics, solver statistics and stop time.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        let Ok(other) = other.cast::<PyRunResult>() else {
            return false;
        };
        let o = other.get();
        self.scenario.inner == o.scenario.inner
            && self.guidance == o.guidance
            && self.rows == o.rows
            && self.data == o.data
            && self.metrics == o.metrics
            && self.stopped_at == o.stopped_at
            && self.stats == o.stats
    }

    /// A Result pickles as what it holds: its scenario, its table (the
    /// exact float64 values), metrics, solver statistics and stop time,
    /// whatever produced it (`run`, `Simulator.record`, a `torque_fn`,
    /// held torques). Unpickling checks the table's shape against the
    /// scenario.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("snake_rs._pickle")?.getattr("run_result")?;
        let bytes: Vec<u8> = self.data.iter().flat_map(|v| v.to_le_bytes()).collect();
        let metrics = match &self.metrics {
            Some(m) => Py::new(py, m.clone())?.into_any(),
            None => py.None(),
        };
        let state = (
            self.scenario.clone(),
            self.rows,
            PyBytes::new(py, &bytes),
            metrics,
            self.stopped_at,
            self.stats.clone(),
        );
        (rebuild, state).into_pyobject(py)
    }

    /// Rebuilds a result from `__reduce__`'s state (pickling).
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn _from_state(
        scenario: PyRef<'_, PyScenario>,
        rows: usize,
        data: &[u8],
        metrics: Option<PyRef<'_, PyMetrics>>,
        stopped_at: Option<f64>,
        stats: PyRef<'_, PySolverStats>,
    ) -> PyResult<PyRunResult> {
        let bad = |what: String| {
            PyValueError::new_err(format!("cannot unpickle a snake_rs.Result: {what}"))
        };
        // The guidance columns are the scenario's.
        let guidance = scenario.inner.guidance_columns();
        let links = scenario.inner.robot.links as usize;
        let columns = result_columns(&scenario.inner);
        let expected = rows
            .checked_mul(columns.len())
            .and_then(|v| v.checked_mul(8))
            .ok_or_else(|| bad(format!("{rows} rows is too many")))?;
        if data.len() != expected {
            return Err(bad(format!(
                "{} bytes of table for {rows} rows of {} columns",
                data.len(),
                columns.len()
            )));
        }
        let data: Vec<f64> = data
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect();
        if data.iter().any(|v| !v.is_finite()) {
            return Err(bad("a table value is not finite".into()));
        }
        if stopped_at.is_some_and(|t| !t.is_finite()) {
            return Err(bad("stopped_at is not finite".into()));
        }
        Ok(PyRunResult {
            scenario: scenario.clone(),
            links,
            guidance,
            columns,
            rows,
            data,
            metrics: metrics.map(|m| m.clone()),
            stopped_at,
            stats: stats.clone(),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "<snake_rs.Result: {} samples × {} columns, {} links, t = 0..{} s, mean forward velocity {:.6} m/s>",
            self.rows,
            self.width(),
            self.links,
            self.stopped_at.unwrap_or(self.scenario.inner.simulation.duration),
            self.metrics
                .as_ref()
                .map_or(f64::NAN, |m| m.mean_forward_velocity)
        )
    }
}

/// Steady-state metrics of a run, as `snake-cli run` reports them: averages
/// over a window of whole gait periods at the end of the run (by default the
/// periods that fit in its last third), integrated from the solver's
/// continuous extension.
#[pyclass(name = "Metrics", module = "snake_rs", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyMetrics {
    /// Start of the averaging window t_a (s).
    #[pyo3(get)]
    window_start: f64,
    /// End of the averaging window t_b (s).
    #[pyo3(get)]
    window_end: f64,
    /// Whole gait periods in the window (0 if the window is not made of
    /// periods).
    #[pyo3(get)]
    window_periods: u32,
    /// Mean forward velocity over the window (m/s).
    #[pyo3(get)]
    mean_forward_velocity: f64,
    /// Straight-line distance of the CM from start to end (m).
    #[pyo3(get)]
    distance: f64,
    /// CM displacement along x from start to end (m).
    #[pyo3(get)]
    displacement_x: f64,
    /// Heading (mean link angle) at the end (rad).
    #[pyo3(get)]
    final_heading: f64,
    /// Largest |py| at any step end (m).
    #[pyo3(get)]
    max_abs_py: f64,
    /// Mean net mechanical power of the joints, (1/(t_b − t_a)) ∫ Σ u_i φ̇_i dt (W).
    #[pyo3(get)]
    mean_power: f64,
    /// Mean absolute joint power, (1/(t_b − t_a)) ∫ Σ |u_i φ̇_i| dt (W).
    #[pyo3(get)]
    mean_absolute_power: f64,
    /// Energy ∫ Σ |u_i φ̇_i| dt over the window (J).
    #[pyo3(get)]
    energy: f64,
    /// Cost of transport energy / (n m g · CM travel over the window)
    /// (dimensionless); None when the CM did not move over the window.
    #[pyo3(get)]
    cost_of_transport: Option<f64>,
    /// RMS joint torque over the window and the joints (N·m).
    #[pyo3(get)]
    rms_torque: f64,
    /// Largest |u_i| over the window (N·m).
    #[pyo3(get)]
    peak_torque: f64,
    /// RMS cross-track error over the window (m), path following only.
    #[pyo3(get)]
    cross_track_error_rms: Option<f64>,
    /// Cross-track error at the end of the run (m), path following only.
    #[pyo3(get)]
    cross_track_error_final: Option<f64>,
    /// Largest |u_i| over the whole run, start-up included (N·m).
    #[pyo3(get)]
    peak_torque_run: f64,
    /// Largest |u_i φ̇_i| over the whole run (W).
    #[pyo3(get)]
    peak_power_run: f64,
    /// Largest |φ_i| over the whole run (rad).
    #[pyo3(get)]
    max_joint_angle_run: f64,
    /// Time of the run during which a torque limit changed a torque (s).
    #[pyo3(get)]
    time_at_torque_limit: f64,
    /// What the joint stops took over the window (J); 0 without stops.
    #[pyo3(get)]
    stop_loss: f64,
    /// ∫ Σ f_n dt over the window (N·s), with obstacles or walls; None
    /// without a world.
    #[pyo3(get)]
    contact_impulse: Option<f64>,
    /// Fraction of the window with at least one contact; None without a
    /// world.
    #[pyo3(get)]
    contact_time_fraction: Option<f64>,
    /// Largest penetration over the whole run (m); None without a world.
    #[pyo3(get)]
    max_penetration: Option<f64>,
    /// Work against gravity over the window (J): the rise in potential
    /// energy on a slope; None without a world.
    #[pyo3(get)]
    work_against_gravity: Option<f64>,
    rms_tracking: Vec<f64>,
    /// Set when the run ended (at an event) before its scheduled window.
    early_end: Option<EarlyEnd>,
}

impl PyMetrics {
    /// The window the metrics were averaged over.
    fn window(&self) -> snake_core::MetricsWindow {
        snake_core::MetricsWindow {
            start: self.window_start,
            end: self.window_end,
            periods: self.window_periods,
        }
    }
}

/// How the metrics of a run that ended early (at an event such as the end
/// of a course with `guidance.stop_at_end`) were averaged: the window the
/// run was scheduled to average over (`scheduled_start`,
/// `scheduled_end`, s, and its `scheduled_periods`), the time it ended
/// (`ended_at`, s), and the rule's outcome. The rule (the same in every
/// front end): the metrics window becomes the last K' = min(K, whole
/// periods passed) whole gait periods of the grid t_E − jT before the end
/// (`Metrics.window_periods` = K'); if no whole period fits, the whole run
/// (`window_periods` = 0, `shorter_than_one_period` True).
#[pyclass(name = "EarlyEnd", module = "snake_rs", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyEarlyEnd {
    inner: EarlyEnd,
    /// The window actually used (the Metrics' own).
    window: snake_core::MetricsWindow,
}

#[pymethods]
impl PyEarlyEnd {
    /// Start of the scheduled metrics window (s).
    #[getter]
    fn scheduled_start(&self) -> f64 {
        self.inner.scheduled.start
    }

    /// End of the scheduled metrics window (s): after `ended_at`.
    #[getter]
    fn scheduled_end(&self) -> f64 {
        self.inner.scheduled.end
    }

    /// Whole gait periods of the scheduled window.
    #[getter]
    fn scheduled_periods(&self) -> u32 {
        self.inner.scheduled.periods
    }

    /// The time the run ended (s).
    #[getter]
    fn ended_at(&self) -> f64 {
        self.inner.ended_at
    }

    /// Whether no whole gait period fitted before the end, so that the
    /// metrics are averaged over the whole run (`window_periods` = 0).
    #[getter]
    fn shorter_than_one_period(&self) -> bool {
        self.inner.shorter_than_one_period(&self.window)
    }

    /// The rule's outcome in words, as the CLI's summary prints it.
    #[getter]
    fn description(&self) -> String {
        self.inner.describe(&self.window)
    }

    /// The scheduled window and the end time as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        dict.set_item("scheduled_start", self.inner.scheduled.start)?;
        dict.set_item("scheduled_end", self.inner.scheduled.end)?;
        dict.set_item("scheduled_periods", self.inner.scheduled.periods)?;
        dict.set_item("ended_at", self.inner.ended_at)?;
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "EarlyEnd(scheduled=({}, {}), scheduled_periods={}, ended_at={})",
            self.inner.scheduled.start,
            self.inner.scheduled.end,
            self.inner.scheduled.periods,
            self.inner.ended_at
        )
    }
}

impl From<&Metrics> for PyMetrics {
    fn from(m: &Metrics) -> Self {
        PyMetrics {
            window_start: m.window.start,
            window_end: m.window.end,
            window_periods: m.window.periods,
            mean_forward_velocity: m.mean_forward_velocity,
            distance: m.distance,
            displacement_x: m.displacement_x,
            final_heading: m.final_heading,
            max_abs_py: m.max_abs_py,
            mean_power: m.mean_power,
            mean_absolute_power: m.mean_absolute_power,
            energy: m.energy,
            cost_of_transport: m.cost_of_transport,
            rms_torque: m.rms_torque,
            peak_torque: m.peak_torque,
            cross_track_error_rms: m.cross_track_error_rms,
            cross_track_error_final: m.cross_track_error_final,
            peak_torque_run: m.peak_torque_run,
            peak_power_run: m.peak_power_run,
            max_joint_angle_run: m.max_joint_angle_run,
            time_at_torque_limit: m.time_at_torque_limit,
            stop_loss: m.stop_loss,
            contact_impulse: m.world.map(|w| w.contact_impulse),
            contact_time_fraction: m.world.map(|w| w.contact_time_fraction),
            max_penetration: m.world.map(|w| w.max_penetration),
            work_against_gravity: m.world.map(|w| w.work_against_gravity),
            rms_tracking: m.rms_tracking_error.clone(),
            early_end: m.early_end,
        }
    }
}

#[pymethods]
impl PyMetrics {
    /// RMS joint tracking error per joint over the window (rad), n − 1
    /// values, as a new array.
    #[getter]
    fn rms_tracking_error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.rms_tracking)
    }

    /// Set (an `EarlyEnd`) when the run ended at an event
    /// (`guidance.stop_at_end`) before the end of its scheduled metrics
    /// window: the metrics are then averaged over the last whole gait
    /// periods before the end (see `EarlyEnd`); None when the run reached
    /// the end of its window.
    #[getter]
    fn early_end(&self) -> Option<PyEarlyEnd> {
        self.early_end.map(|e| PyEarlyEnd {
            inner: e,
            window: self.window(),
        })
    }

    /// The metrics as a dict (rms_tracking_error as a list; early_end None
    /// or a dict {scheduled_start, scheduled_end, scheduled_periods,
    /// ended_at}).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        dict.set_item("window_start", self.window_start)?;
        dict.set_item("window_end", self.window_end)?;
        dict.set_item("window_periods", self.window_periods)?;
        dict.set_item("mean_forward_velocity", self.mean_forward_velocity)?;
        dict.set_item("rms_tracking_error", self.rms_tracking.clone())?;
        dict.set_item("distance", self.distance)?;
        dict.set_item("displacement_x", self.displacement_x)?;
        dict.set_item("final_heading", self.final_heading)?;
        dict.set_item("max_abs_py", self.max_abs_py)?;
        dict.set_item("mean_power", self.mean_power)?;
        dict.set_item("mean_absolute_power", self.mean_absolute_power)?;
        dict.set_item("energy", self.energy)?;
        dict.set_item("cost_of_transport", self.cost_of_transport)?;
        dict.set_item("rms_torque", self.rms_torque)?;
        dict.set_item("peak_torque", self.peak_torque)?;
        dict.set_item("cross_track_error_rms", self.cross_track_error_rms)?;
        dict.set_item("cross_track_error_final", self.cross_track_error_final)?;
        dict.set_item("peak_torque_run", self.peak_torque_run)?;
        dict.set_item("peak_power_run", self.peak_power_run)?;
        dict.set_item("max_joint_angle_run", self.max_joint_angle_run)?;
        dict.set_item("time_at_torque_limit", self.time_at_torque_limit)?;
        dict.set_item("stop_loss", self.stop_loss)?;
        dict.set_item("contact_impulse", self.contact_impulse)?;
        dict.set_item("contact_time_fraction", self.contact_time_fraction)?;
        dict.set_item("max_penetration", self.max_penetration)?;
        dict.set_item("work_against_gravity", self.work_against_gravity)?;
        match self.early_end() {
            Some(e) => dict.set_item("early_end", e.to_dict(py)?)?,
            None => dict.set_item("early_end", py.None())?,
        }
        Ok(dict)
    }

    /// Metrics pickle as their values (`to_dict`).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("snake_rs._pickle")?.getattr("metrics")?;
        (rebuild, (self.to_dict(py)?,)).into_pyobject(py)
    }

    /// Metrics from `to_dict`'s dict, every key present and no other
    /// (pickling).
    #[staticmethod]
    fn _from_dict(d: &Bound<'_, PyDict>) -> PyResult<PyMetrics> {
        let values = DictReader::new("Metrics", d, &METRICS_KEYS)?;
        let rms_tracking: Vec<f64> = values.get("rms_tracking_error")?;
        if rms_tracking.iter().any(|v| !v.is_finite()) {
            return Err(values.bad("rms_tracking_error"));
        }
        Ok(PyMetrics {
            window_start: values.finite("window_start")?,
            window_end: values.finite("window_end")?,
            window_periods: values.get("window_periods")?,
            mean_forward_velocity: values.finite("mean_forward_velocity")?,
            distance: values.finite("distance")?,
            displacement_x: values.finite("displacement_x")?,
            final_heading: values.finite("final_heading")?,
            max_abs_py: values.finite("max_abs_py")?,
            mean_power: values.finite("mean_power")?,
            mean_absolute_power: values.finite("mean_absolute_power")?,
            energy: values.finite("energy")?,
            cost_of_transport: values.finite_or_none("cost_of_transport")?,
            rms_torque: values.finite("rms_torque")?,
            peak_torque: values.finite("peak_torque")?,
            cross_track_error_rms: values.finite_or_none("cross_track_error_rms")?,
            cross_track_error_final: values.finite_or_none("cross_track_error_final")?,
            peak_torque_run: values.finite("peak_torque_run")?,
            peak_power_run: values.finite("peak_power_run")?,
            max_joint_angle_run: values.finite("max_joint_angle_run")?,
            time_at_torque_limit: values.finite("time_at_torque_limit")?,
            stop_loss: values.finite("stop_loss")?,
            contact_impulse: values.finite_or_none("contact_impulse")?,
            contact_time_fraction: values.finite_or_none("contact_time_fraction")?,
            max_penetration: values.finite_or_none("max_penetration")?,
            work_against_gravity: values.finite_or_none("work_against_gravity")?,
            rms_tracking,
            early_end: early_end_from_dict(&values)?,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Metrics(window=({}, {}), periods={}, mean_forward_velocity={}, distance={}, displacement_x={}, final_heading={}, max_abs_py={}, rms_tracking_error={:?})",
            self.window_start,
            self.window_end,
            self.window_periods,
            self.mean_forward_velocity,
            self.distance,
            self.displacement_x,
            self.final_heading,
            self.max_abs_py,
            self.rms_tracking
        )
    }
}

/// Counters of the integrator's work.
#[pyclass(name = "SolverStats", module = "snake_rs", frozen, get_all, eq)]
#[derive(Clone, PartialEq)]
pub struct PySolverStats {
    /// Steps whose error estimate passed the tolerance test.
    accepted_steps: u64,
    /// Steps rejected and retried with a smaller step.
    rejected_steps: u64,
    /// Evaluations of the right-hand side.
    rhs_evaluations: u64,
    /// Jacobian evaluations (the stiff method).
    jacobian_evaluations: u64,
    /// LU factorisations (the stiff method).
    lu_decompositions: u64,
    /// Events located and handled (e.g. path segment switches).
    events: u64,
    /// Switches between methods under `solver.method = "auto"`.
    method_switches: u64,
    /// Simulated time spent on the stiff method (s).
    stiff_time: f64,
}

impl From<SolverStats> for PySolverStats {
    fn from(s: SolverStats) -> Self {
        PySolverStats {
            accepted_steps: s.accepted_steps,
            rejected_steps: s.rejected_steps,
            rhs_evaluations: s.rhs_evaluations,
            jacobian_evaluations: s.jacobian_evaluations,
            lu_decompositions: s.lu_decompositions,
            events: s.events,
            method_switches: s.method_switches,
            stiff_time: s.stiff_time,
        }
    }
}

#[pymethods]
impl PySolverStats {
    /// The counters as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        dict.set_item("accepted_steps", self.accepted_steps)?;
        dict.set_item("rejected_steps", self.rejected_steps)?;
        dict.set_item("rhs_evaluations", self.rhs_evaluations)?;
        dict.set_item("jacobian_evaluations", self.jacobian_evaluations)?;
        dict.set_item("lu_decompositions", self.lu_decompositions)?;
        dict.set_item("events", self.events)?;
        dict.set_item("method_switches", self.method_switches)?;
        dict.set_item("stiff_time", self.stiff_time)?;
        Ok(dict)
    }

    /// Solver statistics pickle as their counters (`to_dict`).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("snake_rs._pickle")?.getattr("solver_stats")?;
        (rebuild, (self.to_dict(py)?,)).into_pyobject(py)
    }

    /// Statistics from `to_dict`'s dict, every key present and no other
    /// (pickling).
    #[staticmethod]
    fn _from_dict(d: &Bound<'_, PyDict>) -> PyResult<PySolverStats> {
        let values = DictReader::new("SolverStats", d, &SOLVER_STATS_KEYS)?;
        let stiff_time: f64 = values.finite("stiff_time")?;
        if stiff_time < 0.0 {
            return Err(values.bad("stiff_time"));
        }
        Ok(PySolverStats {
            accepted_steps: values.get("accepted_steps")?,
            rejected_steps: values.get("rejected_steps")?,
            rhs_evaluations: values.get("rhs_evaluations")?,
            jacobian_evaluations: values.get("jacobian_evaluations")?,
            lu_decompositions: values.get("lu_decompositions")?,
            events: values.get("events")?,
            method_switches: values.get("method_switches")?,
            stiff_time,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "SolverStats(accepted_steps={}, rejected_steps={}, rhs_evaluations={}, jacobian_evaluations={}, lu_decompositions={}, events={}, method_switches={}, stiff_time={})",
            self.accepted_steps,
            self.rejected_steps,
            self.rhs_evaluations,
            self.jacobian_evaluations,
            self.lu_decompositions,
            self.events,
            self.method_switches,
            self.stiff_time
        )
    }
}

/// The keys of `Metrics.to_dict`.
const METRICS_KEYS: [&str; 27] = [
    "window_start",
    "window_end",
    "window_periods",
    "mean_forward_velocity",
    "rms_tracking_error",
    "distance",
    "displacement_x",
    "final_heading",
    "max_abs_py",
    "mean_power",
    "mean_absolute_power",
    "energy",
    "cost_of_transport",
    "rms_torque",
    "peak_torque",
    "cross_track_error_rms",
    "cross_track_error_final",
    "peak_torque_run",
    "peak_power_run",
    "max_joint_angle_run",
    "time_at_torque_limit",
    "stop_loss",
    "contact_impulse",
    "contact_time_fraction",
    "max_penetration",
    "work_against_gravity",
    "early_end",
];

/// The keys of `EarlyEnd.to_dict`.
const EARLY_END_KEYS: [&str; 4] = [
    "scheduled_start",
    "scheduled_end",
    "scheduled_periods",
    "ended_at",
];

/// The `early_end` entry of a pickled Metrics dict: None or the dict of
/// `EarlyEnd.to_dict`.
fn early_end_from_dict(values: &DictReader<'_, '_>) -> PyResult<Option<EarlyEnd>> {
    let Some(entry) = values.dict.get_item("early_end")? else {
        return Err(values.bad("early_end"));
    };
    if entry.is_none() {
        return Ok(None);
    }
    let d = entry
        .cast::<PyDict>()
        .map_err(|_| values.bad("early_end"))?;
    let e = DictReader::new("Metrics", d, &EARLY_END_KEYS)?;
    let scheduled = snake_core::MetricsWindow {
        start: e.finite("scheduled_start")?,
        end: e.finite("scheduled_end")?,
        periods: e.get("scheduled_periods")?,
    };
    let ended_at = e.finite("ended_at")?;
    if scheduled.end < scheduled.start || ended_at >= scheduled.end {
        return Err(values.bad("early_end"));
    }
    Ok(Some(EarlyEnd {
        scheduled,
        ended_at,
    }))
}

/// The keys of `SolverStats.to_dict`.
const SOLVER_STATS_KEYS: [&str; 8] = [
    "accepted_steps",
    "rejected_steps",
    "rhs_evaluations",
    "jacobian_evaluations",
    "lu_decompositions",
    "events",
    "method_switches",
    "stiff_time",
];

/// Reads the dict of a pickled value: exactly `keys`, each of its type.
struct DictReader<'a, 'py> {
    what: &'static str,
    dict: &'a Bound<'py, PyDict>,
}

impl<'a, 'py> DictReader<'a, 'py> {
    fn new(what: &'static str, dict: &'a Bound<'py, PyDict>, keys: &[&str]) -> PyResult<Self> {
        let reader = DictReader { what, dict };
        for key in dict.keys() {
            let key: String = key.extract()?;
            if !keys.contains(&key.as_str()) {
                return Err(reader.bad(&key));
            }
        }
        if let Some(missing) = keys.iter().find(|k| !dict.contains(**k).unwrap_or(false)) {
            return Err(PyValueError::new_err(format!(
                "cannot unpickle a snake_rs.{what}: {missing:?} is missing"
            )));
        }
        Ok(reader)
    }

    fn bad(&self, key: &str) -> PyErr {
        PyValueError::new_err(format!(
            "cannot unpickle a snake_rs.{}: bad or unknown entry {key:?}",
            self.what
        ))
    }

    fn get<T: for<'b> FromPyObject<'b, 'py>>(&self, key: &str) -> PyResult<T> {
        self.dict
            .get_item(key)?
            .and_then(|v| v.extract::<T>().ok())
            .ok_or_else(|| self.bad(key))
    }

    fn finite(&self, key: &str) -> PyResult<f64> {
        let v: f64 = self.get(key)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.bad(key))
        }
    }

    fn finite_or_none(&self, key: &str) -> PyResult<Option<f64>> {
        match self.get::<Option<f64>>(key)? {
            Some(v) if !v.is_finite() => Err(self.bad(key)),
            v => Ok(v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_io::record::column_names;

    /// append_row and fill_observation are inverses and follow the CSV column
    /// order.
    #[test]
    fn rows_round_trip_in_csv_order() {
        let links = 4;
        let mut obs = Observation::new(links);
        let mut counter = 0.0;
        let mut next = || {
            counter += 1.0;
            counter
        };
        obs.t = next();
        obs.px = next();
        obs.py = next();
        obs.vx = next();
        obs.vy = next();
        obs.forward_velocity = next();
        obs.heading = next();
        for group in [
            &mut obs.theta,
            &mut obs.theta_rate,
            &mut obs.phi,
            &mut obs.phi_ref,
            &mut obs.torques,
            &mut obs.x,
            &mut obs.y,
        ] {
            for v in group.iter_mut() {
                *v = next();
            }
        }
        obs.power = next();
        // Not a column: rebuilt from the torques and the link rates.
        obs.absolute_power = (0..links - 1)
            .map(|i| (obs.torques[i] * (obs.theta_rate[i] - obs.theta_rate[i + 1])).abs())
            .sum();
        let mut row = Vec::new();
        obs.append_row(&mut row);
        assert_eq!(row.len(), column_names(links).len());
        // Values were numbered in CSV order, so the row counts up.
        assert!(row.iter().enumerate().all(|(i, &v)| v == (i + 1) as f64));
        let mut back = Observation::new(links);
        fill_observation(&row, GuidanceColumns::None, false, &mut back);
        assert_eq!(back, obs);

        // The CSV writer puts them in the same order.
        let mut csv = CsvWriter::new(Vec::new(), links).unwrap();
        csv.write(&obs).unwrap();
        let text = String::from_utf8(csv.finish().unwrap()).unwrap();
        let line = text.lines().nth(1).unwrap();
        let expected: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
        assert_eq!(line, expected.join(","));
    }

    /// A row of a real run rebuilds the model's own observation, the
    /// quantities that are not columns (`absolute_power`) included.
    #[test]
    fn a_row_rebuilds_the_models_observation() {
        let scenario = snake_scenario::Scenario::paper().to_valid("test").unwrap();
        let mut sim = snake_core::Simulation::from_scenario(&scenario).unwrap();
        sim.advance_to(1.3).unwrap();
        let obs = sim.observe().clone();
        assert!(obs.absolute_power > 0.0 && obs.absolute_power >= obs.power.abs());
        let mut row = Vec::new();
        obs.append_row(&mut row);
        let mut back = Observation::new(obs.theta.len());
        fill_observation(&row, GuidanceColumns::None, false, &mut back);
        assert_eq!(back, obs);
    }
}
