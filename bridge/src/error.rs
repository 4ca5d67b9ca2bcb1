//! Why a bridge stops.

use std::time::Duration;

use model::scenario::ScenarioError;
use runtime::ipc::IpcError;
use runtime::step_board::BoardError;
use shared::wire::WireError;
use thiserror::Error;

use crate::transport::TransportError;

/// Why a bridge stops (or a join fails).
#[derive(Debug, Error)]
pub enum BridgeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(transparent)]
    Board(#[from] BoardError),
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A frame this host cannot encode.
    #[error(transparent)]
    Encode(#[from] WireError),
    #[error("a frame from host {host}: {source}")]
    Frame {
        host: String,
        #[source]
        source: WireError,
    },
    /// A frame came out of sequence in lock-step, which nothing can replace.
    #[error(
        "host {host}: frame {got} came, {expected} was next: lock-step cannot go on without it"
    )]
    OutOfSequence {
        host: String,
        got: u64,
        expected: u64,
    },
    #[error("host {host} does not listen after {after:?}")]
    NotListening { host: String, after: Duration },
    #[error("no stream to host {0}")]
    NoStream(String),
    #[error("the main host refused: {0}")]
    Refused(String),
    #[error("the main host's answer is unreadable: {0}")]
    Unreadable(#[source] WireError),
    #[error("no main host answered within {0:?}")]
    NoAnswer(Duration),
    #[error("iceoryx2, {what}: {reason}")]
    Iceoryx { what: &'static str, reason: String },
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("--build-id {0:?} is not hexadecimal")]
    BuildId(String),
    #[error("host {0}: no pong within 2 s")]
    NoPong(String),
    #[error("the profile's histogram: {0}")]
    Histogram(String),
    /// A thread or lock of this bridge that failed (it panicked).
    #[error("{0} failed")]
    Gone(&'static str),
}

impl BridgeError {
    pub(crate) fn io(what: impl std::fmt::Display, source: std::io::Error) -> Self {
        Self::Io {
            what: what.to_string(),
            source,
        }
    }

    pub(crate) fn iceoryx(what: &'static str, e: impl std::fmt::Debug) -> Self {
        Self::Iceoryx {
            what,
            reason: format!("{e:?}"),
        }
    }
}
