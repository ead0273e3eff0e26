//! A CSV sink that does its work on a second thread: the simulation hands
//! over batches of raw samples (t and the state, 2n + 5 numbers) and goes
//! on stepping, while the writer thread builds each row (link positions,
//! torques … with its own copy of the model) and formats it. Number
//! formatting costs about as much as the integration at the default output
//! grid, so this overlaps the two on two cores. The bytes written are
//! exactly those of [`CsvWriter`] fed with [`SnakeModel::observe`].

use std::io::{self, Write};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use snake_core::record::{column_count_with, ColumnSelection, CsvWriter, GuidanceColumns};
use snake_core::{Observation, SampleSink, SnakeModel};

/// Samples per batch handed to the writer thread.
const BATCH_SAMPLES: usize = 256;
/// Batches in flight before the simulation waits for the writer.
const QUEUE: usize = 4;

/// See the [module docs](self).
pub struct ThreadedCsvSink {
    /// Numbers per sample: t and the state.
    record: usize,
    batch: Vec<f64>,
    to_writer: Option<SyncSender<Vec<f64>>>,
    /// Emptied batches coming back for reuse (no allocation per batch).
    spare: Receiver<Vec<f64>>,
    writer: Option<JoinHandle<io::Result<()>>>,
}

impl ThreadedCsvSink {
    /// Writes the header of `columns` (a selection of the model's table)
    /// at once, then starts the writer thread with a copy of `model`
    /// (whose parameters must not change during the run).
    pub fn new(
        out: Box<dyn Write + Send>,
        model: &SnakeModel,
        columns: &ColumnSelection,
    ) -> io::Result<ThreadedCsvSink> {
        let links = model.links();
        let contact_columns = model
            .world()
            .filter(|w| w.spec().has_contacts())
            .map_or(0, |_| links);
        if columns.table_width()
            != column_count_with(links, GuidanceColumns::of(model)) + contact_columns
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the column selection is of another table than the model's",
            ));
        }
        // t, the active path segment (discrete state), the state.
        let record = 2 + model.layout().dimension();
        let mut csv = CsvWriter::with_columns(out, columns)?;
        let mut model = model.clone();
        let (to_writer, batches) = mpsc::sync_channel::<Vec<f64>>(QUEUE);
        let (give_back, spare) = mpsc::channel::<Vec<f64>>();
        let writer = std::thread::Builder::new()
            .name("csv-writer".into())
            .spawn(move || -> io::Result<()> {
                let mut observation = Observation::new(links);
                for mut batch in batches {
                    for sample in batch.chunks_exact(record) {
                        model.set_guidance_segment(sample[1] as usize);
                        model.observe(sample[0], &sample[2..], &mut observation);
                        csv.write(&observation)?;
                    }
                    batch.clear();
                    let _ = give_back.send(batch);
                }
                csv.finish().map(|_| ())
            })?;
        Ok(ThreadedCsvSink {
            record,
            batch: Vec::with_capacity(BATCH_SAMPLES * record),
            to_writer: Some(to_writer),
            spare,
            writer: Some(writer),
        })
    }

    /// Hands the current batch to the writer thread.
    fn send(&mut self) -> io::Result<()> {
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH_SAMPLES * self.record));
        let full = std::mem::replace(&mut self.batch, next);
        let sender = self.to_writer.as_ref().expect("sink not finished");
        if sender.send(full).is_err() {
            // The writer stopped early: its error says why.
            return Err(self
                .join()
                .err()
                .unwrap_or_else(|| io::Error::other("the CSV writer thread stopped")));
        }
        Ok(())
    }

    fn push(
        &mut self,
        t: f64,
        segment: Option<usize>,
        state: impl IntoIterator<Item = f64>,
    ) -> io::Result<()> {
        self.batch.push(t);
        self.batch.push(segment.unwrap_or(0) as f64);
        self.batch.extend(state);
        if self.batch.len() >= BATCH_SAMPLES * self.record {
            self.send()?;
        }
        Ok(())
    }

    /// Waits for the writer thread and returns its result.
    fn join(&mut self) -> io::Result<()> {
        self.to_writer = None;
        match self.writer.take() {
            Some(handle) => handle
                .join()
                .unwrap_or_else(|_| Err(io::Error::other("the CSV writer thread panicked"))),
            None => Ok(()),
        }
    }

    /// Writes what is left, waits for the writer and flushes.
    pub fn finish(mut self) -> io::Result<()> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.join()
    }
}

impl SampleSink for ThreadedCsvSink {
    type Error = io::Error;

    /// An observation holds the whole state: it is taken apart again.
    fn sample(&mut self, o: &Observation) -> Result<(), io::Error> {
        let state = o
            .theta
            .iter()
            .copied()
            .chain([o.px, o.py])
            .chain(o.theta_rate.iter().copied())
            .chain([o.vx, o.vy]);
        let segment = o.guidance.filter(|_| o.guidance_path).map(|g| g.segment);
        self.push(o.t, segment, state)
    }

    fn sample_state(
        &mut self,
        model: &mut SnakeModel,
        t: f64,
        state: &[f64],
        _scratch: &mut Observation,
    ) -> Result<(), io::Error> {
        self.push(t, model.guidance_segment(), state.iter().copied())
    }
}

impl Drop for ThreadedCsvSink {
    fn drop(&mut self) {
        // On an early return (failure, interruption) stop the writer and
        // wait for it, so the caller can remove the temporary file safely.
        let _ = self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_core::{Scenario, Simulation, ValidScenario};

    fn scenario() -> ValidScenario {
        let mut s = Scenario::paper();
        s.simulation.duration = 3.0;
        s.simulation.output_interval = 0.005; // several batches
        s.into_valid("test").unwrap()
    }

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("snake-csv-thread-{}-{name}", std::process::id()))
    }

    #[test]
    fn threaded_output_equals_the_direct_writer_byte_for_byte() {
        let s = scenario();
        // Direct: observations into CsvWriter.
        let mut sim = Simulation::from_scenario(&s).unwrap();
        let mut observations = Vec::new();
        sim.run(&s.output_times(), None, &mut observations).unwrap();
        let mut direct = CsvWriter::new(Vec::new(), 5).unwrap();
        for o in &observations {
            direct.write(o).unwrap();
        }
        let direct = direct.finish().unwrap();
        assert!(observations.len() > 2 * BATCH_SAMPLES);

        // Threaded, fed by the run (raw states) and by observations.
        let via_run = temp("run.csv");
        let sim = Simulation::from_scenario(&s).unwrap();
        let mut sink = ThreadedCsvSink::new(
            Box::new(std::fs::File::create(&via_run).unwrap()),
            sim.model(),
            &ColumnSelection::all(5, GuidanceColumns::None),
        )
        .unwrap();
        let mut sim = sim;
        sim.run(&s.output_times(), None, &mut sink).unwrap();
        sink.finish().unwrap();
        let via_obs = temp("obs.csv");
        let mut sink = ThreadedCsvSink::new(
            Box::new(std::fs::File::create(&via_obs).unwrap()),
            sim.model(),
            &ColumnSelection::all(5, GuidanceColumns::None),
        )
        .unwrap();
        for o in &observations {
            sink.sample(o).unwrap();
        }
        sink.finish().unwrap();
        assert_eq!(std::fs::read(&via_run).unwrap(), direct);
        assert_eq!(std::fs::read(&via_obs).unwrap(), direct);
        let _ = std::fs::remove_file(via_run);
        let _ = std::fs::remove_file(via_obs);
    }
}
