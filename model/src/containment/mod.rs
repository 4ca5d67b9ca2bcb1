//! Formation-containment with scaling (thesis ch. 5-6, listing B;
//! docs/algorithms.md): the laws, and [`method`], the method's per-step
//! decisions for one agent. The laws are pure: no I/O, no clocks; every
//! agent calls them with what its neighbours broadcast and gets the same
//! answers as every other agent.
//!
//! * [`method`]: the containment method as one agent runs it
//!   ([`method::Containment`]), its observe and decide halves.
//! * [`attribute`]: attribute numbers and their posts (F 1..M, L M+1..M+L, V).
//! * `topology`: the validated interaction graph (fig. 5.3).
//! * [`polygon`]: leader polygon, heading, scaling vector, δ_ij (B.4).
//! * [`law`]: leader and follower commands (eq. 5.1-5.10).
//! * [`formation`]: the formation-complete test (B.3), on [`ConvexHull`](crate::hull::ConvexHull).
//! * [`virtual_leader`]: V's motion towards the goal.
//! * [`scaling`]: chokepoint detection (B.5), the shrink state machine, gap
//!   measurement, the B.7 gain table.
//! * [`reassign`]: attribute change at a goal, any direction (B.6, B.8).
//! * [`loss`]: shrinking the formation to the survivors of a loss;
//!   `anchor`: where the surviving followers come to rest; `crossing`:
//!   leaders on their way to a new vertex, taken at their places.
//! * [`separation`]: keeping bodies apart while they move between places.
//! * [`setup`]: everything an agent builds from the scenario's `[containment]`.
//! * `tolerance`: the formation test and the known-vehicle radius widened
//!   by the vehicle's own tracking spread (wind, lag, noise).
//! * [`spec`]: the scenario's `[containment]` table and its checks, with
//!   [`derive`](mod@derive) (the interaction graph derived from the polygon) and
//!   `edge_list`: the same types as the laws, so that a scenario is
//!   checked with the laws' own rules before any process starts.

pub(crate) mod anchor;
pub mod attribute;
pub(crate) mod crossing;
pub mod derive;
pub(crate) mod edge_list;
pub mod formation;
pub mod law;
pub mod loss;
pub mod method;
pub mod polygon;
pub mod reassign;
pub mod scaling;
pub mod separation;
pub mod setup;
pub mod spec;
pub(crate) mod tolerance;
pub(crate) mod topology;
pub mod virtual_leader;
