//! The live page's metrics: the core's one [`MetricsAccumulator`] over each
//! whole gait period of a live simulation, so that the page's readouts
//! (mean forward velocity, mean joint power, cost of transport, RMS
//! cross-track error "over the last period") are defined exactly as
//! `snake-cli run`'s metrics, from the same continuous extension and the
//! same quadrature.
//!
//! The periods are the grid t₀ + kT (k = 1, 2, …) from the start (or the
//! last restart) t₀, T = 2π/ω: the readout is the metrics of the last
//! whole period of that grid, and changes once per period. A change of ω
//! (or of what can end a run early: guidance on or off) starts a new grid
//! from the current time; other live changes (friction, gains, …) go into
//! the period under way from the time they were made, as they went into
//! the simulation. For a run from t = 0 reaching kT in one call (the
//! steps of `snake-cli run` with `simulation.duration = kT`), the readout
//! equals the CLI's metrics with `metrics.periods = 1`.

use snake_core::{
    Metrics, MetricsAccumulator, MetricsWindow, OdeSystem, SnakeModel, SolverError, Stepper,
};

/// The window of period `k` ≥ 1 of the grid from `anchor` (s): the last
/// whole period of a run of k·T from `anchor`, placed like the CLI's
/// (`MetricsWindow::last_periods` with one period).
fn window(anchor: f64, period: f64, k: u64) -> MetricsWindow {
    let end = anchor + k as f64 * period;
    MetricsWindow {
        start: (end - period).max(anchor),
        end,
        periods: 1,
    }
}

/// The metrics of the last whole gait period of a live simulation (see the
/// module's documentation).
#[derive(Debug, Clone)]
pub struct PeriodMetrics {
    /// A copy of the simulation's model, kept in step with it: the
    /// accumulator evaluates torques and references on it while the
    /// simulation keeps its own (and its stepper's stored derivative).
    model: SnakeModel,
    scratch: Vec<f64>,
    /// Start of the period grid (s).
    anchor: f64,
    /// Gait period T (s); ∞ for a static gait (no metrics).
    period: f64,
    may_end_early: bool,
    /// The period under way: its index k and its accumulator, with the CM
    /// where the accumulator started.
    current: Option<(u64, MetricsAccumulator, (f64, f64))>,
    last: Option<Metrics>,
}

impl PeriodMetrics {
    /// Metrics of `sim` from its current time on (a new grid there).
    pub fn new(sim: &snake_core::Simulation) -> PeriodMetrics {
        let mut metrics = PeriodMetrics {
            model: sim.model().clone(),
            scratch: vec![0.0; sim.state().len()],
            anchor: sim.time(),
            period: f64::INFINITY,
            may_end_early: false,
            current: None,
            last: None,
        };
        metrics.restart_grid(sim);
        metrics
    }

    /// A new grid from the simulation's current time.
    fn restart_grid(&mut self, sim: &snake_core::Simulation) {
        self.anchor = sim.time();
        self.period = sim.model().gait().period();
        self.may_end_early = sim.model().event_count() > 0;
        self.current = None;
        if self.period.is_finite() && self.period > 0.0 {
            let (t, state) = (sim.time(), sim.state());
            self.begin(1, t, state);
        }
    }

    /// Starts the accumulator of period `k` at the point (t, state) at or
    /// before its window's start.
    fn begin(&mut self, k: u64, t: f64, state: &[f64]) {
        let w = window(self.anchor, self.period, k);
        let mut acc =
            MetricsAccumulator::new(w, self.model.links(), self.may_end_early, self.period);
        acc.start(&mut self.model, t, state, &mut |_, _, _| {});
        let layout = self.model.layout();
        let position = (state[layout.px()], state[layout.py()]);
        self.current = Some((k, acc, position));
    }

    /// Takes a live change of the simulation's model (friction, gait,
    /// controller, guidance …) from its current time on; a new gait period
    /// or a change of what may end the run early starts a new grid (the
    /// last whole period's metrics stay until the next one completes).
    pub fn sync(&mut self, sim: &snake_core::Simulation) {
        self.model.clone_from(sim.model());
        let period = sim.model().gait().period();
        let may_end_early = sim.model().event_count() > 0;
        if period.to_bits() != self.period.to_bits() || may_end_early != self.may_end_early {
            self.restart_grid(sim);
        }
    }

    /// Adds the step the simulation just took; `segment_before` is the
    /// active path segment before it (a step that switched segments ended
    /// at the switch: its points before the end belong to the old one).
    pub fn add_step(
        &mut self,
        sim: &snake_core::Simulation,
        segment_before: Option<usize>,
    ) -> Result<(), SolverError> {
        let stepper = sim.stepper();
        let (t0, t1) = (stepper.t_previous(), stepper.t());
        let after = sim.model().guidance_segment();
        let cut = match (segment_before, after) {
            (Some(b), Some(a)) if a != b => Some((b, a)),
            _ => None,
        };
        let mut select = |m: &mut SnakeModel, t: f64, _: &[f64]| {
            if let Some((before, after)) = cut {
                m.set_guidance_segment(if t < t1 { before } else { after });
            }
        };
        while let Some((k, acc, start)) = self.current.as_mut() {
            acc.add_step(
                &mut self.model,
                t0,
                t1,
                |t, out| stepper.interpolate(t, out),
                stepper.y(),
                &mut self.scratch,
                &mut select,
            )?;
            let w = acc.window();
            if t1 < w.end {
                break;
            }
            // The period is complete: its metrics are the readout, and the
            // next period's accumulator takes this step from its start.
            self.last = acc.metrics(&self.model, *start, t1, stepper.y(), 0.0, sim.gravity());
            let next = *k + 1;
            stepper.interpolate(t0, &mut self.scratch)?;
            let state = std::mem::take(&mut self.scratch);
            self.begin(next, t0, &state);
            self.scratch = state;
        }
        if let Some(segment) = after {
            self.model.set_guidance_segment(segment);
        }
        Ok(())
    }

    /// The metrics of the last whole gait period, `None` before one has
    /// passed since the start, the last restart or the last change of ω,
    /// and for a static gait (ω = 0). Only the window metrics are
    /// meaningful here (the whole-run fields cover one period).
    pub fn last(&self) -> Option<&Metrics> {
        self.last.as_ref().filter(|m| m.window.periods >= 1)
    }
}

#[cfg(test)]
mod tests {
    use crate::{LiveSimulation, SetValue};
    use snake_core::{Metrics, Observation};
    use snake_scenario::run::{run_scenario, RunOptions};
    use snake_scenario::Scenario;

    /// `snake-cli run`'s metrics for `scenario` run for `duration` s with
    /// `metrics.periods = 1` (the CLI's own entry point).
    fn cli_metrics(scenario: &Scenario, duration: f64) -> Metrics {
        let mut s = scenario.clone();
        s.simulation.duration = duration;
        s.simulation.output_interval = duration;
        s.metrics.periods = Some(1);
        let valid = s.into_valid("test").unwrap();
        let mut samples: Vec<Observation> = Vec::new();
        let run = run_scenario(&valid, &RunOptions::default(), &mut samples).unwrap();
        run.report.metrics.unwrap()
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
    }

    /// The page's readouts against the CLI's metrics of a run to kT.
    fn assert_equal(page: &Metrics, cli: &Metrics, rel: f64) {
        assert_eq!(page.window.periods, 1);
        assert!(close(page.window.start, cli.window.start, 1e-12));
        assert!(close(page.window.end, cli.window.end, 1e-12));
        for (name, a, b) in [
            (
                "mean v_t",
                page.mean_forward_velocity,
                cli.mean_forward_velocity,
            ),
            ("mean power", page.mean_power, cli.mean_power),
            (
                "mean |power|",
                page.mean_absolute_power,
                cli.mean_absolute_power,
            ),
            ("energy", page.energy, cli.energy),
            ("RMS torque", page.rms_torque, cli.rms_torque),
            (
                "CoT",
                page.cost_of_transport.unwrap(),
                cli.cost_of_transport.unwrap(),
            ),
        ] {
            assert!(close(a, b, rel), "{name}: page {a} vs CLI {b}");
        }
        match (page.cross_track_error_rms, cli.cross_track_error_rms) {
            (Some(a), Some(b)) => assert!(close(a, b, rel), "cross-track RMS {a} vs {b}"),
            (None, None) => {}
            other => panic!("cross-track RMS {other:?}"),
        }
    }

    fn path_scenario() -> Scenario {
        let s = Scenario::paper()
            .with_override("gait.applied_to", "joints".into(), "test")
            .unwrap()
            .with_override(
                "guidance.waypoints",
                toml::Value::try_from(vec![[0.0, 0.3], [1.0, 0.3], [1.0, 2.0]]).unwrap(),
                "test",
            )
            .unwrap();
        s.with_override("guidance.kind", "path".into(), "test")
            .unwrap()
    }

    #[test]
    fn readouts_equal_the_cli_metrics_of_a_run_to_the_same_time() {
        for (scenario, k) in [(Scenario::paper(), 14u32), (path_scenario(), 9)] {
            let mut live = LiveSimulation::new(scenario.clone()).unwrap();
            let period = live.period();
            let end = f64::from(k) * period;
            assert!(live.period_metrics().is_none());
            // One call: the steps of the CLI's run to `end`.
            live.advance_to(end).unwrap();
            let page = live.period_metrics().unwrap().clone();
            let cli = cli_metrics(&scenario, end);
            assert_eq!(
                page.cross_track_error_rms.is_some(),
                k == 9,
                "path following"
            );
            assert_equal(&page, &cli, 1e-12);
            assert_eq!(
                live.mean_forward_velocity(),
                Some(page.mean_forward_velocity)
            );
            let e = live.live_energy().unwrap();
            assert_eq!(e.cost_of_transport, page.cost_of_transport);
            // Frame by frame at ×20 (a third of a second per frame): frame
            // landings change the steps, the metrics agree to the solver's
            // tolerance.
            let mut frames = LiveSimulation::new(scenario.clone()).unwrap();
            let mut t = 0.0;
            while t < end {
                t = (t + 1.0 / 3.0).min(end);
                frames.advance_to(t).unwrap();
            }
            assert_equal(frames.period_metrics().unwrap(), &cli, 5e-3);
        }
    }

    /// The mean over the last period against an independent quadrature:
    /// the trapezoid rule over the step ends of the same window.
    #[test]
    fn mean_velocity_is_the_integral_over_the_last_whole_period() {
        let mut live = LiveSimulation::new(Scenario::paper()).unwrap();
        let period = live.period();
        let (mut ts, mut vs) = (vec![0.0], vec![0.0]);
        let end = 6.0 * period + 0.4;
        while live.time() < end {
            live.step().unwrap();
            ts.push(live.time());
            vs.push(live.observation().forward_velocity);
        }
        let m = live.period_metrics().unwrap();
        // The last whole period of the grid from 0 before the end.
        assert!(close(m.window.end, 6.0 * period, 1e-12), "{:?}", m.window);
        assert!(close(m.window.start, 5.0 * period, 1e-12));
        // Trapezoid from the first step end at or after the window's start
        // to the last before its end (the ends: linear interpolation).
        let interp = |t: f64| {
            let i = ts.partition_point(|&s| s <= t);
            let (a, b) = (i - 1, i.min(ts.len() - 1));
            if a == b {
                return vs[a];
            }
            vs[a] + (vs[b] - vs[a]) * (t - ts[a]) / (ts[b] - ts[a])
        };
        let (a, b) = (m.window.start, m.window.end);
        let mut pts = vec![(a, interp(a))];
        pts.extend(
            ts.iter()
                .zip(&vs)
                .filter(|(t, _)| **t > a && **t < b)
                .map(|(t, v)| (*t, *v)),
        );
        pts.push((b, interp(b)));
        let integral: f64 = pts
            .windows(2)
            .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
            .sum();
        let mean = integral / (b - a);
        assert!(
            close(mean, m.mean_forward_velocity, 1e-4),
            "{mean} vs {}",
            m.mean_forward_velocity
        );
        assert!(m.mean_forward_velocity > 0.01);
    }

    #[test]
    fn a_new_frequency_starts_a_new_period_grid() {
        let mut live = LiveSimulation::new(Scenario::paper()).unwrap();
        let period = live.period();
        live.advance_to(2.5 * period).unwrap();
        let before = live.period_metrics().unwrap().clone();
        assert!(close(before.window.end, 2.0 * period, 1e-12));
        let t_change = live.time();
        live.set("gait.angular_frequency", &SetValue::Number(4.0))
            .unwrap();
        let new_period = live.period();
        // The last whole period stays the readout until a new one completes …
        live.advance_to(t_change + 0.9 * new_period).unwrap();
        assert_eq!(live.period_metrics(), Some(&before));
        // … one of the new period, from the change.
        live.advance_to(t_change + 1.1 * new_period).unwrap();
        let after = live.period_metrics().unwrap();
        assert!(
            close(after.window.start, t_change, 1e-12),
            "{:?}",
            after.window
        );
        assert!(close(
            after.window.end - after.window.start,
            new_period,
            1e-9
        ));
        // A static gait has no period and no readout after a restart.
        live.set("gait.angular_frequency", &SetValue::Number(0.0))
            .unwrap();
        live.reset();
        live.advance_to(3.0).unwrap();
        assert!(live.period_metrics().is_none());
    }
}
