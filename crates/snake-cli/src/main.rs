//! `snake-cli`: the command-line front end of snake-rs. It parses
//! arguments, loads the scenario and streams the trajectory to a CSV file;
//! all physics lives in `snake-core`.
//!
//! Exit codes: 0 success, 1 the simulation or the output failed, 2 bad
//! input (arguments, scenario, output path).

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use snake_core::record::CsvWriter;
use snake_core::{MetricsWindow, Observation, RunError, SampleSink, Scenario, Simulation};

/// Exit code for a failed simulation or output.
const EXIT_FAILURE: u8 = 1;
/// Exit code for bad input.
const EXIT_BAD_INPUT: u8 = 2;

#[derive(Parser)]
#[command(name = "snake-cli", version, about = "Simulate a planar wheel-less snake robot (Baysal & Altas 2020)")]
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
        /// Override a scenario key, e.g. `--set friction.cn=5` (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
    },
}

/// A failure, with the exit code it maps to.
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    fn input(message: impl ToString) -> Failure {
        Failure {
            code: EXIT_BAD_INPUT,
            message: message.to_string(),
        }
    }
    fn runtime(message: impl ToString) -> Failure {
        Failure {
            code: EXIT_FAILURE,
            message: message.to_string(),
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            output,
            overrides,
        } => run(&scenario, output.as_deref(), &overrides),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("snake-cli: error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// Loads the scenario file and applies the `--set` overrides in order.
fn load_scenario(path: &Path, overrides: &[String]) -> Result<Scenario, Failure> {
    let mut scenario = Scenario::from_file(path).map_err(Failure::input)?;
    for text in overrides {
        scenario = scenario
            .with_override_str(text, &format!("--set {text}"))
            .map_err(Failure::input)?;
    }
    Ok(scenario)
}

/// Where the CSV goes: a temporary file beside the target, renamed into
/// place on success and removed on failure, or standard output.
enum Destination {
    File { temp: PathBuf, target: PathBuf },
    Stdout,
}

impl Destination {
    /// Creates the temporary file now, so that a bad output path fails
    /// before any simulating.
    fn open(target: &Path) -> Result<(Destination, Box<dyn Write>), Failure> {
        if target == Path::new("-") {
            return Ok((Destination::Stdout, Box::new(BufWriter::new(io::stdout().lock()))));
        }
        let name = target
            .file_name()
            .ok_or_else(|| Failure::input(format!("{}: output path names no file", target.display())))?;
        if target.is_dir() {
            return Err(Failure::input(format!("{}: output path is a directory", target.display())));
        }
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let temp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| {
                Failure::input(format!(
                    "{}: cannot write output in directory {}: {e}",
                    target.display(),
                    dir.display()
                ))
            })?;
        Ok((
            Destination::File {
                temp,
                target: target.to_path_buf(),
            },
            Box::new(BufWriter::with_capacity(1 << 16, file)),
        ))
    }

    fn commit(&self) -> Result<(), Failure> {
        if let Destination::File { temp, target } = self {
            fs::rename(temp, target).map_err(|e| {
                let _ = fs::remove_file(temp);
                Failure::runtime(format!("{}: cannot move the finished output into place: {e}", target.display()))
            })?;
        }
        Ok(())
    }

    fn discard(&self) {
        if let Destination::File { temp, .. } = self {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Streams samples to the CSV writer.
struct CsvSink<W: Write> {
    writer: CsvWriter<W>,
}

impl<W: Write> SampleSink for CsvSink<W> {
    type Error = io::Error;
    fn sample(&mut self, observation: &Observation) -> Result<(), io::Error> {
        self.writer.write(observation)
    }
}

fn run(scenario_path: &Path, output: Option<&Path>, overrides: &[String]) -> Result<(), Failure> {
    let started = Instant::now();
    let scenario = load_scenario(scenario_path, overrides)?;
    let target = match output {
        Some(p) => p.to_path_buf(),
        None => {
            let stem = scenario_path.file_stem().unwrap_or_else(|| "trajectory".as_ref());
            PathBuf::from(stem).with_extension("csv")
        }
    };
    let (destination, out) = Destination::open(&target)?;
    let result = simulate(&scenario, out);
    match result {
        Ok(summary) => {
            destination.commit()?;
            let wall = started.elapsed().as_secs_f64();
            eprint!("{}", summary.render(scenario_path, &target, wall));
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
    fn render(&self, scenario_path: &Path, target: &Path, wall: f64) -> String {
        let s = &self.report.stats;
        let mut text = format!(
            "snake-cli: {} -> {} ({} rows)\n  simulated {} s in {:.3} s wall time\n  steps: {} accepted, {} rejected; RHS evaluations: {}\n  final CM: px = {:.6} m, py = {:.6} m\n",
            scenario_path.display(),
            target.display(),
            self.report.samples,
            self.scenario.simulation.duration,
            wall,
            s.accepted_steps,
            s.rejected_steps,
            s.rhs_evaluations,
            self.final_px,
            self.final_py,
        );
        if let Some(m) = &self.report.metrics {
            let what = if m.window.periods > 0 {
                format!("the last {} gait periods", m.window.periods)
            } else {
                "the last third of the run".to_string()
            };
            text.push_str(&format!(
                "  mean forward velocity over {what} ({:.3}-{:.3} s): {:.6} m/s\n",
                m.window.start, m.window.end, m.mean_forward_velocity
            ));
        }
        text
    }
}

fn simulate(scenario: &Scenario, out: Box<dyn Write>) -> Result<Summary, Failure> {
    let mut sim = Simulation::from_scenario(scenario).map_err(Failure::input)?;
    let links = scenario.robot.links as usize;
    let writer = CsvWriter::new(out, links).map_err(|e| Failure::runtime(format!("writing output: {e}")))?;
    let mut sink = CsvSink { writer };
    let duration = scenario.simulation.duration;
    let window = MetricsWindow::last_periods(0.0, duration, sim.model().gait().period(), None);
    let report = sim
        .run(&scenario.output_times(), Some(window), &mut sink)
        .map_err(|e| match e {
            RunError::Solver(e) => Failure::runtime(format!("simulation failed: {e}")),
            RunError::Sink(e) => Failure::runtime(format!("writing output: {e}")),
        })?;
    sink.writer
        .finish()
        .map_err(|e| Failure::runtime(format!("writing output: {e}")))?;
    let layout = sim.model().layout();
    Ok(Summary {
        scenario: *scenario,
        final_px: sim.state()[layout.px()],
        final_py: sim.state()[layout.py()],
        report,
    })
}
