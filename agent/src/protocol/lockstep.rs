//! Lock-step: an agent decides step k only once every living neighbour's
//! step-k beacon (or its channel's empty slot) is in, so every agent decides
//! from the same messages whatever order the processes ran in. It tells its
//! link how many beacons it needs ([`Link::expect_beacons`]), so the last of
//! them wakes it once instead of each one waking it (`runtime::step_board`).
//!
//! [`Link::expect_beacons`]: crate::link::Link::expect_beacons

use super::{Flow, Pilot};
use runtime::ipc::SUSPECT_AFTER;

impl Pilot<'_> {
    /// Waits for every living neighbour's beacon of `step`. Slow is not
    /// dead: only a signalled death, or a neighbour that keeps us waiting
    /// past [`SUSPECT_AFTER`], is looked into, and a dead one is lost.
    pub(super) fn lockstep_round(&mut self, step: u64) -> Flow<()> {
        let waiting_since = self.clock.now();
        loop {
            self.take_beacons();
            let missing = self.neighbours.missing(step);
            if missing.is_empty() {
                // Our command of this step is not sent yet, so no neighbour
                // can send its next beacon before this is known.
                self.expect_beacons(step + 1);
                return Ok(());
            }
            self.check_control()?;
            let stalled = match self.wait() {
                None => self.clock.since(waiting_since) >= SUSPECT_AFTER,
                // Read at the top of the loop.
                Some(_) => false,
            };
            if stalled || self.peer_died {
                let dead = self.dead_among(&missing);
                self.mark_lost(&dead, step, "node dead");
                if !dead.is_empty() {
                    // The survivors' last beacon may be in already and have
                    // rung no one: the loop reads them again.
                    self.expect_beacons(step);
                }
            }
        }
    }

    /// Tells the link how many beacons of `step` to wait for: one from
    /// every neighbour not lost.
    pub(super) fn expect_beacons(&mut self, step: u64) {
        let n = &self.neighbours;
        let living = n.expected().filter(|j| !n.is_lost(*j)).count();
        self.link.expect_beacons(step, living as u32);
    }
}
