//! `up --live`: the flight's channels served to Foxglove over its
//! WebSocket protocol while the swarm flies.
//!
//! The server runs on the SDK's own threads; logging to it never blocks
//! (each viewer has a bounded queue whose oldest messages are dropped), so
//! a slow, late or vanished viewer never holds the flight. In lock-step the
//! orchestrator paces the steps it lets the world take to wall time
//! (`--speed`); pacing only delays, it never changes what is computed.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use foxglove::messages::SceneUpdate;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{Channel, Context, PartialMetadata, WebSocketServerHandle};
use shared::scenario::ClockMode;

use super::channels::SCENE_STATIC;

/// The default address of `--live`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// Time updates at most this often: the viewer's control queue is bounded
/// and a full one disconnects it.
const TIME_EVERY: Duration = Duration::from_millis(16);

/// `up`'s live-view options.
#[derive(Debug, Clone, clap::Args)]
pub struct LiveArgs {
    /// Serve the flight to Foxglove (WebSocket) at ADDR while it flies
    /// (default 127.0.0.1:8765; port 0 picks a free one). Prints the
    /// address to open.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_ADDR)]
    pub live: Option<SocketAddr>,
    /// With --live in lock-step: sim seconds flown per wall second.
    #[arg(long, requires = "live", default_value_t = 1.0, value_parser = positive_speed)]
    pub speed: f64,
}

fn positive_speed(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("--speed {s}: a positive number (1 = real time)")),
    }
}

impl LiveArgs {
    /// What `up` serves live, if anything, flying in `clock`.
    pub fn options(&self, clock: ClockMode) -> Option<LiveOptions> {
        Some(LiveOptions {
            addr: self.live?,
            // Real time paces itself.
            speed: (clock == ClockMode::Lockstep).then_some(self.speed),
        })
    }
}

/// Where to serve and how fast to fly.
#[derive(Debug, Clone, Copy)]
pub struct LiveOptions {
    pub addr: SocketAddr,
    /// Sim seconds per wall second in lock-step; `None`: no pacing.
    pub speed: Option<f64>,
}

/// Sends the static scene to each viewer that subscribes to it: it was
/// logged once, at t = 0, perhaps before the viewer came.
struct LateViewers {
    channel: Arc<Channel<SceneUpdate>>,
    scene: SceneUpdate,
}

impl ServerListener for LateViewers {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() == SCENE_STATIC {
            self.channel.log_with_meta_to_sink(
                &self.scene,
                PartialMetadata::with_log_time(0u64),
                client.sink_id(),
            );
        }
    }
}

/// The live server of one flight.
pub struct LiveView {
    server: WebSocketServerHandle,
    speed: Option<f64>,
    /// Wall time and sim time (ns) of the first paced step.
    anchor: Option<(Instant, u64)>,
    last_time: Option<Instant>,
}

impl LiveView {
    /// Serves `ctx`'s channels at `opts.addr`; prints where.
    pub fn start(
        ctx: &Arc<Context>,
        opts: LiveOptions,
        scene_static: Arc<Channel<SceneUpdate>>,
        scene: SceneUpdate,
    ) -> Result<Self> {
        let listener = Arc::new(LateViewers {
            channel: scene_static,
            scene,
        });
        let server = ctx
            .websocket_server()
            .name("swarmpass")
            .bind(opts.addr.ip().to_string(), opts.addr.port())
            .capabilities([Capability::Time])
            .listener(listener)
            .start_blocking()
            .with_context(|| format!("--live {}: starting the Foxglove server", opts.addr))?;
        eprintln!(
            "live: ws://{}:{} (Foxglove: open connection, or {})",
            opts.addr.ip(),
            server.port(),
            server.app_url()
        );
        Ok(Self {
            server,
            speed: opts.speed,
            anchor: None,
            last_time: None,
        })
    }

    /// Holds the flight until sim time `ns` is due on the wall clock
    /// (lock-step), then tells the viewers the time.
    pub fn pace(&mut self, ns: u64) {
        if let Some(speed) = self.speed {
            let (wall, sim) = *self.anchor.get_or_insert((Instant::now(), ns));
            let due = wall + Duration::from_secs_f64(ns.saturating_sub(sim) as f64 / 1e9 / speed);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        if self.last_time.is_none_or(|t| t.elapsed() >= TIME_EVERY) {
            self.last_time = Some(Instant::now());
            self.server.broadcast_time(ns);
        }
    }

    /// Closes every viewer's connection.
    pub fn stop(self) {
        self.server.stop().wait_blocking();
    }
}
