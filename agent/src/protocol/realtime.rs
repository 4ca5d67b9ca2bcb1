//! Real time: an agent is woken by its vehicle's state. Without a beacon
//! round (LOS) it decides on the freshest beacon of each neighbour it holds
//! then (sent a step ago, or this step by a neighbour that ran first), as on
//! a radio nobody waits for: no beacon rings anyone, so a step costs one
//! wake-up. With one (containment) it waits, after its own beacon, for its
//! neighbours' beacons of the step, woken once by the last of them (the step
//! board counts them), and decides on what it has when the round is over.
//! Silence is lateness, never loss: a neighbour is lost only when its
//! process is gone (its beacon topic orphaned, read from shared memory once
//! a second for the late ones and at once after a signalled death). On a
//! machine too slow for the swarm every process is late; declaring the late
//! lost would re-plan the swarm around vehicles that still fly. Stale
//! beacons are the failsafe's business ([`model::failsafe`]).

use super::Pilot;

impl Pilot<'_> {
    /// Takes in the beacons that arrived (waiting out the beacon round for
    /// the step's, if the method has one), then settles who is lost.
    pub(super) fn realtime_round(&mut self, step: u64) {
        let Some(round) = self.cfg.beacon_round else {
            self.take_beacons();
            self.lose_the_dead(step);
            return;
        };
        let until = self.clock.now() + round;
        loop {
            self.take_beacons();
            let missing = self.neighbours.missing(step);
            let left = until.saturating_duration_since(self.clock.now());
            if missing.is_empty() || left.is_zero() {
                break;
            }
            // The last beacon of the step rings; whatever rang (or
            // nothing), the loop reads the beacons again.
            self.link.wait(left);
        }
        self.lose_the_dead(step);
        self.expect_beacons(step + 1);
    }

    /// Marks lost the dead among the neighbours that are late or, after a
    /// signalled death, among all.
    fn lose_the_dead(&mut self, step: u64) {
        // A neighbour that missed a beacon may be dead, and after a
        // signalled death any may be: its orphaned topic says so at once.
        let signalled = self.peer_died;
        let suspects: Vec<u32> = self
            .neighbours
            .expected()
            .filter(|j| !self.neighbours.is_lost(*j))
            .filter(|j| {
                signalled
                    || self
                        .heard_at
                        .get(j)
                        .is_some_and(|t| self.clock.since(*t) > self.cfg.late_after)
            })
            .collect();
        let dead = self.dead_among(&suspects);
        self.mark_lost(&dead, step, "process gone");
        if !dead.is_empty() {
            self.death_heard = None;
        }
        if signalled && dead.is_empty() && !suspects.is_empty() {
            // The death rang before its clean-up reached the beacon topic
            // (or it was not a neighbour's): look again next step, for a
            // little while.
            self.recheck_death();
        }
    }
}
