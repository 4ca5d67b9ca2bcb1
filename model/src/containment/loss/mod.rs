//! Leader (and follower) loss: shrink the formation to the survivors
//! (docs/algorithms.md §7; the thesis proposes attribute change on loss but stops there).
//!
//! * A lost **front** leader (V-adjacent, M+1 or M+2) is replaced by the
//!   next living leader along the polygon, walking away from the other front
//!   vertex (clockwise from the front-right, counter-clockwise from the
//!   front-left). The replacement takes over the lost leader's role: its
//!   vertex, its attribute and its edges, so V keeps its two neighbours and
//!   the front width the chokepoint logic relies on. The replacement's own
//!   vertex and role are what the polygon loses.
//! * A lost rear leader or follower simply takes its role with it.
//! * Edges touching a lost role are dropped. With [`Reattach::NearestLeader`]
//!   (the default) each lost edge into a leader is first redirected to the
//!   surviving leader nearest the lost source's vertex, so a leader keeps
//!   its pulls from the same sides (in the thesis topology the rear leader
//!   left of a lost rear-right one would otherwise follow the front-left
//!   leader alone and swing across the swarm whenever the width changes).
//!   If an agent is still without its path (a leader from V, a follower
//!   from a leader), it gets one new edge, with the weight of its heaviest
//!   lost edge, from the surviving source nearest the lost neighbour's
//!   nominal place (a leader's vertex, a follower's rest point, V's
//!   origin): V or a leader with a path from V for a leader, a leader for a
//!   follower. With [`Reattach::Never`] nothing is redirected and a cut-off
//!   agent is an error.
//! * Survivors are renumbered compactly, keeping their order: followers
//!   1..M', leaders M'+1..M'+L', V = M'+L'+1.
//! * Followers are then re-anchored (`super::anchor`): each keeps its
//!   edges from surviving followers and gets edges from every surviving
//!   leader, weighted so that it comes to rest at a point safely inside the
//!   new polygon, far enough from the others for the swarm to narrow.

use thiserror::Error;

use nalgebra::Vector2;

use super::anchor::{Follower, Layout, anchor_edges, rest_points};
use super::attribute::{Attribute, LeaderIndex, Post, Roster};
use super::formation::{Formation, FormationError};
use super::polygon::{Polygon, PolygonError, ScaleVector, Slot};
use super::scaling::narrowest_lateral;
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
        source_kind: Source,
        lost: String,
    },
    #[error("rebuilding the topology: {0}")]
    Topology(#[from] TopologyError),
    #[error("rebuilding the polygon: {0}")]
    Polygon(#[from] PolygonError),
    #[error("rebuilding the formation: {0}")]
    Formation(#[from] FormationError),
}

/// What a cut-off agent has no path from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A follower: from any leader.
    AnyLeader,
    /// A leader: from V.
    Virtual,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::AnyLeader => "any leader",
            Self::Virtual => "V",
        })
    }
}

impl LossError {
    /// A follower left without a path from any leader.
    pub fn is_follower_cut_off(&self) -> bool {
        matches!(
            self,
            Self::CutOff {
                source_kind: Source::AnyLeader,
                ..
            }
        )
    }
}

/// Vehicle centres stay this far apart by default (the vehicles' collision radius 0.15 m
/// twice, plus the default 0.1 m separation margin).
pub const DEFAULT_SPACING_M: f64 = 0.4;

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
    /// Edges added to reconnect cut-off leaders (new numbering); cut-off
    /// followers are re-anchored with the others.
    pub reattached: Vec<Edge>,
    /// Lost edges into leaders, redirected (new numbering, the lost weight).
    pub redirected: Vec<Edge>,
    /// Leaders (new numbering) handed a vertex other than their own: they
    /// have to cross to it (`super::crossing`).
    pub moved: Vec<Attribute>,
}

/// [`shrink_to_survivors_with`], [`Reattach::NearestLeader`] and
/// [`DEFAULT_SPACING_M`]. `alive` is indexed by attribute (entry 0 is
/// attribute 1), one per vehicle.
pub fn shrink_to_survivors(formation: &Formation, alive: &[bool]) -> Result<Survivors, LossError> {
    shrink_to_survivors_with(formation, alive, Reattach::NearestLeader, DEFAULT_SPACING_M)
}

/// `spacing_m`: how far apart vehicle centres must stay, for laying out
/// the followers' new rest points.
pub fn shrink_to_survivors_with(
    formation: &Formation,
    alive: &[bool],
    policy: Reattach,
    spacing_m: f64,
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
    if alive.iter().all(|a| *a) {
        return Ok(Survivors {
            formation: formation.clone(),
            renumbering: Renumbering {
                new_of_old: (0..=r.vehicles())
                    .map(|k| Some(Attribute::from_index(k)))
                    .collect(),
            },
            reattached: Vec::new(),
            redirected: Vec::new(),
            moved: Vec::new(),
        });
    }
    let holders = role_holders(formation, alive);
    let kept: Vec<bool> = (0..=r.vehicles())
        .map(|k| k == r.vehicles() || holders[k].is_some())
        .collect();
    let mut plan = Plan::new(formation, kept);
    if policy == Reattach::NearestLeader {
        plan.redirect();
    }
    plan.reconnect(policy)?;
    plan.build(&holders, spacing_m)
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
    redirected: Vec<Edge>,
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
            redirected: Vec::new(),
        }
    }

    /// Every lost edge into a kept leader is redirected to the surviving
    /// leader nearest the lost source's vertex (not the leader itself),
    /// merged with an edge it already has from there: a leader keeps as
    /// many pulls, from the same sides, as before the loss.
    fn redirect(&mut self) {
        let r = self.roster();
        let rest = self.formation.rest_positions(&ScaleVector::ONE);
        let into_leaders = self
            .lost
            .iter()
            .filter(|e| matches!(r.post(e.to), Some(Post::Leader(_))));
        let gone: Vec<Edge> = into_leaders.copied().collect();
        for gone in gone {
            let leaders = r
                .leader_attributes()
                .filter(|l| self.kept[l.index()] && *l != gone.to);
            let Some(from) = nearest(&rest, gone.from, leaders) else {
                continue;
            };
            let edge = Edge { from, ..gone };
            match self
                .edges
                .iter_mut()
                .find(|e| e.to == edge.to && e.from == from)
            {
                Some(e) => e.weight += edge.weight,
                None => self.edges.push(edge),
            }
            self.redirected.push(edge);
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
        let source_kind = if r.post(agent) == Some(Post::Follower) {
            Source::AnyLeader
        } else {
            Source::Virtual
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
        let from =
            nearest(&rest, gone.from, self.sources_for(agent)).expect("at least 3 leaders survive");
        let edge = Edge {
            to: agent,
            from,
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
        if r.post(agent) == Some(Post::Follower) {
            return leaders.collect();
        }
        let from_v = reachable(r, &self.edges, std::iter::once(r.virtual_leader()));
        std::iter::once(r.virtual_leader())
            .chain(leaders.filter(|l| from_v[l.index()] && *l != agent))
            .collect()
    }

    /// Renumbers, re-anchors the followers and validates;
    /// `holders[role] = vehicle`.
    fn build(self, holders: &[Option<Attribute>], spacing_m: f64) -> Result<Survivors, LossError> {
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
        let polygon = self.polygon(&new_role, m)?;
        let mut edges = self.anchor_followers(&polygon, &new_role, m, spacing_m);
        let into_leaders = self
            .edges
            .iter()
            .filter(|e| r.post(e.to) != Some(Post::Follower));
        edges.extend(into_leaders.map(renumber));
        let topology = Topology::new(m, l, edges)?;
        let mut new_of_old = vec![None; r.vehicles() + 1];
        for (role, holder) in holders.iter().enumerate() {
            if let Some(vehicle) = holder {
                new_of_old[vehicle.index()] = new_role[role];
            }
        }
        new_of_old[r.vehicles()] = new_role[r.vehicles()];
        let reattached = self
            .added
            .iter()
            .filter(|e| r.post(e.to) != Some(Post::Follower));
        let formation = Formation::new(topology, polygon)?;
        let new_r = formation.roster();
        let moved = r
            .leader_attributes()
            .filter_map(|old| {
                let new = new_of_old[old.index()]?;
                let before = self.formation.polygon().local(r, old)?;
                let after = formation.polygon().local(new_r, new)?;
                ((after - before).norm() > 1e-9).then_some(new)
            })
            .collect();
        Ok(Survivors {
            formation,
            renumbering: Renumbering { new_of_old },
            reattached: reattached.map(renumber).collect(),
            redirected: self.redirected.iter().map(renumber).collect(),
            moved,
        })
    }

    /// Every edge into a surviving follower, new numbering: its kept edges
    /// from followers, and from each leader the weight that makes its rest
    /// point ([`rest_points`]) its equilibrium.
    fn anchor_followers(
        &self,
        polygon: &Polygon,
        new_role: &[Option<Attribute>],
        m: u16,
        spacing_m: f64,
    ) -> Vec<Edge> {
        let r = self.roster();
        let followers: Vec<Attribute> = r
            .follower_attributes()
            .filter(|f| self.kept[f.index()])
            .collect();
        let rest = self.new_rest_points(polygon, &followers, spacing_m);
        let leader_of_slot: Vec<Attribute> = polygon
            .slots()
            .iter()
            .map(|s| Attribute::from_index(m as usize + s.leader.get()))
            .collect();
        let mut out = Vec::new();
        for (k, f) in followers.iter().enumerate() {
            let to = Attribute::from_index(k);
            let from_followers: Vec<Edge> = self
                .edges
                .iter()
                .filter(|e| e.to == *f && r.post(e.from) == Some(Post::Follower))
                .map(|e| Edge {
                    to,
                    from: new_role[e.from.index()].expect("kept edge"),
                    weight: e.weight,
                })
                .collect();
            let pulls: Vec<(f64, Vector2<f64>)> = from_followers
                .iter()
                .map(|e| (e.weight, rest[e.from.index()]))
                .collect();
            let weights = anchor_edges(polygon, &rest[k], &pulls, self.leader_weight(*f));
            out.extend(from_followers);
            for (from, weight) in leader_of_slot.iter().zip(weights) {
                if weight.is_finite() && weight > 0.0 {
                    out.push(Edge {
                        to,
                        from: *from,
                        weight,
                    });
                }
            }
        }
        out
    }

    /// Where the surviving `followers` (old numbering) come to rest in the
    /// new `polygon` ([`rest_points`]), in the same order.
    fn new_rest_points(
        &self,
        polygon: &Polygon,
        followers: &[Attribute],
        spacing_m: f64,
    ) -> Vec<Vector2<f64>> {
        let r = self.roster();
        let old_rest = self.formation.rest_positions(&ScaleVector::ONE);
        let unchanged = r.leader_attributes().all(|a| self.kept[a.index()]);
        let seeds: Vec<Follower> = followers
            .iter()
            .map(|f| Follower {
                old_rest: old_rest[f.index()],
            })
            .collect();
        let layout = Layout {
            spacing_m,
            narrowest: narrowest_lateral(self.formation, spacing_m),
        };
        rest_points(polygon, &seeds, layout, unchanged)
    }

    /// The total weight follower `f` gives to leaders: its old leader
    /// edges' (or, with none, its whole γ, eq. 5.9) goes to the new ones.
    fn leader_weight(&self, f: Attribute) -> f64 {
        let r = self.roster();
        let old = self.formation.topology();
        let leader_weight = old
            .neighbours(f)
            .iter()
            .filter(|(j, _)| matches!(r.post(*j), Some(Post::Leader(_))))
            .map(|(_, w)| w)
            .sum::<f64>();
        if leader_weight > 0.0 {
            leader_weight
        } else {
            old.gamma(f).max(f64::MIN_POSITIVE)
        }
    }

    /// The survivors' polygon: the front pair keeps its vertices; if a
    /// vertex was lost, the rear leaders are spread evenly along the old
    /// polygon's rear boundary (from the front-left vertex round to the
    /// front-right one), so the polygon stays as wide and as deep as it can
    /// and, for a symmetric one, symmetric about V's path.
    fn polygon(&self, new_role: &[Option<Attribute>], m: u16) -> Result<Polygon, PolygonError> {
        let r = self.roster();
        let old = self.formation.polygon().slots();
        let kept: Vec<Slot> = old
            .iter()
            .filter_map(|s| {
                let new = new_role[r.leader(s.leader).index()]?;
                Some(Slot {
                    leader: LeaderIndex(new.get() - m - 1),
                    at: s.at,
                })
            })
            .collect();
        if kept.len() == old.len() {
            return Polygon::new(kept);
        }
        let mut spread = kept.clone();
        let rear = spread.len() - 2;
        let chain: Vec<Vector2<f64>> = old[1..].iter().chain(&old[..1]).map(|s| s.at).collect();
        for (k, slot) in spread[2..].iter_mut().enumerate() {
            slot.at = along(&chain, (k + 1) as f64 / (rear + 1) as f64);
        }
        Polygon::new(spread).or_else(|_| Polygon::new(kept))
    }
}

/// Of `candidates`, the one whose nominal place (`rest`, indexed by
/// attribute) is nearest `place`'s; ties go to the lower attribute, so that
/// every survivor, planning alone, picks the same one.
fn nearest(
    rest: &[Vector2<f64>],
    place: Attribute,
    candidates: impl IntoIterator<Item = Attribute>,
) -> Option<Attribute> {
    let distance = |a: &Attribute| (rest[a.index()] - rest[place.index()]).norm();
    candidates
        .into_iter()
        .min_by(|a, b| distance(a).total_cmp(&distance(b)).then(a.cmp(b)))
}

/// The point a `fraction` of the way along the polyline `chain`.
fn along(chain: &[Vector2<f64>], fraction: f64) -> Vector2<f64> {
    let total: f64 = chain.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let mut left = fraction * total;
    for w in chain.windows(2) {
        let len = (w[1] - w[0]).norm();
        if left <= len && len > 0.0 {
            return w[0] + (w[1] - w[0]) * (left / len);
        }
        left -= len;
    }
    chain[chain.len() - 1]
}

/// Small formations whose losses cut agents off, for the tests here and in
/// `containment::method`.
#[cfg(test)]
pub(crate) mod fixtures;

#[cfg(test)]
mod tests;
