//! Pieces shared by the subcommands: failures and their exit codes,
//! scenario loading with `--set` overrides, and output files written to a
//! temporary file that is renamed into place only when complete.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use snake_core::record::CsvWriter;
use snake_core::{Observation, SampleSink, Scenario};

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

/// Loads the scenario file and applies the `--set` overrides in order.
pub fn load_scenario(path: &Path, overrides: &[String]) -> Result<Scenario, Failure> {
    // All overrides are applied, then validated together: their order
    // does not matter.
    Scenario::from_file(path)
        .and_then(|s| s.with_overrides_str(overrides, "--set"))
        .map_err(Failure::input)
}

/// Where an output goes: a temporary file beside the target, renamed into
/// place on success and removed on failure, or standard output.
pub enum Destination {
    File {
        temp: PathBuf,
        target: PathBuf,
    },
    /// Standard output, or an existing special file (a device such as
    /// /dev/null, a FIFO) written in place: it must never be replaced.
    Stdout,
}

impl Destination {
    /// Creates the temporary file now, so that a bad output path fails
    /// before any simulating.
    pub fn open(target: &Path) -> Result<(Destination, Box<dyn Write + Send>), Failure> {
        if target == Path::new("-") {
            return Ok((Destination::Stdout, Box::new(BufWriter::new(io::stdout()))));
        }
        if target.is_dir() {
            return Err(Failure::input(format!(
                "{}: output path is a directory",
                target.display()
            )));
        }
        // An existing device or FIFO (say /dev/null) is written directly:
        // renaming a file over it would replace the special file itself.
        if let Ok(meta) = fs::metadata(target) {
            if !meta.is_file() {
                let file = File::options().write(true).open(target).map_err(|e| {
                    Failure::input(format!("{}: cannot write output: {e}", target.display()))
                })?;
                return Ok((Destination::Stdout, Box::new(BufWriter::new(file))));
            }
        }
        // Through a symbolic link, the file it points to is replaced, not
        // the link.
        let resolved;
        let target = match fs::symlink_metadata(target) {
            Ok(m) if m.file_type().is_symlink() => {
                resolved = fs::canonicalize(target).map_err(|e| {
                    Failure::input(format!("{}: cannot resolve link: {e}", target.display()))
                })?;
                resolved.as_path()
            }
            _ => target,
        };
        let name = target.file_name().ok_or_else(|| {
            Failure::input(format!("{}: output path names no file", target.display()))
        })?;
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let temp = dir.join(format!(
            ".{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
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

    pub fn commit(&self) -> Result<(), Failure> {
        if let Destination::File { temp, target } = self {
            replace_file(temp, target).map_err(|e| {
                let _ = fs::remove_file(temp);
                Failure::runtime(format!(
                    "{}: cannot move the finished output into place: {e}",
                    target.display()
                ))
            })?;
        }
        Ok(())
    }

    pub fn discard(&self) {
        if let Destination::File { temp, .. } = self {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Moves the finished file `temp` to `target`, atomically: `target` is
/// at every moment either its old content or the complete new one.
///
/// On Linux an existing `target` is swapped with `temp` in one
/// `renameat2(RENAME_EXCHANGE)` and the old content, now under the
/// temporary name, is unlinked. A plain `rename` over an existing file
/// would do the same, but ext4 (`auto_da_alloc`, the default) then starts
/// writing the new file out to disk inside the `rename` call: 5–9 ms for
/// the paper's 4.6 MB CSV, more than the whole simulation costs. We do not
/// promise that the output survives a power cut (nothing is `fsync`ed,
/// with either call); we do promise that no reader ever sees a partial
/// file. Where the exchange is not supported (other file systems or
/// kernels) or `target` does not exist, this is a plain `rename`.
fn replace_file(temp: &Path, target: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    if fs::symlink_metadata(target).is_ok_and(|m| m.is_file()) && exchange(temp, target).is_ok() {
        // `temp` now names the old content. The new output is in place
        // whatever happens next, so a failure here is only a warning.
        if let Err(e) = fs::remove_file(temp) {
            eprintln!(
                "snake-cli: warning: the previous {} is left at {}: {e}",
                target.display(),
                temp.display()
            );
        }
        return Ok(());
    }
    fs::rename(temp, target)
}

/// `renameat2(temp, target, RENAME_EXCHANGE)`.
#[cfg(target_os = "linux")]
fn exchange(temp: &Path, target: &Path) -> io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "path contains NUL"))
    };
    let (from, to) = (c(temp)?, c(target)?);
    // SAFETY: both are valid NUL-terminated strings that outlive the call;
    // the syscall reads them and keeps no reference.
    let rc = unsafe {
        libc::syscall(
            libc::SYS_renameat2,
            libc::AT_FDCWD,
            from.as_ptr(),
            libc::AT_FDCWD,
            to.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Streams samples to the CSV writer.
pub struct CsvSink<W: Write> {
    pub writer: CsvWriter<W>,
}

impl<W: Write> SampleSink for CsvSink<W> {
    type Error = io::Error;
    fn sample(&mut self, observation: &Observation) -> Result<(), io::Error> {
        self.writer.write(observation)
    }
}

/// Shortest text that reads back to the same f64 (as in the trajectory
/// CSV); `NaN`, `inf` and `-inf` for non-finite values.
pub fn format_number(v: f64) -> String {
    if v.is_finite() {
        zmij::Buffer::new().format_finite(v).to_string()
    } else if v.is_nan() {
        "NaN".to_string()
    } else if v > 0.0 {
        "inf".to_string()
    } else {
        "-inf".to_string()
    }
}
