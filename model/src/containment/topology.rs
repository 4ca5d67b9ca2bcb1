//! The weighted directed interaction topology (thesis §5.1, fig. 5.3).
//!
//! An edge `to <- from` with weight `a_ij > 0` means agent `to` (i) listens
//! to agent `from` (j). The listing stores it as `Topology(j, i)`.

use std::collections::VecDeque;

use nalgebra::DMatrix;
use thiserror::Error;

use super::attribute::{Attribute, Post, Roster, RosterError};

/// One directed edge: `to` listens to `from` with weight `a_{to,from}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    pub to: Attribute,
    pub from: Attribute,
    pub weight: f64,
}

impl Edge {
    /// For literal tables; panics on attribute 0 (a programming error).
    pub fn new(to: u16, from: u16, weight: f64) -> Self {
        let attr = |n| Attribute::new(n).expect("attribute numbers start at 1");
        Self {
            to: attr(to),
            from: attr(from),
            weight,
        }
    }
}

/// What is wrong with one edge.
#[derive(Debug, Error, PartialEq)]
pub enum EdgeProblem {
    #[error("attribute {number} is outside 1..={max}")]
    OutOfRange { number: u16, max: u16 },
    #[error("a vehicle cannot be its own neighbour")]
    SelfLoop,
    #[error("weight {weight} must be finite and > 0")]
    BadWeight { weight: f64 },
    #[error("V is exogenous and takes no neighbours")]
    IntoVirtual,
    #[error("a leader's neighbours must be V or leaders")]
    LeaderFromFollower,
    #[error("a follower's neighbours must be leaders or followers")]
    FollowerFromVirtual,
    #[error("only the front pair ({front}) may have V as neighbour")]
    VirtualToRear { front: String },
    /// `first` is 1-based, like `index` in [`TopologyError::Edge`].
    #[error("repeats edge {first}")]
    Duplicate { first: usize },
}

/// Why a set of edges is not a containment topology. Edge numbers are
/// 1-based positions in the list given to [`Topology::new`].
#[derive(Debug, Error, PartialEq)]
pub enum TopologyError {
    #[error(transparent)]
    Roster(#[from] RosterError),
    #[error("edge {index} ({label}): {problem}")]
    Edge {
        index: usize,
        label: String,
        problem: EdgeProblem,
    },
    #[error("front leader {leader} has no edge from V")]
    FrontWithoutVirtual { leader: String },
    #[error("leader {leader} has no directed path from V")]
    LeaderUnreachable { leader: String },
    #[error("follower {follower} has no directed path from any leader")]
    FollowerUnreachable { follower: String },
}

/// A validated topology; only [`Topology::new`] makes one.
#[derive(Clone, Debug, PartialEq)]
pub struct Topology {
    roster: Roster,
    edges: Vec<Edge>,
    /// In-neighbours `(j, a_ij)` per agent, indexed by attribute.
    incoming: Vec<Vec<(Attribute, f64)>>,
    /// M x L: followers' equilibrium as convex combinations of leaders.
    mixing: DMatrix<f64>,
}

impl Topology {
    pub fn new(m_followers: u16, l_leaders: u16, edges: Vec<Edge>) -> Result<Self, TopologyError> {
        let roster = Roster::new(m_followers, l_leaders)?;
        for (k, edge) in edges.iter().enumerate() {
            check_edge(roster, &edges[..k], k, edge)?;
        }
        let mut incoming = vec![Vec::new(); roster.vehicles() + 1];
        for e in &edges {
            incoming[e.to.index()].push((e.from, e.weight));
        }
        let topology = Self {
            roster,
            edges,
            incoming,
            mixing: DMatrix::zeros(0, 0),
        };
        topology.check_front_pair()?;
        topology.check_paths()?;
        let mixing = topology.follower_equilibrium();
        Ok(Self { mixing, ..topology })
    }

    /// Fig. 5.3 / listing B.1: F1..F4, L5..L8, V = 9.
    #[rustfmt::skip]
    pub fn thesis() -> Self {
        let e = Edge::new;
        let edges = vec![
            e(1, 2, 0.1), e(1, 3, 0.1), e(1, 5, 0.3), e(1, 7, 0.1),
            e(2, 1, 0.1), e(2, 4, 0.1), e(2, 6, 0.3), e(2, 8, 0.1),
            e(3, 1, 0.1), e(3, 2, 0.1), e(3, 5, 0.1), e(3, 7, 0.2),
            e(4, 1, 0.1), e(4, 2, 0.1), e(4, 6, 0.1), e(4, 8, 0.2),
            e(5, 6, 0.1), e(5, 7, 0.2), e(5, 9, 0.2),
            e(6, 5, 0.1), e(6, 8, 0.2), e(6, 9, 0.2),
            e(7, 5, 0.2), e(7, 8, 0.1),
            e(8, 6, 0.2), e(8, 7, 0.1),
        ];
        Self::new(4, 4, edges).expect("the thesis topology is valid")
    }

    pub fn roster(&self) -> Roster {
        self.roster
    }

    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// In-neighbours `(j, a_ij)` of agent `i`; empty for V or unknown numbers.
    pub fn neighbours(&self, i: Attribute) -> &[(Attribute, f64)] {
        self.incoming.get(i.index()).map_or(&[], Vec::as_slice)
    }

    /// `γ_i = Σ_j a_ij` (eq. 5.2 / 5.9).
    pub fn gamma(&self, i: Attribute) -> f64 {
        self.neighbours(i).iter().map(|&(_, w)| w).sum()
    }

    /// Where each follower settles when leaders hold still:
    /// `p_F* = X p_L`, X is M x L, each row sums to 1 (eq. 5.10 at rest).
    pub fn follower_mixing(&self) -> &DMatrix<f64> {
        &self.mixing
    }

    fn check_front_pair(&self) -> Result<(), TopologyError> {
        let v = self.roster.virtual_leader();
        for leader in self.roster.leader_attributes().take(2) {
            if !self.neighbours(leader).iter().any(|&(j, _)| j == v) {
                return Err(TopologyError::FrontWithoutVirtual {
                    leader: self.roster.label(leader),
                });
            }
        }
        Ok(())
    }

    fn check_paths(&self) -> Result<(), TopologyError> {
        let r = self.roster;
        let from_v = self.reachable_from(std::iter::once(r.virtual_leader()));
        if let Some(l) = r.leader_attributes().find(|l| !from_v[l.index()]) {
            return Err(TopologyError::LeaderUnreachable { leader: r.label(l) });
        }
        let from_leaders = self.reachable_from(r.leader_attributes());
        if let Some(f) = r.follower_attributes().find(|f| !from_leaders[f.index()]) {
            return Err(TopologyError::FollowerUnreachable {
                follower: r.label(f),
            });
        }
        Ok(())
    }

    /// Breadth-first search along edges `from -> to`.
    pub fn reachable_from(&self, sources: impl Iterator<Item = Attribute>) -> Vec<bool> {
        reachable(self.roster, &self.edges, sources)
    }

    /// Solves `(Γ_F − A_FF) X = A_FL`; nonsingular because every follower
    /// has a path from a leader (it is a nonsingular M-matrix).
    fn follower_equilibrium(&self) -> DMatrix<f64> {
        let r = self.roster;
        let (m, l) = (r.followers(), r.leaders());
        if m == 0 {
            return DMatrix::zeros(0, l); // nalgebra's LU does not take 0 x 0
        }
        let mut lhs = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DMatrix::<f64>::zeros(m, l);
        for e in self.edges.iter().filter(|e| e.to.index() < m) {
            let k = e.to.index();
            lhs[(k, k)] += e.weight;
            match r.post(e.from) {
                Some(Post::Follower) => lhs[(k, e.from.index())] -= e.weight,
                Some(Post::Leader(li)) => rhs[(k, li.get())] += e.weight,
                _ => {}
            }
        }
        lhs.lu()
            .solve(&rhs)
            .expect("validated: every follower has a path from a leader")
    }
}

/// Which agents (indexed by attribute) `sources` reach along `edges`.
pub(crate) fn reachable(
    roster: Roster,
    edges: &[Edge],
    sources: impl Iterator<Item = Attribute>,
) -> Vec<bool> {
    let mut seen = vec![false; roster.vehicles() + 1];
    let mut queue: VecDeque<Attribute> = sources.collect();
    queue.iter().for_each(|s| seen[s.index()] = true);
    while let Some(j) = queue.pop_front() {
        for e in edges.iter().filter(|e| e.from == j) {
            if !std::mem::replace(&mut seen[e.to.index()], true) {
                queue.push_back(e.to);
            }
        }
    }
    seen
}

fn edge_label(r: Roster, e: &Edge) -> String {
    format!("{} <- {}", r.label(e.to), r.label(e.from))
}

/// The per-edge rules, in the order a reader would check them.
fn check_edge(r: Roster, earlier: &[Edge], k: usize, e: &Edge) -> Result<(), TopologyError> {
    edge_problem(r, earlier, e).map_err(|problem| TopologyError::Edge {
        index: k + 1,
        label: edge_label(r, e),
        problem,
    })
}

fn edge_problem(r: Roster, earlier: &[Edge], e: &Edge) -> Result<(), EdgeProblem> {
    let max = r.virtual_leader().get();
    if let Some(a) = [e.to, e.from].into_iter().find(|a| r.post(*a).is_none()) {
        return Err(EdgeProblem::OutOfRange {
            number: a.get(),
            max,
        });
    }
    if e.to == e.from {
        return Err(EdgeProblem::SelfLoop);
    }
    if !(e.weight.is_finite() && e.weight > 0.0) {
        return Err(EdgeProblem::BadWeight { weight: e.weight });
    }
    check_roles(r, e)?;
    match earlier
        .iter()
        .position(|x| x.to == e.to && x.from == e.from)
    {
        Some(first) => Err(EdgeProblem::Duplicate { first: first + 1 }),
        None => Ok(()),
    }
}

/// Leaders hear V or leaders, followers hear leaders or followers, V no one.
fn check_roles(r: Roster, e: &Edge) -> Result<(), EdgeProblem> {
    match (r.post(e.to), r.post(e.from)) {
        (Some(Post::Virtual), _) => Err(EdgeProblem::IntoVirtual),
        (Some(Post::Leader(_)), Some(Post::Follower)) => Err(EdgeProblem::LeaderFromFollower),
        (Some(Post::Leader(li)), Some(Post::Virtual)) if li.get() >= 2 => {
            let front: Vec<String> = r.leader_attributes().take(2).map(|a| r.label(a)).collect();
            Err(EdgeProblem::VirtualToRear {
                front: front.join(", "),
            })
        }
        (Some(Post::Follower), Some(Post::Virtual)) => Err(EdgeProblem::FollowerFromVirtual),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis_with(extra: Edge) -> Result<Topology, TopologyError> {
        let mut edges = Topology::thesis().edges().to_vec();
        edges.push(extra);
        Topology::new(4, 4, edges)
    }

    fn message(r: Result<Topology, TopologyError>) -> String {
        r.expect_err("must be rejected").to_string()
    }

    #[test]
    fn thesis_topology_validates() {
        let t = Topology::thesis();
        assert_eq!(t.edges().len(), 26);
        let l5 = Attribute::new(5).unwrap();
        assert!((t.gamma(l5) - 0.5).abs() < 1e-12);
        assert_eq!(t.neighbours(Attribute::new(9).unwrap()), &[]);
    }

    #[test]
    fn follower_mixing_rows_are_convex_combinations() {
        let x = Topology::thesis().follower_mixing().clone();
        for row in x.row_iter() {
            assert!((row.sum() - 1.0).abs() < 1e-12);
            assert!(row.iter().all(|&c| c >= 0.0));
        }
    }

    #[test]
    fn weight_must_be_finite_and_positive() {
        for w in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            let m = message(thesis_with(Edge::new(3, 4, w)));
            assert!(m.starts_with("edge 27 (F3 <- F4): weight"), "{m}");
        }
    }

    #[test]
    fn self_loop_is_rejected() {
        let m = message(thesis_with(Edge::new(2, 2, 0.1)));
        assert_eq!(
            m,
            "edge 27 (F2 <- F2): a vehicle cannot be its own neighbour"
        );
    }

    #[test]
    fn duplicate_names_both_edges() {
        let m = message(thesis_with(Edge::new(1, 5, 0.2)));
        assert_eq!(m, "edge 27 (F1 <- L5): repeats edge 3");
    }

    #[test]
    fn out_of_range_attribute() {
        let m = message(thesis_with(Edge::new(2, 10, 0.1)));
        assert_eq!(m, "edge 27 (F2 <- #10): attribute 10 is outside 1..=9");
    }

    #[test]
    fn leader_cannot_listen_to_follower() {
        let m = message(thesis_with(Edge::new(7, 3, 0.1)));
        assert_eq!(
            m,
            "edge 27 (L7 <- F3): a leader's neighbours must be V or leaders"
        );
    }

    #[test]
    fn follower_cannot_listen_to_virtual() {
        let m = message(thesis_with(Edge::new(2, 9, 0.1)));
        assert!(
            m.starts_with("edge 27 (F2 <- V): a follower's neighbours"),
            "{m}"
        );
    }

    #[test]
    fn virtual_takes_no_neighbours() {
        let m = message(thesis_with(Edge::new(9, 5, 0.1)));
        assert_eq!(
            m,
            "edge 27 (V <- L5): V is exogenous and takes no neighbours"
        );
    }

    #[test]
    fn only_front_pair_hears_virtual() {
        let m = message(thesis_with(Edge::new(7, 9, 0.1)));
        assert_eq!(
            m,
            "edge 27 (L7 <- V): only the front pair (L5, L6) may have V as neighbour"
        );
    }

    fn without(to: u16, from: u16) -> Vec<Edge> {
        let mut edges = Topology::thesis().edges().to_vec();
        edges.retain(|e| !(e.to.get() == to && e.from.get() == from));
        edges
    }

    #[test]
    fn front_leader_needs_virtual_edge() {
        let m = message(Topology::new(4, 4, without(6, 9)));
        assert_eq!(m, "front leader L6 has no edge from V");
    }

    #[test]
    fn every_leader_needs_path_from_virtual() {
        let mut edges = without(7, 5);
        edges.retain(|e| !(e.to.get() == 7 && e.from.get() == 8));
        let m = message(Topology::new(4, 4, edges));
        assert_eq!(m, "leader L7 has no directed path from V");
    }

    #[test]
    fn every_follower_needs_path_from_a_leader() {
        // F3 loses every in-edge.
        let mut edges = Topology::thesis().edges().to_vec();
        edges.retain(|e| !matches!((e.to.get(), e.from.get()), (3, 5) | (3, 7)));
        edges.retain(|e| !matches!((e.to.get(), e.from.get()), (3, 1) | (3, 2)));
        let m = message(Topology::new(4, 4, edges));
        assert_eq!(m, "follower F3 has no directed path from any leader");
    }

    #[test]
    fn leaders_alone_are_a_topology() {
        let e = Edge::new;
        let edges = vec![e(1, 4, 0.2), e(2, 4, 0.2), e(3, 1, 0.1), e(3, 2, 0.1)];
        let t = Topology::new(0, 3, edges).unwrap();
        assert_eq!(t.follower_mixing().shape(), (0, 3));
    }

    #[test]
    fn roster_errors_pass_through() {
        let m = message(Topology::new(4, 2, vec![]));
        assert_eq!(m, "2 leaders: a containment hull needs at least 3");
    }
}
