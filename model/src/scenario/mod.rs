//! The scenario file: vehicles, formations, goals, obstacles, gains, rates.
//!
//! A scenario is TOML read with serde (`deny_unknown_fields` everywhere), then
//! checked as a whole by [`Scenario::validate`]. Every error names the file,
//! the field and, where it can, the line — before any process starts.
//!
//! This module holds the schema (the types serde fills) and the questions the
//! processes ask of a loaded scenario; `load` reads the file and attaches file
//! and line to a finding, `validate` makes the whole-file checks.

mod gaps;
mod graph;
mod hosts;
mod load;
mod python;
mod validate;

pub use graph::NeighbourGraph;
pub use hosts::{MAIN_HOST, NetworkSpec, RadioSpec};
pub use python::{PythonEntry, PythonSpec};

use serde::Deserialize;
use shared::clock::ClockMode;
use toml::Spanned;

/// The swarm method a scenario flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MethodKind {
    /// LOS leader-follower (thesis ch. 3-4).
    Los,
    /// Formation-containment with a virtual leader (thesis ch. 5-6).
    Containment,
    /// The class the `[python]` table names, flown in a Python child of
    /// each agent (docs/adding-a-method.md, "Your method in Python").
    Python,
}

impl MethodKind {
    /// What everyone outside the method needs to know of it. A new method
    /// states it here, once; the recorder, the live view, the plots, the
    /// step protocol and the bridge read these, never the kind.
    pub fn traits(self) -> MethodTraits {
        match self {
            // A Python vehicle flies as an LOS one ([`MethodKind::family`]).
            Self::Los | Self::Python => MethodTraits {
                leads_by_attribute: true,
                beacon_round: false,
                lidar: LidarDefault::Everyone,
                virtual_leader: false,
            },
            Self::Containment => MethodTraits {
                leads_by_attribute: false,
                beacon_round: true,
                lidar: LidarDefault::Leaders,
                virtual_leader: true,
            },
        }
    }
}

impl MethodKind {
    /// The method whose rules the scenario's checks apply: a Python method
    /// flies as LOS does (attribute 1 leads, formations by attribute, every
    /// vehicle a LiDAR, no beacon round), so Python and Rust LOS vehicles fly
    /// in one swarm. Containment has no Python form: its replicated virtual
    /// leader needs every agent to do the same floating-point operations
    /// (ARCHITECTURE.md, "Determinism").
    pub fn family(self) -> Self {
        match self {
            Self::Los | Self::Python => Self::Los,
            Self::Containment => Self::Containment,
        }
    }
}

/// A swarm method as the processes around it see it ([`MethodKind::traits`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodTraits {
    /// Whether the swarm's one leader is whoever holds attribute 1, so that
    /// leadership changes hands (LOS: the attribute change of thesis ch. 4);
    /// otherwise the leaders are the scenario's own (containment: the LiDAR
    /// vertices round the followers), whatever their attribute.
    pub leads_by_attribute: bool,
    /// Whether every agent decides step k on every neighbour's step-k
    /// beacon (containment replicates state: ARCHITECTURE.md,
    /// "Determinism"), so that in real time a beacon round precedes the
    /// decision and a beacon rings its hearers.
    pub beacon_round: bool,
    /// Who carries a LiDAR where the scenario does not say.
    pub lidar: LidarDefault,
    /// Whether the swarm follows a virtual leader every agent computes,
    /// whose hold the words of a stuck run name.
    pub virtual_leader: bool,
}

/// Who carries a LiDAR by default ([`MethodTraits::lidar`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LidarDefault {
    Everyone,
    /// The scenario's leaders only.
    Leaders,
}

/// Who leads a swarm ([`Scenario::leadership`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Leadership {
    /// Whoever holds attribute 1 leads ([`MethodTraits::leads_by_attribute`]).
    pub by_attribute: bool,
    /// Otherwise: the scenario's leaders, by vehicle id.
    leaders: Vec<bool>,
}

impl Leadership {
    /// Whether vehicle `id`, holding `attribute`, leads.
    pub fn leads(&self, id: u32, attribute: u32) -> bool {
        match self.by_attribute {
            true => attribute == 1,
            false => self.leaders.get(id as usize).copied().unwrap_or(false),
        }
    }

    /// How vehicle `id` is labelled: `3 leader` where one vehicle leads,
    /// `3 L2` or `3 F5` (leader or follower, and its attribute) otherwise.
    pub fn label(&self, id: u32, attribute: u32) -> String {
        match (self.leads(id, attribute), self.by_attribute) {
            (true, true) => format!("{id} leader"),
            (true, false) => format!("{id} L{attribute}"),
            (false, _) => format!("{id} F{attribute}"),
        }
    }
}

/// How the world integrates vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DynamicsKind {
    /// `p(t+dt) = p(t) + dt v_cmd`: the thesis listings' update rule.
    #[default]
    Kinematic,
    /// Rigid body with four rotors and an onboard flight controller
    /// (`world::dynamics::quadrotor`); parameters in `[quadrotor]`.
    Quadrotor,
}

/// The vehicle's part in the swarm, where the method has parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehicleRole {
    /// LOS: leader or follower by attribute; containment: a LiDAR leader.
    #[default]
    Leader,
    /// Containment: a sensorless follower.
    Follower,
}

/// Speed law of eq. 3.14.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpeedLaw {
    /// The equation: a follower ahead of its slot slows down.
    #[default]
    Signed,
    /// The listing's `abs()` variant (reproduces thesis figs. 3.8-3.11).
    ListingAbs,
}

/// Shortest control period, s: 1 kHz, the fastest loop a companion
/// computer closes over a LiDAR and a radio; below it the wall clock cannot
/// keep the period (and `1e-300` is a zero `Duration`).
pub const MIN_DT: f64 = 1e-3;
/// Longest control period, s: a vehicle commanded once a second flies
/// blind between commands; beyond it times overflow (`dt = 1e308` has no
/// `Duration`).
pub const MAX_DT: f64 = 1.0;
/// Fastest speed a scenario may ask of a vehicle, m/s: racing quadrotors
/// reach about 40 m/s; nothing this project flies comes near.
pub const MAX_SPEED: f64 = 40.0;

fn default_max_steps() -> u64 {
    4000
}
fn default_radius() -> f64 {
    0.15
}

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub method: MethodKind,
    /// Control period, s.
    pub dt: f64,
    /// Steps after which an unfinished mission fails.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    #[serde(default)]
    pub dynamics: DynamicsKind,
    #[serde(default)]
    pub clock: ClockMode,
    /// Collision radius of every vehicle, m.
    #[serde(default = "default_radius")]
    pub collision_radius: f64,
    /// Leader (LOS) or virtual-leader (containment) speed, m/s.
    pub speed: f64,
    #[serde(default)]
    pub lidar: LidarSpec,
    #[serde(default)]
    pub comms: CommsSpec,
    /// Real time's failsafes: stale commands and stale beacons.
    #[serde(default)]
    pub realtime: RealtimeSpec,
    #[serde(default)]
    pub los: LosSpec,
    #[serde(default)]
    pub formations: Vec<Spanned<FormationSpec>>,
    pub vehicles: Vec<Spanned<VehicleSpec>>,
    pub goals: Spanned<Vec<[f64; 3]>>,
    #[serde(default)]
    pub obstacles: Vec<Spanned<ObstacleSpec>>,
    /// Formation-containment set-up, required by `method = "containment"`.
    #[serde(default)]
    pub containment: Option<crate::containment::spec::ContainmentSpec>,
    /// Rigid-body parameters for `dynamics = "quadrotor"`, for every vehicle
    /// (each may override any of them in its own `quadrotor = { ... }`, see
    /// [`Scenario::quadrotor_table`]). The world checks them before launch
    /// (`world::validate`).
    #[serde(default)]
    pub quadrotor: Option<Spanned<toml::Table>>,
    /// Downwash, wind, sensor noise (all off by default).
    #[serde(default)]
    pub environment: EnvironmentSpec,
    /// Scheduled faults (kill, stall, beacon loss), see `crate::fault`.
    #[serde(default)]
    pub faults: Vec<Spanned<crate::fault::FaultSpec>>,
    /// The links between hosts (`[[vehicles]] host`), see `hosts`.
    #[serde(default)]
    pub network: NetworkSpec,
    /// The Python method (`method = "python"`, or a vehicle's own
    /// `method = "python"`): its file, class and settings.
    #[serde(default)]
    pub python: Option<Spanned<PythonSpec>>,
}

/// What the world adds to the vehicles' own physics, optionally:
/// rotor downwash between vehicles, wind, sensor noise. Everything is off by
/// default; every random draw comes from `seed`, so a lock-step run is
/// reproduced exactly. The kinematic model ignores forces and wind (noise
/// still applies). See `world::environment`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentSpec {
    /// Seed of every random draw (gusts, state noise, range noise).
    pub seed: u64,
    /// A vehicle below another inside its wake cone is pushed down
    /// (`world::dynamics::quadrotor::downwash_force`).
    pub downwash: bool,
    /// Half-angle at which the wake widens below the upper vehicle, degrees
    /// (0, 90). Chosen: free round jets spread at roughly 10-20°.
    pub downwash_cone_half_angle_deg: f64,
    /// Vertical distance beyond which the wake is ignored, m (> 0).
    pub downwash_max_range_m: f64,
    /// Fraction of the intercepted wake momentum flux that pushes down
    /// (1.0: full stagnation, an uncalibrated upper-end choice).
    pub downwash_coefficient: f64,
    /// Constant wind, world frame, m/s (air velocity; enters the drag).
    pub wind: [f64; 3],
    /// Standard deviation of the gusts on each world axis, m/s: a
    /// first-order Gauss-Markov process added to `wind`, the same everywhere.
    pub gust_std_mps: f64,
    /// Correlation time of the gusts, s (> 0).
    pub gust_time_constant_s: f64,
    /// White noise on the position each vehicle is served, per axis, m.
    pub position_noise_std_m: f64,
    /// White noise on the velocity each vehicle is served, per axis, m/s.
    pub velocity_noise_std_mps: f64,
    /// White noise on each LiDAR return that hits something, m.
    pub range_noise_std_m: f64,
}

impl Default for EnvironmentSpec {
    fn default() -> Self {
        Self {
            seed: 0,
            downwash: false,
            downwash_cone_half_angle_deg: 15.0,
            downwash_max_range_m: 1.5,
            downwash_coefficient: 1.0,
            wind: [0.0; 3],
            gust_std_mps: 0.0,
            gust_time_constant_s: 2.0,
            position_noise_std_m: 0.0,
            velocity_noise_std_mps: 0.0,
            range_noise_std_m: 0.0,
        }
    }
}

impl EnvironmentSpec {
    /// Whether anything random is drawn.
    pub fn is_noisy(&self) -> bool {
        self.gust_std_mps > 0.0
            || self.position_noise_std_m > 0.0
            || self.velocity_noise_std_mps > 0.0
            || self.range_noise_std_m > 0.0
    }
}

/// The LiDAR every sensing vehicle carries (the defaults are listing A.3's
/// geometry, docs/algorithms.md §1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarSpec {
    /// Beams per scanner.
    pub beams: u32,
    /// Field of view of each scanner, degrees.
    pub fov_deg: f64,
    /// A return of exactly this range means "no hit", m.
    pub max_range: f64,
    /// Scanner 1 sits this far ahead of the body centre, scanner 2 as far
    /// behind it, m.
    pub offset: f64,
    /// Scan once every this many control steps.
    pub scan_every: u32,
}

impl Default for LidarSpec {
    fn default() -> Self {
        Self {
            beams: 684,
            fov_deg: 240.0,
            max_range: 4.0,
            offset: 0.1,
            scan_every: 1,
        }
    }
}

/// Who hears whom.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsSpec {
    pub graph: Graph,
}

impl Default for CommsSpec {
    fn default() -> Self {
        Self { graph: Graph::All }
    }
}

/// How the wall clock's failures are flown (real time only: in lock-step
/// nothing is ever late). A silent peer is late, never lost: a process is
/// lost when it dies (docs/algorithms.md §8).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeSpec {
    /// A vehicle whose newest command answers a state older than this
    /// brakes to zero velocity and hovers until a fresh one comes, as a
    /// flight controller does on offboard loss (PX4's `COM_OF_LOSS_T`), s.
    pub command_timeout_s: f64,
    /// An agent takes a neighbour's beacon (or its own state) older than
    /// this for stale: it does not steer towards where that neighbour may
    /// be, s.
    pub stale_after_s: f64,
}

impl Default for RealtimeSpec {
    fn default() -> Self {
        Self {
            command_timeout_s: 0.5,
            stale_after_s: 0.5,
        }
    }
}

impl RealtimeSpec {
    /// `stale_after_s` in control steps of `dt` (at least 1): a beacon more
    /// steps old than this is older than `stale_after_s`.
    pub fn stale_after_steps(&self, dt: f64) -> u64 {
        whole_steps(self.stale_after_s, dt)
    }

    /// `command_timeout_s` in control steps of `dt` (at least 1): a command
    /// more steps old than this is older than `command_timeout_s`, and is
    /// not flown.
    pub fn command_timeout_steps(&self, dt: f64) -> u64 {
        whole_steps(self.command_timeout_s, dt)
    }
}

/// The most whole steps of `dt` within `s` seconds (at least 1). Ages are
/// whole steps, so "older than `s`" is "more steps than this": rounding up
/// would let an age of 0.6 s pass a bound of 0.5 s at `dt` = 0.2 s. The
/// tolerance keeps 0.3 s at `dt` = 0.1 s three steps, not two.
fn whole_steps(s: f64, dt: f64) -> u64 {
    ((s / dt + 1e-9).floor() as u64).max(1)
}

/// The communication graph.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Graph {
    /// Everyone hears everyone.
    All,
    /// Each vehicle hears the k nearest at the start (and is heard by them).
    KNearest(usize),
    /// Explicit undirected links between vehicle ids.
    Links(Vec<[u32; 2]>),
}

/// LOS gains and rules (eq. 3.3-3.16, docs/algorithms.md §2-§3). Lengths in m.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LosSpec {
    pub k0: f64,
    pub k_l: f64,
    /// Length unit of eq. 3.13 (the listing's centimetre).
    pub l_u: f64,
    pub k_p: f64,
    pub k_s: f64,
    pub speed_law: SpeedLaw,
    /// Horizontal distance below which the lower priority yields (eq. 3.15).
    pub avoid_radius: f64,
    pub avoidance: bool,
    /// The leader has reached a goal within this distance.
    pub goal_tolerance: f64,
    /// Formation flown in the open.
    pub formation: String,
    /// Formation flown through a chokepoint; none: no formation change.
    pub chokepoint_formation: Option<String>,
    /// A LiDAR return this close to a known vehicle is that vehicle.
    pub ignore_radius: f64,
    /// Deceleration the agent counts on when it must stop relative to a
    /// vehicle it yields to, m/s² (beyond the thesis: `model::los::avoidance`
    /// makes eq. 3.15-3.16 braking-aware with it). Unset: infinite
    /// (the thesis's instant point) for `dynamics = "kinematic"`,
    /// [`QUADROTOR_BRAKE_ACCEL`] for `"quadrotor"`. `inf` keeps the thesis
    /// laws on any dynamics.
    pub brake_accel: Option<f64>,
    /// Time from a state sample until the vehicle starts braking on the
    /// command computed from it, s: one control period plus the autopilot's
    /// response. Unset: 0 (kinematic) or [`QUADROTOR_RESPONSE_TIME`].
    pub response_time: Option<f64>,
}

/// Default `[los] brake_accel` on `dynamics = "quadrotor"`, m/s². Chosen for
/// the default (Hummingbird) vehicle: its autopilot's 35° tilt limit gives
/// at most g·tan 35° ≈ 6.9 m/s² horizontally, its velocity loop reaches
/// that only after a while; 3 m/s² leaves margin for both.
pub const QUADROTOR_BRAKE_ACCEL: f64 = 3.0;
/// Default `[los] response_time` on `dynamics = "quadrotor"`, s: one 0.05 s
/// control period plus the default velocity loop's time constant
/// (1 / 3.5 s⁻¹ ≈ 0.29 s), rounded up.
pub const QUADROTOR_RESPONSE_TIME: f64 = 0.35;

impl LosSpec {
    /// What the agent assumes about stopping on `dynamics`: `(brake_accel,
    /// response_time)`, or `None` for the thesis's instant vehicle (infinite
    /// deceleration, no lag), under which the avoidance laws are exactly
    /// eq. 3.15-3.16.
    pub fn braking(&self, dynamics: DynamicsKind) -> Option<(f64, f64)> {
        let (accel, lag) = match dynamics {
            DynamicsKind::Kinematic => (f64::INFINITY, 0.0),
            DynamicsKind::Quadrotor => (QUADROTOR_BRAKE_ACCEL, QUADROTOR_RESPONSE_TIME),
        };
        let accel = self.brake_accel.unwrap_or(accel);
        let lag = self.response_time.unwrap_or(lag);
        (accel.is_finite() || lag > 0.0).then_some((accel, lag))
    }
}

impl Default for LosSpec {
    fn default() -> Self {
        Self {
            k0: 0.05,
            k_l: 2.0,
            l_u: 0.01,
            k_p: 1.0,
            k_s: 0.01,
            speed_law: SpeedLaw::Signed,
            avoid_radius: 0.8,
            avoidance: true,
            goal_tolerance: 0.30,
            formation: "spread".into(),
            chokepoint_formation: None,
            ignore_radius: 1.0,
            brake_accel: None,
            response_time: None,
        }
    }
}

/// A named formation: one slot per follower attribute.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    pub name: String,
    pub slots: Vec<SlotSpec>,
}

/// Where the follower with `attribute` flies, seen from the leader (eq. 3.4).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotSpec {
    pub attribute: u32,
    /// D, m.
    pub distance: f64,
    /// ψ, degrees about the leader's local z.
    pub yaw_deg: f64,
    /// φ, degrees about the leader's local x.
    #[serde(default)]
    pub pitch_deg: f64,
}

/// One vehicle; its id is its index in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    pub position: [f64; 3],
    #[serde(default)]
    pub role: VehicleRole,
    /// Whether it carries the LiDAR (default: LOS all, containment leaders).
    pub lidar: Option<bool>,
    /// LOS: the attribute this vehicle flies with, fixed before take-off
    /// (1 = leader). Given for every vehicle or for none; without it the
    /// agents rank themselves by distance to the goal (listing A.2), which
    /// needs every agent to hear every other (`comms.graph = "all"`).
    pub attribute: Option<u32>,
    /// This vehicle's own rigid-body parameters (`dynamics = "quadrotor"`),
    /// merged key by key over the scenario's `[quadrotor]`, sub-tables such
    /// as `controller` too: `quadrotor = { mass = 0.6, controller = {
    /// max_tilt_deg = 30.0 } }`. Errors name `vehicles[i].quadrotor.<field>`.
    #[serde(default)]
    pub quadrotor: Option<toml::Table>,
    /// The host its agent flies on (`orchestrator join --host <name>`);
    /// none: the main host, which runs `up`.
    pub host: Option<String>,
    /// The method this vehicle flies, if not the scenario's: `"python"` in
    /// an LOS swarm, or `"los"` in a Python one (a mixed swarm).
    pub method: Option<MethodKind>,
}

/// A box obstacle: its centre, size and yaw.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Corner with the smallest coordinates, m (before yaw).
    pub min: [f64; 3],
    /// Corner with the largest coordinates, m (before yaw).
    pub max: [f64; 3],
    /// Rotation about the box's vertical axis through its centre, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

impl ObstacleSpec {
    pub fn center(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.min[i] + self.max[i]))
    }
    pub fn half_extents(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.max[i] - self.min[i]))
    }
}

/// What is wrong with a scenario file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}:{line}: `{field}`: {message}")]
    Invalid {
        file: String,
        line: usize,
        field: String,
        message: String,
    },
}

/// A validation finding before the file name and line are attached.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub field: String,
    /// Byte offset in the file of the element concerned, if known.
    pub at: Option<usize>,
    pub message: String,
}

impl Scenario {
    /// The rigid-body parameter table of vehicle `i`: the scenario's
    /// `[quadrotor]` with the vehicle's own `quadrotor` merged over it (a key
    /// the vehicle gives wins; sub-tables merge key by key). `None`: neither
    /// gives any, the defaults apply.
    pub fn quadrotor_table(&self, i: usize) -> Option<toml::Table> {
        let common = self.quadrotor.as_ref().map(|t| t.get_ref().clone());
        let own = self.vehicles.get(i)?.get_ref().quadrotor.clone();
        match (common, own) {
            (None, None) => None,
            (Some(t), None) | (None, Some(t)) => Some(t),
            (Some(mut base), Some(over)) => {
                merge(&mut base, over);
                Some(base)
            }
        }
    }

    /// The faults the agent's own radio injects into its beacons.
    pub fn channel_faults(&self, agent: u32) -> Vec<crate::fault::FaultSpec> {
        self.faults
            .iter()
            .map(|f| *f.get_ref())
            .filter(|f| f.agent == agent && !f.is_process_fault())
            .collect()
    }

    /// The fixed attribute of every vehicle by id, if the file gives them.
    pub fn fixed_attributes(&self) -> Option<Vec<u32>> {
        self.vehicles
            .iter()
            .map(|v| v.get_ref().attribute)
            .collect()
    }

    /// The method vehicle `id` flies: its own `method`, else the scenario's.
    pub fn method_of(&self, id: u32) -> MethodKind {
        self.vehicles
            .get(id as usize)
            .and_then(|v| v.get_ref().method)
            .unwrap_or(self.method)
    }

    /// Whether vehicle `id` flies the `[python]` class: its agent starts
    /// it in a process of its own (the process shells ask this, never the
    /// kind).
    pub fn flies_python(&self, id: u32) -> bool {
        self.method_of(id) == MethodKind::Python
    }

    /// Whether any vehicle flies `kind`.
    pub fn flies(&self, kind: MethodKind) -> bool {
        (0..self.vehicles.len() as u32).any(|i| self.method_of(i) == kind)
    }

    /// Index of the formation named `name`.
    pub fn formation_index(&self, name: &str) -> Option<usize> {
        self.formations
            .iter()
            .position(|f| f.get_ref().name == name)
    }

    /// The goals, in order.
    pub fn goal_list(&self) -> &[[f64; 3]] {
        self.goals.get_ref()
    }

    /// Who leads in this swarm: the one rule the recorder, the views and
    /// the plots share.
    pub fn leadership(&self) -> Leadership {
        Leadership {
            by_attribute: self.method.traits().leads_by_attribute,
            leaders: self
                .vehicles
                .iter()
                .map(|v| v.get_ref().role != VehicleRole::Follower)
                .collect(),
        }
    }

    /// Whether vehicle `id` carries the LiDAR.
    pub fn has_lidar(&self, id: u32) -> bool {
        let v = self.vehicles[id as usize].get_ref();
        v.lidar.unwrap_or(match self.method.traits().lidar {
            LidarDefault::Everyone => true,
            LidarDefault::Leaders => v.role == VehicleRole::Leader,
        })
    }

    /// The vehicles `id` hears, by the communication graph. Computes the
    /// whole graph: a process that needs several rows builds a
    /// [`NeighbourGraph`] once.
    pub fn neighbours(&self, id: u32) -> Vec<u32> {
        NeighbourGraph::of(self).neighbours(id).to_vec()
    }
}

/// Merges `over` into `base`: its keys win, tables in both merge recursively.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod fuzz_tests;
#[cfg(test)]
mod tests;
