//! Ctrl-C (SIGINT) and SIGTERM: the first signal sets a flag that running
//! simulations check after every step, so they stop cleanly, remove their
//! temporary output and exit with [`EXIT_INTERRUPTED`]; nothing partial is
//! left behind and an existing output file is untouched.

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};

use snake_core::{Observation, SampleSink, SnakeModel};

/// Exit code after an interruption (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: u8 = 130;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once per process; later calls do nothing).
pub fn install() {
    // If a handler cannot be installed the process keeps the default
    // behaviour (terminate); the temporary file may then remain, so say so.
    if let Err(e) = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst)) {
        if !matches!(e, ctrlc::Error::MultipleHandlers) {
            eprintln!("snake-cli: warning: cannot handle Ctrl-C ({e}); an interrupted run may leave a temporary file");
        }
    }
}

/// The flag itself, for the study engine and the figures (they take a
/// cancellation flag rather than reading a global).
pub fn flag() -> &'static AtomicBool {
    &INTERRUPTED
}

/// Whether an interruption was requested.
pub fn requested() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// The error a sink returns when interrupted.
pub fn error() -> io::Error {
    io::Error::new(io::ErrorKind::Interrupted, "interrupted")
}

/// Wraps a sink so that the run stops after the step during which an
/// interruption arrived.
pub struct Interruptible<S>(pub S);

impl<S: SampleSink<Error = io::Error>> SampleSink for Interruptible<S> {
    type Error = io::Error;
    fn sample(&mut self, observation: &Observation) -> Result<(), io::Error> {
        self.0.sample(observation)
    }
    fn sample_state(
        &mut self,
        model: &mut SnakeModel,
        t: f64,
        state: &[f64],
        scratch: &mut Observation,
    ) -> Result<(), io::Error> {
        self.0.sample_state(model, t, state, scratch)
    }
    fn discards_samples(&self) -> bool {
        self.0.discards_samples()
    }
    fn step_done(&mut self, t: f64) -> Result<(), io::Error> {
        if requested() {
            return Err(error());
        }
        self.0.step_done(t)
    }
}
