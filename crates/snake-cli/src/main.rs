//! `snake-cli`: the command-line front end of snake-rs. It parses
//! arguments, loads the scenario and streams the trajectory to a CSV file;
//! all physics lives in `snake-core`.
//!
//! Exit codes: 0 success, 1 the simulation or the output failed, 2 bad
//! input (arguments, scenario, output path), 130 interrupted (Ctrl-C or
//! SIGTERM; no output is left behind).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{CommandFactory, Parser, Subcommand};
use snake_core::{Method, RunError, SampleSink, Simulation};
use snake_io::record::ColumnSelection;
use snake_scenario::run::{run_prepared, RunOptions};
use snake_scenario::{Scenario, ValidScenario};

mod animate;
mod common;
mod completions;
mod csv_thread;
mod fit;
mod interrupt;
mod keys;
mod optimize;
mod plot;
mod schema;
mod show;
mod sweep;

use common::{load_scenario, Destination, Failure};
use snake_scenario::FromScenario;

#[derive(Parser)]
#[command(
    name = "snake-cli",
    version = env!("SNAKE_CLI_VERSION"),
    about = "Simulate a planar wheel-less snake robot (Baysal & Altas 2020)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario and write its trajectory as CSV.
    Run {
        /// Scenario file (TOML); keys left out take the paper's values.
        scenario: PathBuf,
        /// Output CSV path; `-` for standard output. Default: the scenario's
        /// file name with the extension `.csv`, in the current directory.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Write only these CSV columns, in the order given, e.g.
        /// `t,px,py,vt` or `t,theta_*` (`NAME_*`: every column of a
        /// per-link or per-joint group).
        #[arg(long, value_name = "LIST", conflicts_with = "summary_only")]
        columns: Option<String>,
        /// Write no CSV: run and print only the summary.
        #[arg(long, conflicts_with = "output")]
        summary_only: bool,
        /// Override a scenario key, e.g. `--set friction.cn=5` (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Print the resolved scenario: every key with its value and where it
    /// came from (default, file, --set), as a scenario file.
    Show {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Override a scenario key, e.g. `--set friction.cn=5` (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Run a base scenario over any number of parameters in parallel and
    /// write one summary row per case.
    Sweep(sweep::SweepArgs),
    /// Search gait or controller parameters by CMA-ES (maximise or
    /// minimise a metric under constraints) and write every evaluation.
    Optimize(optimize::OptimizeArgs),
    /// Fit scenario parameters (friction, gains) to a measured trajectory
    /// by least squares and write the estimates with their errors.
    Fit(fit::FitArgs),
    /// Draw figures (PNG and SVG) of a run or of a sweep summary.
    Plot(plot::PlotArgs),
    /// Animate a run (simulated from a scenario, or read from a trajectory
    /// CSV) as a GIF or MP4: the body to scale, its trail, time and scale.
    Animate(animate::AnimateArgs),
    /// Print every scenario key with its default, allowed values, unit and
    /// meaning (optionally of one section or key).
    Keys {
        /// A section (`robot`) or key (`robot.links`) to show alone.
        prefix: Option<String>,
    },
    /// Print the JSON Schema of a scenario, sweep or optimisation file,
    /// for editors (Taplo, Even Better TOML: `#:schema FILE` on line 1).
    Schema {
        /// Which file the schema describes.
        #[arg(long = "file", value_enum, default_value = "scenario")]
        kind: schema::FileKind,
        /// Write it to this file instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Print the shell completion script (e.g. `snake-cli completions bash
    /// > ~/.local/share/bash-completion/completions/snake-cli`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page snake-cli(1), or write one page per command
    /// into a directory.
    Man {
        /// Directory for snake-cli.1, snake-cli-run.1, … (must exist).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Write the generated reference pages and schemas into DIR (the
    /// project's docs/).
    #[command(hide = true)]
    Reference {
        /// Output directory (docs/).
        dir: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    interrupt::install();
    let result = match cli.command {
        Command::Run {
            scenario,
            output,
            columns,
            summary_only,
            overrides,
        } => {
            let what = if summary_only {
                Output::SummaryOnly
            } else {
                Output::Csv(output, columns)
            };
            run(&scenario, what, &overrides)
        }
        Command::Show {
            scenario,
            overrides,
        } => show::command(&scenario, &overrides),
        Command::Sweep(args) => sweep::main(&args),
        Command::Optimize(args) => optimize::main(&args),
        Command::Fit(args) => fit::main(&args),
        Command::Plot(args) => plot::main(&args),
        Command::Animate(args) => animate::main(&args),
        Command::Keys { prefix } => keys::keys_text(prefix.as_deref()).map(|t| print!("{t}")),
        Command::Schema { kind, output } => schema::main(kind, output.as_deref()),
        Command::Completions { shell } => completions::completions(shell, &mut Cli::command()),
        Command::Man { output } => completions::man(Cli::command(), output.as_deref()),
        Command::Reference { dir } => keys::write_reference(&dir),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("snake-cli: error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// What `run` writes.
enum Output {
    /// The CSV at this path (default: from the scenario's name), with
    /// these columns (default: all).
    Csv(Option<PathBuf>, Option<String>),
    /// No CSV: only the summary (`--summary-only`).
    SummaryOnly,
}

fn run(scenario_path: &Path, output: Output, overrides: &[String]) -> Result<(), Failure> {
    let started = Instant::now();
    let scenario = load_scenario(scenario_path, overrides)?
        .into_valid(&scenario_path.display().to_string())
        .map_err(Failure::input)?;
    let (output, columns) = match output {
        Output::SummaryOnly => {
            let summary = simulate(&scenario, None)?;
            let wall = started.elapsed().as_secs_f64();
            eprint!("{}", summary.render(scenario_path, None, wall));
            return Ok(());
        }
        Output::Csv(output, columns) => (output, columns),
    };
    let columns = common::select_columns(&scenario, columns.as_deref())?;
    // The CSV holds every sample of its columns: its size is limited (a
    // summary-only run's or a sweep's summary is not).
    scenario
        .check_output_size_with(columns.len(), &scenario_path.display().to_string())
        .map_err(Failure::input)?;
    let target = match output {
        Some(p) => p,
        None => {
            let stem = scenario_path
                .file_stem()
                .unwrap_or_else(|| "trajectory".as_ref());
            PathBuf::from(stem).with_extension("csv")
        }
    };
    let (destination, out) = Destination::open(&target)?;
    if let Some(warning) = common::large_output_warning(&scenario, &columns) {
        eprintln!("snake-cli: warning: {warning}");
    }
    let result = simulate(&scenario, Some((out, &columns)));
    match result {
        Ok(summary) => {
            destination.commit()?;
            let wall = started.elapsed().as_secs_f64();
            eprint!("{}", summary.render(scenario_path, Some(&target), wall));
            Ok(())
        }
        Err(f) => {
            destination.discard();
            Err(f)
        }
    }
}

struct Summary {
    scenario: Scenario,
    report: snake_core::RunReport,
    final_px: f64,
    final_py: f64,
}

impl Summary {
    fn render(&self, scenario_path: &Path, target: Option<&Path>, wall: f64) -> String {
        let s = &self.report.stats;
        let target = match target {
            Some(t) => format!("{} ({} rows)", t.display(), self.report.samples),
            None => "summary only, no CSV written".to_string(),
        };
        let mut text = format!(
            "snake-cli: {} -> {}\n  simulated {} s in {:.3} s wall time\n  steps: {} accepted, {} rejected; RHS evaluations: {}\n  final CM: px = {:.6} m, py = {:.6} m\n",
            scenario_path.display(),
            target,
            match self.report.stopped_at {
                Some(t) => format!("{t:.3}"),
                None => self.scenario.simulation.duration.to_string(),
            },
            wall,
            s.accepted_steps,
            s.rejected_steps,
            s.rhs_evaluations,
            self.final_px,
            self.final_py,
        );
        let method = match self.scenario.method() {
            Method::Dopri5 => "dopri5".to_string(),
            Method::Rodas5p => "rodas5p (stiff)".to_string(),
            Method::Auto => format!(
                "auto ({} switch(es), {:.3} s on rodas5p)",
                s.method_switches, s.stiff_time
            ),
        };
        text.push_str(&format!("  method: {method}"));
        if s.events > 0 {
            text.push_str(&format!("; events located: {}", s.events));
        }
        text.push('\n');
        if let Some(t) = self.report.stopped_at {
            text.push_str(&format!(
                "  stopped at t = {t:.6} s: the end of the course was reached (guidance.stop_at_end)\n"
            ));
        }
        if self.report.metrics.is_none() {
            text.push_str("  no metrics: the run covered no time\n");
        }
        if let Some(m) = &self.report.metrics {
            if let Some(early) = &m.early_end {
                text.push_str(&format!("  metrics: {}\n", early.describe(&m.window)));
            }
            let what = if m.window.periods > 0 {
                format!("the last {} gait periods", m.window.periods)
            } else if m.early_end.is_some() {
                "the window".to_string()
            } else {
                "the last third of the run".to_string()
            };
            text.push_str(&format!(
                "  mean forward velocity over {what} ({:.3}-{:.3} s): {:.6} m/s\n",
                m.window.start, m.window.end, m.mean_forward_velocity
            ));
            let worst = m.rms_tracking_error.iter().fold(0.0f64, |a, &e| a.max(e));
            text.push_str(&format!(
                "  distance {:.6} m (x: {:.6} m), final heading {:.6} rad, max |py| {:.6} m, worst RMS joint tracking error {:.6} rad\n",
                m.distance, m.displacement_x, m.final_heading, m.max_abs_py, worst
            ));
            let cot = match m.cost_of_transport {
                Some(c) => format!("{c:.6}"),
                None => "none (the CM did not move)".to_string(),
            };
            text.push_str(&format!(
                "  mean power {:.6} W (absolute {:.6} W), energy {:.6} J, cost of transport {cot}, RMS torque {:.6} N·m, peak torque {:.6} N·m\n",
                m.mean_power, m.mean_absolute_power, m.energy, m.rms_torque, m.peak_torque
            ));
            if let (Some(rms), Some(last)) = (m.cross_track_error_rms, m.cross_track_error_final) {
                text.push_str(&format!(
                    "  cross-track error: RMS {rms:.6} m over the window, final {last:.6} m\n"
                ));
            }
            if let Some(w) = m.world {
                text.push_str(&format!(
                    "  contact impulse {:.6} N·s, in contact {:.1} % of the window, max penetration {:.3e} m, work against gravity {:.6} J\n",
                    w.contact_impulse,
                    100.0 * w.contact_time_fraction,
                    w.max_penetration,
                    w.work_against_gravity
                ));
            }
        }
        text
    }
}

/// Runs `scenario`, writing the `columns` of its CSV to `out`, or with
/// `None` writing nothing.
fn simulate(
    scenario: &ValidScenario,
    out: Option<(Box<dyn Write + Send>, &ColumnSelection)>,
) -> Result<Summary, Failure> {
    let mut sim = Simulation::from_scenario(scenario).map_err(Failure::input)?;
    let report = match out {
        None => {
            let mut sink = interrupt::Interruptible(common::Discard);
            drive(&mut sim, scenario, &mut sink)?
        }
        Some((out, columns)) => {
            // Rows are formatted on a second thread while the integration
            // goes on.
            let writer = csv_thread::ThreadedCsvSink::new(out, sim.model(), columns)
                .map_err(|e| Failure::runtime(format!("writing output: {e}")))?;
            let mut sink = interrupt::Interruptible(writer);
            let report = drive(&mut sim, scenario, &mut sink)?;
            sink.0
                .finish()
                .map_err(|e| Failure::runtime(format!("writing output: {e}")))?;
            report
        }
    };
    let layout = sim.model().layout();
    Ok(Summary {
        scenario: (**scenario).clone(),
        final_px: sim.state()[layout.px()],
        final_py: sim.state()[layout.py()],
        report,
    })
}

/// Runs the prepared simulation into `sink`, with the run's failures as
/// exit codes.
fn drive<S: SampleSink<Error = std::io::Error>>(
    sim: &mut Simulation,
    scenario: &ValidScenario,
    sink: &mut S,
) -> Result<snake_core::RunReport, Failure> {
    run_prepared(sim, scenario, &RunOptions::default(), sink).map_err(|e| match e {
        RunError::Solver(e) => Failure::runtime(format!("simulation failed: {e}")),
        RunError::Sink(e) if e.kind() == std::io::ErrorKind::Interrupted => Failure {
            code: interrupt::EXIT_INTERRUPTED,
            message: "interrupted; no output written".to_string(),
        },
        RunError::Sink(e) => Failure::runtime(format!("writing output: {e}")),
        other => Failure::input(other),
    })
}
