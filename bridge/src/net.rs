//! The Zenoh side: one peer session per bridge, with explicit endpoints and
//! no scouting (multicast scouting fails in namespaces and containers), and
//! the keys the bridges use:
//!
//! | key | what |
//! |---|---|
//! | `swarmpass/join` | queryable of the main host's bridge: the handshake |
//! | `sp/<run>/d/<dst>/<src>` | frames from host `src` to host `dst`, one FIFO stream |
//! | `sp/<run>/alive/<host>` | liveliness token of each host's bridge |

use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use shared::scenario::RadioSpec;
use shared::wire::{self, Packet};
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
    publisher: Arc<zenoh::pubsub::Publisher<'static>>,
    seq: u64,
    matched: bool,
    radio: Option<Radio>,
}

pub type SharedStream = Arc<Mutex<Stream>>;

/// A bad radio on one stream (real time only): each frame waits its
/// seeded delay in a queue of its own thread, never overtaking the one
/// before; beacons are lost with the scenario's probability.
struct Radio {
    spec: RadioSpec,
    /// Identifies the stream in the draws.
    stream: u64,
    drawn: u64,
    last_release: Instant,
    queue: mpsc::Sender<(Instant, Vec<u8>)>,
    dropped: u64,
}

impl Radio {
    fn new(
        spec: RadioSpec,
        from: &str,
        to: &str,
        publisher: Arc<zenoh::pubsub::Publisher<'static>>,
    ) -> Self {
        let (queue, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
        std::thread::spawn(move || {
            for (release, bytes) in rx {
                let now = Instant::now();
                if release > now {
                    std::thread::sleep(release - now);
                }
                if let Err(e) = publisher.put(bytes).wait() {
                    tracing::warn!("delayed frame not sent: {e}");
                }
            }
        });
        Self {
            spec,
            stream: shared::digest::bytes(format!("{from}->{to}").as_bytes()),
            drawn: 0,
            last_release: Instant::now(),
            queue,
            dropped: 0,
        }
    }

    /// The next draw in [0, 1).
    fn draw(&mut self) -> f64 {
        self.drawn += 1;
        let mut x = self.spec.seed
            ^ self.stream.rotate_left(17)
            ^ self.drawn.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        // splitmix64's finaliser.
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^= x >> 31;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Whether `frame` is lost on the way.
    fn loses(&mut self, frame: &Packet) -> bool {
        let lost = matches!(frame, Packet::Beacon(_)) && self.draw() < self.spec.loss;
        self.dropped += u64::from(lost);
        lost
    }

    fn send(&mut self, bytes: Vec<u8>) -> Result<()> {
        let jitter = (2.0 * self.draw() - 1.0) * self.spec.jitter_ms;
        let delay = Duration::from_secs_f64((self.spec.delay_ms + jitter).max(0.0) / 1e3);
        let release = (Instant::now() + delay).max(self.last_release);
        self.last_release = release;
        self.queue
            .send((release, bytes))
            .map_err(|_| anyhow!("the radio's queue is gone"))
    }
}

impl Stream {
    /// The stream from `me` to `to`; `radio`: how bad the link between
    /// them is made.
    pub fn declare(
        session: &Session,
        run: &str,
        (me, to): (&str, &str),
        radio: Option<RadioSpec>,
    ) -> Result<SharedStream> {
        let publisher = session
            .declare_publisher(data_key(run, to, me))
            // Lock-step must lose nothing: a slow peer slows the sender.
            .congestion_control(CongestionControl::Block)
            .priority(Priority::DataHigh)
            .express(true)
            .wait()
            .map_err(|e| anyhow!("zenoh publisher to host {to}: {e}"))?;
        let publisher = Arc::new(publisher);
        Ok(Arc::new(Mutex::new(Self {
            to: to.to_string(),
            radio: radio.map(|r| Radio::new(r, me, to, publisher.clone())),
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

    /// Sends `frame` as the next of the stream (unless the radio loses it).
    pub fn send(&mut self, frame: &Packet) -> Result<()> {
        self.await_peer(Duration::from_secs(10))?;
        if self.radio.as_mut().is_some_and(|r| r.loses(frame)) {
            return Ok(());
        }
        let bytes = wire::encode(self.seq, frame)?;
        self.seq += 1;
        if let Some(r) = &mut self.radio {
            return r.send(bytes);
        }
        self.publisher
            .put(bytes)
            .wait()
            .map_err(|e| anyhow!("sending to host {}: {e}", self.to))
            .context("zenoh put")
    }

    /// Beacons the radio lost so far.
    pub fn dropped(&self) -> u64 {
        self.radio.as_ref().map_or(0, |r| r.dropped)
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
    pub fn send(&self, host: &str, frame: &Packet) {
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

impl Streams {
    /// Says what the radio lost on each stream (the bridge's log).
    pub fn report(&self) {
        for (host, s) in &self.0 {
            if let Ok(s) = s.lock()
                && s.radio.is_some()
            {
                tracing::info!(host, "the radio lost {} beacon(s) on the way", s.dropped());
            }
        }
    }
}
