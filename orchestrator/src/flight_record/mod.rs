//! The flight as Foxglove shows it: `flight.mcap` (`up --record`) and the
//! live view (`up --live`), both sinks of one Foxglove context, so they carry
//! the same channels (`channels`) and the same messages.
//!
//! Messages are Foxglove's own types (protobuf, `foxglove::messages`) plus
//! swarmpass's beacons and commands as JSON ([`json`]); timestamps are sim
//! time (step · dt, from 0).
//!
//! The view is the cargo feature `view` (Foxglove's SDK, its WebSocket
//! server and MCAP's zstd are most of a clean build): `cargo build --release`
//! leaves it out, `cargo build --release --workspace` builds it. Without it
//! the options still parse, and asking for a recording or the live view
//! says how to build it.

mod options;
pub use options::{DEFAULT_ADDR, LiveArgs, LiveOptions};

/// File name inside the run directory.
pub const FILE: &str = "flight.mcap";

/// How to build an orchestrator with the view.
pub const BUILD_VIEW: &str =
    "cargo build --release --workspace (or -p swarmpass-orchestrator --features view)";

#[cfg(feature = "view")]
pub(crate) mod channels;
#[cfg(feature = "view")]
pub mod json;
#[cfg(feature = "view")]
pub(crate) mod live;
#[cfg(feature = "view")]
mod record;
#[cfg(feature = "view")]
pub mod scene;
#[cfg(feature = "view")]
mod watched;
#[cfg(feature = "view")]
pub use record::{FlightRecord, McapTarget};

// Built either way, so every build type-checks and tests it; used (and
// re-exported, so `pub` as the real one) only without the view.
#[cfg_attr(feature = "view", allow(dead_code, unreachable_pub))]
mod absent;
#[cfg(not(feature = "view"))]
pub use absent::FlightRecord;
