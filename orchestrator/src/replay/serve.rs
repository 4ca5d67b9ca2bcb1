//! Serving a recording to Foxglove with play, pause, speed and seek.

use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context as _, Result};
use foxglove::Context;
use foxglove::websocket::Capability;
use runtime::signal::Termination;

use super::ReplayArgs;
use super::from_trace;
use super::player::{Controls, Player, Recording};
use crate::flight_record;

/// How often the player sends what is due (about a display frame).
const TICK: Duration = Duration::from_millis(16);

/// The recording of `run_dir`: its flight.mcap, or one made from its trace.
fn recording_bytes(run_dir: &std::path::Path) -> Result<Vec<u8>> {
    let mcap = run_dir.join(flight_record::FILE);
    if mcap.exists() {
        return std::fs::read(&mcap).with_context(|| format!("reading {}", mcap.display()));
    }
    from_trace::record(run_dir)
}

/// Serves the run until interrupted.
pub(super) fn run(args: &ReplayArgs) -> Result<ExitCode> {
    let term = Termination::install()?;
    let bytes = recording_bytes(&args.run_dir)?;
    let ctx = Context::new();
    let rec = Recording::load(&ctx, &bytes)
        .with_context(|| format!("{}: reading the recording", args.run_dir.display()))?;
    let (start, end, count) = (rec.start, rec.end, rec.len());
    let player = Arc::new(Mutex::new(Player::new(rec)));
    let server = ctx
        .websocket_server()
        .name("swarmpass replay")
        .bind(args.addr.ip().to_string(), args.addr.port())
        .capabilities([Capability::Time, Capability::PlaybackControl])
        .playback_time_range(start, end)
        .listener(Arc::new(Controls(player.clone())))
        .start_blocking()
        .with_context(|| format!("--addr {}: starting the Foxglove server", args.addr))?;
    eprintln!(
        "replay: ws://{}:{} ({count} messages, {:.1} s; Foxglove: open connection, or {})",
        args.addr.ip(),
        server.port(),
        (end - start) as f64 / 1e9,
        server.app_url()
    );
    while !term.requested() {
        std::thread::sleep(TICK);
        let mut p = player.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(t) = p.tick() {
            server.broadcast_time(t);
        }
        if let Some(state) = p.take_announcement() {
            server.broadcast_playback_state(state);
        }
    }
    server.stop().wait_blocking();
    Ok(ExitCode::SUCCESS)
}
