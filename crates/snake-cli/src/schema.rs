//! `snake-cli schema`: JSON Schemas (draft-07) of the scenario, sweep and
//! optimisation files, generated from the key registry
//! (`snake_scenario::KEY_DOCS`) and the study-file tables of
//! [`crate::keys`], so that editors (Taplo, Even Better TOML) complete and
//! check keys. The schemas accept every valid file and refuse unknown keys
//! and wrong types; rules that join keys (Δt ≤ T, guidance only with the
//! joint form) are left to `snake-cli`, which checks them with the file and
//! line.

use std::path::Path;

use serde_json::{json, Map, Value};
use snake_scenario::{Allowed, KEYS, KEY_DOCS};

use crate::common::Failure;
use crate::keys::{FileKey, OPTIMIZE_KEYS, SWEEP_KEYS};

/// Which file a schema describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FileKind {
    /// A scenario file (`snake-cli run`).
    Scenario,
    /// A sweep file (`snake-cli sweep`).
    Sweep,
    /// An optimisation file (`snake-cli optimize`).
    Optimize,
}

const DRAFT: &str = "http://json-schema.org/draft-07/schema#";

fn toml_to_json(v: &toml::Value) -> Value {
    match v {
        toml::Value::String(s) => json!(s),
        toml::Value::Integer(i) => json!(i),
        toml::Value::Float(f) => json!(f),
        toml::Value::Boolean(b) => json!(b),
        toml::Value::Array(a) => Value::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => Value::Object(
            t.iter()
                .map(|(k, v)| (k.clone(), toml_to_json(v)))
                .collect(),
        ),
        toml::Value::Datetime(d) => json!(d.to_string()),
    }
}

/// The schema of one scenario key's value.
fn key_schema(allowed: &Allowed) -> Map<String, Value> {
    let mut m = Map::new();
    match *allowed {
        Allowed::Number { min, max } => {
            m.insert("type".into(), json!("number"));
            if let Some((lo, inclusive)) = min {
                m.insert(
                    if inclusive {
                        "minimum"
                    } else {
                        "exclusiveMinimum"
                    }
                    .into(),
                    json!(lo),
                );
            }
            if let Some((hi, inclusive)) = max {
                m.insert(
                    if inclusive {
                        "maximum"
                    } else {
                        "exclusiveMaximum"
                    }
                    .into(),
                    json!(hi),
                );
            }
        }
        Allowed::Integer { min, max } => {
            m.insert("type".into(), json!("integer"));
            m.insert("minimum".into(), json!(min));
            if let Some(max) = max {
                m.insert("maximum".into(), json!(max));
            }
        }
        Allowed::Choice(names) => {
            m.insert("type".into(), json!("string"));
            m.insert("enum".into(), json!(names));
        }
        Allowed::Bool => {
            m.insert("type".into(), json!("boolean"));
        }
        Allowed::Points { min } => {
            m.insert("type".into(), json!("array"));
            // Empty (no path, as a written scenario without guidance has
            // it) or at least `min` points.
            m.insert("anyOf".into(), json!([{"maxItems": 0}, {"minItems": min}]));
            m.insert(
                "items".into(),
                json!({"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}),
            );
        }
    }
    m
}

/// The schema of a scenario (the object of its sections).
fn scenario_object() -> Value {
    let mut sections: Map<String, Value> = Map::new();
    for k in KEY_DOCS {
        let (section, field) = k.key.split_once('.').expect("keys are section.key");
        let entry = sections.entry(section.to_string()).or_insert_with(|| {
            json!({
                "type": "object",
                "description": format!("[{section}]"),
                "additionalProperties": false,
                "properties": {}
            })
        });
        let mut schema = key_schema(&k.allowed);
        let unit = if k.unit.is_empty() {
            String::new()
        } else {
            format!(" ({})", k.unit)
        };
        let mut description = format!(
            "{}{unit}. Allowed: {}",
            k.meaning.replace('`', ""),
            k.allowed.describe().replace('`', "")
        );
        if let Some(rule) = k.rule {
            description.push_str(&format!("; {}", rule.replace('`', "")));
        }
        description.push_str(&format!(". Default: {}.", k.default_text()));
        schema.insert("description".into(), json!(description));
        if let Some(v) = k.default_value() {
            schema.insert("default".into(), toml_to_json(&v));
        }
        entry["properties"][field] = Value::Object(schema);
    }
    // The world's tables and arrays of tables (obstacles, walls, friction
    // patches): nested, so not in the key registry; their fields as the
    // world's validators read them (docs/model.md, "The world").
    let point = json!({"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2});
    let positive = json!({"type": "number", "exclusiveMinimum": 0});
    let non_negative = json!({"type": "number", "minimum": 0});
    sections.insert(
        "obstacle".into(),
        json!({
            "type": "array",
            "description": "[[obstacle]]: circular obstacles (pegs): center [x, y] (m), radius R (m, > 0)",
            "items": {
                "type": "object",
                "additionalProperties": false,
                "required": ["center", "radius"],
                "properties": {"center": point, "radius": positive}
            }
        }),
    );
    sections.insert(
        "obstacles".into(),
        json!({
            "type": "object",
            "description": "[obstacles]: obstacle generators",
            "additionalProperties": false,
            "properties": {
                "lattice": {
                    "type": "object",
                    "description": "[obstacles.lattice]: pegs at x_min + a·spacing, y_min + b·spacing inside the box (m); stagger shifts every other row by half a spacing",
                    "additionalProperties": false,
                    "properties": {
                        "spacing": positive,
                        "radius": positive,
                        "x": point,
                        "y": point,
                        "stagger": {"type": "boolean"}
                    }
                }
            }
        }),
    );
    sections.insert(
        "wall".into(),
        json!({
            "type": "array",
            "description": "[[wall]]: half-plane walls: point [x, y] (m), normal [nx, ny] (not zero; free space where it points)",
            "items": {
                "type": "object",
                "additionalProperties": false,
                "required": ["point", "normal"],
                "properties": {"point": point, "normal": point}
            }
        }),
    );
    if let Some(terrain) = sections.get_mut("terrain") {
        terrain["properties"]["patch"] = json!({
            "type": "array",
            "description": "[[terrain.patch]]: a region (rectangle x, y; circle center, radius; half_plane point, normal) and the friction keys that hold inside it",
            "items": {
                "type": "object",
                "additionalProperties": false,
                "required": ["shape"],
                "properties": {
                    "shape": {"enum": ["rectangle", "circle", "half_plane"]},
                    "x": point,
                    "y": point,
                    "center": point,
                    "radius": positive,
                    "point": point,
                    "normal": point,
                    "model": {"enum": ["viscous", "coulomb", "viscous_coulomb"]},
                    "ct": non_negative,
                    "cn": non_negative,
                    "mu_t": non_negative,
                    "mu_n": non_negative,
                    "smoothing_velocity": positive
                }
            }
        });
    }
    json!({
        "type": "object",
        "additionalProperties": false,
        "properties": sections,
    })
}

/// A metric name as an objective or in a constraint.
fn metric_name() -> Value {
    json!({
        "anyOf": [
            {"type": "string", "enum": snake_study::METRIC_COLUMNS},
            {"type": "string", "pattern": "^rms_tracking_error_[0-9]+$"}
        ]
    })
}

/// The schema of a study-file key of `kind` (see [`FileKey::kind`]).
fn file_key_schema(k: &FileKey) -> Value {
    let mut v = match k.kind {
        "string" => json!({"type": "string"}),
        "array" | "array-of-tables" => json!({"type": "array"}),
        "value" => json!({"type": ["number", "integer", "string", "boolean"]}),
        "number" => json!({"type": "number"}),
        "table" => json!({"type": "object"}),
        // A registry key, or a field of the world's tables by path
        // (`obstacles.lattice.spacing`, `obstacle.0.radius`,
        // `terrain.patch.0.mu_n`).
        "scenario-key" => json!({
            "anyOf": [
                {"type": "string", "enum": KEYS},
                {"type": "string", "pattern": "^(obstacles\\.lattice\\.(spacing|radius|x|y|stagger)|obstacle\\.[0-9]+\\.(center|radius)|wall\\.[0-9]+\\.(point|normal)|terrain\\.patch\\.[0-9]+\\.(shape|x|y|center|radius|point|normal|model|ct|cn|mu_t|mu_n|smoothing_velocity))$"}
            ]
        }),
        "objective" => json!({
            "anyOf": [
                metric_name(),
                {"type": "object", "additionalProperties": {"type": "number"}}
            ]
        }),
        "constraints" => json!({
            "type": "array",
            "items": {"type": "string", "pattern": "^\\s*[A-Za-z_0-9]+\\s*(<=|>=)\\s*\\S+\\s*$"}
        }),
        kind => {
            if let Some(names) = kind.strip_prefix("choice:") {
                json!({"type": "string", "enum": names.split('|').collect::<Vec<_>>()})
            } else if let Some(min) = kind.strip_prefix("integer:") {
                json!({"type": "integer", "minimum": min.parse::<i64>().expect("integer:N")})
            } else {
                unreachable!("unknown file-key kind {kind}")
            }
        }
    };
    v["description"] = json!(k.meaning.replace('`', ""));
    v
}

/// The object schema of `table` of a study file.
fn file_table(keys: &[FileKey], table: &str) -> Value {
    let mut properties = Map::new();
    let mut required = Vec::new();
    for k in keys.iter().filter(|k| k.table == table) {
        properties.insert(k.key.to_string(), file_key_schema(k));
        if k.required {
            required.push(k.key);
        }
    }
    json!({
        "type": "object",
        "additionalProperties": false,
        "properties": properties,
        "required": required,
    })
}

/// A study file: its top level, with `[[parameter]]` and the sub-tables.
fn study_file(keys: &[FileKey], subtables: &[&str]) -> Value {
    let mut top = file_table(keys, "");
    let description = top["properties"]["parameter"]["description"].clone();
    top["properties"]["parameter"] = json!({
        "type": "array",
        "description": description,
        "items": file_table(keys, "parameter"),
    });
    for t in subtables {
        let description = top["properties"][*t]["description"].clone();
        let mut sub = file_table(keys, t);
        sub["description"] = description;
        top["properties"][*t] = sub;
    }
    top
}

/// The schema of `kind`, as a JSON value.
pub fn schema(kind: FileKind) -> Value {
    let (mut v, title) = match kind {
        FileKind::Scenario => (scenario_object(), "snake-rs scenario file (snake-cli run)"),
        FileKind::Sweep => (
            study_file(SWEEP_KEYS, &["metrics"]),
            "snake-rs sweep file (snake-cli sweep)",
        ),
        FileKind::Optimize => (
            study_file(OPTIMIZE_KEYS, &["cmaes"]),
            "snake-rs optimisation file (snake-cli optimize)",
        ),
    };
    let mut top = Map::new();
    top.insert("$schema".into(), json!(DRAFT));
    top.insert("title".into(), json!(title));
    let name = format!("{kind:?}").to_lowercase();
    top.insert(
        "description".into(),
        json!(format!(
            "Generated by `snake-cli schema --file {name}` from the code's key tables."
        )),
    );
    if let Value::Object(rest) = v.take() {
        top.extend(rest);
    }
    Value::Object(top)
}

/// The schema of `kind` as pretty-printed JSON text (with a final newline).
pub fn schema_text(kind: FileKind) -> String {
    let mut s = serde_json::to_string_pretty(&schema(kind)).expect("a JSON value serialises");
    s.push('\n');
    s
}

/// `snake-cli schema [--file KIND] [-o OUT]`.
pub fn main(kind: FileKind, output: Option<&Path>) -> Result<(), Failure> {
    let text = schema_text(kind);
    match output {
        None => {
            print!("{text}");
            Ok(())
        }
        Some(path) if path.as_os_str() == "-" => {
            print!("{text}");
            Ok(())
        }
        Some(path) => {
            let (output, mut file) =
                snake_io::output::OutputFile::create(path).map_err(Failure::input)?;
            std::io::Write::write_all(&mut file, text.as_bytes())
                .map_err(|e| Failure::runtime(format!("{}: {e}", path.display())))?;
            drop(file);
            output.commit().map_err(Failure::runtime)?;
            Ok(())
        }
    }
}
