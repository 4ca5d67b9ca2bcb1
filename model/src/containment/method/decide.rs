//! The containment method's decide half: losses, the goal, V and the
//! control law (eq. 5.5-5.10, listings B.3, B.6).

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Vector3;
use shared::msg::{Beacon, BeaconFlags, Failure};

use crate::containment::crossing;
use crate::containment::law::LawError;
use crate::containment::separation::{self, Body, Separation, Stale};
use crate::containment::{
    attribute::Attribute, attribute::LeaderIndex, attribute::Post, formation::formation_status,
    law::Kinematics, law::follower_command, law::leader_command, loss::LossError, loss::Reattach,
    loss::shrink_to_survivors_with, polygon::Constraints, reassign::reassign_at_goal_apart,
    scaling::Scaling, scaling::spacing_vector,
};
use crate::failsafe::Motion;
use crate::method::Own;
use crate::neighbours::Neighbours;

use super::{Containment, Virtual, VirtualRule};

impl Containment {
    /// Every body this agent knows, by attribute (own state + beacons),
    /// each brought forward to our step ([`Self::brought_forward`]).
    pub(super) fn kinematics(&self, own: &Own, n: &Neighbours) -> BTreeMap<Attribute, Kinematics> {
        let bodies = n
            .alive()
            .map(|b| {
                let (position, velocity) = self.brought_forward(own.step, b);
                (b.id, position, velocity)
            })
            .chain([(own.id, own.position, own.velocity)]);
        bodies
            .filter_map(|(id, position, velocity)| {
                Some((
                    *self.assignment.get(&id)?,
                    Kinematics { position, velocity },
                ))
            })
            .collect()
    }

    /// Where neighbour `b` is at our `step`, and how fast it flies: brought
    /// forward at its velocity, since in real time a beacon may be a step
    /// older than our state (in lock-step all are of our step, and nothing
    /// moves). A stale one (real time) is where its vehicle is if its agent
    /// stalled after that beacon (docs/algorithms.md §8): its silence may
    /// be a stall, and the world stops a stalled vehicle, so bringing it
    /// forward for ever put it metres ahead of where it hovers, moving
    /// away from those about to fly into it.
    fn brought_forward(&self, step: u64, b: &Beacon) -> Motion {
        let velocity = shared::msg::v3(b.velocity);
        let position = shared::msg::v3(b.position);
        if let Some(stalled) = self.if_stalled(step, b) {
            // The later of its two stops: the same as brought forward
            // while it may still fly.
            return stalled[1];
        }
        let age = step as f64 - b.stamp.step as f64;
        let position = if age == 0.0 {
            position
        } else {
            position + age * self.dt * velocity
        };
        (position, velocity)
    }

    /// Real time, if `b` is stale at our `step`: where its vehicle is if its
    /// agent stalled, stopped a step sooner or not
    /// ([`crate::failsafe::Staleness::if_stalled`]).
    fn if_stalled(&self, step: u64, b: &Beacon) -> Option<[Motion; 2]> {
        let age = step.saturating_sub(b.stamp.step);
        let s = self.staleness.filter(|s| s.is_stale(age))?;
        let heard = (shared::msg::v3(b.position), shared::msg::v3(b.velocity));
        Some(s.if_stalled(heard.0, heard.1, age))
    }

    /// Real time: the neighbours whose beacons are stale, by attribute, as
    /// the bodies they may be ([`Self::if_stalled`]).
    pub(super) fn stale(&self, own: &Own, n: &Neighbours) -> Stale {
        n.alive()
            .filter_map(|b| {
                let stalled = self.if_stalled(own.step, b)?;
                let a = self.assignment.get(&b.id)?;
                Some((
                    *a,
                    stalled.map(|(position, command)| Body { position, command }),
                ))
            })
            .collect()
    }

    /// A vehicle heard alive before and missing now is lost: shrink the
    /// formation to the survivors (docs/algorithms.md §7). One never heard is waited for
    /// (its attribute's laws hold) rather than dropped.
    fn note_losses(&mut self, own: &Own, n: &Neighbours) {
        let alive: BTreeSet<u32> = n.alive().map(|b| b.id).chain([own.id]).collect();
        let lost: Vec<u32> = self
            .assignment
            .keys()
            .copied()
            .filter(|id| self.heard.contains(id) && !alive.contains(id))
            .collect();
        self.heard.extend(alive);
        if !lost.is_empty() {
            self.shrink(own.step, &lost);
        }
    }

    fn shrink(&mut self, step: u64, newly_lost: &[u32]) {
        self.lost.extend(newly_lost);
        let lost: Vec<u32> = self.lost.iter().copied().collect();
        let (base, base_assignment) = &self.base;
        let survives = |a: Attribute| {
            let holder = base_assignment.iter().find(|(_, x)| **x == a);
            holder.is_some_and(|(id, _)| !lost.contains(id))
        };
        let alive: Vec<bool> = base.roster().vehicle_attributes().map(survives).collect();
        let c = &self.setup.clearance;
        let spacing = 2.0 * c.radius_m + c.separation_margin_m;
        let shrunk = shrink_to_survivors_with(base, &alive, Reattach::NearestLeader, spacing);
        let survivors = match shrunk {
            Ok(s) => s,
            Err(e) => {
                let code = loss_failure(&e);
                return self.fail(step, code, format!("lost vehicle(s) {lost:?}: {e}"));
            }
        };
        self.assignment = base_assignment
            .iter()
            .filter_map(|(id, a)| Some((*id, survivors.renumbering.apply(*a)?)))
            .collect();
        let moved = self
            .assignment
            .iter()
            .filter(|(_, a)| survivors.moved.contains(a));
        self.crossing.retain(|id| self.assignment.contains_key(id));
        self.crossing.extend(moved.map(|(id, _)| *id));
        let lateral = self.setup.scaling.lateral();
        self.setup.formation = survivors.formation;
        self.setup.scaling = Scaling::new(
            &self.setup.formation,
            self.setup.clearance,
            self.setup.width_step_m,
        );
        self.setup.scaling.set_lateral(lateral);
        self.complete = false;
        tracing::warn!(agent = self.id, step, ?lost, redirected = ?survivors.redirected,
            reattached = ?survivors.reattached, leader = ?self.holder(LeaderIndex::FRONT_RIGHT),
            "formation shrunk to the survivors");
    }

    /// Whether there is a mission to fly this step, after taking in any
    /// loss; false once failed.
    pub(super) fn settle_roster(
        &mut self,
        own: &Own,
        n: &Neighbours,
        goals: &[Vector3<f64>],
    ) -> bool {
        if self.failure.is_some() || goals.is_empty() {
            return false;
        }
        self.check_agreement(own, n);
        self.note_losses(own, n);
        self.failure.is_none()
    }

    /// Everyone flies the lateral scale the scaler broadcast this step.
    pub(super) fn follow_scale(&mut self, own: &Own, n: &Neighbours) {
        if self.is_scaler(own.id) {
            return;
        }
        let scaler = self
            .holder(LeaderIndex::FRONT_RIGHT)
            .and_then(|id| n.get(id));
        if let Some(b) = scaler {
            self.setup.scaling.set_lateral(b.scale);
        }
    }

    /// Whether every agent decides step `step` on the same beacons, so that
    /// what all replicate (V's motion, the re-label at a goal, a crossing
    /// leader's arrival) may move on it: in lock-step, every neighbour's
    /// beacon of this step is in and this agent's own went out as sent.
    /// A beacon lost or corrupted on the way leaves its receivers with an
    /// older one; they then hold, and so does its sender, which knows
    /// (beyond the thesis, docs/algorithms.md §5). Under a keeper V is
    /// adopted from one agent anyway.
    pub(super) fn step_shared(&self, step: u64, n: &Neighbours) -> bool {
        self.rule == VirtualRule::Keeper
            || (self.unsent != Some(step) && n.alive().all(|b| b.stamp.step == step))
    }

    /// V moves iff every step-k beacon and this agent say complete and
    /// none says blocked (listing B.1 l. 346: V waits for the formation).
    /// Under a keeper only its own verdict counts: in lock-step all verdicts
    /// are the same (same table), and in real time the others' are taken on
    /// staler views of the same positions.
    pub(super) fn may_move(&self, n: &Neighbours) -> bool {
        let own_blocked = self.look.blocked || self.hold_v;
        let complete = self.rule == VirtualRule::Keeper
            || n.alive()
                .all(|b| b.flags.contains(BeaconFlags::FORMATION_COMPLETE));
        let blocked = n
            .alive()
            .any(|b| b.flags.contains(BeaconFlags::PATH_BLOCKED));
        self.complete && complete && !own_blocked && !blocked
    }

    /// Counts neighbours whose V or assignment differs from ours: with the
    /// same beacons there are none.
    fn check_agreement(&mut self, own: &Own, n: &Neighbours) {
        let v = self.v.position;
        let digest = self.digest();
        // Under a keeper, V is adopted from it a beacon late by design.
        let compare_v = self.rule == VirtualRule::Replicated;
        let differs = |b: &&Beacon| {
            (compare_v && (shared::msg::v3(b.reference) - v).norm() > 1e-9)
                || b.assignment_hash != digest
        };
        if let Some(b) = n.alive().find(differs) {
            self.disagreements += 1;
            if self.disagreements.is_power_of_two() {
                tracing::warn!(
                    agent = self.id,
                    step = own.step,
                    with = b.id,
                    count = self.disagreements,
                    "neighbour disagrees on V or attributes"
                );
            }
        }
    }

    /// V reached goal `goal_index`: the next goal with an attribute change
    /// (thesis ch. 6, listing B.6, in any direction), or hold after the last (listing B.1 l. 493).
    pub(super) fn on_goal(
        &mut self,
        step: u64,
        goals: &[Vector3<f64>],
        table: &BTreeMap<Attribute, Kinematics>,
    ) {
        self.complete = false;
        self.holding = true;
        // A re-labelling lays everyone out afresh: nobody is crossing now.
        self.crossing.clear();
        if self.goal_index + 1 >= goals.len() {
            self.goal_index = goals.len();
            self.done = true;
            tracing::info!(agent = self.id, step, "last goal reached: holding");
            return;
        }
        let roster = self.setup.formation.roster();
        let positions: Option<Vec<Vector3<f64>>> = roster
            .vehicle_attributes()
            .map(|a| table.get(&a).map(|k| k.position))
            .collect();
        let Some(positions) = positions else {
            tracing::warn!(
                agent = self.id,
                step,
                "goal reached but a position is unknown: holding"
            );
            return;
        };
        self.relabel_from(step, &positions, goals);
    }

    /// The attribute change at the current goal (thesis ch. 6, any direction)
    /// from `positions` (indexed by attribute), towards the next goal.
    pub(super) fn relabel_from(
        &mut self,
        step: u64,
        positions: &[Vector3<f64>],
        goals: &[Vector3<f64>],
    ) {
        // Straight ways at least the separation distance apart, if a
        // match allows (beyond the thesis, `containment::reassign`).
        let apart = Separation::for_clearance(&self.setup.clearance, self.dt).distance_m;
        let next = &goals[self.goal_index + 1];
        match reassign_at_goal_apart(&self.setup.formation, positions, next, Some(apart)) {
            Ok(re) => {
                self.v_velocity = Vector3::zeros();
                for a in self.assignment.values_mut() {
                    *a = re.permutation.apply(*a);
                }
                self.base = (self.setup.formation.clone(), self.assignment.clone());
                self.lost.clear();
                self.v = Virtual {
                    position: re.virtual_position,
                    heading: re.heading,
                };
                self.goal_index += 1;
                tracing::info!(agent = self.id, step, goal = self.goal_index,
                    attribute = ?self.attribute(), "goal reached: attribute change");
            }
            Err(e) => self.fail(
                step,
                Failure::Other,
                format!("attribute change at goal {}: {e}", self.goal_index),
            ),
        }
    }

    /// The attributes of the leaders still crossing.
    fn crossing_attributes(&self) -> Vec<Attribute> {
        let a = self
            .crossing
            .iter()
            .filter_map(|id| self.assignment.get(id));
        a.copied().collect()
    }

    /// Drops the leaders that have reached their new vertex.
    pub(super) fn note_arrivals(&mut self, table: &BTreeMap<Attribute, Kinematics>) {
        let c = self
            .setup
            .formation
            .constraints(self.v.heading, self.setup.scaling.scale());
        let assignment = &self.assignment;
        self.crossing.retain(|id| {
            assignment
                .get(id)
                .is_some_and(|a| !crossing::arrived(&c, table, *a))
        });
    }

    /// Largest `‖p_i − p_j − δ_ij‖` over leader i's in-edges (listing B.3).
    fn constraint_error(
        &self,
        c: &Constraints<'_>,
        me: Attribute,
        table: &BTreeMap<Attribute, Kinematics>,
    ) -> f64 {
        let Some(p) = table.get(&me).map(|k| k.position) else {
            return 0.0;
        };
        self.topology()
            .neighbours(me)
            .iter()
            .filter_map(|&(j, _)| Some(p - table.get(&j)?.position - c.delta(me, j)?))
            .map(|e| e.norm())
            .fold(0.0, f64::max)
    }

    /// Eq. 5.5-5.7 for a leader, 5.8-5.10 for a follower; also this agent's
    /// verdict on the formation (listing B.3) and its tracking error, for
    /// its next beacon.
    pub(super) fn control(
        &mut self,
        own: &Own,
        table: &BTreeMap<Attribute, Kinematics>,
        stale: &Stale,
    ) -> Vector3<f64> {
        let Some(me) = self.attribute() else {
            return Vector3::zeros();
        };
        let (complete, error, u) = self.law(me, table);
        self.complete = complete;
        self.tracking_error = error;
        let u = u.unwrap_or_else(|e| {
            tracing::warn!(agent = self.id, step = own.step, "{e}: holding");
            Vector3::zeros()
        });
        self.keep_clear(me, u, table, stale)
    }

    /// `u` after yielding to every body that outranks this one, each on
    /// its own law's command (beyond the thesis, `containment::separation`),
    /// and in real time to the `stale` ones and those they hold up.
    fn keep_clear(
        &mut self,
        me: Attribute,
        u: Vector3<f64>,
        table: &BTreeMap<Attribute, Kinematics>,
        stale: &Stale,
    ) -> Vector3<f64> {
        let Some(sep) = self.separation else {
            return u;
        };
        let (formation, gains) = (&self.setup.formation, &self.setup.gains);
        let c = formation.constraints(self.v.heading, self.setup.scaling.scale());
        let crossing = self.crossing_attributes();
        let gain = self.setup.spacing_gain;
        let room = self.setup.clearance.spacing_m();
        let mut laws = separation::commands(formation, &c, (gain, gains), table, &crossing, room);
        laws.insert(me, u);
        let out = separation::yield_command(formation.roster(), &c, table, &laws, me, (sep, stale));
        let out = out.unwrap_or(u);
        if out != u {
            self.yielded += 1;
            tracing::debug!(agent = self.id, law = ?u, flown = ?out, "keeping clear");
        }
        out
    }

    fn law(
        &self,
        me: Attribute,
        table: &BTreeMap<Attribute, Kinematics>,
    ) -> (bool, f64, Result<Vector3<f64>, LawError>) {
        let (formation, gains) = (&self.setup.formation, &self.setup.gains);
        let c = formation.constraints(self.v.heading, self.setup.scaling.scale());
        let status = formation_status(formation.topology(), &c, table);
        let complete = status.is_ok_and(|s| s.is_complete());
        let error = self.constraint_error(&c, me, table);
        // Leaders crossing to a new vertex are taken at their places, and
        // wait for the followers to settle before they cross.
        let moving = self.crossing_attributes();
        let room = self.setup.clearance.spacing_m();
        if let Some(v) = crossing::held(formation, &c, table, &moving, me, room) {
            return (complete, error, Ok(v));
        }
        let table = &*crossing::view(table, &moving, me, &c);
        if formation.roster().post(me) == Some(Post::Follower) {
            let u = follower_command(formation.topology(), me, table, gains);
            return (complete, 0.0, u);
        }
        let s = spacing_vector(self.setup.spacing_gain, &c, table); // eq. 5.7, listing B.7
        let u = leader_command(formation.topology(), &c, &s, me, table, gains);
        (complete, error, u)
    }
}

/// The beacon's failure code for a loss the formation cannot absorb.
pub(super) fn loss_failure(e: &LossError) -> Failure {
    match e {
        LossError::TooFewLeaders { .. } => Failure::TooFewLeaders,
        e if e.is_follower_cut_off() => Failure::FollowerCutOff,
        _ => Failure::Other,
    }
}
