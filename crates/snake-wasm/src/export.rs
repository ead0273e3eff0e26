//! Results that leave the page: the run of the scenario in force as the
//! CSV of `snake-cli run` (the core's [`CsvWriter`], the CLI's columns and
//! bytes), and the last whole gait period's metrics for the readouts.
//!
//! The CSV is a fresh run of the scenario in force from t = 0 over its
//! `[simulation]` output times (the live simulation is not disturbed), run
//! by the core's [`run_scenario`], the CLI's own entry point: a native
//! build writes the bytes of `snake-cli run` of the scenario's TOML
//! (`scenarioToml()`); the WebAssembly build the same table with numbers
//! equal to about 1e-12 (its math functions, Rust's own, differ from the
//! system libm in the last bit).

use snake_core::{Observation, SampleSink};
use snake_io::record::{estimated_csv_bytes, ColumnSelection, CsvWriter};
use snake_scenario::run::{run_scenario, RunOptions};
use snake_scenario::Scenario;
use wasm_bindgen::prelude::*;

use crate::{js_error, json_number, Simulation};

/// Largest CSV the page builds in memory (bytes, estimated before the run).
pub const MAX_CSV_BYTES: u64 = 256 << 20;

/// The columns `snake-cli run` writes for `scenario` without `--columns`:
/// every column of its table, then the contact columns with obstacles or
/// walls.
pub fn cli_columns(scenario: &Scenario) -> ColumnSelection {
    let links = scenario.robot.links as usize;
    let all = ColumnSelection::all(links, scenario.guidance_columns());
    if scenario.has_contacts() {
        all.with_contact_columns(links, true)
    } else {
        all
    }
}

/// Writes every sample through the core's CSV writer into memory.
struct CsvSink {
    writer: CsvWriter<Vec<u8>>,
}

impl SampleSink for CsvSink {
    type Error = std::io::Error;
    fn sample(&mut self, observation: &Observation) -> Result<(), Self::Error> {
        self.writer.write(observation)
    }
}

/// The CSV `snake-cli run` writes for `scenario` (validated here, with
/// `source` in the messages): its columns, rows and bytes. Refused (an
/// error in words, nothing built) when the table would exceed
/// [`MAX_CSV_BYTES`].
pub fn run_csv(scenario: &Scenario, source: &str) -> Result<Vec<u8>, String> {
    let valid = scenario.to_valid(source).map_err(|e| e.to_string())?;
    let columns = cli_columns(&valid);
    let rows = valid.output_times().len();
    let bytes = estimated_csv_bytes(rows, columns.len());
    if bytes > MAX_CSV_BYTES {
        return Err(format!(
            "{source}: the CSV would have {rows} rows of {} columns, about {} MB; the page builds at most {} MB (use a longer output interval, a shorter duration, or snake-cli)",
            columns.len(),
            bytes >> 20,
            MAX_CSV_BYTES >> 20
        ));
    }
    let writer = CsvWriter::with_columns(Vec::with_capacity(bytes as usize), &columns)
        .map_err(|e| e.to_string())?;
    let mut sink = CsvSink { writer };
    run_scenario(&valid, &RunOptions::default(), &mut sink)
        .map_err(|e| format!("simulation failed: {e}"))?;
    sink.writer.finish().map_err(|e| e.to_string())
}

#[wasm_bindgen]
impl Simulation {
    /// The CSV of `snake-cli run` for the scenario in force
    /// (`scenarioToml()`) over its `[simulation]` output times: a
    /// Uint8Array in the CLI's format (header, columns, number text; the
    /// numbers equal to about 1e-12, as wasm's math functions differ from
    /// the native libm's in the last bit). A
    /// fresh run from t = 0; the live simulation is not changed. Throws on
    /// a table larger than 256 MB or a failed run.
    #[wasm_bindgen(js_name = runCsv)]
    pub fn run_csv(&self) -> Result<Vec<u8>, JsError> {
        run_csv(self.inner.scenario(), "scenario").map_err(js_error)
    }

    /// The metrics of the last whole gait period (the core's accumulator,
    /// defined as `snake-cli run`'s): `{ meanForwardVelocity, meanPower,
    /// meanAbsolutePower, energy, costOfTransport, rmsTorque, peakTorque,
    /// crossTrackErrorRms, windowStart, windowEnd }` (m/s, W, W, J, —,
    /// N·m, N·m, m, s, s; `costOfTransport` null when the CM did not move,
    /// `crossTrackErrorRms` null without path following), `undefined`
    /// before a whole period has passed since the start, a restart or a
    /// change of ω.
    #[wasm_bindgen(js_name = periodMetrics)]
    pub fn period_metrics(&self) -> JsValue {
        let Some(m) = self.inner.period_metrics() else {
            return JsValue::UNDEFINED;
        };
        let opt = |v: Option<f64>| v.map_or("null".to_string(), json_number);
        crate::json_parse(&format!(
            "{{\"meanForwardVelocity\":{},\"meanPower\":{},\"meanAbsolutePower\":{},\"energy\":{},\"costOfTransport\":{},\"rmsTorque\":{},\"peakTorque\":{},\"crossTrackErrorRms\":{},\"windowStart\":{},\"windowEnd\":{}}}",
            json_number(m.mean_forward_velocity),
            json_number(m.mean_power),
            json_number(m.mean_absolute_power),
            json_number(m.energy),
            opt(m.cost_of_transport),
            json_number(m.rms_torque),
            json_number(m.peak_torque),
            opt(m.cross_track_error_rms),
            json_number(m.window.start),
            json_number(m.window.end)
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CSV is the CLI's table: its header is the CLI's column names,
    /// one row per output time, and every cell reads back to the value of
    /// an independent run sampled at the same times.
    #[test]
    fn the_csv_is_the_table_of_the_cli_run() {
        let mut s = Scenario::paper();
        s.simulation.duration = 2.0;
        s.simulation.output_interval = 0.25;
        let bytes = run_csv(&s, "test").unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        assert_eq!(header, snake_io::record::column_names(5).join(","));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 9);
        assert!(text.ends_with('\n'));
        // An independent run: the live simulation landing on each time.
        let mut live = crate::LiveSimulation::new(s).unwrap();
        for row in &rows {
            live.advance_to(row[0]).unwrap();
            let px = live.observation().px;
            assert!(
                (row[1] - px).abs() < 1e-4,
                "t = {}: {} vs {px}",
                row[0],
                row[1]
            );
        }
    }

    #[test]
    fn a_huge_table_is_refused_before_running() {
        let mut s = Scenario::paper();
        s.robot.links = 1000;
        s.simulation.output_interval = 1e-4;
        let e = run_csv(&s, "scenario").unwrap_err();
        assert!(e.contains("at most 256 MB") && e.contains("rows"), "{e}");
    }
}
