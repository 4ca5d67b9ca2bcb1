//! Lock-step: an agent decides step k only once every living neighbour's
//! step-k beacon (or its channel's empty slot) is in, so every agent decides
//! from the same messages whatever order the processes ran in.

use super::{Flow, Pilot, SUSPECT_AFTER};
use crate::link::Event;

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
                return Ok(());
            }
            self.check_control()?;
            let stalled = match self.wait() {
                Event::Timeout => self.unsure || self.clock.since(waiting_since) >= SUSPECT_AFTER,
                // Read at the top of the loop.
                Event::Beacon | Event::Sensor | Event::Control | Event::PeerDied => false,
            };
            if stalled || self.peer_died {
                let dead = self.dead_among(&missing);
                self.mark_lost(&dead, step, "node dead");
            }
        }
    }
}
