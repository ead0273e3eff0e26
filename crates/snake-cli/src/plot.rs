//! `snake-cli plot`: the arguments of the figures and the files they
//! go to. The drawing is `snake-plot`.

use std::path::{Path, PathBuf};

use snake_plot::{ensure_font, sweep_figures, RunFigures, DEFAULT_SWEEP_METRICS};
use snake_study::Summary;

use crate::common::{load_scenario, Failure};

/// Which files to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Formats {
    Png,
    Svg,
    Both,
}

impl From<Formats> for snake_plot::Formats {
    fn from(f: Formats) -> snake_plot::Formats {
        match f {
            Formats::Png => snake_plot::Formats::Png,
            Formats::Svg => snake_plot::Formats::Svg,
            Formats::Both => snake_plot::Formats::Both,
        }
    }
}

/// Options of `snake-cli plot run`.
pub struct RunPlotOptions<'a> {
    /// The scenario, or a trajectory CSV.
    pub scenario: &'a Path,
    /// With a trajectory CSV: the scenario it came from.
    pub from_scenario: Option<&'a Path>,
    pub overrides: &'a [String],
    pub out_dir: &'a Path,
    pub joints: &'a [usize],
    pub detail: f64,
    pub snapshots: usize,
    pub periods: Option<u32>,
    pub formats: Formats,
}

/// What an input file of `plot` is, from its extension and first line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Input {
    /// A trajectory CSV (`t,px,py,…`).
    Trajectory,
    /// A sweep summary CSV (`case,…,status,…`).
    Summary,
    /// Another CSV.
    OtherCsv,
    /// Not a CSV (a scenario or sweep TOML, presumably).
    Toml,
}

fn input_kind(path: &Path) -> Input {
    use std::io::{BufRead, Read};
    let first = std::fs::File::open(path).ok().and_then(|f| {
        let mut line = String::new();
        std::io::BufReader::new(f)
            .take(1 << 20)
            .read_line(&mut line)
            .ok()
            .map(|_| line)
    });
    let csv_ext = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    match first.as_deref() {
        Some(l) if l.starts_with("t,px,py,") => Input::Trajectory,
        Some(l) if l.starts_with("case,") && l.contains(",status") => Input::Summary,
        _ if csv_ext => Input::OtherCsv,
        _ => Input::Toml,
    }
}

/// `snake-cli plot run`: simulates a scenario, or reads a trajectory CSV
/// (with `--scenario`, the scenario it came from), and writes the run
/// figures.
pub fn run_command(opts: &RunPlotOptions) -> Result<(), Failure> {
    ensure_font()?;
    let input = opts.scenario;
    let shown = input.display();
    match input_kind(input) {
        Input::Trajectory => {
            let Some(scenario_path) = opts.from_scenario else {
                return Err(Failure::input(format!(
                    "{shown}: a trajectory CSV holds no scenario; give the one it came from: `snake-cli plot run {shown} --scenario SCENARIO.toml` (with the same --set)"
                )));
            };
            if input_kind(scenario_path) != Input::Toml {
                return Err(Failure::input(format!(
                    "--scenario {}: this is a CSV; --scenario takes the scenario file (TOML) the trajectory came from",
                    scenario_path.display()
                )));
            }
            let scenario = load_scenario(scenario_path, opts.overrides)?;
            let written = snake_plot::run_figures_from_csv(
                &scenario,
                input,
                opts.out_dir,
                &RunFigures {
                    joints: opts.joints,
                    detail: opts.detail,
                    snapshots: opts.snapshots,
                    periods: opts.periods,
                    formats: opts.formats.into(),
                },
            )?;
            for f in written {
                eprintln!("snake-cli: wrote {}", f.display());
            }
            return Ok(());
        }
        Input::Summary => {
            return Err(Failure::input(format!(
                "{shown}: this is a sweep summary; draw it with `snake-cli plot sweep {shown}`"
            )))
        }
        Input::OtherCsv => {
            return Err(Failure::input(format!(
                "{shown}: not a trajectory CSV written by `snake-cli run` (its header does not start with `t,px,py,`)"
            )))
        }
        Input::Toml => {}
    }
    if opts.from_scenario.is_some() {
        return Err(Failure::input(format!(
            "--scenario is for plotting a trajectory CSV; {shown} is a scenario, which is simulated"
        )));
    }
    let scenario = load_scenario(opts.scenario, opts.overrides)?;
    let (written, metrics) = snake_plot::run_figures(
        &scenario,
        opts.out_dir,
        &RunFigures {
            joints: opts.joints,
            detail: opts.detail,
            snapshots: opts.snapshots,
            periods: opts.periods,
            formats: opts.formats.into(),
        },
        crate::interrupt::flag(),
    )?;
    if let Some(m) = &metrics {
        eprintln!(
            "snake-cli: mean forward velocity {:.6} m/s over {:.3}-{:.3} s ({} periods); px(T) = {:.6} m",
            m.mean_forward_velocity, m.window.start, m.window.end, m.window.periods, m.displacement_x
        );
    }
    for f in written {
        eprintln!("snake-cli: wrote {}", f.display());
    }
    Ok(())
}

/// Options of `snake-cli plot sweep`.
pub struct SweepPlotOptions<'a> {
    pub summary: &'a Path,
    pub out_dir: &'a Path,
    pub prefix: Option<&'a str>,
    pub title: Option<&'a str>,
    pub metrics: &'a [String],
    pub log_x: bool,
    pub formats: Formats,
}

/// `snake-cli plot sweep`.
pub fn sweep_command(opts: &SweepPlotOptions) -> Result<(), Failure> {
    ensure_font()?;
    let shown = opts.summary.display();
    match input_kind(opts.summary) {
        Input::Trajectory => {
            return Err(Failure::input(format!(
                "{shown}: this is a trajectory CSV (one run); draw it with `snake-cli plot run {shown} --scenario SCENARIO.toml`"
            )))
        }
        Input::Toml => {
            let hint = match crate::common::file_kind(opts.summary) {
                Some(crate::common::FileKind::Sweep) => format!(
                    "this is a sweep file; run it first: `snake-cli sweep {shown} --plot DIR` (or `-o summary.csv`, then `snake-cli plot sweep summary.csv`)"
                ),
                Some(crate::common::FileKind::Scenario) => format!(
                    "this is a scenario file; draw a run with `snake-cli plot run {shown}`"
                ),
                Some(crate::common::FileKind::Optimization) => format!(
                    "this is an optimisation file; run it first: `snake-cli optimize {shown} -o history.csv`, then `snake-cli plot optimize history.csv`"
                ),
                Some(crate::common::FileKind::Fit) => format!(
                    "this is a fit file; draw it with `snake-cli plot fit {shown} ESTIMATES.csv`"
                ),
                None => "not a sweep summary CSV (written by `snake-cli sweep`)".to_string(),
            };
            return Err(Failure::input(format!("{shown}: {hint}")));
        }
        _ => {}
    }
    let table = Summary::read_csv(opts.summary)?;
    std::fs::create_dir_all(opts.out_dir).map_err(|e| {
        Failure::input(format!(
            "{}: cannot create the output directory: {e}",
            opts.out_dir.display()
        ))
    })?;
    let prefix = match opts.prefix {
        Some(p) => p.to_string(),
        None => opts
            .summary
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into()),
    };
    let metrics: Vec<String> = if opts.metrics.is_empty() {
        DEFAULT_SWEEP_METRICS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        opts.metrics.to_vec()
    };
    let log = vec![opts.log_x; 2];
    for f in sweep_figures(
        &table,
        opts.out_dir,
        &prefix,
        opts.title,
        &metrics,
        &log,
        opts.formats.into(),
    )? {
        eprintln!("snake-cli: wrote {}", f.display());
    }
    Ok(())
}

/// Arguments of `snake-cli plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    #[command(subcommand)]
    pub what: PlotCommand,
}

/// What to draw.
#[derive(Debug, clap::Subcommand)]
pub enum PlotCommand {
    /// Simulate a scenario and draw the paper's Figs. 6, 7 and 8 and body
    /// snapshots (fig6_references, fig7_cm_motion, fig8_tracking,
    /// body_snapshots).
    Run {
        /// Scenario file (TOML), simulated; or a trajectory CSV written by
        /// `snake-cli run`, drawn as it is (give its scenario with
        /// --scenario).
        scenario: PathBuf,
        /// With a trajectory CSV: the scenario file it came from (for the
        /// references and the titles; --set applies to it).
        #[arg(long = "scenario", value_name = "SCENARIO")]
        from_scenario: Option<PathBuf>,
        /// Override a scenario key, e.g. `--set friction.cn=5` (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
        /// Output directory (created if missing).
        #[arg(short, long, default_value = ".")]
        out_dir: PathBuf,
        /// Joints (1-based) whose reference and actual angle Fig. 8 shows.
        #[arg(long, value_delimiter = ',', default_value = "1,3")]
        joints: Vec<usize>,
        /// Seconds from the start shown in Figs. 6 and 8 (the whole run in
        /// Fig. 7).
        #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
        detail: f64,
        /// Number of body snapshots, evenly spread over the run.
        #[arg(long, default_value_t = 7)]
        snapshots: usize,
        /// Average the metrics over the last K whole gait periods.
        #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
        periods: Option<u32>,
        /// Which files to write.
        #[arg(long, value_enum, default_value_t = Formats::Both)]
        format: Formats,
    },
    /// Draw a sweep summary: each metric against the parameter, or a heat
    /// map per metric for a two-parameter grid.
    Sweep {
        /// Summary CSV written by `snake-cli sweep`.
        summary: PathBuf,
        /// Output directory (created if missing).
        #[arg(short, long, default_value = ".")]
        out_dir: PathBuf,
        /// File name prefix (default: the summary's file name).
        #[arg(long)]
        prefix: Option<String>,
        /// Figure title (default: the parameter's name).
        #[arg(long)]
        title: Option<String>,
        /// Summary columns to draw (repeatable; default
        /// mean_forward_velocity and displacement_x).
        #[arg(long = "metric")]
        metrics: Vec<String>,
        /// Log scale for the parameter axis (line plots).
        #[arg(long)]
        log_x: bool,
        /// Which files to write.
        #[arg(long, value_enum, default_value_t = Formats::Both)]
        format: Formats,
    },
    /// Draw an optimisation history (`snake-cli optimize`'s CSV): the
    /// convergence and the evaluated points over the two most important
    /// parameters.
    Optimize {
        /// History CSV written by `snake-cli optimize`.
        history: PathBuf,
        /// Figure file, `.png` or `.svg` (default: the history's name with
        /// the extension `.png`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Figure title (default: the parameters' names).
        #[arg(long)]
        title: Option<String>,
    },
    /// Draw a fit (`snake-cli fit`): each measured column against the
    /// fitted simulation, and the residuals.
    Fit {
        /// The fit file.
        fit: PathBuf,
        /// Estimates CSV written by `snake-cli fit -o` (default: the
        /// start values).
        estimates: Option<PathBuf>,
        /// Figure file, `.png` or `.svg` (default: the fit file's name with
        /// the extension `.png`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Figure title.
        #[arg(long)]
        title: Option<String>,
    },
}

/// `snake-cli plot`.
pub fn main(args: &PlotArgs) -> Result<(), Failure> {
    match &args.what {
        PlotCommand::Run {
            scenario,
            from_scenario,
            overrides,
            out_dir,
            joints,
            detail,
            snapshots,
            periods,
            format,
        } => run_command(&RunPlotOptions {
            scenario,
            from_scenario: from_scenario.as_deref(),
            overrides,
            out_dir,
            joints,
            detail: *detail,
            snapshots: *snapshots,
            periods: *periods,
            formats: *format,
        }),
        PlotCommand::Sweep {
            summary,
            out_dir,
            prefix,
            title,
            metrics,
            log_x,
            format,
        } => sweep_command(&SweepPlotOptions {
            summary,
            out_dir,
            prefix: prefix.as_deref(),
            title: title.as_deref(),
            metrics,
            log_x: *log_x,
            formats: *format,
        }),
        PlotCommand::Optimize {
            history,
            output,
            title,
        } => crate::optimize::plot_command(history, output.as_deref(), title.as_deref()),
        PlotCommand::Fit {
            fit,
            estimates,
            output,
            title,
        } => crate::fit::plot_command(
            fit,
            estimates.as_deref(),
            output.as_deref(),
            title.as_deref(),
        ),
    }
}
