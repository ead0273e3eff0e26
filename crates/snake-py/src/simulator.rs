//! `snake_rs.Simulator`: the resumable stepper (`snake_core::Simulation`),
//! with external joint control.

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use snake_core::{Controller, Simulation};

use crate::errors::simulation_error;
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
/// are the caller's, set with `set_joint_torques(u)` and held constant until
/// changed (zero at first), e.g. a Python controller or an RL policy that
/// sets u, calls `advance_to(t + dt)`, reads the state and repeats.
#[pyclass(name = "Simulator", module = "snake_rs")]
pub struct PySimulator {
    sim: Simulation,
    scenario: PyScenario,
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
    /// scenario and OSError for an unreadable file.
    #[new]
    #[pyo3(signature = (scenario_or_path, overrides = None))]
    fn new(
        py: Python<'_>,
        scenario_or_path: &Bound<'_, PyAny>,
        overrides: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let scenario = resolve(py, scenario_or_path, overrides)?;
        let sim =
            Simulation::from_scenario(&scenario.inner).map_err(|e| simulation_error(py, &e))?;
        let joints = sim.model().links() - 1;
        Ok(PySimulator {
            sim,
            scenario,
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
    fn advance_to(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t = {t} is not finite")));
        }
        let sim = &mut self.sim;
        py.detach(|| sim.advance_to(t))
            .map_err(|e| simulation_error(py, &e))
    }

    /// Takes one accepted adaptive step (retrying rejected ones) and returns
    /// the new time (s). Raises SimulationError if the integrator fails.
    fn step(&mut self, py: Python<'_>) -> PyResult<f64> {
        let sim = &mut self.sim;
        py.detach(|| sim.step())
            .map_err(|e| simulation_error(py, &e))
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
        self.sim.set_external_torques(&v);
        Ok(())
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
            .apply_scenario(&scenario.inner)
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

impl PySimulator {
    fn scenario_controller_kind(&self) -> String {
        match self.sim.model().controller() {
            Controller::Pd { .. } => "pd".into(),
            Controller::PdReferenceRate { .. } => "pd_reference_rate".into(),
            Controller::External => "external".into(),
        }
    }
}
