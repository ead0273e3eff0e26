//! `snake-cli optimize`: the arguments, the files and the progress lines
//! of a gait optimisation. The engine (the optimisation file, CMA-ES, the
//! evaluations, the history and the best scenario) is `snake-study`.
//!
//! A bad optimisation file fails at once (exit 2) before anything runs;
//! the history and the best scenario appear only when the optimisation
//! completed (exit 0); Ctrl-C stops it with exit 130 and writes nothing.

use std::path::{Path, PathBuf};
use std::time::Instant;

use snake_study::{best_scenario_toml, format_number, Generation, OptimizeSpec};

use crate::common::{parameter_ranges, Failure, StudyOutputs};

/// Arguments of `snake-cli optimize`.
#[derive(Debug, clap::Args)]
pub struct OptimizeArgs {
    /// Optimisation file (TOML): `base` scenario, `[set]`, `[[parameter]]`
    /// tables (`key`, `min`, `max`, optional `scale = "log"`), `maximize`
    /// or `minimize`, optional `constraints` and `[cmaes]` settings.
    pub file: PathBuf,
    /// History CSV path (one row per evaluation); `-` for standard output.
    /// Default: the optimisation file's name with the extension `.csv`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the best scenario as a complete scenario file (TOML)
    /// that `snake-cli run` reproduces exactly.
    #[arg(long, value_name = "FILE")]
    pub best: Option<PathBuf>,
    /// Worker threads (default: one per core). The result does not depend
    /// on it.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
}

/// Four significant digits for a line a person reads (the CSV holds every
/// digit).
fn short(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The progress line of a generation.
fn generation_line(g: &Generation, keys: &[String]) -> String {
    let best = match g.best {
        Some(b) => match b.judgement.objective {
            Some(o) => {
                let at: Vec<String> = keys
                    .iter()
                    .zip(&b.values)
                    .map(|(k, v)| format!("{k} = {}", short(*v)))
                    .collect();
                format!(
                    "best {}{} at {}",
                    short(o),
                    if b.feasible() { "" } else { " (infeasible)" },
                    at.join(", ")
                )
            }
            None => "no successful evaluation yet".to_string(),
        },
        None => "no evaluation yet".to_string(),
    };
    let failed = g
        .population
        .iter()
        .filter(|e| e.judgement.objective.is_none())
        .count();
    let infeasible = g
        .population
        .iter()
        .filter(|e| e.judgement.objective.is_some() && !e.feasible())
        .count();
    let mut notes = String::new();
    if infeasible > 0 {
        notes.push_str(&format!(", {infeasible} infeasible"));
    }
    if failed > 0 {
        notes.push_str(&format!(", {failed} failed"));
    }
    format!(
        "snake-cli: generation {} (run {}, λ = {}{notes}): {} evaluations, {best}, σ = {}",
        g.generation,
        g.restart,
        g.population.len(),
        g.evaluations,
        short(g.sigma)
    )
}

/// A scenario or sweep file given to `optimize` is refused with the
/// command it is for; other errors pass unchanged.
fn wrong_file(e: snake_study::Error, path: &Path) -> Failure {
    if e.kind != snake_study::ErrorKind::Input {
        return e.into();
    }
    let shown = path.display();
    let table: Option<toml::Table> =
        snake_scenario::read_text_bounded(path, snake_scenario::MAX_INPUT_BYTES)
            .ok()
            .and_then(|t| toml::from_str(&t).ok());
    let Some(table) = table else {
        return e.into();
    };
    let objective = table.contains_key("maximize") || table.contains_key("minimize");
    if crate::common::file_kind(path) == Some(crate::common::FileKind::Scenario) {
        Failure::input(format!(
            "{shown}: this is a scenario file, not an optimisation file (one has `base = \"scenario.toml\"`, `maximize` or `minimize` and `[[parameter]]` tables with `min` and `max`); run it with `snake-cli run {shown}`"
        ))
    } else if !objective && table.contains_key("parameter") {
        Failure::input(format!(
            "{shown}: this looks like a sweep file (no `maximize` or `minimize`); run it with `snake-cli sweep {shown}`, or add an objective to optimise ({})",
            e.message
        ))
    } else {
        e.into()
    }
}

/// `snake-cli optimize`.
pub fn main(args: &OptimizeArgs) -> Result<(), Failure> {
    let started = Instant::now();
    let spec = OptimizeSpec::from_file(&args.file).map_err(|e| wrong_file(e, &args.file))?;
    // Open both outputs now: a bad path fails before any simulating.
    let (outputs, pool) = StudyOutputs::open(
        &args.file,
        args.output.as_deref(),
        "history",
        args.best.as_deref(),
    )?
    .pool(args.threads)?;
    let threads = pool.current_num_threads();
    let keys = spec.keys();
    let over = parameter_ranges(&spec.parameters);
    let constraints = if spec.constraints.is_empty() {
        String::new()
    } else {
        let c: Vec<String> = spec.constraints.iter().map(|c| c.describe()).collect();
        format!(" subject to {}", c.join(", "))
    };
    eprintln!(
        "snake-cli: optimize {} (base {}): {}{constraints} over {}; CMA-ES seed {}, budget {} evaluations, on {threads} thread{}",
        spec.source,
        spec.base_path.display(),
        spec.objective.describe(),
        over.join(", "),
        spec.cmaes.seed,
        spec.cmaes.max_evaluations,
        if threads == 1 { "" } else { "s" }
    );
    let mut progress = |g: &Generation| eprintln!("{}", generation_line(g, &keys));
    let history = match snake_study::run_optimization(
        &pool,
        &spec,
        &mut progress,
        crate::interrupt::flag(),
    ) {
        Ok(h) => h,
        Err(e) => return Err(outputs.abandon(e, "history")),
    };
    let best_text = match outputs
        .wants_best()
        .then(|| best_scenario_toml(&spec, &history))
        .transpose()
    {
        Ok(t) => t,
        Err(e) => {
            outputs.discard();
            return Err(e.into());
        }
    };
    let target = outputs.table.clone();
    outputs.finish(
        |out| history.write_csv(out).map_err(|e| e.to_string()),
        "history",
        best_text,
        "best scenario",
    )?;
    let wall = started.elapsed().as_secs_f64();
    eprintln!(
        "snake-cli: {} evaluations in {wall:.2} s wall time (stopped: {}) -> {}",
        history.evaluations.len(),
        history.termination,
        target.display()
    );
    match history.best_evaluation() {
        Some(b) if b.judgement.objective.is_some() => {
            let at: Vec<String> = keys
                .iter()
                .zip(&b.values)
                .map(|(k, v)| format!("{k} = {}", format_number(*v)))
                .collect();
            eprintln!(
                "snake-cli: best ({}): {}{} at {} (evaluation {})",
                spec.objective.describe(),
                format_number(b.judgement.objective.unwrap_or_default()),
                if b.feasible() {
                    ""
                } else {
                    " — INFEASIBLE: no evaluation met every constraint"
                },
                at.join(", "),
                b.evaluation
            );
            Ok(())
        }
        _ => Err(Failure::runtime(format!(
            "no evaluation succeeded (see the status and message columns of {})",
            target.display()
        ))),
    }
}

/// `snake-cli plot optimize`.
pub fn plot_command(
    history: &Path,
    output: Option<&Path>,
    title: Option<&str>,
) -> Result<(), Failure> {
    let table = snake_study::HistoryTable::read_csv(history)?;
    let target = match output {
        Some(p) => p.to_path_buf(),
        None => PathBuf::from(history.file_stem().unwrap_or_else(|| "optimize".as_ref()))
            .with_extension("png"),
    };
    for f in snake_plot::optimize_figure(&table, &target, title)? {
        eprintln!("snake-cli: wrote {}", f.display());
    }
    Ok(())
}
