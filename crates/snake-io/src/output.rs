//! Output files that appear only when complete.
//!
//! [`OutputFile::create`] opens a temporary file beside the target;
//! [`OutputFile::commit`] moves it into place in one atomic step, so that
//! the target is at every moment either what it was before or the whole
//! new output, never a partial file. Dropping an [`OutputFile`] without
//! committing it (an error, an interruption) removes the temporary file and
//! leaves the target untouched.
//!
//! Two kinds of target are not replaced but written in place: an existing
//! special file (a device such as `/dev/null`, a FIFO), which a rename
//! would replace with a regular file, and — through a symbolic link — the
//! file the link points to, which is replaced while the link stays.
//!
//! ```no_run
//! use std::io::Write;
//! use snake_io::output::OutputFile;
//!
//! let (output, mut file) = OutputFile::create("trajectory.csv".as_ref())?;
//! writeln!(file, "t,px")?;
//! drop(file);
//! output.commit()?; // trajectory.csv appears, complete
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::fs::{self, File};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Serial number of the temporary files of this process: with the
/// process id it makes every temporary name unique, so two threads (two
/// Python threads, two sweep cases) writing the same target never collide.
static TEMP_SERIAL: AtomicU64 = AtomicU64::new(0);

/// How many names are tried when a temporary name is taken (a leftover of
/// a killed process with a recycled pid).
const TEMP_ATTEMPTS: u32 = 64;

/// What [`OutputFile::commit`] has to report besides success.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Committed {
    /// A problem that did not stop the output from being put in place,
    /// in words for the user (e.g. the previous content could not be
    /// unlinked and is left under a temporary name). The library prints
    /// nothing itself: front ends show it.
    pub warning: Option<String>,
}

/// An output being written; see the [module docs](self).
#[derive(Debug)]
pub struct OutputFile {
    /// `None` once committed or for a target written in place.
    pending: Option<Pending>,
    target: PathBuf,
}

#[derive(Debug)]
struct Pending {
    temp: PathBuf,
}

/// Why an output could not be opened or put in place: the message names
/// the path and what failed.
#[derive(Debug)]
pub struct OutputError {
    message: String,
    source: io::Error,
}

impl OutputError {
    fn new(message: String, source: io::Error) -> OutputError {
        OutputError { message, source }
    }

    /// The kind of the underlying I/O error (`NotFound` for a missing
    /// directory, `PermissionDenied`, …).
    pub fn kind(&self) -> io::ErrorKind {
        self.source.kind()
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for OutputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

impl OutputFile {
    /// Opens the output for `target` and returns the file to write to
    /// (unbuffered: wrap it in a `BufWriter`). Fails at once, before any
    /// work is done, if `target` is a directory, names no file, or its
    /// directory is missing or not writable.
    pub fn create(target: &Path) -> Result<(OutputFile, File), OutputError> {
        if target.is_dir() {
            return Err(OutputError::new(
                format!("{}: output path is a directory", target.display()),
                io::Error::new(io::ErrorKind::IsADirectory, "is a directory"),
            ));
        }
        // An existing device or FIFO is written directly: renaming a file
        // over it would replace the special file itself.
        if let Ok(meta) = fs::metadata(target) {
            if !meta.is_file() {
                let file = File::options().write(true).open(target).map_err(|e| {
                    OutputError::new(format!("{}: cannot write output: {e}", target.display()), e)
                })?;
                let output = OutputFile {
                    pending: None,
                    target: target.to_path_buf(),
                };
                return Ok((output, file));
            }
        }
        // Through a symbolic link, the file it points to is replaced, not
        // the link.
        let resolved;
        let target = match fs::symlink_metadata(target) {
            Ok(m) if m.file_type().is_symlink() => {
                resolved = fs::canonicalize(target).map_err(|e| {
                    OutputError::new(format!("{}: cannot resolve link: {e}", target.display()), e)
                })?;
                resolved.as_path()
            }
            _ => target,
        };
        // `out/` names a directory, even one that does not exist yet.
        if target.as_os_str().as_encoded_bytes().ends_with(b"/") {
            return Err(OutputError::new(
                format!(
                    "{}: output path ends with `/`, so it names a directory, not a file",
                    target.display()
                ),
                io::Error::new(io::ErrorKind::IsADirectory, "names a directory"),
            ));
        }
        let name = target.file_name().ok_or_else(|| {
            OutputError::new(
                format!("{}: output path names no file", target.display()),
                io::Error::new(io::ErrorKind::InvalidInput, "names no file"),
            )
        })?;
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut attempt = 0;
        let (temp, file) = loop {
            let serial = TEMP_SERIAL.fetch_add(1, Ordering::Relaxed);
            let temp = dir.join(format!(
                ".{}.{}.{serial}.tmp",
                name.to_string_lossy(),
                std::process::id()
            ));
            match File::options().write(true).create_new(true).open(&temp) {
                Ok(file) => break (temp, file),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < TEMP_ATTEMPTS => {
                    attempt += 1;
                }
                Err(e) => return Err(create_error(target, &dir, e)),
            }
        };
        let output = OutputFile {
            pending: Some(Pending { temp }),
            target: target.to_path_buf(),
        };
        Ok((output, file))
    }

    /// The file that is replaced (for a symbolic link, the file it points
    /// to).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Whether the target is written in place (an existing special file)
    /// rather than replaced when committed.
    pub fn in_place(&self) -> bool {
        self.pending.is_none()
    }

    /// Puts the finished output in place. Close (or flush) the file first.
    /// A problem after the new output is in place (the old content could
    /// not be removed) is not an error: it comes back in
    /// [`Committed::warning`].
    pub fn commit(mut self) -> Result<Committed, OutputError> {
        let Some(Pending { temp }) = self.pending.take() else {
            return Ok(Committed::default());
        };
        replace_file(&temp, &self.target).map_err(|e| {
            let _ = fs::remove_file(&temp);
            OutputError::new(
                format!(
                    "{}: cannot move the finished output into place: {e}",
                    self.target.display()
                ),
                e,
            )
        })
    }

    /// Gives the output up: the temporary file is removed and the target
    /// left as it was (the same as dropping it).
    pub fn discard(self) {}
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Some(Pending { temp }) = self.pending.take() {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Why the output file for `target` could not be created in `dir`, in
/// words that say what is wrong with the path: a missing directory (and
/// which), a file where a directory should be, no permission, a read-only
/// file system, or a directory that takes no new files (special file
/// systems such as /proc answer "No such file or directory" for a
/// directory that plainly exists).
fn create_error(target: &Path, dir: &Path, e: io::Error) -> OutputError {
    let what = format!("{}: cannot create the output file", target.display());
    let message = match e.kind() {
        io::ErrorKind::NotFound | io::ErrorKind::NotADirectory => {
            // The nearest part of the path that exists says which case
            // this is; `missing` is the part below it.
            let mut existing = dir;
            let mut missing = None;
            let found = loop {
                let probe = if existing.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    existing
                };
                match fs::metadata(probe) {
                    Ok(m) => break Some(m),
                    Err(_) => {
                        missing = Some(existing);
                        match existing.parent() {
                            Some(p) => existing = p,
                            None => break None,
                        }
                    }
                }
            };
            match (found, missing) {
                (Some(m), _) if !m.is_dir() => {
                    format!("{what}: {} is a file, not a directory", existing.display())
                }
                (Some(_), None) => format!(
                    "{what}: the directory {} exists but does not accept new files (a special file system such as /proc or /sys); choose a directory on a disk",
                    dir.display()
                ),
                (_, Some(m)) if m == dir => {
                    format!("{what}: the directory {} does not exist", dir.display())
                }
                (_, Some(m)) => format!(
                    "{what}: the directory {} does not exist ({} is missing)",
                    dir.display(),
                    m.display()
                ),
                (None, None) => format!("{what} in the directory {}: {e}", dir.display()),
            }
        }
        io::ErrorKind::PermissionDenied => format!(
            "{what}: permission denied: the directory {} is not writable by this user",
            dir.display()
        ),
        io::ErrorKind::ReadOnlyFilesystem => format!(
            "{what}: the directory {} is on a read-only file system",
            dir.display()
        ),
        _ => format!("{what} in the directory {}: {e}", dir.display()),
    };
    OutputError::new(message, e)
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
fn replace_file(temp: &Path, target: &Path) -> io::Result<Committed> {
    #[cfg(target_os = "linux")]
    if fs::symlink_metadata(target).is_ok_and(|m| m.is_file()) && exchange(temp, target).is_ok() {
        // `temp` now names the old content. The new output is in place
        // whatever happens next, so a failure here is only a warning.
        let warning = fs::remove_file(temp).err().map(|e| {
            format!(
                "the previous {} is left at {}: {e}",
                target.display(),
                temp.display()
            )
        });
        return Ok(Committed { warning });
    }
    fs::rename(temp, target).map(|()| Committed::default())
}

/// `renameat2(temp, target, RENAME_EXCHANGE)`, through rustix's safe
/// wrapper (both paths relative to the working directory, as `std::fs`
/// takes them).
#[cfg(target_os = "linux")]
fn exchange(temp: &Path, target: &Path) -> io::Result<()> {
    use rustix::fs::{renameat_with, RenameFlags, CWD};
    renameat_with(CWD, temp, CWD, target, RenameFlags::EXCHANGE).map_err(io::Error::from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("snake-io-output-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn nothing_appears_until_commit_and_drop_discards() {
        let dir = scratch("commit");
        let target = dir.join("out.csv");
        let (output, mut file) = OutputFile::create(&target).unwrap();
        file.write_all(b"new\n").unwrap();
        assert!(!target.exists(), "visible before commit");
        drop(file);
        output.commit().unwrap();
        assert_eq!(fs::read_to_string(&target).unwrap(), "new\n");
        // An uncommitted replacement leaves the old content and no file.
        let (output, mut file) = OutputFile::create(&target).unwrap();
        file.write_all(b"partial").unwrap();
        drop(output);
        assert_eq!(fs::read_to_string(&target).unwrap(), "new\n");
        assert_eq!(names(&dir), ["out.csv"]);
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn replacing_keeps_other_links_to_the_old_file() {
        let dir = scratch("replace");
        let target = dir.join("out.csv");
        fs::write(&target, "old\n").unwrap();
        fs::hard_link(&target, dir.join("keep")).unwrap();
        let (output, mut file) = OutputFile::create(&target).unwrap();
        file.write_all(b"new\n").unwrap();
        drop(file);
        output.commit().unwrap();
        assert_eq!(fs::read_to_string(&target).unwrap(), "new\n");
        assert_eq!(fs::read_to_string(dir.join("keep")).unwrap(), "old\n");
        assert_eq!(names(&dir), ["keep", "out.csv"]);
        let _ = fs::remove_dir_all(dir);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn special_files_are_written_in_place_and_links_through() {
        let dir = scratch("special");
        // A copy of /dev/null's kind of file: a FIFO with a reader.
        let fifo = dir.join("pipe");
        rustix::fs::mkfifoat(
            rustix::fs::CWD,
            &fifo,
            rustix::fs::Mode::RUSR | rustix::fs::Mode::WUSR,
        )
        .unwrap();
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || fs::read(fifo).unwrap())
        };
        let (output, mut file) = OutputFile::create(&fifo).unwrap();
        assert!(output.in_place());
        file.write_all(b"through\n").unwrap();
        drop(file);
        output.commit().unwrap();
        assert_eq!(reader.join().unwrap(), b"through\n");
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        // A symbolic link: the file it names is replaced, the link stays.
        let real = dir.join("real.csv");
        let link = dir.join("link.csv");
        fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let (output, mut file) = OutputFile::create(&link).unwrap();
        assert_eq!(output.target(), fs::canonicalize(&real).unwrap());
        file.write_all(b"new").unwrap();
        drop(file);
        output.commit().unwrap();
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read_to_string(&real).unwrap(), "new");
        let _ = fs::remove_dir_all(dir);
    }

    /// Many threads writing the same target at once each get their own
    /// temporary file (the names used to be `.{name}.{pid}.tmp`, so the
    /// second writer failed), and the target ends up as one whole output.
    #[test]
    fn concurrent_writers_of_one_target_do_not_collide() {
        let dir = scratch("threads");
        let target = dir.join("out.csv");
        let writers: Vec<_> = (0..8)
            .map(|i| {
                let target = target.clone();
                std::thread::spawn(move || {
                    let (output, mut file) = OutputFile::create(&target).unwrap();
                    let line = format!("writer {i}\n").repeat(1000);
                    file.write_all(line.as_bytes()).unwrap();
                    drop(file);
                    output.commit().unwrap()
                })
            })
            .collect();
        for w in writers {
            assert_eq!(w.join().unwrap(), Committed::default());
        }
        let text = fs::read_to_string(&target).unwrap();
        let first = text.lines().next().unwrap().to_string();
        assert!(text.lines().all(|l| l == first) && text.lines().count() == 1000);
        assert_eq!(names(&dir), ["out.csv"]);
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn bad_targets_fail_at_create_and_name_the_path() {
        let dir = scratch("bad");
        let e = OutputFile::create(&dir).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let missing = dir.join("no/such/out.csv");
        let e = OutputFile::create(&missing).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
        assert!(e.to_string().contains("no/such/out.csv"), "{e}");
        assert!(names(&dir).is_empty());
        let _ = fs::remove_dir_all(dir);
    }

    /// Each odd target gets a message that says what is wrong with it, and
    /// leaves nothing behind.
    #[test]
    fn odd_targets_get_a_message_that_fits() {
        let dir = scratch("odd");
        let message = |target: &Path| OutputFile::create(target).unwrap_err().to_string();
        let file = dir.join("plain.txt");
        fs::write(&file, "x").unwrap();
        let m = message(&file.join("out.csv"));
        assert!(m.contains("plain.txt is a file, not a directory"), "{m}");
        let m = message(&file.join("deeper/out.csv"));
        assert!(m.contains("plain.txt is a file, not a directory"), "{m}");
        let m = message(&dir.join("no/such/out.csv"));
        assert!(
            m.contains("directory")
                && m.contains("no/such does not exist")
                && m.contains("/no is missing"),
            "{m}"
        );
        let m = message(&dir.join("none/out.csv"));
        assert!(m.ends_with("none does not exist"), "{m}");
        let m = message(&dir.join("new/"));
        assert!(m.contains("names a directory"), "{m}");
        assert!(!dir.join("new").exists());
        assert_eq!(names(&dir), ["plain.txt"]);
        let _ = fs::remove_dir_all(dir);
    }

    /// /proc exists but takes no new files: it must not be called missing.
    #[cfg(target_os = "linux")]
    #[test]
    fn special_file_systems_are_not_called_missing() {
        if !Path::new("/proc/self").exists() {
            return;
        }
        let e = OutputFile::create(Path::new("/proc/x.csv")).unwrap_err();
        let m = e.to_string();
        assert!(
            m.starts_with("/proc/x.csv: cannot create the output file"),
            "{m}"
        );
        assert!(
            m.contains("/proc exists but does not accept new files"),
            "{m}"
        );
        assert!(!m.contains("does not exist"), "{m}");
        // /sys refuses with a permission error, even to root.
        if let Err(e) = OutputFile::create(Path::new("/sys/x.csv")) {
            let m = e.to_string();
            assert!(!m.contains("does not exist"), "{m}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_read_only_directory_is_named() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("readonly");
        let locked = dir.join("locked");
        fs::create_dir(&locked).unwrap();
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o555)).unwrap();
        // Root writes anyway: nothing to check then.
        let writable = File::create(locked.join("probe")).is_ok();
        if !writable {
            let m = OutputFile::create(&locked.join("out.csv"))
                .unwrap_err()
                .to_string();
            assert!(m.contains("permission denied"), "{m}");
            assert!(m.contains("locked is not writable"), "{m}");
            assert!(fs::read_dir(&locked).unwrap().next().is_none());
        }
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).unwrap();
        let _ = fs::remove_dir_all(dir);
    }
}
