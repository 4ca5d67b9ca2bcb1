//! Zenoh between machines: one peer session per bridge, with explicit
//! endpoints and no scouting (multicast scouting fails in namespaces and
//! containers). The keys the bridges use:
//!
//! | key | what |
//! |---|---|
//! | `swarmpass/join` | queryable of the main host's bridge: the handshake |
//! | `sp/<run>/d/<dst>/<src>` | frames from host `src` to host `dst`, one FIFO stream |
//! | `sp/<run>/alive/<host>` | liveliness token of each host's bridge |

use std::sync::mpsc;
use std::time::Duration;

use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Config, Session, Wait};

use super::{Delivery, HostTransport, Inlet, Outlet, TransportError};

/// The key of the join handshake's queryable.
pub const JOIN_KEY: &str = "swarmpass/join";

/// Frames queued for the relay before Zenoh blocks the senders.
const INLET_QUEUE: usize = 65536;

/// Zenoh's settings for one bridge: `listen` (the main host) on an
/// endpoint, or `connect` (a joining one) to an endpoint for at most a
/// while; a lease of `lease_ms`.
pub fn config(
    listen: Option<&str>,
    connect: Option<(&str, Duration)>,
    lease_ms: u64,
) -> Result<Config, TransportError> {
    let list = |e: Option<&str>| match e {
        Some(e) => format!("[\"{e}\"]"),
        None => "[]".to_string(),
    };
    let mut c = Config::default();
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| TransportError::zenoh(format!("setting {key} = {value}"), e))
    };
    set(&mut c, "mode", r#""peer""#)?;
    set(&mut c, "listen/endpoints", &list(listen))?;
    set(&mut c, "connect/endpoints", &list(connect.map(|(e, _)| e)))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    // The silent side's lease counts: every host sets the scenario's.
    set(&mut c, "transport/link/tx/lease", &lease_ms.to_string())?;
    set(&mut c, "transport/link/tx/keep_alive", "4")?;
    if let Some((_, patience)) = connect {
        // Fail instead of waiting forever for a main host that is not there,
        // but wait as long as asked: on a busy machine the main host may
        // take a while to listen, or be started after this one.
        set(
            &mut c,
            "connect/timeout_ms",
            &patience.as_millis().to_string(),
        )?;
        set(&mut c, "connect/exit_on_failure", "true")?;
    }
    Ok(c)
}

/// A Zenoh session with `cfg`; `what` says what for, in an error.
pub fn open(cfg: Config, what: &str) -> Result<Session, TransportError> {
    zenoh::open(cfg)
        .wait()
        .map_err(|e| TransportError::zenoh(format!("session ({what})"), e))
}

fn data_key(run: &str, dst: &str, src: &str) -> String {
    format!("sp/{run}/d/{dst}/{src}")
}

fn alive_key(run: &str, host: &str) -> String {
    format!("sp/{run}/alive/{host}")
}

/// One host of run `run` on a Zenoh session, alive while this lives.
pub struct ZenohTransport {
    session: Session,
    run: String,
    me: String,
    _alive: LivelinessToken,
}

impl ZenohTransport {
    /// Host `me` of run `run` on `session`; declares its liveliness token,
    /// which lapses on the other hosts when this host or its bridge dies.
    pub fn open(session: &Session, run: &str, me: &str) -> Result<Self, TransportError> {
        let alive = session
            .liveliness()
            .declare_token(alive_key(run, me))
            .wait()
            .map_err(|e| TransportError::zenoh("liveliness token", e))?;
        Ok(Self {
            session: session.clone(),
            run: run.to_string(),
            me: me.to_string(),
            _alive: alive,
        })
    }
}

impl HostTransport for ZenohTransport {
    fn outlet(&self, to: &str) -> Result<Box<dyn Outlet>, TransportError> {
        let publisher = self
            .session
            .declare_publisher(data_key(&self.run, to, &self.me))
            // Lock-step must lose nothing: a slow peer slows the sender.
            .congestion_control(CongestionControl::Block)
            .priority(Priority::DataHigh)
            .express(true)
            .wait()
            .map_err(|e| TransportError::zenoh(format!("publisher to host {to}"), e))?;
        Ok(Box::new(ZenohOutlet {
            to: to.to_string(),
            publisher,
        }))
    }

    fn inlet(&self) -> Result<Box<dyn Inlet>, TransportError> {
        let frames = self
            .session
            .declare_subscriber(format!("sp/{}/d/{}/*", self.run, self.me))
            .with(FifoChannel::new(INLET_QUEUE))
            .wait()
            .map_err(|e| TransportError::zenoh("subscriber", e))?;
        let (lapsed_tx, lapsed) = mpsc::channel::<String>();
        let liveliness = self
            .session
            .liveliness()
            .declare_subscriber(alive_key(&self.run, "*"))
            .callback(move |s| {
                if s.kind() == SampleKind::Delete
                    && let Some(host) = s.key_expr().as_str().rsplit('/').next()
                {
                    let _ = lapsed_tx.send(host.to_string());
                }
            })
            .wait()
            .map_err(|e| TransportError::zenoh("liveliness subscriber", e))?;
        Ok(Box::new(ZenohInlet {
            frames,
            lapsed,
            _liveliness: liveliness,
        }))
    }
}

struct ZenohOutlet {
    to: String,
    publisher: Publisher<'static>,
}

impl Outlet for ZenohOutlet {
    fn peer_listens(&self) -> bool {
        self.publisher
            .matching_status()
            .wait()
            .is_ok_and(|m| m.matching())
    }

    fn send(&self, frame: Vec<u8>) -> Result<(), TransportError> {
        self.publisher
            .put(frame)
            .wait()
            .map_err(|e| TransportError::zenoh(format!("sending to host {}", self.to), e))
    }
}

struct ZenohInlet {
    frames: Subscriber<FifoChannelHandler<Sample>>,
    lapsed: mpsc::Receiver<String>,
    _liveliness: Subscriber<()>,
}

impl Inlet for ZenohInlet {
    fn next(&mut self, timeout: Duration) -> Result<Option<Delivery>, TransportError> {
        let sample = self
            .frames
            .recv_timeout(timeout)
            .map_err(|e| TransportError::zenoh("subscriber", e))?;
        Ok(sample.map(|s| Delivery {
            from: s
                .key_expr()
                .as_str()
                .rsplit('/')
                .next()
                .unwrap_or("")
                .to_string(),
            bytes: s.payload().to_bytes().into_owned(),
        }))
    }

    fn lapsed(&mut self) -> Vec<String> {
        self.lapsed.try_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joining_bridge_keeps_trying_the_main_host_as_long_as_asked() {
        let patience = Duration::from_secs(120);
        let c = config(None, Some(("tcp/10.0.0.1:7447", patience)), 500).unwrap();
        assert_eq!(c.get_json("connect/timeout_ms").unwrap(), "120000");
        assert_eq!(c.get_json("connect/exit_on_failure").unwrap(), "true");
        let main = config(Some("tcp/10.0.0.1:7447"), None, 500).unwrap();
        assert_eq!(main.get_json("connect/endpoints").unwrap(), "[]");
    }
}
