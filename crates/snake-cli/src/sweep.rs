//! `snake-cli sweep`: the arguments, the files and the progress display of
//! a sweep. The engine (sweep files, designs, running the cases, the
//! summary and its CSV) is `snake-study`; the figures are `snake-plot`.
//!
//! A case that fails while running is reported in its row and in the exit
//! code (1), and the others still run; a bad sweep file fails at once
//! (exit 2).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use snake_study::{describe, Design, Progress, Sweep};

use crate::common::{Destination, Failure};

/// Options of `snake-cli sweep`.
pub struct SweepOptions<'a> {
    pub sweep_path: &'a Path,
    pub output: Option<&'a Path>,
    pub keep: Option<&'a Path>,
    pub plot: Option<&'a Path>,
    pub plot_format: snake_plot::Formats,
    pub threads: Option<usize>,
    pub periods: Option<u32>,
}

/// The line printed for a finished case.
fn case_line(p: &Progress, sweep: &Sweep) -> String {
    let what = describe(&sweep.parameters, &p.case.values);
    let index = p.case.index;
    match &p.result.outcome {
        Ok(report) => match &report.metrics {
            Some(m) => format!(
                "case {index} ({what}): ok, mean forward velocity {:.6} m/s, {:.2} s",
                m.mean_forward_velocity, p.result.wall
            ),
            None => format!("case {index} ({what}): ok, {:.2} s", p.result.wall),
        },
        Err(e) => format!("case {index} ({what}): FAILED: {e}"),
    }
}

/// Four significant digits, for a line a person reads (the CSV holds
/// every digit).
fn short_number(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

/// `snake-cli sweep`.
pub fn command(opts: &SweepOptions) -> Result<(), Failure> {
    let started = Instant::now();
    let sweep = Sweep::from_file(opts.sweep_path, opts.periods).map_err(|e| {
        if e.kind == snake_study::ErrorKind::Input
            && crate::common::file_kind(opts.sweep_path) == Some(crate::common::FileKind::Scenario)
        {
            let path = opts.sweep_path.display();
            Failure::input(format!(
                "{path}: this is a scenario file, not a sweep file (a sweep file has `base = \"scenario.toml\"` and `[[parameter]]` tables); run it with `snake-cli run {path}`"
            ))
        } else if e.kind == snake_study::ErrorKind::Input
            && crate::common::file_kind(opts.sweep_path)
                == Some(crate::common::FileKind::Optimization)
        {
            let path = opts.sweep_path.display();
            Failure::input(format!(
                "{path}: this is an optimisation file (it has `maximize` or `minimize`), not a sweep file; run it with `snake-cli optimize {path}`"
            ))
        } else {
            Failure::from(e)
        }
    })?;
    crate::common::print_warnings(&sweep.warnings());
    if opts.keep.is_some() {
        sweep.check_keep()?;
    }
    if opts.plot.is_some() {
        // Fail before hours of simulating, not after.
        if sweep.parameters.len() > 2
            || (sweep.parameters.len() == 2 && sweep.design != Design::Grid)
        {
            return Err(Failure::input(format!(
                "{}: --plot draws a line (one parameter) or a grid of two; this sweep has {} parameters, design \"{}\"",
                sweep.source,
                sweep.parameters.len(),
                sweep.design.name()
            )));
        }
        snake_plot::ensure_font()?;
    }
    let target = match opts.output {
        Some(p) => p.to_path_buf(),
        None => {
            let stem = opts
                .sweep_path
                .file_stem()
                .unwrap_or_else(|| "sweep".as_ref());
            PathBuf::from(stem).with_extension("csv")
        }
    };
    for (dir, option) in [(opts.keep, "--keep"), (opts.plot, "--plot")] {
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir).map_err(|e| {
                Failure::input(format!(
                    "{}: cannot create {option} directory: {e}",
                    dir.display()
                ))
            })?;
            crate::common::probe_writable(dir).map_err(|e| {
                // Some file systems (/proc) say "not found" for a new file
                // in a directory that exists; say what is meant.
                let reason = if e.kind() == std::io::ErrorKind::NotFound {
                    "the directory exists but does not accept new files (a read-only or virtual file system)".to_string()
                } else {
                    e.to_string()
                };
                Failure::input(format!(
                    "{}: cannot write files in the {option} directory: {reason}",
                    dir.display()
                ))
            })?;
        }
    }
    let (destination, out) = Destination::open(&target)?;

    let pool = match snake_study::thread_pool(opts.threads) {
        Ok(pool) => pool,
        Err(e) => {
            destination.discard();
            return Err(e.into());
        }
    };
    let threads = pool.current_num_threads();
    let total = sweep.cases.len();
    let over = match sweep.design {
        Design::Grid => sweep
            .parameters
            .iter()
            .map(|p| format!("{} ({} values)", p.key, p.values.len()))
            .collect::<Vec<_>>()
            .join(" × "),
        design => format!(
            "{} ({})",
            sweep
                .parameters
                .iter()
                .map(|p| p.key.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            design.name()
        ),
    };
    eprintln!(
        "snake-cli: sweep {} (base {}): {total} cases over {over} on {threads} thread{}",
        sweep.source,
        sweep.base_path.display(),
        if threads == 1 { "" } else { "s" }
    );
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} cases, ETA {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        Some(bar)
    } else {
        None
    };
    let progress = |p: &Progress| {
        let line = case_line(p, &sweep);
        match &bar {
            Some(bar) => {
                if p.result.outcome.is_err() {
                    bar.println(&line);
                }
                bar.inc(1);
            }
            None => eprintln!("snake-cli: [{}/{}] {line}", p.done, p.total),
        }
    };
    let results = snake_study::run_all(
        &pool,
        &sweep,
        opts.keep,
        crate::interrupt::flag(),
        &progress,
    );
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if crate::interrupt::requested() {
        destination.discard();
        return Err(Failure {
            code: crate::interrupt::EXIT_INTERRUPTED,
            message: "interrupted; no summary written".to_string(),
        });
    }
    let table = snake_study::summary(&sweep, &results);
    let written = table
        .write_csv(out)
        .map_err(|e| Failure::runtime(format!("{}: writing summary: {e}", target.display())));
    if let Err(f) = written {
        destination.discard();
        return Err(f);
    }
    destination.commit()?;
    let failed = results.iter().filter(|r| r.outcome.is_err()).count();
    let wall = started.elapsed().as_secs_f64();
    let cpu: f64 = results.iter().map(|r| r.wall).sum();
    let batched = results.iter().filter(|r| r.batched).count();
    eprintln!(
        "snake-cli: {total} cases ({} ok, {failed} failed) in {wall:.2} s wall time ({cpu:.2} s summed over cases) -> {}",
        total - failed,
        target.display()
    );
    eprintln!(
        "snake-cli: path: {batched} cases in batched lanes ({} f64 lanes per thread), {} on the scalar path (SNAKE_RS_BATCH=0: all)",
        snake_core::batch::lane_width(),
        total - batched
    );
    for best in table.best_all() {
        eprintln!(
            "snake-cli: best {}: {} {} at {} (case {})",
            best.metric,
            short_number(best.value),
            best.unit,
            best.at,
            table.rows[best.row][0]
        );
    }
    if let Some(dir) = opts.plot {
        let log_x: Vec<bool> = sweep.parameters.iter().map(|p| p.log).collect();
        let prefix = opts
            .sweep_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into());
        let metrics: Vec<String> = snake_plot::DEFAULT_SWEEP_METRICS
            .iter()
            .map(|s| s.to_string())
            .collect();
        let files = snake_plot::sweep_figures(
            &table,
            dir,
            &prefix,
            sweep.title.as_deref(),
            &metrics,
            &log_x,
            opts.plot_format,
        )?;
        for f in files {
            eprintln!("snake-cli: wrote {}", f.display());
        }
    }
    if failed > 0 {
        return Err(Failure::runtime(format!(
            "{failed} of {total} cases failed (see the status and message columns of {})",
            target.display()
        )));
    }
    Ok(())
}

/// Arguments of `snake-cli sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Sweep file (TOML): `base` scenario, `[set]`, `[[parameter]]` tables
    /// (any number; `design` = "grid", "zip", "latin_hypercube" or
    /// "random"), optional `[metrics] periods`.
    pub sweep: PathBuf,
    /// Summary CSV path; `-` for standard output. Default: the sweep file's
    /// name with the extension `.csv`, in the current directory.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write each case's full trajectory CSV into this directory.
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
    /// Also draw the sweep's figures (PNG and SVG) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Which figure files `--plot` writes.
    #[arg(long, value_enum, default_value_t = crate::plot::Formats::Both)]
    pub format: crate::plot::Formats,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Average the metrics over the last K whole gait periods (overrides the
    /// sweep file's `[metrics] periods`; default: the whole periods in the
    /// last third of the run).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    pub periods: Option<u32>,
}

/// `snake-cli sweep`.
pub fn main(args: &SweepArgs) -> Result<(), Failure> {
    command(&SweepOptions {
        sweep_path: &args.sweep,
        output: args.output.as_deref(),
        keep: args.keep.as_deref(),
        plot: args.plot.as_deref(),
        plot_format: args.format.into(),
        threads: args.threads.map(|n| n as usize),
        periods: args.periods,
    })
}
