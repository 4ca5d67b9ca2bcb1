//! Real time: after its own beacon an agent gives its neighbours one beacon
//! round to be heard, then decides on what it has. A neighbour silent for
//! `lost_after` is lost; one merely late is kept, and its node's liveness
//! asked about.

use super::Pilot;

impl Pilot<'_> {
    /// Takes in what arrives within the beacon round of `step` (ending early
    /// once every living neighbour's beacon of `step` is in), then settles
    /// who is lost.
    pub(super) fn realtime_round(&mut self, step: u64) {
        let until = self.clock.now() + self.cfg.beacon_round;
        loop {
            self.take_beacons();
            let missing = self.neighbours.missing(step);
            let left = until.saturating_duration_since(self.clock.now());
            if missing.is_empty() || left.is_zero() {
                break;
            }
            // Whatever rang (or nothing), the loop reads the beacons again.
            self.link.wait(left);
        }
        self.lose_the_silent(step);
    }

    /// Marks lost the neighbours silent for `lost_after`, and those late
    /// whose node is dead.
    fn lose_the_silent(&mut self, step: u64) {
        let silent: Vec<u32> = self
            .neighbours
            .expected()
            .filter(|j| {
                self.heard_at
                    .get(j)
                    .is_none_or(|t| self.clock.since(*t) > self.cfg.lost_after)
            })
            .collect();
        self.mark_lost(&silent, step, "beacon silent");
        // A neighbour that missed a beacon may be dead: iceoryx2 knows at
        // once, without waiting for the silence timeout.
        let late: Vec<u32> = self
            .neighbours
            .expected()
            .filter(|j| !self.neighbours.is_lost(*j))
            .filter(|j| {
                self.heard_at
                    .get(j)
                    .is_some_and(|t| self.clock.since(*t) > self.cfg.late_after)
            })
            .collect();
        let dead = self.dead_among(&late);
        self.mark_lost(&dead, step, "node dead");
    }
}
