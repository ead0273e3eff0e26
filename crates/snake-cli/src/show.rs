//! `snake-cli show`: the resolved scenario, every key with its value and
//! where the value came from (the default, the file, or `--set`).

use std::path::Path;

use snake_scenario::{parse_override, read_text_bounded, KEYS, MAX_INPUT_BYTES};

use crate::common::{load_scenario, Failure};

/// Where a key's value came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Origin {
    Default,
    File,
    Set,
}

/// `snake-cli show SCENARIO [--set …]`: prints one line per key,
/// `section.key = value  # origin`, grouped by section as TOML (the output
/// is itself a scenario file equal to the resolved scenario).
pub fn command(path: &Path, overrides: &[String]) -> Result<(), Failure> {
    let scenario = load_scenario(path, overrides)?;
    let text = read_text_bounded(path, MAX_INPUT_BYTES).map_err(|e| {
        Failure::input(format!(
            "{}: cannot read scenario file: {e}",
            path.display()
        ))
    })?;
    // load_scenario has parsed it already: it is valid TOML.
    let file: toml::Table = toml::from_str(&text).unwrap_or_default();
    let mut set_keys = Vec::new();
    for a in overrides {
        let (key, _) = parse_override(a, "--set").map_err(Failure::input)?;
        set_keys.push(key);
    }
    let resolved = toml::Table::try_from(scenario)
        .map_err(|e| Failure::runtime(format!("cannot show the scenario: {e}")))?;
    let origin = |section: &str, field: &str| {
        let key = format!("{section}.{field}");
        if set_keys.contains(&key) {
            Origin::Set
        } else if file
            .get(section)
            .and_then(|s| s.as_table())
            .is_some_and(|s| s.contains_key(field))
        {
            Origin::File
        } else {
            Origin::Default
        }
    };
    let file_name = path.display().to_string();
    let describe = |o: Origin| match o {
        Origin::Default => "default".to_string(),
        Origin::File => format!("file {file_name}"),
        Origin::Set => "--set".to_string(),
    };
    let mut out = format!(
        "# {file_name}{}: the resolved scenario; each key's value and where it came from\n",
        if overrides.is_empty() {
            String::new()
        } else {
            format!(
                " with {}",
                overrides
                    .iter()
                    .map(|o| format!("--set {o}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            )
        }
    );
    // Sections in the order of KEYS, then any others the scenario has.
    let mut sections: Vec<String> = Vec::new();
    for k in KEYS {
        if let Some((s, _)) = k.split_once('.') {
            if !sections.iter().any(|x| x == s) {
                sections.push(s.to_string());
            }
        }
    }
    for s in resolved.keys() {
        if !sections.contains(s) {
            sections.push(s.clone());
        }
    }
    for section in &sections {
        let fields = resolved.get(section).and_then(|v| v.as_table());
        let mut lines: Vec<(String, String)> = Vec::new();
        // The fields in the order of KEYS (optional keys left unset do
        // not serialise: listed as unset), then any others.
        let mut names: Vec<&str> = KEYS
            .iter()
            .filter_map(|k| k.split_once('.'))
            .filter(|(s, _)| s == section)
            .map(|(_, f)| f)
            .collect();
        if let Some(fields) = fields {
            for f in fields.keys() {
                if !names.contains(&f.as_str()) {
                    names.push(f);
                }
            }
        }
        for field in names {
            let from = describe(origin(section, field));
            match fields.and_then(|f| f.get(field)) {
                Some(value) => lines.push((format!("{field} = {value}"), from)),
                None => lines.push((format!("# {field} unset"), from)),
            }
        }
        if lines.is_empty() {
            continue;
        }
        out.push_str(&format!("\n[{section}]\n"));
        let width = lines
            .iter()
            .map(|(l, _)| l.chars().count())
            .max()
            .unwrap_or(0);
        for (line, from) in lines {
            let pad = width - line.chars().count();
            out.push_str(&format!("{line}{}  # {from}\n", " ".repeat(pad)));
        }
    }
    // Lists of tables (`[[obstacle]]`, `[[wall]]`), as TOML.
    for (section, value) in resolved.iter() {
        if value.is_array() {
            let mut list = toml::Table::new();
            list.insert(section.clone(), value.clone());
            if let Ok(text) = toml::to_string(&list) {
                out.push('\n');
                out.push_str(&text);
            }
        }
    }
    print!("{out}");
    Ok(())
}
