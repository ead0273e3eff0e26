//! A CSV sink that formats on a second thread: the simulation hands over
//! batches of rows (raw numbers) and goes on stepping while the writer
//! thread turns them into text, so number formatting, which costs about a
//! third of a run with the default output grid, overlaps the integration.
//! The bytes written are exactly those of [`CsvWriter`] used directly.

use std::io::{self, Write};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use snake_core::record::{column_count, CsvWriter};
use snake_core::{Observation, SampleSink};

/// Rows per batch handed to the writer thread.
const BATCH_ROWS: usize = 256;
/// Batches in flight before the simulation waits for the writer.
const QUEUE: usize = 4;

/// See the [module docs](self).
pub struct ThreadedCsvSink {
    columns: usize,
    batch: Vec<f64>,
    to_writer: Option<SyncSender<Vec<f64>>>,
    /// Emptied batches coming back for reuse (no allocation per batch).
    spare: Receiver<Vec<f64>>,
    writer: Option<JoinHandle<io::Result<()>>>,
}

impl ThreadedCsvSink {
    /// Writes the header for `links` links at once, then starts the writer
    /// thread.
    pub fn new(out: Box<dyn Write + Send>, links: usize) -> io::Result<ThreadedCsvSink> {
        let columns = column_count(links);
        let mut csv = CsvWriter::new(out, links)?;
        let (to_writer, batches) = mpsc::sync_channel::<Vec<f64>>(QUEUE);
        let (give_back, spare) = mpsc::channel::<Vec<f64>>();
        let writer = std::thread::Builder::new()
            .name("csv-writer".into())
            .spawn(move || -> io::Result<()> {
                for mut batch in batches {
                    for row in batch.chunks_exact(columns) {
                        csv.write_row(row)?;
                    }
                    batch.clear();
                    let _ = give_back.send(batch);
                }
                csv.finish().map(|_| ())
            })?;
        Ok(ThreadedCsvSink {
            columns,
            batch: Vec::with_capacity(BATCH_ROWS * columns),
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
            .unwrap_or_else(|_| Vec::with_capacity(BATCH_ROWS * self.columns));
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
    fn sample(&mut self, observation: &Observation) -> Result<(), io::Error> {
        observation.append_row(&mut self.batch);
        if self.batch.len() >= BATCH_ROWS * self.columns {
            self.send()?;
        }
        Ok(())
    }
}

impl Drop for ThreadedCsvSink {
    fn drop(&mut self) {
        // On an early return (failure, interruption) stop the writer and
        // wait for it, so the caller can remove the temporary file safely.
        let _ = self.join();
    }
}
