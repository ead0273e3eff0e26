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
//!
//! Layout, by figure family: `panel` (line panels in grids: palette,
//! ticks, axes), `run` (Figs. 6-8 and the body snapshots), `guidance` (the
//! path in the run figures and the `guidance` figure), `sweep` (line
//! plots and heat maps of a summary), `optimize` (an optimisation
//! history), `world` (obstacles, walls and patches under the run
//! figures, the contact-force panels); this file holds the font, the formats and the writing of
//! figure files. `animate` draws animation frames (for `snake-cli animate`
//! and the Gymnasium environments' rendering) and writes GIF or MP4.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, ImageEncoder};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use snake_io::output::OutputFile;
use snake_scenario::read_bounded;
use std::sync::atomic::{AtomicBool, Ordering};

use snake_core::guidance::GuidanceOutput;
use snake_core::{GaitForm, Metrics, Observation, RunError, SampleSink, Simulation};
use snake_io::record::GuidanceColumns;
use snake_scenario::GuidanceKind;
use snake_scenario::Scenario;
use snake_study::{metrics_window, Error, Summary};

pub mod animate;
mod fit;
mod guidance;
mod optimize;
mod panel;
mod run;
mod sweep;
#[cfg(test)]
mod tests;
mod world;

use guidance::*;
use panel::*;
use run::*;
use sweep::*;
use world::*;

pub use fit::{fit_figure, MAX_FIT_ROWS};
pub use optimize::optimize_figure;
pub use run::{run_figures, run_figures_from_csv, RunFigures};
pub use sweep::{key_label, metric_label, sweep_figures, DEFAULT_SWEEP_METRICS};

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

/// Where a one-file figure (`plot fit`, `plot optimize`) goes: the format
/// from `out`'s extension (`.png` or `.svg`, else an error naming the
/// file), its folder (`.` for a bare name) and its stem (`default_stem`
/// if it has none).
fn one_file_target(out: &Path, default_stem: &str) -> Result<(PathBuf, String, Formats), Failure> {
    let formats = match out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Formats::Png,
        Some("svg") => Formats::Svg,
        _ => {
            return Err(Failure::input(format!(
                "{}: the figure's file name must end in .png or .svg",
                out.display()
            )))
        }
    };
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| default_stem.into());
    Ok((dir, stem, formats))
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
