//! `snake_rs._render_frame`: one animation frame of a snake state, drawn by
//! the same code as `snake-cli animate` (`snake_plot::animate`), as a
//! numpy array, for the Gymnasium environments' `render()`.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use snake_core::banded::chain_link_positions;
use snake_plot::animate::{draw_frame, Pose, Scene, View};

use crate::scenario::PyScenario;

/// Draws the snake of `state` (θ_1..θ_n, px, py, θ̇_1..θ̇_n, ṗx, ṗy, the
/// layout of `Simulator.state`) with links of half length `half_length`
/// (m), its CM `trail` [(x, y), …] (m), the `waypoints` [[x, y], …] (m) of
/// a path and a time stamp `time` (s), in a `width`×`height` image centred
/// on the CM showing `span` metres across the smaller side, over the
/// world of `scenario` (its pegs, walls and friction patches, as `snake-cli
/// animate` and `plot run` draw them), if given. Returns an array
/// (height, width, 3) of uint8 RGB. Non-finite input is a ValueError.
#[pyfunction]
#[pyo3(signature = (state, half_length, trail, waypoints=None, time=None, width=480, height=480, span=4.0, center=None, scenario=None))]
#[allow(clippy::too_many_arguments)]
pub fn _render_frame<'py>(
    py: Python<'py>,
    state: Vec<f64>,
    half_length: f64,
    trail: Vec<(f64, f64)>,
    waypoints: Option<Vec<[f64; 2]>>,
    time: Option<f64>,
    width: u32,
    height: u32,
    span: f64,
    center: Option<(f64, f64)>,
    scenario: Option<PyRef<'py, PyScenario>>,
) -> PyResult<Bound<'py, PyAny>> {
    if state.len() < 8 || !state.len().is_multiple_of(2) {
        return Err(PyValueError::new_err(format!(
            "state has {} values; a snake of n ≥ 2 links has 2n + 4",
            state.len()
        )));
    }
    let finite = state.iter().all(|v| v.is_finite())
        && trail.iter().all(|p| p.0.is_finite() && p.1.is_finite())
        && waypoints.iter().flatten().flatten().all(|v| v.is_finite())
        && time.is_none_or(f64::is_finite)
        && center.is_none_or(|c| c.0.is_finite() && c.1.is_finite());
    if !finite {
        return Err(PyValueError::new_err(
            "render: the state, trail, waypoints, time and center must be finite",
        ));
    }
    if !(half_length.is_finite() && half_length > 0.0) {
        return Err(PyValueError::new_err(format!(
            "half_length = {half_length}: must be a finite number > 0"
        )));
    }
    if !(span.is_finite() && span > 0.0) {
        return Err(PyValueError::new_err(format!(
            "span = {span}: must be a finite number > 0 (m)"
        )));
    }
    for (name, v) in [("width", width), ("height", height)] {
        if !(16..=4096).contains(&v) {
            return Err(PyValueError::new_err(format!(
                "{name} = {v}: must be from 16 to 4096 pixels"
            )));
        }
    }
    let n = (state.len() - 4) / 2;
    let theta = &state[..n];
    let cm = (state[n], state[n + 1]);
    let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
    chain_link_positions(half_length, theta, cm, &mut x, &mut y);
    let view = View {
        center: center.unwrap_or(cm),
        scale: f64::from(width.min(height)) / span,
    };
    let pose = Pose {
        x: &x,
        y: &y,
        theta,
        half_length,
    };
    let world = scenario.as_ref().and_then(|s| s.inner.world_spec());
    let scene = Scene {
        trail: &trail,
        waypoints: waypoints.as_deref(),
        time,
        note: None,
        world: world.as_ref(),
    };
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    py.detach(|| draw_frame(&mut pixels, width, height, &view, &pose, &scene))
        .map_err(|e| PyValueError::new_err(format!("render: {e:?}")))?;
    let array = PyArray1::from_vec(py, pixels);
    Ok(array
        .reshape([height as usize, width as usize, 3])?
        .into_any())
}
