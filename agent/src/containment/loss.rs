//! Leader (and follower) loss: shrink the formation to the survivors
//! (SPEC §7; the thesis proposes attribute change on loss but stops there).
//!
//! * A lost **front** leader (V-adjacent, M+1 or M+2) is replaced by the
//!   next living leader along the polygon, walking away from the other front
//!   vertex (clockwise from the front-right, counter-clockwise from the
//!   front-left). The replacement takes over the lost leader's role: its
//!   vertex, its attribute and its edges, so V keeps its two neighbours and
//!   the front width the chokepoint logic relies on. The replacement's own
//!   vertex and role are what the polygon loses.
//! * A lost rear leader or follower simply takes its role with it.
//! * Edges touching a lost role are dropped. If that leaves a leader without
//!   a path from V, or a follower without a path from a leader, then with
//!   [`Reattach::NearestLeader`] (the default) the agent gets one new edge,
//!   with the weight of its heaviest lost edge, from the surviving source
//!   nearest the lost neighbour's nominal place (a leader's vertex, a
//!   follower's rest point, V's origin): V or a leader with a path from V
//!   for a leader, a leader for a follower. With [`Reattach::Never`] it is
//!   an error.
//! * Survivors are renumbered compactly, keeping their order: followers
//!   1..M', leaders M'+1..M'+L', V = M'+L'+1.

use thiserror::Error;

use super::attribute::{Attribute, LeaderIndex, Role, Roster};
use super::formation::{Formation, FormationError};
use super::polygon::{Polygon, PolygonError, ScaleVector, Slot};
use super::topology::{Edge, Topology, TopologyError, reachable};

/// What to do for an agent cut off by a loss.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reattach {
    #[default]
    NearestLeader,
    Never,
}

#[derive(Debug, Error, PartialEq)]
pub enum LossError {
    #[error("alive has {got} entries, the swarm {expected} vehicles")]
    AliveLength { expected: usize, got: usize },
    #[error("only {remaining} leaders survive; a containment hull needs at least 3")]
    TooFewLeaders { remaining: usize },
    #[error("{agent} would have no path from {source_kind} after losing {lost}")]
    CutOff {
        agent: String,
        source_kind: &'static str,
        lost: String,
    },
    #[error("rebuilding the topology: {0}")]
    Topology(#[from] TopologyError),
    #[error("rebuilding the polygon: {0}")]
    Polygon(#[from] PolygonError),
    #[error("rebuilding the formation: {0}")]
    Formation(#[from] FormationError),
}

/// Old attribute -> new attribute, `None` for a lost vehicle.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Renumbering {
    new_of_old: Vec<Option<Attribute>>,
}

impl Renumbering {
    pub fn apply(&self, old: Attribute) -> Option<Attribute> {
        self.new_of_old.get(old.index()).copied().flatten()
    }

    /// `(old, new)` for every vehicle and V.
    pub fn pairs(&self) -> impl Iterator<Item = (Attribute, Option<Attribute>)> + '_ {
        self.new_of_old
            .iter()
            .enumerate()
            .map(|(k, &n)| (Attribute::from_index(k), n))
    }
}

/// The formation after a loss, and how vehicles were renumbered.
#[derive(Clone, Debug, PartialEq)]
pub struct Survivors {
    pub formation: Formation,
    pub renumbering: Renumbering,
    /// Edges added to reconnect cut-off agents (new numbering).
    pub reattached: Vec<Edge>,
}

/// [`shrink_to_survivors_with`] and [`Reattach::NearestLeader`]. `alive` is
/// indexed by attribute (entry 0 is attribute 1), one per vehicle.
pub fn shrink_to_survivors(formation: &Formation, alive: &[bool]) -> Result<Survivors, LossError> {
    shrink_to_survivors_with(formation, alive, Reattach::NearestLeader)
}

pub fn shrink_to_survivors_with(
    formation: &Formation,
    alive: &[bool],
    policy: Reattach,
) -> Result<Survivors, LossError> {
    let r = formation.roster();
    if alive.len() != r.vehicles() {
        return Err(LossError::AliveLength {
            expected: r.vehicles(),
            got: alive.len(),
        });
    }
    let remaining = r.leader_attributes().filter(|l| alive[l.index()]).count();
    if remaining < 3 {
        return Err(LossError::TooFewLeaders { remaining });
    }
    let holders = role_holders(formation, alive);
    let kept: Vec<bool> = (0..=r.vehicles())
        .map(|k| k == r.vehicles() || holders[k].is_some())
        .collect();
    let mut plan = Plan::new(formation, kept);
    plan.reconnect(policy)?;
    plan.build(&holders)
}

/// Which old vehicle plays each old role (indexed by role attribute).
fn role_holders(formation: &Formation, alive: &[bool]) -> Vec<Option<Attribute>> {
    let r = formation.roster();
    let mut holders: Vec<Option<Attribute>> = r
        .vehicle_attributes()
        .map(|a| alive[a.index()].then_some(a))
        .collect();
    let ring: Vec<Attribute> = formation
        .polygon()
        .slots()
        .iter()
        .map(|s| r.leader(s.leader))
        .collect();
    let n = ring.len();
    let clockwise: Vec<usize> = (2..n).rev().collect();
    let counter_clockwise: Vec<usize> = (2..n).collect();
    for (front, walk) in [(0, clockwise), (1, counter_clockwise)] {
        if holders[ring[front].index()].is_none() {
            let next = walk
                .into_iter()
                .find(|&k| holders[ring[k].index()].is_some());
            if let Some(k) = next {
                holders[ring[front].index()] = holders[ring[k].index()].take(); // promotion
            }
        }
    }
    holders
}

/// Old-numbered working state: which roles survive, edges, lost edges.
struct Plan<'f> {
    formation: &'f Formation,
    kept: Vec<bool>,
    edges: Vec<Edge>,
    lost: Vec<Edge>,
    added: Vec<Edge>,
}

impl<'f> Plan<'f> {
    fn new(formation: &'f Formation, kept: Vec<bool>) -> Self {
        let all = formation.topology().edges().iter().copied();
        let (edges, lost): (Vec<Edge>, Vec<Edge>) =
            all.partition(|e| kept[e.to.index()] && kept[e.from.index()]);
        let lost = lost.into_iter().filter(|e| kept[e.to.index()]).collect();
        Self {
            formation,
            kept,
            edges,
            lost,
            added: Vec::new(),
        }
    }

    fn roster(&self) -> Roster {
        self.formation.roster()
    }

    /// Kept agents without their required path, leaders first.
    fn cut_off(&self) -> Vec<Attribute> {
        let r = self.roster();
        let from_v = reachable(r, &self.edges, std::iter::once(r.virtual_leader()));
        let leaders = r.leader_attributes().filter(|l| self.kept[l.index()]);
        let from_l = reachable(r, &self.edges, leaders);
        let bad_l = r
            .leader_attributes()
            .filter(|l| self.kept[l.index()] && !from_v[l.index()]);
        let bad_f = r
            .follower_attributes()
            .filter(|f| self.kept[f.index()] && !from_l[f.index()]);
        bad_l.chain(bad_f).collect()
    }

    fn reconnect(&mut self, policy: Reattach) -> Result<(), LossError> {
        loop {
            let cut = self.cut_off();
            let Some(&first) = cut.first() else {
                return Ok(());
            };
            let fixable = cut
                .iter()
                .copied()
                .find(|a| self.lost.iter().any(|e| e.to == *a));
            match (policy, fixable) {
                (Reattach::NearestLeader, Some(agent)) => self.reattach(agent),
                _ => return Err(self.cut_error(first)),
            }
        }
    }

    fn cut_error(&self, agent: Attribute) -> LossError {
        let r = self.roster();
        let source_kind = if r.role(agent) == Some(Role::Follower) {
            "any leader"
        } else {
            "V"
        };
        let lost: Vec<String> = r
            .vehicle_attributes()
            .filter(|a| !self.kept[a.index()])
            .map(|a| r.label(a))
            .collect();
        LossError::CutOff {
            agent: r.label(agent),
            source_kind,
            lost: lost.join(", "),
        }
    }

    /// Replaces `agent`'s heaviest lost edge by one from the nearest source.
    fn reattach(&mut self, agent: Attribute) {
        let gone = self.lost.swap_remove(self.heaviest_lost(agent));
        let rest = self.formation.rest_positions(&ScaleVector::ONE);
        let distance = |a: &Attribute| (rest[a.index()] - rest[gone.from.index()]).norm();
        let nearest = self
            .sources_for(agent)
            .into_iter()
            .min_by(|a, b| distance(a).total_cmp(&distance(b)).then(a.cmp(b)))
            .expect("at least 3 leaders survive");
        let edge = Edge {
            to: agent,
            from: nearest,
            weight: gone.weight,
        };
        self.edges.push(edge);
        self.added.push(edge);
    }

    /// Index in `lost` of `agent`'s heaviest lost edge (ties: lowest `from`).
    fn heaviest_lost(&self, agent: Attribute) -> usize {
        let mut best: Option<usize> = None;
        for (k, e) in self.lost.iter().enumerate().filter(|(_, e)| e.to == agent) {
            let better = best.is_none_or(|b| {
                let b = &self.lost[b];
                e.weight > b.weight || (e.weight == b.weight && e.from < b.from)
            });
            if better {
                best = Some(k);
            }
        }
        best.expect("caller checked agent has a lost edge")
    }

    /// V or leaders reachable from V for a leader; kept leaders for a follower.
    fn sources_for(&self, agent: Attribute) -> Vec<Attribute> {
        let r = self.roster();
        let leaders = r.leader_attributes().filter(|l| self.kept[l.index()]);
        if r.role(agent) == Some(Role::Follower) {
            return leaders.collect();
        }
        let from_v = reachable(r, &self.edges, std::iter::once(r.virtual_leader()));
        std::iter::once(r.virtual_leader())
            .chain(leaders.filter(|l| from_v[l.index()] && *l != agent))
            .collect()
    }

    /// Renumbers and validates; `holders[role] = vehicle`.
    fn build(self, holders: &[Option<Attribute>]) -> Result<Survivors, LossError> {
        let r = self.roster();
        let mut new_role = vec![None; r.vehicles() + 1];
        let mut next = 0;
        for k in (0..=r.vehicles()).filter(|&k| self.kept[k]) {
            new_role[k] = Some(Attribute::from_index(next));
            next += 1;
        }
        let m = r
            .follower_attributes()
            .filter(|f| self.kept[f.index()])
            .count() as u16;
        let l = (next - 1) as u16 - m;
        let renumber = |e: &Edge| Edge {
            to: new_role[e.to.index()].unwrap(),
            from: new_role[e.from.index()].unwrap(),
            ..*e
        };
        let topology = Topology::new(m, l, self.edges.iter().map(renumber).collect())?;
        let polygon = self.polygon(&new_role, m)?;
        let mut new_of_old = vec![None; r.vehicles() + 1];
        for (role, holder) in holders.iter().enumerate() {
            if let Some(vehicle) = holder {
                new_of_old[vehicle.index()] = new_role[role];
            }
        }
        new_of_old[r.vehicles()] = new_role[r.vehicles()];
        Ok(Survivors {
            formation: Formation::new(topology, polygon)?,
            renumbering: Renumbering { new_of_old },
            reattached: self.added.iter().map(renumber).collect(),
        })
    }

    fn polygon(&self, new_role: &[Option<Attribute>], m: u16) -> Result<Polygon, PolygonError> {
        let r = self.roster();
        let slots = self.formation.polygon().slots().iter().filter_map(|s| {
            let new = new_role[r.leader(s.leader).index()]?;
            Some(Slot {
                leader: LeaderIndex(new.get() - m - 1),
                at: s.at,
            })
        });
        Polygon::new(slots.collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attr(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    fn dead(formation: &Formation, lost: &[u16]) -> Vec<bool> {
        formation
            .roster()
            .vehicle_attributes()
            .map(|a| !lost.contains(&a.get()))
            .collect()
    }

    fn renumbered(s: &Survivors) -> Vec<Option<u16>> {
        s.renumbering
            .pairs()
            .map(|(_, n)| n.map(Attribute::get))
            .collect()
    }

    #[test]
    fn nobody_lost_changes_nothing() {
        let f = Formation::thesis();
        let s = shrink_to_survivors(&f, &dead(&f, &[])).unwrap();
        assert_eq!(s.formation, f);
        assert!(s.reattached.is_empty());
    }

    #[test]
    fn rear_leader_lost() {
        let f = Formation::thesis();
        let s = shrink_to_survivors(&f, &dead(&f, &[7])).unwrap();
        assert_eq!(
            renumbered(&s),
            vec![
                Some(1),
                Some(2),
                Some(3),
                Some(4),
                Some(5),
                Some(6),
                None,
                Some(7),
                Some(8)
            ]
        );
        assert_eq!(s.formation.polygon().len(), 3);
        assert!(s.reattached.is_empty());
    }

    #[test]
    fn front_right_lost_is_replaced_by_the_leader_behind_it() {
        let f = Formation::thesis();
        let s = shrink_to_survivors(&f, &dead(&f, &[5])).unwrap();
        // L7 takes L5's role (new 5); L8 becomes 7; V becomes 8.
        assert_eq!(
            renumbered(&s),
            vec![
                Some(1),
                Some(2),
                Some(3),
                Some(4),
                None,
                Some(6),
                Some(5),
                Some(7),
                Some(8)
            ]
        );
        let front = s.formation.polygon().slots()[0];
        assert_eq!(front.at, f.polygon().slots()[0].at);
        let v = s.formation.roster().virtual_leader();
        assert!(
            s.formation
                .topology()
                .neighbours(attr(5))
                .iter()
                .any(|&(j, _)| j == v)
        );
    }

    #[test]
    fn front_left_lost_is_replaced_by_the_leader_behind_it() {
        let f = Formation::thesis();
        let s = shrink_to_survivors(&f, &dead(&f, &[6])).unwrap();
        assert_eq!(s.renumbering.apply(attr(8)), Some(attr(6)));
        assert_eq!(s.renumbering.apply(attr(7)), Some(attr(7)));
    }

    #[test]
    fn follower_lost() {
        let f = Formation::thesis();
        let s = shrink_to_survivors(&f, &dead(&f, &[2])).unwrap();
        assert_eq!(s.formation.roster(), Roster::new(3, 4).unwrap());
        assert_eq!(s.renumbering.apply(attr(5)), Some(attr(4)));
        assert_eq!(s.renumbering.apply(attr(9)), Some(attr(8)));
    }

    #[test]
    fn fewer_than_three_leaders_fail() {
        let f = Formation::thesis();
        let e = shrink_to_survivors(&f, &dead(&f, &[5, 8])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "only 2 leaders survive; a containment hull needs at least 3"
        );
        let e = shrink_to_survivors(&f, &[true; 3]).unwrap_err();
        assert_eq!(
            e,
            LossError::AliveLength {
                expected: 8,
                got: 3
            }
        );
    }

    /// F1 <- L3; F2 <- F1 only; triangle of leaders, L5 hears only L3.
    fn chain() -> Formation {
        let e = Edge::new;
        let edges = vec![
            e(1, 3, 0.3),
            e(2, 1, 0.2),
            e(3, 6, 0.2),
            e(4, 6, 0.2),
            e(3, 4, 0.1),
            e(4, 3, 0.1),
            e(5, 3, 0.1),
        ];
        let t = Topology::new(2, 3, edges).unwrap();
        Formation::new(t, Polygon::regular(3, 1.5, 0.8).unwrap()).unwrap()
    }

    #[test]
    fn cut_off_follower_fails_without_reattach() {
        let f = chain();
        let e = shrink_to_survivors_with(&f, &dead(&f, &[1]), Reattach::Never).unwrap_err();
        assert_eq!(
            e.to_string(),
            "F2 would have no path from any leader after losing F1"
        );
    }

    #[test]
    fn cut_off_follower_reattaches_to_nearest_leader() {
        let f = chain();
        let s = shrink_to_survivors(&f, &dead(&f, &[1])).unwrap();
        // F1 rested on L3 (its only neighbour); F2 (now F1) hears L3 (now L2).
        assert_eq!(s.reattached, vec![Edge::new(1, 2, 0.2)]);
    }

    #[test]
    fn losing_one_of_three_leaders_fails() {
        let f = chain();
        let e = shrink_to_survivors(&f, &dead(&f, &[3])).unwrap_err();
        assert_eq!(e, LossError::TooFewLeaders { remaining: 2 });
    }

    /// Square L3 (front-right), L4 (front-left), L5 (rear-left), L6
    /// (rear-right); L6 hears only L5.
    fn square_chain() -> Formation {
        let e = Edge::new;
        let edges = vec![
            e(1, 3, 0.3),
            e(2, 6, 0.3),
            e(3, 7, 0.2),
            e(4, 7, 0.2),
            e(3, 4, 0.1),
            e(4, 3, 0.1),
            e(5, 4, 0.2),
            e(6, 5, 0.15),
        ];
        let t = Topology::new(2, 4, edges).unwrap();
        Formation::new(t, Polygon::regular(4, 1.5, 0.8).unwrap()).unwrap()
    }

    #[test]
    fn cut_off_leader_reattaches_to_nearest_source() {
        let f = square_chain();
        let s = shrink_to_survivors(&f, &dead(&f, &[5])).unwrap();
        // L6 (now L5) lost its only edge, from the rear-left vertex; the
        // nearest source with a path from V is L4 at the front-left.
        assert_eq!(s.reattached, vec![Edge::new(5, 4, 0.15)]);
        let e = shrink_to_survivors_with(&f, &dead(&f, &[5]), Reattach::Never).unwrap_err();
        assert_eq!(
            e.to_string(),
            "L6 would have no path from V after losing L5"
        );
    }
}

#[cfg(test)]
mod dbg_tmp {
    use super::*;
    use crate::containment::scaling::{Clearance, ScalingLimits};
    #[test]
    fn dbg_print() {
        let f = Formation::thesis();
        for lost in [vec![5u16], vec![2], vec![6], vec![7]] {
            let alive: Vec<bool> = f
                .roster()
                .vehicle_attributes()
                .map(|a| !lost.contains(&a.get()))
                .collect();
            let s = shrink_to_survivors(&f, &alive).unwrap();
            let rest = s.formation.rest_positions(&ScaleVector::ONE);
            println!(
                "lost {lost:?}: rest {:?}",
                rest.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>()
            );
            println!(
                "edges {:?}",
                s.formation
                    .topology()
                    .edges()
                    .iter()
                    .map(|e| (e.to.get(), e.from.get(), e.weight))
                    .collect::<Vec<_>>()
            );
            let c = Clearance {
                radius_m: 0.15,
                separation_margin_m: 0.1,
                wall_margin_m: 0.35,
            };
            let lim = ScalingLimits::new(&s.formation, c);
            println!(
                "min lat {} needed {}",
                lim.min_lateral(),
                lim.needed_width_m()
            );
        }
        let c = Clearance {
            radius_m: 0.15,
            separation_margin_m: 0.1,
            wall_margin_m: 0.35,
        };
        let lim = ScalingLimits::new(&f, c);
        println!(
            "thesis min lat {} needed {}",
            lim.min_lateral(),
            lim.needed_width_m()
        );
        let rest = f.rest_positions(&ScaleVector::ONE);
        println!(
            "thesis rest {:?}",
            rest.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>()
        );
    }
}
