//! Pieces shared by the subcommands: failures and their exit codes,
//! scenario loading with `--set` overrides, and output destinations
//! (standard output, or a [`snake_io::output::OutputFile`] that appears
//! only when complete).

use std::io::{self, BufWriter, Write};
use std::path::Path;

use snake_core::{Observation, SampleSink, SnakeModel};
use snake_io::output::OutputFile;
use snake_io::record::{estimated_csv_bytes, ColumnSelection};
use snake_scenario::Scenario;

/// Exit code for a failed simulation or output.
pub const EXIT_FAILURE: u8 = 1;
/// Exit code for bad input.
pub const EXIT_BAD_INPUT: u8 = 2;

/// A failure, with the exit code it maps to.
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl From<snake_study::Error> for Failure {
    fn from(e: snake_study::Error) -> Failure {
        let code = match e.kind {
            snake_study::ErrorKind::Input => EXIT_BAD_INPUT,
            snake_study::ErrorKind::Runtime => EXIT_FAILURE,
            snake_study::ErrorKind::Interrupted => crate::interrupt::EXIT_INTERRUPTED,
        };
        Failure {
            code,
            message: e.message,
        }
    }
}

impl Failure {
    pub fn input(message: impl ToString) -> Failure {
        Failure {
            code: EXIT_BAD_INPUT,
            message: message.to_string(),
        }
    }
    pub fn runtime(message: impl ToString) -> Failure {
        Failure {
            code: EXIT_FAILURE,
            message: message.to_string(),
        }
    }
}

/// Prints each warning as `snake-cli: warning: …` on standard error.
pub fn print_warnings(warnings: &[snake_scenario::ScenarioWarning]) {
    for w in warnings {
        eprintln!("snake-cli: warning: {w}");
    }
}

/// Loads the scenario file and applies the `--set` overrides in order,
/// printing its warnings (settings that do nothing).
/// A sweep file given here is refused with the subcommand it is for.
pub fn load_scenario(path: &Path, overrides: &[String]) -> Result<Scenario, Failure> {
    let scenario = load_scenario_quietly(path, overrides)?;
    print_warnings(&scenario.warnings());
    Ok(scenario)
}

fn load_scenario_quietly(path: &Path, overrides: &[String]) -> Result<Scenario, Failure> {
    // All overrides are applied, then validated together: their order
    // does not matter.
    Scenario::from_file(path)
        .map_err(|e| match file_kind(path) {
            Some(FileKind::Sweep) => Failure::input(format!(
                "{}: this is a sweep file (it has `base` and `[[parameter]]`), not a scenario; run it with `snake-cli sweep {}`",
                path.display(),
                path.display()
            )),
            Some(FileKind::Optimization) => Failure::input(format!(
                "{}: this is an optimisation file (it has `base`, `[[parameter]]` and an objective), not a scenario; run it with `snake-cli optimize {}`",
                path.display(),
                path.display()
            )),
            Some(FileKind::Fit) => Failure::input(format!(
                "{}: this is a fit file (it has `base`, `data` and `[[parameter]]`), not a scenario; run it with `snake-cli fit {}`",
                path.display(),
                path.display()
            )),
            _ => Failure::input(e),
        })?
        .with_overrides_str(overrides, "--set")
        .map_err(Failure::input)
}

/// The CSV columns `run` writes: those of `--columns LIST`, or all.
pub fn select_columns(scenario: &Scenario, list: Option<&str>) -> Result<ColumnSelection, Failure> {
    // The guidance, contact (`contact_fn_*`) and stop (`stop_torque_*`)
    // columns as every writer of a trajectory has them.
    snake_study::trajectory_columns(scenario, list)
        .map_err(|e| Failure::input(format!("--columns: {e}")))
}

/// A CSV estimated above this many bytes gets a warning before the run.
pub const LARGE_CSV_BYTES: u64 = 1_000_000_000;

/// The warning for a run whose CSV of `columns` would exceed
/// [`LARGE_CSV_BYTES`], with the estimate and what to do about it.
pub fn large_output_warning(scenario: &Scenario, columns: &ColumnSelection) -> Option<String> {
    let rows = scenario.output_times().len();
    let bytes = estimated_csv_bytes(rows, columns.len());
    (bytes > LARGE_CSV_BYTES).then(|| {
        format!(
            "the CSV will be about {:.1} GB ({rows} rows × {} columns, about {} bytes a number); to write less, select columns with --columns (e.g. --columns t,px,py,vt), raise simulation.output_interval (now {} s), or use --summary-only",
            bytes as f64 / 1e9,
            columns.len(),
            snake_io::record::CSV_BYTES_PER_VALUE,
            scenario.simulation.output_interval,
        )
    })
}

/// A sink that keeps nothing (`run --summary-only`: the metrics are
/// accumulated by the simulation itself); it does not even build the
/// observations.
pub struct Discard;

impl SampleSink for Discard {
    type Error = io::Error;
    fn sample(&mut self, _observation: &Observation) -> io::Result<()> {
        Ok(())
    }
    fn sample_state(
        &mut self,
        _model: &mut SnakeModel,
        _t: f64,
        _state: &[f64],
        _scratch: &mut Observation,
    ) -> io::Result<()> {
        Ok(())
    }
    fn discards_samples(&self) -> bool {
        true
    }
}

/// Checks that files can be created in the existing directory `dir` (by
/// creating and removing an empty one), so that a sweep fails before its
/// cases run rather than after.
pub fn probe_writable(dir: &Path) -> io::Result<()> {
    let probe = dir.join(format!(".snake-cli-write-test-{}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    std::fs::remove_file(&probe)
}

/// What a TOML input file is, judged by its top-level keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A scenario: only scenario sections (`[robot]`, `[simulation]`, …).
    Scenario,
    /// A sweep: `base = "…"` or `[[parameter]]` tables, no objective.
    Sweep,
    /// An optimisation: a sweep-like file with `maximize` or `minimize`.
    Optimization,
    /// A fit: a sweep-like file with `data` (a measured CSV).
    Fit,
}

/// The kind of the TOML file at `path`, or None if it is not readable
/// TOML or is neither kind.
pub fn file_kind(path: &Path) -> Option<FileKind> {
    let text = snake_scenario::read_text_bounded(path, snake_scenario::MAX_INPUT_BYTES).ok()?;
    let table: toml::Table = toml::from_str(&text).ok()?;
    if table.contains_key("maximize") || table.contains_key("minimize") {
        return Some(FileKind::Optimization);
    }
    if table.contains_key("data") && table.contains_key("base") {
        return Some(FileKind::Fit);
    }
    if table.contains_key("base") || table.contains_key("parameter") {
        return Some(FileKind::Sweep);
    }
    let mut sections: Vec<&str> = snake_scenario::KEYS
        .iter()
        .filter_map(|k| k.split_once('.').map(|(s, _)| s))
        .collect();
    // The world's lists and generators.
    sections.extend(["obstacle", "obstacles", "wall"]);
    if table.keys().all(|k| sections.contains(&k.as_str())) {
        Some(FileKind::Scenario)
    } else {
        None
    }
}

/// Where an output goes: an [`OutputFile`] (a temporary file beside the
/// target, moved into place on success and removed on failure), or
/// standard output.
pub enum Destination {
    File(OutputFile),
    Stdout,
}

impl Destination {
    /// Opens the output now, so that a bad output path fails before any
    /// simulating.
    pub fn open(target: &Path) -> Result<(Destination, Box<dyn Write + Send>), Failure> {
        if target == Path::new("-") {
            return Ok((Destination::Stdout, Box::new(BufWriter::new(io::stdout()))));
        }
        let (output, file) = OutputFile::create(target).map_err(Failure::input)?;
        Ok((
            Destination::File(output),
            Box::new(BufWriter::with_capacity(1 << 16, file)),
        ))
    }

    /// Puts the finished output in place (the writer must be flushed and
    /// dropped first).
    pub fn commit(self) -> Result<(), Failure> {
        match self {
            Destination::File(output) => {
                let committed = output.commit().map_err(Failure::runtime)?;
                if let Some(warning) = committed.warning {
                    eprintln!("snake-cli: warning: {warning}");
                }
                Ok(())
            }
            Destination::Stdout => Ok(()),
        }
    }

    /// Gives the output up, leaving an existing target as it was.
    pub fn discard(self) {
        if let Destination::File(output) = self {
            output.discard();
        }
    }
}

/// The outputs of a study that writes a table and, with `--best`, a
/// scenario file (`snake-cli optimize`, `snake-cli fit`): both opened
/// before any simulating, so that a bad path fails first, and put in
/// place together or not at all.
pub struct StudyOutputs {
    /// Where the table goes (`-`: standard output).
    pub table: std::path::PathBuf,
    destination: Destination,
    out: Box<dyn Write + Send>,
    best: Option<(std::path::PathBuf, Destination, Box<dyn Write + Send>)>,
}

impl StudyOutputs {
    /// Opens the table (`output`, else the study file's stem with `.csv`,
    /// `default_stem` when it has none) and the `best` scenario file.
    pub fn open(
        study_file: &Path,
        output: Option<&Path>,
        default_stem: &str,
        best: Option<&Path>,
    ) -> Result<StudyOutputs, Failure> {
        let table = match output {
            Some(p) => p.to_path_buf(),
            None => {
                let stem = study_file
                    .file_stem()
                    .unwrap_or_else(|| default_stem.as_ref());
                std::path::PathBuf::from(stem).with_extension("csv")
            }
        };
        if best == Some(Path::new("-")) && table == Path::new("-") {
            return Err(Failure::input(
                "--best - and -o - would both write to standard output; give one of them a file",
            ));
        }
        let (destination, out) = Destination::open(&table)?;
        let best = match best {
            Some(p) => match Destination::open(p) {
                Ok((d, w)) => Some((p.to_path_buf(), d, w)),
                Err(f) => {
                    destination.discard();
                    return Err(f);
                }
            },
            None => None,
        };
        Ok(StudyOutputs {
            table,
            destination,
            out,
            best,
        })
    }

    /// The worker pool of `threads` (None: one per core); on a failure the
    /// outputs are given up first.
    pub fn pool(
        self,
        threads: Option<u64>,
    ) -> Result<(StudyOutputs, snake_study::ThreadPool), Failure> {
        match snake_study::thread_pool(threads.map(|n| n as usize)) {
            Ok(pool) => Ok((self, pool)),
            Err(e) => {
                self.discard();
                Err(e.into())
            }
        }
    }

    /// Whether a best (fitted) scenario file is wanted.
    pub fn wants_best(&self) -> bool {
        self.best.is_some()
    }

    /// Gives both outputs up after the study failed with `e`, and says
    /// why; an interruption (Ctrl-C) says that no `unwritten` ("history",
    /// "estimates") was written.
    pub fn abandon(self, e: snake_study::Error, unwritten: &str) -> Failure {
        self.discard();
        let mut f = Failure::from(e);
        if f.code == crate::interrupt::EXIT_INTERRUPTED {
            f.message = format!("interrupted; no {unwritten} written");
        }
        f
    }

    /// Gives both outputs up, leaving existing files as they were.
    pub fn discard(self) {
        self.destination.discard();
        if let Some((_, d, _)) = self.best {
            d.discard();
        }
    }

    /// Writes the table with `write_table` (`table_what` names it in an
    /// error: "history", "the estimates") and the scenario text `best_text`
    /// (`best_what`: "best scenario", "fitted scenario"), then puts both in
    /// place; on a failure neither is.
    pub fn finish(
        mut self,
        write_table: impl FnOnce(&mut dyn Write) -> Result<(), String>,
        table_what: &str,
        best_text: Option<String>,
        best_what: &str,
    ) -> Result<(), Failure> {
        let written =
            write_table(&mut self.out).and_then(|_| self.out.flush().map_err(|e| e.to_string()));
        drop(self.out);
        if let Err(e) = written {
            self.destination.discard();
            if let Some((_, d, _)) = self.best {
                d.discard();
            }
            return Err(Failure::runtime(format!(
                "{}: writing {table_what}: {e}",
                self.table.display()
            )));
        }
        if let (Some((path, best_destination, mut best_out)), Some(text)) = (self.best, best_text) {
            let written = best_out
                .write_all(text.as_bytes())
                .and_then(|_| best_out.flush());
            drop(best_out);
            if let Err(e) = written {
                best_destination.discard();
                self.destination.discard();
                return Err(Failure::runtime(format!("writing the {best_what}: {e}")));
            }
            self.destination.commit()?;
            best_destination.commit()?;
            eprintln!("snake-cli: {best_what} -> {}", path.display());
        } else {
            self.destination.commit()?;
        }
        Ok(())
    }
}

/// The parameters' ranges for a study's opening line:
/// `friction.cn in [1, 10] (log)`.
pub fn parameter_ranges(parameters: &[snake_study::OptParameter]) -> Vec<String> {
    parameters
        .iter()
        .map(|p| {
            format!(
                "{} in [{}, {}]{}",
                p.key,
                snake_study::format_number(p.min),
                snake_study::format_number(p.max),
                if p.log { " (log)" } else { "" }
            )
        })
        .collect()
}
