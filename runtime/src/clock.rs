//! The time a process's loop reads, passed in rather than taken from the
//! system: the agent's step protocol and the world's stepper fly on the
//! [`WallClock`], their unit tests on a [`FakeClock`] they advance (through
//! the fake link's or fake ports' waits), so the same code runs live and
//! under test.

use std::cell::Cell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// What a loop needs of time: the present instant. Waiting is the seam's
/// job (the agent's link, the world's ports), which lets a fake seam
/// advance a fake clock.
pub trait Clock {
    fn now(&self) -> Instant;

    /// Time passed since `then` (zero if `then` is ahead).
    fn since(&self, then: Instant) -> Duration {
        self.now().saturating_duration_since(then)
    }
}

/// The system's monotonic clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct WallClock;

impl Clock for WallClock {
    // The one place a process's loop reads the wall clock.
    #[allow(clippy::disallowed_methods)]
    fn now(&self) -> Instant {
        Instant::now()
    }
}

/// A clock that moves only when told to. Clones share the same time, so a
/// test and a fake link can hold one each.
#[derive(Debug, Clone)]
pub struct FakeClock {
    now: Rc<Cell<Instant>>,
}

impl Default for FakeClock {
    // Any origin will do: the fake moves only when told.
    #[allow(clippy::disallowed_methods)]
    fn default() -> Self {
        Self {
            now: Rc::new(Cell::new(Instant::now())),
        }
    }
}

impl FakeClock {
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves time forward by `d`.
    pub fn advance(&self, d: Duration) {
        self.now.set(self.now.get() + d);
    }

    /// Moves time forward to `t`, if it lies ahead.
    pub fn advance_to(&self, t: Instant) {
        self.now.set(self.now.get().max(t));
    }
}

impl Clock for FakeClock {
    fn now(&self) -> Instant {
        self.now.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fake_clock_moves_only_when_advanced_and_clones_share_it() {
        let c = FakeClock::new();
        let t0 = c.now();
        let other = c.clone();
        other.advance(Duration::from_millis(30));
        assert_eq!(c.since(t0), Duration::from_millis(30));
        c.advance_to(t0);
        assert_eq!(c.since(t0), Duration::from_millis(30), "never backwards");
    }
}
