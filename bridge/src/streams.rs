//! This host's streams to the others, above the transport: each numbers
//! its frames (the receiver refuses a gap) and passes them through the
//! scenario's bad radio, if any, whatever the transport.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use model::scenario::RadioSpec;
use shared::wire::{self, Packet};

use crate::error::BridgeError;
use crate::radio::Radio;
use crate::transport::{HostTransport, Outlet};

/// How long a frame waits for its peer to listen.
const PEER_PATIENCE: Duration = Duration::from_secs(10);

/// The stream of frames from this host to one other: numbered frames, one
/// FIFO. Shared by the bridge's threads.
struct Stream {
    to: String,
    outlet: Arc<dyn Outlet>,
    seq: u64,
    matched: bool,
    radio: Option<Radio>,
}

impl Stream {
    /// Waits until the peer listens: a frame sent before would be lost.
    fn await_peer(&mut self, timeout: Duration) -> Result<(), BridgeError> {
        let until = Instant::now() + timeout;
        while !self.matched {
            self.matched = self.outlet.peer_listens();
            if !self.matched {
                if Instant::now() > until {
                    return Err(BridgeError::NotListening {
                        host: self.to.clone(),
                        after: timeout,
                    });
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        Ok(())
    }

    /// Sends `frame` as the next of the stream (unless the radio loses it).
    fn send(&mut self, frame: &Packet) -> Result<(), BridgeError> {
        self.await_peer(PEER_PATIENCE)?;
        if self.radio.as_mut().is_some_and(|r| r.loses(frame)) {
            return Ok(());
        }
        let bytes = wire::encode(self.seq, frame)?;
        self.seq += 1;
        if let Some(r) = &mut self.radio {
            return r.send(bytes);
        }
        Ok(self.outlet.send(bytes)?)
    }
}

/// Streams to every peer, by host name.
#[derive(Clone, Default)]
pub(crate) struct Streams(Vec<(String, Arc<Mutex<Stream>>)>);

impl Streams {
    /// A stream from host `me` to each of `peers` over `transport`, each
    /// through `radio` if the link is made bad.
    pub(crate) fn declare(
        transport: &dyn HostTransport,
        me: &str,
        peers: &[String],
        radio: Option<RadioSpec>,
    ) -> Result<Self, BridgeError> {
        let mut streams = Vec::new();
        for to in peers {
            let outlet: Arc<dyn Outlet> = Arc::from(transport.outlet(to)?);
            let stream = Stream {
                to: to.clone(),
                radio: radio.map(|r| Radio::new(r, me, to, outlet.clone())),
                outlet,
                seq: 0,
                matched: false,
            };
            streams.push((to.clone(), Arc::new(Mutex::new(stream))));
        }
        Ok(Self(streams))
    }

    fn with<T>(
        &self,
        host: &str,
        f: impl FnOnce(&mut Stream) -> Result<T, BridgeError>,
    ) -> Result<T, BridgeError> {
        let (_, stream) = self
            .0
            .iter()
            .find(|(h, _)| h == host)
            .ok_or_else(|| BridgeError::NoStream(host.to_string()))?;
        let mut stream = stream.lock().map_err(|_| BridgeError::Gone("a stream"))?;
        f(&mut stream)
    }

    /// Waits up to `timeout` until `host` listens.
    pub(crate) fn await_peer(&self, host: &str, timeout: Duration) -> Result<(), BridgeError> {
        self.with(host, |s| s.await_peer(timeout))
    }

    /// Sends `frame` to `host`; a peer gone is logged, not fatal: its loss
    /// is noticed by its liveliness.
    pub(crate) fn send(&self, host: &str, frame: &Packet) {
        if !self.0.iter().any(|(h, _)| h == host) {
            return;
        }
        if let Err(e) = self.with(host, |s| s.send(frame)) {
            tracing::warn!(host, "frame {:?} not sent: {e}", frame.kind());
        }
    }

    /// Says what the radio lost on each stream (the bridge's log).
    pub(crate) fn report(&self) {
        for (host, s) in &self.0 {
            if let Ok(s) = s.lock()
                && let Some(radio) = &s.radio
            {
                let lost = radio.dropped();
                tracing::info!(host, "the radio lost {lost} beacon(s) on the way");
            }
        }
    }
}
