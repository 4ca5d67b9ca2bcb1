//! The swarm methods' unit tests that need a whole swarm: every agent's
//! method in one process over the world's physics and LiDAR, in lock-step
//! ([`swarm::Swarm`]). No processes, no iceoryx2: these run in seconds.

// Timing processes is this crate's job; it decides nothing (clippy.toml).
#![allow(clippy::disallowed_methods)]

mod swarm;

#[path = "methods/containment.rs"]
mod containment;

#[path = "methods/containment_thesis.rs"]
mod containment_thesis;

#[path = "methods/los.rs"]
mod los;

#[path = "methods/own_method.rs"]
mod own_method;

#[path = "methods/containment_generated.rs"]
mod containment_generated;

#[path = "methods/soak_gaps.rs"]
mod soak_gaps;
