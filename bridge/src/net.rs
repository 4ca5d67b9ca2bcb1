//! The Zenoh side: one peer session per bridge, with explicit endpoints and
//! no scouting (multicast scouting fails in namespaces and containers), and
//! the keys the bridges use:
//!
//! | key | what |
//! |---|---|
//! | `swarmpass/join` | queryable of the main host's bridge: the handshake |
//! | `sp/<run>/d/<dst>/<src>` | frames from host `src` to host `dst`, one FIFO stream |
//! | `sp/<run>/alive/<host>` | liveliness token of each host's bridge |

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use shared::wire::{self, Frame};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Config, Session, Wait};

pub const JOIN_KEY: &str = "swarmpass/join";

/// Zenoh's settings for one bridge: `listen` (the main host) or `connect`
/// (a joining one) on `endpoint`, a lease of `lease_ms`.
pub fn config(listen: Option<&str>, connect: Option<&str>, lease_ms: u64) -> Result<Config> {
    let list = |e: Option<&str>| match e {
        Some(e) => format!("[\"{e}\"]"),
        None => "[]".to_string(),
    };
    let mut c = Config::default();
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| anyhow!("zenoh setting {key} = {value}: {e}"))
    };
    set(&mut c, "mode", r#""peer""#)?;
    set(&mut c, "listen/endpoints", &list(listen))?;
    set(&mut c, "connect/endpoints", &list(connect))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    // The silent side's lease counts: every host sets the scenario's.
    set(&mut c, "transport/link/tx/lease", &lease_ms.to_string())?;
    set(&mut c, "transport/link/tx/keep_alive", "4")?;
    if connect.is_some() {
        // Fail instead of waiting forever for a main host that is not there.
        set(&mut c, "connect/timeout_ms", "10000")?;
        set(&mut c, "connect/exit_on_failure", "true")?;
    }
    Ok(c)
}

pub fn open(cfg: Config, what: &str) -> Result<Session> {
    zenoh::open(cfg)
        .wait()
        .map_err(|e| anyhow!("zenoh session ({what}): {e}"))
}

pub fn data_key(run: &str, dst: &str, src: &str) -> String {
    format!("sp/{run}/d/{dst}/{src}")
}

pub fn alive_key(run: &str, host: &str) -> String {
    format!("sp/{run}/alive/{host}")
}

/// The stream of frames from this host to one other: one publisher (so
/// one FIFO), numbered frames. Shared by the bridge's threads.
pub struct Stream {
    to: String,
    publisher: zenoh::pubsub::Publisher<'static>,
    seq: u64,
    matched: bool,
}

pub type SharedStream = Arc<Mutex<Stream>>;

impl Stream {
    pub fn declare(session: &Session, run: &str, me: &str, to: &str) -> Result<SharedStream> {
        let publisher = session
            .declare_publisher(data_key(run, to, me))
            // Lock-step must lose nothing: a slow peer slows the sender.
            .congestion_control(CongestionControl::Block)
            .priority(Priority::DataHigh)
            .express(true)
            .wait()
            .map_err(|e| anyhow!("zenoh publisher to host {to}: {e}"))?;
        Ok(Arc::new(Mutex::new(Self {
            to: to.to_string(),
            publisher,
            seq: 0,
            matched: false,
        })))
    }

    /// Waits until the peer's subscriber is known here: a frame put before
    /// would be lost.
    pub fn await_peer(&mut self, timeout: Duration) -> Result<()> {
        let until = Instant::now() + timeout;
        while !self.matched {
            self.matched = self
                .publisher
                .matching_status()
                .wait()
                .map(|m| m.matching())
                .unwrap_or(false);
            if !self.matched {
                if Instant::now() > until {
                    bail!("host {} does not listen after {timeout:?}", self.to);
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        Ok(())
    }

    /// Sends `frame` as the next of the stream.
    pub fn send(&mut self, frame: &Frame) -> Result<()> {
        self.await_peer(Duration::from_secs(10))?;
        let bytes = wire::encode(self.seq, frame);
        self.seq += 1;
        self.publisher
            .put(bytes)
            .wait()
            .map_err(|e| anyhow!("sending to host {}: {e}", self.to))
            .context("zenoh put")
    }
}

/// Streams to every peer, by host name.
#[derive(Clone, Default)]
pub struct Streams(pub Vec<(String, SharedStream)>);

impl Streams {
    pub fn to(&self, host: &str) -> Option<&SharedStream> {
        self.0.iter().find(|(h, _)| h == host).map(|(_, s)| s)
    }

    /// Sends `frame` to `host`; a peer gone is logged, not fatal: its loss
    /// is noticed by its liveliness token.
    pub fn send(&self, host: &str, frame: &Frame) {
        let Some(stream) = self.to(host) else {
            return;
        };
        let result = stream
            .lock()
            .map_err(|_| anyhow!("poisoned"))
            .and_then(|mut s| s.send(frame));
        if let Err(e) = result {
            tracing::warn!(host, "frame {:?} not sent: {e:#}", frame.kind());
        }
    }
}
