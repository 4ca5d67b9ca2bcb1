//! [`FlightRecord`] on Foxglove's SDK: one context whose sinks are
//! flight.mcap (zstd chunks) and the live server. A write error does not
//! stop the flight: [`FlightRecord::finish`] reports it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context as _, Result, anyhow};
use foxglove::messages::log::Level;
use foxglove::{Context, McapCompression, McapWriteOptions, McapWriterHandle, PartialMetadata};
use model::scenario::Scenario;
use shared::msg::{Beacon, LidarScan, RecordFlags};
use shared::outcome::Outcome;

use super::FILE;
use super::channels::Channels;
use super::json::{BeaconMessage, CommandMessage};
use super::live::LiveView;
use super::options::LiveOptions;
use super::scene::{self, SceneStyle};
use super::watched::{WatchedWriter, WriteFailure};
use crate::ground::Frame;
use crate::summary::RunEvent;

/// Where the MCAP recording goes.
pub enum McapTarget {
    /// `<run_dir>/flight.mcap`.
    File(PathBuf),
    /// Kept in memory (replay of a run that has no recording).
    Memory,
}

/// Feeds `flight.mcap` and the live view, or does nothing when both are off.
pub struct FlightRecord {
    inner: Option<Inner>,
}

struct Inner {
    ch: Channels,
    style: SceneStyle,
    mcap: Option<(McapTarget, McapWriterHandle<WatchedWriter>)>,
    live: Option<LiveView>,
    failure: WriteFailure,
    warned: bool,
    /// Events already logged.
    events_seen: usize,
    last_step: u64,
    /// Keeps the channels' sinks alive.
    _ctx: Arc<Context>,
}

impl FlightRecord {
    /// A recorder that records nothing.
    pub fn off() -> Self {
        Self { inner: None }
    }

    /// Starts `<run_dir>/flight.mcap` for `scenario` if `record`, and the
    /// live view if `live`.
    pub fn open(
        run_dir: &Path,
        scenario: &Scenario,
        record: bool,
        live: Option<LiveOptions>,
    ) -> Result<Self> {
        let target = record.then(|| McapTarget::File(run_dir.join(FILE)));
        Self::start(scenario, target, live)
    }

    /// Starts the sinks asked for: an MCAP recording into `target`, a live
    /// server; `off` when neither.
    pub fn start(
        scenario: &Scenario,
        target: Option<McapTarget>,
        live: Option<LiveOptions>,
    ) -> Result<Self> {
        if target.is_none() && live.is_none() {
            return Ok(Self::off());
        }
        let ctx = Context::new();
        let failure = WriteFailure::default();
        let mcap = target
            .map(|t| start_mcap(&ctx, t, scenario, &failure))
            .transpose()?;
        let ch = Channels::new(&ctx, scenario);
        let world = scene::static_scene(scenario);
        let live = live
            .map(|opts| LiveView::start(&ctx, opts, ch.scene_static.clone(), world.clone()))
            .transpose()?;
        ch.scene_static
            .log_with_meta(&world, PartialMetadata::with_log_time(0u64));
        Ok(Self {
            inner: Some(Inner {
                ch,
                style: SceneStyle::new(scenario),
                mcap,
                live,
                failure,
                warned: false,
                events_seen: 0,
                last_step: 0,
                _ctx: ctx,
            }),
        })
    }

    /// A beacon as the recorder received it.
    pub fn beacon(&mut self, b: &Beacon) {
        if let Some(i) = self.inner.as_mut() {
            i.beacon(b);
        }
    }

    /// One step's telemetry: scene, transforms, commands. Live in
    /// lock-step, first waits until the step is due on the wall clock.
    pub fn frame(&mut self, f: &Frame) {
        if let Some(i) = self.inner.as_mut() {
            i.frame(f);
        }
    }

    /// One LiDAR scan (both scanners).
    pub fn scan(&mut self, s: &LidarScan) {
        if let Some(i) = self.inner.as_mut() {
            i.scan(s);
        }
    }

    /// The events in `all` not logged yet (the recorder's growing list).
    pub fn events(&mut self, all: &[RunEvent]) {
        if let Some(i) = self.inner.as_mut() {
            i.events(all);
        }
    }

    /// Logs the outcome, stops the live view and closes the recording;
    /// `Some(path)` if a file was written.
    pub fn finish(self, outcome: &Outcome) -> Result<Option<PathBuf>> {
        Ok(match self.close(Some(outcome))? {
            Some((McapTarget::File(path), _)) => Some(path),
            _ => None,
        })
    }

    /// As [`Self::finish`], for a recording kept in memory: its bytes
    /// (the outcome is logged if known).
    pub fn finish_to_bytes(self, outcome: Option<&Outcome>) -> Result<Vec<u8>> {
        match self.close(outcome)? {
            Some((_, w)) => Ok(w.into_bytes()),
            None => Err(anyhow!("no recording was started")),
        }
    }

    fn close(self, outcome: Option<&Outcome>) -> Result<Option<(McapTarget, WatchedWriter)>> {
        let Some(mut inner) = self.inner else {
            return Ok(None);
        };
        if let Some(outcome) = outcome {
            let level = if outcome.is_completed() {
                Level::Info
            } else {
                Level::Error
            };
            inner.log(inner.last_step, level, "outcome", &outcome.to_string());
        }
        if let Some(live) = inner.live.take() {
            live.stop();
        }
        let Some((target, handle)) = inner.mcap.take() else {
            return Ok(None);
        };
        let name = match &target {
            McapTarget::File(p) => p.display().to_string(),
            McapTarget::Memory => "the in-memory recording".into(),
        };
        let writer = handle
            .close()
            .with_context(|| format!("finishing {name}"))?;
        if let Some(e) = inner.failure.get() {
            return Err(anyhow!("{name}: recording stopped: {e}"));
        }
        Ok(Some((target, writer)))
    }
}

/// The MCAP sink of `ctx`: zstd chunks of 1 MiB, compressed on the
/// logging thread (the SDK's default of 2 compression threads shows as
/// step-time spikes of tens of ms), and the run's facts as metadata.
fn start_mcap(
    ctx: &Arc<Context>,
    target: McapTarget,
    s: &Scenario,
    failure: &WriteFailure,
) -> Result<(McapTarget, McapWriterHandle<WatchedWriter>)> {
    let writer = match &target {
        McapTarget::File(path) => WatchedWriter::create(path, failure.clone())?,
        McapTarget::Memory => WatchedWriter::memory(failure.clone()),
    };
    let opts = McapWriteOptions::new()
        .compression(Some(McapCompression::Zstd))
        .chunk_size(Some(1024 * 1024))
        .compression_threads(0)
        .library(concat!("swarmpass ", env!("CARGO_PKG_VERSION")));
    let handle = ctx
        .mcap_writer_with_options(opts)
        .create(writer)
        .context("starting flight.mcap")?;
    handle
        .write_metadata("swarmpass", run_metadata(s))
        .context("flight.mcap: writing the run's metadata")?;
    Ok((target, handle))
}

/// The run's facts a player shows before any message: scenario, method, step.
fn run_metadata(s: &Scenario) -> std::collections::BTreeMap<String, String> {
    [
        ("scenario", s.name.clone()),
        ("method", format!("{:?}", s.method).to_lowercase()),
        ("dt_s", s.dt.to_string()),
        ("vehicles", s.vehicles.len().to_string()),
        ("scan_every", s.lidar.scan_every.to_string()),
        ("collision_radius_m", s.collision_radius.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

impl Inner {
    fn meta(&self, step: u64) -> PartialMetadata {
        PartialMetadata::with_log_time(self.style.ns(step))
    }

    fn beacon(&mut self, b: &Beacon) {
        let Some(channel) = self.ch.beacons.get(b.id as usize) else {
            return;
        };
        self.style.attribute(b.id, b.attribute);
        let ns = self.style.ns(b.stamp.step);
        channel.log_with_meta(&BeaconMessage::new(b, ns), self.meta(b.stamp.step));
    }

    fn frame(&mut self, f: &Frame) {
        let k = f.header.stamp.step;
        self.last_step = self.last_step.max(k);
        let ns = self.style.ns(k);
        if let Some(live) = self.live.as_mut() {
            live.pace(ns);
        }
        let meta = self.meta(k);
        self.ch
            .scene_vehicles
            .log_with_meta(&self.style.vehicles(k, &f.records), meta);
        self.ch
            .tf
            .log_with_meta(&self.style.transforms(k, &f.records), meta);
        for r in f
            .records
            .iter()
            .filter(|r| r.flags.contains(RecordFlags::LIVE))
        {
            if let Some(channel) = self.ch.commands.get(r.id as usize) {
                channel.log_with_meta(&CommandMessage::new(r, k, ns), meta);
            }
        }
        self.warn_once();
    }

    /// Says once, while the flight goes on, that the recording failed.
    fn warn_once(&mut self) {
        if !self.warned
            && let Some(e) = self.failure.get()
        {
            self.warned = true;
            tracing::warn!("{FILE}: recording stopped: {e}");
        }
    }

    fn scan(&mut self, s: &LidarScan) {
        let Some(Some(channels)) = self.ch.scans.get(s.id as usize) else {
            return;
        };
        let meta = self.meta(s.stamp.step);
        for (scanner, channel) in channels.iter().enumerate() {
            channel.log_with_meta(&self.style.scan(s, scanner), meta);
        }
    }

    fn events(&mut self, all: &[RunEvent]) {
        let new: Vec<RunEvent> = all.get(self.events_seen..).unwrap_or(&[]).to_vec();
        self.events_seen = all.len();
        for e in new {
            let fields = serde_json::to_value(&e).unwrap_or_default();
            let kind = fields["kind"].as_str().unwrap_or("event").to_string();
            let level = if kind == "collision" || kind == "agent_lost" {
                Level::Warning
            } else {
                Level::Info
            };
            self.log(e.step, level, &kind, &fields.to_string());
        }
    }

    fn log(&self, step: u64, level: Level, name: &str, message: &str) {
        let line = self.style.log(step, level, name, message);
        self.ch.events.log_with_meta(&line, self.meta(step));
    }
}
