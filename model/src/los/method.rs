//! The LOS leader-follower method as one agent runs it (thesis ch. 3-4):
//! who leads, which formation is in force, which goal is next, and the
//! velocity this vehicle flies — all from its own sensors and beacons.

use crate::scenario::{LosSpec, Scenario};
use nalgebra::Vector3;
use shared::msg::{Beacon, BeaconFlags, Failure, LidarScan};

use crate::los::attribute::{Assignment, LosAttribute, assign_by_distance};
use crate::los::avoidance::{Braking, Other, cap_closing, yield_velocity, yield_velocity_braking};
use crate::los::formation::{FormationId, Formations};
use crate::los::law::{LosGains, follower_velocity, slot_offset, tracking_vector};
use crate::los::relay::{Sighting, freshest};
use crate::method::{Method, Own};
use crate::neighbours::Neighbours;
use crate::perception::chokepoint::{Mount, Opening, opening, unexplained};
use crate::perception::ghosts::Ghosts;

/// Scans in a row that must find the corridor too narrow before the leader
/// stops the swarm: one scan can be fooled (a body leaving the scene, noise).
pub const NARROW_SCANS: u32 = 3;

/// A leader aims this far past a gap's narrowest point along its axis, m.
const GAP_AXIS_M: f64 = 1.0;

pub struct LeaderFollower {
    spec: LosSpec,
    gains: LosGains,
    /// How this vehicle stops; `None`: the thesis's instant point (exactly
    /// eq. 3.15-3.16).
    braking: Option<Braking>,
    speed: f64,
    formations: Formations,
    open: FormationId,
    choke: Option<FormationId>,
    mount: Option<Mount>,
    assignment: Assignment,
    goal_index: usize,
    formation: FormationId,
    done: bool,
    holding: bool,
    avoiding: bool,
    sees_obstacle: bool,
    /// Free corridor ahead measured at this step, m.
    gap: Option<f64>,
    /// What the obstacles ahead leave free, measured at this step.
    opening: Option<Opening>,
    /// The corridor that made the leader stop the swarm, m: what its
    /// beacons report from then on.
    gap_at_failure: Option<f64>,
    /// Consecutive scans whose corridor was too narrow: the swarm is
    /// stopped only on [`NARROW_SCANS`] of them, never on one.
    narrow_scans: u32,
    /// Neighbours just lost, whose bodies may still be in the scans.
    ghosts: Ghosts,
    /// An heir leader first flies to where the lost leader was last known,
    /// taking its place on its line to the goal (where the path through a
    /// chokepoint lies), then on to the goal.
    rejoin: Option<Vector3<f64>>,
    /// Narrowest corridor a single vehicle passes: 2 radii + 0.1 m.
    needed: f64,
    lookahead: f64,
    failed: Option<(Failure, String)>,
    heading: Option<Vector3<f64>>,
    tracking_error: f64,
    /// Attributes fixed before take-off (`[[vehicles]] attribute`): kept
    /// for the whole flight instead of ranked by distance (listing A.2),
    /// which needs every agent to hear every other.
    fixed: Option<Assignment>,
    /// The leader as this agent knew it at its last decision: relayed in
    /// the next beacon (never this step's, so lock-step stays exact).
    sighting: Option<Sighting>,
    dt: f64,
}

impl LeaderFollower {
    pub fn new(s: &Scenario, id: u32) -> Self {
        let formations = Formations::from_scenario(s);
        let open = formations.id_of(&s.los.formation).unwrap_or(FormationId(0));
        let choke = s
            .los
            .chokepoint_formation
            .as_deref()
            .and_then(|n| formations.id_of(n));
        Self {
            spec: s.los.clone(),
            gains: LosGains::from(&s.los),
            braking: s.los.braking(s.dynamics).map(|(accel, lag)| Braking {
                accel,
                lag,
                contact: 2.0 * s.collision_radius,
            }),
            speed: s.speed,
            open,
            choke,
            formations,
            mount: s.has_lidar(id).then(|| Mount::new(&s.lidar)),
            assignment: Assignment::default(),
            goal_index: 0,
            formation: open,
            done: false,
            holding: false,
            avoiding: false,
            sees_obstacle: false,
            gap: None,
            opening: None,
            gap_at_failure: None,
            narrow_scans: 0,
            ghosts: Ghosts::new(s.dt),
            rejoin: None,
            needed: 2.0 * s.collision_radius + 0.1,
            lookahead: s.lidar.max_range,
            failed: None,
            heading: None,
            tracking_error: 0.0,
            fixed: s.fixed_attributes().map(|a| {
                Assignment::fixed(
                    (0u32..)
                        .zip(a)
                        .filter_map(|(id, a)| Some((id, LosAttribute::new(a)?))),
                )
            }),
            sighting: None,
            dt: s.dt,
        }
    }

    pub fn assignment(&self) -> &Assignment {
        &self.assignment
    }

    /// Everyone this agent knows the position of, itself included.
    fn positions(own: &Own, n: &Neighbours) -> Vec<(u32, Vector3<f64>)> {
        std::iter::once((own.id, own.position))
            .chain(n.alive().map(|b| (b.id, shared::msg::v3(b.position))))
            .collect()
    }

    /// Ranks attributes by distance to the current goal at the start (and
    /// whenever a vehicle it has not ranked appears); after a loss applies
    /// [`Assignment::without`], which needs no positions, so survivors that
    /// notice the loss at different steps still agree (beyond the thesis,
    /// which proposes attribute change on a lost leader and stops there).
    fn keep_assignment_current(&mut self, own: &Own, n: &Neighbours, goal: &Vector3<f64>) {
        if let Some(fixed) = &self.fixed {
            // A lost vehicle leaves its slot empty; nobody moves up.
            self.assignment = Assignment::fixed(fixed.iter().filter(|(id, _)| !n.is_lost(*id)));
            return;
        }
        let positions = Self::positions(own, n);
        let newcomer = positions
            .iter()
            .any(|(id, _)| self.assignment.of(*id).is_none());
        if newcomer {
            self.assignment = assign_by_distance(&positions, goal);
            tracing::info!(step = own.step, leader = ?self.assignment.leader(), "attributes assigned");
            return;
        }
        let lost: Vec<u32> = self
            .assignment
            .iter()
            .map(|(id, _)| id)
            .filter(|id| positions.iter().all(|(p, _)| p != id))
            .collect();
        if !lost.is_empty() {
            let old_leader = self.assignment.leader();
            self.assignment = self.assignment.without(&lost);
            let heir = self.assignment.leader() == Some(own.id);
            if heir && old_leader.is_some_and(|l| lost.contains(&l)) {
                self.rejoin = self.sighting.map(|s| s.position);
            }
            tracing::info!(step = own.step, ?lost, leader = ?self.assignment.leader(), "vehicles lost: attributes kept, the leader replaced if lost");
        }
    }

    /// A vehicle's position and velocity as this agent knows them.
    fn body(own: &Own, n: &Neighbours, id: u32) -> Option<(Vector3<f64>, Vector3<f64>)> {
        if id == own.id {
            return Some((own.position, own.velocity));
        }
        n.get(id)
            .map(|b| (shared::msg::v3(b.position), shared::msg::v3(b.velocity)))
    }

    /// The leader reached the goal: next goal (attribute change, hold one
    /// step) or, after the last, hold for good (thesis 4.1, listing A.1).
    fn on_goal_reached(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) {
        self.goal_index += 1;
        tracing::info!(step = own.step, goal = self.goal_index, "goal reached");
        if self.goal_index >= goals.len() {
            self.done = true;
            return;
        }
        if self.fixed.is_none() {
            self.assignment = assign_by_distance(&Self::positions(own, n), &goals[self.goal_index]);
        }
        self.holding = true;
        tracing::info!(step = own.step, leader = ?self.assignment.leader(), "attribute change");
    }

    /// The leader's position and velocity at this step: heard directly, or
    /// else the freshest sighting a neighbour relays, brought forward to now.
    /// Either way it is what this agent's next beacon relays.
    fn find_leader(
        &mut self,
        own: &Own,
        n: &Neighbours,
        leader_id: u32,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        self.sighting = match Self::body(own, n, leader_id) {
            Some((position, velocity)) => Some(Sighting {
                position,
                velocity,
                step: own.step,
            }),
            None => freshest(n.alive().filter(|b| b.leader_id.get() == Some(leader_id))),
        };
        self.sighting.map(|s| s.at(own.step, self.dt))
    }

    /// The neighbour whose relayed sighting of the leader is the freshest.
    fn relay_source<'a>(&self, n: &'a Neighbours) -> Option<&'a Beacon> {
        let step = self.sighting?.step;
        n.alive().find(|b| b.reference_step == step)
    }

    /// The leader's formation decision from its own evidence and the tail's
    /// (thesis 4.2): obstacle seen -> chokepoint formation; neither leader
    /// nor tail sees anything -> open formation again.
    fn leader_formation(&self, n: &Neighbours) -> FormationId {
        let Some(choke) = self.choke else {
            return self.open;
        };
        let tail_sees = self
            .assignment
            .tail()
            .and_then(|id| n.get(id))
            .is_some_and(|b| b.flags.contains(BeaconFlags::OBSTACLE_SEEN));
        match (self.formation == choke, self.sees_obstacle, tail_sees) {
            (_, true, _) => choke,
            (true, false, true) => choke,
            _ => self.open,
        }
    }

    fn follower_command(
        &mut self,
        own: &Own,
        me: LosAttribute,
        leader: (Vector3<f64>, Vector3<f64>),
        goal: &Vector3<f64>,
    ) -> Vector3<f64> {
        let (p_l, v_l) = leader;
        let to_goal = (goal - p_l).try_normalize(1e-9);
        // v̂_l: the leader's velocity; at rest, the way to its goal. A vehicle
        // with inertia (braking-aware laws) takes its leader's heading from
        // where that leader flies, its goal: after an attribute change the
        // new leader's velocity still points the old way for a few tenths of
        // a second, and slots placed along it would send the line the wrong
        // way. The thesis's point leader flies its command at once, so there
        // the two agree.
        let measured = v_l.try_normalize(1e-9);
        let heading = match self.braking {
            None => measured.or(to_goal),
            Some(_) => to_goal.or(measured),
        }
        .or(self.heading)
        .unwrap_or_else(Vector3::x);
        self.heading = Some(heading);
        let Some(slot) = self.formations.get(self.formation).and_then(|f| f.slot(me)) else {
            tracing::warn!(attribute = me.get(), "no slot for this attribute: holding");
            return Vector3::zeros();
        };
        let l = tracking_vector(&p_l, &own.position, &slot_offset(&slot, &heading));
        self.tracking_error = l.norm();
        let gains = match &self.braking {
            None => self.gains,
            // Look-ahead ≥ twice, k_s ≥ once the distance flown in the
            // response time (see `LosGains::for_response_time`).
            Some(b) => self.gains.for_response_time(v_l.norm(), b.lag, 2.0, 1.0),
        };
        follower_velocity(&l, &v_l, &heading, &gains)
    }

    /// Where the leader flies: the lost leader's place while rejoining its
    /// line (until within the goal tolerance of it, or past it), else the
    /// goal.
    fn aim(&mut self, own: &Own, goal: &Vector3<f64>) -> Vector3<f64> {
        if let Some(r) = self.rejoin {
            let reached = (r - own.position).norm() <= self.spec.goal_tolerance;
            let passed = (goal - r).dot(&(r - own.position)) < 0.0;
            if reached || passed {
                self.rejoin = None;
            }
        }
        let target = self.rejoin.unwrap_or(*goal);
        // Through a gap ahead by its middle, along its axis (beyond the
        // thesis, whose leader flies its goal line: off the gap's centre
        // line that grazes a jaw of a gap only a little wider than a
        // vehicle needs).
        let heading = (target - own.position).xy();
        match self.opening.and_then(|o| o.through(&heading, GAP_AXIS_M)) {
            Some(t) => Vector3::new(t.x, t.y, target.z),
            None => target,
        }
    }

    /// Stops for good: the mission cannot be flown from here.
    fn give_up(&mut self, own: &Own, f: Failure, why: String) {
        tracing::error!(agent = own.id, step = own.step, "{}: {why}", f.describe());
        self.failed = Some((f, why));
    }

    fn avoid(
        &mut self,
        own: &Own,
        me: LosAttribute,
        n: &Neighbours,
        v: Vector3<f64>,
    ) -> Vector3<f64> {
        self.avoiding = false;
        if !self.spec.avoidance {
            return v;
        }
        let others: Vec<Other> = n
            .alive()
            .filter_map(|b| {
                Some(Other {
                    attribute: self.assignment.of(b.id)?,
                    position: shared::msg::v3(b.position),
                    velocity: shared::msg::v3(b.velocity),
                })
            })
            .collect();
        let radius = self.spec.avoid_radius;
        let yielded = match &self.braking {
            None => yield_velocity(me, &own.position, &others, radius), // eq. 3.15-3.16
            Some(b) => yield_velocity_braking(me, &own.position, &own.velocity, &others, radius, b),
        };
        match (yielded, &self.braking) {
            (Some(y), _) => {
                self.avoiding = true;
                y
            }
            (None, None) => v,
            (None, Some(b)) => cap_closing(me, &own.position, v, &others, radius, b),
        }
    }
}

impl Method for LeaderFollower {
    fn observe(
        &mut self,
        own: &Own,
        scan: Option<&LidarScan>,
        n: &Neighbours,
        goals: &[Vector3<f64>],
    ) {
        self.ghosts.update(own.step, n);
        let (Some(mount), Some(scan)) = (&self.mount, scan) else {
            return;
        };
        let known: Vec<Vector3<f64>> = n
            .alive()
            .map(|b| shared::msg::v3(b.position))
            .chain(self.ghosts.positions(own.step))
            .collect();
        let returns = mount.returns(scan, &own.position, own.yaw);
        // The goal marker is not an obstacle (listing A.3).
        let goal = goals.get(self.goal_index);
        let evidence = unexplained(&returns, &known, goal, self.spec.ignore_radius);
        self.sees_obstacle = !evidence.is_empty();
        let heading = goal.map(|g| (self.rejoin.unwrap_or(*g) - own.position).xy());
        self.opening =
            heading.and_then(|h| opening(&evidence, &own.position.xy(), &h, self.lookahead));
        self.gap = self.opening.as_ref().and_then(Opening::width);
        let narrow = self.gap.is_some_and(|g| g < self.needed);
        self.narrow_scans = if narrow { self.narrow_scans + 1 } else { 0 };
    }

    fn beacon(&self, own: &Own) -> Beacon {
        let flags = [
            (self.sees_obstacle, BeaconFlags::OBSTACLE_SEEN),
            (self.done, BeaconFlags::DONE),
            (self.holding, BeaconFlags::HOLDING),
            (self.avoiding, BeaconFlags::AVOIDING),
            (self.failed.is_some(), BeaconFlags::FAILED),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .fold(BeaconFlags::empty(), |acc, (_, bit)| acc | *bit);
        let mut beacon = Beacon {
            attribute: self.assignment.of(own.id).map_or(0, LosAttribute::get),
            formation: self.formation.0,
            goal_index: self.goal_index as u32,
            flags,
            leader_id: self.assignment.leader().into(),
            assignment_hash: self.assignment.digest(),
            position: shared::msg::a3(&own.position),
            velocity: shared::msg::a3(&own.velocity),
            tracking_error: self.tracking_error,
            scale: 1.0,
            gap_m: self.gap_at_failure.or(self.gap).unwrap_or(f64::INFINITY),
            reference_step: u64::MAX,
            needed_m: self.gap_at_failure.map_or(0.0, |_| self.needed),
            failure: self.failed.as_ref().map_or(0, |(f, _)| *f as u32),
            ..Default::default()
        };
        Sighting::relay(self.sighting.as_ref(), &mut beacon);
        beacon
    }

    fn decide(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> Vector3<f64> {
        self.holding = false;
        if self.done || goals.is_empty() {
            return Vector3::zeros();
        }
        let goal = goals[self.goal_index.min(goals.len() - 1)];
        self.keep_assignment_current(own, n, &goal);
        let (Some(me), Some(leader_id)) = (self.assignment.of(own.id), self.assignment.leader())
        else {
            return Vector3::zeros();
        };
        let Some(leader) = self.find_leader(own, n, leader_id) else {
            tracing::warn!(leader = leader_id, "leader not heard, nor relayed: holding");
            return Vector3::zeros();
        };
        if (goal - leader.0).norm() <= self.spec.goal_tolerance {
            self.on_goal_reached(own, n, goals);
            return Vector3::zeros();
        }
        if self.failed.is_some() {
            return Vector3::zeros();
        }
        if me.is_leader() {
            let confirmed = self.narrow_scans >= NARROW_SCANS;
            if let Some(gap) = self.gap.filter(|g| *g < self.needed && confirmed) {
                self.gap_at_failure = Some(gap);
                self.give_up(
                    own,
                    Failure::GapTooNarrow,
                    format!("gap {gap:.2} m ahead, the swarm needs {:.2} m", self.needed),
                );
                return Vector3::zeros();
            }
            self.formation = self.leader_formation(n);
            self.tracking_error = 0.0;
            if let Some(Opening::Across { ahead }) = self.opening
                && ahead < self.spec.avoid_radius
            {
                // A body nobody explains on the path, as close as a vehicle
                // that outranks us may come (eq. 3.15's radius): hold until
                // it clears (beyond the thesis, docs/algorithms.md §3).
                self.holding = true;
                return Vector3::zeros();
            }
            // At the aim point there is nowhere to fly.
            return (self.aim(own, &goal) - own.position)
                .try_normalize(0.0)
                .map_or_else(Vector3::zeros, |u| self.speed * u);
        }
        if let Some(b) = n.get(leader_id).or_else(|| self.relay_source(n)) {
            self.formation = FormationId(b.formation);
        }
        let v = self.follower_command(own, me, leader, &goal);
        self.avoid(own, me, n, v)
    }

    fn failure(&self) -> Option<&str> {
        self.failed.as_ref().map(|(_, why)| why.as_str())
    }
}
