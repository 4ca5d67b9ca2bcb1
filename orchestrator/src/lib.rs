//! The orchestrator's library: everything `orchestrator` does, and the
//! readers of a run directory (`trace`, `summary`, `plot`, `figure`) that
//! the end-to-end tests in `tests/` reuse. `main.rs` only parses the
//! command line and dispatches here. It computes no control input; see
//! ARCHITECTURE.md.

// Timing processes is this crate's job; it decides nothing (clippy.toml).
#![allow(clippy::disallowed_methods)]

pub mod bench;
pub(crate) mod capacity;
pub mod cleanup;
pub(crate) mod death_watch;
pub mod figure;
pub mod flight_record;
pub mod generate;
pub mod ground;
pub(crate) mod hosts;
pub(crate) mod inject;
pub mod join;
pub(crate) mod launch;
pub mod plot;
pub(crate) mod precedence;
pub(crate) mod preflight;
pub mod profile;
pub mod python;
pub(crate) mod real_time;
pub(crate) mod reason;
pub mod rebuild;
pub mod recorder;
pub mod registry;
pub mod replay;
pub mod soak;
pub(crate) mod summary;
pub mod trace;
pub mod up;
pub(crate) mod wakeups;
