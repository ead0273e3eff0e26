//! A CSV sink that does its work on other threads: the simulation hands
//! over batches of raw samples (t and the state, 2n + 5 numbers) and goes
//! on stepping, while formatting workers build each row (link positions,
//! torques … with their own copies of the model) and format it, batch k on
//! worker k mod W, and a writer thread writes their text in batch order.
//! Number formatting costs about as much as the integration at the default
//! output grid; this overlaps the two, and once the integration is done
//! the workers share the cores. The bytes written are exactly those of
//! [`CsvWriter`] fed with [`SnakeModel::observe`] (each worker formats
//! with one, into memory).

use std::io::{self, Write};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use snake_core::{Observation, SampleSink, SnakeModel};
use snake_io::record::{
    column_count_with, ColumnSelection, CsvWriter, GuidanceColumns, CSV_BYTES_PER_VALUE,
};

/// Samples per batch handed to a worker.
const BATCH_SAMPLES: usize = 256;
/// Batches in flight per worker (waiting to be formatted, and formatted
/// but not yet written) before the simulation waits.
const QUEUE: usize = 2;
/// At most this many formatting workers.
const MAX_WORKERS: usize = 4;

/// The number of formatting workers: one per core the process may use
/// (at most [`MAX_WORKERS`]).
fn worker_count() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, MAX_WORKERS)
}

/// One worker's formatted text for one batch, or why it failed.
type Text = io::Result<Vec<u8>>;

/// See the [module docs](self).
pub struct ThreadedCsvSink {
    /// Numbers per sample: t, the path segment and the state.
    record: usize,
    batch: Vec<f64>,
    /// Each worker's queue; batch k goes to worker k mod W.
    to_workers: Vec<SyncSender<Vec<f64>>>,
    /// Batches sent so far.
    sent: usize,
    /// Emptied batches coming back for reuse (no allocation per batch).
    spare: Receiver<Vec<f64>>,
    workers: Vec<JoinHandle<()>>,
    writer: Option<JoinHandle<io::Result<()>>>,
}

impl ThreadedCsvSink {
    /// Writes the header of `columns` (a selection of the model's table)
    /// at once, then starts the workers with copies of `model` (whose
    /// parameters must not change during the run) and the writer.
    pub fn new(
        out: Box<dyn Write + Send>,
        model: &SnakeModel,
        columns: &ColumnSelection,
    ) -> io::Result<ThreadedCsvSink> {
        Self::with_workers(out, model, columns, worker_count())
    }

    /// [`new`](Self::new) with `workers` (≥ 1) formatting workers.
    pub fn with_workers(
        mut out: Box<dyn Write + Send>,
        model: &SnakeModel,
        columns: &ColumnSelection,
        workers: usize,
    ) -> io::Result<ThreadedCsvSink> {
        let links = model.links();
        let contact_columns = model
            .world()
            .filter(|w| w.spec().has_contacts())
            .map_or(0, |_| links);
        let stop_columns = model.joint_stops().map_or(0, |_| links - 1);
        if columns.table_width()
            != column_count_with(links, GuidanceColumns::of(model)) + contact_columns + stop_columns
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the column selection is of another table than the model's",
            ));
        }
        // t, the active path segment (discrete state), the state.
        let record = 2 + model.layout().dimension();
        // The header, from a writer of the same selection.
        let header = CsvWriter::with_columns(Vec::new(), columns)?.finish()?;
        out.write_all(&header)?;
        let (give_back, spare) = mpsc::channel::<Vec<f64>>();
        let mut to_workers = Vec::new();
        let mut texts = Vec::new();
        let mut handles = Vec::new();
        for w in 0..workers.max(1) {
            let (to_worker, batches) = mpsc::sync_channel::<Vec<f64>>(QUEUE);
            let (to_writer, text) = mpsc::sync_channel::<Text>(QUEUE);
            // Written text coming back to its worker for reuse.
            let (text_back, spare_text) = mpsc::channel::<Vec<u8>>();
            // Room for a batch of rows at the usual bytes per number, so
            // that the text is not regrown (and copied) batch by batch.
            let capacity = BATCH_SAMPLES * (columns.len() + 1) * CSV_BYTES_PER_VALUE as usize;
            let mut csv = CsvWriter::with_columns(Vec::with_capacity(capacity), columns)?;
            csv.get_mut().clear(); // the header is the writer's
            let mut model = model.clone();
            let give_back = give_back.clone();
            let handle = std::thread::Builder::new()
                .name(format!("csv-format-{w}"))
                .spawn(move || {
                    let mut observation = Observation::new(links);
                    for mut batch in batches {
                        let mut formatted = Ok(());
                        for sample in batch.chunks_exact(record) {
                            model.set_guidance_segment(sample[1] as usize);
                            model.observe(sample[0], &sample[2..], &mut observation);
                            formatted = csv.write(&observation);
                            if formatted.is_err() {
                                break;
                            }
                        }
                        batch.clear();
                        let _ = give_back.send(batch);
                        let next = spare_text
                            .try_recv()
                            .unwrap_or_else(|_| Vec::with_capacity(capacity));
                        let text = formatted.map(|()| std::mem::replace(csv.get_mut(), next));
                        let failed = text.is_err();
                        if to_writer.send(text).is_err() || failed {
                            // The writer stopped (its error says why), or
                            // this batch failed: nothing more to do.
                            return;
                        }
                    }
                })?;
            to_workers.push(to_worker);
            texts.push((text, text_back));
            handles.push(handle);
        }
        let writer = std::thread::Builder::new()
            .name("csv-writer".into())
            .spawn(move || -> io::Result<()> {
                // Batch k from worker k mod W; a worker that hung up has
                // no more batches, and neither have those after it.
                for (text, text_back) in texts.iter().cycle() {
                    match text.recv() {
                        Ok(Ok(bytes)) => {
                            out.write_all(&bytes)?;
                            let mut bytes = bytes;
                            bytes.clear();
                            let _ = text_back.send(bytes);
                        }
                        Ok(Err(e)) => return Err(e),
                        Err(_) => break,
                    }
                }
                out.flush()
            })?;
        Ok(ThreadedCsvSink {
            record,
            batch: Vec::with_capacity(BATCH_SAMPLES * record),
            to_workers,
            sent: 0,
            spare,
            workers: handles,
            writer: Some(writer),
        })
    }

    /// Hands the current batch to its worker.
    fn send(&mut self) -> io::Result<()> {
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH_SAMPLES * self.record));
        let full = std::mem::replace(&mut self.batch, next);
        let worker = self.sent % self.to_workers.len().max(1);
        self.sent += 1;
        let sent = match self.to_workers.get(worker) {
            Some(sender) => sender.send(full).is_ok(),
            None => false,
        };
        if !sent {
            // A worker or the writer stopped early: the writer's error
            // says why.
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

    /// Stops the workers, waits for them and the writer, and returns the
    /// writer's result.
    fn join(&mut self) -> io::Result<()> {
        self.to_workers.clear();
        let mut panicked = false;
        for worker in self.workers.drain(..) {
            panicked |= worker.join().is_err();
        }
        let written = match self.writer.take() {
            Some(handle) => handle
                .join()
                .unwrap_or_else(|_| Err(io::Error::other("the CSV writer thread panicked"))),
            None => Ok(()),
        };
        match written {
            Ok(()) if panicked => Err(io::Error::other("a CSV formatting thread panicked")),
            other => other,
        }
    }

    /// Writes what is left, waits for the threads and flushes.
    pub fn finish(mut self) -> io::Result<()> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.join()
    }
}

impl SampleSink for ThreadedCsvSink {
    type Error = io::Error;

    /// An observation holds the mechanical state: it is taken apart
    /// again. (It lacks a lag's states: such a run must be fed through
    /// [`sample_state`](SampleSink::sample_state), as the driver does.)
    fn sample(&mut self, o: &Observation) -> Result<(), io::Error> {
        if self.record != 2 + 2 * o.theta.len() + 4 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "an observation does not hold the auxiliary states (torque lag, ILOS) of this model's state",
            ));
        }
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
        // On an early return (failure, interruption) stop the threads and
        // wait for them, so the caller can remove the temporary file safely.
        let _ = self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_core::Simulation;
    use snake_scenario::{FromScenario, Scenario, ValidScenario};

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

    /// An observation lacks a lag's states: feeding one to the sink of a
    /// model with a lag is an error, not a misaligned row; one worker and
    /// several write the same bytes.
    #[test]
    fn observations_of_a_lagged_model_are_refused_and_worker_counts_agree() {
        let mut s = Scenario::paper();
        s.simulation.duration = 1.0;
        s.actuator.time_constant = Some(0.005);
        let s = s.into_valid("test").unwrap();
        let sim = Simulation::from_scenario(&s).unwrap();
        let all = ColumnSelection::all(5, GuidanceColumns::None);
        let mut sink = ThreadedCsvSink::new(Box::new(std::io::sink()), sim.model(), &all).unwrap();
        let e = sink.sample(&Observation::new(5)).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        let mut texts = Vec::new();
        for workers in [1, 3] {
            let path = temp(&format!("workers-{workers}.csv"));
            let mut sim = Simulation::from_scenario(&s).unwrap();
            let file = Box::new(std::fs::File::create(&path).unwrap());
            let mut sink = ThreadedCsvSink::with_workers(file, sim.model(), &all, workers).unwrap();
            sim.run(&s.output_times(), None, &mut sink).unwrap();
            sink.finish().unwrap();
            texts.push(std::fs::read(&path).unwrap());
            let _ = std::fs::remove_file(&path);
        }
        assert_eq!(texts[0], texts[1]);
        assert_eq!(String::from_utf8_lossy(&texts[0]).lines().count(), 102);
    }

    /// With joint stops the threaded sink writes the `stop_torque_*`
    /// columns last, as the direct writer does, and their values are the
    /// observations' stop torques; a selection of another table is refused.
    #[test]
    fn joint_stops_add_their_columns_to_the_threaded_output() {
        let mut s = Scenario::paper();
        s.simulation.duration = 3.0;
        s.joints.max_angle_deg = Some(20.0);
        let s = s.into_valid("test").unwrap();
        let mut sim = Simulation::from_scenario(&s).unwrap();
        let mut observations = Vec::new();
        sim.run(&s.output_times(), None, &mut observations).unwrap();
        let columns = ColumnSelection::all(5, GuidanceColumns::None).with_stop_columns(5, true);
        let mut direct = CsvWriter::with_columns(Vec::new(), &columns).unwrap();
        for o in &observations {
            direct.write(o).unwrap();
        }
        let direct = direct.finish().unwrap();
        let path = temp("stops.csv");
        let mut sim = Simulation::from_scenario(&s).unwrap();
        let mut sink = ThreadedCsvSink::new(
            Box::new(std::fs::File::create(&path).unwrap()),
            sim.model(),
            &columns,
        )
        .unwrap();
        sim.run(&s.output_times(), None, &mut sink).unwrap();
        sink.finish().unwrap();
        let written = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!(written, direct);
        let text = String::from_utf8(written).unwrap();
        let header = text.lines().next().unwrap();
        assert!(header.ends_with(",power,stop_torque_1,stop_torque_2,stop_torque_3,stop_torque_4"));
        // Some rows have a stop engaged (the gait asks for 30°).
        let last = observations
            .iter()
            .filter(|o| o.stop_torques.iter().any(|&t| t != 0.0))
            .count();
        assert!(last > 10, "{last}");
        let plain = ColumnSelection::all(5, GuidanceColumns::None);
        let refused = ThreadedCsvSink::new(Box::new(std::io::sink()), sim.model(), &plain);
        assert!(refused.is_err());
    }
}
