//! The containment control laws (thesis eq. 5.1-5.10, listing B.1):
//! leaders eq. 5.1-5.3, scaled 5.5-5.7; followers eq. 5.8-5.10.
//!
//! Each agent computes its own velocity command from its neighbours'
//! broadcast positions and velocities; nothing here does I/O.
//!
//! Sign: with `u_i = −(1/γ_i)(k_p ξ_i − Σ_j a_ij ṗ_j)` a leader whose
//! `p_i − p_j` exceeds its constraint `δ_ij` has `ξ_i` along the excess and
//! is driven back against it (listing B.1 line 431,
//! `-1/Ganma_i*(kp*Guzai_Hat_i-Weight_vector)`), while the velocity term
//! makes it move with its neighbours. The tests show both.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use thiserror::Error;

use super::attribute::{Attribute, Post};
use super::polygon::{Constraints, ScaleVector};
use super::topology::Topology;

/// The thesis's control period (s).
pub const THESIS_DT_S: f64 = 0.2;

/// What one agent broadcasts (and V's state, which every agent advances).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Kinematics {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

/// Where an agent looks up its neighbours' latest kinematics.
pub trait KinematicsTable {
    fn kinematics(&self, a: Attribute) -> Option<Kinematics>;
}

/// A table indexed by attribute: entry 0 is attribute 1, V last.
impl KinematicsTable for [Kinematics] {
    fn kinematics(&self, a: Attribute) -> Option<Kinematics> {
        self.get(a.index()).copied()
    }
}

impl KinematicsTable for Vec<Kinematics> {
    fn kinematics(&self, a: Attribute) -> Option<Kinematics> {
        self.as_slice().kinematics(a)
    }
}

impl KinematicsTable for BTreeMap<Attribute, Kinematics> {
    fn kinematics(&self, a: Attribute) -> Option<Kinematics> {
        self.get(&a).copied()
    }
}

/// Gains of eq. 5.1 / 5.5 / 5.8.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// k_p (listing B.1 `kp = 0.5`).
    pub kp: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            kp: crate::containment::spec::THESIS_KP,
        }
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum LawError {
    #[error("{agent}: no kinematics for neighbour {neighbour}")]
    MissingNeighbour { agent: String, neighbour: String },
    #[error("{agent} is not a {expected}")]
    WrongRole {
        agent: String,
        expected: &'static str,
    },
}

/// Leader velocity command, eq. 5.5 (eq. 5.1 with `s = 1`).
/// `constraints` carries the geometry in force; `s` is the scaling vector
/// of eq. 5.7 applied on top (use [`ScaleVector::ONE`] for none).
pub fn leader_command(
    topology: &Topology,
    constraints: &Constraints<'_>,
    s: &ScaleVector,
    leader: Attribute,
    nbrs: &(impl KinematicsTable + ?Sized),
    gains: &Gains,
) -> Result<Vector3<f64>, LawError> {
    let r = topology.roster();
    if !matches!(r.post(leader), Some(Post::Leader(_))) {
        return Err(LawError::WrongRole {
            agent: r.label(leader),
            expected: "leader",
        });
    }
    let offset = |j| constraints.delta_scaled(leader, j, s).unwrap_or_default(); // δ̂_ij = s ⊙ δ_ij, eq. 5.7
    consensus(topology, leader, nbrs, gains, offset)
}

/// Follower velocity command, eq. 5.8-5.10: no displacement term, so a
/// follower settles at a convex combination of its neighbours.
pub fn follower_command(
    topology: &Topology,
    follower: Attribute,
    nbrs: &(impl KinematicsTable + ?Sized),
    gains: &Gains,
) -> Result<Vector3<f64>, LawError> {
    let r = topology.roster();
    if r.post(follower) != Some(Post::Follower) {
        return Err(LawError::WrongRole {
            agent: r.label(follower),
            expected: "follower",
        });
    }
    consensus(topology, follower, nbrs, gains, |_| Vector3::zeros())
}

/// Shared body of eq. 5.1 / 5.5 / 5.8 for agent i with offsets `d(j)`.
fn consensus(
    topology: &Topology,
    i: Attribute,
    nbrs: &(impl KinematicsTable + ?Sized),
    gains: &Gains,
    d: impl Fn(Attribute) -> Vector3<f64>,
) -> Result<Vector3<f64>, LawError> {
    let own = lookup(topology, i, i, nbrs)?;
    let mut xi = Vector3::zeros();
    let mut feed = Vector3::zeros();
    for &(j, a_ij) in topology.neighbours(i) {
        let nj = lookup(topology, i, j, nbrs)?;
        xi += a_ij * (own.position - nj.position - d(j)); // ξ̂_i eq. 5.6 (ξ_i 5.3; ξ_k 5.10 with d = 0)
        feed += a_ij * nj.velocity; // Σ_j a_ij ṗ_j, eq. 5.1 / 5.5 / 5.8
    }
    let gamma = topology.gamma(i); // γ_i = Σ_j a_ij, eq. 5.2 / 5.9; > 0 by validation
    Ok(-(gains.kp * xi - feed) / gamma) // u_i eq. 5.1 / 5.5, u_k eq. 5.8
}

fn lookup(
    topology: &Topology,
    agent: Attribute,
    j: Attribute,
    nbrs: &(impl KinematicsTable + ?Sized),
) -> Result<Kinematics, LawError> {
    nbrs.kinematics(j).ok_or_else(|| {
        let r = topology.roster();
        LawError::MissingNeighbour {
            agent: r.label(agent),
            neighbour: r.label(j),
        }
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::containment::attribute::Roster;
    use crate::containment::polygon::{Heading, Polygon};

    fn attr(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    /// Every vehicle exactly at its thesis slot, V at the origin, all still.
    fn at_rest(p: &Polygon) -> Vec<Kinematics> {
        let c = Constraints::new(
            p,
            Roster::THESIS,
            Heading::from_angle(0.0),
            ScaleVector::ONE,
        );
        let v = Vector3::zeros();
        let mut table = vec![Kinematics::default(); 9];
        for l in 5..=8 {
            table[l - 1].position = c.target(attr(l as u16), &v).unwrap();
        }
        table
    }

    fn cmd(table: &[Kinematics], leader: u16, s: ScaleVector) -> Vector3<f64> {
        let (t, p) = (Topology::thesis(), Polygon::thesis());
        let c = Constraints::new(
            &p,
            Roster::THESIS,
            Heading::from_angle(0.0),
            ScaleVector::ONE,
        );
        leader_command(&t, &c, &s, attr(leader), table, &Gains::default()).unwrap()
    }

    #[test]
    fn leader_on_its_constraints_stays() {
        let table = at_rest(&Polygon::thesis());
        assert!(cmd(&table, 5, ScaleVector::ONE).norm() < 1e-12);
    }

    #[test]
    fn leader_off_its_constraint_moves_toward_it() {
        let mut table = at_rest(&Polygon::thesis());
        table[4].position.x += 1.0; // L5 1 m too far forward
        // ξ_5 = (a_56 + a_57 + a_59)·(1,0,0) = 0.5 x̂, γ_5 = 0.5:
        // u_5 = −(0.5·0.5 x̂ − 0)/0.5 = −0.5 x̂ (hand-computed).
        let u = cmd(&table, 5, ScaleVector::ONE);
        assert!((u - Vector3::new(-0.5, 0.0, 0.0)).norm() < 1e-12, "{u}");
        // One step of p += dt·u brings it closer.
        let after = table[4].position + THESIS_DT_S * u;
        assert!((after.x - (-0.8)).abs() < 1.0);
    }

    #[test]
    fn leader_height_follows_the_same_law() {
        let mut table = at_rest(&Polygon::thesis());
        table[6].position.z -= 0.4; // L7 40 cm low
        let u = cmd(&table, 7, ScaleVector::ONE);
        // ξ_7 = (0.2 + 0.1)·(−0.4 ẑ), u = −0.5·ξ/0.3 = +0.2 ẑ.
        assert!((u - Vector3::new(0.0, 0.0, 0.2)).norm() < 1e-12, "{u}");
    }

    #[test]
    fn leader_moves_with_neighbours() {
        let mut table = at_rest(&Polygon::thesis());
        let vel = Vector3::new(0.5, 0.0, 0.0);
        [4, 5, 6, 8].iter().for_each(|&k| table[k].velocity = vel);
        // Σ a ṗ / γ = (0.1 + 0.2 + 0.2)·0.5 / 0.5 = 0.5 (V and L6, L7 move).
        assert!((cmd(&table, 5, ScaleVector::ONE) - vel).norm() < 1e-12);
    }

    #[test]
    fn scaling_vector_scales_lateral_offsets() {
        let table = at_rest(&Polygon::thesis());
        // With s_lat = 0.5 L5 wants to be 1.5 m from L6 and 0.75 m right of V:
        // ξ_5 = 0.1·(0, −1.5) + 0.2·(0, −0.75) = (0, −0.3); u = (0, +0.3).
        let u = cmd(&table, 5, ScaleVector::lateral(0.5));
        assert!((u - Vector3::new(0.0, 0.3, 0.0)).norm() < 1e-12, "{u}");
    }

    #[test]
    fn follower_is_pulled_to_weighted_neighbours() {
        let mut table = at_rest(&Polygon::thesis());
        table[0].position = Vector3::new(5.0, 0.0, 0.0); // F1
        let t = Topology::thesis();
        let u = follower_command(&t, attr(1), &table, &Gains::default()).unwrap();
        // ξ_1 = Σ a (p_1 − p_j), γ_1 = 0.6.
        let mut xi = Vector3::zeros();
        for &(j, a) in t.neighbours(attr(1)) {
            xi += a * (table[0].position - table[j.index()].position);
        }
        assert!((u - (-0.5 * xi / 0.6)).norm() < 1e-12);
        assert!(u.x < 0.0);
    }

    #[test]
    fn errors_name_agent_and_neighbour() {
        let t = Topology::thesis();
        let table = vec![Kinematics::default(); 3];
        let e = follower_command(&t, attr(1), &table, &Gains::default()).unwrap_err();
        assert_eq!(e.to_string(), "F1: no kinematics for neighbour L5");
        let e = follower_command(&t, attr(5), &table, &Gains::default()).unwrap_err();
        assert_eq!(e.to_string(), "L5 is not a follower");
    }
}
