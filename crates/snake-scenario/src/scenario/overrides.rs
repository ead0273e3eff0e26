//! `section.key=value` overrides, and the error text: what went wrong,
//! where, and the nearest valid key or name.

use super::*;

/// What is wrong with a scenario. Every variant names where the input came
/// from (a file path, `--set`, …).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{source_name}: cannot read scenario file: {reason}")]
    Read {
        /// File path.
        source_name: String,
        /// The operating system's reason.
        reason: String,
    },
    /// TOML syntax error, wrong type or unknown key in a file.
    #[error("{source_name}: {message}")]
    Parse {
        /// File path.
        source_name: String,
        /// The parser's message, with line, column and the offending text.
        message: String,
    },
    /// A key that no section has.
    #[error("{source_name}: unknown key `{key}`{}", suggestion_text(suggestions))]
    UnknownKey {
        /// Where it came from.
        source_name: String,
        /// The key as given.
        key: String,
        /// The nearest valid keys, if any is close.
        suggestions: Vec<String>,
    },
    /// An override not of the form `section.key=value`.
    #[error("{source_name}: malformed override `{text}`: expected section.key=value, e.g. friction.cn=5")]
    MalformedOverride {
        /// Where it came from.
        source_name: String,
        /// The text given.
        text: String,
    },
    /// A value of the wrong type or out of range.
    #[error("{source_name}: {key} = {value}: {reason}")]
    Invalid {
        /// Where it came from.
        source_name: String,
        /// `section.key`.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: String,
    },
}

pub(super) fn suggestion_text(suggestions: &[String]) -> String {
    if suggestions.is_empty() {
        format!("; valid keys: {}", KEYS.join(", "))
    } else {
        let keys: Vec<&str> = suggestions.iter().map(String::as_str).collect();
        format!(" (did you mean {}?)", or_list(&keys))
    }
}

impl Scenario {
    /// A copy with `key` (`section.key`) set to `value`, validated.
    pub fn with_override(
        &self,
        key: &str,
        value: toml::Value,
        source_name: &str,
    ) -> Result<Scenario, ScenarioError> {
        let scenario = self.set_unvalidated(key, value, source_name)?;
        scenario.validate(source_name)?;
        Ok(scenario)
    }

    /// `key` set to `value`, type-checked but not range-checked.
    fn set_unvalidated(
        &self,
        key: &str,
        value: toml::Value,
        source_name: &str,
    ) -> Result<Scenario, ScenarioError> {
        self.set_or_reset_unvalidated(key, Some(value), source_name)
    }

    /// `key` set to `value` (`None`: reset to its default), type-checked
    /// but not range-checked.
    fn set_or_reset_unvalidated(
        &self,
        key: &str,
        value: Option<toml::Value>,
        source_name: &str,
    ) -> Result<Scenario, ScenarioError> {
        let mut table = toml::Table::try_from(self).expect("a scenario always serialises");
        let shown = value
            .as_ref()
            .map_or_else(|| "None".to_string(), value_text);
        let invalid = |reason: String| ScenarioError::Invalid {
            source_name: source_name.to_string(),
            key: key.to_string(),
            value: shown.clone(),
            reason,
        };
        if let Some(steps) = world::nested_key(key) {
            // A world key inside a list or a sub-table (`terrain.patch.0.mu_n`).
            world::set_nested(&mut table, &steps, value).map_err(invalid)?;
            return toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let mut reason = plain_words(e.message().trim());
                    if let Some(allowed) = allowed_values(key) {
                        reason.push_str(&format!("; `{key}` takes {allowed}"));
                    }
                    invalid(reason)
                });
        }
        let (section, field) = split_key(key).ok_or_else(|| unknown_key(source_name, key))?;
        let section_table = table
            .get_mut(section)
            .and_then(|v| v.as_table_mut())
            .expect("every section serialises as a table");
        let shown = value
            .as_ref()
            .map_or_else(|| "None".to_string(), value_text);
        match value {
            Some(v) => section_table.insert(field.to_string(), v),
            None => section_table.remove(field),
        };
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Invalid {
                source_name: source_name.to_string(),
                key: key.to_string(),
                value: shown,
                reason: {
                    let mut reason = plain_words(e.message().trim());
                    if let Some(near) = variant_suggestion(e.message()) {
                        reason.push_str(&format!(" (did you mean `{near}`?)"));
                    }
                    if let Some(allowed) = allowed_values(key) {
                        reason.push_str(&format!("; `{key}` takes {allowed}"));
                    }
                    reason
                },
            })
    }

    /// A copy with every `section.key=value` assignment applied in order,
    /// then validated once, so that the order of related overrides (say a
    /// longer duration and a coarser output interval) does not matter. An
    /// error names the assignment it comes from (`--set …`, from
    /// `source_prefix`) or, for a range error, the key.
    pub fn with_overrides_str<S: AsRef<str>>(
        &self,
        assignments: &[S],
        source_prefix: &str,
    ) -> Result<Scenario, ScenarioError> {
        let mut scenario = self.clone();
        for a in assignments {
            let a = a.as_ref();
            let source = format!("{source_prefix} {a}");
            let (key, value) = parse_override(a, &source)?;
            scenario = scenario.set_unvalidated(&key, value, &source)?;
        }
        if assignments.is_empty() {
            return Ok(scenario);
        }
        let joined: Vec<&str> = assignments.iter().map(|a| a.as_ref()).collect();
        scenario.validate(&format!("{source_prefix} {}", joined.join(" ")))?;
        Ok(scenario)
    }

    /// A copy with every `(section.key, value)` applied in order, then
    /// validated once (as [`Scenario::with_overrides_str`], for values
    /// already typed, e.g. from Python). `None` resets the key to its
    /// default (an optional key such as `solver.max_step` becomes unset).
    /// An integer key takes an integral float (`10.0`). Errors name
    /// `source_name` and the key.
    pub fn with_values<K: AsRef<str>>(
        &self,
        assignments: &[(K, Option<toml::Value>)],
        source_name: &str,
    ) -> Result<Scenario, ScenarioError> {
        let mut scenario = self.clone();
        for (key, value) in assignments {
            scenario =
                scenario.set_or_reset_unvalidated(key.as_ref(), value.clone(), source_name)?;
        }
        scenario.validate(source_name)?;
        Ok(scenario)
    }

    /// A copy with one `section.key=value` override applied. The value is
    /// read as a TOML value (`5`, `1e-10`, `"joints"`); text that is not a
    /// TOML value is taken as a string, so `gait.applied_to=joints` works.
    pub fn with_override_str(
        &self,
        assignment: &str,
        source_name: &str,
    ) -> Result<Scenario, ScenarioError> {
        let (key, value) = parse_override(assignment, source_name)?;
        self.with_override(&key, value, source_name)
    }
}

/// Splits `section.key=value` into the key and a TOML value.
pub fn parse_override(
    text: &str,
    source_name: &str,
) -> Result<(String, toml::Value), ScenarioError> {
    let malformed = || ScenarioError::MalformedOverride {
        source_name: source_name.to_string(),
        text: text.to_string(),
    };
    let (key, raw) = text.split_once('=').ok_or_else(malformed)?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || raw.is_empty() {
        return Err(malformed());
    }
    if split_key(key).is_none() && world::nested_key(key).is_none() {
        return Err(unknown_key(source_name, key));
    }
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) if t.len() == 1 => t.remove("v").expect("one key"),
        _ => toml::Value::String(raw.to_string()),
    };
    Ok((key.to_string(), value))
}

/// `section.key` → (section, key) if it names a known key.
pub(super) fn split_key(key: &str) -> Option<(&str, &str)> {
    if KEYS.contains(&key) {
        key.split_once('.')
    } else {
        None
    }
}

pub(super) fn unknown_key(source_name: &str, key: &str) -> ScenarioError {
    ScenarioError::UnknownKey {
        source_name: source_name.to_string(),
        key: key.to_string(),
        suggestions: nearest_keys(key).into_iter().map(str::to_string).collect(),
    }
}

/// The valid keys nearest to `key` by edit distance (all those tied for
/// nearest), if they are close: within a third of the key's length, with
/// the right field in the wrong section counting as one edit.
pub fn nearest_keys(key: &str) -> Vec<&'static str> {
    let field = key.rsplit('.').next().unwrap_or(key);
    let distance = |candidate: &str| {
        let d = edit_distance(key, candidate);
        if candidate.rsplit('.').next() == Some(field) {
            d.min(1)
        } else {
            d
        }
    };
    let limit = key.chars().count().div_ceil(3).max(2);
    let best = KEYS.iter().map(|c| distance(c)).min().unwrap_or(usize::MAX);
    if best > limit {
        return Vec::new();
    }
    KEYS.iter()
        .copied()
        .filter(|c| distance(c) == best)
        .collect()
}

/// The first of [`nearest_keys`], if any.
pub fn nearest_key(key: &str) -> Option<&'static str> {
    nearest_keys(key).first().copied()
}

/// "`a`" or "`a` or `b`" for a suggestion list.
pub(super) fn or_list(keys: &[&str]) -> String {
    keys.iter()
        .map(|k| format!("`{k}`"))
        .collect::<Vec<_>>()
        .join(" or ")
}

/// Levenshtein distance over characters.
pub(super) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev_diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cost = usize::from(ca != cb);
            let next = (row[j] + 1).min(row[j + 1] + 1).min(prev_diag + cost);
            prev_diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// The text of a TOML (or serde) error on `text` in plain words: the
/// deserializer's wording through [`plain_words`]; a duplicate key named
/// with the line that set it first; a single-bracket `[name]` where
/// `array_tables` lists `name` (an array of tables, such as a sweep's
/// `[[parameter]]`) and a double-bracket `[[name]]` where `tables` lists
/// it (a single table, such as `[robot]`), each with the spelling to use.
/// The line, column and excerpt stay.
pub fn plain_toml_error(
    text: &str,
    e: &toml::de::Error,
    tables: &[&str],
    array_tables: &[&str],
) -> String {
    let raw = e.message().trim();
    let full = e.to_string();
    let full = full.trim_end();
    let at = e.span().map(|span| span.start.min(text.len()));
    let line = at.map(|a| {
        let start = text[..a].rfind('\n').map_or(0, |i| i + 1);
        text[start..].lines().next().unwrap_or("").trim()
    });
    let header = line.and_then(|l| {
        let double = l.strip_prefix("[[").and_then(|l| l.split_once("]]"));
        match double {
            Some((name, _)) => Some((name.trim(), true)),
            None => l
                .strip_prefix('[')
                .and_then(|l| l.split_once(']'))
                .map(|(name, _)| (name.trim(), false)),
        }
    });
    let plain = if raw == "duplicate key" {
        let span = e.span().unwrap_or(0..0);
        let key = text
            .get(span.clone())
            .unwrap_or("")
            .trim()
            .trim_matches('"');
        let header_key = matches!(header, Some((name, _)) if name == key);
        let section = if header_key {
            String::new()
        } else {
            enclosing_section(text, span.start)
        };
        let full_key = if section.is_empty() {
            key.to_string()
        } else {
            format!("{section}.{key}")
        };
        let first = if header_key {
            text.lines()
                .position(|l| {
                    let t = l.trim();
                    t == format!("[{key}]") || t == format!("[[{key}]]")
                })
                .map(|i| i + 1)
        } else if section.is_empty() {
            text.lines()
                .position(|l| l.split_once('=').is_some_and(|(k, _)| k.trim() == key))
                .map(|i| i + 1)
        } else {
            key_line(text, &full_key)
        };
        let what = if header_key { "section" } else { "key" };
        match first {
            Some(n) => format!(
                "duplicate {what} `{full_key}`: it is already given on line {n}; give each {what} once"
            ),
            None => format!("duplicate {what} `{full_key}`: give each {what} once"),
        }
    } else {
        match header {
            Some((name, false)) if array_tables.contains(&name) => format!(
                "use [[{name}]] (an array of tables), not [{name}]: each [[{name}]] table adds one entry"
            ),
            Some((name, true)) if tables.contains(&name) => format!(
                "use [{name}] (a table), not [[{name}]]: [[…]] makes a list of tables, and there is one [{name}]"
            ),
            _ => plain_words(raw),
        }
    };
    if raw.is_empty() {
        return plain;
    }
    full.replace(raw, &plain)
}

/// Whether `e` is about the file's structure or a repeated key rather than
/// one key's value (so a hint about the key's allowed values is beside
/// the point).
fn structural(text: &str, e: &toml::de::Error) -> bool {
    let plain = plain_toml_error(text, e, &SECTIONS, &[]);
    plain.contains("duplicate ") || plain.contains("(a table), not [[")
}

/// A TOML parse error with the file name; for an unknown key, the nearest
/// valid key is suggested.
pub(super) fn parse_error(source_name: &str, text: &str, e: &toml::de::Error) -> ScenarioError {
    let mut message = plain_toml_error(text, e, &SECTIONS, &[]);
    if structural(text, e) {
        return ScenarioError::Parse {
            source_name: source_name.to_string(),
            message,
        };
    }
    let at = e.span().map(|span| span.start.min(text.len()));
    let section = at.map(|a| enclosing_section(text, a)).unwrap_or_default();
    if let Some(rest) = e.message().strip_prefix("unknown field `") {
        if let Some(field) = rest.split('`').next() {
            let near = if section.is_empty() {
                // A misspelt section, or a key outside any section.
                let sections = nearest_in(field, &SECTIONS);
                if sections.is_empty() {
                    nearest_keys(field)
                } else {
                    sections
                }
            } else {
                nearest_keys(&format!("{section}.{field}"))
            };
            if !near.is_empty() {
                message.push_str(&format!("\n(did you mean {}?)", or_list(&near)));
            }
        }
    } else if let Some(a) = at {
        if let Some(near) = variant_suggestion(e.message()) {
            message.push_str(&format!("\n(did you mean `{near}`?)"));
        }
        // A wrong type or value: name the key path and what it accepts.
        let line_start = text[..a].rfind('\n').map_or(0, |i| i + 1);
        let line = text[line_start..].lines().next().unwrap_or("");
        if let Some((field, _)) = line.split_once('=') {
            let key = format!("{section}.{}", field.trim());
            // "must be an integer, not 10.5" → "robot.links must be …".
            let plain = plain_words(e.message().trim());
            if plain.starts_with("must be ") && KEYS.contains(&key.as_str()) {
                message = message.replacen(&format!("\n{plain}"), &format!("\n{key} {plain}"), 1);
            }
            if let Some(allowed) = allowed_values(&key) {
                message.push_str(&format!("\n(`{key}` takes {allowed})"));
            }
        }
    }
    ScenarioError::Parse {
        source_name: source_name.to_string(),
        message,
    }
}

/// For serde's "unknown variant `x`, expected one of `a`, `b`" (or
/// "expected `a` or `b`"), the expected name nearest to `x`, if it is close
/// (within a third of its length, at least 2 edits).
pub(super) fn variant_suggestion(message: &str) -> Option<String> {
    let rest = message.split("unknown variant `").nth(1)?;
    let (given, expected) = rest.split_once('`')?;
    let names: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let (best, distance) = names
        .iter()
        .map(|n| (*n, edit_distance(given, n)))
        .min_by_key(|&(_, d)| d)?;
    let limit = given.chars().count().div_ceil(3).max(2);
    // A prefix ("eel" for "eel_like") counts as near, too.
    (distance <= limit || (!given.is_empty() && best.starts_with(given))).then(|| best.to_string())
}

/// The names in `candidates` nearest to `word` (edit distance ≤ 2).
pub(super) fn nearest_in(word: &str, candidates: &[&'static str]) -> Vec<&'static str> {
    let best = candidates
        .iter()
        .map(|c| edit_distance(word, c))
        .min()
        .unwrap_or(usize::MAX);
    if best > 2 {
        return Vec::new();
    }
    candidates
        .iter()
        .copied()
        .filter(|c| edit_distance(word, c) == best)
        .collect()
}

/// 1-based line of `text` on which `section.key` is set, if it is.
pub(super) fn key_line(text: &str, key: &str) -> Option<usize> {
    let (section, field) = key.split_once('.')?;
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') && t.ends_with(']') {
            current = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        } else if current == section {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim() == field {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

/// The `[section]` header in force at byte `offset` of `text`.
pub(super) fn enclosing_section(text: &str, offset: usize) -> String {
    let mut section = String::new();
    for line in text[..offset.min(text.len())].lines() {
        let t = line.trim();
        if t.starts_with('[') && t.ends_with(']') {
            section = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
    }
    section
}

pub(super) fn value_text(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => format!("\"{s}\""),
        other => other.to_string(),
    }
}

pub(super) fn fmt_f64(v: f64) -> String {
    Compact(v).to_string()
}

/// The deserializer's wording in plain words for a user: "invalid type:
/// floating point `2.5`, expected i64" becomes "must be an integer, not
/// 2.5"; "unknown variant `joint`, expected `links` or `joints`" becomes
/// "must be one of "links", "joints", not "joint"". Other messages are kept.
pub fn plain_words(message: &str) -> String {
    if let Some(rest) = message.strip_prefix("invalid type: ") {
        if let Some((given, expected)) = rest.split_once(", expected ") {
            let wanted = match expected.trim() {
                "i64" | "u64" | "i32" | "u32" | "usize" | "an integer" | "integer" => {
                    "an integer".to_string()
                }
                "f64" | "f32" | "a float" | "float" => "a number".to_string(),
                "a boolean" | "bool" => "true or false".to_string(),
                "a string" | "string" => "a string (in quotes)".to_string(),
                "a sequence" | "sequence" => "a list [ … ]".to_string(),
                other => other.to_string(),
            };
            let given = given.trim();
            let shown = if let Some(v) = given.split('`').nth(1) {
                v.to_string()
            } else {
                match given {
                    "sequence" => "a list".to_string(),
                    "map" => "a table".to_string(),
                    other => other.to_string(),
                }
            };
            return format!("must be {wanted}, not {shown}");
        }
    }
    if let Some(rest) = message.strip_prefix("unknown field `") {
        if let Some((given, expected)) = rest.split_once('`') {
            let names: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
            return match names.len() {
                0 => format!("unknown key `{given}`"),
                1 => format!("unknown key `{given}`; the only key here is `{}`", names[0]),
                _ => format!(
                    "unknown key `{given}`; the keys here are {}",
                    names
                        .iter()
                        .map(|n| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
        }
    }
    if let Some(rest) = message.strip_prefix("missing field `") {
        if let Some(name) = rest.split('`').next() {
            return format!("missing key `{name}`: it must be given");
        }
    }
    if message == "wanted string or table" {
        return "must be a string (in quotes)".to_string();
    }
    if let Some(rest) = message.strip_prefix("invalid length ") {
        if let Some((given, expected)) = rest.split_once(", expected ") {
            return format!("has length {given}; it must have {expected}");
        }
    }
    if let Some(rest) = message.strip_prefix("invalid value: ") {
        if let Some((given, expected)) = rest.split_once(", expected ") {
            return format!("must be {expected}, not {given}");
        }
    }
    if let Some(rest) = message.strip_prefix("unknown variant `") {
        if let Some((given, expected)) = rest.split_once('`') {
            let names: Vec<String> = expected
                .split('`')
                .skip(1)
                .step_by(2)
                .map(|n| format!("\"{n}\""))
                .collect();
            if !names.is_empty() {
                return format!("must be one of {}, not \"{given}\"", names.join(", "));
            }
        }
    }
    message.to_string()
}

#[cfg(test)]
mod plain_words_tests {
    use super::plain_words;

    #[test]
    fn serde_wording_becomes_plain() {
        assert_eq!(
            plain_words("invalid type: floating point `2.5`, expected i64"),
            "must be an integer, not 2.5"
        );
        assert_eq!(
            plain_words("invalid type: sequence, expected i64"),
            "must be an integer, not a list"
        );
        assert_eq!(
            plain_words("invalid type: string \"x\", expected f64"),
            "must be a number, not string \"x\""
        );
        assert_eq!(
            plain_words("unknown variant `joint`, expected `links` or `joints`"),
            "must be one of \"links\", \"joints\", not \"joint\""
        );
        assert_eq!(plain_words("something else"), "something else");
    }
}
