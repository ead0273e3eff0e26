//! `snake_rs.Simulator`: the resumable stepper (`snake_core::Simulation`),
//! with external joint control.

use std::cell::RefCell;
use std::time::{Duration, Instant};

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use snake_core::integrate::Stepper;
use snake_core::{Controller, Serpenoid, Simulation, TorqueLaw};

use crate::errors::{scenario_error, simulation_error};
use crate::run::PySolverStats;
use crate::scenario::{resolve, PyScenario};
use snake_scenario::{ApplyScenario, FromScenario};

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
///
/// Inside its own `torque_fn` the simulator is between the stages of a
/// step: `sim.joint_references(t)` (with the `t` the function received)
/// answers there, so that a tracking law can read the gait; its other
/// methods raise RuntimeError (use the `(t, state)` passed in).
///
/// Contacts: `contacts()` lists the active contacts with obstacles and
/// walls (points, normals, forces); `observe()["contact_fn"]` and the
/// `contact_fn_*` columns of `record` hold Σ f_n per link.
///
/// A Simulator does not pickle (TypeError): pickle its `scenario` and
/// `state`, or the `Result` of `record`, which pickles as its data.
#[pyclass(name = "Simulator", module = "snake_rs")]
pub struct PySimulator {
    sim: Simulation,
    scenario: PyScenario,
    /// A torque law called at every right-hand-side evaluation.
    torque_fn: Option<Py<PyAny>>,
    /// Scratch for the joint references.
    phi_ref: Vec<f64>,
    phi_ref_rate: Vec<f64>,
    /// A copy of the model that `contacts()` evaluates the world with, so
    /// that a query leaves the integrator's model (and its stored
    /// derivative) untouched; made at the first query, dropped when the
    /// scenario changes.
    probe: Option<Box<snake_core::SnakeModel>>,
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
            probe: None,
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
    fn advance_to(slf: &Bound<'_, Self>, py: Python<'_>, t: f64) -> PyResult<()> {
        let _answering = Advancing::enter(slf)?;
        let this = &mut *slf.try_borrow_mut()?;
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t = {t} is not finite")));
        }
        if let Some(f) = this.torque_fn.as_ref() {
            let f = f.bind(py).clone();
            let mut law = PyTorqueLaw::new(py, &f, this.n_links() - 1);
            let result = this.sim.advance_to_with(t, &mut law);
            return law.finish(py, result).map(|_| ());
        }
        // In chunks of steps, checking for Ctrl-C in between; a chunk is
        // sized to take about CHUNK_TARGET (one step when steps are slow,
        // e.g. the stiff method on a long snake).
        let mut chunk = ChunkSize::default();
        loop {
            let sim = &mut this.sim;
            let started = Instant::now();
            let done = py.detach(|| -> Result<bool, snake_core::SolverError> {
                while started.elapsed() < SIGNAL_CHECK_INTERVAL {
                    let began = Instant::now();
                    if sim.advance_to_within(t, chunk.steps)? {
                        return Ok(true);
                    }
                    chunk.adapt(began.elapsed());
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
    fn step(slf: &Bound<'_, Self>, py: Python<'_>) -> PyResult<f64> {
        let _answering = Advancing::enter(slf)?;
        let this = &mut *slf.try_borrow_mut()?;
        if let Some(f) = this.torque_fn.as_ref() {
            let f = f.bind(py).clone();
            let mut law = PyTorqueLaw::new(py, &f, this.n_links() - 1);
            let result = this.sim.step_with(&mut law);
            return law.finish(py, result);
        }
        let sim = &mut this.sim;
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
    fn record(
        slf: &Bound<'_, Self>,
        py: Python<'_>,
        times: Vec<f64>,
    ) -> PyResult<crate::run::PyRunResult> {
        let _answering = Advancing::enter(slf)?;
        let this = &mut *slf.try_borrow_mut()?;
        let now = this.sim.time();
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
        let mut sink = crate::run::table_sink(times.len() as u64, &this.scenario.inner);
        let report = match this.torque_fn.as_ref() {
            Some(f) => {
                let f = f.bind(py).clone();
                let mut law = PyTorqueLaw::new(py, &f, this.n_links() - 1);
                let result =
                    this.sim
                        .run_with(times.as_slice(), Some(window), &mut sink, None, &mut law);
                if let Some(e) = law.take_error() {
                    return Err(e);
                }
                result
            }
            None => {
                let sim = &mut this.sim;
                let sink = &mut sink;
                let times = &times;
                py.detach(move || sim.run(times.as_slice(), Some(window), sink))
            }
        }
        .map_err(|e| crate::run::run_error(py, e))?;
        let guidance = snake_io::record::GuidanceColumns::of(this.sim.model());
        crate::run::PyRunResult::from_table(this.scenario.clone(), sink.data, report, guidance)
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

    /// The gait's joint references at time `t` (s; default: now) as
    /// (φ_ref, φ̇_ref) arrays of length n − 1 (rad, rad/s), from the
    /// scenario's gait whatever the controller, so that an external
    /// controller can track the same serpenoid. Raises ValueError for a
    /// non-finite `t`.
    ///
    /// It also answers from inside this simulator's own `torque_fn` (a
    /// tracking law `u = kp (φ_ref(t) − φ) + …`): there `t` must be given
    /// (the time the function received; the simulator is between the
    /// stages of a step, so "now" is not defined) and the other methods
    /// of the simulator are not available (RuntimeError).
    #[pyo3(signature = (t = None))]
    fn joint_references<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        t: Option<f64>,
    ) -> PyResult<ArrayPair<'py>> {
        if let Some(t) = t.filter(|t| !t.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "joint_references: t = {t} is not finite (give a time in seconds)"
            )));
        }
        let Ok(mut this) = slf.try_borrow_mut() else {
            // Borrowed: called from inside an advance of this simulator.
            let Some(answer) = Advancing::answer_for(slf) else {
                return Err(busy("joint_references"));
            };
            let t = t.ok_or_else(|| {
                PyRuntimeError::new_err(
                    "joint_references() was called from inside this Simulator's torque_fn \
                     without a time: pass the t the function received, joint_references(t)",
                )
            })?;
            let (mut phi, mut rate) = (vec![0.0; answer.joints], vec![0.0; answer.joints]);
            answer.gait.joint_references(t, &mut phi, &mut rate);
            return Ok((phi.into_pyarray(py), rate.into_pyarray(py)));
        };
        let this = &mut *this;
        let t = t.unwrap_or_else(|| this.sim.time());
        this.sim
            .model()
            .gait()
            .joint_references(t, &mut this.phi_ref, &mut this.phi_ref_rate);
        Ok((
            PyArray1::from_slice(py, &this.phi_ref),
            PyArray1::from_slice(py, &this.phi_ref_rate),
        ))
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
    /// x, y` (the names of `Result`), with `contact_fn` (Σ f_n per link, N)
    /// with obstacles or walls and `stop_torque` (the joint stops' torques,
    /// N·m) with `[joints]` stops.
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
        if self.scenario.inner.has_contacts() {
            dict.set_item("contact_fn", PyArray1::from_slice(py, &obs.contact_normal))?;
        }
        if obs.joint_stops {
            dict.set_item("stop_torque", PyArray1::from_slice(py, &obs.stop_torques))?;
        }
        Ok(dict)
    }

    /// Every active contact at the current state, as a list of `Contact`
    /// (empty when nothing touches, and always without obstacles or
    /// walls): per contact the link (index from 0, tail first), what it
    /// touches (`kind` "obstacle" or "wall" and its `index` from 0, in the
    /// scenario's order: the `[[obstacle]]` list, then the lattice's pegs;
    /// the `[[wall]]` list), the contact point on the link's surface (m),
    /// the unit normal (from the obstacle or wall towards the link), the
    /// penetration (m), the normal force f_n ≥ 0 and the tangential force
    /// f_t (N, along (−ν_y, ν_x)), the force on the link (N) and its torque
    /// about the link's CM (N·m). The numbers are the core's contact law
    /// at this state (the forces the dynamics apply), nothing recomputed
    /// here. A link touching a wall with both ends gives two contacts.
    fn contacts(&mut self) -> Vec<PyContact> {
        let mut out = Vec::new();
        if !self.scenario.inner.has_contacts() {
            return out;
        }
        let sim = &self.sim;
        let probe = self
            .probe
            .get_or_insert_with(|| Box::new(sim.model().clone()));
        probe.contacts_at(sim.state(), |c| out.push(PyContact::from(c)));
        out
    }

    /// Applies a changed scenario without restarting: friction (and its
    /// g), gait, controller, actuator, joint stops, world, guidance and
    /// solver (tolerances, step controller, dynamics; another
    /// `solver.method` starts a stepper of that method at the current
    /// state) take effect from now; applied at t = 0 it gives exactly a
    /// fresh Simulator of the changed scenario. Returns False (and changes
    /// nothing) if `[robot]` differs or the state's layout would change
    /// (`actuator.time_constant` set or unset, `integral_path` guidance
    /// entered or left), which needs a new Simulator. `[simulation]` and
    /// `[initial]` are not used.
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
            self.probe = None;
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

    /// A Simulator does not pickle (nor copy): its integrator's state (the
    /// step-size controller's memory, the stored derivative, the method
    /// switch, the active path segment) and its `torque_fn` are not
    /// data that can be saved and restored faithfully. Raises TypeError
    /// saying what to pickle instead.
    fn __reduce__(&self) -> PyResult<()> {
        Err(PyTypeError::new_err(
            "a snake_rs.Simulator cannot be pickled or copied: its integrator's internal state \
             (step-size memory, stored derivative, method switch, path segment) and its torque_fn \
             are not saved. Pickle what you need instead: sim.scenario and sim.state (a new \
             Simulator(scenario) then set_state(state) starts from that state at t = 0), or the \
             Result of sim.record(times), which pickles with its arrays and metrics",
        ))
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

/// Two float64 arrays (φ_ref, φ̇_ref).
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// How often `advance_to` looks for Ctrl-C.
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// How long one chunk of steps between looks at the clock should take.
const CHUNK_TARGET: Duration = Duration::from_millis(5);

/// The number of steps `advance_to` takes between looks at the clock:
/// doubled while a chunk takes less than [`CHUNK_TARGET`], halved (down to
/// one step) when it takes more than twice that, so that the clock costs
/// nothing on a short snake and a chunk of slow steps (the stiff method
/// on a long snake: ~0.2 s a step at 1,000 links) never delays Ctrl-C by
/// more than about one step.
#[derive(Debug, Clone, Copy)]
struct ChunkSize {
    steps: u64,
}

impl Default for ChunkSize {
    fn default() -> Self {
        ChunkSize { steps: 1 }
    }
}

impl ChunkSize {
    /// The largest chunk (steps).
    const MAX: u64 = 1 << 12;

    fn adapt(&mut self, took: Duration) {
        if took < CHUNK_TARGET {
            self.steps = (self.steps * 2).min(Self::MAX);
        } else if took > 2 * CHUNK_TARGET {
            self.steps = (self.steps / 2).max(1);
        }
    }
}

thread_local! {
    /// The gaits of the simulators this thread is advancing, by object
    /// address: what `joint_references` answers from while the simulator
    /// itself is borrowed (called from its own `torque_fn`).
    static ADVANCING: RefCell<Vec<Answer>> = const { RefCell::new(Vec::new()) };
}

/// What `joint_references` needs of a simulator being advanced: its
/// object's address, its gait and its number of joints.
#[derive(Debug, Clone, Copy)]
struct Answer {
    key: usize,
    gait: Serpenoid,
    joints: usize,
}

/// An entry of [`ADVANCING`] while `advance_to`, `step` or `record` runs;
/// removed when dropped.
struct Advancing {
    key: usize,
}

impl Advancing {
    fn enter(slf: &Bound<'_, PySimulator>) -> PyResult<Advancing> {
        let this = slf
            .try_borrow()
            .map_err(|_| busy("advance_to, step or record"))?;
        let answer = Answer {
            key: slf.as_ptr() as usize,
            gait: *this.sim.model().gait(),
            joints: this.n_links() - 1,
        };
        ADVANCING.with_borrow_mut(|a| a.push(answer));
        Ok(Advancing { key: answer.key })
    }

    /// The gait and joint count of `slf` if this thread is advancing it.
    fn answer_for(slf: &Bound<'_, PySimulator>) -> Option<Answer> {
        let key = slf.as_ptr() as usize;
        ADVANCING.with_borrow(|a| a.iter().rev().find(|e| e.key == key).copied())
    }
}

impl Drop for Advancing {
    fn drop(&mut self) {
        ADVANCING.with_borrow_mut(|a| {
            if let Some(i) = a.iter().rposition(|e| e.key == self.key) {
                a.remove(i);
            }
        });
    }
}

/// Adds a note to pyo3's "Already mutably borrowed" raised by a
/// simulator's method called from inside its own `torque_fn`, saying what
/// works there instead (Python ≥ 3.11 shows notes with the traceback).
fn explain_borrow(py: Python<'_>, e: &PyErr) {
    if e.is_instance_of::<PyRuntimeError>(py) && e.to_string().contains("Already mutably borrowed")
    {
        let _ = e.value(py).call_method1(
            "add_note",
            (
                "a Simulator's methods are not available inside its own torque_fn (it is between \
              the stages of a step): use the (t, state) the function receives, and \
              sim.joint_references(t) for the gait's references",
            ),
        );
    }
}

/// The error of a method called while the simulator is advancing.
fn busy(what: &str) -> PyErr {
    PyRuntimeError::new_err(format!(
        "{what}: this Simulator is busy advancing (called from inside its own torque_fn, \
         or from another thread while it runs); inside torque_fn use the (t, state) it \
         receives and sim.joint_references(t)"
    ))
}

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
        let out = self
            .f
            .call1((t, state))
            .inspect_err(|e| explain_borrow(self.py, e))?;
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

/// One active contact between a link and an obstacle or a wall, at the
/// state `Simulator.contacts()` was called at (see there). Units: m, N,
/// N·m. Frozen; `to_dict()` gives its fields as a dict.
#[pyclass(name = "Contact", module = "snake_rs", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyContact {
    /// The link, from 0 (tail first).
    #[pyo3(get)]
    link: usize,
    /// "obstacle" (a peg) or "wall".
    #[pyo3(get)]
    kind: &'static str,
    /// The obstacle's or wall's index, from 0 (obstacles: the
    /// `[[obstacle]]` list, then the lattice's pegs).
    #[pyo3(get)]
    index: usize,
    /// Contact point q_c on the link's surface (m).
    #[pyo3(get)]
    point: (f64, f64),
    /// Unit normal ν, from the obstacle or wall towards the link.
    #[pyo3(get)]
    normal: (f64, f64),
    /// Penetration δ > 0 (m).
    #[pyo3(get)]
    penetration: f64,
    /// Normal force f_n ≥ 0 (N), along `normal`.
    #[pyo3(get)]
    f_n: f64,
    /// Tangential force f_t (N), along (−ν_y, ν_x); 0 on frictionless
    /// obstacles (`contact.friction = 0`).
    #[pyo3(get)]
    f_t: f64,
    /// The force on the link, f_n ν + f_t (−ν_y, ν_x) (N).
    #[pyo3(get)]
    force: (f64, f64),
    /// The force's torque about the link's CM (N·m).
    #[pyo3(get)]
    torque: f64,
}

impl From<snake_core::world::Contact> for PyContact {
    fn from(c: snake_core::world::Contact) -> Self {
        let (kind, index) = match c.with {
            snake_core::world::Touching::Obstacle(j) => ("obstacle", j),
            snake_core::world::Touching::Wall(j) => ("wall", j),
        };
        let f = c.force;
        PyContact {
            link: c.link,
            kind,
            index,
            point: (f.point[0], f.point[1]),
            normal: (f.normal[0], f.normal[1]),
            penetration: f.penetration,
            f_n: f.normal_force,
            f_t: f.tangential_force,
            force: (f.force[0], f.force[1]),
            torque: f.torque,
        }
    }
}

#[pymethods]
impl PyContact {
    /// The fields as a dict (points and vectors as tuples).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        dict.set_item("link", self.link)?;
        dict.set_item("kind", self.kind)?;
        dict.set_item("index", self.index)?;
        dict.set_item("point", self.point)?;
        dict.set_item("normal", self.normal)?;
        dict.set_item("penetration", self.penetration)?;
        dict.set_item("f_n", self.f_n)?;
        dict.set_item("f_t", self.f_t)?;
        dict.set_item("force", self.force)?;
        dict.set_item("torque", self.torque)?;
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "Contact(link={}, kind={:?}, index={}, point=({}, {}), normal=({}, {}), penetration={}, f_n={}, f_t={})",
            self.link,
            self.kind,
            self.index,
            self.point.0,
            self.point.1,
            self.normal.0,
            self.normal.1,
            self.penetration,
            self.f_n,
            self.f_t
        )
    }
}
