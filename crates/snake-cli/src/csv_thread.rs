//! A CSV sink that does its work on other threads: the simulation hands
//! over batches of raw samples (t, the path segment and the state) and
//! goes on stepping, while formatting workers build each row (link
//! positions, torques … with their own copies of the model), format it
//! into their own reused text (batch k on worker k mod W) and write it
//! themselves, in batch order (a worker waits for its turn). Number
//! formatting costs about half as much as the integration at the default
//! output grid; this overlaps the two. The queues are long enough for the
//! simulation never to wait for the workers on ordinary outputs (bounded
//! by [`RAW_IN_FLIGHT`] bytes of samples), so a worker that gets a core
//! late (a loaded machine) does not hold the integration up. The bytes
//! written are exactly those of [`CsvWriter`] fed with
//! [`SnakeModel::observe`].
//!
//! [`CsvWriter`]: snake_io::record::CsvWriter

use std::io::{self, Write};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use snake_core::{Observation, SampleSink, SnakeModel};
use snake_io::record::{
    column_count_with, ColumnSelection, CsvFormatter, CsvText, GuidanceColumns,
};

/// Samples per batch handed to a worker, at most.
const BATCH_SAMPLES: usize = 256;
/// About this many bytes of text per batch, at most (fewer samples per
/// batch for wide tables).
const BATCH_TEXT_BYTES: usize = 256 << 10;
/// Bytes of raw samples that may wait for the workers before the
/// simulation waits (at least two batches per worker).
pub const RAW_IN_FLIGHT: usize = 32 << 20;
/// At most this many formatting workers.
const MAX_WORKERS: usize = 4;

/// The number of formatting workers: one per core the process may use
/// besides the simulation's (at least one, at most [`MAX_WORKERS`]). On
/// the paper run one worker formats and writes in about half the time the
/// integration takes, so one keeps up; a second one on a 2-core machine
/// only adds hand-overs (measured: 17.9 against 17.6 ms CPU, the same
/// wall time; docs/performance.md).
fn worker_count() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (cores - 1).clamp(1, MAX_WORKERS)
}

/// The output and whose turn it is to write to it.
struct Turn {
    state: Mutex<TurnState>,
    changed: Condvar,
}

struct TurnState {
    /// The batch to be written next.
    next: usize,
    out: Box<dyn Write + Send>,
    /// The first error (in batch order), or an abandoned run: nothing
    /// more is written.
    stopped: Option<io::Error>,
}

impl Turn {
    fn lock(&self) -> MutexGuard<'_, TurnState> {
        // A worker that panicked holding the lock wrote nothing
        // half-way that matters: the run fails on the panic anyway.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Stops the writing with `error` (unless already stopped).
    fn stop(&self, error: io::Error) {
        let mut state = self.lock();
        state.stopped.get_or_insert(error);
        self.changed.notify_all();
    }
}

/// Stops the output if dropped while its thread panics.
struct StopOnPanic(Arc<Turn>);

impl Drop for StopOnPanic {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0
                .stop(io::Error::other("a CSV formatting thread panicked"));
        }
    }
}

/// See the [module docs](self).
pub struct ThreadedCsvSink {
    /// Numbers per sample: t, the path segment and the state.
    record: usize,
    /// Samples per batch.
    batch_samples: usize,
    batch: Vec<f64>,
    /// Each worker's queue; batch k goes to worker k mod W.
    to_workers: Vec<SyncSender<Vec<f64>>>,
    /// Batches sent so far.
    sent: usize,
    /// Emptied batches coming back for reuse.
    spare: Receiver<Vec<f64>>,
    workers: Vec<JoinHandle<()>>,
    turn: Arc<Turn>,
}

impl ThreadedCsvSink {
    /// Writes the header of `columns` (a selection of the model's table)
    /// at once, then starts the workers with copies of `model` (whose
    /// parameters must not change during the run).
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
        let formatter = CsvFormatter::new(columns);
        out.write_all(formatter.header().as_bytes())?;
        let row_bytes = formatter.max_row_bytes() + 1;
        let batch_samples = (BATCH_TEXT_BYTES / row_bytes).clamp(1, BATCH_SAMPLES);
        let workers = workers.max(1);
        let queue = (RAW_IN_FLIGHT / (8 * record * batch_samples * workers)).max(2);
        let turn = Arc::new(Turn {
            state: Mutex::new(TurnState {
                next: 0,
                out,
                stopped: None,
            }),
            changed: Condvar::new(),
        });
        let (give_back, spare) = mpsc::channel::<Vec<f64>>();
        let mut to_workers = Vec::new();
        let mut handles = Vec::new();
        for w in 0..workers {
            let (to_worker, batches) = mpsc::sync_channel::<Vec<f64>>(queue);
            let mut worker = Worker {
                model: model.clone(),
                formatter: formatter.clone(),
                observation: Observation::new(links),
                // Room for a batch of rows at their longest: never regrown.
                text: CsvText::with_capacity(batch_samples * row_bytes),
                record,
                turn: Arc::clone(&turn),
            };
            let give_back = give_back.clone();
            let spawned = std::thread::Builder::new()
                .name(format!("csv-format-{w}"))
                .spawn(move || {
                    // A panic here must not leave the other workers
                    // waiting for this one's turn for ever.
                    let _stop = StopOnPanic(Arc::clone(&worker.turn));
                    for (batch, mut samples) in (w..).step_by(workers).zip(batches) {
                        let formatted = worker.format(&samples);
                        samples.clear();
                        let _ = give_back.send(samples);
                        if !worker.write(batch, formatted) {
                            return;
                        }
                    }
                });
            match spawned {
                Ok(handle) => handles.push(handle),
                Err(e) => {
                    // Stop the workers started so far.
                    turn.stop(io::Error::other("abandoned"));
                    drop(to_workers);
                    for handle in handles {
                        let _ = handle.join();
                    }
                    return Err(e);
                }
            }
            to_workers.push(to_worker);
        }
        Ok(ThreadedCsvSink {
            record,
            batch_samples,
            batch: Vec::with_capacity(batch_samples * record),
            to_workers,
            sent: 0,
            spare,
            workers: handles,
            turn,
        })
    }

    /// Hands the current batch to its worker.
    fn send(&mut self) -> io::Result<()> {
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.batch_samples * self.record));
        let full = std::mem::replace(&mut self.batch, next);
        let worker = self.sent % self.to_workers.len().max(1);
        self.sent += 1;
        let sent = match self.to_workers.get(worker) {
            Some(sender) => sender.send(full).is_ok(),
            None => false,
        };
        if !sent {
            // A worker stopped early: the error it left says why.
            return Err(self
                .join(false)
                .err()
                .unwrap_or_else(|| io::Error::other("a CSV formatting thread stopped")));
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
        if self.batch.len() >= self.batch_samples * self.record {
            self.send()?;
        }
        Ok(())
    }

    /// Stops the workers (at once if `abandon`, else once they have
    /// written every batch sent), waits for them, and returns the first
    /// error, or flushes the output.
    fn join(&mut self, abandon: bool) -> io::Result<()> {
        if abandon {
            self.turn.stop(io::Error::other("abandoned"));
        }
        self.to_workers.clear();
        let mut panicked = false;
        for worker in self.workers.drain(..) {
            panicked |= worker.join().is_err();
        }
        let mut state = self.turn.lock();
        if let Some(e) = state.stopped.take() {
            state.stopped = Some(io::Error::other("the CSV output stopped"));
            return Err(e);
        }
        if panicked {
            state.stopped = Some(io::Error::other("the CSV output stopped"));
            return Err(io::Error::other("a CSV formatting thread panicked"));
        }
        state.out.flush()
    }

    /// Writes what is left, waits for the threads and flushes.
    pub fn finish(mut self) -> io::Result<()> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.join(false)
    }
}

/// A formatting worker's own state.
struct Worker {
    model: SnakeModel,
    formatter: CsvFormatter,
    observation: Observation,
    text: CsvText,
    record: usize,
    turn: Arc<Turn>,
}

impl Worker {
    /// Formats the rows of `samples` into the text.
    fn format(&mut self, samples: &[f64]) -> io::Result<()> {
        self.text.clear();
        for sample in samples.chunks_exact(self.record) {
            self.model.set_guidance_segment(sample[1] as usize);
            self.model
                .observe(sample[0], &sample[2..], &mut self.observation);
            self.formatter.append(&self.observation, &mut self.text)?;
        }
        Ok(())
    }

    /// Waits for the turn of batch `batch` and writes its text (or, if
    /// formatting it failed, stops the output with that error: every
    /// earlier batch was fine, so it is the first error of the run).
    /// Whether to go on.
    fn write(&mut self, batch: usize, formatted: io::Result<()>) -> bool {
        let mut state = self.turn.lock();
        while state.next != batch && state.stopped.is_none() {
            state = self
                .turn
                .changed
                .wait(state)
                .unwrap_or_else(|p| p.into_inner());
        }
        if state.stopped.is_some() {
            return false;
        }
        let written = formatted.and_then(|()| state.out.write_all(self.text.as_bytes()));
        match written {
            Ok(()) => state.next += 1,
            Err(e) => {
                state.stopped = Some(e);
            }
        }
        self.turn.changed.notify_all();
        state.stopped.is_none()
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
        if !self.workers.is_empty() {
            let _ = self.join(true);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_core::Simulation;
    use snake_io::record::CsvWriter;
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

    /// With several workers, non-finite values in two batches on two
    /// workers fail the run with the first one in time (the one a single
    /// writer would have met), whichever worker gets to it first; nothing
    /// after the last good batch is written.
    #[test]
    fn the_first_bad_batch_in_order_is_the_error() {
        let s = scenario();
        let mut sim = Simulation::from_scenario(&s).unwrap();
        let mut observations = Vec::new();
        sim.run(&s.output_times(), None, &mut observations).unwrap();
        let columns = ColumnSelection::all(5, GuidanceColumns::None);
        let batch = ThreadedCsvSink::new(Box::new(std::io::sink()), sim.model(), &columns)
            .unwrap()
            .batch_samples;
        // Batch 1 (worker 1) goes bad late, batch 2 (worker 0) early.
        let first = 2 * batch - 3;
        let second = 2 * batch + 1;
        assert!(observations.len() > second + 1);
        observations[first].px = f64::NAN;
        observations[second].vx = f64::INFINITY;
        for round in 0..10 {
            let path = temp(&format!("bad-{round}.csv"));
            let file = Box::new(std::fs::File::create(&path).unwrap());
            let mut sink = ThreadedCsvSink::with_workers(file, sim.model(), &columns, 2).unwrap();
            let fed = observations.iter().try_for_each(|o| sink.sample(o));
            let e = fed.and_then(|()| sink.finish()).unwrap_err();
            let t = observations[first].t;
            assert!(
                e.to_string().contains(&format!("column `px` at t = {t} s")),
                "{e}"
            );
            let written = std::fs::read(&path).unwrap();
            let _ = std::fs::remove_file(&path);
            assert_eq!(String::from_utf8_lossy(&written).lines().count(), 1 + batch);
        }
    }

    /// A worker that panics (here: in the output's `write`) fails the run
    /// with an error instead of leaving the others waiting for its turn.
    #[test]
    fn a_panicking_worker_is_an_error_not_a_hang() {
        struct PanicsOnThirdWrite(usize);
        impl Write for PanicsOnThirdWrite {
            fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
                self.0 += 1;
                assert!(self.0 < 3, "the third write");
                Ok(buf.len())
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        let s = scenario();
        let mut sim = Simulation::from_scenario(&s).unwrap();
        let mut observations = Vec::new();
        sim.run(&s.output_times(), None, &mut observations).unwrap();
        let columns = ColumnSelection::all(5, GuidanceColumns::None);
        let out = Box::new(PanicsOnThirdWrite(0));
        let mut sink = ThreadedCsvSink::with_workers(out, sim.model(), &columns, 2).unwrap();
        let fed = observations.iter().try_for_each(|o| sink.sample(o));
        let e = fed.and_then(|()| sink.finish()).unwrap_err();
        assert!(e.to_string().contains("panicked"), "{e}");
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
