//! How one host's bridge reaches the others: the [`HostTransport`] seam,
//! one file per mechanism ([`zenoh`] between machines, [`memory`] inside
//! one process for tests).
//!
//! What every mechanism keeps:
//! * An [`Outlet`] carries this host's frames to one other host, in the
//!   order sent, losing none. A slow peer slows the sender, since lock-step
//!   loses nothing.
//! * A frame sent before the peer listens ([`Outlet::peer_listens`]) may
//!   be lost. The relay waits until it listens.
//! * Every frame for this host arrives through one [`Inlet`], with the name
//!   of the host that sent it.
//! * A host whose bridge is gone lapses: [`Inlet::lapsed`] names it.
//!
//! Frames are opaque bytes here (`shared::wire` encodes them). Numbering
//! them and the radio's impairment sit above, in the relay's streams, so
//! every mechanism gets both.

pub mod memory;
pub mod zenoh;

use std::time::Duration;

use thiserror::Error;

/// The way this host's bridge talks to the other hosts' bridges.
pub trait HostTransport: Send + Sync {
    /// The stream of frames from this host to host `to`.
    fn outlet(&self, to: &str) -> Result<Box<dyn Outlet>, TransportError>;
    /// Starts taking the frames sent to this host, and hearing which hosts
    /// lapse. Called once, when the relay starts.
    fn inlet(&self) -> Result<Box<dyn Inlet>, TransportError>;
}

/// The stream of frames from this host to one other.
pub trait Outlet: Send + Sync {
    /// Whether the peer takes this stream's frames yet.
    fn peer_listens(&self) -> bool;
    /// Sends one frame after every frame sent before it.
    fn send(&self, frame: Vec<u8>) -> Result<(), TransportError>;
}

/// Everything sent to this host.
pub trait Inlet: Send {
    /// The next frame, waiting at most `timeout` for one.
    fn next(&mut self, timeout: Duration) -> Result<Option<Delivery>, TransportError>;
    /// The hosts that lapsed since the last call.
    fn lapsed(&mut self) -> Vec<String>;
}

/// One frame as it arrived.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Delivery {
    /// The host that sent it.
    pub from: String,
    pub bytes: Vec<u8>,
}

/// Why a transport failed.
#[derive(Debug, Error)]
pub enum TransportError {
    /// Zenoh refused (its errors are boxed, so only their words are kept).
    #[error("zenoh, {what}: {reason}")]
    Zenoh { what: String, reason: String },
    #[error("host {0} does not listen")]
    NotListening(String),
}

impl TransportError {
    pub(crate) fn zenoh(what: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Self::Zenoh {
            what: what.into(),
            reason: reason.to_string(),
        }
    }
}
