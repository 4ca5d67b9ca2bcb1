//! The formation-containment method as one agent runs it (thesis ch. 5-6,
//! thesis ch. 5-6, docs/algorithms.md §5-§7): its attribute, the virtual leader V, the scaling in
//! force and the velocity this vehicle flies — from its own sensors and its
//! neighbours' beacons only.
//!
//! V has no body and no process: every agent advances its own copy, and all
//! copies agree because each is advanced by the same rule from the same
//! inputs (the step protocol gives every agent the same step-k beacons):
//!
//! * `decide(k)` moves V by `dt · v_V` iff every beacon of step k, and the
//!   agent's own, says FORMATION_COMPLETE (each agent's verdict on the
//!   positions of step k−1, listing B.3) and none says PATH_BLOCKED (the
//!   front leaders' LiDAR at step k, listing B.5);
//! * the lateral scale in force is the one the attribute-(M+1) leader (the
//!   "scaler") broadcasts at step k: it alone runs the shrink/restore state
//!   machine, on its own scan and the OBSTACLE_SEEN / PATH_BLOCKED flags it
//!   heard, because only it has its returns to measure the gap with;
//! * at a goal with another after it, every agent re-labels from the same
//!   step-k positions (thesis ch. 6); after a loss every agent shrinks the
//!   formation to the same survivors (docs/algorithms.md §7, [`crate::containment::loss`]);
//! * an agent that gives up says why in its beacon: FAILED and a
//!   [`Failure`] code (`TooFewLeaders`, `FollowerCutOff` for a loss the
//!   formation cannot absorb, `GapTooNarrow` with `gap_m` for an
//!   impassable chokepoint, `Other` otherwise).

use std::collections::{BTreeMap, BTreeSet};

use crate::scenario::{Scenario, VehicleRole};
use nalgebra::Vector3;
use shared::msg::{Beacon, BeaconFlags, Failure, LidarScan};
use thiserror::Error;

use crate::containment::reassign::virtual_for_front_pair;
use crate::containment::separation::Separation;
use crate::containment::{
    attribute::Attribute, attribute::LeaderIndex, attribute::Post, formation::Formation,
    law::Kinematics, polygon::Heading, scaling::Corridor, scaling::Scaling,
    setup::ContainmentSetup, setup::SetupError, tolerance::PositionEstimate,
    tolerance::TrackingSpread, topology::Topology, virtual_leader::VirtualMotion,
    virtual_leader::goal_reached,
};
use crate::failsafe::Staleness;
use crate::method::{Method, Own};
use crate::neighbours::Neighbours;
use crate::perception::chokepoint::Mount;

mod decide;
mod keeper;
mod observe;
pub use keeper::VirtualRule;

/// Blocked with nothing left to try (Stuck, Misaligned) for this many
/// scaling steps: the mission cannot be flown.
const STALL_PATIENCE_STEPS: u32 = 25;

/// Why the method cannot be built for this vehicle.
#[derive(Debug, Error)]
pub enum BuildError {
    #[error("the scenario has no [containment] table")]
    NoSpec,
    #[error("the mission has no goal")]
    NoGoal,
    #[error("vehicle {0} is not in the scenario")]
    UnknownVehicle(u32),
    #[error("the {0} front leader has no vehicle")]
    NoFrontLeader(&'static str),
    #[error(transparent)]
    Setup(#[from] SetupError),
}

/// What the agent's own LiDAR says this step.
#[derive(Debug, Clone, Copy, Default)]
struct Look {
    /// An unexplained return where the default-width swarm would fly.
    seen: bool,
    /// Front leaders: a return on the half-line ahead (listing B.5).
    blocked: bool,
    /// Front leaders: the free corridor ahead of the front edge.
    corridor: Option<Corridor>,
}

/// V as every agent advances it.
#[derive(Debug, Clone, Copy)]
struct Virtual {
    position: Vector3<f64>,
    heading: Heading,
}

pub struct Containment {
    id: u32,
    setup: ContainmentSetup,
    speed: f64,
    dt: f64,
    mount: Option<Mount>,
    /// Vehicle id -> attribute (followers 1..M, leaders M+1..N).
    assignment: BTreeMap<u32, Attribute>,
    v: Virtual,
    /// V's motion at the last decision (its velocity, for the laws and the
    /// beacon).
    v_velocity: Vector3<f64>,
    /// Who advances V: every agent alike (lock-step) or its keeper.
    rule: VirtualRule,
    /// Real time: the step whose beacons the pending re-label at the
    /// current goal is computed from.
    relabel: Option<u64>,
    /// Real time: the step whose beacons the attributes at the current
    /// goal came from (none before the first attribute change).
    relabeled_at: Option<u64>,
    /// Real time: this vehicle's own recent positions, by step.
    own_track: keeper::Track,
    goal_index: usize,
    /// Ids ever heard alive: one missing later is lost.
    heard: BTreeSet<u32>,
    /// The formation and assignment every loss since the last re-label is
    /// taken from, with everyone lost since: shrinking from here with the
    /// whole lost set gives the same formation however the losses were
    /// noticed (one at a time or together, as survivors in real time may).
    base: (Formation, BTreeMap<u32, Attribute>),
    lost: BTreeSet<u32>,
    look: Look,
    /// Scaler: its state machine holds V this step.
    hold_v: bool,
    /// Scaler: the scaling before this step's update, put back if this
    /// step's beacon (which carries the new scale) does not go out.
    scaling_before: Scaling,
    /// The last step whose beacon did not reach the neighbours as sent.
    unsent: Option<u64>,
    /// This agent's verdict on the formation at its last decision.
    complete: bool,
    holding: bool,
    done: bool,
    /// Why the mission cannot be flown, once known (code for the beacon).
    failure: Option<(Failure, String)>,
    /// Width of the gap that made the chokepoint impassable, m.
    gap_m: Option<f64>,
    /// With a failure about the way ahead: the width the swarm needs, and
    /// how far the gap lies off its path, m (0: not part of the failure).
    needed_m: f64,
    offset_m: f64,
    stalled: u32,
    tracking_error: f64,
    disagreements: u64,
    /// Keeping clear of the bodies that outrank this one; `None`: the
    /// thesis's laws alone.
    separation: Option<Separation>,
    /// Steps at which keeping clear changed the law's command.
    yielded: u64,
    /// Leaders (vehicle ids) on their way to a vertex a loss handed them.
    crossing: BTreeSet<u32>,
    /// Real time: when a neighbour's beacon is too old to take it as flying
    /// its law; `None` in lock-step, where nothing is ever late.
    staleness: Option<Staleness>,
    /// How far this vehicle lands from where its commands put it: widens
    /// the formation test and the known-vehicle radius in the air.
    spread: TrackingSpread,
    /// This vehicle's filtered position, and the step it is of.
    estimate: PositionEstimate,
    estimated: Option<(u64, Vector3<f64>)>,
    /// Steps in a row the air has held this vehicle off its track.
    blown: u32,
}

impl Containment {
    pub fn new(s: &Scenario, id: u32) -> Result<Self, BuildError> {
        let spec = s.containment.as_ref().ok_or(BuildError::NoSpec)?;
        if id as usize >= s.vehicles.len() {
            return Err(BuildError::UnknownVehicle(id));
        }
        let setup = ContainmentSetup::new(spec, s.collision_radius)?;
        let scaling_before = setup.scaling;
        let assignment = initial_assignment(s, spec.followers);
        let goal = s.goal_list().first().map(|g| shared::msg::v3(*g));
        let goal = goal.ok_or(BuildError::NoGoal)?;
        let v = initial_virtual(s, &setup, &assignment, &goal)?;
        let separation = Some(Separation::for_clearance(&setup.clearance, s.dt));
        Ok(Self {
            base: (setup.formation.clone(), assignment.clone()),
            id,
            mount: s.has_lidar(id).then(|| Mount::new(&s.lidar)),
            speed: s.speed,
            dt: s.dt,
            setup,
            assignment,
            lost: BTreeSet::new(),
            v,
            v_velocity: Vector3::zeros(),
            rule: VirtualRule::Replicated,
            relabel: None,
            relabeled_at: None,
            own_track: keeper::Track::default(),
            goal_index: 0,
            heard: BTreeSet::new(),
            look: Look::default(),
            hold_v: false,
            scaling_before,
            unsent: None,
            complete: false,
            holding: false,
            done: false,
            failure: None,
            gap_m: None,
            needed_m: 0.0,
            offset_m: 0.0,
            stalled: 0,
            tracking_error: 0.0,
            disagreements: 0,
            separation,
            yielded: 0,
            crossing: BTreeSet::new(),
            staleness: None,
            spread: TrackingSpread::default(),
            estimate: PositionEstimate::default(),
            estimated: None,
            blown: 0,
        })
    }

    /// Who advances V ([`VirtualRule::Keeper`] for the wall clock).
    pub fn with_rule(mut self, rule: VirtualRule) -> Self {
        self.rule = rule;
        self
    }

    /// Real time: neighbours whose beacons are stale by `s` are taken where
    /// a stalled vehicle would be, and yielded to (docs/algorithms.md §8).
    pub fn with_staleness(mut self, s: Staleness) -> Self {
        self.staleness = Some(s);
        self
    }

    /// This agent's attribute, if it still has one.
    pub fn attribute(&self) -> Option<Attribute> {
        self.assignment.get(&self.id).copied()
    }

    /// V's position as this agent advances it.
    pub fn virtual_position(&self) -> Vector3<f64> {
        self.v.position
    }

    pub fn lateral_scale(&self) -> f64 {
        self.setup.scaling.lateral()
    }

    /// The formation in force (shrunk after a loss).
    pub fn formation(&self) -> &Formation {
        &self.setup.formation
    }

    /// Vehicle id -> attribute, as this agent holds it.
    pub fn assignment(&self) -> &BTreeMap<u32, Attribute> {
        &self.assignment
    }

    /// The vehicle at the front-right vertex, which runs the scaling.
    pub fn scaler(&self) -> Option<u32> {
        self.holder(LeaderIndex::FRONT_RIGHT)
    }

    /// The goal V is heading for (the goal count once the last is reached).
    pub fn goal_index(&self) -> usize {
        self.goal_index
    }

    /// The last goal is reached: holding.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// This agent's verdict on the formation at its last decision.
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// Steps at which keeping clear changed the law's command.
    pub fn yielded(&self) -> u64 {
        self.yielded
    }

    /// Leaders (vehicle ids) still on their way to a vertex a loss handed them.
    pub fn crossing(&self) -> &BTreeSet<u32> {
        &self.crossing
    }

    fn topology(&self) -> &Topology {
        self.setup.formation.topology()
    }

    fn post(&self, id: u32) -> Option<Post> {
        self.assignment
            .get(&id)
            .and_then(|a| self.setup.formation.roster().post(*a))
    }

    /// Who holds attribute-(M+1+`k`): the front-right leader for k = 0.
    fn holder(&self, leader: LeaderIndex) -> Option<u32> {
        let a = self.setup.formation.roster().leader(leader);
        self.assignment
            .iter()
            .find_map(|(id, x)| (*x == a).then_some(*id))
    }

    fn is_front(&self, id: u32) -> bool {
        matches!(self.post(id), Some(Post::Leader(l)) if l.get() < 2)
    }

    fn is_scaler(&self, id: u32) -> bool {
        self.post(id) == Some(Post::Leader(LeaderIndex::FRONT_RIGHT))
    }

    fn fail(&mut self, step: u64, code: Failure, reason: String) {
        if self.failure.is_none() {
            tracing::error!(agent = self.id, step, "{}: {reason}", code.describe());
            self.failure = Some((code, reason));
        }
    }

    /// `own` with this step's filtered position, once observed
    /// ([`PositionEstimate`]; in the air, docs/algorithms.md §5).
    fn filtered(&self, own: &Own) -> Own {
        match self.estimated {
            Some((step, position)) if step == own.step => Own { position, ..*own },
            _ => *own,
        }
    }

    /// Agents that agree on who is who carry equal digests
    /// ([`shared::digest`]).
    pub fn digest(&self) -> u64 {
        shared::digest::assignment(
            self.assignment
                .iter()
                .map(|(&id, a)| (id, u32::from(a.get()))),
        )
    }
}

/// Followers F1..FM and leaders L(M+1)..L(N) in file order.
fn initial_assignment(s: &Scenario, followers: u16) -> BTreeMap<u32, Attribute> {
    let (mut next_f, mut next_l) = (1u16, followers + 1);
    let mut out = BTreeMap::new();
    for (id, v) in s.vehicles.iter().enumerate() {
        let counter = match v.get_ref().role {
            VehicleRole::Follower => &mut next_f,
            VehicleRole::Leader => &mut next_l,
        };
        out.insert(id as u32, Attribute::new(*counter).expect("counts from 1"));
        *counter += 1;
    }
    out
}

/// V where the scenario puts it, or where the front pair's constraints
/// hold (B.6), heading to the first goal (B.4 `VL_dir`).
fn initial_virtual(
    s: &Scenario,
    setup: &ContainmentSetup,
    assignment: &BTreeMap<u32, Attribute>,
    goal: &Vector3<f64>,
) -> Result<Virtual, BuildError> {
    let roster = setup.formation.roster();
    let at = |leader, name| {
        let a = roster.leader(leader);
        let id = assignment
            .iter()
            .find_map(|(id, x)| (*x == a).then_some(*id));
        id.map(|id| shared::msg::v3(s.vehicles[id as usize].get_ref().position))
            .ok_or(BuildError::NoFrontLeader(name))
    };
    let fr = at(LeaderIndex::FRONT_RIGHT, "right")?;
    let fl = at(LeaderIndex::FRONT_LEFT, "left")?;
    let (placed, heading) = virtual_for_front_pair(&setup.formation, &fr, &fl, goal);
    let position = setup.virtual_start.unwrap_or(placed);
    let heading = Heading::towards(&position, goal).unwrap_or(heading);
    Ok(Virtual { position, heading })
}

impl Method for Containment {
    fn observe(
        &mut self,
        own: &Own,
        scan: Option<&LidarScan>,
        n: &Neighbours,
        _goals: &[Vector3<f64>],
    ) {
        let position = self.estimate.update(&own.position, &own.velocity, self.dt);
        self.estimated = Some((own.step, position));
        let own = &self.filtered(own);
        if self.failure.is_some() {
            return;
        }
        self.look = match (&self.mount, scan) {
            (Some(mount), Some(scan)) => self.look_at(mount, own, scan, n),
            _ => Look::default(),
        };
        self.hold_v = false;
        self.scaling_before = self.setup.scaling;
        if self.is_scaler(own.id) {
            self.scale_step(own.step, n);
        }
    }

    /// Lock-step: the neighbours decide this step on an older beacon of
    /// ours, so neither V nor the re-label may move on it (see
    /// `step_shared`), and the scaler takes back the scale it did not get
    /// out: everyone flies the scale last heard.
    fn beacon_lost(&mut self, step: u64) {
        self.unsent = Some(step);
        if self.rule == VirtualRule::Replicated && self.is_scaler(self.id) {
            self.setup.scaling = self.scaling_before;
        }
    }

    fn beacon(&self, own: &Own) -> Beacon {
        let own = &self.filtered(own);
        let flags = [
            (self.complete, BeaconFlags::FORMATION_COMPLETE),
            (self.look.blocked || self.hold_v, BeaconFlags::PATH_BLOCKED),
            (self.look.seen, BeaconFlags::OBSTACLE_SEEN),
            (self.done, BeaconFlags::DONE),
            (self.holding, BeaconFlags::HOLDING),
            (self.failure.is_some(), BeaconFlags::FAILED),
            (self.relabel.is_some(), BeaconFlags::RELABEL),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .fold(BeaconFlags::empty(), |acc, (_, bit)| acc | *bit);
        Beacon {
            attribute: self.attribute().map_or(0, |a| u32::from(a.get())),
            goal_index: self.goal_index as u32,
            flags,
            leader_id: self.holder(LeaderIndex::FRONT_RIGHT).into(),
            assignment_hash: self.digest(),
            position: shared::msg::a3(&own.position),
            velocity: shared::msg::a3(&own.velocity),
            tracking_error: self.tracking_error,
            reference: shared::msg::a3(&self.v.position),
            reference_velocity: shared::msg::a3(&self.v_velocity),
            reference_heading: self.v.heading.angle(),
            relabel_step: self.relabel.or(self.relabeled_at).unwrap_or(0),
            scale: self.setup.scaling.lateral(),
            gap_m: self
                .gap_m
                .or(self.look.corridor.map(|c| c.width_m()))
                .unwrap_or(f64::INFINITY),
            needed_m: self.needed_m,
            offset_m: self.offset_m,
            failure: self.failure.as_ref().map_or(0, |(code, _)| *code as u32),
            ..Default::default()
        }
    }

    fn decide(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> Vector3<f64> {
        self.spread.observe(&own.position, self.dt);
        self.check_track(own.step);
        let raw = own.position;
        let u = self.decide_command(&self.filtered(own), n, goals);
        self.spread.sent(&raw, &u);
        u
    }

    fn failure(&self) -> Option<&str> {
        self.failure.as_ref().map(|(_, why)| why.as_str())
    }

    /// With a staleness bound its separation layer keeps clear of stale
    /// neighbours, where every agent can foresee it.
    fn keeps_clear_of_stale(&self) -> bool {
        self.staleness.is_some()
    }
}

impl Containment {
    /// One step's command (see the module docs).
    fn decide_command(
        &mut self,
        own: &Own,
        n: &Neighbours,
        goals: &[Vector3<f64>],
    ) -> Vector3<f64> {
        self.holding = false;
        if !self.settle_roster(own, n, goals) {
            return Vector3::zeros();
        }
        self.follow_scale(own, n);
        if self.rule == VirtualRule::Keeper && self.keep_up(own, n, goals) {
            return Vector3::zeros();
        }
        let mut table = self.kinematics(own, n);
        let goal = goals[self.goal_index.min(goals.len() - 1)];
        let shared_step = self.step_shared(own.step, n);
        if !self.done && shared_step && goal_reached(&self.v.position, &goal) {
            match self.rule {
                VirtualRule::Replicated => self.on_goal(own.step, goals, &table),
                VirtualRule::Keeper => self.announce_goal(own.step, goals),
            }
            return Vector3::zeros();
        }
        let v_vel = if self.advances_v(own.id) {
            let moving = !self.done && shared_step && self.may_move(n);
            let motion = VirtualMotion {
                speed: self.speed,
                dt: self.dt,
            };
            motion.velocity(&self.v.position, &goal, moving)
        } else {
            self.v_velocity
        };
        self.v_velocity = v_vel;
        // V enters the laws like any neighbour: ṗ_V is this step's motion.
        let v_attr = self.setup.formation.roster().virtual_leader();
        let position = self.v.position;
        table.insert(
            v_attr,
            Kinematics {
                position,
                velocity: v_vel,
            },
        );
        if shared_step {
            self.note_arrivals(&table);
        }
        let stale = self.stale(own, n);
        let u = self.control(own, &table, &stale);
        self.v.position += self.dt * v_vel;
        self.v.heading = Heading::towards(&self.v.position, &goal).unwrap_or(self.v.heading);
        u
    }
}

#[cfg(test)]
mod tests;
