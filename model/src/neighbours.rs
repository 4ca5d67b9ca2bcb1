//! What an agent knows of its neighbours: their latest sane beacon, and
//! which of them are lost.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// Steps of beacons kept per neighbour for decisions that every agent must
/// take from the same step's beacons ([`Neighbours::at`]).
pub const HISTORY_STEPS: usize = 32;

use shared::msg::{Beacon, BeaconFlags};

#[derive(Debug, Default)]
pub struct Neighbours {
    /// Who this agent hears, by the communication graph.
    expected: BTreeSet<u32>,
    latest: BTreeMap<u32, Beacon>,
    /// The last [`HISTORY_STEPS`] sane beacons of each neighbour, oldest
    /// first.
    recent: BTreeMap<u32, VecDeque<Beacon>>,
    /// Newest step each neighbour's channel has delivered something for
    /// (a beacon, a discarded one, or a lock-step "dropped" slot).
    slots: BTreeMap<u32, u64>,
    lost: BTreeSet<u32>,
    max_attribute: u32,
    /// Beacons discarded as unfit: non-finite numbers, attribute out of
    /// range, a step that has not begun, an id that is not its channel's.
    pub discarded: u64,
    /// Beacons lost on the channel (lock-step channel faults).
    pub dropped: u64,
}

impl Neighbours {
    pub fn new(expected: impl IntoIterator<Item = u32>, max_attribute: u32) -> Self {
        Self {
            expected: expected.into_iter().collect(),
            max_attribute,
            ..Default::default()
        }
    }

    /// Takes in beacon `b` that came on neighbour `from`'s channel while we
    /// are at step `now`. Unfit ones are counted and never acted on.
    pub fn accept(&mut self, from: u32, b: Beacon, now: u64) {
        // A stranger's channel, another's id, or flags never defined:
        // nothing in it is believed, not even a `DROPPED` slot or a sign-off.
        if !self.of_its_channel(from, &b) {
            self.discarded += 1;
            tracing::warn!(from, id = b.id, "discarded a beacon not of its channel");
            return;
        }
        // Whatever step it carries: the sender will say nothing more.
        if b.flags.contains(BeaconFlags::SIGNING_OFF) {
            self.signed_off(from, b.stamp.step);
            return;
        }
        let step = b.stamp.step;
        if step <= now {
            let slot = self.slots.entry(from).or_insert(step);
            *slot = (*slot).max(step);
        }
        if b.flags.contains(BeaconFlags::DROPPED) {
            self.dropped += 1;
            return;
        }
        let newer = self
            .latest
            .get(&from)
            .is_none_or(|old| step >= old.stamp.step);
        if step > now || !newer || !b.is_sane(self.max_attribute) {
            self.discarded += 1;
            tracing::warn!(from, step, now, "discarded an unfit beacon");
            return;
        }
        self.keep(from, b);
    }

    fn signed_off(&mut self, from: u32, step: u64) {
        if self.mark_lost(from) {
            tracing::warn!(neighbour = from, step, "neighbour signed off");
        }
    }

    /// Whether `b` came from an expected neighbour, under its own id, with
    /// defined flags only.
    fn of_its_channel(&self, from: u32, b: &Beacon) -> bool {
        self.expected.contains(&from)
            && b.id == from
            && BeaconFlags::from_bits(b.flags.bits()).is_some()
    }

    /// Holds fit beacon `b` as `from`'s latest and in its recent history.
    fn keep(&mut self, from: u32, b: Beacon) {
        self.latest.insert(from, b);
        let recent = self.recent.entry(from).or_default();
        if recent.len() == HISTORY_STEPS {
            recent.pop_front();
        }
        recent.push_back(b);
    }

    /// Living neighbour `id`'s earliest beacon of `step` or later, if held:
    /// the same message for every receiver (a neighbour that skipped `step`
    /// is represented by its next one).
    pub fn at(&self, id: u32, step: u64) -> Option<&Beacon> {
        if self.lost.contains(&id) {
            return None;
        }
        let recent = self.recent.get(&id)?;
        // Evicted: the earliest one held need not be the earliest sent.
        if recent.len() == HISTORY_STEPS && recent.front()?.stamp.step > step {
            return None;
        }
        recent.iter().find(|b| b.stamp.step >= step)
    }

    /// Marks `id` lost; returns whether it was news.
    pub fn mark_lost(&mut self, id: u32) -> bool {
        self.latest.remove(&id);
        self.expected.contains(&id) && self.lost.insert(id)
    }

    pub fn is_lost(&self, id: u32) -> bool {
        self.lost.contains(&id)
    }

    /// Neighbours still alive whose beacon for `step` has not arrived.
    pub fn missing(&self, step: u64) -> Vec<u32> {
        self.expected
            .iter()
            .filter(|id| !self.lost.contains(id))
            .filter(|id| self.slots.get(id).is_none_or(|s| *s < step))
            .copied()
            .collect()
    }

    /// Whether every expected neighbour has been heard at least once or is
    /// known to be lost: before that, a method deciding for the swarm would
    /// rank itself among too few vehicles, and take the unheard ones for
    /// obstacles.
    pub fn all_heard(&self) -> bool {
        self.expected
            .iter()
            .all(|id| self.lost.contains(id) || self.latest.contains_key(id))
    }

    /// The latest beacon of every living neighbour.
    pub fn alive(&self) -> impl Iterator<Item = &Beacon> {
        self.latest.values().filter(|b| !self.lost.contains(&b.id))
    }

    pub fn get(&self, id: u32) -> Option<&Beacon> {
        self.latest.get(&id).filter(|_| !self.lost.contains(&id))
    }

    pub fn expected(&self) -> impl Iterator<Item = u32> + '_ {
        self.expected.iter().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::msg::Stamp;

    fn beacon(id: u32, step: u64) -> Beacon {
        Beacon {
            id,
            stamp: Stamp { step, sent_ns: 0 },
            attribute: 1,
            ..Default::default()
        }
    }

    #[test]
    fn waits_for_every_living_neighbour_of_the_step() {
        let mut n = Neighbours::new([1, 2, 3], 4);
        n.accept(1, beacon(1, 5), 5);
        n.accept(2, beacon(2, 4), 5);
        assert_eq!(n.missing(5), vec![2, 3]);
        assert!(n.mark_lost(3));
        assert!(!n.mark_lost(3));
        n.accept(2, beacon(2, 5), 5);
        assert!(n.missing(5).is_empty());
    }

    #[test]
    fn a_dropped_slot_counts_as_heard_but_keeps_the_last_good_beacon() {
        let mut n = Neighbours::new([1], 4);
        n.accept(1, beacon(1, 3), 3);
        let mut lost = beacon(1, 4);
        lost.flags = BeaconFlags::DROPPED;
        n.accept(1, lost, 4);
        assert!(n.missing(4).is_empty());
        assert_eq!(n.get(1).unwrap().stamp.step, 3);
        assert_eq!(n.dropped, 1);
    }

    #[test]
    fn a_neighbour_that_signs_off_is_lost_at_once_even_a_step_ahead() {
        let mut n = Neighbours::new([1, 2], 4);
        n.accept(1, beacon(1, 3), 3);
        let mut bye = beacon(1, 4);
        bye.flags = BeaconFlags::SIGNING_OFF;
        n.accept(1, bye, 3);
        assert!(n.is_lost(1) && n.get(1).is_none());
        assert_eq!(n.missing(3), vec![2]);
        // An impostor cannot sign another vehicle off.
        let mut forged = beacon(1, 3);
        forged.flags = BeaconFlags::SIGNING_OFF;
        n.accept(2, forged, 3);
        assert!(!n.is_lost(2));
    }

    #[test]
    fn beacons_of_a_past_step_are_held_for_a_while() {
        let mut n = Neighbours::new([1], 4);
        for step in 0..40 {
            n.accept(1, beacon(1, step), step);
        }
        assert_eq!(n.at(1, 39).unwrap().stamp.step, 39);
        assert_eq!(n.at(1, 40 - HISTORY_STEPS as u64).unwrap().stamp.step, 8);
        assert!(n.at(1, 7).is_none(), "older than the history");
        assert!(n.at(1, 40).is_none(), "not heard yet");
        n.accept(1, beacon(1, 42), 42);
        assert_eq!(n.at(1, 40).unwrap().stamp.step, 42, "step 40 was skipped");
        n.mark_lost(1);
        assert!(n.at(1, 39).is_none());
    }

    #[test]
    fn all_heard_once_each_is_heard_or_lost() {
        let mut n = Neighbours::new([1, 2], 4);
        assert!(!n.all_heard());
        n.accept(1, beacon(1, 0), 0);
        assert!(!n.all_heard());
        n.mark_lost(2);
        assert!(n.all_heard());
    }

    #[test]
    fn strangers_stale_future_nan_and_impostor_beacons_are_discarded() {
        let mut n = Neighbours::new([1, 2], 4);
        n.accept(9, beacon(9, 1), 3);
        n.accept(1, beacon(1, 3), 3);
        n.accept(1, beacon(1, 2), 3);
        n.accept(1, beacon(1, 7), 3);
        n.accept(2, beacon(1, 3), 3);
        let mut bad = beacon(1, 3);
        bad.position[0] = f64::NAN;
        n.accept(1, bad, 3);
        let mut out_of_range = beacon(1, 3);
        out_of_range.attribute = 5;
        n.accept(1, out_of_range, 3);
        assert_eq!(n.discarded, 6, "the stranger's too");
        assert_eq!(n.get(1).unwrap().stamp.step, 3);
        assert!(n.get(2).is_none());
    }
}
