//! A bad radio between hosts (`[network] radio`, real time only), applied
//! by the sending bridge above any transport: each frame waits its seeded
//! delay in a queue of its own thread, never overtaking the one before;
//! beacons are lost with the scenario's probability.

use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use model::scenario::RadioSpec;
use shared::wire::Packet;

use crate::error::BridgeError;
use crate::transport::Outlet;

/// The radio of one stream.
pub(crate) struct Radio {
    spec: RadioSpec,
    /// Identifies the stream in the draws.
    stream: u64,
    drawn: u64,
    last_release: Instant,
    queue: mpsc::Sender<(Instant, Vec<u8>)>,
    dropped: u64,
}

impl Radio {
    /// The radio from host `from` to host `to`, which sends through
    /// `outlet` once a frame's delay is over.
    pub(crate) fn new(spec: RadioSpec, from: &str, to: &str, outlet: Arc<dyn Outlet>) -> Self {
        let (queue, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
        std::thread::spawn(move || {
            for (release, bytes) in rx {
                let now = Instant::now();
                if release > now {
                    std::thread::sleep(release - now);
                }
                if let Err(e) = outlet.send(bytes) {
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
    pub(crate) fn loses(&mut self, frame: &Packet) -> bool {
        let lost = matches!(frame, Packet::Beacon(_)) && self.draw() < self.spec.loss;
        self.dropped += u64::from(lost);
        lost
    }

    /// Queues `bytes` for sending after their delay.
    pub(crate) fn send(&mut self, bytes: Vec<u8>) -> Result<(), BridgeError> {
        let jitter = (2.0 * self.draw() - 1.0) * self.spec.jitter_ms;
        let delay = Duration::from_secs_f64((self.spec.delay_ms + jitter).max(0.0) / 1e3);
        let release = (Instant::now() + delay).max(self.last_release);
        self.last_release = release;
        self.queue
            .send((release, bytes))
            .map_err(|_| BridgeError::Gone("the radio's queue"))
    }

    /// Beacons lost so far.
    pub(crate) fn dropped(&self) -> u64 {
        self.dropped
    }
}
