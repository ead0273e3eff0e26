//! `snake-cli completions SHELL` and `snake-cli man`: shell completions
//! and man pages from the argument definitions, by clap's own generators
//! (clap_complete, clap_mangen), so they cannot drift from the commands.

use std::path::Path;

use crate::common::Failure;

/// Writes the completion script of `shell` for `cmd` to standard output.
pub fn completions(shell: clap_complete::Shell, cmd: &mut clap::Command) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    clap_complete::generate(shell, cmd, "snake-cli", &mut out);
    Ok(())
}

/// Writes the man page `snake-cli(1)` to standard output, or with `dir`
/// one page per command into it (`snake-cli.1`, `snake-cli-run.1`, …).
pub fn man(cmd: clap::Command, dir: Option<&Path>) -> Result<(), Failure> {
    match dir {
        None => {
            let mut out = std::io::stdout().lock();
            clap_mangen::Man::new(cmd)
                .render(&mut out)
                .map_err(|e| Failure::runtime(format!("writing the man page: {e}")))
        }
        Some(dir) => {
            if !dir.is_dir() {
                return Err(Failure::input(format!(
                    "{}: not a directory (create it first; `snake-cli man` without -o prints the page)",
                    dir.display()
                )));
            }
            clap_mangen::generate_to(cmd, dir).map_err(|e| {
                Failure::runtime(format!(
                    "{}: cannot write the man pages: {e}",
                    dir.display()
                ))
            })?;
            eprintln!("snake-cli: wrote the man pages into {}", dir.display());
            Ok(())
        }
    }
}
