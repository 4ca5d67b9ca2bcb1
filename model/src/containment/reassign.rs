//! Attribute change at a goal for any direction and any number of leaders
//! (thesis ch. 6; generalises listings B.6 `VL_CoordChange` and
//! B.8 `ChangeLeader`, which know only the four axis directions).
//!
//! * **Leaders**: the adjacent pair whose edge faces the next goal (its
//!   outward normal closest to the direction from the leaders' centroid to
//!   the goal) becomes the front pair, M+1 on the right and M+2 on the
//!   left. The other leaders take the polygon's slots by the same cyclic
//!   shift, so the counter-clockwise order is kept and nobody crosses the
//!   swarm. Ties (within 1e-9) go to the shift whose new front-right has the
//!   lowest attribute.
//! * **V** jumps to where its constraints with the new front pair hold,
//!   heading from the pair's midpoint towards the next goal (B.6).
//! * **Followers** are permuted too (as B.8 does): the topology ties each
//!   follower attribute to particular leaders, so each attribute's rest point
//!   moves with them. Followers are matched to the new rest points by a
//!   minimum total-distance assignment (Kuhn-Munkres), so they travel least
//!   and their paths do not cross.
//!
//! Every agent computing this from the same positions gets the same result.

use nalgebra::{Vector2, Vector3};
use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;
use thiserror::Error;

use super::attribute::{Attribute, Roster};
use super::formation::Formation;
use super::polygon::Heading;

/// Scores closer than this count as a tie.
const TIE: f64 = 1e-9;

/// A relabelling: `apply(old) = new`, V fixed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Permutation {
    new_of_old: Vec<Attribute>,
}

impl Permutation {
    pub fn identity(roster: Roster) -> Self {
        Self {
            new_of_old: (0..=roster.vehicles()).map(Attribute::from_index).collect(),
        }
    }

    /// New attribute of the vehicle that had `old` (unknown numbers map to themselves).
    pub fn apply(&self, old: Attribute) -> Attribute {
        self.new_of_old.get(old.index()).copied().unwrap_or(old)
    }

    pub fn inverse(&self) -> Self {
        let mut old_of_new = self.new_of_old.clone();
        for (old, new) in self.new_of_old.iter().enumerate() {
            old_of_new[new.index()] = Attribute::from_index(old);
        }
        Self {
            new_of_old: old_of_new,
        }
    }

    /// `(old, new)` pairs for every vehicle and V.
    pub fn pairs(&self) -> impl Iterator<Item = (Attribute, Attribute)> + '_ {
        self.new_of_old
            .iter()
            .enumerate()
            .map(|(k, &n)| (Attribute::from_index(k), n))
    }

    pub fn is_identity(&self) -> bool {
        self.pairs().all(|(o, n)| o == n)
    }

    /// Re-indexes a table indexed by old attribute into one by new attribute.
    pub fn permute<T: Clone>(&self, by_old: &[T]) -> Vec<T> {
        let inv = self.inverse();
        (0..by_old.len())
            .map(|k| by_old[inv.apply(Attribute::from_index(k)).index()].clone())
            .collect()
    }
}

/// The result of [`reassign_at_goal`].
#[derive(Clone, Debug, PartialEq)]
pub struct Reassignment {
    pub permutation: Permutation,
    /// Where V re-places itself (B.6).
    pub virtual_position: Vector3<f64>,
    /// Heading from the new front pair towards the next goal.
    pub heading: Heading,
}

#[derive(Debug, Error, PartialEq)]
pub enum ReassignError {
    #[error("need positions for {expected} vehicles, got {got}")]
    PositionCount { expected: usize, got: usize },
    #[error("a position is not finite")]
    NotFinite,
    #[error("the next goal is at the leaders' centroid: no direction to face")]
    NoDirection,
}

/// Attribute change at a goal; `positions` are the vehicles' current
/// positions indexed by attribute (1..=M+L; V's entry, if any, is ignored).
/// Followers are matched by least total distance alone.
pub fn reassign_at_goal(
    formation: &Formation,
    positions: &[Vector3<f64>],
    next_goal: &Vector3<f64>,
) -> Result<Reassignment, ReassignError> {
    reassign_at_goal_apart(formation, positions, next_goal, None)
}

/// [`reassign_at_goal`], but if the least-distance match sends two
/// bodies along straight ways to their new places that pass closer than
/// `apart_m`, the followers take the match whose ways stay farthest apart
/// (see `assign_followers`).
pub fn reassign_at_goal_apart(
    formation: &Formation,
    positions: &[Vector3<f64>],
    next_goal: &Vector3<f64>,
    apart_m: Option<f64>,
) -> Result<Reassignment, ReassignError> {
    let r = formation.roster();
    if positions.len() < r.vehicles() {
        return Err(ReassignError::PositionCount {
            expected: r.vehicles(),
            got: positions.len(),
        });
    }
    if !positions[..r.vehicles()]
        .iter()
        .chain([next_goal])
        .all(|p| p.iter().all(|c| c.is_finite()))
    {
        return Err(ReassignError::NotFinite);
    }
    let slot_attr: Vec<Attribute> = formation
        .polygon()
        .slots()
        .iter()
        .map(|s| r.leader(s.leader))
        .collect();
    let corners: Vec<Vector2<f64>> = slot_attr
        .iter()
        .map(|a| positions[a.index()].xy())
        .collect();
    let shift = facing_shift(&corners, &slot_attr, &next_goal.xy())?;
    let (virtual_position, heading) =
        place_virtual(formation, positions, &slot_attr, shift, next_goal);
    let mut new_of_old = Permutation::identity(r).new_of_old;
    let n = slot_attr.len();
    for (i, new) in slot_attr.iter().enumerate() {
        new_of_old[slot_attr[(i + shift) % n].index()] = *new; // old slot i+k -> new slot i
    }
    assign_followers(
        formation,
        positions,
        &virtual_position,
        heading,
        &mut new_of_old,
        apart_m,
    );
    Ok(Reassignment {
        permutation: Permutation { new_of_old },
        virtual_position,
        heading,
    })
}

/// The shift k such that old slots k, k+1 become the front pair.
fn facing_shift(
    corners: &[Vector2<f64>],
    slot_attr: &[Attribute],
    goal: &Vector2<f64>,
) -> Result<usize, ReassignError> {
    let n = corners.len();
    let centroid = corners.iter().sum::<Vector2<f64>>() / n as f64;
    let dir = Heading::new(goal - centroid)
        .ok_or(ReassignError::NoDirection)?
        .forward();
    let ccw = if signed_area(corners) < 0.0 {
        -1.0
    } else {
        1.0
    };
    let score = |k: usize| {
        let e = corners[(k + 1) % n] - corners[k];
        let outward = ccw * Vector2::new(e.y, -e.x); // right of a CCW edge is outside
        // A zero-length edge faces nowhere: never the best.
        outward
            .try_normalize(0.0)
            .map_or(f64::NEG_INFINITY, |o| o.dot(&dir))
    };
    let best = (0..n).map(score).fold(f64::NEG_INFINITY, f64::max);
    let tied = (0..n).filter(|&k| score(k) >= best - TIE);
    Ok(tied.min_by_key(|&k| slot_attr[k]).unwrap_or(0))
}

fn signed_area(corners: &[Vector2<f64>]) -> f64 {
    let n = corners.len();
    (0..n)
        .map(|k| corners[k].perp(&corners[(k + 1) % n]))
        .sum::<f64>()
        / 2.0
}

/// B.6 with the old slots `shift`, `shift + 1` as the new front pair.
fn place_virtual(
    formation: &Formation,
    positions: &[Vector3<f64>],
    slot_attr: &[Attribute],
    shift: usize,
    goal: &Vector3<f64>,
) -> (Vector3<f64>, Heading) {
    let n = slot_attr.len();
    let fr = positions[slot_attr[shift].index()];
    let fl = positions[slot_attr[(shift + 1) % n].index()];
    virtual_for_front_pair(formation, &fr, &fl, goal)
}

/// B.6 for any polygon: V is placed so that both front leaders' (at `fr`,
/// `fl`) V constraints hold on average, the frame heading from their
/// midpoint to the goal (or along the edge's outward normal if the goal is
/// there).
pub fn virtual_for_front_pair(
    formation: &Formation,
    fr: &Vector3<f64>,
    fl: &Vector3<f64>,
    goal: &Vector3<f64>,
) -> (Vector3<f64>, Heading) {
    let mid = (fr + fl) / 2.0;
    let normal =
        Heading::new(Vector2::new(fl.y - fr.y, fr.x - fl.x)).unwrap_or(Heading::from_angle(0.0));
    let heading = Heading::towards(&mid, goal).unwrap_or(normal);
    let c = formation.polygon().slots();
    let from = |p: &Vector3<f64>, at: &Vector2<f64>| p.xy() - heading.to_world(at); // V = p_i − R c_i
    let v = (from(fr, &c[0].at) + from(fl, &c[1].at)) / 2.0;
    (Vector3::new(v.x, v.y, mid.z), heading)
}

/// Matches old followers to new follower attributes by least total
/// distance to each attribute's rest point in the new frame.
///
/// Least total distance keeps straight ways from crossing, not from
/// passing close: after a loss the followers may sit in one column at the
/// least spacing, and a column turned with the heading by θ is crossed on
/// straight, evenly paced ways that pass `spacing · cos(θ/2)` apart
/// (0.26 m for 0.4 m and 100°), closer than two bodies may come. With
/// `apart_m`, if any two bodies' ways (followers', and the leaders' to
/// their new vertices) pass closer than that, the match is the one whose
/// ways keep the largest least distance, then the least total distance
/// (searched over every match for up to [`EXHAUSTIVE_MATCH`] followers).
fn assign_followers(
    formation: &Formation,
    positions: &[Vector3<f64>],
    v_pos: &Vector3<f64>,
    heading: Heading,
    new_of_old: &mut [Attribute],
    apart_m: Option<f64>,
) {
    let r = formation.roster();
    let m = r.followers();
    if m == 0 {
        return;
    }
    let rest = formation.rest_positions(&super::polygon::ScaleVector::ONE);
    let world = |c: &Vector2<f64>| v_pos.xy() + heading.to_world(c);
    let targets: Vec<Vector2<f64>> = rest[..m].iter().map(world).collect();
    let micrometres = |d: f64| (d * 1e6).round() as i64;
    let cost = Matrix::from_fn(m, m, |(old, new)| {
        micrometres((positions[old].xy() - targets[new]).norm())
    });
    let (_, mut columns) = kuhn_munkres_min(&cost);
    if let Some(apart) = apart_m {
        // Leaders' ways: from where they are to their new vertices.
        let leaders: Vec<(Vector2<f64>, Vector2<f64>)> = r
            .leader_attributes()
            .map(|old| {
                let new = new_of_old[old.index()];
                (positions[old.index()].xy(), world(&rest[new.index()]))
            })
            .collect();
        let ways = Ways {
            from: positions[..m].iter().map(|p| p.xy()).collect(),
            to: targets,
            leaders,
        };
        if ways.clearance(&columns) < apart && m <= EXHAUSTIVE_MATCH {
            columns = ways.widest(&columns);
        }
    }
    for (old, new) in columns.into_iter().enumerate() {
        new_of_old[old] = Attribute::from_index(new);
    }
}

/// Up to this many followers, a match keeping the ways apart is searched
/// over all of them (7! = 5040).
pub const EXHAUSTIVE_MATCH: usize = 7;

/// Straight ways at a re-labelling: followers' from their positions to
/// the rest points of their new attributes, leaders' to their vertices.
struct Ways {
    from: Vec<Vector2<f64>>,
    to: Vec<Vector2<f64>>,
    leaders: Vec<(Vector2<f64>, Vector2<f64>)>,
}

impl Ways {
    /// Least distance between any two bodies flying straight, evenly paced
    /// ways when follower k goes to rest point `columns[k]`.
    fn clearance(&self, columns: &[usize]) -> f64 {
        let way = |k: usize| (self.from[k], self.to[columns[k]]);
        let mut least = f64::INFINITY;
        for i in 0..columns.len() {
            for j in 0..i {
                least = least.min(closest_approach(way(i), way(j)));
            }
            for l in &self.leaders {
                least = least.min(closest_approach(way(i), *l));
            }
        }
        least
    }

    /// The match with the largest clearance, then the least total length;
    /// ties keep the earlier in lexicographic order (the same on every
    /// agent). `start` is the least-distance match.
    fn widest(&self, start: &[usize]) -> Vec<usize> {
        let length = |c: &[usize]| -> f64 {
            c.iter()
                .enumerate()
                .map(|(k, &n)| (self.from[k] - self.to[n]).norm())
                .sum()
        };
        let mut best = (start.to_vec(), self.clearance(start), length(start));
        let mut perm: Vec<usize> = (0..start.len()).collect();
        loop {
            let c = self.clearance(&perm);
            let better = c > best.1 + 1e-9 || (c > best.1 - 1e-9 && length(&perm) < best.2 - 1e-9);
            if better {
                best = (perm.clone(), c, length(&perm));
            }
            if !next_permutation(&mut perm) {
                return best.0;
            }
        }
    }
}

/// Least distance between two bodies moving evenly from `a.0` to `a.1`
/// and from `b.0` to `b.1` over the same time.
fn closest_approach(a: (Vector2<f64>, Vector2<f64>), b: (Vector2<f64>, Vector2<f64>)) -> f64 {
    let start = a.0 - b.0;
    let change = (a.1 - b.1) - start;
    let cc = change.norm_squared();
    let t = if cc > 0.0 {
        (-start.dot(&change) / cc).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (start + t * change).norm()
}

/// The next permutation in lexicographic order; false after the last.
fn next_permutation(p: &mut [usize]) -> bool {
    let Some(i) = (1..p.len()).rev().find(|&i| p[i - 1] < p[i]) else {
        return false;
    };
    let j = (i..p.len())
        .rev()
        .find(|&j| p[j] > p[i - 1])
        .expect("p[i] > p[i-1]");
    p.swap(i - 1, j);
    p[i..].reverse();
    true
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use crate::containment::attribute::LeaderIndex;
    use crate::containment::formation::rest_world_positions;
    use crate::containment::polygon::{Polygon, ScaleVector};
    use crate::containment::topology::{Edge, Topology};

    fn attr(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    /// The swarm settled around V at `v` heading +x, and the goal for `angle`.
    fn settled(f: &Formation, angle: f64) -> (Vec<Vector3<f64>>, Vector3<f64>, Vector3<f64>) {
        let v = Vector3::new(9.5, 0.0, 2.5);
        let p = rest_world_positions(f, &v, Heading::from_angle(0.0), &ScaleVector::ONE);
        let goal = v + 10.0 * Vector3::new(angle.cos(), angle.sin(), 0.0);
        (p, v, goal)
    }

    fn leader_travel(
        f: &Formation,
        p: &[Vector3<f64>],
        perm: &Permutation,
        v: &Vector3<f64>,
        h: Heading,
    ) -> f64 {
        let c = f.constraints(h, ScaleVector::ONE);
        f.roster()
            .leader_attributes()
            .map(|old| (p[old.index()] - c.target(perm.apply(old), v).unwrap()).norm())
            .sum()
    }

    /// Edge normals (from the current corners) that best face `goal`.
    fn faces_goal(
        f: &Formation,
        p: &[Vector3<f64>],
        front: (Attribute, Attribute),
        goal: &Vector3<f64>,
    ) -> bool {
        let r = f.roster();
        let corners: Vec<_> = f
            .polygon()
            .slots()
            .iter()
            .map(|s| p[r.leader(s.leader).index()].xy())
            .collect();
        let centroid = corners.iter().sum::<Vector2<f64>>() / corners.len() as f64;
        let dir = (goal.xy() - centroid).try_normalize(0.0).unwrap();
        let score = |a: Vector2<f64>, b: Vector2<f64>| {
            Vector2::new(b.y - a.y, a.x - b.x)
                .try_normalize(0.0)
                .unwrap()
                .dot(&dir)
        };
        let n = corners.len();
        let best = (0..n)
            .map(|k| score(corners[k], corners[(k + 1) % n]))
            .fold(f64::MIN, f64::max);
        score(p[front.0.index()].xy(), p[front.1.index()].xy()) >= best - 1e-9
    }

    /// The new slot sequence read in old slots must be a rotation.
    fn cyclic_order_kept(f: &Formation, perm: &Permutation) -> bool {
        let r = f.roster();
        let slots: Vec<Attribute> = f
            .polygon()
            .slots()
            .iter()
            .map(|s| r.leader(s.leader))
            .collect();
        let n = slots.len();
        let pos = |a: Attribute| slots.iter().position(|&s| s == a).unwrap();
        let k = pos(perm.apply(slots[0]));
        (0..n).all(|i| pos(perm.apply(slots[i])) == (k + i) % n)
    }

    fn check_all_directions(f: &Formation) {
        let r = f.roster();
        for step in 0..8 {
            let angle = step as f64 * PI / 4.0;
            let (p, v, goal) = settled(f, angle);
            let re = reassign_at_goal(f, &p, &goal).unwrap();
            let inv = re.permutation.inverse();
            let front = (
                inv.apply(r.leader(LeaderIndex::FRONT_RIGHT)),
                inv.apply(r.leader(LeaderIndex::FRONT_LEFT)),
            );
            assert!(faces_goal(f, &p, front, &goal), "angle {step}·45°");
            assert!(cyclic_order_kept(f, &re.permutation), "angle {step}·45°");
            let ours = leader_travel(f, &p, &re.permutation, &re.virtual_position, re.heading);
            let rotate_h = Heading::towards(&v, &goal).unwrap();
            let rotated = leader_travel(f, &p, &Permutation::identity(r), &v, rotate_h);
            if step == 0 {
                assert!(ours < 1e-9 && re.permutation.is_identity());
            } else {
                assert!(
                    ours < rotated,
                    "angle {step}·45°: {ours} vs rotating {rotated}"
                );
            }
            assert!(
                (re.heading.forward()
                    - (goal - re.virtual_position)
                        .xy()
                        .try_normalize(0.0)
                        .unwrap())
                .norm()
                    < 1e-9
            );
        }
    }

    #[test]
    fn eight_directions_thesis_rectangle() {
        check_all_directions(&Formation::thesis());
    }

    fn ring_topology(m: u16, l: u16) -> Topology {
        let mut edges = vec![
            Edge::new(m + 1, m + l + 1, 0.2),
            Edge::new(m + 2, m + l + 1, 0.2),
        ];
        for k in 0..l {
            let (a, b) = (m + 1 + k, m + 1 + (k + 1) % l);
            edges.extend([Edge::new(a, b, 0.1), Edge::new(b, a, 0.1)]);
        }
        for f in 1..=m {
            edges.push(Edge::new(f, m + 1 + (f - 1) % l, 0.3));
            edges.push(Edge::new(f, m + 1 + (f + 1) % l, 0.1));
        }
        Topology::new(m, l, edges).unwrap()
    }

    #[test]
    fn eight_directions_square_of_four() {
        let f =
            Formation::new(ring_topology(2, 4), Polygon::regular(4, 1.5, 0.8).unwrap()).unwrap();
        check_all_directions(&f);
    }

    #[test]
    fn eight_directions_hexagon() {
        let f =
            Formation::new(ring_topology(3, 6), Polygon::regular(6, 1.5, 0.8).unwrap()).unwrap();
        check_all_directions(&f);
    }

    /// Listing B.8 `R(vehicle) = new attribute`, vehicles 1..9.
    fn listing(r: [u16; 9]) -> Vec<(Attribute, Attribute)> {
        r.iter()
            .enumerate()
            .map(|(k, &n)| (attr(k as u16 + 1), attr(n)))
            .collect()
    }

    #[test]
    fn reproduces_listing_b8_for_plus_and_minus_y() {
        let f = Formation::thesis();
        let (p, _, goal) = settled(&f, PI / 2.0);
        let re = reassign_at_goal(&f, &p, &goal).unwrap();
        assert_eq!(
            re.permutation.pairs().collect::<Vec<_>>(),
            listing([3, 1, 4, 2, 7, 5, 8, 6, 9])
        );
        let (p, _, goal) = settled(&f, -PI / 2.0);
        let re = reassign_at_goal(&f, &p, &goal).unwrap();
        assert_eq!(
            re.permutation.pairs().collect::<Vec<_>>(),
            listing([2, 4, 1, 3, 6, 8, 5, 7, 9])
        );
    }

    #[test]
    fn reverse_is_a_rotation_not_the_listing_mirror() {
        // B.8's −x case maps L5->L7, L6->L8, which would swap left and
        // right; a half turn maps each leader to the diagonal slot.
        let f = Formation::thesis();
        let (p, _, goal) = settled(&f, PI);
        let re = reassign_at_goal(&f, &p, &goal).unwrap();
        let leaders: Vec<u16> = (5..=8)
            .map(|o| re.permutation.apply(attr(o)).get())
            .collect();
        assert_eq!(leaders, vec![8, 7, 6, 5]);
    }

    #[test]
    fn virtual_leader_lands_ahead_of_new_front_pair() {
        let f = Formation::thesis();
        let (p, _, goal) = settled(&f, PI / 2.0);
        let re = reassign_at_goal(&f, &p, &goal).unwrap();
        // New front pair: old L6 (8.7, 1.5) on the right, L8 (6.7, 1.5) on
        // the left; V x2 = 0.8 m ahead of their midpoint, towards the goal.
        let mid = Vector3::new(7.7, 1.5, 2.5);
        let h = re.heading.forward();
        assert!((re.virtual_position - (mid + 0.8 * Vector3::new(h.x, h.y, 0.0))).norm() < 1e-9);
        assert!((h - (goal - mid).xy().try_normalize(0.0).unwrap()).norm() < 1e-12);
    }

    #[test]
    fn permutation_round_trips() {
        let f = Formation::thesis();
        let (p, _, goal) = settled(&f, 3.0 * PI / 4.0);
        let perm = reassign_at_goal(&f, &p, &goal).unwrap().permutation;
        let table: Vec<u16> = (1..=9).collect();
        let moved = perm.permute(&table);
        for (old, new) in perm.pairs() {
            assert_eq!(moved[new.index()], old.get());
            assert_eq!(perm.inverse().apply(new), old);
        }
    }

    #[test]
    fn rejects_bad_input() {
        let f = Formation::thesis();
        let (p, _, _) = settled(&f, 0.0);
        let centroid = (5..=8).map(|k| p[k - 1]).sum::<Vector3<f64>>() / 4.0;
        assert_eq!(
            reassign_at_goal(&f, &p, &centroid),
            Err(ReassignError::NoDirection)
        );
        assert!(matches!(
            reassign_at_goal(&f, &p[..3], &centroid),
            Err(ReassignError::PositionCount { .. })
        ));
    }

    /// The ways of a re-labelling: followers from `p` to their new rest
    /// points, leaders to their new vertices.
    fn ways_of(f: &Formation, p: &[Vector3<f64>], re: &Reassignment) -> f64 {
        let r = f.roster();
        let rest = f.rest_positions(&ScaleVector::ONE);
        let world = |c: &Vector2<f64>| re.virtual_position.xy() + re.heading.to_world(c);
        let m = r.followers();
        let columns: Vec<usize> = (0..m)
            .map(|k| re.permutation.apply(Attribute::from_index(k)).index())
            .collect();
        let leaders = r
            .leader_attributes()
            .map(|old| {
                let new = re.permutation.apply(old);
                (p[old.index()].xy(), world(&rest[new.index()]))
            })
            .collect();
        let ways = Ways {
            from: p[..m].iter().map(|q| q.xy()).collect(),
            to: rest[..m].iter().map(world).collect(),
            leaders,
        };
        ways.clearance(&columns)
    }

    #[test]
    fn clear_ways_keep_the_least_distance_match() {
        let f = Formation::thesis();
        for step in 0..8 {
            let (p, _, goal) = settled(&f, step as f64 * PI / 4.0);
            let plain = reassign_at_goal(&f, &p, &goal).unwrap();
            let apart = reassign_at_goal_apart(&f, &p, &goal, Some(0.35)).unwrap();
            assert_eq!(plain, apart, "angle {step}·45°");
        }
    }

    /// The thesis formation without its front-right leader rests
    /// its four followers in one column 0.4 m apart; turned by ~100° at
    /// the goal, the least-distance match sends two of them along ways that
    /// pass 0.29 m apart, closer than two bodies touch (0.3 m).
    #[test]
    fn a_column_turned_at_a_goal_keeps_its_ways_apart() {
        let thesis = Formation::thesis();
        let alive = [true, true, true, true, false, true, true, true];
        let f = crate::containment::loss::shrink_to_survivors(&thesis, &alive)
            .unwrap()
            .formation;
        let (p, _, goal) = settled(&f, 100f64.to_radians());
        let plain = reassign_at_goal(&f, &p, &goal).unwrap();
        let apart = reassign_at_goal_apart(&f, &p, &goal, Some(0.35)).unwrap();
        let (near, far) = (ways_of(&f, &p, &plain), ways_of(&f, &p, &apart));
        assert!(near < 0.3, "{near}");
        assert!(far > 0.33, "{far}");
        // The leaders re-label alike; only the followers' match differs.
        assert_eq!(
            (plain.virtual_position, plain.heading),
            (apart.virtual_position, apart.heading)
        );
        let r = f.roster();
        for l in r.leader_attributes() {
            assert_eq!(plain.permutation.apply(l), apart.permutation.apply(l));
        }
    }

    #[test]
    fn permutations_in_lexicographic_order() {
        let mut p = vec![0, 1, 2];
        let mut seen = vec![p.clone()];
        while next_permutation(&mut p) {
            seen.push(p.clone());
        }
        assert_eq!(
            seen,
            vec![
                vec![0, 1, 2],
                vec![0, 2, 1],
                vec![1, 0, 2],
                vec![1, 2, 0],
                vec![2, 0, 1],
                vec![2, 1, 0]
            ]
        );
    }
}
