//! Attribute numbers and their (re-)assignment (thesis 4.1, listing A.2).

use std::collections::BTreeMap;
use std::num::NonZeroU32;

use nalgebra::Vector3;

/// A vehicle's attribute number: 1 is the leader, 2..N the followers (LOS).
/// Never 0: an unassigned vehicle has no `LosAttribute` at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct LosAttribute(NonZeroU32);

impl LosAttribute {
    pub const LEADER: LosAttribute = LosAttribute(NonZeroU32::MIN);

    pub fn new(n: u32) -> Option<Self> {
        NonZeroU32::new(n).map(Self)
    }

    pub fn get(self) -> u32 {
        self.0.get()
    }

    pub fn is_leader(self) -> bool {
        self == Self::LEADER
    }
}

/// Who has which attribute: vehicle id -> attribute. Its leader and digest
/// are asked every step and change only with the map, so they are kept
/// beside it: each is a pass over the whole swarm's attributes, which made a
/// vehicle's step grow with the swarm.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Assignment {
    map: BTreeMap<u32, LosAttribute>,
    leader: Option<u32>,
    digest: u64,
}

impl Default for Assignment {
    fn default() -> Self {
        Self::of_map(BTreeMap::new())
    }
}

impl Assignment {
    fn of_map(map: BTreeMap<u32, LosAttribute>) -> Self {
        let leader = holder(&map, LosAttribute::LEADER);
        let digest = shared::digest::assignment(map.iter().map(|(id, a)| (*id, a.get())));
        Self {
            map,
            leader,
            digest,
        }
    }

    pub fn of(&self, id: u32) -> Option<LosAttribute> {
        self.map.get(&id).copied()
    }

    /// The vehicle holding `a`.
    pub fn holder(&self, a: LosAttribute) -> Option<u32> {
        holder(&self.map, a)
    }

    pub fn leader(&self) -> Option<u32> {
        self.leader
    }

    pub fn len(&self) -> usize {
        self.map.len()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    pub fn iter(&self) -> impl Iterator<Item = (u32, LosAttribute)> + '_ {
        self.map.iter().map(|(id, a)| (*id, *a))
    }

    /// An assignment given before take-off (`[[vehicles]] attribute`).
    pub fn fixed(attributes: impl IntoIterator<Item = (u32, LosAttribute)>) -> Self {
        Self::of_map(attributes.into_iter().collect())
    }

    /// The assignment after `lost` left the swarm: a lost follower's slot
    /// stays empty and nobody moves up; a lost leader is replaced by the
    /// follower that outranks every other (the highest attribute: the one
    /// nearest the goal at the last ranking, listing A.2). Every survivor
    /// keeps its rank relative to every other, so avoidance priorities
    /// (eq. 3.15) never conflict while survivors notice the loss at
    /// different times (real time), and the result depends only on the old
    /// assignment and who was lost: every agent computes the same one.
    pub fn without(&self, lost: &[u32]) -> Assignment {
        let mut kept: BTreeMap<u32, LosAttribute> = self
            .map
            .iter()
            .filter(|(id, _)| !lost.contains(id))
            .map(|(id, a)| (*id, *a))
            .collect();
        let leaderless = !kept.values().any(|a| a.is_leader());
        let heir = kept.iter().max_by_key(|(_, a)| **a).map(|(id, _)| *id);
        if let (true, Some(heir)) = (leaderless, heir) {
            kept.insert(heir, LosAttribute::LEADER);
        }
        Self::of_map(kept)
    }

    /// The follower at the tail: the lowest attribute above the leader's
    /// (attribute 2 until that vehicle is lost, thesis 4.2).
    pub fn tail(&self) -> Option<u32> {
        self.iter()
            .filter(|(_, a)| !a.is_leader())
            .min_by_key(|(_, a)| *a)
            .map(|(id, _)| id)
    }

    /// A digest of the whole assignment: agents that agree carry equal
    /// ones ([`shared::digest`]).
    pub fn digest(&self) -> u64 {
        self.digest
    }
}

/// The vehicle holding `a` in `map`.
fn holder(map: &BTreeMap<u32, LosAttribute>, a: LosAttribute) -> Option<u32> {
    map.iter().find(|(_, x)| **x == a).map(|(id, _)| *id)
}

/// Assigns attributes by distance to `goal` (listing A.2): the nearest
/// becomes 1 (leader), the rest N, N−1, ..., 2 in order of increasing
/// distance, so the farthest is 2. Ties break by id, so every agent that
/// knows the same positions computes the same assignment.
pub(crate) fn assign_by_distance(
    positions: &[(u32, Vector3<f64>)],
    goal: &Vector3<f64>,
) -> Assignment {
    let mut order: Vec<(f64, u32)> = positions
        .iter()
        .map(|(id, p)| ((goal - p).norm(), *id))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let n = order.len() as u32;
    let map = order
        .iter()
        .enumerate()
        .map(|(rank, (_, id))| {
            let a = if rank == 0 { 1 } else { n + 1 - rank as u32 };
            (*id, LosAttribute::new(a).expect("attributes start at 1"))
        })
        .collect();
    Assignment::of_map(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64) -> Vector3<f64> {
        Vector3::new(x, 0.0, 0.0)
    }

    #[test]
    fn nearest_leads_and_farthest_is_two() {
        // Distances to the goal at x = 10: id 0 -> 10, 1 -> 1, 2 -> 5, 3 -> 8.
        let p = [(0, at(0.0)), (1, at(9.0)), (2, at(5.0)), (3, at(2.0))];
        let a = assign_by_distance(&p, &at(10.0));
        assert_eq!(a.of(1), LosAttribute::new(1));
        assert_eq!(a.of(2), LosAttribute::new(4));
        assert_eq!(a.of(3), LosAttribute::new(3));
        assert_eq!(a.of(0), LosAttribute::new(2));
        assert_eq!(a.leader(), Some(1));
    }

    #[test]
    fn ties_break_by_id_whatever_the_input_order() {
        let p = [(7, at(1.0)), (3, at(-1.0)), (5, at(1.0))];
        let q = [(5, at(1.0)), (7, at(1.0)), (3, at(-1.0))];
        let g = Vector3::new(0.0, 5.0, 0.0);
        let a = assign_by_distance(&p, &g);
        assert_eq!(a, assign_by_distance(&q, &g));
        assert_eq!(a.digest(), assign_by_distance(&q, &g).digest());
        assert_eq!(a.leader(), Some(3));
    }

    #[test]
    fn any_n_from_2_to_64_gives_each_attribute_once() {
        for n in 2..=64u32 {
            let p: Vec<_> = (0..n)
                .map(|i| {
                    (
                        i,
                        Vector3::new((i * 37 % 11) as f64, (i * 13 % 7) as f64, 0.0),
                    )
                })
                .collect();
            let a = assign_by_distance(&p, &Vector3::new(3.0, 40.0, 0.0));
            let mut attrs: Vec<u32> = a.iter().map(|(_, x)| x.get()).collect();
            attrs.sort_unstable();
            assert_eq!(attrs, (1..=n).collect::<Vec<_>>(), "n = {n}");
        }
    }

    fn ranks(a: &Assignment) -> Vec<(u32, u32)> {
        a.iter().map(|(id, x)| (id, x.get())).collect()
    }

    #[test]
    fn a_lost_follower_leaves_its_slot_empty() {
        let a = Assignment::fixed((0..5).map(|i| (i, LosAttribute::new(i + 1).unwrap())));
        assert_eq!(
            ranks(&a.without(&[2])),
            vec![(0, 1), (1, 2), (3, 4), (4, 5)]
        );
        assert_eq!(
            a.without(&[1]).tail(),
            Some(2),
            "the next follower is the tail"
        );
    }

    #[test]
    fn a_lost_leader_is_replaced_by_the_highest_follower_and_nobody_else_moves() {
        let a = Assignment::fixed(
            [(0, 1), (1, 5), (2, 4), (3, 3), (4, 2)]
                .map(|(i, x)| (i, LosAttribute::new(x).unwrap())),
        );
        let b = a.without(&[0]);
        assert_eq!(ranks(&b), vec![(1, 1), (2, 4), (3, 3), (4, 2)]);
        // Order of survivors by priority (leader first, then higher numbers)
        // is the same before and after.
        let priority = |x: &Assignment| {
            let mut v: Vec<(u32, u32)> = x
                .iter()
                .map(|(id, a)| (if a.is_leader() { u32::MAX } else { a.get() }, id))
                .collect();
            v.sort_unstable();
            v.into_iter()
                .map(|(_, id)| id)
                .filter(|id| *id != 0)
                .collect::<Vec<_>>()
        };
        assert_eq!(priority(&a), priority(&b));
        // Losing the leader and a follower at once: same rule.
        assert_eq!(ranks(&a.without(&[0, 1])), vec![(2, 1), (3, 3), (4, 2)]);
        assert!(a.without(&[0, 1, 2, 3, 4]).is_empty());
    }

    #[test]
    fn attribute_zero_does_not_exist() {
        assert!(LosAttribute::new(0).is_none());
        assert!(LosAttribute::new(1).unwrap().is_leader());
    }
}
