//! One quadrotor's companion computer. It decides only from its own sensor
//! topics and its neighbours' beacons.
//!
//! One folder per swarm method, each holding its laws (pure, unit-tested)
//! and its per-step decisions:
//! * [`los`]: LOS leader-follower (thesis ch. 3-4), decided by
//!   [`los::LeaderFollower`];
//! * [`containment`]: formation-containment with scaling (thesis ch. 5-6),
//!   decided by [`containment::method::Containment`].
//!
//! Shared by both:
//! * [`method`]: what a swarm method answers each step;
//! * [`perception`]: chokepoint evidence and the ghosts of lost neighbours;
//! * [`neighbours`]: the latest beacon of each neighbour, and who is lost;
//! * [`pilot`]: the step protocol (lock-step or real time);
//! * [`link`]: the one messaging seam; [`iox`]: it over iceoryx2.

/// The radio's scheduled channel faults.
pub mod channel;
pub mod containment;
pub mod iox;
pub mod link;
pub mod los;
pub mod method;
pub mod neighbours;
pub mod perception;
pub mod pilot;
/// Latency histograms of the agent's hops (`up --profile`).
pub mod profile;
