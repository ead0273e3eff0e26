//! The run figures: the paper's Figs. 6-8 and body snapshots, from a
//! simulation or a trajectory CSV.

use super::*;
use snake_scenario::FromScenario;

/// A run kept in memory for plotting.
pub(crate) struct RunData {
    pub(crate) scenario: Scenario,
    pub(crate) obs: Vec<Observation>,
    pub(crate) metrics: Option<Metrics>,
    /// When an event ended the run early (`guidance.stop_at_end`), its
    /// time (s); unknown (`None`) for a run read from a CSV.
    pub(crate) stopped_at: Option<f64>,
}

/// Keeps every sample in memory; stops the run once `cancel` is set.
pub(crate) struct Collect<'a>(Vec<Observation>, &'a AtomicBool);

impl SampleSink for Collect<'_> {
    type Error = std::io::Error;
    fn sample(&mut self, observation: &Observation) -> Result<(), Self::Error> {
        self.0.push(observation.clone());
        Ok(())
    }
    fn step_done(&mut self, _t: f64) -> Result<(), Self::Error> {
        if self.1.load(Ordering::Relaxed) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::Interrupted,
                "interrupted",
            ));
        }
        Ok(())
    }
}

pub(crate) fn simulate(
    scenario: &Scenario,
    periods: Option<u32>,
    cancel: &AtomicBool,
) -> Result<RunData, Failure> {
    // Every sample is held for the figures: the written-trajectory limit.
    scenario
        .check_output_size("the scenario")
        .map_err(Failure::input)?;
    let valid = scenario.to_valid("scenario").map_err(Failure::input)?;
    let mut sim = Simulation::from_scenario(&valid).map_err(Failure::input)?;
    let window = metrics_window(scenario, periods).map_err(Failure::input)?;
    let mut sink = Collect(Vec::new(), cancel);
    let report = sim
        .run(&scenario.output_times(), Some(window), &mut sink)
        .map_err(|e| match e {
            RunError::Solver(e) => Failure::runtime(format!("simulation failed: {e}")),
            RunError::Sink(_) => Failure::interrupted("interrupted; no figures written"),
            other => Failure::input(other),
        })?;
    Ok(RunData {
        scenario: scenario.clone(),
        obs: sink.0,
        metrics: report.metrics,
        stopped_at: report.stopped_at,
    })
}

pub(crate) fn deg(v: f64) -> f64 {
    v.to_degrees()
}

/// Subscript digits: 12 → "₁₂".
pub(crate) fn sub(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| char::from_u32(0x2080 + c.to_digit(10).unwrap_or(0)).unwrap_or(c))
        .collect()
}

/// The run figures' options.
#[derive(Debug, Clone)]
pub struct RunFigures<'a> {
    /// Joints (1-based) whose reference and actual angle Fig. 8 shows.
    pub joints: &'a [usize],
    /// Seconds from the start shown in Figs. 6 and 8 (> 0).
    pub detail: f64,
    /// Number of body snapshots, evenly spread over the run.
    pub snapshots: usize,
    /// Average the metrics over the last K whole gait periods.
    pub periods: Option<u32>,
    /// Which files to write.
    pub formats: Formats,
}

/// Simulates `scenario` and writes the paper's Figs. 6, 7 and 8 and body
/// snapshots into `out_dir` (created if missing): `fig6_references`,
/// `fig7_cm_motion`, `fig8_tracking`, `body_snapshots`. With guidance on
/// (`[guidance]`), the path and its waypoints are drawn under the CM trail
/// (Fig. 7 (d) and the snapshots), Fig. 7 gains a row, (e) the cross-track
/// error e(t) (m; path following) or the heading θ̄ and θ̄_ref (heading
/// control) and (f) the heading or the joint offset φ0, and a fifth figure,
/// `guidance`, shows the course to scale beside e(t), θ̄ with θ̄_ref and
/// φ0. Without guidance the figures are as before. Returns the files
/// written and the run's metrics. A set `cancel` stops the simulation
/// (an `Interrupted` error; nothing is written).
pub fn run_figures(
    scenario: &Scenario,
    out_dir: &Path,
    opts: &RunFigures,
    cancel: &AtomicBool,
) -> Result<(Vec<PathBuf>, Option<Metrics>), Failure> {
    ensure_font()?;
    check_run_options(scenario, opts)?;
    std::fs::create_dir_all(out_dir).map_err(|e| {
        Failure::input(format!(
            "{}: cannot create the output directory: {e}",
            out_dir.display()
        ))
    })?;
    let data = simulate(scenario, opts.periods, cancel)?;
    let written = draw_run(&data, out_dir, opts)?;
    Ok((written, data.metrics))
}

/// Draws the run figures of [`run_figures`] from a trajectory CSV that
/// `snake-cli run` wrote for `scenario` (no simulating; the figures show
/// what the file holds). The CSV's columns must be those of `scenario`'s
/// robot; every value must be a finite number. There are no metrics (they
/// are integrated over the solver's steps, which a CSV does not hold), so
/// Fig. 7 shows no window mean.
pub fn run_figures_from_csv(
    scenario: &Scenario,
    csv: &Path,
    out_dir: &Path,
    opts: &RunFigures,
) -> Result<Vec<PathBuf>, Failure> {
    ensure_font()?;
    check_run_options(scenario, opts)?;
    let obs = read_trajectory(
        csv,
        scenario.robot.links as usize,
        scenario.guidance_columns(),
        scenario.has_contacts(),
    )?;
    std::fs::create_dir_all(out_dir).map_err(|e| {
        Failure::input(format!(
            "{}: cannot create the output directory: {e}",
            out_dir.display()
        ))
    })?;
    let data = RunData {
        scenario: scenario.clone(),
        obs,
        metrics: None,
        stopped_at: None,
    };
    draw_run(&data, out_dir, opts)
}

/// Reads a trajectory CSV (the columns of
/// [`snake_io::record::column_names_with`] for `links` links and the
/// scenario's guidance columns, then `contact_fn_1 … contact_fn_n` when
/// `contacts`: a scenario with obstacles or walls) into observations.
pub(crate) fn read_trajectory(
    path: &Path,
    links: usize,
    guidance: GuidanceColumns,
    contacts: bool,
) -> Result<Vec<Observation>, Failure> {
    use std::io::BufRead;
    let name = path.display();
    let file = std::fs::File::open(path)
        .map_err(|e| Failure::input(format!("{name}: cannot read the trajectory CSV: {e}")))?;
    let mut lines = std::io::BufReader::new(file).lines();
    let header = match lines.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => {
            return Err(Failure::input(format!(
                "{name}: cannot read the trajectory CSV: {e}"
            )))
        }
        None => {
            return Err(Failure::input(format!(
                "{name}: the trajectory CSV is empty"
            )))
        }
    };
    let header: Vec<&str> = header.trim_end().split(',').collect();
    let mut expected = snake_io::record::column_names_with(links, guidance);
    if contacts {
        expected.extend((1..=links).map(|i| format!("contact_fn_{i}")));
    }
    if header != expected {
        let file_contacts = header.contains(&"contact_fn_1");
        let in_file = header.iter().filter(|h| h.starts_with("theta_")).count();
        let file_guidance = if header.contains(&"integral_state") {
            GuidanceColumns::IntegralPath
        } else if header.contains(&"cross_track_error") {
            GuidanceColumns::Path
        } else if header.contains(&"heading_ref") {
            GuidanceColumns::Heading
        } else {
            GuidanceColumns::None
        };
        let kind_name = |g: GuidanceColumns| match g {
            GuidanceColumns::None => "\"none\"",
            GuidanceColumns::Heading => "\"heading\"",
            GuidanceColumns::Path => "\"path\"",
            GuidanceColumns::IntegralPath => "\"integral_path\"",
        };
        let why = if header.first() == Some(&"t") && in_file > 0 && in_file != links {
            format!(
                "it holds a {in_file}-link run and the scenario has robot.links = {links}; give the scenario the CSV came from"
            )
        } else if header.first() == Some(&"t") && file_guidance != guidance {
            format!(
                "its columns are those of a run with guidance.kind = {} and the scenario has guidance.kind = {}; give the scenario the CSV came from (with the same --set)",
                kind_name(file_guidance),
                kind_name(guidance)
            )
        } else if header.first() == Some(&"t") && file_contacts != contacts {
            if file_contacts {
                "it holds the contact_fn_* columns of a run with obstacles or walls, and the scenario has none; give the scenario the CSV came from (with the same --set)".to_string()
            } else {
                "the scenario has obstacles or walls, and the CSV has no contact_fn_* columns; give the scenario the CSV came from (with the same --set)".to_string()
            }
        } else if header.first() == Some(&"case") {
            "it is a sweep summary; draw it with `snake-cli plot sweep`".to_string()
        } else {
            format!(
                "its header is not that of a trajectory written by `snake-cli run` (expected `{}`, …)",
                expected[..4].join(",")
            )
        };
        return Err(Failure::input(format!("{name}: {why}")));
    }
    let n = links;
    let j = n.saturating_sub(1);
    let mut obs = Vec::new();
    for (row, line) in lines.enumerate() {
        let line = line.map_err(|e| Failure::input(format!("{name}: cannot read: {e}")))?;
        if line.trim().is_empty() {
            continue;
        }
        let line_no = row + 2;
        let mut values = Vec::with_capacity(expected.len());
        for (k, cell) in line.trim_end().split(',').enumerate() {
            let v: f64 = cell
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    Failure::input(format!(
                        "{name}: line {line_no}, column `{}`: `{cell}` is not a finite number",
                        expected.get(k).map(String::as_str).unwrap_or("(extra)")
                    ))
                })?;
            values.push(v);
        }
        if values.len() != expected.len() {
            return Err(Failure::input(format!(
                "{name}: line {line_no} has {} values; the header has {}",
                values.len(),
                expected.len()
            )));
        }
        let mut o = Observation::new(n);
        let mut at = 7;
        let mut take = |len: usize| {
            let part = values[at..at + len].to_vec();
            at += len;
            part
        };
        o.theta = take(n);
        o.theta_rate = take(n);
        o.phi = take(j);
        o.phi_ref = take(j);
        o.torques = take(j);
        o.x = take(n);
        o.y = take(n);
        o.t = values[0];
        o.px = values[1];
        o.py = values[2];
        o.vx = values[3];
        o.vy = values[4];
        o.forward_velocity = values[5];
        o.heading = values[6];
        o.power = take(1)[0];
        if guidance != GuidanceColumns::None {
            let g = take(guidance.names().len());
            let segment = g.get(3).copied().unwrap_or(0.0);
            if !(segment >= 0.0 && segment.fract() == 0.0 && segment < u32::MAX as f64) {
                return Err(Failure::input(format!(
                    "{name}: line {line_no}, column `segment`: `{segment}` is not a segment number (an integer ≥ 0)"
                )));
            }
            o.guidance = Some(GuidanceOutput {
                offset: g[0],
                heading_ref: g[1],
                cross_track_error: g.get(2).copied().unwrap_or(0.0),
                segment: segment as usize,
            });
            o.guidance_path = matches!(
                guidance,
                GuidanceColumns::Path | GuidanceColumns::IntegralPath
            );
            o.integral_state = g.get(4).copied();
        }
        if contacts {
            o.contact_normal = take(n);
        }
        obs.push(o);
    }
    if obs.len() < 2 {
        return Err(Failure::input(format!(
            "{name}: the trajectory has {} rows; figures need at least 2",
            obs.len()
        )));
    }
    Ok(obs)
}

/// The checks on the run-figure options, before any work.
pub(crate) fn check_run_options(scenario: &Scenario, opts: &RunFigures) -> Result<(), Failure> {
    let joints = scenario.robot.links as usize - 1;
    for &j in opts.joints {
        if j == 0 || j > joints {
            return Err(Failure::input(format!(
                "--joints {j}: the robot has joints 1 to {joints}"
            )));
        }
    }
    if !(opts.detail.is_finite() && opts.detail > 0.0) {
        return Err(Failure::input(format!(
            "--detail {}: must be a number of seconds > 0",
            opts.detail
        )));
    }
    Ok(())
}

/// Writes the four run figures of `data`.
pub(crate) fn draw_run(
    data: &RunData,
    out_dir: &Path,
    opts: &RunFigures,
) -> Result<Vec<PathBuf>, Failure> {
    let mut written = Vec::new();
    save(
        &fig6(data, opts.detail),
        out_dir,
        "fig6_references",
        opts.formats,
        &mut written,
    )?;
    save(
        &fig7(data),
        out_dir,
        "fig7_cm_motion",
        opts.formats,
        &mut written,
    )?;
    save(
        &fig8(data, opts.joints, opts.detail),
        out_dir,
        "fig8_tracking",
        opts.formats,
        &mut written,
    )?;
    save(
        &snapshots(data, opts.snapshots),
        out_dir,
        "body_snapshots",
        opts.formats,
        &mut written,
    )?;
    if let Some(fig) = guidance_figure(data) {
        save(&fig, out_dir, "guidance", opts.formats, &mut written)?;
    }
    Ok(written)
}

/// Every parameter that distinguishes runs, for figure titles: the robot,
/// the friction, the gait (its kind if not lateral undulation, its form,
/// α, ω, β, γ) and the controller (its kind, gains and torque limit).
pub(crate) fn scenario_note(s: &Scenario) -> String {
    use snake_scenario::{AppliedTo, ControllerKind, GaitKind};
    let g = &s.gait;
    let c = &s.controller;
    let kind = match g.kind {
        GaitKind::LateralUndulation => "",
        GaitKind::EelLike => "eel-like, ",
    };
    let form = match g.applied_to {
        AppliedTo::Links => "link form",
        AppliedTo::Joints => "joint form",
    };
    let controller = match c.kind {
        ControllerKind::Pd => format!("PD kp = {}, kd = {}", c.kp, c.kd),
        ControllerKind::PdReferenceRate => {
            format!("PD on φ̇ref kp = {}, kd = {}", c.kp, c.kd)
        }
        ControllerKind::FeedbackLinearizing => {
            format!("feedback-linearising kp = {}, kd = {}", c.kp, c.kd)
        }
        ControllerKind::External => "external torques".to_string(),
    };
    let limit = match c.max_torque {
        Some(m) => format!(", |u| ≤ {m} N·m"),
        None => String::new(),
    };
    format!(
        "n = {}, ct = {}, cn = {}, {kind}{form}, α = {}°, ω = {} rad/s, β = {}°, γ = {}°, {controller}{limit}",
        s.robot.links,
        s.friction.ct,
        s.friction.cn,
        g.amplitude_deg,
        g.angular_frequency,
        g.phase_shift_deg,
        g.offset_deg,
    )
}

pub(crate) fn fig6(d: &RunData, detail: f64) -> Grid {
    let gait = d.scenario.serpenoid();
    let n = d.scenario.robot.links as usize;
    let t_end = detail.min(d.scenario.simulation.duration);
    let obs: Vec<&Observation> = d.obs.iter().filter(|o| o.t <= t_end + 1e-12).collect();
    let mut panels = Vec::new();
    if gait.form == GaitForm::Links {
        let lines = (0..n)
            .map(|i| {
                let pts = obs
                    .iter()
                    .map(|o| (o.t, deg(gait.link_reference(o.t, i).0)))
                    .collect();
                Line::new(format!("θ{},ref", sub(i + 1)), color(i), pts)
            })
            .collect();
        panels.push(Panel {
            title: "(a) reference link angles (eqs. 20-21)".into(),
            x_desc: "time t (s)".into(),
            y_desc: "θi,ref (°)".into(),
            lines,
            legend: Some(SeriesLabelPosition::UpperRight),
            room_right: 0.1,
            ..Panel::default()
        });
    }
    let lines = (0..n - 1)
        .map(|j| {
            let pts = obs.iter().map(|o| (o.t, deg(o.phi_ref[j]))).collect();
            Line::new(format!("φ{},ref", sub(j + 1)), color(j), pts)
        })
        .collect();
    panels.push(Panel {
        title: format!(
            "({}) reference joint angles{}",
            if panels.is_empty() { "a" } else { "b" },
            if gait.form == GaitForm::Links {
                " φi,ref = θi,ref − θi+1,ref"
            } else {
                " (serpenoid on the joints)"
            }
        ),
        x_desc: "time t (s)".into(),
        y_desc: "φi,ref (°)".into(),
        lines,
        legend: Some(SeriesLabelPosition::UpperRight),
        room_right: 0.1,
        ..Panel::default()
    });
    let rows = panels.len();
    Grid {
        title: format!(
            "Fig. 6: serpenoid references ({})",
            scenario_note(&d.scenario)
        ),
        size: (1400, 420 * rows as u32 + 50),
        rows,
        cols: 1,
        panels,
    }
}

pub(crate) fn fig7(d: &RunData) -> Grid {
    let o = &d.obs;
    let series =
        |f: &dyn Fn(&Observation) -> f64| o.iter().map(|x| (x.t, f(x))).collect::<Vec<_>>();
    let mut velocity = Panel {
        title: "(a) CM velocity".into(),
        x_desc: "time t (s)".into(),
        y_desc: "velocity (m/s)".into(),
        lines: vec![
            Line::new("ṗx", color(0), series(&|x| x.vx)),
            Line::new("ṗy", color(1), series(&|x| x.vy)),
        ],
        legend: Some(SeriesLabelPosition::MiddleRight),
        ..Panel::default()
    };
    velocity.lines[1].width = 1;
    let mut forward = Panel {
        title: "(b) forward velocity vt = ṗx cos θh + ṗy sin θh (θh: heading)".into(),
        x_desc: "time t (s)".into(),
        y_desc: "vt (m/s)".into(),
        lines: vec![Line::new("vt", color(2), series(&|x| x.forward_velocity)).width(1)],
        legend: Some(SeriesLabelPosition::LowerRight),
        ..Panel::default()
    };
    if let Some(m) = &d.metrics {
        let v = m.mean_forward_velocity;
        forward.lines.push(
            Line::new(
                format!(
                    "mean over {:.1}-{:.1} s: {:.4} m/s",
                    m.window.start, m.window.end, v
                ),
                color(3),
                vec![(m.window.start, v), (m.window.end, v)],
            )
            .dashed()
            .width(3),
        );
    }
    let position = Panel {
        title: "(c) CM position".into(),
        x_desc: "time t (s)".into(),
        y_desc: "position (m)".into(),
        lines: vec![
            Line::new("px", color(0), series(&|x| x.px)),
            Line::new("py", color(1), series(&|x| x.py)),
        ],
        legend: Some(SeriesLabelPosition::UpperLeft),
        ..Panel::default()
    };
    let mut path = Panel {
        title: "(d) CM path in the plane (axes not to scale)".into(),
        x_desc: "px (m)".into(),
        y_desc: "py (m)".into(),
        lines: vec![Line::new(
            "CM path",
            color(4),
            o.iter().map(|x| (x.px, x.py)).collect(),
        )],
        dots: vec![
            (o[0].px, o[0].py, BLACK),
            (o[o.len() - 1].px, o[o.len() - 1].py, color(3)),
        ],
        labels: vec![
            (o[0].px, o[0].py, "  start".into(), false),
            (
                o[o.len() - 1].px,
                o[o.len() - 1].py,
                format!("t = {} s  ", o[o.len() - 1].t),
                true,
            ),
        ],
        legend: None,
        ..Panel::default()
    };
    let mut panels = vec![velocity, forward, position];
    if d.scenario.guidance.kind != GuidanceKind::None {
        // A run that ended at the end of its path ends between samples.
        path.labels[1].2 = format!("t = {} s  ", tick(o[o.len() - 1].t));
    }
    if let Some(points) = waypoints(&d.scenario) {
        path.title = "(d) CM path over the guidance path (yellow; axes not to scale)".into();
        let (lo, hi) = data_range(o.iter().map(|x| x.py).chain(points.iter().map(|p| p[1])));
        put_path_under(&mut path, points, Some(0.05 * (hi - lo)));
    }
    put_world_under(&mut path, &d.scenario);
    panels.push(path);
    // With guidance, a third row: what the guidance law sees.
    let extra = match d.scenario.guidance.kind {
        GuidanceKind::None => vec![],
        GuidanceKind::Path | GuidanceKind::IntegralPath => {
            vec![cross_track_panel(d, 'e'), heading_panel(d, 'f')]
        }
        GuidanceKind::Heading => vec![heading_panel(d, 'e'), offset_panel(d, 'f')],
    };
    let mut rows = 2 + usize::from(!extra.is_empty());
    let next = if extra.is_empty() {
        ['e', 'f']
    } else {
        ['g', 'h']
    };
    panels.extend(extra);
    // With obstacles or walls, a row of contact forces.
    if let Some(contact) = contact_panels(d, next) {
        panels.extend(contact);
        rows += 1;
    }
    Grid {
        title: format!(
            "Fig. 7: motion of the centre of mass ({})",
            scenario_note(&d.scenario)
        ),
        size: (1500, 500 * rows as u32),
        rows,
        cols: 2,
        panels,
    }
}

pub(crate) fn fig8(d: &RunData, joints: &[usize], detail: f64) -> Grid {
    let t_end = detail.min(d.scenario.simulation.duration);
    let obs: Vec<&Observation> = d.obs.iter().filter(|o| o.t <= t_end + 1e-12).collect();
    let n_joints = d.scenario.robot.links as usize - 1;
    let mut panels = Vec::new();
    for (k, &j) in joints.iter().enumerate() {
        let i = j - 1;
        panels.push(Panel {
            title: format!(
                "({}) joint {j}: reference and actual angle",
                (b'a' + k as u8) as char
            ),
            x_desc: "time t (s)".into(),
            y_desc: format!("φ{} (°)", sub(j)),
            lines: vec![
                Line::new(
                    format!("φ{},ref", sub(j)),
                    color(0),
                    obs.iter().map(|o| (o.t, deg(o.phi_ref[i]))).collect(),
                )
                .dashed()
                .width(3),
                Line::new(
                    format!("φ{}", sub(j)),
                    color(3),
                    obs.iter().map(|o| (o.t, deg(o.phi[i]))).collect(),
                ),
            ],
            legend: Some(SeriesLabelPosition::UpperRight),
            room_right: 0.1,
            ..Panel::default()
        });
    }
    let mut note = None;
    if let Some(m) = &d.metrics {
        note = Some(format!(
            "RMS over {:.1}-{:.1} s: {}",
            m.window.start,
            m.window.end,
            m.rms_tracking_error
                .iter()
                .enumerate()
                .map(|(i, e)| format!("{}: {:.2}°", i + 1, e.to_degrees()))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let errors = (0..n_joints)
        .map(|i| {
            let pts = obs
                .iter()
                .map(|o| (o.t, deg(o.phi_ref[i] - o.phi[i])))
                .collect();
            Line::new(format!("joint {}", i + 1), color(i), pts).width(1)
        })
        .collect();
    panels.push(Panel {
        title: format!(
            "({}) tracking errors φi,ref − φi, all joints",
            (b'a' + joints.len() as u8) as char
        ),
        x_desc: "time t (s)".into(),
        y_desc: "error (°)".into(),
        lines: errors,
        legend: Some(SeriesLabelPosition::UpperRight),
        room_right: 0.12,
        note,
        ..Panel::default()
    });
    if let Some(m) = &d.metrics {
        // The same errors in steady state: the last three periods (or the
        // metrics window if shorter), where the start-up transient is gone.
        let period = d.scenario.serpenoid().period();
        let start = (m.window.end - 3.0 * period).max(m.window.start);
        let steady: Vec<&Observation> = d.obs.iter().filter(|o| o.t >= start - 1e-12).collect();
        let lines = (0..n_joints)
            .map(|i| {
                let pts = steady
                    .iter()
                    .map(|o| (o.t, deg(o.phi_ref[i] - o.phi[i])))
                    .collect();
                Line::new(format!("joint {}", i + 1), color(i), pts)
            })
            .collect();
        panels.push(Panel {
            title: format!(
                "({}) tracking errors in steady state, {:.1}-{:.1} s",
                (b'a' + joints.len() as u8 + 1) as char,
                start,
                m.window.end
            ),
            x_desc: "time t (s)".into(),
            y_desc: "error (°)".into(),
            lines,
            legend: Some(SeriesLabelPosition::UpperRight),
            room_right: 0.12,
            ..Panel::default()
        });
    }
    let rows = panels.len();
    Grid {
        title: format!("Fig. 8: joint tracking ({})", scenario_note(&d.scenario)),
        size: (1400, 380 * rows as u32 + 50),
        rows,
        cols: 1,
        panels,
    }
}

/// The body at `count` instants, evenly spread over the run, drawn to
/// scale along the CM path.
pub(crate) fn snapshots(d: &RunData, count: usize) -> Grid {
    let l = d.scenario.robot.half_length;
    let n = d.scenario.robot.links as usize;
    let o = &d.obs;
    let count = count.clamp(1, o.len());
    let picks: Vec<usize> = if count == 1 {
        vec![o.len() - 1]
    } else {
        (0..count)
            .map(|k| k * (o.len() - 1) / (count - 1))
            .collect()
    };
    let mut lines =
        vec![Line::new("CM path", GREY, o.iter().map(|x| (x.px, x.py)).collect()).width(1)];
    let mut dots = Vec::new();
    let mut labels = Vec::new();
    for (k, &idx) in picks.iter().enumerate() {
        let s = &o[idx];
        let mut pts = vec![(s.x[0] - l * s.theta[0].cos(), s.y[0] - l * s.theta[0].sin())];
        for i in 0..n {
            pts.push((s.x[i] + l * s.theta[i].cos(), s.y[i] + l * s.theta[i].sin()));
        }
        let c = color(k);
        let head = pts[n];
        // Just above the body's highest point, the text running over the
        // body (ending there if that point is in the body's right half),
        // so that it stays by its body whichever way the snake heads.
        let (top_x, top) =
            pts.iter().copied().fold(
                (f64::NAN, f64::NEG_INFINITY),
                |a, p| if p.1 > a.1 { p } else { a },
            );
        let (left, right) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        labels.push((
            top_x,
            top + 0.25 * l,
            format!("t = {} s", tick(s.t)),
            top_x > 0.5 * (left + right),
        ));
        lines.push(Line::unlabelled(c, pts).width(4));
        dots.push((head.0, head.1, c));
        dots.push((s.px, s.py, BLACK));
    }
    let mut note =
        format!("coloured dot: head (front end of link {n}); black dot: CM; grey line: CM path");
    if let Some(points) = waypoints(&d.scenario) {
        let mut under = Panel {
            lines,
            dots,
            ..Panel::default()
        };
        put_path_under(&mut under, points, None);
        lines = under.lines;
        dots = under.dots;
        note.push_str("; yellow: the guidance path and its waypoints");
    }
    let mut panel = Panel {
        title: String::new(),
        x_desc: "x (m)".into(),
        y_desc: "y (m)".into(),
        lines,
        dots,
        labels,
        note: Some(note),
        equal_aspect: true,
        legend: None,
        ..Panel::default()
    };
    put_world_under(&mut panel, &d.scenario);
    let xs: Vec<f64> = panel
        .lines
        .iter()
        .flat_map(|li| li.points.iter().map(|p| p.0))
        .chain(panel.extent.iter().map(|p| p.0))
        .collect();
    let ys: Vec<f64> = panel
        .lines
        .iter()
        .flat_map(|li| li.points.iter().map(|p| p.1))
        .chain(panel.extent.iter().map(|p| p.1))
        .collect();
    let (x0, x1) = data_range(xs.into_iter());
    let (y0, y1) = data_range(ys.into_iter().chain([f64::NAN]));
    // Size the figure so the body is drawn to scale.
    let width = 1500u32;
    let plot_w = (width - 110) as f64;
    let plot_h = (plot_w * (y1 - y0 + 0.6 * l) / (x1 - x0)).clamp(220.0, 900.0);
    let height = plot_h as u32 + 170;
    Grid {
        title: format!("Body snapshots, to scale ({})", scenario_note(&d.scenario)),
        size: (width, height),
        rows: 1,
        cols: 1,
        panels: vec![panel],
    }
}
