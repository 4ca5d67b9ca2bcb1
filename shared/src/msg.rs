//! Every message that crosses a process boundary.
//!
//! All payloads are plain `#[repr(C)]` values that iceoryx2 hands over in
//! shared memory without serialisation. Each carries a [`Stamp`]: the step it
//! belongs to and the monotonic time at which its producer sent it, so that the
//! latency of every hop can be profiled without changing these types.
//!
//! Vectors are `[f64; 3]` in the world frame (x, y, z; z up; metres, m/s).

use iceoryx2::prelude::ZeroCopySend;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Most goals a mission can hold.
pub const MAX_GOALS: usize = 32;
/// Most beams one planar scanner can carry in a [`LidarScan`].
pub const MAX_BEAMS: usize = 1024;
/// Scanners on one vehicle: two planar scanners, front and rear (thesis
/// ch. 2's LiDAR model; docs/algorithms.md).
pub const SCANNERS: usize = 2;

/// Step number and send time of a message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[repr(C)]
pub struct Stamp {
    /// Control step the message belongs to.
    pub step: u64,
    /// `CLOCK_MONOTONIC` nanoseconds when the producer sent it.
    pub sent_ns: u64,
}

impl Stamp {
    /// A stamp for `step`, taken now.
    pub fn now(step: u64) -> Self {
        Self {
            step,
            sent_ns: crate::clock::monotonic_ns(),
        }
    }
}

/// World -> agent i: its own vehicle's state at the start of a step.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::VehicleState")]
#[repr(C)]
pub struct VehicleState {
    pub stamp: Stamp,
    pub id: u32,
    pub flags: VehicleFlags,
    /// Simulated time, s.
    pub t: f64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// Attitude quaternion body -> world, (w, x, y, z).
    pub attitude: [f64; 4],
    /// Body angular rates, rad/s.
    pub body_rates: [f64; 3],
}

bitflags::bitflags! {
    /// Bits of [`VehicleState::flags`].
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
    #[serde(transparent)]
    #[repr(transparent)]
    pub struct VehicleFlags: u32 {
        /// The vehicle touched an obstacle or another vehicle: it is down.
        const CRASHED = 1;
}
}

// SAFETY: a `#[repr(transparent)]` wrapper of a `u32`, with no pointers:
// every bit pattern is valid in another process's address space.
unsafe impl ZeroCopySend for VehicleFlags {}

/// World -> agent i: both planar scans of its LiDAR.
///
/// `ranges[s][k]` is beam k of scanner s; a value equal to `max_range` means
/// "no return". Only the first `beams` entries of each scanner are valid.
#[derive(Debug, Clone, Copy, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::LidarScan")]
#[repr(C)]
pub struct LidarScan {
    pub stamp: Stamp,
    pub id: u32,
    pub beams: u32,
    pub max_range: f32,
    #[serde(skip)]
    pub _pad: u32,
    #[serde(with = "serde_with::As::<[[serde_with::Same; MAX_BEAMS]; SCANNERS]>")]
    pub ranges: [[f32; MAX_BEAMS]; SCANNERS],
}

impl Default for LidarScan {
    fn default() -> Self {
        Self {
            stamp: Stamp::default(),
            id: 0,
            beams: 0,
            max_range: 0.0,
            _pad: 0,
            ranges: [[0.0; MAX_BEAMS]; SCANNERS],
        }
    }
}

impl LidarScan {
    /// The valid beams of scanner `s`.
    pub fn scanner(&self, s: usize) -> &[f32] {
        // An unfit count (more than the message holds) never indexes past it.
        &self.ranges[s][..(self.beams as usize).min(MAX_BEAMS)]
    }
}

/// Agent i -> world: the velocity setpoint for one step.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::Command")]
#[repr(C)]
pub struct Command {
    pub stamp: Stamp,
    /// Stamp of the [`VehicleState`] this command answers (end-to-end latency).
    pub answers: Stamp,
    pub id: u32,
    /// Real time: the most steps past the state it answers that the vehicle
    /// may fly this command before its flight controller brakes to a hover,
    /// had no newer one come: the agent's own estimate of how long flying
    /// it blind keeps clear of its neighbours (`model::failsafe::lease`),
    /// never longer than the world's `[realtime] command_timeout_s`.
    pub lease_steps: u32,
    /// Velocity setpoint, world frame, m/s.
    pub velocity: [f64; 3],
}

/// Agent i -> its neighbours: what a vehicle shares with the swarm.
///
/// This is everything another agent may know about vehicle `id`; no agent
/// ever sees the world's view of another vehicle.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::Beacon")]
#[repr(C)]
pub struct Beacon {
    pub stamp: Stamp,
    pub id: u32,
    /// Attribute number (LOS: 1 = leader, 2..N followers; containment:
    /// followers 1..M, leaders M+1..N); 0 before the first assignment.
    pub attribute: u32,
    /// Index of the formation in force, into the scenario's formation list.
    pub formation: u32,
    /// Index of the goal this vehicle is flying to.
    pub goal_index: u32,
    pub flags: BeaconFlags,
    /// Id of the vehicle this agent believes is the leader (containment:
    /// the front-right leader, the keeper of V), if it knows one.
    pub leader_id: MaybeId,
    /// Hash of this agent's whole attribute assignment: agents that agree
    /// on who is who carry the same value.
    pub assignment_hash: u64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// Distance to this vehicle's formation slot, m (0 for a leader).
    pub tracking_error: f64,
    /// A reference the method shares (containment: the virtual leader; LOS:
    /// the leader's position as this agent last knew it, relayed to the
    /// followers that cannot hear the leader).
    pub reference: [f64; 3],
    /// Velocity of that reference (LOS: the leader's), m/s.
    pub reference_velocity: [f64; 3],
    /// Step at which the reference was measured (LOS relay; `u64::MAX`:
    /// this agent knows no reference).
    pub reference_step: u64,
    /// Containment in real time, with [`BeaconFlags::RELABEL`]: the step
    /// whose beacons every agent re-labels from at the current goal;
    /// without it, the step the attributes in force came from (0 before
    /// the first change), so an agent that missed the announcement
    /// re-labels alike.
    pub relabel_step: u64,
    /// Heading of that reference, rad.
    pub reference_heading: f64,
    /// Lateral scale of the formation in force (1 = default).
    pub scale: f64,
    /// Width of the free corridor ahead measured by this agent's LiDAR, m
    /// (infinity: nothing measured).
    pub gap_m: f64,
    /// With a [`Failure`] about the way ahead: the width the swarm needs to
    /// pass, m (0 otherwise).
    pub needed_m: f64,
    /// With [`Failure::GapOffPath`]: how far the gap's centre lies off the
    /// swarm's path, m (left > 0; 0 otherwise).
    pub offset_m: f64,
    /// Why the agent gave up ([`Failure`] as a number; 0 = it did not).
    pub failure: u32,
    /// Neighbours' beacons this agent has discarded as unfit so far.
    pub discarded: u32,
}

/// Why an agent gave up on the mission (with [`BeaconFlags::FAILED`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Failure {
    /// The measured gap is narrower than the swarm can pass.
    GapTooNarrow = 1,
    /// Too few leaders are left to enclose the followers (containment).
    TooFewLeaders = 2,
    /// A follower has no path from any leader left (containment).
    FollowerCutOff = 3,
    /// The path ahead stays blocked with the formation at its narrowest
    /// safe width and no gap measured (containment; `needed_m`).
    PathBlocked = 4,
    /// The gap ahead is wide enough but lies off the swarm's path, and
    /// narrowing alone cannot get through it (containment; `gap_m`,
    /// `offset_m`).
    GapOffPath = 5,
    /// The vehicle is blown off its track by more than its wall margin:
    /// the air is stronger than it can fly against (containment; `offset_m`:
    /// how far off, m).
    BlownOffTrack = 6,
    /// The method itself failed: a Python method raised, returned what
    /// cannot be flown, or gave up (its words in the run directory,
    /// `logs/agent-<id>.why`; the traceback in the agent's log).
    Method = 7,
    /// The method cannot go on for another reason (see the agent's log).
    Other = 99,
}

impl Failure {
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            1 => Self::GapTooNarrow,
            2 => Self::TooFewLeaders,
            3 => Self::FollowerCutOff,
            4 => Self::PathBlocked,
            5 => Self::GapOffPath,
            6 => Self::BlownOffTrack,
            7 => Self::Method,
            99 => Self::Other,
            _ => return None,
        })
    }

    pub fn describe(self) -> &'static str {
        match self {
            Self::GapTooNarrow => "the gap ahead is narrower than the swarm can pass",
            Self::TooFewLeaders => "fewer than 3 leaders are left",
            Self::FollowerCutOff => "a follower has no path from any leader",
            Self::PathBlocked => "the path ahead stays blocked at the formation's narrowest width",
            Self::GapOffPath => "the gap ahead lies off the swarm's path",
            Self::BlownOffTrack => {
                "the wind blows a vehicle off its track by more than its wall margin"
            }
            Self::Method => "its method failed (see the agent's log)",
            Self::Other => "the method cannot go on (see the agent's log)",
        }
    }
}

bitflags::bitflags! {
    /// Bits of [`Beacon::flags`].
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
    #[serde(transparent)]
    #[repr(transparent)]
    pub struct BeaconFlags: u32 {
        /// The agent's own LiDAR sees an obstacle that no neighbour explains.
        const OBSTACLE_SEEN = 1;
        /// The agent has reached the mission's last goal and holds position.
        const DONE = 1 << 1;
        /// The agent holds still this step (attribute change).
        const HOLDING = 1 << 2;
        /// The agent gave up: the mission cannot be flown (reason in its log).
        const FAILED = 1 << 3;
        /// Containment: the formation is complete as this agent sees it.
        const FORMATION_COMPLETE = 1 << 4;
        /// Containment: the path ahead of this front leader is blocked.
        const PATH_BLOCKED = 1 << 5;
        /// The agent is yielding to a higher-priority vehicle (eq. 3.15-3.16).
        const AVOIDING = 1 << 6;
        /// Lock-step channel fault: this step's beacon was lost on the way. Only
        /// `stamp` and `id` mean anything; the receiver knows the slot passed
        /// empty (as a slotted radio does) and keeps the last good beacon.
        const DROPPED = 1 << 7;
        /// The agent is leaving the swarm (its vehicle is down, or it was told
        /// to stop): its neighbours drop it at once instead of waiting out its
        /// silence. A vehicle killed outright sends nothing; liveness covers it.
        const SIGNING_OFF = 1 << 8;
        /// Containment in real time: the keeper of V (the front-right leader)
        /// says V reached the current goal; everyone re-labels from the
        /// beacons of [`Beacon::relabel_step`], so all compute the same.
        const RELABEL = 1 << 9;
}
}

// SAFETY: a `#[repr(transparent)]` wrapper of a `u32`, with no pointers:
// every bit pattern is valid in another process's address space.
unsafe impl ZeroCopySend for BeaconFlags {}

/// Orchestrator -> all: the ordered goals of the mission.
#[derive(Debug, Clone, Copy, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::Mission")]
#[repr(C)]
pub struct Mission {
    pub stamp: Stamp,
    pub goal_count: u32,
    #[serde(skip)]
    pub _pad: u32,
    pub goals: [[f64; 3]; MAX_GOALS],
}

impl Mission {
    /// A mission flying to `goals` in order (at most [`MAX_GOALS`]).
    pub fn new(goals: &[[f64; 3]]) -> Self {
        let mut m = Self {
            stamp: Stamp::now(0),
            goal_count: goals.len().min(MAX_GOALS) as u32,
            _pad: 0,
            goals: [[0.0; 3]; MAX_GOALS],
        };
        m.goals[..m.goal_count as usize].copy_from_slice(&goals[..m.goal_count as usize]);
        m
    }

    /// The goals, in order.
    pub fn goals(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.goals[..self.goal_count as usize]
            .iter()
            .map(|g| v3(*g))
    }
}

/// Orchestrator -> all: run control.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::RunControl")]
#[repr(C)]
pub struct RunControl {
    pub stamp: Stamp,
    /// [`RunCommand`] as a number.
    pub command: u32,
    #[serde(skip)]
    pub _pad: u32,
}

/// What a [`RunControl`] asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunCommand {
    /// Every process is ready: fly.
    Start,
    /// The mission is over (or aborted): exit cleanly.
    Stop,
}

impl RunControl {
    pub fn new(command: RunCommand) -> Self {
        Self {
            stamp: Stamp::now(0),
            command: match command {
                RunCommand::Start => 1,
                RunCommand::Stop => 2,
            },
            _pad: 0,
        }
    }

    pub fn command(&self) -> Option<RunCommand> {
        match self.command {
            1 => Some(RunCommand::Start),
            2 => Some(RunCommand::Stop),
            _ => None,
        }
    }
}

/// World -> recorder: the header of one step's telemetry; the payload is a
/// slice with one [`VehicleRecord`] per vehicle.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("swarmpass::TelemetryHeader")]
#[repr(C)]
pub struct TelemetryHeader {
    pub stamp: Stamp,
    /// Simulated time, s.
    pub t: f64,
    /// Vehicles in the slice.
    pub vehicles: u32,
    /// Contacts detected at this step.
    pub contacts: u32,
    /// Commands the world has discarded as unfit so far.
    pub bad_commands: u32,
    /// Real time, so far (this tick included; so a recorder that missed a
    /// frame still has the whole count): ticks more than a period late.
    pub late_ticks: u32,
    /// Real time: how much later than its schedule this tick came, ns (0
    /// in lock-step, which keeps no schedule).
    pub late_ns: u64,
    /// Real time, so far: the latest tick, ns behind its schedule.
    pub worst_late_ns: u64,
    /// Real time, so far: vehicle-steps held on a stale command.
    pub held_vehicle_steps: u64,
    /// Real time, so far: the oldest command a vehicle flew, in steps.
    pub oldest_command_age: u32,
    pub _pad: u32,
}

/// World -> recorder: one vehicle at one step, with the command it flew.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("swarmpass::VehicleRecord")]
#[repr(C)]
pub struct VehicleRecord {
    pub id: u32,
    pub flags: RecordFlags,
    /// What the vehicle touched this step, if anything.
    pub contact: ContactCode,
    /// How many steps old the state was that the command flown from this
    /// step on answers (0: this step's; always 0 in lock-step).
    pub command_age: u32,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub attitude: [f64; 4],
    /// The setpoint applied from this step on.
    pub command: [f64; 3],
    /// Rotor speeds, rad/s (zero for the kinematic model).
    pub motor_speeds: [f64; 4],
    /// Distance from the vehicle's surface to the nearest obstacle, m.
    pub obstacle_clearance: f64,
    /// When the world received this step's command (monotonic ns; 0 if none).
    pub command_received_ns: u64,
    /// When the agent sent that command (monotonic ns; 0 if none).
    pub command_sent_ns: u64,
    /// When the world published this step's state to the vehicle
    /// (monotonic ns): with `command_received_ns`, the end-to-end latency.
    pub state_sent_ns: u64,
}

bitflags::bitflags! {
    /// Bits of [`VehicleRecord::flags`].
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
    #[repr(transparent)]
    pub struct RecordFlags: u32 {
        /// The vehicle takes part in the lock-step (its agent is alive).
        const LIVE = 1;
        /// The vehicle is down (crashed).
        const CRASHED = 1 << 1;
        /// The agent answered this step (its command is fresh).
        const ANSWERED = 1 << 2;
        /// Real time: the command was older than `[realtime]
        /// command_timeout_s`, so the vehicle brakes and hovers instead
        /// (the flight controller's offboard-loss failsafe).
        const FAILSAFE = 1 << 3;
}
}

// SAFETY: a `#[repr(transparent)]` wrapper of a `u32`, with no pointers:
// every bit pattern is valid in another process's address space.
unsafe impl ZeroCopySend for RecordFlags {}

/// What a vehicle touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    Obstacle,
    Vehicle(u32),
}

/// [`Option<Contact>`] as it travels in shared memory: one `u32`, the id
/// of the vehicle touched, with the two ids no vehicle has (see
/// [`WORLD_ID`]) for "an obstacle" and "nothing".
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct ContactCode(u32);

impl ContactCode {
    const NONE: u32 = u32::MAX;
    const OBSTACLE: u32 = u32::MAX - 1;

    pub fn get(self) -> Option<Contact> {
        match self.0 {
            Self::NONE => None,
            Self::OBSTACLE => Some(Contact::Obstacle),
            id => Some(Contact::Vehicle(id)),
        }
    }
}

impl Default for ContactCode {
    fn default() -> Self {
        Self(Self::NONE)
    }
}

impl From<Option<Contact>> for ContactCode {
    fn from(c: Option<Contact>) -> Self {
        Self(match c {
            None => Self::NONE,
            Some(Contact::Obstacle) => Self::OBSTACLE,
            Some(Contact::Vehicle(id)) => id,
        })
    }
}

/// A vehicle id or none ([`Option<u32>`]) as it travels in shared memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[repr(C)]
pub struct MaybeId(u32);

impl MaybeId {
    pub const NONE: Self = Self(u32::MAX);

    pub fn get(self) -> Option<u32> {
        (self != Self::NONE).then_some(self.0)
    }
}

impl Default for MaybeId {
    fn default() -> Self {
        Self::NONE
    }
}

impl From<Option<u32>> for MaybeId {
    fn from(id: Option<u32>) -> Self {
        id.map_or(Self::NONE, Self)
    }
}

/// Recorder -> world: the last step the recorder has stored, so the world
/// never runs further ahead than the recorder's buffers hold.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("swarmpass::Progress")]
#[repr(C)]
pub struct Progress {
    pub stamp: Stamp,
}

/// Any process -> orchestrator: "my ports exist, I can fly".
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarmpass::Ready")]
#[repr(C)]
pub struct Ready {
    pub stamp: Stamp,
    /// Vehicle id of an agent, [`WORLD_ID`] for the world.
    pub id: u32,
    #[serde(skip)]
    pub _pad: u32,
}

/// The id the world uses where a vehicle id is expected.
pub const WORLD_ID: u32 = u32::MAX;

/// `[f64; 3]` -> `Vector3`.
pub fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// `Vector3` -> `[f64; 3]`.
pub fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Whether every number in `xs` is finite: messages with NaN or infinity are
/// discarded, never acted on.
pub fn all_finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Largest coordinate, velocity or reference a fit message carries (m,
/// m/s): a thousand kilometres is beyond any flight, while `1e300` is
/// finite and would overflow the laws' squares.
pub const MAX_MAGNITUDE: f64 = 1e6;
/// Largest velocity setpoint the world flies, m/s: far beyond any vehicle
/// (the scenario's speeds stop at 40 m/s), so no law's command is cut.
pub const MAX_COMMAND_SPEED: f64 = 1e3;

/// Whether every number in `xs` is finite and within `bound`.
fn all_within(xs: &[f64], bound: f64) -> bool {
    xs.iter().all(|x| x.is_finite() && x.abs() <= bound)
}

impl Beacon {
    /// Whether the beacon is fit to act on: finite numbers of a flight's
    /// size, an attribute in range (0 = not assigned yet), only flags that
    /// are defined.
    pub fn is_sane(&self, max_attribute: u32) -> bool {
        all_within(&self.position, MAX_MAGNITUDE)
            && all_within(&self.velocity, MAX_MAGNITUDE)
            && all_within(&self.reference, MAX_MAGNITUDE)
            && all_within(&self.reference_velocity, MAX_MAGNITUDE)
            && self.tracking_error.is_finite()
            && self.reference_heading.is_finite()
            && self.scale.is_finite()
            && !self.gap_m.is_nan()
            && self.needed_m.is_finite()
            && self.offset_m.is_finite()
            && self.attribute <= max_attribute
            && BeaconFlags::from_bits(self.flags.bits()).is_some()
    }
}

impl Command {
    /// Whether the command is fit to fly: finite, within
    /// [`MAX_COMMAND_SPEED`] on every axis.
    pub fn is_sane(&self) -> bool {
        all_within(&self.velocity, MAX_COMMAND_SPEED)
    }
}

impl VehicleState {
    /// Whether the world's state is fit for vehicle `id` to act on: its
    /// own, of a flight's size, with only defined flags.
    pub fn is_sane(&self, id: u32) -> bool {
        self.id == id
            && self.t.is_finite()
            && all_within(&self.position, MAX_MAGNITUDE)
            && all_within(&self.velocity, MAX_MAGNITUDE)
            && all_finite(&self.attitude)
            && all_finite(&self.body_rates)
            && VehicleFlags::from_bits(self.flags.bits()).is_some()
    }
}

impl LidarScan {
    /// Whether the scan is fit for vehicle `id`: its own, no more beams
    /// than the message holds, a positive range, no NaN return.
    pub fn is_sane(&self, id: u32) -> bool {
        let beams = self.beams as usize;
        self.id == id
            && (1..=MAX_BEAMS).contains(&beams)
            && self.max_range.is_finite()
            && self.max_range > 0.0
            && self
                .ranges
                .iter()
                .all(|r| r[..beams].iter().all(|x| !x.is_nan()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_keeps_goal_order() {
        let m = Mission::new(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        let g: Vec<_> = m.goals().collect();
        assert_eq!(
            g,
            vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0)]
        );
    }

    #[test]
    fn run_control_round_trips() {
        assert_eq!(
            RunControl::new(RunCommand::Stop).command(),
            Some(RunCommand::Stop)
        );
        let bogus = RunControl {
            command: 77,
            ..Default::default()
        };
        assert_eq!(bogus.command(), None);
    }

    #[test]
    fn nan_beacon_is_not_sane() {
        let mut b = Beacon {
            attribute: 1,
            ..Default::default()
        };
        assert!(b.is_sane(5));
        b.velocity[1] = f64::NAN;
        assert!(!b.is_sane(5));
        b.velocity[1] = 0.0;
        b.attribute = 9;
        assert!(!b.is_sane(5));
        b.attribute = 0;
        assert!(b.is_sane(5), "unassigned is a valid state");
    }
}
