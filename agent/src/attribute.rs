//! Attribute numbers and their (re-)assignment (thesis 4.1, listing A.2).

use std::collections::BTreeMap;
use std::hash::{Hash, Hasher};
use std::num::NonZeroU32;

use nalgebra::Vector3;

/// A vehicle's attribute number: 1 is the leader, 2..N the followers (LOS).
/// Never 0: an unassigned vehicle has no `Attribute` at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Attribute(NonZeroU32);

impl Attribute {
    pub const LEADER: Attribute = Attribute(NonZeroU32::MIN);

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

/// Who has which attribute: vehicle id -> attribute.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Assignment(BTreeMap<u32, Attribute>);

impl Assignment {
    pub fn of(&self, id: u32) -> Option<Attribute> {
        self.0.get(&id).copied()
    }

    /// The vehicle holding `a`.
    pub fn holder(&self, a: Attribute) -> Option<u32> {
        self.0.iter().find(|(_, x)| **x == a).map(|(id, _)| *id)
    }

    pub fn leader(&self) -> Option<u32> {
        self.holder(Attribute::LEADER)
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn iter(&self) -> impl Iterator<Item = (u32, Attribute)> + '_ {
        self.0.iter().map(|(id, a)| (*id, *a))
    }

    /// An assignment given before take-off (`[[vehicles]] attribute`).
    pub fn fixed(attributes: impl IntoIterator<Item = (u32, Attribute)>) -> Self {
        Self(attributes.into_iter().collect())
    }

    /// A digest of the whole assignment: agents that agree carry equal ones.
    pub fn digest(&self) -> u64 {
        let mut h = std::hash::DefaultHasher::new();
        self.0.hash(&mut h);
        h.finish()
    }
}

/// Assigns attributes by distance to `goal` (listing A.2): the nearest
/// becomes 1 (leader), the rest N, N−1, ..., 2 in order of increasing
/// distance, so the farthest is 2. Ties break by id, so every agent that
/// knows the same positions computes the same assignment.
pub fn assign_by_distance(positions: &[(u32, Vector3<f64>)], goal: &Vector3<f64>) -> Assignment {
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
            (*id, Attribute::new(a).expect("attributes start at 1"))
        })
        .collect();
    Assignment(map)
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
        assert_eq!(a.of(1), Attribute::new(1));
        assert_eq!(a.of(2), Attribute::new(4));
        assert_eq!(a.of(3), Attribute::new(3));
        assert_eq!(a.of(0), Attribute::new(2));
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

    #[test]
    fn attribute_zero_does_not_exist() {
        assert!(Attribute::new(0).is_none());
        assert!(Attribute::new(1).unwrap().is_leader());
    }
}
