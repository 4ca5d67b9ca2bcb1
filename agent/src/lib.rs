//! One quadrotor's companion computer. It decides only from its own sensor
//! topics and its neighbours' beacons.
//!
//! One folder per swarm method, each holding its laws (pure, unit-tested)
//! and its per-step decisions:
//! * [`los`]: LOS leader-follower (thesis ch. 3-4), decided by
//!   [`los::LeaderFollower`];
//! * [`containment`]: formation-containment with scaling (thesis ch. 5-6),
//!   decided by [`containment::method::Containment`];
//! * [`python`]: a method written in Python, flown in a Python child of
//!   the agent ([`python::PythonMethod`]).
//!
//! Shared by both:
//! * [`method`]: what a swarm method answers each step;
//! * [`perception`]: chokepoint evidence and the ghosts of lost neighbours.
//!
//! The step protocol and what it stands on:
//! * [`protocol`]: the [`protocol::Pilot`] flying a method step by step, in
//!   lock-step or real time;
//! * [`link`]: the one messaging seam, trait [`link::Link`] whose waits
//!   return a [`link::Event`]; [`link::iox`] over iceoryx2, [`link::fake`]
//!   in memory for tests;
//! * [`clock`]: the time the protocol reads, passed in (wall or fake);
//! * [`failsafe`]: real time's guard against stale beacons and states;
//! * [`radio`]: the latest beacon of each neighbour and who is lost
//!   ([`radio::neighbours`]), the scheduled channel faults
//!   ([`radio::channel`]);
//! * [`profile`]: latency histograms.

pub mod clock;
pub mod containment;
pub mod failsafe;
pub mod link;
pub mod los;
pub mod method;
pub mod perception;
/// Latency histograms of the agent's hops (`up --profile`); its CPU.
pub mod profile;
pub mod protocol;
pub mod python;
pub mod radio;
