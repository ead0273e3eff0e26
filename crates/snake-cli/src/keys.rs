//! The reference pages, generated from the code: the scenario keys (from
//! the core's key registry, `snake_scenario::KEY_DOCS`), the CSV
//! columns, the metrics and the summary columns, the sweep and
//! optimisation file keys, and the exit codes. `snake-cli keys` prints the
//! scenario-key table; `snake-cli reference DIR` writes every page (and the
//! JSON Schemas) into DIR. Each table here is checked against the code it
//! describes by the tests at the end (every CSV column, metric column and
//! study-file key has exactly one entry), and `tests/reference.rs` fails
//! when a page in `docs/` differs from what this generates.

use std::path::Path;

use snake_scenario::{KeyDoc, KEY_DOCS};

use crate::common::{Failure, EXIT_BAD_INPUT, EXIT_FAILURE};
use crate::interrupt::EXIT_INTERRUPTED;

/// The command that regenerates the pages, named in each page's header
/// and in the staleness test's message.
pub const REGENERATE: &str = "cargo run --release -p snake-cli -- reference docs";

fn header(title: &str, source: &str) -> String {
    format!(
        "# {title}\n\n<!-- Generated from {source} by `{REGENERATE}`; do not edit by hand (a test fails when it is stale). -->\n\n"
    )
}

/// A markdown table cell: pipes escaped, no line breaks.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn unit_text(unit: &str) -> &str {
    if unit.is_empty() {
        "—"
    } else {
        unit
    }
}

fn allowed_text(k: &KeyDoc) -> String {
    let mut s = k.allowed.describe();
    if let Some(rule) = k.rule {
        s.push_str("; ");
        s.push_str(rule);
    }
    s
}

fn default_cell(k: &KeyDoc) -> String {
    match k.default_value() {
        Some(_) => format!("`{}`", k.default_text()),
        None => k.default_text(),
    }
}

/// The scenario-key page.
pub fn scenario_keys_page() -> String {
    let mut s = header(
        "Scenario keys",
        "the key registry (crates/snake-scenario/src/scenario/keys.rs)",
    );
    s.push_str(
        "Every key is optional; a key left out takes the paper's value (the default below). \
         Unknown keys are errors (the nearest valid key is suggested). `snake-cli keys` prints \
         this table in a terminal, `snake-cli show FILE` a scenario's values and where each came \
         from, and `snake-cli schema` a JSON Schema of the file for an editor \
         ([editor integration](editors.md)).\n\n",
    );
    // One table per section, the sections in the order they first appear.
    let mut section = "";
    for k in keys_by_section() {
        let sec = section_of(k);
        if sec != section {
            section = sec;
            if !s.ends_with("\n\n") {
                s.push('\n');
            }
            s.push_str(&format!(
                "## `[{sec}]`\n\n| key | meaning | unit | default | allowed |\n| --- | --- | --- | --- | --- |\n"
            ));
        }
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            k.key,
            cell(k.meaning),
            unit_text(k.unit),
            cell(&default_cell(k)),
            cell(&allowed_text(k))
        ));
    }
    s.push_str(WORLD_TABLES);
    s
}

/// The section of a key (`robot` of `robot.links`).
fn section_of(k: &KeyDoc) -> &'static str {
    k.key.split_once('.').map_or(k.key, |(sec, _)| sec)
}

/// The registry's keys grouped by section, the sections in the order they
/// first appear (keys added later to a section join its table).
fn keys_by_section() -> Vec<&'static KeyDoc> {
    let mut sections: Vec<&str> = Vec::new();
    for k in KEY_DOCS {
        if !sections.contains(&section_of(k)) {
            sections.push(section_of(k));
        }
    }
    sections
        .iter()
        .flat_map(|sec| KEY_DOCS.iter().filter(move |k| section_of(k) == *sec))
        .collect()
}

/// The world's tables and arrays of tables (nested, so not in the key
/// registry): their fields as the world's validators read them.
const WORLD_TABLES: &str = "
## The world's tables

Obstacles, walls and friction patches are tables (arrays of tables) rather than single keys
([the model](model.md), \"The world\"). In `--set` and sweep files their fields are addressed
by path, entries counted from 0: `obstacles.lattice.spacing`, `obstacle.0.radius`,
`wall.1.normal`, `terrain.patch.0.mu_n` (a missing entry is refused).

| table | fields | allowed |
| --- | --- | --- |
| `[[obstacle]]` | `center = [x, y]` (m), `radius` R (m) | R finite > 0; at most 1,000,000 obstacles with the lattice's |
| `[obstacles.lattice]` | `spacing` (m), `radius` (m), `x = [x_min, x_max]`, `y = [y_min, y_max]` (m), `stagger` | spacing, radius finite > 0; min ≤ max; `stagger` `true`, `false` (default `false`) |
| `[[wall]]` | `point = [x, y]` (m), `normal = [nx, ny]` | finite; the normal not zero (normalised; free space where it points); at most 1,000 walls |
| `[[terrain.patch]]` | `shape` and its region: `\"rectangle\"` (`x`, `y` ranges), `\"circle\"` (`center`, `radius`), `\"half_plane\"` (`point`, `normal`: inside where it points); any of `model`, `ct`, `cn`, `mu_t`, `mu_n`, `smoothing_velocity` | as the `[friction]` keys; the last listed patch containing a link's CM wins; at most 1,000 patches |
";

/// The scenario keys as a plain-text table (`snake-cli keys [PREFIX]`).
pub fn keys_text(prefix: Option<&str>) -> Result<String, Failure> {
    let rows: Vec<&KeyDoc> = keys_by_section()
        .into_iter()
        .filter(|k| {
            prefix.is_none_or(|p| {
                k.key == p || k.key.starts_with(&format!("{}.", p.trim_end_matches('.')))
            })
        })
        .collect();
    if rows.is_empty() {
        let p = prefix.unwrap_or("");
        return Err(Failure::input(format!(
            "keys {p}: no scenario key or section of that name (sections: robot, friction, gait, controller, solver, simulation, metrics, initial, guidance, contact, terrain, actuator, joints)"
        )));
    }
    let strip = |s: String| s.replace('`', "");
    let table: Vec<[String; 5]> = rows
        .iter()
        .map(|k| {
            [
                k.key.to_string(),
                strip(k.default_text()),
                strip(allowed_text(k)),
                unit_text(k.unit).to_string(),
                strip(k.meaning.to_string()),
            ]
        })
        .collect();
    let heads = ["KEY", "DEFAULT", "ALLOWED", "UNIT", "MEANING"];
    let mut widths = heads.map(|h| h.chars().count());
    for r in &table {
        for (w, c) in widths.iter_mut().zip(r.iter()).take(4) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: [&str; 5]| {
        let mut l = String::new();
        for (i, c) in cells.iter().enumerate() {
            if i < 4 {
                l.push_str(c);
                l.push_str(&" ".repeat(widths[i] - c.chars().count() + 2));
            } else {
                l.push_str(c);
            }
        }
        l.trim_end().to_string() + "\n"
    };
    let mut s = line(heads);
    for r in &table {
        s.push_str(&line([&r[0], &r[1], &r[2], &r[3], &r[4]]));
    }
    Ok(s)
}

/// One CSV column (or a group `NAME_1..`): name, meaning, unit, when.
struct Column {
    name: &'static str,
    /// One per link (`n`), per joint (`n-1`) or a single column (`1`).
    per: &'static str,
    meaning: &'static str,
    unit: &'static str,
    when: &'static str,
}

const COLUMNS: &[Column] = &[
    Column {
        name: "t",
        per: "1",
        meaning: "time",
        unit: "s",
        when: "",
    },
    Column {
        name: "px",
        per: "1",
        meaning: "CM of the whole robot, x",
        unit: "m",
        when: "",
    },
    Column {
        name: "py",
        per: "1",
        meaning: "CM of the whole robot, y",
        unit: "m",
        when: "",
    },
    Column {
        name: "vx",
        per: "1",
        meaning: "CM velocity, x",
        unit: "m/s",
        when: "",
    },
    Column {
        name: "vy",
        per: "1",
        meaning: "CM velocity, y",
        unit: "m/s",
        when: "",
    },
    Column {
        name: "vt",
        per: "1",
        meaning: "forward velocity v_t = ṗx cos θ̄ + ṗy sin θ̄",
        unit: "m/s",
        when: "",
    },
    Column {
        name: "heading",
        per: "1",
        meaning: "θ̄, the mean link angle",
        unit: "rad",
        when: "",
    },
    Column {
        name: "theta",
        per: "n",
        meaning: "link angles to the x axis",
        unit: "rad",
        when: "",
    },
    Column {
        name: "dtheta",
        per: "n",
        meaning: "link angular velocities",
        unit: "rad/s",
        when: "",
    },
    Column {
        name: "phi",
        per: "n-1",
        meaning: "joint angles φ_i = θ_i − θ_(i+1)",
        unit: "rad",
        when: "",
    },
    Column {
        name: "phi_ref",
        per: "n-1",
        meaning:
            "joint references of the gait, whatever the controller (also under external control)",
        unit: "rad",
        when: "",
    },
    Column {
        name: "u",
        per: "n-1",
        meaning: "joint torques",
        unit: "N·m",
        when: "",
    },
    Column {
        name: "x",
        per: "n",
        meaning: "link CMs, x",
        unit: "m",
        when: "",
    },
    Column {
        name: "y",
        per: "n",
        meaning: "link CMs, y",
        unit: "m",
        when: "",
    },
    Column {
        name: "power",
        per: "1",
        meaning: "joint power Σ u_i φ̇_i",
        unit: "W",
        when: "",
    },
    Column {
        name: "phi0",
        per: "1",
        meaning: "the joint offset φ0 that replaces γ",
        unit: "rad",
        when: "guidance on",
    },
    Column {
        name: "heading_ref",
        per: "1",
        meaning: "the heading reference θ̄_ref",
        unit: "rad",
        when: "guidance on",
    },
    Column {
        name: "cross_track_error",
        per: "1",
        meaning: "cross-track error e (> 0 left of the path)",
        unit: "m",
        when: "`guidance.kind = \"path\"`",
    },
    Column {
        name: "segment",
        per: "1",
        meaning: "active path segment (from 0)",
        unit: "—",
        when: "`guidance.kind = \"path\"`",
    },
    Column {
        name: "integral_state",
        per: "1",
        meaning: "the integral LOS state y_int (ẏ_int = Δ·e / ((e + σ·y_int)² + Δ²), from 0; kept across segment switches)",
        unit: "m",
        when: "`guidance.kind = \"integral_path\"`",
    },
    Column {
        name: "contact_fn",
        per: "n",
        meaning: "the sum of the normal contact force magnitudes on link i (pegs and walls)",
        unit: "N",
        when: "obstacles or walls in the scenario; after the guidance columns",
    },
    Column {
        name: "stop_torque",
        per: "n-1",
        meaning: "the joint stop's torque τ_s,i (Hunt–Crossley, never pulling), of the sign of u_i; the joint feels u_i + τ_s,i; 0 off the stop. Σ τ_s,i φ̇_i integrates to −`stop_loss`",
        unit: "N·m",
        when: "`[joints]` stops (`joints.max_angle_deg`); the last columns",
    },
];

/// Whether `column` (a CSV header name) is the entry `c`.
#[cfg(test)]
fn column_matches(c: &Column, column: &str) -> bool {
    if c.per == "1" {
        return column == c.name;
    }
    column
        .strip_prefix(c.name)
        .and_then(|r| r.strip_prefix('_'))
        .is_some_and(|i| !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()))
}

/// The CSV-column page.
pub fn csv_columns_page() -> String {
    let mut s = header(
        "CSV columns",
        "crates/snake-cli/src/keys.rs (checked against snake_io::record)",
    );
    s.push_str(
        "`snake-cli run` writes one row per output time t = 0, Δt, 2Δt, … up to T inclusive \
         (T itself is appended when it is not a multiple of Δt), in this column order. Numbers \
         are written in the shortest form that reads back to the same double. Samples come from \
         the integrator's continuous extension, so the output grid does not change the step \
         sequence or the trajectory. `--columns` selects some of them (`NAME_*` for a whole \
         group); Python's `result[name]` holds the same values.\n\n\
         | column | count | meaning | unit | present |\n| --- | --- | --- | --- | --- |\n",
    );
    for c in COLUMNS {
        let name = match c.per {
            "1" => format!("`{}`", c.name),
            "n" => format!("`{0}_1` … `{0}_n`", c.name),
            _ => format!("`{0}_1` … `{0}_{{n-1}}`", c.name),
        };
        let when = if c.when.is_empty() { "always" } else { c.when };
        s.push_str(&format!(
            "| {name} | {} | {} | {} | {} |\n",
            c.per,
            cell(c.meaning),
            c.unit,
            cell(when)
        ));
    }
    s
}

/// One metric, or one column of the sweep summary.
struct Metric {
    name: &'static str,
    definition: &'static str,
    unit: &'static str,
}

/// The metrics of a run (`snake_core::metrics`), in the summary's order.
const METRICS: &[Metric] = &[
    Metric { name: "mean_forward_velocity", definition: "(1/(t_b − t_a)) ∫ v_t dt, v_t = ṗx cos θ̄ + ṗy sin θ̄, θ̄ = (1/n) Σ θ_i", unit: "m/s" },
    Metric { name: "distance", definition: "|p(T) − p(0)|", unit: "m" },
    Metric { name: "displacement_x", definition: "px(T) − px(0)", unit: "m" },
    Metric { name: "final_heading", definition: "θ̄(T)", unit: "rad" },
    Metric { name: "max_abs_py", definition: "max |py| over the steps of the run", unit: "m" },
    Metric { name: "rms_tracking_error_max", definition: "the largest of the joints' rms_tracking_error_i", unit: "rad" },
    Metric { name: "mean_power", definition: "(1/(t_b − t_a)) ∫ Σ u_i φ̇_i dt, the net mechanical power of the joints", unit: "W" },
    Metric { name: "mean_absolute_power", definition: "(1/(t_b − t_a)) ∫ Σ |u_i φ̇_i| dt", unit: "W" },
    Metric { name: "energy", definition: "∫ Σ |u_i φ̇_i| dt over the window", unit: "J" },
    Metric { name: "cost_of_transport", definition: "energy / (n m g · |p(t_b) − p(t_a)|), g = `friction.gravity`; empty when the CM did not move over the window", unit: "—" },
    Metric { name: "rms_torque", definition: "√((1/(t_b − t_a)) ∫ (1/(n−1)) Σ u_i² dt)", unit: "N·m" },
    Metric { name: "peak_torque", definition: "max over the window's step ends and quadrature points of max_i |u_i|", unit: "N·m" },
    Metric { name: "cross_track_error_rms", definition: "with path following: √((1/(t_b − t_a)) ∫ e² dt)", unit: "m" },
    Metric { name: "cross_track_error_final", definition: "with path following: e at the end of the run", unit: "m" },
    Metric { name: "contact_impulse", definition: "with obstacles or walls: ∫ Σ f_n dt over the window, every contact's normal force", unit: "N·s" },
    Metric { name: "contact_time_fraction", definition: "with obstacles or walls: fraction of the window with at least one contact", unit: "—" },
    Metric { name: "max_penetration", definition: "with obstacles or walls: the largest penetration δ over the whole run", unit: "m" },
    Metric { name: "work_against_gravity", definition: "with a world: −n m g sin σ (cos ψ, sin ψ)·(p(t_b) − p(t_a)), the rise in potential energy over the window; 0 on level ground", unit: "J" },
    Metric { name: "peak_torque_run", definition: "max |u_i| over the whole run (step ends and quadrature points), start-up included", unit: "N·m" },
    Metric { name: "peak_power_run", definition: "max |u_i φ̇_i| over the whole run", unit: "W" },
    Metric { name: "max_joint_angle_run", definition: "max |φ_i| over the whole run", unit: "rad" },
    Metric { name: "time_at_torque_limit", definition: "time of the whole run in which a limit (`controller.max_torque`, `[actuator]`) changed a torque", unit: "s" },
    Metric { name: "stop_loss", definition: "−∫ Σ τ_stop,i φ̇_i dt over the window: what the joint stops took (0 without `[joints]`)", unit: "J" },
];

/// The other columns of a sweep summary, in order around the metrics.
const SUMMARY_COLUMNS: &[Metric] = &[
    Metric { name: "case", definition: "case number, from 0, in the sweep's deterministic order", unit: "—" },
    Metric { name: "(parameters)", definition: "one column per swept key, named by the key, with the case's value", unit: "the key's" },
    Metric { name: "status", definition: "`ok` or `failed`", unit: "—" },
    Metric { name: "(metrics)", definition: "the metrics above, in that order; empty where a metric has no value", unit: "" },
    Metric { name: "rms_tracking_error_i", definition: "√((1/(t_b − t_a)) ∫ (φ_i,ref − φ_i)² dt), one column per joint i (as many as the case with the most joints)", unit: "rad" },
    Metric { name: "window_start", definition: "t_a, the start of the metrics window", unit: "s" },
    Metric { name: "window_end", definition: "t_b, the end of the metrics window", unit: "s" },
    Metric { name: "window_periods", definition: "the whole gait periods in the window", unit: "—" },
    Metric { name: "accepted_steps", definition: "accepted integrator steps", unit: "—" },
    Metric { name: "rejected_steps", definition: "rejected integrator steps", unit: "—" },
    Metric { name: "rhs_evaluations", definition: "right-hand-side evaluations", unit: "—" },
    Metric { name: "message", definition: "why a failed case failed (empty when ok)", unit: "—" },
];

/// The metrics page.
pub fn metrics_page() -> String {
    let mut s = header(
        "Metrics",
        "crates/snake-cli/src/keys.rs (checked against snake_study::METRIC_COLUMNS)",
    );
    s.push_str(
        "One definition in `snake-core` (`snake_core::metrics`, computed by the one run path \
         `snake_scenario::run`), used by `run`'s summary, sweeps, optimisation, Python and the web \
         page. Averages are over a window [t_a, t_b] of whole gait periods (2π/ω) ending at the \
         end of the run: by default the whole periods in the last third of the run (9 periods, \
         41.15–60 s, for the paper's 60 s), or the last `metrics.periods` = K periods (more than \
         fit in the run is an error that says how many fit). The window must lie inside the run; \
         a resumed run averages over its own span. The integrals are taken on the integrator's \
         continuous extension with three-point Gauss–Legendre quadrature on every step, so they \
         do not depend on the output interval. `tests/energy_metrics.rs` checks the energy \
         balance: over the window the joint work ∫ Σ u_i φ̇_i dt equals the change in kinetic \
         energy plus the energy dissipated by friction, both computed independently (link \
         velocities by walking the chain, friction in each link's frame).\n\n\
         | metric | definition | unit |\n| --- | --- | --- |\n",
    );
    for m in METRICS {
        s.push_str(&format!(
            "| `{}` | {} | {} |\n",
            m.name,
            cell(m.definition),
            m.unit
        ));
    }
    s.push_str(
        "\n## Sweep summary columns\n\n`snake-cli sweep` (and Python's `Sweep.run`) writes one \
         row per case with these columns, in order:\n\n| column | meaning | unit |\n| --- | --- | --- |\n",
    );
    for m in SUMMARY_COLUMNS {
        let name = if m.name.starts_with('(') {
            m.name.to_string()
        } else {
            format!("`{}`", m.name)
        };
        s.push_str(&format!(
            "| {name} | {} | {} |\n",
            cell(m.definition),
            unit_text(m.unit)
        ));
    }
    s
}

/// One key of a sweep or optimisation file.
pub struct FileKey {
    /// The table it is in (`""` for the top level, `parameter`, …).
    pub table: &'static str,
    /// The key.
    pub key: &'static str,
    /// Its type for the JSON Schema (`string`, `number`, `integer`,
    /// `array`, `table`, `choice:a|b`, `metric-objective`, …).
    pub kind: &'static str,
    /// Required in its table.
    pub required: bool,
    /// What it means.
    pub meaning: &'static str,
}

const fn fk(
    table: &'static str,
    key: &'static str,
    kind: &'static str,
    required: bool,
    meaning: &'static str,
) -> FileKey {
    FileKey {
        table,
        key,
        kind,
        required,
        meaning,
    }
}

/// The keys of a sweep file (`snake-cli sweep`, Python's `Sweep`).
pub const SWEEP_KEYS: &[FileKey] = &[
    fk("", "base", "string", true, "the base scenario file, relative to the sweep file"),
    fk("", "title", "string", false, "title of the figures"),
    fk("", "design", "choice:grid|zip|latin_hypercube|random", false, "`\"grid\"` (default: every combination), `\"zip\"` (the parameters' lists varied together, all of one length), `\"latin_hypercube\"` or `\"random\"` (a deterministic sample of `samples` points in each parameter's `min`/`max`)"),
    fk("", "samples", "integer:1", false, "number of cases of a sampled design, 1 … 100000"),
    fk("", "seed", "integer:0", false, "seed of a sampled design (the same seed, the same cases)"),
    fk("", "set", "table", false, "fixed overrides `\"section.key\" = value` applied to the base together and then validated once, like `--set`"),
    fk("", "parameter", "array-of-tables", false, "the swept parameters (`[[parameter]]`, any number): a full grid over them unless `design` says otherwise"),
    fk("", "metrics", "table", false, "`[metrics]`: how the metrics are averaged"),
    fk("parameter", "key", "scenario-key", true, "the scenario key varied"),
    fk("parameter", "values", "array", false, "its values, as a list"),
    fk("parameter", "start", "value", false, "first value of a range (with `stop` and `count` or `step`)"),
    fk("parameter", "stop", "value", false, "last value of a range; with `step`, included when a whole number of steps reaches it"),
    fk("parameter", "count", "integer:1", false, "number of values from `start` to `stop`"),
    fk("parameter", "step", "value", false, "step from `start` towards `stop` (MATLAB's `start:step:stop`; negative counts down)"),
    fk("parameter", "spacing", "choice:linear|log", false, "spacing of `start`/`stop`/`count` or of a sampled range: `\"linear\"` (default) or `\"log\"` (geometric)"),
    fk("parameter", "min", "value", false, "lower end of the range a sampled design draws from"),
    fk("parameter", "max", "value", false, "upper end of the range a sampled design draws from"),
    fk("metrics", "periods", "integer:1", false, "average the metrics over the last K whole gait periods (1 … 10⁶; `--periods` overrides it)"),
];

/// The keys of an optimisation file (`snake-cli optimize`, Python's
/// `optimize`).
pub const OPTIMIZE_KEYS: &[FileKey] = &[
    fk("", "base", "string", true, "the base scenario file, relative to the optimisation file"),
    fk("", "title", "string", false, "title of the figure"),
    fk("", "maximize", "objective", false, "the objective to maximise: a metric name, or a table of weights of several metrics (`{ mean_forward_velocity = 1.0, cost_of_transport = -0.01 }`); exactly one of `maximize`, `minimize`"),
    fk("", "minimize", "objective", false, "the objective to minimise (as `maximize`)"),
    fk("", "constraints", "constraints", false, "constraints on summary metrics, each `\"METRIC <= NUMBER\"` or `\"METRIC >= NUMBER\"`; infeasible candidates rank after all feasible ones by their total relative violation"),
    fk("", "set", "table", false, "fixed overrides applied to the base, as in sweep files"),
    fk("", "parameter", "array-of-tables", true, "the searched parameters (`[[parameter]]`, one or more)"),
    fk("", "cmaes", "table", false, "`[cmaes]`: the optimiser's settings"),
    fk("parameter", "key", "scenario-key", true, "the scenario key searched"),
    fk("parameter", "min", "value", true, "lower end of its box"),
    fk("parameter", "max", "value", true, "upper end of its box"),
    fk("parameter", "scale", "choice:linear|log", false, "`\"linear\"` (default) or `\"log\"` (searched in log space; `min` > 0)"),
    fk("cmaes", "seed", "integer:0", false, "random seed: the same seed, the same history, whatever the thread count"),
    fk("cmaes", "population", "integer:2", false, "population size λ, 2 … 10000 (default 4 + ⌊3 ln k⌋)"),
    fk("cmaes", "sigma0", "number", false, "initial step size as a fraction of each parameter's range, in (0, 1] (default 0.3)"),
    fk("cmaes", "max_evaluations", "integer:1", false, "evaluation budget, 1 … 10⁶ (default 300)"),
    fk("cmaes", "tolerance", "number", false, "stop when the objective changes by less than this over recent generations, ≥ 0 (default 1e-9)"),
    fk("cmaes", "restarts", "integer:0", false, "IPOP restarts with a doubled population, 0 … 20 (default 0)"),
];

fn file_keys_table(keys: &[FileKey]) -> String {
    let mut s = String::from("| table | key | required | meaning |\n| --- | --- | --- | --- |\n");
    for k in keys {
        let table = match k.table {
            "" => "top level".to_string(),
            "parameter" => "`[[parameter]]`".to_string(),
            t => format!("`[{t}]`"),
        };
        s.push_str(&format!(
            "| {table} | `{}` | {} | {} |\n",
            k.key,
            if k.required { "yes" } else { "no" },
            cell(k.meaning)
        ));
    }
    s
}

/// The sweep and optimisation file page.
pub fn study_files_page() -> String {
    let mut s = header(
        "Sweep and optimisation files",
        "crates/snake-cli/src/keys.rs (checked against the parsers of snake-study)",
    );
    s.push_str(
        "Both name a base scenario and change it: a sweep file runs a set of cases \
         (`snake-cli sweep`), an optimisation file searches a box by CMA-ES (`snake-cli \
         optimize`). Unknown keys are errors that list the keys of their table. \
         `snake-cli schema --file sweep` and `--file optimize` print their JSON Schemas.\n\n\
         ## Sweep files\n\n",
    );
    s.push_str(&file_keys_table(SWEEP_KEYS));
    s.push_str("\n## Optimisation files\n\n");
    s.push_str(&file_keys_table(OPTIMIZE_KEYS));
    s
}

/// The exit codes of every command.
const EXIT_CODES: &[(u8, &str)] = &[
    (0, "success"),
    (EXIT_FAILURE, "the simulation failed (step size too small, non-finite state, step budget exhausted: the message gives the time and the likely cause, e.g. gains too stiff for the tolerance), a sweep case failed (the others still finish), or the output could not be written"),
    (EXIT_BAD_INPUT, "bad input: arguments, scenario or study file, `--set`, output path or format; reported before any simulating, nothing written"),
    (EXIT_INTERRUPTED, "interrupted by Ctrl-C or SIGTERM; no partial output is left"),
];

/// The exit-code page.
pub fn exit_codes_page() -> String {
    let mut s = header(
        "Exit codes",
        "crates/snake-cli/src/keys.rs (the constants the commands exit with)",
    );
    s.push_str("Every `snake-cli` command exits with one of these codes; an error message on standard error (`snake-cli: error: …`) names the file, the key and what is allowed.\n\n| code | meaning |\n| --- | --- |\n");
    for (code, meaning) in EXIT_CODES {
        s.push_str(&format!("| {code} | {} |\n", cell(meaning)));
    }
    s
}

/// Every generated file: its path under `docs/` and its text.
pub fn reference_files() -> Vec<(&'static str, String)> {
    vec![
        ("scenario-keys.md", scenario_keys_page()),
        ("csv-columns.md", csv_columns_page()),
        ("metrics.md", metrics_page()),
        ("study-files.md", study_files_page()),
        ("exit-codes.md", exit_codes_page()),
        (
            "schema/scenario.schema.json",
            crate::schema::schema_text(crate::schema::FileKind::Scenario),
        ),
        (
            "schema/sweep.schema.json",
            crate::schema::schema_text(crate::schema::FileKind::Sweep),
        ),
        (
            "schema/optimize.schema.json",
            crate::schema::schema_text(crate::schema::FileKind::Optimize),
        ),
    ]
}

/// `snake-cli reference DIR`: writes every generated page into DIR.
pub fn write_reference(dir: &Path) -> Result<(), Failure> {
    for (name, text) in reference_files() {
        let path = dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| {
                Failure::input(format!(
                    "{}: cannot create the directory: {e}",
                    parent.display()
                ))
            })?;
        }
        let (output, mut file) =
            snake_io::output::OutputFile::create(&path).map_err(Failure::input)?;
        std::io::Write::write_all(&mut file, text.as_bytes())
            .map_err(|e| Failure::runtime(format!("{}: {e}", path.display())))?;
        drop(file);
        output.commit().map_err(Failure::runtime)?;
        eprintln!("snake-cli: wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_io::record::{ColumnSelection, GuidanceColumns};

    /// Every column the CSV can have is documented by exactly one entry,
    /// and every entry documents a column.
    #[test]
    fn every_csv_column_has_one_entry() {
        let mut seen = vec![false; COLUMNS.len()];
        for g in [
            GuidanceColumns::None,
            GuidanceColumns::Heading,
            GuidanceColumns::Path,
            GuidanceColumns::IntegralPath,
        ] {
            let with_stops = ColumnSelection::all(3, g)
                .with_contact_columns(3, true)
                .with_stop_columns(3, true);
            for name in with_stops.names() {
                let hits: Vec<usize> = (0..COLUMNS.len())
                    .filter(|&i| column_matches(&COLUMNS[i], name))
                    .collect();
                assert_eq!(hits.len(), 1, "CSV column `{name}` must have one entry in COLUMNS (crates/snake-cli/src/keys.rs), has {}", hits.len());
                seen[hits[0]] = true;
            }
        }
        for (c, seen) in COLUMNS.iter().zip(seen) {
            assert!(seen, "COLUMNS documents `{}`, which no CSV has", c.name);
        }
    }

    /// The metrics table is the summary's metric columns, in order.
    #[test]
    fn every_metric_column_has_one_entry() {
        let documented: Vec<&str> = METRICS.iter().map(|m| m.name).collect();
        assert_eq!(
            documented,
            snake_study::METRIC_COLUMNS,
            "METRICS (crates/snake-cli/src/keys.rs) must list snake_study::METRIC_COLUMNS in order"
        );
        let trailing: Vec<&str> = SUMMARY_COLUMNS
            .iter()
            .map(|m| m.name)
            .filter(|n| {
                n.starts_with("window")
                    || n.ends_with("steps")
                    || *n == "rhs_evaluations"
                    || *n == "message"
            })
            .collect();
        assert_eq!(trailing, snake_study::TRAILING_COLUMNS);
    }

    /// The keys the parser lists for a table (from its unknown-key
    /// message), for a file with an unknown key `zzz` in `table`.
    fn parser_keys(kind: &str, table: &str) -> Vec<String> {
        let head = if kind == "sweep" {
            "base = \"paper.toml\"\n"
        } else {
            "base = \"paper.toml\"\nmaximize = \"distance\"\n"
        };
        let text = match table {
            "" => format!("{head}zzz = 1\n"),
            "parameter" => format!("{head}[[parameter]]\nkey = \"friction.cn\"\nzzz = 1\n"),
            t => format!("{head}[{t}]\nzzz = 1\n"),
        };
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let message = if kind == "sweep" {
            snake_study::Sweep::from_toml_str(&text, "probe.toml", &dir, None)
                .err()
                .unwrap()
                .message
        } else {
            snake_study::OptimizeSpec::from_toml_str(&text, "probe.toml", &dir)
                .err()
                .unwrap()
                .message
        };
        let list = message
            .split("the keys here are ")
            .nth(1)
            .or_else(|| message.split("the only key here is ").nth(1))
            .unwrap_or_else(|| panic!("no key list in: {message}"));
        list.split(", ")
            .map(|k| k.trim().trim_matches('`').to_string())
            .collect()
    }

    /// The documented keys of every table of both file kinds are exactly
    /// the keys their parsers accept, in the parsers' order.
    #[test]
    fn study_file_keys_are_the_parsers_keys() {
        for (kind, keys, tables) in [
            ("sweep", SWEEP_KEYS, &["", "parameter", "metrics"][..]),
            ("optimize", OPTIMIZE_KEYS, &["", "parameter", "cmaes"][..]),
        ] {
            for table in tables {
                let documented: Vec<&str> = keys
                    .iter()
                    .filter(|k| k.table == *table)
                    .map(|k| k.key)
                    .collect();
                assert_eq!(documented, parser_keys(kind, table), "{kind} file, table `{table}`: the documented keys (crates/snake-cli/src/keys.rs) differ from the parser's");
            }
        }
    }

    #[test]
    fn exit_codes_are_the_commands_codes() {
        assert_eq!(
            EXIT_CODES.iter().map(|c| c.0).collect::<Vec<_>>(),
            [0, 1, 2, 130]
        );
    }

    #[test]
    fn keys_text_filters_by_section_and_refuses_an_unknown_one() {
        let t = keys_text(Some("robot")).unwrap();
        let robot_keys = KEY_DOCS
            .iter()
            .filter(|k| k.key.starts_with("robot."))
            .count();
        assert_eq!(t.lines().count(), robot_keys + 1, "{t}");
        assert!(t.contains("robot.links") && !t.contains("friction"));
        assert!(keys_text(Some("robo")).is_err());
        assert_eq!(keys_text(None).unwrap().lines().count(), KEY_DOCS.len() + 1);
    }
}
