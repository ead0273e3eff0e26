//! `snake-cli animate SCENARIO.toml|RUN.csv -o snake.gif`: an animation of
//! a run (the drawing and the encoding are `snake_plot::animate`).

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use snake_plot::animate::{animate, animate_csv, AnimateOptions};

use crate::common::{load_scenario, Failure};

/// `snake-cli animate`'s arguments.
#[derive(Args)]
pub struct AnimateArgs {
    /// A scenario (TOML), simulated, or a trajectory CSV written by
    /// `snake-cli run`, drawn as it is.
    input: PathBuf,
    /// Output file: `.gif`, or `.mp4` (with ffmpeg on PATH).
    #[arg(short, long)]
    output: PathBuf,
    /// With a CSV: the scenario it came from (for the path and waypoints;
    /// the body's size is read from the CSV itself).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override a scenario key, e.g. `--set friction.cn=5` (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    overrides: Vec<String>,
    /// Width in pixels (64 to 4096).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Height in pixels (64 to 4096).
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Frames per second of the video (at most 50).
    #[arg(long, default_value_t = 25.0)]
    fps: f64,
    /// Speed-up: simulated seconds per second of video (1 = real time).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// First simulated time shown (s).
    #[arg(long, default_value_t = 0.0)]
    start: f64,
    /// Last simulated time shown (s); default: the end of the run.
    #[arg(long)]
    end: Option<f64>,
}

/// Runs `snake-cli animate`.
pub fn main(args: &AnimateArgs) -> Result<(), Failure> {
    let opts = AnimateOptions {
        width: args.width,
        height: args.height,
        fps: args.fps,
        speed: args.speed,
        start: args.start,
        end: args.end,
    };
    opts.check().map_err(Failure::from)?;
    let is_csv = args
        .input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("animate {bar:30} frame {pos}/{len} ({eta} left)")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    });
    let mut progress = |k: usize, n: usize| {
        if let Some(bar) = &bar {
            bar.set_length(n as u64);
            bar.set_position(k as u64);
        }
    };
    let cancel = crate::interrupt::flag();
    let report = if is_csv {
        if !args.overrides.is_empty() {
            return Err(Failure::input(
                "--set changes a scenario that is simulated; a CSV is drawn as it is (give --set to `snake-cli run`)",
            ));
        }
        let scenario = match &args.scenario {
            Some(p) => Some(load_scenario(p, &[])?),
            None => None,
        };
        animate_csv(
            &args.input,
            scenario.as_ref(),
            &args.output,
            &opts,
            cancel,
            &mut progress,
        )
    } else {
        if args.scenario.is_some() {
            return Err(Failure::input(format!(
                "--scenario is for animating a trajectory CSV; {} is simulated",
                args.input.display()
            )));
        }
        let scenario = load_scenario(&args.input, &args.overrides)?;
        animate(&scenario, &args.output, &opts, cancel, &mut progress)
    };
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let report = report.map_err(Failure::from)?;
    eprintln!(
        "snake-cli: {} -> {} ({} frames, {}x{}, t = {:.2}-{:.2} s at {}x, {:.1} px/m)",
        args.input.display(),
        report.path.display(),
        report.frames,
        args.width,
        args.height,
        report.span.0,
        report.span.1,
        args.speed,
        report.view.scale
    );
    Ok(())
}
