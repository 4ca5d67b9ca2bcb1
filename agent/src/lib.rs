//! One quadrotor's companion computer. It decides only from its own sensor
//! topics and its neighbours' beacons.
//!
//! Control laws (pure, unit-tested):
//! * [`los`]: the LOS guidance law, eq. 3.3-3.14;
//! * [`avoidance`]: priority avoidance, eq. 3.15-3.16;
//! * [`attribute`]: attribute numbers and their re-assignment;
//! * [`formation`]: named formations and their slots;
//! * [`chokepoint`]: LiDAR returns that nothing known explains;
//! * [`ghosts`]: the bodies of neighbours just lost, which may still be there.
//!
//! Methods and glue:
//! * [`method`]: what a swarm method answers each step;
//! * [`leader_follower`]: the LOS method's decisions;
//! * [`relay`]: the leader's state passed on hop by hop.
//!
//! The step protocol and what it stands on:
//! * [`protocol`]: the [`protocol::Pilot`] flying a method step by step, in
//!   lock-step or real time;
//! * [`link`]: the one messaging seam, trait [`link::Link`] whose waits
//!   return a [`link::Event`]; [`link::iox`] over iceoryx2, [`link::fake`]
//!   in memory for tests;
//! * [`clock`]: the time the protocol reads, passed in (wall or fake);
//! * [`radio`]: the latest beacon of each neighbour and who is lost
//!   ([`radio::neighbours`]), the scheduled channel faults
//!   ([`radio::channel`]);
//! * [`profile`]: latency histograms.

pub mod attribute;
pub mod avoidance;
pub mod chokepoint;
pub mod clock;
/// Formation-containment control laws, pure (thesis ch. 5-6).
pub mod containment;
/// The containment method's decisions for one agent.
pub mod containment_method;
pub mod formation;
pub mod ghosts;
pub mod leader_follower;
pub mod link;
pub mod los;
pub mod method;
/// Latency histograms of the agent's hops (`up --profile`).
pub mod profile;
pub mod protocol;
pub mod radio;
pub mod relay;
