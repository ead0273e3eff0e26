//! Sweep figures: metric-vs-parameter line plots and heat maps of a
//! sweep summary.

use super::*;

/// Axis label with units for a scenario key.
pub fn key_label(key: &str) -> String {
    let known = match key {
        "robot.links" => "number of links n",
        "robot.half_length" => "half link length l (m)",
        "robot.mass" => "link mass m (kg)",
        "robot.inertia" => "link inertia J (kg·m²)",
        "friction.ct" => "tangential friction ct (N·s/m)",
        "friction.cn" => "normal friction cn (N·s/m)",
        "gait.amplitude_deg" => "amplitude α (°)",
        "gait.angular_frequency" => "angular frequency ω (rad/s)",
        "gait.phase_shift_deg" => "phase shift β (°)",
        "gait.offset_deg" => "offset γ (°)",
        "controller.kp" => "proportional gain kp (N·m/rad)",
        "controller.kd" => "derivative gain kd (N·m·s/rad)",
        "solver.rtol" => "relative tolerance",
        "solver.atol" => "absolute tolerance",
        "simulation.duration" => "duration T (s)",
        _ => return key.to_string(),
    };
    known.to_string()
}

/// Axis label with units for a summary column.
pub fn metric_label(name: &str) -> String {
    let known = match name {
        "mean_forward_velocity" => "mean forward velocity (m/s)",
        "distance" => "distance |p(T) − p(0)| (m)",
        "displacement_x" => "displacement px(T) − px(0) (m)",
        "final_heading" => "final heading (rad)",
        "max_abs_py" => "max |py| (m)",
        "rms_tracking_error_max" => "largest RMS tracking error (rad)",
        "accepted_steps" => "accepted steps",
        "rejected_steps" => "rejected steps",
        "rhs_evaluations" => "RHS evaluations",
        _ => {
            if let Some(j) = name.strip_prefix("rms_tracking_error_") {
                return format!("RMS tracking error, joint {j} (rad)");
            }
            return name.to_string();
        }
    };
    known.to_string()
}

/// Default metrics drawn from a sweep.
pub const DEFAULT_SWEEP_METRICS: &[&str] = &["mean_forward_velocity", "displacement_x"];

pub(crate) fn parse_cell(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// A heat map of one metric over a grid.
pub(crate) struct HeatMap {
    pub(crate) title: String,
    pub(crate) row_key: String,
    pub(crate) col_key: String,
    pub(crate) row_values: Vec<String>,
    pub(crate) col_values: Vec<String>,
    /// `cells[r][c]`; None for a failed case.
    pub(crate) cells: Vec<Vec<Option<f64>>>,
    pub(crate) metric: String,
    /// The best case's cell (row, column), outlined.
    pub(crate) best: Option<(usize, usize)>,
}

/// Viridis, by linear interpolation between 9 of its colours.
pub(crate) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl Figure for HeatMap {
    fn size(&self) -> (u32, u32) {
        (1300, 900)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let root = root.titled(&self.title, (FONT, title_size(root, &self.title, 26)))?;
        let (main, bar) = root.split_horizontally(1100);
        let (nr, nc) = (self.row_values.len(), self.col_values.len());
        let values: Vec<f64> = self.cells.iter().flatten().flatten().copied().collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 0.5, lo + 0.5)
        } else {
            (0.0, 1.0)
        };
        let norm = |v: f64| (v - lo) / (hi - lo);
        let mut chart = ChartBuilder::on(&main)
            .margin(15)
            .x_label_area_size(70)
            .y_label_area_size(110)
            .build_cartesian_2d(-0.5..nc as f64 - 0.5, -0.5..nr as f64 - 0.5)?;
        let index_label = |values: &[String], v: f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < values.len() {
                values[i as usize].clone()
            } else {
                String::new()
            }
        };
        let xf = |v: &f64| index_label(&self.col_values, *v);
        let yf = |v: &f64| index_label(&self.row_values, *v);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(key_label(&self.col_key))
            .y_desc(key_label(&self.row_key))
            .x_labels(nc.min(12) + 1)
            .y_labels(nr.min(12) + 1)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .label_style((FONT, 17))
            .axis_desc_style((FONT, 20))
            .draw()?;
        let mut rects = Vec::new();
        for (r, row) in self.cells.iter().enumerate() {
            for (c, cell) in row.iter().enumerate() {
                let (x, y) = (c as f64, r as f64);
                let fill = match cell {
                    Some(v) => viridis(norm(*v)).filled(),
                    None => RGBColor(220, 220, 220).filled(),
                };
                rects.push(Rectangle::new(
                    [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                    fill,
                ));
            }
        }
        chart.draw_series(rects)?;
        if let Some((r, c)) = self.best {
            let (x, y) = (c as f64, r as f64);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.47, y - 0.47), (x + 0.47, y + 0.47)],
                ShapeStyle::from(&BEST).stroke_width(4),
            )))?;
        }
        if nr * nc <= 120 {
            let texts = self.cells.iter().enumerate().flat_map(|(r, row)| {
                row.iter().enumerate().map(move |(c, cell)| {
                    let (s, dark) = match cell {
                        Some(v) => (tick(*v), norm(*v) > 0.6),
                        None => ("failed".to_string(), true),
                    };
                    let color = if dark { BLACK } else { WHITE };
                    Text::new(
                        s,
                        (c as f64, r as f64),
                        (FONT, 14).into_font().color(&color).pos(
                            plotters::style::text_anchor::Pos::new(
                                plotters::style::text_anchor::HPos::Center,
                                plotters::style::text_anchor::VPos::Center,
                            ),
                        ),
                    )
                })
            });
            chart.draw_series(texts)?;
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(15)
            .margin_bottom(85)
            .margin_right(10)
            .y_label_area_size(80)
            .caption(metric_label(&self.metric), (FONT, 15))
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        let cbf = |v: &f64| axis_tick(*v, hi - lo);
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(8)
            .y_label_formatter(&cbf)
            .label_style((FONT, 15))
            .draw()?;
        let steps = 200;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis(k as f64 / (steps - 1) as f64).filled(),
            )
        }))?;
        Ok(())
    }
}

/// Draws a sweep summary: for one parameter, one panel per metric against
/// the parameter (`{prefix}.png`); for two, a heat map per metric
/// (`{prefix}_heatmap_{metric}.png`). `log_x[i]` puts parameter i on a log
/// axis (line plots only; heat maps are indexed by case).
pub fn sweep_figures(
    table: &Summary,
    dir: &Path,
    prefix: &str,
    title: Option<&str>,
    metrics: &[String],
    log_x: &[bool],
    formats: Formats,
) -> Result<Vec<PathBuf>, Failure> {
    ensure_font()?;
    let params = table.parameter_names().to_vec();
    let status = table
        .column("status")
        .ok_or_else(|| Failure::input("summary has no `status` column"))?;
    let mut metric_cols = Vec::new();
    for m in metrics {
        let c = table.column(m).ok_or_else(|| {
            Failure::input(format!(
                "--metric {m}: no such column in the summary; columns: {}",
                table.header.join(", ")
            ))
        })?;
        metric_cols.push((m.clone(), c));
    }
    let ok = |row: &Vec<String>| row.get(status).map(String::as_str) == Some("ok");
    let failed = table.rows.iter().filter(|r| !ok(r)).count();
    let failed_note = if failed > 0 {
        Some(format!("{failed} failed case(s) not shown"))
    } else {
        None
    };
    let mut written = Vec::new();
    match params.len() {
        1 => {
            let log = log_x.first().copied().unwrap_or(false);
            let key = &params[0];
            let mut panels = Vec::new();
            for (k, (m, c)) in metric_cols.iter().enumerate() {
                let mut pts = Vec::new();
                for row in table.rows.iter().filter(|r| ok(r)) {
                    if let (Some(x), Some(y)) =
                        (parse_cell(&row[1]), row.get(*c).and_then(|s| parse_cell(s)))
                    {
                        let x = if log { x.log10() } else { x };
                        if x.is_finite() {
                            pts.push((x, y));
                        }
                    }
                }
                // The best case (Summary::best: the same rule as the
                // summary's "best" lines), ringed and labelled.
                let (mut dots, mut labels) = (Vec::new(), Vec::new());
                if let Some(best) = table.best(m) {
                    if let Some(x) = parse_cell(&table.rows[best.row][1]) {
                        let x = if log { x.log10() } else { x };
                        let (lo, hi) = data_range(pts.iter().map(|q| q.0));
                        let right = x > 0.5 * (lo + hi);
                        if x.is_finite() {
                            dots.push((x, best.value, BEST));
                            labels.push((
                                x,
                                best.value,
                                format!(" best {} ", tick(best.value)),
                                right,
                            ));
                        }
                    }
                }
                panels.push(Panel {
                    title: format!("({}) {}", (b'a' + k as u8) as char, metric_label(m)),
                    x_desc: key_label(key),
                    y_desc: metric_label(m),
                    lines: vec![Line::unlabelled(color(k), pts).markers()],
                    dots,
                    labels,
                    x_log10: log,
                    note: failed_note.clone(),
                    ..Panel::default()
                });
            }
            let cols = panels.len().clamp(1, 2);
            let rows = panels.len().div_ceil(cols).max(1);
            let grid = Grid {
                title: title
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("Sweep over {}", key_label(key))),
                size: (750 * cols as u32, 560 * rows as u32 + 50),
                rows,
                cols,
                panels,
            };
            save(&grid, dir, prefix, formats, &mut written)?;
        }
        2 => {
            let distinct = |col: usize| {
                let mut seen: Vec<String> = Vec::new();
                for row in &table.rows {
                    if !seen.contains(&row[col]) {
                        seen.push(row[col].clone());
                    }
                }
                seen
            };
            let row_values = distinct(1);
            let col_values = distinct(2);
            for (m, c) in &metric_cols {
                let mut cells = vec![vec![None; col_values.len()]; row_values.len()];
                for row in &table.rows {
                    let r = row_values.iter().position(|v| *v == row[1]).unwrap_or(0);
                    let k = col_values.iter().position(|v| *v == row[2]).unwrap_or(0);
                    cells[r][k] = if ok(row) {
                        row.get(*c).and_then(|s| parse_cell(s))
                    } else {
                        None
                    };
                }
                let map = HeatMap {
                    title: match title {
                        Some(t) => format!("{t}: {}", metric_label(m)),
                        None => format!("{} over {} × {}", metric_label(m), params[0], params[1]),
                    },
                    row_key: params[0].clone(),
                    col_key: params[1].clone(),
                    row_values: row_values.clone(),
                    col_values: col_values.clone(),
                    cells,
                    metric: m.clone(),
                    best: table.best(m).map(|b| {
                        let row = &table.rows[b.row];
                        (
                            row_values.iter().position(|v| *v == row[1]).unwrap_or(0),
                            col_values.iter().position(|v| *v == row[2]).unwrap_or(0),
                        )
                    }),
                };
                save(
                    &map,
                    dir,
                    &format!("{prefix}_heatmap_{m}"),
                    formats,
                    &mut written,
                )?;
            }
        }
        n => {
            return Err(Failure::input(format!(
                "the summary has {n} parameter columns; plots need one or two"
            )))
        }
    }
    Ok(written)
}
