//! `snake_rs.Simulator`: the resumable stepper (`snake_core::Simulation`),
//! with external joint control.

use std::time::{Duration, Instant};

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use snake_core::integrate::Stepper;
use snake_core::{Controller, Simulation, TorqueLaw};

use crate::errors::{scenario_error, simulation_error};
use crate::run::PySolverStats;
use crate::scenario::{resolve, PyScenario};

/// A snake and its Dormand–Prince 5(4) stepper, driven step by step: the
/// same integrator `run` uses, started straight, at rest, at the origin at
/// t = 0.
///
/// `Simulator(scenario_or_path, overrides=None)` takes a `Scenario` or a
/// scenario file path and optional overrides (as `Scenario.with_overrides`).
///
/// The state vector is laid out (θ_1..θ_n, px, py, θ̇_1..θ̇_n, ṗx, ṗy),
/// length 2n + 4. Every array returned is a copy: changing it does not
/// change the simulator (use `set_state` for that).
///
/// External control: with `controller.kind = "external"` the joint torques
/// are the caller's, in one of two ways:
///
/// * `torque_fn=f`: `f(t, state) -> torques` (n − 1 values, N·m) is called
///   at every right-hand-side evaluation of the integrator, so a
///   continuous-time control law written in Python is integrated exactly
///   like a built-in one (a Python PD equals the built-in PD to the
///   integrator's tolerance). Use this for a control law.
/// * `set_joint_torques(u)`: u is held constant until changed (zero at
///   first), e.g. an RL policy that sets u, calls `advance_to(t + dt)`,
///   reads the state and repeats. Holding torques samples the control
///   loop: with stiff gains on these light links a held PD law is
///   unstable (kp = 500, kd = 5 held for 1 ms chatters at ~1.5 kN·m), so
///   use it for policies that act at a control interval, not for
///   continuous-time laws.
#[pyclass(name = "Simulator", module = "snake_rs")]
pub struct PySimulator {
    sim: Simulation,
    scenario: PyScenario,
    /// A torque law called at every right-hand-side evaluation.
    torque_fn: Option<Py<PyAny>>,
    /// Scratch for the joint references.
    phi_ref: Vec<f64>,
    phi_ref_rate: Vec<f64>,
}

impl PySimulator {
    fn n_links(&self) -> usize {
        self.sim.model().links()
    }

    fn slice<'py>(
        &self,
        py: Python<'py>,
        range: std::ops::Range<usize>,
    ) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.sim.state()[range])
    }

    /// A vector argument of a given length with finite entries.
    fn vector(value: &Bound<'_, PyAny>, len: usize, what: &str) -> PyResult<Vec<f64>> {
        let v: Vec<f64> = value.extract().map_err(|_| {
            PyValueError::new_err(format!("{what} must be a sequence of {len} numbers"))
        })?;
        if v.len() != len {
            return Err(PyValueError::new_err(format!(
                "{what} must have {len} entries, got {}",
                v.len()
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{what}[{i}] = {} is not finite",
                v[i]
            )));
        }
        Ok(v)
    }
}

#[pymethods]
impl PySimulator {
    /// Builds the simulator of a scenario (or scenario file), from rest at
    /// t = 0. Raises ScenarioError (a ValueError naming the key) for a bad
    /// scenario and OSError for an unreadable file; a setting that does
    /// nothing gives a UserWarning.
    ///
    /// `torque_fn` (optional): a callable `f(t, state) -> torques` evaluated
    /// at every right-hand-side evaluation (see the class docs); it needs
    /// `controller.kind = "external"` (ValueError otherwise).
    #[new]
    #[pyo3(signature = (scenario_or_path, overrides = None, torque_fn = None))]
    fn new(
        py: Python<'_>,
        scenario_or_path: &Bound<'_, PyAny>,
        overrides: Option<&Bound<'_, PyAny>>,
        torque_fn: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let scenario = resolve(py, scenario_or_path, overrides)?;
        let valid = scenario
            .inner
            .to_valid("scenario")
            .map_err(|e| scenario_error(py, &e))?;
        crate::scenario::warn_settings(py, &scenario.inner)?;
        let sim = Simulation::from_scenario(&valid).map_err(|e| simulation_error(py, &e))?;
        let torque_fn = check_torque_fn(&sim, torque_fn)?;
        let joints = sim.model().links() - 1;
        Ok(PySimulator {
            sim,
            scenario,
            torque_fn,
            phi_ref: vec![0.0; joints],
            phi_ref_rate: vec![0.0; joints],
        })
    }

    /// Current simulated time (s).
    #[getter]
    fn t(&self) -> f64 {
        self.sim.time()
    }

    /// A copy of the state (θ_1..θ_n, px, py, θ̇_1..θ̇_n, ṗx, ṗy), length
    /// 2n + 4.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.state())
    }

    /// Link angles θ (rad), a copy of length n.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.slice(py, self.sim.model().layout().theta())
    }

    /// Link angular velocities θ̇ (rad/s), a copy of length n.
    #[getter]
    fn theta_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.slice(py, self.sim.model().layout().theta_rate())
    }

    /// CM position p = (px, py) (m), a copy.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let l = self.sim.model().layout();
        self.slice(py, l.px()..l.py() + 1)
    }

    /// CM velocity ṗ = (ṗx, ṗy) (m/s), a copy.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let l = self.sim.model().layout();
        self.slice(py, l.vx()..l.vy() + 1)
    }

    /// Joint angles φ = θ_i − θ_(i+1) (rad), a copy of length n − 1.
    #[getter]
    fn phi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let theta = &self.sim.state()[self.sim.model().layout().theta()];
        let phi: Vec<f64> = theta.windows(2).map(|w| w[0] - w[1]).collect();
        phi.into_pyarray(py)
    }

    /// Joint angular velocities φ̇ (rad/s), a copy of length n − 1.
    #[getter]
    fn phi_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let rate = &self.sim.state()[self.sim.model().layout().theta_rate()];
        let phi: Vec<f64> = rate.windows(2).map(|w| w[0] - w[1]).collect();
        phi.into_pyarray(py)
    }

    /// Replaces the state at the current time (same layout as `state`).
    /// Raises ValueError for a wrong length or non-finite entries.
    fn set_state(&mut self, py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let dim = self.sim.model().layout().dimension();
        let v = Self::vector(state, dim, "state")?;
        self.sim.set_state(&v).map_err(|e| simulation_error(py, &e))
    }

    /// Advances exactly to time `t` (s), taking adaptive steps and shortening
    /// only the last one to land on `t`. Releases the interpreter lock while
    /// it runs. Raises ValueError if `t` is before the current time or not
    /// finite, and SimulationError (with the time reached) if the
    /// integrator fails; the simulator then stays at the time it reached.
    /// Ctrl-C stops it within a fraction of a second (KeyboardInterrupt;
    /// the simulator stays at the time it reached). With a `torque_fn`, the
    /// lock is held (the function is Python) and an exception it raises
    /// propagates.
    fn advance_to(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t = {t} is not finite")));
        }
        if let Some(f) = self.torque_fn.as_ref() {
            let f = f.bind(py).clone();
            let mut law = PyTorqueLaw::new(py, &f, self.n_links() - 1);
            let result = self.sim.advance_to_with(t, &mut law);
            return law.finish(py, result).map(|_| ());
        }
        // In chunks of steps, checking for Ctrl-C in between.
        loop {
            let sim = &mut self.sim;
            let started = Instant::now();
            let done = py.detach(|| -> Result<bool, snake_core::SolverError> {
                while started.elapsed() < SIGNAL_CHECK_INTERVAL {
                    if sim.advance_to_within(t, STEPS_PER_CHUNK)? {
                        return Ok(true);
                    }
                }
                Ok(false)
            });
            match done {
                Ok(true) => return Ok(()),
                Ok(false) => py.check_signals()?,
                Err(e) => return Err(simulation_error(py, &e)),
            }
        }
    }

    /// Takes one accepted adaptive step (retrying rejected ones) and returns
    /// the new time (s). Raises SimulationError if the integrator fails.
    fn step(&mut self, py: Python<'_>) -> PyResult<f64> {
        if let Some(f) = self.torque_fn.as_ref() {
            let f = f.bind(py).clone();
            let mut law = PyTorqueLaw::new(py, &f, self.n_links() - 1);
            let result = self.sim.step_with(&mut law);
            return law.finish(py, result);
        }
        let sim = &mut self.sim;
        let result = py.detach(|| sim.step());
        py.check_signals()?;
        result.map_err(|e| simulation_error(py, &e))
    }

    /// Advances through `times` (increasing, none before now, the last
    /// after now; s) and returns what `run` returns for that span: the
    /// trajectory sampled at exactly those times from the continuous
    /// extension (steps are not shortened for them, only the last one
    /// lands on the last time) and the metrics over [now, last time] (a
    /// window of no whole periods: `metrics.window_periods` is 0). With a
    /// `torque_fn` the torques are the function's. Ctrl-C stops it.
    fn record(&mut self, py: Python<'_>, times: Vec<f64>) -> PyResult<crate::run::PyRunResult> {
        let now = self.sim.time();
        let last = *times
            .last()
            .ok_or_else(|| PyValueError::new_err("record needs at least one time"))?;
        if last.partial_cmp(&now) != Some(std::cmp::Ordering::Greater)
            || times.iter().any(|t| !t.is_finite())
        {
            return Err(PyValueError::new_err(format!(
                "record needs finite times ending after the current time t = {now} s"
            )));
        }
        if times.windows(2).any(|w| w[1] < w[0]) || times[0] < now {
            return Err(PyValueError::new_err(format!(
                "record's times must be increasing and not before the current time t = {now} s"
            )));
        }
        let window = snake_core::MetricsWindow {
            start: now,
            end: last,
            periods: 0,
        };
        let mut sink = crate::run::table_sink(times.len() as u64, self.n_links());
        let report = match self.torque_fn.as_ref() {
            Some(f) => {
                let f = f.bind(py).clone();
                let mut law = PyTorqueLaw::new(py, &f, self.n_links() - 1);
                let result =
                    self.sim
                        .run_with(times.as_slice(), Some(window), &mut sink, None, &mut law);
                if let Some(e) = law.take_error() {
                    return Err(e);
                }
                result
            }
            None => {
                let sim = &mut self.sim;
                let sink = &mut sink;
                let times = &times;
                py.detach(move || sim.run(times.as_slice(), Some(window), sink))
            }
        }
        .map_err(|e| crate::run::run_error(py, e))?;
        let guidance = snake_core::record::GuidanceColumns::of(self.sim.model());
        crate::run::PyRunResult::from_table(self.scenario.clone(), sink.data, report, guidance)
    }

    /// Sets the joint torques u (N·m), n − 1 values, held constant until the
    /// next call. Only for `controller.kind = "external"` (ValueError
    /// otherwise, so that a built-in controller is never silently
    /// overridden); also ValueError for a wrong length or non-finite values.
    fn set_joint_torques(&mut self, u: &Bound<'_, PyAny>) -> PyResult<()> {
        if !matches!(self.sim.model().controller(), Controller::External) {
            return Err(PyValueError::new_err(format!(
                "set_joint_torques needs controller.kind = \"external\"; this simulator's controller is {:?} \
                 (use Scenario.with_overrides({{\"controller.kind\": \"external\"}}))",
                self.scenario_controller_kind()
            )));
        }
        let v = Self::vector(u, self.n_links() - 1, "joint torques")?;
        self.sim
            .set_external_torques(&v)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The torques the joints get at the current state (N·m), a copy of
    /// length n − 1: the held external torques, or what the built-in PD
    /// controller computes now.
    fn joint_torques<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.sim.observe().torques)
    }

    /// The gait's joint references at time `t` (default: now) as
    /// (φ_ref, φ̇_ref) arrays of length n − 1 (rad, rad/s), from the
    /// scenario's gait whatever the controller, so that an external
    /// controller can track the same serpenoid.
    #[pyo3(signature = (t = None))]
    fn joint_references<'py>(
        &mut self,
        py: Python<'py>,
        t: Option<f64>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let t = t.unwrap_or_else(|| self.sim.time());
        self.sim
            .model()
            .gait()
            .joint_references(t, &mut self.phi_ref, &mut self.phi_ref_rate);
        (
            PyArray1::from_slice(py, &self.phi_ref),
            PyArray1::from_slice(py, &self.phi_ref_rate),
        )
    }

    /// Link CM positions (x, y) (m), two arrays of length n.
    fn link_positions<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let n = self.n_links();
        let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
        self.sim
            .model()
            .link_positions(self.sim.state(), &mut x, &mut y);
        (x.into_pyarray(py), y.into_pyarray(py))
    }

    /// The active path segment (from 0) under `guidance.kind = "path"`,
    /// else None.
    #[getter]
    fn segment(&self) -> Option<usize> {
        self.sim
            .model()
            .guidance()
            .filter(|g| g.is_path())
            .and_then(|_| self.sim.model().guidance_segment())
    }

    /// The joint offset φ0 (rad) the guidance applies now, or None without
    /// guidance.
    #[getter]
    fn phi0(&self) -> Option<f64> {
        self.sim
            .model()
            .guidance_output(self.sim.state())
            .map(|g| g.offset)
    }

    /// The heading reference θ̄_ref (rad) of the guidance now, or None
    /// without guidance.
    #[getter]
    fn heading_ref(&self) -> Option<f64> {
        self.sim
            .model()
            .guidance_output(self.sim.state())
            .map(|g| g.heading_ref)
    }

    /// The cross-track error e (m, > 0 left of the path) now, or None
    /// without path guidance.
    #[getter]
    fn cross_track_error(&self) -> Option<f64> {
        let path = self.sim.model().guidance().is_some_and(|g| g.is_path());
        self.sim
            .model()
            .guidance_output(self.sim.state())
            .filter(|_| path)
            .map(|g| g.cross_track_error)
    }

    /// Forward velocity v_t = ṗx cos θ̄ + ṗy sin θ̄ (m/s) now.
    fn forward_velocity(&self) -> f64 {
        self.sim.model().forward_velocity(self.sim.state())
    }

    /// Heading θ̄, the mean link angle (rad), now.
    fn heading(&self) -> f64 {
        self.sim.model().heading(self.sim.state())
    }

    /// Kinetic energy, translational plus rotational of all links (J), now.
    fn kinetic_energy(&self) -> f64 {
        self.sim.model().kinetic_energy(self.sim.state())
    }

    /// The CSV row of the current state as a dict: scalars `t, px, py, vx,
    /// vy, vt, heading` (floats) and arrays `theta, dtheta, phi, phi_ref, u,
    /// x, y` (the names of `Result`).
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let obs = self.sim.observe();
        let dict = PyDict::new(py);
        dict.set_item("t", obs.t)?;
        dict.set_item("px", obs.px)?;
        dict.set_item("py", obs.py)?;
        dict.set_item("vx", obs.vx)?;
        dict.set_item("vy", obs.vy)?;
        dict.set_item("vt", obs.forward_velocity)?;
        dict.set_item("heading", obs.heading)?;
        dict.set_item("power", obs.power)?;
        for (name, values) in [
            ("theta", &obs.theta),
            ("dtheta", &obs.theta_rate),
            ("phi", &obs.phi),
            ("phi_ref", &obs.phi_ref),
            ("u", &obs.torques),
            ("x", &obs.x),
            ("y", &obs.y),
        ] {
            dict.set_item(name, PyArray1::from_slice(py, values))?;
        }
        Ok(dict)
    }

    /// Applies a changed scenario without restarting: friction, gait,
    /// controller and solver options take effect from now. Returns False
    /// (and changes nothing) if the robot differs, which needs a new
    /// Simulator. `[simulation]` is not used.
    fn apply_scenario(
        &mut self,
        py: Python<'_>,
        scenario: PyRef<'_, PyScenario>,
    ) -> PyResult<bool> {
        let applied = self
            .sim
            .apply_scenario(
                &scenario
                    .inner
                    .to_valid("scenario")
                    .map_err(|e| scenario_error(py, &e))?,
            )
            .map_err(|e| simulation_error(py, &e))?;
        if applied {
            self.scenario = scenario.clone();
        }
        Ok(applied)
    }

    /// The integrator's work so far.
    #[getter]
    fn stats(&self) -> PySolverStats {
        PySolverStats::from(self.sim.stats())
    }

    /// The step size the integrator will try next (s); 0 before the first
    /// step.
    #[getter]
    fn next_step_size(&self) -> f64 {
        self.sim.stepper().next_step_size()
    }

    /// Number of links n.
    #[getter]
    fn links(&self) -> usize {
        self.n_links()
    }

    /// The scenario in force.
    #[getter]
    fn scenario(&self) -> PyScenario {
        self.scenario.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "<snake_rs.Simulator: {} links at t = {} s, controller {:?}, {} steps>",
            self.n_links(),
            self.sim.time(),
            self.scenario_controller_kind(),
            self.sim.stats().accepted_steps
        )
    }
}

/// How often `advance_to` looks for Ctrl-C, and how many steps it takes
/// between looks at the clock.
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(50);
const STEPS_PER_CHUNK: u64 = 64;

/// The `torque_fn` of a simulator, checked: callable, and only with
/// external control.
pub fn check_torque_fn(
    sim: &Simulation,
    torque_fn: Option<Bound<'_, PyAny>>,
) -> PyResult<Option<Py<PyAny>>> {
    let Some(f) = torque_fn else { return Ok(None) };
    if f.is_none() {
        return Ok(None);
    }
    if !f.is_callable() {
        return Err(PyValueError::new_err(
            "torque_fn must be a callable f(t, state) -> torques",
        ));
    }
    if !matches!(sim.model().controller(), Controller::External) {
        return Err(PyValueError::new_err(
            "torque_fn needs controller.kind = \"external\" (the torques are the function's); \
             pass overrides={\"controller.kind\": \"external\"}",
        ));
    }
    Ok(Some(f.unbind()))
}

/// A Python callable `f(t, state) -> torques` as a core torque law. The
/// first exception (or a bad return value) stops the integration and is
/// re-raised by [`PyTorqueLaw::finish`]; Ctrl-C is looked for every so
/// often.
pub struct PyTorqueLaw<'a, 'py> {
    py: Python<'py>,
    f: &'a Bound<'py, PyAny>,
    joints: usize,
    error: Option<PyErr>,
    calls: u64,
    last_check: Instant,
}

impl<'a, 'py> PyTorqueLaw<'a, 'py> {
    /// The law of `f` for `joints` joints.
    pub fn new(py: Python<'py>, f: &'a Bound<'py, PyAny>, joints: usize) -> Self {
        PyTorqueLaw {
            py,
            f,
            joints,
            error: None,
            calls: 0,
            last_check: Instant::now(),
        }
    }

    /// The law's own error, if it raised one.
    pub fn take_error(&mut self) -> Option<PyErr> {
        self.error.take()
    }

    /// The integration's result, with the law's own error first.
    pub fn finish<T>(
        self,
        py: Python<'_>,
        result: Result<T, snake_core::SolverError>,
    ) -> PyResult<T> {
        if let Some(e) = self.error {
            return Err(e);
        }
        result.map_err(|e| simulation_error(py, &e))
    }

    fn call(&mut self, t: f64, state: &[f64], u: &mut [f64]) -> PyResult<()> {
        self.calls += 1;
        if self.calls.is_multiple_of(64) && self.last_check.elapsed() >= SIGNAL_CHECK_INTERVAL {
            self.last_check = Instant::now();
            self.py.check_signals()?;
        }
        let state = PyArray1::from_slice(self.py, state);
        let out = self.f.call1((t, state))?;
        let v: Vec<f64> = out.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "torque_fn must return a sequence of {} numbers (one torque per joint, N·m)",
                self.joints
            ))
        })?;
        if v.len() != self.joints {
            return Err(PyValueError::new_err(format!(
                "torque_fn returned {} torques; the snake has {} joints",
                v.len(),
                self.joints
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "torque_fn returned a non-finite torque u[{i}] = {} at t = {t} s",
                v[i]
            )));
        }
        u.copy_from_slice(&v);
        Ok(())
    }
}

impl TorqueLaw for PyTorqueLaw<'_, '_> {
    fn torques(&mut self, t: f64, state: &[f64], u: &mut [f64]) -> bool {
        if self.error.is_some() {
            return false;
        }
        match self.call(t, state, u) {
            Ok(()) => true,
            Err(e) => {
                self.error = Some(e);
                false
            }
        }
    }
}

impl PySimulator {
    fn scenario_controller_kind(&self) -> String {
        match self.sim.model().controller() {
            Controller::Pd { .. } => "pd".into(),
            Controller::PdReferenceRate { .. } => "pd_reference_rate".into(),
            Controller::External => "external".into(),
            Controller::FeedbackLinearizing { .. } => "feedback_linearizing".into(),
        }
    }
}
