//! The time the world's stepper paces itself by, passed in so that the same
//! stepper runs on the wall clock in a flight and on a hand-driven clock in
//! its unit tests.

use std::cell::Cell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// A monotonic clock: the time since some fixed origin.
pub trait WorldClock {
    fn now(&self) -> Duration;
}

/// The process's monotonic wall clock, from when it was made.
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: Instant,
}

impl MonotonicClock {
    // The one place the world reads the wall clock.
    #[allow(clippy::disallowed_methods)]
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl WorldClock for MonotonicClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
}

/// A clock that moves only when told; clones share one time (a fake inbox
/// advances it by what its waits would have taken).
#[derive(Debug, Clone, Default)]
pub struct ManualClock(Rc<Cell<Duration>>);

impl ManualClock {
    pub fn advance(&self, by: Duration) {
        self.0.set(self.0.get() + by);
    }
}

impl WorldClock for ManualClock {
    fn now(&self) -> Duration {
        self.0.get()
    }
}
