//! The pure model of a swarmpass flight: no I/O, no clocks, no processes.
//! What a scenario says and whether it can be flown, and what each vehicle
//! decides from what it knows.
//!
//! * [`scenario`]: the scenario file's schema and its checks; [`fault`]:
//!   its scheduled faults;
//! * [`method`]: what a swarm method answers each step ([`method::Method`]),
//!   and [`registry`]: the method the scenario names, built for one vehicle;
//! * [`los`]: LOS leader-follower (thesis ch. 3-4);
//! * [`containment`]: formation-containment with scaling (thesis ch. 5-6),
//!   its `[containment]` table checked with the laws' own types;
//! * shared by both methods: [`neighbours`] (the latest beacon of each
//!   neighbour, and who is lost), [`perception`] (chokepoint evidence, the
//!   ghosts of lost neighbours), [`failsafe`] (real time's guard against
//!   stale beacons and states), [`hull`] (the convex hull of the
//!   formation-complete test).

pub mod containment;
pub mod failsafe;
pub mod fault;
pub mod hull;
pub mod los;
pub mod method;
pub mod neighbours;
pub mod perception;
pub mod registry;
pub mod scenario;
