//! `bridge`: one per host of a swarm flown across machines (ARCHITECTURE.md,
//! "Hosts"). The orchestrator starts it: `up --listen` on the main host
//! (`bridge serve`, [`serve`]), `orchestrator join` on every other
//! (`bridge join`, [`join`]). Inside a host everything stays on iceoryx2;
//! between hosts the bridges send frames in the wire format of
//! `shared::wire` over a [`HostTransport`] (Zenoh between machines).
//!
//! Read in this order: [`Relay`] (the two sides at work), [`transport`]
//! (the seam and its mechanisms), then the private modules it uses:
//! `placement` (who flies where), `inbound` (stand-ins publishing what
//! arrives), `outbound` (taps on what crosses, owned step-board seats),
//! `streams` and `radio` (numbering and the bad radio, above any
//! transport), `handshake` and `ping` (Zenoh only).

// Timing processes is this crate's job; it decides nothing (clippy.toml).
#![allow(clippy::disallowed_methods)]

mod error;
mod handshake;
mod host;
mod inbound;
mod outbound;
mod ping;
mod placement;
mod radio;
mod relay;
mod streams;
pub mod transport;

pub use error::BridgeError;
pub use host::{JoiningHostArgs, MainHostArgs, join, serve};
pub use placement::VehiclePlacement;
pub use relay::{LocalIpc, Relay, Side};
pub use transport::{HostTransport, TransportError};
