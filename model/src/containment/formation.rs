//! A topology with its leader polygon, and the formation-complete test
//! (listing B.3 `formation_judge`).

use nalgebra::{Vector2, Vector3};
use thiserror::Error;

use super::attribute::{Attribute, LeaderIndex, Roster};
use super::law::{KinematicsTable, LawError};
use super::polygon::{Constraints, Heading, Polygon, ScaleVector};
use super::topology::Topology;
use crate::hull::ConvexHull;

/// A leader is "on" its constraints within this (listing B.3: 0.2 m).
pub const CONSTRAINT_TOLERANCE_M: f64 = 0.2;

#[derive(Debug, Error, PartialEq, Eq)]
pub enum FormationError {
    #[error("the topology has {leaders} leaders but the polygon {vertices} vertices")]
    LeaderCount { leaders: usize, vertices: usize },
}

/// A topology and a polygon that agree on the leaders.
#[derive(Clone, Debug, PartialEq)]
pub struct Formation {
    topology: Topology,
    polygon: Polygon,
}

impl Formation {
    pub fn new(topology: Topology, polygon: Polygon) -> Result<Self, FormationError> {
        let (leaders, vertices) = (topology.roster().leaders(), polygon.len());
        if leaders != vertices {
            return Err(FormationError::LeaderCount { leaders, vertices });
        }
        Ok(Self { topology, polygon })
    }

    /// Fig. 5.3 topology with the listing B.4 rectangle.
    pub fn thesis() -> Self {
        Self::new(Topology::thesis(), Polygon::thesis()).expect("4 leaders, 4 vertices")
    }

    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    pub fn polygon(&self) -> &Polygon {
        &self.polygon
    }

    pub fn roster(&self) -> Roster {
        self.topology.roster()
    }

    pub fn constraints(&self, heading: Heading, scale: ScaleVector) -> Constraints<'_> {
        Constraints::new(&self.polygon, self.roster(), heading, scale)
    }

    /// Local (forward, left) position of every agent once settled with the
    /// geometry scaled by `scale`: leaders at their vertices, followers
    /// where eq. 5.8 comes to rest, V at the origin. Indexed by attribute.
    pub fn rest_positions(&self, scale: &ScaleVector) -> Vec<Vector2<f64>> {
        let r = self.roster();
        let leaders: Vec<Vector2<f64>> = (0..r.leaders())
            .map(|k| {
                scale.apply(
                    &self
                        .polygon
                        .vertex(LeaderIndex(k as u16))
                        .unwrap_or_default(),
                )
            })
            .collect();
        let mix = self.topology.follower_mixing();
        let followers = mix.row_iter().map(|row| {
            row.iter()
                .zip(&leaders)
                .map(|(c, p)| *c * p)
                .sum::<Vector2<f64>>()
        });
        followers
            .chain(leaders.iter().copied())
            .chain([Vector2::zeros()])
            .collect()
    }
}

/// What [`formation_status`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct FormationStatus {
    /// Largest `‖p_i − p_j − δ_ij‖` over the edges into leaders (metres).
    pub worst_constraint_error_m: f64,
    /// Followers not strictly inside the leaders' xy convex hull.
    pub followers_outside: Vec<Attribute>,
}

impl FormationStatus {
    /// Listing B.3: leaders within 0.2 m of their constraints and every
    /// follower strictly inside the leaders' hull.
    pub fn is_complete(&self) -> bool {
        self.is_complete_within(CONSTRAINT_TOLERANCE_M)
    }

    /// The same with the leaders within `tolerance_m` of their constraints
    /// (widened in the air, `super::tolerance`).
    pub fn is_complete_within(&self, tolerance_m: f64) -> bool {
        self.worst_constraint_error_m <= tolerance_m && self.followers_outside.is_empty()
    }
}

/// Checks every edge into a leader against `constraints` (the geometry in
/// force, without the eq. 5.7 gain), in 3-D, and every follower against the
/// hull of the leaders' xy positions. A degenerate hull contains no one.
pub fn formation_status(
    topology: &Topology,
    constraints: &Constraints<'_>,
    nbrs: &(impl KinematicsTable + ?Sized),
) -> Result<FormationStatus, LawError> {
    let r = topology.roster();
    let pos = |a: Attribute| {
        nbrs.kinematics(a)
            .map(|k| k.position)
            .ok_or_else(|| LawError::MissingNeighbour {
                agent: "formation check".to_owned(),
                neighbour: r.label(a),
            })
    };
    let mut worst: f64 = 0.0;
    for leader in r.leader_attributes() {
        for &(j, _) in topology.neighbours(leader) {
            let delta = constraints.delta(leader, j).unwrap_or_default();
            worst = worst.max((pos(leader)? - pos(j)? - delta).norm());
        }
    }
    let corners = r
        .leader_attributes()
        .map(|l| pos(l).map(|p| p.xy()))
        .collect::<Result<Vec<_>, _>>()?;
    let hull = ConvexHull::new(&corners).ok();
    let mut outside = Vec::new();
    for f in r.follower_attributes() {
        let p = pos(f)?.xy();
        if !hull.as_ref().is_some_and(|h| h.strictly_contains(&p)) {
            outside.push(f);
        }
    }
    Ok(FormationStatus {
        worst_constraint_error_m: worst,
        followers_outside: outside,
    })
}

/// [`formation_status`] reduced to its verdict.
pub fn formation_complete(
    topology: &Topology,
    constraints: &Constraints<'_>,
    nbrs: &(impl KinematicsTable + ?Sized),
) -> Result<bool, LawError> {
    formation_status(topology, constraints, nbrs).map(|s| s.is_complete())
}

/// World positions of every agent at rest around V (a test and seeding aid).
pub fn rest_world_positions(
    formation: &Formation,
    v_pos: &Vector3<f64>,
    heading: Heading,
    scale: &ScaleVector,
) -> Vec<Vector3<f64>> {
    formation
        .rest_positions(scale)
        .iter()
        .map(|local| {
            let w = heading.to_world(local);
            v_pos + Vector3::new(w.x, w.y, 0.0)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::containment::law::Kinematics;

    fn table(positions: &[Vector3<f64>]) -> Vec<Kinematics> {
        positions
            .iter()
            .map(|&position| Kinematics {
                position,
                velocity: Vector3::zeros(),
            })
            .collect()
    }

    fn at_rest() -> (Formation, Vec<Kinematics>) {
        let f = Formation::thesis();
        let v = Vector3::new(1.0, 2.0, 2.5);
        let h = Heading::from_angle(0.3);
        let t = table(&rest_world_positions(&f, &v, h, &ScaleVector::ONE));
        (f, t)
    }

    fn status(f: &Formation, t: &[Kinematics]) -> FormationStatus {
        let c = f.constraints(Heading::from_angle(0.3), ScaleVector::ONE);
        formation_status(f.topology(), &c, t).unwrap()
    }

    #[test]
    fn rest_positions_are_complete() {
        let (f, t) = at_rest();
        let s = status(&f, &t);
        assert!(s.worst_constraint_error_m < 1e-9, "{s:?}");
        assert!(s.is_complete());
    }

    #[test]
    fn leader_off_by_more_than_tolerance_is_incomplete() {
        let (f, mut t) = at_rest();
        t[6].position.y += 0.25;
        assert!(!status(&f, &t).is_complete());
        t[6].position.y -= 0.1;
        assert!(status(&f, &t).is_complete());
    }

    #[test]
    fn follower_outside_hull_is_named() {
        let (f, mut t) = at_rest();
        t[2].position = t[8].position; // F3 at V, ahead of the front edge
        assert_eq!(
            status(&f, &t).followers_outside,
            vec![Attribute::new(3).unwrap()]
        );
    }

    #[test]
    fn leader_count_must_match() {
        let p = Polygon::regular(6, 1.5, 0.8).unwrap();
        let e = Formation::new(Topology::thesis(), p).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the topology has 4 leaders but the polygon 6 vertices"
        );
    }
}
