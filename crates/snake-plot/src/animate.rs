//! Animations of a run: the body drawn to scale with its CM trail, a time
//! stamp and a scale bar, and the path and waypoints when guided, as GIF
//! (or MP4 through ffmpeg). One frame is [`draw_frame`], which the
//! Gymnasium environments also render with (`render_mode="rgb_array"`).
//!
//! Frame k shows simulated time t_k = start + k·speed/fps (the sample
//! nearest t_k), for t_k up to the end. The view is fixed for the whole
//! animation ([`View::fit`]): the box around every link end of the frames
//! shown and every waypoint, widened on every side by the larger of 5 % of
//! the box's larger side and one link length 2l, at one scale in x and y,
//! centred. Links are lines 0.3 link lengths wide (3 to 24 pixels) with
//! round joints; the head (the end furthest along the mean heading) is a
//! red dot; the trail is the CM's path through every sample so far.

use super::*;

use std::borrow::Cow;

/// Background.
const BACKGROUND: RGBColor = RGBColor(255, 255, 255);
/// Grid lines (at the scale bar's spacing).
const GRID: RGBColor = RGBColor(232, 232, 232);
/// The CM trail.
pub const TRAIL: RGBColor = RGBColor(31, 119, 180);
/// The links.
pub const BODY: RGBColor = RGBColor(30, 120, 50);
/// The front link's end (the head).
pub const HEAD: RGBColor = RGBColor(214, 39, 40);
/// Text and the scale bar.
const INK: RGBColor = RGBColor(20, 20, 20);

/// A snake's pose: link CMs (m) and link angles (rad), half link length l (m).
#[derive(Debug, Clone, Copy)]
pub struct Pose<'a> {
    /// Link CMs, x (m).
    pub x: &'a [f64],
    /// Link CMs, y (m).
    pub y: &'a [f64],
    /// Link angles θ_i (rad).
    pub theta: &'a [f64],
    /// Half link length l (m).
    pub half_length: f64,
}

impl Pose<'_> {
    /// The two ends of link i: CM ∓ l·(cos θ_i, sin θ_i).
    pub fn link_ends(&self, i: usize) -> [(f64, f64); 2] {
        let (c, s) = (self.theta[i].cos(), self.theta[i].sin());
        let l = self.half_length;
        [
            (self.x[i] - l * c, self.y[i] - l * s),
            (self.x[i] + l * c, self.y[i] + l * s),
        ]
    }
}

/// The world-to-pixel map of a frame: `scale` pixels per metre, the world
/// point `center` (m) at the middle of the image, y up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// World point at the image centre (m).
    pub center: (f64, f64),
    /// Pixels per metre.
    pub scale: f64,
}

impl View {
    /// The view that shows the box `[x0, y0, x1, y1]` (m) whole in a
    /// `width`×`height` image: the box is widened on every side by 5 % of
    /// its larger side (at least `pad` m), then scaled to fit at one scale
    /// in x and y, centred.
    pub fn fit(bounds: [f64; 4], pad: f64, width: u32, height: u32) -> View {
        let [x0, y0, x1, y1] = bounds;
        let margin = (0.05 * (x1 - x0).max(y1 - y0)).max(pad);
        let (w, h) = (x1 - x0 + 2.0 * margin, y1 - y0 + 2.0 * margin);
        let scale = (f64::from(width) / w).min(f64::from(height) / h);
        View {
            center: ((x0 + x1) / 2.0, (y0 + y1) / 2.0),
            scale: if scale.is_finite() && scale > 0.0 {
                scale
            } else {
                1.0
            },
        }
    }

    /// The pixel (column, row; may be fractional or outside) of world
    /// point (x, y) in a `width`×`height` image.
    pub fn to_pixel(&self, x: f64, y: f64, width: u32, height: u32) -> (f64, f64) {
        (
            f64::from(width) / 2.0 + (x - self.center.0) * self.scale,
            f64::from(height) / 2.0 - (y - self.center.1) * self.scale,
        )
    }
}

/// What one frame shows besides the body.
#[derive(Debug, Clone, Copy, Default)]
pub struct Scene<'a> {
    /// The CM trail so far (m).
    pub trail: &'a [(f64, f64)],
    /// The guidance path's waypoints (m), drawn under the trail.
    pub waypoints: Option<&'a [[f64; 2]]>,
    /// The time stamp (s); none for no text.
    pub time: Option<f64>,
    /// A second line under the time stamp (e.g. "4× real time").
    pub note: Option<&'a str>,
    /// The world drawn under everything else, as in `snake-cli plot
    /// run`: friction patches tinted, walls, pegs to scale; `None` for
    /// the empty floor.
    pub world: Option<&'a snake_core::world::WorldSpec>,
}

/// The largest 1, 2 or 5 × 10^k not above `v`.
fn nice_below(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&c| c <= v * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// Draws one frame of `pose` into `pixels` (RGB, `width`×`height`×3 bytes,
/// row-major from the top-left): grid, path and waypoints, CM trail,
/// links (the front end, along the mean heading, marked red), the
/// time stamp and a scale bar. Text is drawn only when the font is
/// loaded ([`ensure_font`]); without it the frame has no text.
pub fn draw_frame(
    pixels: &mut [u8],
    width: u32,
    height: u32,
    view: &View,
    pose: &Pose,
    scene: &Scene,
) -> Result<(), PlotError> {
    let text = ensure_font().is_ok();
    let root = BitMapBackend::with_buffer(pixels, (width, height)).into_drawing_area();
    root.fill(&BACKGROUND)?;
    let px = |x: f64, y: f64| {
        let (c, r) = view.to_pixel(x, y, width, height);
        (
            c.round().clamp(-1e6, 1e6) as i32,
            r.round().clamp(-1e6, 1e6) as i32,
        )
    };
    // Grid at the scale bar's spacing.
    let bar = nice_below(f64::from(width) / 5.0 / view.scale);
    let (wx0, wy1) = (
        view.center.0 - f64::from(width) / 2.0 / view.scale,
        view.center.1 + f64::from(height) / 2.0 / view.scale,
    );
    let (wx1, wy0) = (
        view.center.0 + f64::from(width) / 2.0 / view.scale,
        view.center.1 - f64::from(height) / 2.0 / view.scale,
    );
    let grid = ShapeStyle::from(&GRID).stroke_width(1);
    let mut gx = (wx0 / bar).ceil() * bar;
    while gx <= wx1 {
        root.draw(&PathElement::new(vec![px(gx, wy0), px(gx, wy1)], grid))?;
        gx += bar;
    }
    let mut gy = (wy0 / bar).ceil() * bar;
    while gy <= wy1 {
        root.draw(&PathElement::new(vec![px(wx0, gy), px(wx1, gy)], grid))?;
        gy += bar;
    }
    if let Some(world) = scene.world {
        draw_world_in_frame(&root, world, (wx0, wx1, wy0, wy1), &px, view.scale)?;
    }
    if let Some(points) = scene.waypoints {
        let line: Vec<(i32, i32)> = points.iter().map(|p| px(p[0], p[1])).collect();
        root.draw(&PathElement::new(
            line,
            ShapeStyle::from(&PATH).stroke_width(PATH_WIDTH),
        ))?;
        for p in points {
            root.draw(&Circle::new(px(p[0], p[1]), 5, WAYPOINT.filled()))?;
        }
    }
    if scene.trail.len() > 1 {
        let line: Vec<(i32, i32)> = scene.trail.iter().map(|&(x, y)| px(x, y)).collect();
        root.draw(&PathElement::new(
            line,
            ShapeStyle::from(&TRAIL).stroke_width(2),
        ))?;
    }
    let n = pose.x.len();
    let body_px = 2.0 * pose.half_length * view.scale;
    let thick = (0.3 * body_px).clamp(3.0, 24.0) as u32;
    for i in 0..n {
        let [a, b] = pose.link_ends(i);
        root.draw(&PathElement::new(
            vec![px(a.0, a.1), px(b.0, b.1)],
            ShapeStyle::from(&BODY).stroke_width(thick),
        ))?;
        // Round the joints.
        root.draw(&Circle::new(px(b.0, b.1), thick / 2, BODY.filled()))?;
        root.draw(&Circle::new(px(a.0, a.1), thick / 2, BODY.filled()))?;
    }
    if n > 0 {
        // The head: the outer end of the link furthest along the mean
        // heading θ̄.
        let mean = pose.theta.iter().sum::<f64>() / n as f64;
        let (hx, hy) = (mean.cos(), mean.sin());
        let along = |p: (f64, f64)| p.0 * hx + p.1 * hy;
        let ends = [
            pose.link_ends(0)[0],
            pose.link_ends(0)[1],
            pose.link_ends(n - 1)[0],
            pose.link_ends(n - 1)[1],
        ];
        let head = ends.into_iter().fold(
            ends[0],
            |best, p| if along(p) > along(best) { p } else { best },
        );
        root.draw(&Circle::new(
            px(head.0, head.1),
            (thick / 2 + 1).max(2),
            HEAD.filled(),
        ))?;
    }
    // The scale bar, bottom left.
    let (bx, by) = (16i32, height as i32 - 18);
    let len = (bar * view.scale).round() as i32;
    let ink = ShapeStyle::from(&INK).stroke_width(3);
    root.draw(&PathElement::new(vec![(bx, by), (bx + len, by)], ink))?;
    root.draw(&PathElement::new(
        vec![(bx, by - 6), (bx, by + 4)],
        ShapeStyle::from(&INK).stroke_width(2),
    ))?;
    root.draw(&PathElement::new(
        vec![(bx + len, by - 6), (bx + len, by + 4)],
        ShapeStyle::from(&INK).stroke_width(2),
    ))?;
    if text {
        let size = (f64::from(height.min(width)) / 22.0).clamp(11.0, 32.0);
        let style = (FONT, size).into_font().color(&INK);
        root.draw(&Text::new(
            format!("{} m", tick(bar)),
            (bx, by - 8 - size as i32),
            style.clone(),
        ))?;
        if let Some(t) = scene.time {
            root.draw(&Text::new(format!("t = {t:.2} s"), (12, 10), style.clone()))?;
        }
        if let Some(note) = scene.note {
            root.draw(&Text::new(note.to_string(), (12, 14 + size as i32), style))?;
        }
    }
    root.present()?;
    Ok(())
}

/// The options of an animation.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimateOptions {
    /// Image width (pixels), 64 … 4096.
    pub width: u32,
    /// Image height (pixels), 64 … 4096.
    pub height: u32,
    /// Frames per second of the video, > 0 and ≤ 50 (a GIF stores delays
    /// in hundredths of a second: its rate is 100 / round(100 / fps)).
    pub fps: f64,
    /// Simulated seconds per second of video (1: real time), > 0.
    pub speed: f64,
    /// First simulated time shown (s), ≥ 0.
    pub start: f64,
    /// Last simulated time shown (s); none: the end of the run.
    pub end: Option<f64>,
}

impl Default for AnimateOptions {
    fn default() -> Self {
        AnimateOptions {
            width: 640,
            height: 480,
            fps: 25.0,
            speed: 1.0,
            start: 0.0,
            end: None,
        }
    }
}

/// Most frames one animation may have.
pub const MAX_FRAMES: usize = 20_000;

/// The file format of an animation, from the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnimationFormat {
    /// An animated GIF (looping).
    Gif,
    /// An H.264 MP4, encoded by `ffmpeg` (which must be on PATH).
    Mp4,
}

impl AnimationFormat {
    /// The format of `path` by its extension (`.gif`, `.mp4`), or an
    /// input error naming what is supported.
    pub fn of(path: &Path) -> Result<AnimationFormat, Failure> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => Ok(AnimationFormat::Gif),
            Some("mp4") => {
                if ffmpeg_available() {
                    Ok(AnimationFormat::Mp4)
                } else {
                    Err(Failure::input(format!(
                        "{}: writing .mp4 needs ffmpeg on PATH (apt-get install ffmpeg), or write a .gif",
                        path.display()
                    )))
                }
            }
            _ => Err(Failure::input(format!(
                "{}: unknown animation format; the output must end in .gif (or .mp4 with ffmpeg on PATH)",
                path.display()
            ))),
        }
    }
}

fn ffmpeg_available() -> bool {
    std::process::Command::new("ffmpeg")
        .arg("-version")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

impl AnimateOptions {
    /// Checks the options, before any work.
    pub fn check(&self) -> Result<(), Failure> {
        for (name, v) in [("--width", self.width), ("--height", self.height)] {
            if !(64..=4096).contains(&v) {
                return Err(Failure::input(format!(
                    "{name} {v}: must be from 64 to 4096 pixels"
                )));
            }
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 50.0) {
            return Err(Failure::input(format!(
                "--fps {}: must be a number > 0 and ≤ 50",
                self.fps
            )));
        }
        if !(self.speed.is_finite() && self.speed > 0.0 && self.speed <= 1e6) {
            return Err(Failure::input(format!(
                "--speed {}: must be a number > 0 (simulated seconds per second of video), at most 1e6",
                self.speed
            )));
        }
        if !(self.start.is_finite() && self.start >= 0.0) {
            return Err(Failure::input(format!(
                "--start {}: must be a number of seconds ≥ 0",
                self.start
            )));
        }
        if let Some(end) = self.end {
            if !(end.is_finite() && end > self.start) {
                return Err(Failure::input(format!(
                    "--end {end}: must be a number of seconds > --start ({})",
                    self.start
                )));
            }
        }
        Ok(())
    }

    /// Simulated seconds between frames.
    pub fn frame_interval(&self) -> f64 {
        self.speed / self.fps
    }

    /// The frame times from `start` to `end` (inclusive, to a part in 10⁹
    /// of a frame): start + k·speed/fps.
    pub fn frame_times(&self, end: f64) -> Vec<f64> {
        let dt = self.frame_interval();
        let count = ((end - self.start) / dt + 1e-9).floor().max(0.0) as usize + 1;
        (0..count).map(|k| self.start + k as f64 * dt).collect()
    }

    /// The GIF frame delay in hundredths of a second.
    pub fn gif_delay(&self) -> u16 {
        (100.0 / self.fps).round().clamp(1.0, 65535.0) as u16
    }
}

/// What [`animate()`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimationReport {
    /// The file.
    pub path: PathBuf,
    /// Number of frames.
    pub frames: usize,
    /// The view of every frame.
    pub view: View,
    /// The simulated times of the first and last frame (s).
    pub span: (f64, f64),
}

/// Simulates `scenario` (sampled at least as finely as the frames) and
/// writes its animation to `out` (as [`animate_csv`] draws a CSV). A set
/// `cancel` stops it (an `Interrupted` error; nothing is written).
pub fn animate(
    scenario: &Scenario,
    out: &Path,
    opts: &AnimateOptions,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AnimationReport, Failure> {
    opts.check()?;
    let format = AnimationFormat::of(out)?;
    ensure_font()?;
    let mut scenario = scenario.clone();
    let end = opts.end.unwrap_or(scenario.simulation.duration);
    if opts.start >= scenario.simulation.duration {
        return Err(Failure::input(format!(
            "--start {}: the run ends at simulation.duration = {} s",
            opts.start, scenario.simulation.duration
        )));
    }
    scenario.simulation.duration = end.min(scenario.simulation.duration);
    let dt = opts.frame_interval().min(scenario.simulation.duration);
    if scenario.simulation.output_interval > dt {
        scenario.simulation.output_interval = dt;
    }
    check_frames(opts, scenario.simulation.duration)?;
    // Claim the output before simulating: a bad path fails now.
    let target = Target::open(out, format)?;
    let data = simulate(&scenario, None, cancel)?;
    let waypoints = waypoints(&scenario).map(<[[f64; 2]]>::to_vec);
    let world = scenario.world_spec();
    let report = write_frames(
        &data.obs,
        scenario.robot.half_length,
        waypoints.as_deref(),
        world.as_ref(),
        opts,
        target,
        cancel,
        progress,
    )?;
    Ok(report)
}

/// Writes the animation of a trajectory CSV that `snake-cli run` wrote.
/// The half link length is read from the CSV itself (from the first row's
/// joint constraint x_(i+1) − x_i = l (cos θ_i + cos θ_(i+1)), and the same
/// in y), so the body is to scale without the scenario; `scenario`, when
/// given, supplies the path and waypoints (and its columns must match).
pub fn animate_csv(
    csv: &Path,
    scenario: Option<&Scenario>,
    out: &Path,
    opts: &AnimateOptions,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AnimationReport, Failure> {
    opts.check()?;
    let format = AnimationFormat::of(out)?;
    ensure_font()?;
    let obs = match scenario {
        Some(s) => read_trajectory(
            csv,
            s.robot.links as usize,
            s.guidance_columns(),
            s.has_contacts(),
        )?,
        None => read_any_trajectory(csv)?,
    };
    let half_length = match scenario {
        Some(s) => s.robot.half_length,
        None => half_length_from(&obs[0]).ok_or_else(|| {
            Failure::input(format!(
                "{}: cannot tell the link length from the first row; give --scenario",
                csv.display()
            ))
        })?,
    };
    let last = obs.last().map_or(0.0, |o| o.t);
    check_frames(opts, opts.end.unwrap_or(last).min(last))?;
    let target = Target::open(out, format)?;
    let waypoints = scenario.and_then(waypoints).map(<[[f64; 2]]>::to_vec);
    let world = scenario.and_then(Scenario::world_spec);
    write_frames(
        &obs,
        half_length,
        waypoints.as_deref(),
        world.as_ref(),
        opts,
        target,
        cancel,
        progress,
    )
}

/// Reads a trajectory CSV of any link count and guidance columns.
fn read_any_trajectory(csv: &Path) -> Result<Vec<Observation>, Failure> {
    use std::io::BufRead;
    let file = std::fs::File::open(csv).map_err(|e| {
        Failure::input(format!(
            "{}: cannot read the trajectory CSV: {e}",
            csv.display()
        ))
    })?;
    let mut header = String::new();
    std::io::BufReader::new(file)
        .read_line(&mut header)
        .map_err(|e| {
            Failure::input(format!(
                "{}: cannot read the trajectory CSV: {e}",
                csv.display()
            ))
        })?;
    let names: Vec<&str> = header.trim_end().split(',').collect();
    let links = names.iter().filter(|h| h.starts_with("theta_")).count();
    let guidance = if names.contains(&"integral_state") {
        GuidanceColumns::IntegralPath
    } else if names.contains(&"cross_track_error") {
        GuidanceColumns::Path
    } else if names.contains(&"heading_ref") {
        GuidanceColumns::Heading
    } else {
        GuidanceColumns::None
    };
    if links < 2 {
        return Err(Failure::input(format!(
            "{}: its header is not that of a trajectory written by `snake-cli run` (no theta_1, theta_2 columns)",
            csv.display()
        )));
    }
    let contacts = names.contains(&"contact_fn_1");
    read_trajectory(csv, links, guidance, contacts)
}

/// l from a sample's joint constraints (the mean over the joints), if
/// the links are not all perpendicular to the chord.
fn half_length_from(o: &Observation) -> Option<f64> {
    let mut sum = 0.0;
    let mut count = 0;
    for i in 0..o.x.len().saturating_sub(1) {
        let (cx, cy) = (
            o.theta[i].cos() + o.theta[i + 1].cos(),
            o.theta[i].sin() + o.theta[i + 1].sin(),
        );
        let norm2 = cx * cx + cy * cy;
        if norm2 > 1e-6 {
            // Least squares: l = (Δp · c) / |c|².
            sum += ((o.x[i + 1] - o.x[i]) * cx + (o.y[i + 1] - o.y[i]) * cy) / norm2;
            count += 1;
        }
    }
    let l = sum / count.max(1) as f64;
    (count > 0 && l.is_finite() && l > 0.0).then_some(l)
}

fn check_frames(opts: &AnimateOptions, end: f64) -> Result<(), Failure> {
    if end <= opts.start {
        return Err(Failure::input(format!(
            "--start {}: the trajectory ends at {end} s",
            opts.start
        )));
    }
    let frames = ((end - opts.start) / opts.frame_interval()).floor() + 1.0;
    if frames > MAX_FRAMES as f64 {
        return Err(Failure::input(format!(
            "{} frames ({} s at --speed {} and --fps {}): at most {MAX_FRAMES}; raise --speed or lower --fps",
            frames,
            end - opts.start,
            opts.speed,
            opts.fps
        )));
    }
    Ok(())
}

/// Where the frames go: a GIF encoder on an [`OutputFile`], or ffmpeg's
/// standard input writing to a temporary file beside the target.
enum Target {
    Gif(OutputFile, std::fs::File, PathBuf),
    Mp4(PathBuf, PathBuf),
}

impl Target {
    fn open(out: &Path, format: AnimationFormat) -> Result<Target, Failure> {
        match format {
            AnimationFormat::Gif => {
                let (output, file) = OutputFile::create(out).map_err(Failure::input)?;
                Ok(Target::Gif(output, file, out.to_path_buf()))
            }
            AnimationFormat::Mp4 => {
                // The same checks of the path as for a GIF (then the probe
                // file is dropped: ffmpeg writes its own temporary file).
                let (output, file) = OutputFile::create(out).map_err(Failure::input)?;
                drop(file);
                drop(output);
                let name = out
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let tmp = out.with_file_name(format!(".{name}.{}.partial.mp4", std::process::id()));
                Ok(Target::Mp4(out.to_path_buf(), tmp))
            }
        }
    }
}

/// The index of the sample nearest `t` in `obs` (sorted by time).
fn nearest(obs: &[Observation], t: f64) -> usize {
    let i = obs.partition_point(|o| o.t < t);
    if i == 0 {
        0
    } else if i >= obs.len() {
        obs.len() - 1
    } else if (obs[i].t - t).abs() < (t - obs[i - 1].t).abs() {
        i
    } else {
        i - 1
    }
}

/// The view of frames at `times` of `obs`: every link end and waypoint.
fn view_of(
    obs: &[Observation],
    times: &[f64],
    l: f64,
    waypoints: Option<&[[f64; 2]]>,
    w: u32,
    h: u32,
) -> View {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut grow = |x: f64, y: f64| {
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    };
    let first = nearest(obs, times[0]);
    let last = nearest(obs, *times.last().unwrap_or(&times[0]));
    for o in &obs[first..=last] {
        let pose = Pose {
            x: &o.x,
            y: &o.y,
            theta: &o.theta,
            half_length: l,
        };
        for i in 0..o.x.len() {
            for (x, y) in pose.link_ends(i) {
                grow(x, y);
            }
        }
    }
    for p in waypoints.unwrap_or(&[]) {
        grow(p[0], p[1]);
    }
    View::fit(b, 2.0 * l, w, h)
}

/// A fixed 256-colour palette: the drawing's own colours first, then a
/// 6×6×6 colour cube and a grey ramp (for anti-aliased text).
fn palette() -> Vec<[u8; 3]> {
    let mut p: Vec<[u8; 3]> = [BACKGROUND, GRID, TRAIL, BODY, HEAD, INK, PATH, WAYPOINT]
        .iter()
        .map(|c| [c.0, c.1, c.2])
        .collect();
    for r in 0..6u8 {
        for g in 0..6u8 {
            for b in 0..6u8 {
                p.push([r * 51, g * 51, b * 51]);
            }
        }
    }
    let mut k = 0u32;
    while p.len() < 256 {
        let v = (8 + k * 8).min(255) as u8;
        p.push([v, v, v]);
        k += 1;
    }
    p
}

/// Maps RGB pixels to palette indices (nearest colour, cached).
struct Quantizer {
    palette: Vec<[u8; 3]>,
    cache: std::collections::HashMap<[u8; 3], u8>,
}

impl Quantizer {
    fn new() -> Quantizer {
        Quantizer {
            palette: palette(),
            cache: std::collections::HashMap::new(),
        }
    }

    fn index(&mut self, c: [u8; 3]) -> u8 {
        if let Some(&i) = self.cache.get(&c) {
            return i;
        }
        let d = |p: &[u8; 3]| {
            (0..3)
                .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2))
                .sum::<i32>()
        };
        let i = (0..self.palette.len())
            .min_by_key(|&i| d(&self.palette[i]))
            .unwrap_or(0) as u8;
        self.cache.insert(c, i);
        i
    }

    fn frame(&mut self, rgb: &[u8], out: &mut Vec<u8>) {
        out.clear();
        out.extend(rgb.chunks_exact(3).map(|p| {
            let c = [p[0], p[1], p[2]];
            self.index(c)
        }));
    }
}

#[allow(clippy::too_many_arguments)]
fn write_frames(
    obs: &[Observation],
    half_length: f64,
    waypoints: Option<&[[f64; 2]]>,
    world: Option<&snake_core::world::WorldSpec>,
    opts: &AnimateOptions,
    target: Target,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AnimationReport, Failure> {
    let last_t = obs.last().map_or(0.0, |o| o.t);
    let times = opts.frame_times(opts.end.unwrap_or(last_t).min(last_t));
    let (w, h) = (opts.width, opts.height);
    let view = view_of(obs, &times, half_length, waypoints, w, h);
    let note = if (opts.speed - 1.0).abs() < 1e-12 {
        "real time".to_string()
    } else {
        format!("{}× real time", tick(opts.speed))
    };
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    let mut trail: Vec<(f64, f64)> = Vec::new();
    let mut next_sample = 0;
    let interrupted = || Failure::interrupted("interrupted; no animation written");
    let mut render =
        |k: usize, rgb: &mut Vec<u8>, trail: &mut Vec<(f64, f64)>| -> Result<(), Failure> {
            let t = times[k];
            let i = nearest(obs, t);
            while next_sample <= i {
                trail.push((obs[next_sample].px, obs[next_sample].py));
                next_sample += 1;
            }
            let o = &obs[i];
            let pose = Pose {
                x: &o.x,
                y: &o.y,
                theta: &o.theta,
                half_length,
            };
            let scene = Scene {
                trail,
                waypoints,
                time: Some(o.t),
                note: Some(&note),
                world,
            };
            draw_frame(rgb, w, h, &view, &pose, &scene)
                .map_err(|e| Failure::runtime(format!("cannot draw frame {k}: {}", e.0)))
        };
    let path = match target {
        Target::Gif(output, file, path) => {
            let mut file = std::io::BufWriter::new(file);
            let pal: Vec<u8> = palette().concat();
            let fail = |e: gif::EncodingError| {
                Failure::runtime(format!("{}: cannot write the GIF: {e}", path.display()))
            };
            {
                let mut enc =
                    gif::Encoder::new(&mut file, w as u16, h as u16, &pal).map_err(fail)?;
                enc.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
                let mut q = Quantizer::new();
                let mut indices = Vec::new();
                for k in 0..times.len() {
                    if cancel.load(Ordering::Relaxed) {
                        return Err(interrupted());
                    }
                    render(k, &mut rgb, &mut trail)?;
                    q.frame(&rgb, &mut indices);
                    let frame = gif::Frame {
                        width: w as u16,
                        height: h as u16,
                        delay: opts.gif_delay(),
                        buffer: Cow::Borrowed(&indices),
                        ..gif::Frame::default()
                    };
                    enc.write_frame(&frame).map_err(fail)?;
                    progress(k + 1, times.len());
                }
            }
            file.flush().map_err(|e| {
                Failure::runtime(format!("{}: cannot write the GIF: {e}", path.display()))
            })?;
            drop(file);
            output.commit().map_err(Failure::runtime)?;
            path
        }
        Target::Mp4(path, tmp) => {
            let result = (|| -> Result<(), Failure> {
                let mut child = std::process::Command::new("ffmpeg")
                    .args([
                        "-loglevel",
                        "error",
                        "-y",
                        "-f",
                        "rawvideo",
                        "-pix_fmt",
                        "rgb24",
                        "-s",
                    ])
                    .arg(format!("{w}x{h}"))
                    .arg("-r")
                    .arg(format!("{}", opts.fps))
                    .args([
                        "-i",
                        "-",
                        "-vf",
                        "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                        "-pix_fmt",
                        "yuv420p",
                        "-c:v",
                        "libx264",
                        "-f",
                        "mp4",
                    ])
                    .arg(&tmp)
                    .stdin(std::process::Stdio::piped())
                    .spawn()
                    .map_err(|e| Failure::runtime(format!("cannot start ffmpeg: {e}")))?;
                let mut stdin = child.stdin.take().expect("piped");
                for k in 0..times.len() {
                    if cancel.load(Ordering::Relaxed) {
                        drop(stdin);
                        let _ = child.wait();
                        return Err(interrupted());
                    }
                    render(k, &mut rgb, &mut trail)?;
                    stdin.write_all(&rgb).map_err(|e| {
                        Failure::runtime(format!("ffmpeg stopped reading frames: {e}"))
                    })?;
                    progress(k + 1, times.len());
                }
                drop(stdin);
                let status = child
                    .wait()
                    .map_err(|e| Failure::runtime(format!("ffmpeg: {e}")))?;
                if !status.success() {
                    return Err(Failure::runtime(format!(
                        "ffmpeg failed ({status}) writing {}",
                        path.display()
                    )));
                }
                std::fs::rename(&tmp, &path).map_err(|e| {
                    Failure::runtime(format!(
                        "{}: cannot move the video into place: {e}",
                        path.display()
                    ))
                })
            })();
            if result.is_err() {
                let _ = std::fs::remove_file(&tmp);
            }
            result?;
            path
        }
    };
    Ok(AnimationReport {
        path,
        frames: times.len(),
        view,
        span: (times[0], *times.last().unwrap_or(&times[0])),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_lengths() {
        assert_eq!(nice_below(0.7), 0.5);
        assert_eq!(nice_below(3.0), 2.0);
        assert_eq!(nice_below(1.0), 1.0);
        assert_eq!(nice_below(12.0), 10.0);
    }

    /// l read back from the joint constraint of a bent pose.
    #[test]
    fn half_length_from_a_pose() {
        let l = 0.14;
        let theta = [0.3, -0.2, 0.5, 0.1];
        let mut o = Observation::new(4);
        o.theta = theta.to_vec();
        o.x[0] = 1.0;
        o.y[0] = -2.0;
        for i in 0..3 {
            o.x[i + 1] = o.x[i] + l * (theta[i].cos() + theta[i + 1].cos());
            o.y[i + 1] = o.y[i] + l * (theta[i].sin() + theta[i + 1].sin());
        }
        assert!((half_length_from(&o).unwrap() - l).abs() < 1e-12);
    }

    #[test]
    fn frame_times_include_the_end() {
        let o = AnimateOptions {
            fps: 10.0,
            speed: 2.0,
            ..AnimateOptions::default()
        };
        let t = o.frame_times(4.0);
        assert_eq!(t.len(), 21);
        assert!((t[20] - 4.0).abs() < 1e-12);
        assert_eq!(o.gif_delay(), 10);
    }

    /// The drawn link covers the pixels between its ends, in body colour.
    #[test]
    fn a_link_is_drawn_where_it_is() {
        let (w, h) = (200, 100);
        let view = View {
            center: (0.0, 0.0),
            scale: 100.0,
        };
        let pose = Pose {
            x: &[-0.3, 0.3],
            y: &[0.0, 0.0],
            theta: &[0.0, 0.0],
            half_length: 0.3,
        };
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_frame(&mut rgb, w, h, &view, &pose, &Scene::default()).unwrap();
        let at = |c: u32, r: u32| {
            let i = ((r * w + c) * 3) as usize;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        };
        // Link 1 spans x ∈ [-0.6, 0]: pixels 40 … 100 of row 50.
        assert_eq!(at(60, 50), [BODY.0, BODY.1, BODY.2]);
        assert_eq!(at(100, 50), [BODY.0, BODY.1, BODY.2]);
        // Off the body and the grid (every 0.2 m: columns 60, 80, …):
        // background; on a grid line, the grid's grey.
        assert_eq!(at(70, 25), [255, 255, 255]);
        assert_eq!(at(60, 25), [GRID.0, GRID.1, GRID.2]);
    }
}
