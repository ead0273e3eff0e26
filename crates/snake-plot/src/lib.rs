//! # snake-plot: the figures of snake-rs
//!
//! Figures as PNG and SVG (plotters): the paper's Figs. 6-8 and body
//! snapshots from a run ([`run_figures`]), metric-vs-parameter plots and
//! heat maps from a sweep summary ([`sweep_figures`]). Front ends (the
//! CLI) parse arguments and report the files written; the drawing is here.
//!
//! Text is drawn with ab_glyph from a TrueType font loaded at run time
//! (`SNAKE_FONT`, or Debian's fonts-dejavu-core DejaVuSans.ttf), so no
//! system font library is needed.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, ImageEncoder};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use snake_core::output::OutputFile;
use snake_core::scenario::read_bounded;
use std::sync::atomic::{AtomicBool, Ordering};

use snake_core::guidance::GuidanceOutput;
use snake_core::record::GuidanceColumns;
use snake_core::scenario::GuidanceKind;
use snake_core::{GaitForm, Metrics, Observation, RunError, SampleSink, Scenario, Simulation};
use snake_study::{metrics_window, Error, Summary};

mod optimize;
pub use optimize::optimize_figure;

/// Errors of this crate (the study's: a kind and a message).
type Failure = Error;

/// Where the font is looked for unless `SNAKE_FONT` names another file.
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
const FONT: &str = "sans-serif";

/// Loads and registers the font once; a clear error if it is missing.
pub fn ensure_font() -> Result<(), Failure> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let path = std::env::var_os("SNAKE_FONT")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from(DEFAULT_FONT));
            // Fonts run to a few MB (CJK ones to ~20 MB).
            let bytes = read_bounded(&path, 64 << 20).map_err(|e| {
                format!(
                    "cannot read the font {}: {e}; the figures need a TrueType font: install Debian's \
                     fonts-dejavu-core (apt-get install fonts-dejavu-core) or set SNAKE_FONT to a .ttf file",
                    path.display()
                )
            })?;
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FONT, FontStyle::Normal, bytes)
                .map_err(|_| format!("{}: not a usable TrueType/OpenType font", path.display()))
        })
        .clone()
        .map_err(Failure::runtime)
}

/// Which files to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formats {
    /// PNG only.
    Png,
    /// SVG only.
    Svg,
    /// PNG and SVG.
    Both,
}

/// A drawing error (any backend's), as text.
#[derive(Debug)]
pub struct PlotError(String);

impl<E: std::error::Error> From<E> for PlotError {
    fn from(e: E) -> Self {
        PlotError(e.to_string())
    }
}

/// A figure that can be drawn on any backend.
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// Writes `dir/stem.png` and/or `dir/stem.svg`, each an [`OutputFile`]
/// (it appears only when complete; an existing figure is replaced whole).
fn save(
    fig: &impl Figure,
    dir: &Path,
    stem: &str,
    formats: Formats,
    written: &mut Vec<PathBuf>,
) -> Result<(), Failure> {
    let fail = |path: &Path, e: PlotError| {
        Failure::runtime(format!(
            "{}: cannot draw the figure: {}",
            path.display(),
            e.0
        ))
    };
    if formats != Formats::Svg {
        let path = dir.join(format!("{stem}.png"));
        let (output, file) = OutputFile::create(&path).map_err(Failure::runtime)?;
        (|| {
            // Draw into memory, then encode with the best compression
            // (plotters' own encoder favours speed: files 2-3 times larger).
            let (w, h) = fig.size();
            let mut pixels = vec![0u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
                root.fill(&WHITE)?;
                fig.draw(&root)?;
                root.present()?;
            }
            let mut file = std::io::BufWriter::new(file);
            PngEncoder::new_with_quality(&mut file, CompressionType::Best, FilterType::Adaptive)
                .write_image(&pixels, w, h, ColorType::Rgb8)?;
            file.flush()?;
            Ok::<(), PlotError>(())
        })()
        .map_err(|e| fail(&path, e))?;
        output.commit().map_err(Failure::runtime)?;
        written.push(path);
    }
    if formats != Formats::Png {
        let path = dir.join(format!("{stem}.svg"));
        let (output, mut file) = OutputFile::create(&path).map_err(Failure::runtime)?;
        (|| {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
                root.fill(&WHITE)?;
                fig.draw(&root)?;
                root.present()?;
            }
            file.write_all(svg.as_bytes())?;
            Ok::<(), PlotError>(())
        })()
        .map_err(|e| fail(&path, e))?;
        output.commit().map_err(Failure::runtime)?;
        written.push(path);
    }
    Ok(())
}

// ---------------------------------------------------------------- panels

/// Ten well-separated colours (matplotlib's tab10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

const GREY: RGBColor = RGBColor(150, 150, 150);
/// The mark of a sweep's best case.
const BEST: RGBColor = RGBColor(214, 39, 40);

/// One polyline of a panel.
#[derive(Clone)]
struct Line {
    label: Option<String>,
    color: RGBColor,
    points: Vec<(f64, f64)>,
    dashed: bool,
    width: u32,
    markers: bool,
}

impl Line {
    fn new(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Line {
        Line {
            label: Some(label.into()),
            color,
            points,
            dashed: false,
            width: 2,
            markers: false,
        }
    }
    fn unlabelled(color: RGBColor, points: Vec<(f64, f64)>) -> Line {
        Line {
            label: None,
            ..Line::new("", color, points)
        }
    }
    fn dashed(mut self) -> Line {
        self.dashed = true;
        self
    }
    fn width(mut self, w: u32) -> Line {
        self.width = w;
        self
    }
    fn markers(mut self) -> Line {
        self.markers = true;
        self
    }
}

/// A 2-D line chart.
#[derive(Clone, Default)]
struct Panel {
    title: String,
    x_desc: String,
    y_desc: String,
    lines: Vec<Line>,
    /// Filled dots with a colour.
    dots: Vec<(f64, f64, RGBColor)>,
    /// Text at data coordinates.
    /// Text at data coordinates; `true` to end the text there (anchor right).
    labels: Vec<(f64, f64, String, bool)>,
    /// Tick labels of x show 10^x (the data are log10 values).
    x_log10: bool,
    /// Same scale on both axes (the figure must be sized to suit).
    equal_aspect: bool,
    legend: Option<SeriesLabelPosition>,
    /// Text in the panel's top left corner, below the title.
    note: Option<String>,
    /// Extra room on the right, as a fraction of the x span (for a legend).
    room_right: f64,
}

fn data_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        0.05 * span
    } else {
        // A constant (e.g. py = 0 under isotropic friction): show it in
        // the middle of a small range.
        lo.abs().max(1e-3) * 0.5
    };
    (lo - pad, hi + pad)
}

/// Tick label text: at most 4 significant digits, no float noise.
fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let digits = (3 - a.log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// A tick label on an axis spanning `span`: a value within a billionth
/// of the span of zero is the zero tick (float noise such as −2.8e-17
/// from the tick arithmetic), printed 0.
fn axis_tick(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        "0".into()
    } else {
        tick(v)
    }
}

/// Where a panel's data went: its axis ranges and its plotting area in
/// pixels (for tests that look at the pixels of a drawn panel).
#[derive(Debug, Clone, PartialEq)]
struct PanelMap {
    x: (f64, f64),
    y: (f64, f64),
    pixels: (std::ops::Range<i32>, std::ops::Range<i32>),
}

#[cfg(test)]
impl PanelMap {
    /// The pixel of data point (x, y), to within a pixel's rounding.
    fn to_pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let (px, py) = &self.pixels;
        let fx = (x - self.x.0) / (self.x.1 - self.x.0);
        let fy = (y - self.y.0) / (self.y.1 - self.y.0);
        (
            px.start + (fx * f64::from(px.end - px.start)).round() as i32,
            py.end - (fy * f64::from(py.end - py.start)).round() as i32,
        )
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<PanelMap, PlotError> {
    let xs = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.0))
        .chain(p.dots.iter().map(|d| d.0));
    let ys = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.1))
        .chain(p.dots.iter().map(|d| d.1));
    let (mut x0, mut x1) = data_range(xs);
    x1 += p.room_right * (x1 - x0);
    let (mut y0, mut y1) = data_range(ys);
    let (left, bottom, top, right) = (90u32, 60u32, 40u32, 20u32);
    if p.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let pw = w.saturating_sub(left + right).max(1) as f64;
        let ph = h.saturating_sub(bottom + top + 10).max(1) as f64;
        let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        x0 = cx - scale * pw / 2.0;
        x1 = cx + scale * pw / 2.0;
        y0 = cy - scale * ph / 2.0;
        y1 = cy + scale * ph / 2.0;
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 24))
        .margin_top(8)
        .margin_left(14)
        .margin_right(right)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let x_fmt = |v: &f64| {
        if p.x_log10 {
            tick(10f64.powf(*v))
        } else {
            axis_tick(*v, x1 - x0)
        }
    };
    let y_fmt = |v: &f64| axis_tick(*v, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 17))
        .axis_desc_style((FONT, 19))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .x_labels(8)
        .y_labels(7)
        .draw()?;
    let mut any_label = false;
    for line in &p.lines {
        let style = ShapeStyle::from(&line.color).stroke_width(line.width);
        let pts = line
            .points
            .iter()
            .copied()
            .filter(|q| q.0.is_finite() && q.1.is_finite());
        let series = if line.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 10, 6, style))?
        } else {
            chart.draw_series(LineSeries::new(pts, style))?
        };
        if let Some(label) = &line.label {
            any_label = true;
            let c = line.color;
            let dashed = line.dashed;
            series.label(label.as_str()).legend(move |(x, y)| {
                let style = ShapeStyle::from(&c).stroke_width(3);
                if dashed {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (8, 0)], style)
                        + PathElement::new(vec![(14, 0), (22, 0)], style)
                } else {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (22, 0)], style)
                        + PathElement::new(vec![(0, 0), (0, 0)], style)
                }
            });
        }
        if line.markers {
            let c = line.color;
            chart.draw_series(
                line.points
                    .iter()
                    .filter(|q| q.0.is_finite() && q.1.is_finite())
                    .map(move |&q| Circle::new(q, 4, c.filled())),
            )?;
        }
    }
    chart.draw_series(
        p.dots
            .iter()
            .map(|&(x, y, c)| Circle::new((x, y), 5, c.filled())),
    )?;
    chart.draw_series(p.labels.iter().map(|(x, y, s, right)| {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let h = if *right { HPos::Right } else { HPos::Left };
        Text::new(
            s.clone(),
            (*x, *y),
            (FONT, 16)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(h, VPos::Bottom)),
        )
    }))?;
    if let Some(note) = &p.note {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        chart.draw_series(std::iter::once(Text::new(
            note.clone(),
            (x0 + 0.015 * (x1 - x0), y1 - 0.03 * (y1 - y0)),
            (FONT, 16)
                .into_font()
                .color(&RGBColor(60, 60, 60))
                .pos(Pos::new(HPos::Left, VPos::Top)),
        )))?;
    }
    if any_label {
        if let Some(pos) = p.legend.clone() {
            chart
                .configure_series_labels()
                .position(pos)
                .label_font((FONT, 16))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .margin(10)
                .draw()?;
        }
    }
    Ok(PanelMap {
        x: (x0, x1),
        y: (y0, y1),
        pixels: chart.plotting_area().get_pixel_range(),
    })
}

/// Panels laid out in a grid, with an overall title.
struct Grid {
    title: String,
    size: (u32, u32),
    rows: usize,
    cols: usize,
    panels: Vec<Panel>,
}

impl Figure for Grid {
    fn size(&self) -> (u32, u32) {
        self.size
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let body = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(&self.title, (FONT, title_size(root, &self.title, 28)))?
        };
        let areas = body.split_evenly((self.rows, self.cols));
        for (area, panel) in areas.iter().zip(&self.panels) {
            draw_panel(area, panel)?;
        }
        Ok(())
    }
}

/// The largest font size up to `max` (and down to 12) at which `title`
/// fits the width of `area` (long titles name every run parameter).
fn title_size<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str, max: u32) -> u32 {
    let width = f64::from(area.dim_in_pixel().0) * 0.97;
    let mut size = max;
    while size > 12 {
        match area.estimate_text_size(title, &TextStyle::from((FONT, size).into_font())) {
            Ok((w, _)) if f64::from(w) > width => size -= 1,
            _ => break,
        }
    }
    size
}

// ---------------------------------------------------------------- runs

/// A run kept in memory for plotting.
struct RunData {
    scenario: Scenario,
    obs: Vec<Observation>,
    metrics: Option<Metrics>,
    /// When an event ended the run early (`guidance.stop_at_end`), its
    /// time (s); unknown (`None`) for a run read from a CSV.
    stopped_at: Option<f64>,
}

/// Keeps every sample in memory; stops the run once `cancel` is set.
struct Collect<'a>(Vec<Observation>, &'a AtomicBool);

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

fn simulate(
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

fn deg(v: f64) -> f64 {
    v.to_degrees()
}

/// Subscript digits: 12 → "₁₂".
fn sub(i: usize) -> String {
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
/// [`snake_core::record::column_names_with`] for `links` links and the
/// scenario's guidance columns) into observations.
fn read_trajectory(
    path: &Path,
    links: usize,
    guidance: GuidanceColumns,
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
    let expected = snake_core::record::column_names_with(links, guidance);
    if header != expected {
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
fn check_run_options(scenario: &Scenario, opts: &RunFigures) -> Result<(), Failure> {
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
fn draw_run(data: &RunData, out_dir: &Path, opts: &RunFigures) -> Result<Vec<PathBuf>, Failure> {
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
fn scenario_note(s: &Scenario) -> String {
    use snake_core::scenario::{AppliedTo, ControllerKind, GaitKind};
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

fn fig6(d: &RunData, detail: f64) -> Grid {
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

fn fig7(d: &RunData) -> Grid {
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
    panels.push(path);
    // With guidance, a third row: what the guidance law sees.
    let extra = match d.scenario.guidance.kind {
        GuidanceKind::None => vec![],
        GuidanceKind::Path | GuidanceKind::IntegralPath => {
            vec![cross_track_panel(d, 'e'), heading_panel(d, 'f')]
        }
        GuidanceKind::Heading => vec![heading_panel(d, 'e'), offset_panel(d, 'f')],
    };
    let rows = 2 + usize::from(!extra.is_empty());
    panels.extend(extra);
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

fn fig8(d: &RunData, joints: &[usize], detail: f64) -> Grid {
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
fn snapshots(d: &RunData, count: usize) -> Grid {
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
    let xs: Vec<f64> = lines
        .iter()
        .flat_map(|li| li.points.iter().map(|p| p.0))
        .collect();
    let ys: Vec<f64> = lines
        .iter()
        .flat_map(|li| li.points.iter().map(|p| p.1))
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
        panels: vec![Panel {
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
        }],
    }
}

// ---------------------------------------------------------------- guidance

/// The colour of a guidance path, drawn wide under the CM trail (in no
/// other element of the run figures).
const PATH: RGBColor = RGBColor(247, 201, 72);
/// The colour of the path's waypoints.
const WAYPOINT: RGBColor = RGBColor(150, 110, 0);
/// Width (px) of the path's line.
const PATH_WIDTH: u32 = 7;

/// The guidance path's waypoints (m), when the scenario follows a path.
fn waypoints(s: &Scenario) -> Option<&[[f64; 2]]> {
    matches!(
        s.guidance.kind,
        GuidanceKind::Path | GuidanceKind::IntegralPath
    )
    .then_some(s.guidance.waypoints.as_slice())
}

/// Puts the path (a wide line) under the panel's lines and its waypoints
/// (dots) under its dots; with `names`, labels P0, P1, … that far (m)
/// above their waypoints (clear of a start or end label at the same point).
fn put_path_under(panel: &mut Panel, points: &[[f64; 2]], names: Option<f64>) {
    let line =
        Line::unlabelled(PATH, points.iter().map(|p| (p[0], p[1])).collect()).width(PATH_WIDTH);
    panel.lines.insert(0, line);
    let dots = points.iter().map(|p| (p[0], p[1], WAYPOINT));
    panel.dots.splice(0..0, dots);
    if let Some(above) = names {
        let labels = points
            .iter()
            .enumerate()
            .map(|(k, p)| (p[0], p[1] + above, format!(" P{k}"), false));
        panel.labels.splice(0..0, labels);
    }
}

/// The guidance outputs of the samples that have them: (t, outputs).
fn guidance_series(d: &RunData) -> Vec<(f64, GuidanceOutput)> {
    d.obs
        .iter()
        .filter_map(|o| o.guidance.map(|g| (o.t, g)))
        .collect()
}

/// θ̄_ref moved by whole turns to the branch nearest θ̄ (rad): the
/// controller acts on wrap(θ̄ − θ̄_ref), so this is the reference it
/// steers θ̄ towards.
fn reference_near(heading: f64, heading_ref: f64) -> f64 {
    use std::f64::consts::TAU;
    heading_ref + TAU * ((heading - heading_ref) / TAU).round()
}

/// The cross-track error e(t) (m), one line per segment (e jumps at a
/// switch, where the next segment takes over), switches dashed.
fn cross_track_panel(d: &RunData, letter: char) -> Panel {
    let series = guidance_series(d);
    let mut lines = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut switches = Vec::new();
    let mut segment = series.first().map_or(0, |s| s.1.segment);
    for &(t, g) in &series {
        if g.segment != segment {
            lines.push(Line::unlabelled(color(0), std::mem::take(&mut current)));
            switches.push((t, g.segment));
            segment = g.segment;
        }
        current.push((t, g.cross_track_error));
    }
    lines.push(Line::unlabelled(color(0), current));
    let (lo, hi) = data_range(series.iter().map(|s| s.1.cross_track_error));
    let mut labels = Vec::new();
    for &(t, k) in &switches {
        lines.push(
            Line::unlabelled(GREY, vec![(t, lo), (t, hi)])
                .dashed()
                .width(1),
        );
        labels.push((t, hi - 0.12 * (hi - lo), format!(" P{k}"), false));
    }
    let note = match &d.metrics {
        Some(m) => match (m.cross_track_error_rms, m.cross_track_error_final) {
            (Some(rms), Some(last)) => Some(format!(
                "RMS over {:.1}-{:.1} s: {} m; at the end: {} m; dashed: a segment switch (P_k reached)",
                m.window.start,
                m.window.end,
                tick(rms),
                tick(last)
            )),
            _ => None,
        },
        None => None,
    }
    .or_else(|| (!switches.is_empty()).then(|| "dashed: a segment switch (P_k reached)".into()));
    Panel {
        title: format!("({letter}) cross-track error e (> 0: left of the path)"),
        x_desc: "time t (s)".into(),
        y_desc: "e (m)".into(),
        lines,
        labels,
        note,
        room_right: 0.1,
        ..Panel::default()
    }
}

/// The heading θ̄ and its reference θ̄_ref (°) over time.
fn heading_panel(d: &RunData, letter: char) -> Panel {
    let heading: Vec<(f64, f64)> = d
        .obs
        .iter()
        .filter(|o| o.guidance.is_some())
        .map(|o| (o.t, deg(o.heading)))
        .collect();
    let reference = d
        .obs
        .iter()
        .filter_map(|o| {
            o.guidance
                .map(|g| (o.t, deg(reference_near(o.heading, g.heading_ref))))
        })
        .collect();
    Panel {
        title: format!("({letter}) heading θh = (1/n) Σ θi and its reference θh,ref"),
        x_desc: "time t (s)".into(),
        y_desc: "heading (°)".into(),
        lines: vec![
            Line::new("θh,ref", color(1), reference).dashed().width(3),
            Line::new("θh", color(0), heading),
        ],
        legend: Some(SeriesLabelPosition::UpperRight),
        room_right: 0.1,
        ..Panel::default()
    }
}

/// The joint offset φ0 (°) the heading controller commands, with its
/// limits ±φ0,max.
fn offset_panel(d: &RunData, letter: char) -> Panel {
    let series = guidance_series(d);
    let max = d.scenario.guidance.max_offset_deg;
    let (t0, t1) = match (series.first(), series.last()) {
        (Some(a), Some(b)) => (a.0, b.0),
        _ => (0.0, 1.0),
    };
    Panel {
        title: format!("({letter}) joint offset φ0 = clamp(kθ wrap(θh − θh,ref), ±φ0,max)"),
        x_desc: "time t (s)".into(),
        y_desc: "φ0 (°)".into(),
        lines: vec![
            Line::new(
                "φ0",
                color(2),
                series.iter().map(|s| (s.0, deg(s.1.offset))).collect(),
            ),
            Line::new("±φ0,max", GREY, vec![(t0, max), (t1, max)])
                .dashed()
                .width(1),
            Line::unlabelled(GREY, vec![(t0, -max), (t1, -max)])
                .dashed()
                .width(1),
        ],
        legend: Some(SeriesLabelPosition::UpperRight),
        room_right: 0.1,
        ..Panel::default()
    }
}

/// The guidance figure: the plane to scale on top, time panels below.
struct GuidanceFigure {
    title: String,
    width: u32,
    plane_height: u32,
    plane: Panel,
    below: Vec<Panel>,
}

/// Height (px) of one time panel of the guidance figure.
const GUIDANCE_ROW: u32 = 330;

impl Figure for GuidanceFigure {
    fn size(&self) -> (u32, u32) {
        (
            self.width,
            50 + self.plane_height + GUIDANCE_ROW * self.below.len() as u32,
        )
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let body = root.titled(&self.title, (FONT, title_size(root, &self.title, 26)))?;
        let (top, bottom) = body.split_vertically(self.plane_height);
        draw_panel(&top, &self.plane)?;
        for (area, panel) in bottom
            .split_evenly((self.below.len(), 1))
            .iter()
            .zip(&self.below)
        {
            draw_panel(area, panel)?;
        }
        Ok(())
    }
}

/// The guidance figure of a guided run (`None` without guidance): (a) the
/// CM trail over the path and its waypoints, to scale; then e(t) (path
/// following), θ̄ with θ̄_ref, and φ0.
fn guidance_figure(d: &RunData) -> Option<GuidanceFigure> {
    let g = &d.scenario.guidance;
    let o = &d.obs;
    let (first, last) = (o.first()?, o.last()?);
    let law = match g.kind {
        GuidanceKind::None => return None,
        GuidanceKind::Heading => format!(
            "heading control to θh,ref = {}°, kθ = {}, φ0,max = {}°",
            tick(g.heading_deg),
            tick(g.heading_gain),
            tick(g.max_offset_deg)
        ),
        GuidanceKind::Path | GuidanceKind::IntegralPath => format!(
            "{}LOS path following, {} waypoints, Δ = {} m, kθ = {}, φ0,max = {}°{}",
            if g.kind == GuidanceKind::IntegralPath {
                format!("integral (σ = {}) ", tick(g.integral_gain))
            } else {
                String::new()
            },
            g.waypoints.len(),
            tick(g.lookahead.unwrap_or(d.scenario.robot_length())),
            tick(g.heading_gain),
            tick(g.max_offset_deg),
            if g.stop_at_end {
                ", stop at the end"
            } else {
                ""
            }
        ),
    };
    let end = match d.stopped_at {
        Some(t) => format!("t = {} s: end of the path  ", tick(t)),
        None => format!("t = {} s  ", tick(last.t)),
    };
    let mut plane = Panel {
        title: String::new(),
        x_desc: "x (m)".into(),
        y_desc: "y (m)".into(),
        lines: vec![Line::unlabelled(
            color(4),
            o.iter().map(|x| (x.px, x.py)).collect(),
        )],
        dots: vec![(first.px, first.py, BLACK), (last.px, last.py, color(3))],
        labels: vec![
            (first.px, first.py, "  start".into(), false),
            (last.px, last.py, end, true),
        ],
        equal_aspect: true,
        ..Panel::default()
    };
    let mut below = Vec::new();
    if let Some(points) = waypoints(&d.scenario) {
        plane.title = "(a) the CM over the path, to scale".into();
        plane.note = Some(
            "yellow: the path, its waypoints P0, P1, … in order; purple: the CM; black dot: start; red dot: end"
                .into(),
        );
        put_path_under(&mut plane, points, Some(0.0));
        below.push(cross_track_panel(d, 'b'));
        below.push(heading_panel(d, 'c'));
        below.push(offset_panel(d, 'd'));
    } else {
        plane.title = "(a) the CM in the plane, to scale".into();
        plane.note = Some("purple: the CM; black dot: start; red dot: end".into());
        below.push(heading_panel(d, 'b'));
        below.push(offset_panel(d, 'c'));
    }
    // Size the plane so that it is drawn to scale without wasted rows.
    let width = 1500u32;
    let (x0, x1) = data_range(
        plane
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.0)),
    );
    let (y0, y1) = data_range(
        plane
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1)),
    );
    let plot_w = f64::from(width - 124);
    let plot_h = (plot_w * (y1 - y0) / (x1 - x0).max(1e-9)).clamp(260.0, 900.0);
    if let Some(points) = waypoints(&d.scenario) {
        // Waypoint labels 22 px above their points.
        let per_px = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
        let labels = plane.labels.iter_mut().take(points.len());
        for (label, p) in labels.zip(points) {
            label.1 = p[1] + 22.0 * per_px;
        }
    }
    Some(GuidanceFigure {
        title: format!("Guidance: {law} ({})", scenario_note(&d.scenario)),
        width,
        plane_height: plot_h as u32 + 118,
        plane,
        below,
    })
}

// ---------------------------------------------------------------- sweeps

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

fn parse_cell(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// A heat map of one metric over a grid.
struct HeatMap {
    title: String,
    row_key: String,
    col_key: String,
    row_values: Vec<String>,
    col_values: Vec<String>,
    /// `cells[r][c]`; None for a failed case.
    cells: Vec<Vec<Option<f64>>>,
    metric: String,
    /// The best case's cell (row, column), outlined.
    best: Option<(usize, usize)>,
}

/// Viridis, by linear interpolation between 9 of its colours.
fn viridis(t: f64) -> RGBColor {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short_and_clean() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.1 + 0.2), "0.3");
        assert_eq!(tick(-0.005), "-0.005");
        assert_eq!(tick(12.5), "12.5");
        assert_eq!(tick(20.0), "20");
        assert_eq!(tick(1e-7), "1.0e-7");
    }

    /// A snake heading towards −x (θ = π) and one heading +x: each
    /// snapshot's label starts at its body's left edge, not off past it.
    #[test]
    fn snapshot_labels_stay_by_their_bodies() {
        let scenario = Scenario::paper();
        let n = scenario.robot.links as usize;
        let l = scenario.robot.half_length;
        let body = |t: f64, x0: f64, theta: f64| {
            let mut o = Observation::new(n);
            o.t = t;
            for i in 0..n {
                o.theta[i] = theta;
                o.x[i] = x0 + (2.0 * i as f64 + 1.0) * l * theta.cos();
                o.y[i] = 0.0;
            }
            o
        };
        let data = RunData {
            scenario,
            obs: vec![body(0.0, 0.0, 0.0), body(1.0, 0.0, std::f64::consts::PI)],
            metrics: None,
            stopped_at: None,
        };
        let grid = snapshots(&data, 2);
        let labels = &grid.panels[0].labels;
        assert_eq!(labels.len(), 2);
        let width = 2.0 * l * n as f64;
        // Heading +x the body spans [0, width], heading −x [−width, 0].
        // Each label starts on its body and runs over it: from a point in
        // the left half rightwards, or to a point in the right half.
        for (label, (lo, hi)) in labels.iter().zip([(0.0, width), (-width, 0.0)]) {
            let (x, right) = (label.0, label.3);
            assert!(
                x >= lo - 1e-12 && x <= hi + 1e-12,
                "{label:?} off [{lo}, {hi}]"
            );
            assert_eq!(right, x > 0.5 * (lo + hi), "{label:?}");
        }
        // The old rule (start at the tail, text to the right) fails the
        // second: its text ran from 0 off the body into empty space.
        assert!(labels[1].3 || labels[1].0 < -0.5 * width, "{:?}", labels[1]);
    }

    #[test]
    fn float_noise_at_zero_is_the_zero_tick() {
        assert_eq!(axis_tick(-2.8e-17, 0.4), "0");
        assert_eq!(axis_tick(2.0e-17, 1.0), "0");
        // A small value on an axis as small is a real tick, not noise.
        assert_eq!(axis_tick(2.0e-7, 1.0e-6), "2.0e-7");
        assert_eq!(axis_tick(0.1, 0.4), "0.1");
    }

    /// A synthetic guided run: the CM 0.4 m left of an L-shaped path
    /// (0,0)→(2,0)→(2,1.5), e and the segment as the path gives them.
    fn guided_run(kind: &str) -> RunData {
        let scenario = Scenario::paper()
            .with_overrides_str(
                &[
                    "gait.applied_to=\"joints\"",
                    &format!("guidance.kind=\"{kind}\""),
                    "guidance.waypoints=[[0,0],[2,0],[2,1.5]]",
                    "simulation.duration=20",
                ],
                "test",
            )
            .unwrap();
        scenario.validate("test").unwrap();
        let n = scenario.robot.links as usize;
        let obs = (0..=200)
            .map(|k| {
                let t = 0.1 * k as f64;
                let mut o = Observation::new(n);
                o.t = t;
                // Along y = 0.4 to x = 1.6, then up x = 1.6 (left of both).
                let (px, py, segment) = if t <= 8.0 {
                    (0.2 * t, 0.4, 0)
                } else {
                    (1.6, 0.4 + 0.1 * (t - 8.0), 1)
                };
                o.px = px;
                o.py = py;
                o.heading = if segment == 0 { 0.0 } else { 1.5 };
                for i in 0..n {
                    o.x[i] = px;
                    o.y[i] = py;
                    o.theta[i] = o.heading;
                }
                o.guidance = Some(GuidanceOutput {
                    offset: 0.1,
                    heading_ref: o.heading - 0.2,
                    cross_track_error: 0.4,
                    segment,
                });
                o.guidance_path = kind == "path";
                o
            })
            .collect();
        RunData {
            scenario,
            obs,
            metrics: None,
            stopped_at: None,
        }
    }

    /// Draws one panel at 900×600 and returns its pixels and where its
    /// data went.
    fn render(panel: &Panel) -> (Vec<u8>, PanelMap, u32) {
        ensure_font().unwrap();
        let (w, h) = (900u32, 600u32);
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        let map = {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            let map = draw_panel(&root, panel).unwrap();
            root.present().unwrap();
            map
        };
        (pixels, map, w)
    }

    /// Whether a pixel of `c` is within 2 px of (x, y).
    fn near(pixels: &[u8], w: u32, (x, y): (i32, i32), c: RGBColor) -> bool {
        (-2..=2).any(|dy| {
            (-2..=2).any(|dx| {
                let (px, py) = (x + dx, y + dy);
                let i = 3 * (py as usize * w as usize + px as usize);
                px >= 0 && py >= 0 && pixels.get(i..i + 3) == Some(&[c.0, c.1, c.2][..])
            })
        })
    }

    fn count(pixels: &[u8], c: RGBColor) -> usize {
        pixels.chunks(3).filter(|p| *p == [c.0, c.1, c.2]).count()
    }

    /// The path is drawn in its colour along both segments (where the CM
    /// trail, 0.4 m away, does not cover it) in Fig. 7 (d) and in the
    /// guidance figure's plane; the unguided Fig. 7 (d) has none of it.
    #[test]
    fn the_path_is_drawn_along_its_segments_and_only_with_guidance() {
        let data = guided_run("path");
        let fig = guidance_figure(&data).expect("a guided run has the figure");
        let panels = [fig7(&data).panels[3].clone(), fig.plane.clone()];
        for panel in &panels {
            let (pixels, map, w) = render(panel);
            for f in [0.1, 0.3, 0.5, 0.7, 0.9] {
                for (x, y) in [(2.0 * f, 0.0), (2.0, 1.5 * f)] {
                    let at = map.to_pixel(x, y);
                    assert!(
                        near(&pixels, w, at, PATH),
                        "{}: no path colour near ({x}, {y}) = pixel {at:?}",
                        panel.title
                    );
                }
            }
            // Off the path (the middle of the L's inside) it is not there.
            assert!(!near(&pixels, w, map.to_pixel(1.0, 0.75), PATH));
            // The waypoints are dots of their own colour.
            assert!(near(&pixels, w, map.to_pixel(2.0, 0.0), WAYPOINT));
        }
        let mut plain = guided_run("path");
        plain.scenario.guidance.kind = GuidanceKind::None;
        for o in &mut plain.obs {
            o.guidance = None;
        }
        let unguided = fig7(&plain);
        assert_eq!(unguided.panels.len(), 4);
        let (pixels, _, _) = render(&unguided.panels[3]);
        assert_eq!(count(&pixels, PATH), 0);
        assert_eq!(count(&pixels, WAYPOINT), 0);
        assert!(guidance_figure(&plain).is_none());
    }

    /// The extra panels: e(t) and the heading for a path, the heading and
    /// φ0 for heading control; e(t) holds the samples' cross-track errors,
    /// split where the segment changes, with the switch marked.
    #[test]
    fn guided_runs_have_the_cross_track_and_heading_panels() {
        let data = guided_run("path");
        let fig = fig7(&data);
        assert_eq!(fig.panels.len(), 6);
        assert_eq!(fig.rows, 3);
        assert!(fig.panels[4].title.contains("cross-track error"));
        assert!(fig.panels[5].title.contains("heading"));
        let e = &fig.panels[4];
        let solid: Vec<&Line> = e.lines.iter().filter(|l| !l.dashed).collect();
        assert_eq!(solid.len(), 2, "one line per segment");
        assert_eq!(
            solid.iter().map(|l| l.points.len()).sum::<usize>(),
            data.obs.len()
        );
        assert!(solid.iter().all(|l| l.points.iter().all(|p| p.1 == 0.4)));
        let switch = e.lines.iter().find(|l| l.dashed).expect("the switch");
        assert!((switch.points[0].0 - 8.1).abs() < 1e-9);
        // θ̄_ref on θ̄'s branch: a reference 2π away is drawn next to θ̄.
        assert!((reference_near(3.0, 3.1 - 2.0 * std::f64::consts::PI) - 3.1).abs() < 1e-12);
        let g = guidance_figure(&data).unwrap();
        assert_eq!(g.below.len(), 3);
        let heading = fig7(&guided_run("heading"));
        assert!(heading.panels[4].title.contains("heading"));
        assert!(heading.panels[5].title.contains("joint offset φ0"));
        assert_eq!(
            guidance_figure(&guided_run("heading")).unwrap().below.len(),
            2
        );
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
