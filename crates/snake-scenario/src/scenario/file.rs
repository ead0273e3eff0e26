//! Reading scenario files: bounded, UTF-8, with the path in every error.

use super::*;

/// Largest scenario (or sweep) file read, in bytes (8 MiB; a scenario
/// with every key and comments is about 2 kB). A path to something else
/// (a device such as /dev/zero, a data file) then fails at once instead
/// of filling memory.
pub const MAX_INPUT_BYTES: u64 = 8 << 20;

/// The contents of `path`, at most `limit` bytes: an error naming the
/// limit if the file is longer (or endless, like /dev/zero), without
/// reading more than one byte past it.
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "longer than {limit} bytes ({} MiB), the most read",
                limit >> 20
            ),
        ));
    }
    Ok(bytes)
}

/// [`read_bounded`] for UTF-8 text, with the byte offset of the first
/// invalid byte in the error.
pub fn read_text_bounded(path: &Path, limit: u64) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, limit)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let name = path.display().to_string();
        let text = read_text_bounded(path, MAX_INPUT_BYTES).map_err(|e| ScenarioError::Read {
            source_name: name.clone(),
            reason: e.to_string(),
        })?;
        Scenario::from_toml_str(&text, &name)
    }
}
