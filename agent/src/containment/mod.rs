//! Formation-containment with scaling (thesis ch. 5-6, listing B;
//! docs/algorithms.md): the laws, and [`method`], the method's per-step
//! decisions for one agent. The laws are pure: no I/O, no clocks; every
//! agent calls them with what its neighbours broadcast and gets the same
//! answers as every other agent.
//!
//! * [`method`]: the containment method as one agent runs it
//!   ([`method::Containment`]), its observe and decide halves.
//! * [`attribute`]: attribute numbers and their posts (F 1..M, L M+1..M+L, V).
//! * [`topology`]: the validated interaction graph (fig. 5.3).
//! * [`polygon`]: leader polygon, heading, scaling vector, δ_ij (B.4).
//! * [`law`]: leader and follower commands (eq. 5.1-5.10).
//! * [`formation`]: the formation-complete test (B.3), on [`ConvexHull`].
//! * [`virtual_leader`]: V's motion towards the goal.
//! * [`scaling`]: chokepoint detection (B.5), the shrink state machine, gap
//!   measurement, the B.7 gain table.
//! * [`reassign`]: attribute change at a goal, any direction (B.6, B.8).
//! * [`loss`]: shrinking the formation to the survivors of a loss;
//!   [`anchor`]: where the surviving followers come to rest; [`crossing`]:
//!   leaders on their way to a new vertex, taken at their places.
//! * [`separation`]: keeping bodies apart while they move between places.
//! * [`setup`]: everything an agent builds from the scenario's `[containment]`.
//! * [`tolerance`]: the formation test and the known-vehicle radius widened
//!   by the vehicle's own tracking spread (wind, lag, noise).
//!
//! The attribute numbering, the topology and the polygon's shape are
//! [`shared::containment_spec`]'s, so that a scenario is checked with the
//! same rules before any process starts; they are re-exported here.

pub use shared::containment_spec::{attribute, topology};

pub mod anchor;
pub mod crossing;
pub mod formation;
pub mod law;
pub mod loss;
pub mod method;
pub mod polygon;
pub mod reassign;
pub mod scaling;
pub mod separation;
pub mod setup;
pub mod tolerance;
pub mod virtual_leader;

pub use attribute::{Attribute, LeaderIndex, Post, Roster};
pub use formation::{
    CONSTRAINT_TOLERANCE_M, Formation, FormationStatus, formation_complete, formation_status,
};
pub use law::{Gains, Kinematics, KinematicsTable, THESIS_DT_S, follower_command, leader_command};
pub use loss::{
    DEFAULT_SPACING_M, LossError, Reattach, Survivors, shrink_to_survivors,
    shrink_to_survivors_with,
};
pub use polygon::{Constraints, Heading, Polygon, ScaleVector, Slot};
pub use reassign::{Permutation, Reassignment, reassign_at_goal, reassign_at_goal_apart};
pub use scaling::{
    Clearance, Corridor, PATH_HALF_WIDTH_M, Scaling, ScalingDecision, ScanSummary, SpacingGain,
    measure_corridor, path_blocked, spacing_vector,
};
pub use setup::{ContainmentSetup, SetupError};
pub use shared::containment_spec::ContainmentSpec;
pub use shared::hull::ConvexHull;
pub use tolerance::{PositionEstimate, TrackingSpread};
pub use topology::{Edge, Topology, TopologyError};
pub use virtual_leader::{GOAL_TOLERANCE_M, VirtualMotion, goal_reached};
