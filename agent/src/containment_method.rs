//! The formation-containment method as one agent runs it (thesis ch. 5-6,
//! SPEC §4-§5, §7): its attribute, the virtual leader V, the scaling in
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
//!   step-k positions (SPEC §5); after a loss every agent shrinks the
//!   formation to the same survivors (SPEC §7, [`crate::containment::loss`]);
//! * an agent that gives up says why in its beacon: FAILED and a
//!   [`Failure`] code (`TooFewLeaders`, `FollowerCutOff` for a loss the
//!   formation cannot absorb, `GapTooNarrow` with `gap_m` for an
//!   impassable chokepoint, `Other` otherwise).

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Vector2, Vector3};
use shared::msg::{Beacon, BeaconFlags, Failure, LidarScan};
use shared::scenario::{Role as VehicleRole, Scenario};
use thiserror::Error;

use crate::chokepoint::{Mount, unexplained};
use crate::containment::crossing;
use crate::containment::law::LawError;
use crate::containment::reassign::virtual_for_front_pair;
use crate::containment::separation::{self, Separation};
use crate::containment::{
    Attribute, Constraints, ContainmentSetup, Corridor, Heading, Kinematics, LeaderIndex,
    LossError, Reattach, Role, Scaling, ScalingDecision, ScanSummary, SetupError, Topology,
    VirtualMotion, follower_command, formation_status, goal_reached, leader_command,
    measure_corridor, path_blocked, reassign_at_goal_apart, shrink_to_survivors_with,
    spacing_vector,
};
use crate::method::{Method, Own};
use crate::radio::neighbours::Neighbours;

mod keeper;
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
    /// Real time: this vehicle's own recent positions, by step.
    own_track: keeper::Track,
    goal_index: usize,
    /// Ids ever heard alive: one missing later is lost.
    heard: BTreeSet<u32>,
    /// The formation and assignment every loss since the last re-label is
    /// taken from, with everyone lost since: shrinking from here with the
    /// whole lost set gives the same formation however the losses were
    /// noticed (one at a time or together, as survivors in real time may).
    base: (crate::containment::Formation, BTreeMap<u32, Attribute>),
    lost: BTreeSet<u32>,
    look: Look,
    /// Scaler: its state machine holds V this step.
    hold_v: bool,
    /// This agent's verdict on the formation at its last decision.
    complete: bool,
    holding: bool,
    done: bool,
    /// Why the mission cannot be flown, once known (code for the beacon).
    failure: Option<(Failure, String)>,
    /// Width of the gap that made the chokepoint impassable, m.
    gap_m: Option<f64>,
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
}

impl Containment {
    pub fn new(s: &Scenario, id: u32) -> Result<Self, BuildError> {
        let spec = s.containment.as_ref().ok_or(BuildError::NoSpec)?;
        if id as usize >= s.vehicles.len() {
            return Err(BuildError::UnknownVehicle(id));
        }
        let setup = ContainmentSetup::new(spec, s.collision_radius)?;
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
            own_track: keeper::Track::default(),
            goal_index: 0,
            heard: BTreeSet::new(),
            look: Look::default(),
            hold_v: false,
            complete: false,
            holding: false,
            done: false,
            failure: None,
            gap_m: None,
            stalled: 0,
            tracking_error: 0.0,
            disagreements: 0,
            separation,
            yielded: 0,
            crossing: BTreeSet::new(),
        })
    }

    /// Who advances V ([`VirtualRule::Keeper`] for the wall clock).
    pub fn with_rule(mut self, rule: VirtualRule) -> Self {
        self.rule = rule;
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

    fn topology(&self) -> &Topology {
        self.setup.formation.topology()
    }

    fn role(&self, id: u32) -> Option<Role> {
        self.assignment
            .get(&id)
            .and_then(|a| self.setup.formation.roster().role(*a))
    }

    /// Who holds attribute-(M+1+`k`): the front-right leader for k = 0.
    fn holder(&self, leader: LeaderIndex) -> Option<u32> {
        let a = self.setup.formation.roster().leader(leader);
        self.assignment
            .iter()
            .find_map(|(id, x)| (*x == a).then_some(*id))
    }

    fn is_front(&self, id: u32) -> bool {
        matches!(self.role(id), Some(Role::Leader(l)) if l.get() < 2)
    }

    fn is_scaler(&self, id: u32) -> bool {
        self.role(id) == Some(Role::Leader(LeaderIndex::FRONT_RIGHT))
    }

    fn fail(&mut self, step: u64, code: Failure, reason: String) {
        if self.failure.is_none() {
            tracing::error!(agent = self.id, step, "{}: {reason}", code.describe());
            self.failure = Some((code, reason));
        }
    }

    /// Agents that agree on who is who carry equal digests
    /// ([`shared::digest`]).
    fn digest(&self) -> u64 {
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

// ---- observe: the agent's own LiDAR, and the scaler's state machine ----

impl Containment {
    /// Returns nothing known explains (listing B.2): neighbours are placed
    /// where their last beacon puts them one step on, since the scan is
    /// newer than their beacons.
    fn obstacle_points(
        &self,
        mount: &Mount,
        own: &Own,
        scan: &LidarScan,
        n: &Neighbours,
    ) -> Vec<Vector2<f64>> {
        let returns = mount.returns(scan, &own.position, own.yaw);
        let known: Vec<Vector3<f64>> = n
            .alive()
            .map(|b| shared::msg::v3(b.position) + self.dt * shared::msg::v3(b.velocity))
            .collect();
        unexplained(&returns, &known, None, self.setup.ignore_radius_m)
    }

    /// Whether `p` lies where the swarm at its default width would fly:
    /// across V's path within the polygon's lateral range plus the wall
    /// distance, and not behind the rear vertices. Only such returns keep
    /// the constraints shrunk ("detects anything", SPEC §4); a wall left
    /// behind does not.
    fn in_band(&self, p: &Vector2<f64>) -> bool {
        let local = self.v.heading.to_local(&(p - self.v.position.xy()));
        let polygon = self.setup.formation.polygon();
        let (lo, hi) = polygon.lateral_range();
        let rear = polygon.slots().iter().map(|s| s.at.x).fold(0.0, f64::min);
        let w = self.setup.clearance.wall_distance_m();
        (lo - w..=hi + w).contains(&local.y) && local.x >= rear - w
    }

    fn look_at(&self, mount: &Mount, own: &Own, scan: &LidarScan, n: &Neighbours) -> Look {
        let points = self.obstacle_points(mount, own, scan, n);
        let seen = points.iter().any(|p| self.in_band(p));
        if !self.is_front(own.id) {
            return Look {
                seen,
                ..Look::default()
            };
        }
        let half_width = self.setup.clearance.path_half_width_m();
        let ahead = self.setup.formation.polygon().front_forward();
        let on_line = path_blocked(&own.position.xy(), self.v.heading, &points, half_width);
        Look {
            seen,
            blocked: on_line || points.iter().any(|p| self.in_sweep(p)),
            corridor: measure_corridor(&self.v.position.xy(), self.v.heading, &points, ahead),
        }
    }

    /// Whether `p` lies ahead of the front edge within the strip the whole
    /// polygon sweeps at the current scale, plus the wall distance. Listing
    /// B.5 looks along the front leaders' lines only, which bound the swarm
    /// for the thesis rectangle but not for a polygon wider behind its
    /// front edge (a hexagon), nor for something between the front pair.
    fn in_sweep(&self, p: &Vector2<f64>) -> bool {
        let local = self.v.heading.to_local(&(p - self.v.position.xy()));
        let polygon = self.setup.formation.polygon();
        let (lo, hi) = polygon.lateral_range();
        let s = self.setup.scaling.lateral();
        let w = self.setup.clearance.wall_distance_m();
        local.x >= polygon.front_forward() && (lo * s - w..=hi * s + w).contains(&local.y)
    }

    /// The scaler's step of the shrink/restore machine (listing B.1 l.
    /// 336-368), run only while the formation is complete so each shrink is
    /// followed before the next. Others' flags are from their last beacon.
    fn scale_step(&mut self, step: u64, n: &Neighbours) {
        self.hold_v = false;
        if !self.complete || self.done {
            return;
        }
        let partner = self
            .holder(LeaderIndex::FRONT_LEFT)
            .and_then(|id| n.get(id));
        let flag = |b: &Beacon, bit| b.flags.contains(bit);
        let summary = ScanSummary {
            front_blocked: self.look.blocked
                || partner.is_some_and(|b| flag(b, BeaconFlags::PATH_BLOCKED)),
            any_detection: self.look.seen || n.alive().any(|b| flag(b, BeaconFlags::OBSTACLE_SEEN)),
            corridor: self.look.corridor,
        };
        let before = self.setup.scaling.lateral();
        let decision = self.setup.scaling.update(&summary);
        self.hold_v = !decision.virtual_may_move();
        if changes_course(before, &decision) {
            tracing::info!(agent = self.id, step, ?decision, "scaling");
        }
        self.judge(step, decision);
    }

    /// Impassable fails at once; Stuck and Misaligned fail once waiting
    /// can no longer help (V holds, so nothing changes).
    fn judge(&mut self, step: u64, d: ScalingDecision) {
        match d {
            ScalingDecision::Impassable { gap_m, needed_m } => {
                let why = format!(
                    "chokepoint impassable: the gap is {gap_m:.2} m, the swarm needs {needed_m:.2} m"
                );
                self.gap_m.get_or_insert(gap_m);
                self.fail(step, Failure::GapTooNarrow, why);
            }
            ScalingDecision::Stuck { .. } | ScalingDecision::Misaligned { .. } => {
                self.stalled += 1;
                if self.stalled > STALL_PATIENCE_STEPS {
                    let why =
                        format!("path still blocked after {STALL_PATIENCE_STEPS} steps: {d:?}");
                    self.fail(step, Failure::Other, why);
                }
            }
            _ => self.stalled = 0,
        }
    }
}

/// The beacon's failure code for a loss the formation cannot absorb.
fn loss_failure(e: &LossError) -> Failure {
    match e {
        LossError::TooFewLeaders { .. } => Failure::TooFewLeaders,
        e if e.is_follower_cut_off() => Failure::FollowerCutOff,
        _ => Failure::Other,
    }
}

/// Decisions worth a log line: the first shrink, a fit, the restore.
fn changes_course(before: f64, d: &ScalingDecision) -> bool {
    match d {
        ScalingDecision::Shrink { .. } => before == 1.0,
        ScalingDecision::FitGap { .. } => true,
        ScalingDecision::Restored => before < 1.0,
        _ => false,
    }
}

// ---- decide: losses, the goal, V, the control law ----

impl Containment {
    /// Every body this agent knows, by attribute (own state + beacons),
    /// each brought forward to our step at its velocity: in real time a
    /// beacon may be a step older than our state (in lock-step all are of
    /// our step, and nothing moves).
    fn kinematics(&self, own: &Own, n: &Neighbours) -> BTreeMap<Attribute, Kinematics> {
        let bodies = n
            .alive()
            .map(|b| {
                let velocity = shared::msg::v3(b.velocity);
                let age = own.step as f64 - b.stamp.step as f64;
                let position = shared::msg::v3(b.position);
                let position = if age == 0.0 {
                    position
                } else {
                    position + age * self.dt * velocity
                };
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

    /// A vehicle heard alive before and missing now is lost: shrink the
    /// formation to the survivors (SPEC §7). One never heard is waited for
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
    fn settle_roster(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> bool {
        if self.failure.is_some() || goals.is_empty() {
            return false;
        }
        self.check_agreement(own, n);
        self.note_losses(own, n);
        self.failure.is_none()
    }

    /// Everyone flies the lateral scale the scaler broadcast this step.
    fn follow_scale(&mut self, own: &Own, n: &Neighbours) {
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

    /// V moves iff every step-k beacon and this agent say complete and
    /// none says blocked (listing B.1 l. 346: V waits for the formation).
    /// Under a keeper only its own verdict counts: in lock-step all verdicts
    /// are the same (same table), and in real time the others' are taken on
    /// staler views of the same positions.
    fn may_move(&self, n: &Neighbours) -> bool {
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
    /// (SPEC §5, any direction), or hold after the last (listing B.1 l. 493).
    fn on_goal(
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

    /// The attribute change at the current goal (SPEC §5, any direction)
    /// from `positions` (indexed by attribute), towards the next goal.
    fn relabel_from(&mut self, step: u64, positions: &[Vector3<f64>], goals: &[Vector3<f64>]) {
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
    fn note_arrivals(&mut self, table: &BTreeMap<Attribute, Kinematics>) {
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
    fn control(&mut self, own: &Own, table: &BTreeMap<Attribute, Kinematics>) -> Vector3<f64> {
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
        self.keep_clear(me, u, table)
    }

    /// `u` after yielding to every body that outranks this one, each on
    /// its own law's command (beyond the thesis, `containment::separation`).
    fn keep_clear(
        &mut self,
        me: Attribute,
        u: Vector3<f64>,
        table: &BTreeMap<Attribute, Kinematics>,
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
        let out = separation::yield_command(formation.roster(), &c, table, &laws, me, sep);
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
        if formation.roster().role(me) == Some(Role::Follower) {
            let u = follower_command(formation.topology(), me, table, gains);
            return (complete, 0.0, u);
        }
        let s = spacing_vector(self.setup.spacing_gain, &c, table); // eq. 5.7, listing B.7
        let u = leader_command(formation.topology(), &c, &s, me, table, gains);
        (complete, error, u)
    }
}

impl Method for Containment {
    fn observe(
        &mut self,
        own: &Own,
        scan: Option<&LidarScan>,
        n: &Neighbours,
        _goals: &[Vector3<f64>],
    ) {
        if self.failure.is_some() {
            return;
        }
        self.look = match (&self.mount, scan) {
            (Some(mount), Some(scan)) => self.look_at(mount, own, scan, n),
            _ => Look::default(),
        };
        self.hold_v = false;
        if self.is_scaler(own.id) {
            self.scale_step(own.step, n);
        }
    }

    fn beacon(&self, own: &Own) -> Beacon {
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
            relabel_step: self.relabel.unwrap_or(0),
            scale: self.setup.scaling.lateral(),
            gap_m: self
                .gap_m
                .or(self.look.corridor.map(|c| c.width_m()))
                .unwrap_or(f64::INFINITY),
            failure: self.failure.as_ref().map_or(0, |(code, _)| *code as u32),
            ..Default::default()
        }
    }

    fn decide(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> Vector3<f64> {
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
        if !self.done && goal_reached(&self.v.position, &goal) {
            match self.rule {
                VirtualRule::Replicated => self.on_goal(own.step, goals, &table),
                VirtualRule::Keeper => self.announce_goal(own.step, goals),
            }
            return Vector3::zeros();
        }
        let v_vel = if self.advances_v(own.id) {
            let moving = !self.done && self.may_move(n);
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
        self.note_arrivals(&table);
        let u = self.control(own, &table);
        self.v.position += self.dt * v_vel;
        self.v.heading = Heading::towards(&self.v.position, &goal).unwrap_or(self.v.heading);
        u
    }

    fn failure(&self) -> Option<&str> {
        self.failure.as_ref().map(|(_, why)| why.as_str())
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use shared::msg::Stamp;

    use super::*;
    use crate::containment::ConvexHull;
    use crate::containment::sim::Block;

    /// Hit distance of a ray on a vehicle's sphere cut by the scan plane.
    fn ray_circle(o: &Vector2<f64>, dir: &Vector2<f64>, c: &Vector2<f64>, r: f64) -> Option<f64> {
        let oc = c - o;
        let along = oc.dot(dir);
        let d2 = oc.norm_squared() - along * along;
        (along > 0.0 && d2 <= r * r).then(|| along - (r * r - d2).sqrt())
    }

    /// Every agent in one process, stepped as the pilot steps them, over a
    /// kinematic world with a 2-D LiDAR of the SPEC §1 geometry.
    struct Swarm {
        s: Scenario,
        agents: Vec<Containment>,
        nbrs: Vec<Neighbours>,
        pos: Vec<Vector3<f64>>,
        vel: Vec<Vector3<f64>>,
        alive: Vec<bool>,
        goals: Vec<Vector3<f64>>,
        blocks: Vec<Block>,
        step: u64,
        /// Killed but not yet found out: survivors mark them lost after
        /// their next `observe`, as the pilot does when the world's wait
        /// for the dead agent's command expires.
        pending: Vec<usize>,
        /// Print every agent's state from this step on (debugging aid:
        /// `SWARM_TRACE_FROM=<step> cargo test -p swarmpass-agent <test>
        /// -- --nocapture`).
        verbose_from: Option<u64>,
    }

    fn scenario(name: &str) -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
        Scenario::load(&path).unwrap()
    }

    impl Swarm {
        fn new(s: Scenario) -> Self {
            let n = s.vehicles.len() as u32;
            let agents = (0..n).map(|i| Containment::new(&s, i).unwrap()).collect();
            let nbrs = (0..n)
                .map(|i| Neighbours::new(s.neighbours(i), n))
                .collect();
            let pos = s
                .vehicles
                .iter()
                .map(|v| shared::msg::v3(v.get_ref().position))
                .collect();
            let blocks = s.obstacles.iter().map(|o| Block::of(o.get_ref())).collect();
            Self {
                goals: s.goal_list().iter().map(|g| shared::msg::v3(*g)).collect(),
                vel: vec![Vector3::zeros(); n as usize],
                alive: vec![true; n as usize],
                s,
                agents,
                nbrs,
                pos,
                blocks,
                step: 0,
                pending: Vec::new(),
                verbose_from: std::env::var("SWARM_TRACE_FROM")
                    .ok()
                    .and_then(|k| k.parse().ok()),
            }
        }

        fn own(&self, i: usize) -> Own {
            Own {
                id: i as u32,
                step: self.step,
                position: self.pos[i],
                velocity: self.vel[i],
                yaw: 0.0,
            }
        }

        fn scan(&self, i: usize) -> Box<LidarScan> {
            let spec = &self.s.lidar;
            let mut scan = Box::<LidarScan>::default();
            scan.beams = spec.beams;
            scan.max_range = spec.max_range as f32;
            let fov = spec.fov_deg.to_radians();
            for sc in 0..2 {
                let (sign, facing) = if sc == 0 {
                    (1.0, 0.0)
                } else {
                    (-1.0, std::f64::consts::PI)
                };
                let origin = self.pos[i].xy() + Vector2::new(sign * spec.offset, 0.0);
                for k in 0..spec.beams as usize {
                    let a = facing - fov / 2.0 + k as f64 * fov / spec.beams as f64;
                    let dir = Vector2::new(a.cos(), a.sin());
                    let t = self.hit(i, &origin, &dir).min(spec.max_range);
                    scan.ranges[sc][k] = t as f32;
                }
            }
            scan
        }

        fn hit(&self, i: usize, o: &Vector2<f64>, dir: &Vector2<f64>) -> f64 {
            let r = self.s.collision_radius;
            let boxes = self.blocks.iter().filter_map(|b| b.ray(o, dir));
            let bodies = (0..self.pos.len())
                .filter(|&j| j != i && self.alive[j] && (self.pos[j].z - self.pos[i].z).abs() < r)
                .filter_map(|j| ray_circle(o, dir, &self.pos[j].xy(), r));
            boxes.chain(bodies).fold(f64::INFINITY, f64::min)
        }

        fn living(&self) -> Vec<usize> {
            (0..self.agents.len()).filter(|&i| self.alive[i]).collect()
        }

        /// One lock-step: observe, broadcast, hear everyone, decide, fly.
        fn step(&mut self) {
            let living = self.living();
            for &i in &living {
                let own = self.own(i);
                let scan = self.s.has_lidar(i as u32).then(|| self.scan(i));
                let (agent, n) = (&mut self.agents[i], &self.nbrs[i]);
                agent.observe(&own, scan.as_deref(), n, &self.goals);
            }
            for i in std::mem::take(&mut self.pending) {
                for n in &mut self.nbrs {
                    n.mark_lost(i as u32);
                }
            }
            let beacons: Vec<Beacon> = living.iter().map(|&i| self.beacon(i)).collect();
            for &j in &living {
                for b in beacons.iter().filter(|b| b.id as usize != j) {
                    self.nbrs[j].accept(b.id, *b, self.step);
                }
            }
            let u: Vec<(usize, Vector3<f64>)> = living
                .iter()
                .map(|&i| {
                    let own = self.own(i);
                    (i, self.agents[i].decide(&own, &self.nbrs[i], &self.goals))
                })
                .collect();
            for (i, u) in u {
                self.pos[i] += self.s.dt * u;
                self.vel[i] = u;
            }
            self.step += 1;
        }

        fn beacon(&self, i: usize) -> Beacon {
            let mut b = self.agents[i].beacon(&self.own(i));
            b.id = i as u32;
            b.stamp = Stamp {
                step: self.step,
                sent_ns: 0,
            };
            b
        }

        /// Kills vehicle `i` after the current step: survivors find out at
        /// the next one, between observe and decide.
        fn kill(&mut self, i: usize) {
            self.alive[i] = false;
            self.pending.push(i);
        }

        fn all_done(&self) -> bool {
            self.living().iter().all(|&i| self.agents[i].done)
        }

        fn failed(&self) -> Option<&str> {
            self.living().iter().find_map(|&i| self.agents[i].failure())
        }

        /// Every living agent holds the same V, scale and attributes.
        fn assert_agree(&self) {
            let living = self.living();
            let first = &self.agents[living[0]];
            for &i in &living[1..] {
                let a = &self.agents[i];
                assert_eq!(a.v.position, first.v.position, "V, step {}", self.step);
                assert_eq!(
                    a.lateral_scale(),
                    first.lateral_scale(),
                    "scale, step {}",
                    self.step
                );
                assert_eq!(a.digest(), first.digest(), "attributes, step {}", self.step);
            }
        }

        fn ids_with(&self, role: VehicleRole) -> Vec<usize> {
            let ids = self.living().into_iter();
            ids.filter(|&i| self.s.vehicles[i].get_ref().role == role)
                .collect()
        }

        /// Smallest distance of a follower inside the leaders' xy hull.
        fn containment_margin(&self) -> f64 {
            let corners: Vec<_> = self
                .ids_with(VehicleRole::Leader)
                .iter()
                .map(|&i| self.pos[i].xy())
                .collect();
            let hull = ConvexHull::new(&corners).unwrap();
            let followers = self.ids_with(VehicleRole::Follower);
            followers
                .iter()
                .map(|&i| hull.signed_clearance(&self.pos[i].xy()))
                .fold(f64::INFINITY, f64::min)
        }

        fn wall_clearance(&self) -> f64 {
            let d = self
                .living()
                .into_iter()
                .flat_map(|i| self.blocks.iter().map(move |b| (i, b)));
            d.map(|(i, b)| b.distance(&self.pos[i].xy()) - self.s.collision_radius)
                .fold(f64::INFINITY, f64::min)
        }

        fn separation(&self) -> f64 {
            self.closest_pair().map_or(f64::INFINITY, |(_, _, d)| d)
        }

        /// The two living vehicles nearest each other, centre to centre.
        fn closest_pair(&self) -> Option<(usize, usize, f64)> {
            let living = self.living();
            let mut best = None;
            for (k, &i) in living.iter().enumerate() {
                for &j in &living[k + 1..] {
                    let d = (self.pos[i] - self.pos[j]).norm();
                    if best.is_none_or(|(_, _, b)| d < b) {
                        best = Some((i, j, d));
                    }
                }
            }
            best
        }

        /// A contact as `world::scene` counts one: centres closer than
        /// two collision radii.
        fn contact(&self) -> Option<(usize, usize, f64)> {
            let r = self.s.collision_radius;
            self.closest_pair().filter(|(_, _, d)| *d < 2.0 * r)
        }

        /// One line per living agent: id, attribute, position, velocity.
        fn print_step(&self) {
            for i in self.living() {
                let (p, v) = (self.pos[i], self.vel[i]);
                let a = self.agents[i].attribute().map_or(0, |a| a.get());
                println!(
                    "k={} id={i} a={a} p=({:.3},{:.3}) v=({:.3},{:.3}) V=({:.3},{:.3}) s={:.3} c={}",
                    self.step,
                    p.x,
                    p.y,
                    v.x,
                    v.y,
                    self.agents[i].v.position.x,
                    self.agents[i].v.position.y,
                    self.agents[i].lateral_scale(),
                    self.agents[i].complete,
                );
            }
        }
    }

    /// What a flight measured.
    #[derive(Debug, Default)]
    struct Flight {
        steps: u64,
        min_margin: f64,
        min_wall: f64,
        min_separation: f64,
        min_scale: f64,
        /// The first contact: step, the pair, centre distance.
        contact: Option<(u64, usize, usize, f64)>,
    }

    /// Flies until every agent is done, someone fails, two vehicles touch,
    /// or `max` steps.
    fn fly(swarm: &mut Swarm, max: u64) -> Flight {
        let mut f = Flight {
            min_margin: f64::INFINITY,
            min_wall: f64::INFINITY,
            min_separation: f64::INFINITY,
            min_scale: 1.0,
            ..Default::default()
        };
        let mut complete_once = false;
        while swarm.step < max && !swarm.all_done() && swarm.failed().is_none() {
            swarm.step();
            swarm.assert_agree();
            let any = &swarm.agents[swarm.living()[0]];
            complete_once |= any.complete;
            if complete_once {
                f.min_margin = f.min_margin.min(swarm.containment_margin());
            }
            f.min_wall = f.min_wall.min(swarm.wall_clearance());
            f.min_separation = f.min_separation.min(swarm.separation());
            f.min_scale = f.min_scale.min(any.lateral_scale());
            if swarm.verbose_from.is_some_and(|k| swarm.step >= k) {
                swarm.print_step();
            }
            if let Some((i, j, d)) = swarm.contact() {
                f.contact = Some((swarm.step, i, j, d));
                break;
            }
        }
        f.steps = swarm.step;
        println!("{f:?} failed: {:?}", swarm.failed());
        f
    }

    #[test]
    fn attributes_follow_file_order_and_v_starts_where_the_scenario_says() {
        let s = scenario("containment");
        let a: Vec<u16> = (0..8)
            .map(|i| Containment::new(&s, i).unwrap().attribute().unwrap().get())
            .collect();
        assert_eq!(a, vec![5, 6, 7, 8, 1, 2, 3, 4]);
        let c = Containment::new(&s, 0).unwrap();
        assert_eq!(c.virtual_position(), Vector3::new(-4.1, 0.0, 2.5));
        let own = Own {
            id: 0,
            step: 0,
            position: Vector3::new(-5.1, 0.375, 2.5),
            velocity: Vector3::zeros(),
            yaw: 0.0,
        };
        let b = c.beacon(&own);
        assert_eq!(
            (b.attribute, b.leader_id.get(), b.goal_index, b.scale),
            (5, Some(0), 0, 1.0)
        );
        assert_eq!(b.reference, [-4.1, 0.0, 2.5]);
        assert!(
            !b.flags.contains(BeaconFlags::FORMATION_COMPLETE),
            "nothing decided yet"
        );
    }

    #[test]
    fn without_a_section_the_method_is_refused() {
        let mut s = scenario("containment");
        s.containment = None;
        assert!(matches!(Containment::new(&s, 0), Err(BuildError::NoSpec)));
    }

    #[test]
    fn open_field_every_copy_of_v_agrees_and_followers_stay_contained() {
        let mut s = scenario("containment");
        s.obstacles.clear();
        let mut swarm = Swarm::new(s);
        let f = fly(&mut swarm, 600);
        assert!(swarm.all_done(), "{f:?}");
        assert!(f.min_margin > 0.0, "{f:?}");
        assert!(f.min_separation > 0.3, "{f:?}");
        let v = swarm.agents[0].virtual_position();
        assert!((v - Vector3::new(9.5, 0.0, 2.5)).norm() < 0.2, "{v}");
    }

    #[test]
    fn thesis_chokepoint_shrinks_passes_and_restores() {
        let mut swarm = Swarm::new(scenario("containment"));
        let f = fly(&mut swarm, 1500);
        assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
        assert!(f.min_scale < 1.0 / 3.0 + 1e-9, "{f:?}");
        assert_eq!(
            swarm.agents[3].lateral_scale(),
            1.0,
            "restored after the gap"
        );
        assert!(
            f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
            "{f:?}"
        );
    }

    #[test]
    fn a_gap_too_narrow_fails_with_a_reason() {
        let mut s = scenario("containment");
        s.obstacles[0].get_mut().min[1] = 0.3;
        s.obstacles[1].get_mut().max[1] = -0.3;
        let mut swarm = Swarm::new(s);
        let f = fly(&mut swarm, 1500);
        let why = swarm
            .failed()
            .unwrap_or_else(|| panic!("no failure: {f:?}"))
            .to_string();
        assert!(
            why.contains("blocked") || why.contains("impassable"),
            "{why}"
        );
        let scaler = swarm
            .agents
            .iter()
            .position(|a| a.failure().is_some())
            .unwrap();
        assert!(swarm.beacon(scaler).flags.contains(BeaconFlags::FAILED));
        assert!(f.min_wall > 0.3, "{f:?}");
    }

    #[test]
    fn the_turn_relabels_every_agent_alike() {
        let mut swarm = Swarm::new(scenario("containment-turn"));
        let before: Vec<_> = swarm.agents.iter().map(|a| a.attribute()).collect();
        let f = fly(&mut swarm, 3000);
        assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
        let after: Vec<_> = swarm.agents.iter().map(|a| a.attribute()).collect();
        assert_ne!(before, after);
        assert_eq!(swarm.agents[0].goal_index, 2);
        assert!(
            f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
            "{f:?}"
        );
    }

    #[test]
    fn losing_a_leader_shrinks_to_the_survivors() {
        let mut s = scenario("containment");
        s.obstacles.clear();
        let mut swarm = Swarm::new(s);
        fly(&mut swarm, 60);
        swarm.kill(0); // L5, the front-right leader and scaler
        let f = fly(&mut swarm, 800);
        assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
        let roster = swarm.agents[1].setup.formation.roster();
        assert_eq!((roster.followers(), roster.leaders()), (4, 3));
        // L7 (id 2) was promoted to the front-right vertex: the new scaler.
        assert!(swarm.agents[2].is_scaler(2));
        assert!(f.min_separation > 0.3, "{f:?}");
    }

    #[test]
    fn fewer_than_three_leaders_fail_with_a_reason() {
        let mut s = scenario("containment");
        s.obstacles.clear();
        let mut swarm = Swarm::new(s);
        fly(&mut swarm, 30);
        swarm.kill(1);
        swarm.kill(3);
        swarm.step();
        let why = swarm.agents[4].failure().unwrap();
        assert!(why.contains("only 2 leaders survive"), "{why}");
        let b = swarm.beacon(4);
        assert!(b.flags.contains(BeaconFlags::FAILED));
        assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
    }

    #[test]
    fn loss_errors_map_to_beacon_failure_codes() {
        // F2 hears only F1; losing F1 cuts it off from every leader.
        let f = crate::containment::loss::fixtures::chain();
        let alive = [false, true, true, true, true];
        let cut = shrink_to_survivors_with(&f, &alive, Reattach::Never, 0.4).unwrap_err();
        assert_eq!(loss_failure(&cut), Failure::FollowerCutOff);
        let few =
            shrink_to_survivors_with(&f, &[true, true, false, true, true], Reattach::Never, 0.4)
                .unwrap_err();
        assert_eq!(loss_failure(&few), Failure::TooFewLeaders);
    }

    /// Issue 5: L5 (vehicle 0), the front-right leader and scaler, dies
    /// before the gap; L7 takes its vertex and the three shrink through.
    #[test]
    fn front_right_leader_lost_before_the_gap_the_three_pass_it() {
        let mut swarm = Swarm::new(scenario("containment"));
        fly(&mut swarm, 21);
        swarm.kill(0);
        let f = fly(&mut swarm, 1500);
        assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
        let roster = swarm.agents[1].setup.formation.roster();
        assert_eq!((roster.followers(), roster.leaders()), (4, 3));
        assert!(swarm.agents[1].is_scaler(2), "L7 is the new front-right");
        assert!(f.min_scale < 0.34, "{f:?}");
        assert!(
            f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
            "{f:?}"
        );
    }

    /// Issue 5: F2 (vehicle 5) dies; the other three stay inside the hull
    /// (with F2's edges gone F1 and F3 used to rest on the rectangle's
    /// edge, so the formation was never complete again).
    #[test]
    fn follower_lost_the_rest_close_up_and_pass() {
        let mut swarm = Swarm::new(scenario("containment"));
        fly(&mut swarm, 31);
        swarm.kill(5);
        let f = fly(&mut swarm, 1500);
        assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
        let roster = swarm.agents[0].setup.formation.roster();
        assert_eq!((roster.followers(), roster.leaders()), (3, 4));
        assert!(
            f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
            "{f:?}"
        );
    }

    /// Two leaders lost one after the other: the second loss leaves two.
    #[test]
    fn two_leaders_lost_fail_with_too_few_leaders() {
        let mut swarm = Swarm::new(scenario("containment"));
        fly(&mut swarm, 21);
        swarm.kill(0);
        fly(&mut swarm, 41);
        assert!(swarm.failed().is_none());
        swarm.kill(1);
        swarm.step();
        for i in swarm.living() {
            let b = swarm.beacon(i);
            assert!(b.flags.contains(BeaconFlags::FAILED), "agent {i}");
            assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
        }
    }

    /// Survivors in real time may notice two losses at one step or at two:
    /// either way they must end with the same formation.
    #[test]
    fn losses_noticed_apart_or_together_shrink_alike() {
        let mut apart = Swarm::new(scenario("containment-hexagon"));
        fly(&mut apart, 30);
        let mut together = Swarm::new(scenario("containment-hexagon"));
        fly(&mut together, 30);
        apart.kill(1);
        apart.step();
        apart.kill(7);
        apart.step();
        together.kill(1);
        together.kill(7);
        together.step();
        let (a, b) = (&apart.agents[0], &together.agents[0]);
        assert!(a.failure().is_none() && b.failure().is_none());
        assert_eq!(a.setup.formation, b.setup.formation);
        assert_eq!(a.assignment, b.assignment);
    }

    #[test]
    fn hexagon_passes_and_turns() {
        let mut swarm = Swarm::new(scenario("containment-hexagon"));
        let f = fly(&mut swarm, 3000);
        assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
        assert!(
            f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
            "{f:?}"
        );
    }

    /// The laws' command is flown bit for bit whenever no two bodies come
    /// within the separation distance, and without a loss nobody crosses
    /// and every re-labelling keeps its least-distance match: the bundled
    /// flights are the thesis's.
    #[test]
    fn without_a_loss_nobody_yields() {
        for name in ["containment", "containment-turn", "containment-hexagon"] {
            let mut swarm = Swarm::new(scenario(name));
            let f = fly(&mut swarm, 3000);
            assert!(swarm.all_done(), "{name}: {f:?}");
            for a in &swarm.agents {
                assert_eq!(a.yielded, 0, "{name}: agent {}", a.id);
                assert!(a.crossing.is_empty(), "{name}: agent {}", a.id);
            }
        }
    }

    /// Every vehicle of `name` lost, one per flight, after each of `steps`:
    /// the survivors fly the mission to its last goal with no contact and
    /// no wall touched. Vehicles are never closer than the separation
    /// distance (containment::separation) once the loss is known.
    fn every_single_loss(name: &str, steps: &[u64]) {
        let s = scenario(name);
        let sep = Separation::for_clearance(
            &ContainmentSetup::new(s.containment.as_ref().unwrap(), s.collision_radius)
                .unwrap()
                .clearance,
            s.dt,
        );
        for who in 0..s.vehicles.len() {
            for &at in steps {
                let mut swarm = Swarm::new(s.clone());
                fly(&mut swarm, at + 1);
                swarm.kill(who);
                let f = fly(&mut swarm, 3000);
                let what = format!("{name}, vehicle {who} lost at step {at}: {f:?}");
                assert_eq!(f.contact, None, "{what}");
                assert_eq!(swarm.failed(), None, "{what}");
                assert!(swarm.all_done(), "{what}");
                assert_eq!(
                    swarm.agents[swarm.living()[0]].goal_index,
                    s.goal_list().len()
                );
                assert!(f.min_separation >= sep.distance_m - 1e-9, "{what}");
                assert!(f.min_wall > 0.25, "{what}");
            }
        }
    }

    /// Issue 17: before the gap, in it, leaving it (a rear leader dragged
    /// back by a leader crossing to its new vertex used to clip the wall).
    #[test]
    fn containment_any_single_loss_flies_on() {
        every_single_loss("containment", &[5, 40, 170, 210]);
    }

    /// Issue 17: before the first gap, in it, before and after the
    /// re-labelling at the first goal (step 229), in the second gap.
    #[test]
    fn containment_turn_any_single_loss_flies_on() {
        every_single_loss("containment-turn", &[40, 170, 220, 235, 280]);
    }

    /// Before the gap, in it, before and after the re-labelling (step 271).
    #[test]
    fn containment_hexagon_any_single_loss_flies_on() {
        every_single_loss("containment-hexagon", &[40, 165, 260, 285]);
    }

    /// A second leader lost after the re-labelling leaves two: every
    /// survivor gives up at that step, before anyone touches.
    #[test]
    fn a_second_leader_lost_after_the_turn_fails_at_once() {
        let mut swarm = Swarm::new(scenario("containment-turn"));
        fly(&mut swarm, 41);
        swarm.kill(0);
        while swarm.agents[1].goal_index == 0 && swarm.step < 1000 {
            swarm.step();
            assert_eq!(swarm.contact(), None, "step {}", swarm.step);
        }
        let turned = swarm.step;
        let f = fly(&mut swarm, turned + 5);
        assert_eq!((f.contact, swarm.failed()), (None, None), "{f:?}");
        assert_eq!(swarm.agents[1].goal_index, 1, "past the first goal");
        swarm.kill(1);
        swarm.step();
        assert_eq!(swarm.contact(), None);
        for i in swarm.living() {
            let b = swarm.beacon(i);
            assert!(b.flags.contains(BeaconFlags::FAILED), "agent {i}");
            assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
        }
    }
}
