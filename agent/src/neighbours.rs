//! What an agent knows of its neighbours: their latest sane beacon, and
//! which of them are lost.

use std::collections::{BTreeMap, BTreeSet};

use shared::msg::Beacon;

#[derive(Debug, Default)]
pub struct Neighbours {
    /// Who this agent hears, by the communication graph.
    expected: BTreeSet<u32>,
    latest: BTreeMap<u32, Beacon>,
    lost: BTreeSet<u32>,
    max_attribute: u32,
    /// Beacons discarded as insane (non-finite, bad attribute, old step).
    pub discarded: u64,
}

impl Neighbours {
    pub fn new(expected: impl IntoIterator<Item = u32>, max_attribute: u32) -> Self {
        Self {
            expected: expected.into_iter().collect(),
            max_attribute,
            ..Default::default()
        }
    }

    /// Takes in a beacon; insane or stale ones are counted and dropped.
    pub fn accept(&mut self, b: Beacon) {
        let known = self.expected.contains(&b.id);
        let newer = self
            .latest
            .get(&b.id)
            .is_none_or(|old| b.stamp.step >= old.stamp.step);
        if !known || !newer || !b.is_sane(self.max_attribute) {
            self.discarded += 1;
            tracing::warn!(from = b.id, step = b.stamp.step, "discarded a beacon");
            return;
        }
        self.latest.insert(b.id, b);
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
            .filter(|id| self.latest.get(id).is_none_or(|b| b.stamp.step < step))
            .copied()
            .collect()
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
        n.accept(beacon(1, 5));
        n.accept(beacon(2, 4));
        assert_eq!(n.missing(5), vec![2, 3]);
        assert!(n.mark_lost(3));
        assert!(!n.mark_lost(3));
        n.accept(beacon(2, 5));
        assert!(n.missing(5).is_empty());
    }

    #[test]
    fn strangers_stale_and_nan_beacons_are_discarded() {
        let mut n = Neighbours::new([1], 4);
        n.accept(beacon(9, 1));
        n.accept(beacon(1, 3));
        n.accept(beacon(1, 2));
        let mut bad = beacon(1, 4);
        bad.position[0] = f64::NAN;
        n.accept(bad);
        assert_eq!(n.discarded, 3);
        assert_eq!(n.get(1).unwrap().stamp.step, 3);
    }
}
