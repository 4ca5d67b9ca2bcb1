//! `up --live`: the flight's channels served to Foxglove over its
//! WebSocket protocol while the swarm flies.
//!
//! The server runs on the SDK's own threads; logging to it never blocks
//! (each viewer has a bounded queue whose oldest messages are dropped), so
//! a slow, late or vanished viewer never holds the flight. In lock-step the
//! orchestrator paces the steps it lets the world take to wall time
//! (`--speed`); pacing only delays, it never changes what is computed.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use foxglove::messages::SceneUpdate;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{Channel, Context, PartialMetadata, WebSocketServerHandle};

use super::channels::SCENE_STATIC;
use super::options::LiveOptions;

/// Time updates at most this often: the viewer's control queue is bounded
/// and a full one disconnects it.
const TIME_EVERY: Duration = Duration::from_millis(16);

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
pub(crate) struct LiveView {
    server: WebSocketServerHandle,
    speed: Option<f64>,
    /// Wall time and sim time (ns) of the first paced step.
    anchor: Option<(Instant, u64)>,
    last_time: Option<Instant>,
}

impl LiveView {
    /// Serves `ctx`'s channels at `opts.addr`; prints where.
    pub(crate) fn start(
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
    pub(crate) fn pace(&mut self, ns: u64) {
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
    pub(crate) fn stop(self) {
        self.server.stop().wait_blocking();
    }
}
