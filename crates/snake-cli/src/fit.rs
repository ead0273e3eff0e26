//! `snake-cli fit`: the arguments, the files and the progress lines of a
//! fit to a measured trajectory. The engine (the fit file, the data, the
//! residuals, Levenberg–Marquardt, the uncertainty, the fitted scenario)
//! is `snake-study` (`snake_study::fit`, `snake_study::fit_solve`).
//!
//! A bad fit file or measured CSV fails at once (exit 2) before anything
//! runs; the estimates and the fitted scenario appear only when the fit
//! completed (exit 0); Ctrl-C stops it with exit 130 and writes nothing.

use std::path::{Path, PathBuf};
use std::time::Instant;

use snake_study::{fitted_scenario_toml, format_number, FitProgress, FitSpec};

use crate::common::{parameter_ranges, Failure, StudyOutputs};

/// Arguments of `snake-cli fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Fit file (TOML): `base` scenario, `data` (measured CSV), `columns`,
    /// `[set]`, `[[parameter]]` tables (`key`, `min`, `max`, optional
    /// `scale = "log"`), optional `noise`, `weights`, `units`, `time_span`,
    /// `time_offset` and `[fit]` settings.
    pub file: PathBuf,
    /// Estimates CSV (one row per parameter: key, estimate, std_error,
    /// ci_low, ci_high, …, correlations); `-` for standard output. Default:
    /// the fit file's name with the extension `.csv`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the fitted scenario as a complete scenario file (TOML).
    #[arg(long, value_name = "FILE")]
    pub best: Option<PathBuf>,
    /// Worker threads for the Jacobian's simulations (default: one per
    /// core). The result does not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
}

/// `snake-cli fit`.
pub fn main(args: &FitArgs) -> Result<(), Failure> {
    let started = Instant::now();
    let spec = FitSpec::from_file(&args.file).map_err(|e| wrong_file(e, &args.file))?;
    // Open both outputs now: a bad path fails before any simulating.
    let (outputs, pool) = StudyOutputs::open(
        &args.file,
        args.output.as_deref(),
        "fit",
        args.best.as_deref(),
    )?
    .pool(args.threads)?;
    let names = spec.names();
    let over = parameter_ranges(&spec.parameters);
    let columns: Vec<&str> = spec.columns.iter().map(|c| c.name.as_str()).collect();
    eprintln!(
        "snake-cli: fit {} (base {}, data {}: {} rows, {} used, {} values): {} over {}{}",
        spec.source,
        spec.base_path.display(),
        spec.data_path.display(),
        spec.data.rows_read,
        spec.data.times.len(),
        spec.data.samples(),
        columns.join(", "),
        over.join(", "),
        if spec.estimates_offset() {
            " and the time offset"
        } else {
            ""
        }
    );
    let mut progress = |p: &FitProgress| {
        let at: Vec<String> = names
            .iter()
            .zip(p.values)
            .map(|(k, v)| format!("{k} = {}", short(*v)))
            .collect();
        eprintln!(
            "snake-cli: {} {} ({} simulations): cost {} at {}",
            if p.stage == "cmaes" {
                "CMA-ES generation"
            } else {
                "iteration"
            },
            p.iteration,
            p.simulations,
            short(p.cost),
            at.join(", ")
        );
    };
    let result = match snake_study::run_fit(&pool, &spec, &mut progress, crate::interrupt::flag()) {
        Ok(r) => r,
        Err(e) => return Err(outputs.abandon(e, "estimates")),
    };
    let best_text = match outputs
        .wants_best()
        .then(|| fitted_scenario_toml(&spec, &result))
        .transpose()
    {
        Ok(t) => t,
        Err(e) => {
            outputs.discard();
            return Err(e.into());
        }
    };
    let target = outputs.table.clone();
    let estimates = result.to_csv_bytes();
    outputs.finish(
        |out| out.write_all(&estimates).map_err(|e| e.to_string()),
        "the estimates",
        best_text,
        "fitted scenario",
    )?;
    for line in result.summary_lines() {
        eprintln!("snake-cli: {line}");
    }
    eprintln!(
        "snake-cli: fit done in {:.2} s wall time -> {}",
        started.elapsed().as_secs_f64(),
        target.display()
    );
    Ok(())
}

/// Four significant digits for a line a person reads.
fn short(v: f64) -> String {
    format!("{v:.4e}")
        .parse::<f64>()
        .map(format_number)
        .unwrap_or_else(|_| v.to_string())
}

/// A scenario, sweep or optimisation file given to `fit` is refused with
/// the command it is for; other errors pass unchanged.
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
    if table.contains_key("data") {
        return e.into();
    }
    match crate::common::file_kind(path) {
        Some(crate::common::FileKind::Scenario) => Failure::input(format!(
            "{shown}: this is a scenario file, not a fit file (one has `base = \"scenario.toml\"`, `data = \"measured.csv\"`, `columns` and `[[parameter]]` tables); run it with `snake-cli run {shown}`"
        )),
        Some(crate::common::FileKind::Optimization) => Failure::input(format!(
            "{shown}: this is an optimisation file (it has an objective), not a fit file; run it with `snake-cli optimize {shown}`"
        )),
        _ => e.into(),
    }
}

/// `snake-cli plot fit`: the measured columns against the fitted (or any
/// estimates CSV's, or the start's) simulation, and the residuals.
pub fn plot_command(
    fit: &Path,
    estimates: Option<&Path>,
    output: Option<&Path>,
    title: Option<&str>,
) -> Result<(), Failure> {
    let spec = FitSpec::from_file(fit).map_err(|e| wrong_file(e, fit))?;
    let values = match estimates {
        Some(p) => spec.read_estimates(p)?,
        None => spec.start_values(),
    };
    let target = match output {
        Some(p) => p.to_path_buf(),
        None => {
            PathBuf::from(fit.file_stem().unwrap_or_else(|| "fit".as_ref())).with_extension("png")
        }
    };
    for f in snake_plot::fit_figure(&spec, &values, &target, title)? {
        eprintln!("snake-cli: wrote {}", f.display());
    }
    Ok(())
}
