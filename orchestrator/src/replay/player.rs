//! Plays a recording to Foxglove with its playback controls: play, pause,
//! speed and seek (the SDK's `PlaybackControl` capability; Foxglove sends
//! the requests, the player answers with its state).

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use foxglove::websocket::{
    ChannelView, Client, PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus,
    ServerListener,
};
use foxglove::{ChannelId, Context, PartialMetadata, RawChannel, Schema, SinkId};

struct Message {
    channel: usize,
    t: u64,
    data: Vec<u8>,
}

/// A recording's channels (re-created in a context) and messages in
/// log-time order.
pub(crate) struct Recording {
    channels: Vec<Arc<RawChannel>>,
    messages: Vec<Message>,
    pub start: u64,
    pub end: u64,
}

impl Recording {
    /// Reads MCAP `bytes` into channels of `ctx` with the same topics,
    /// encodings, schemas and metadata.
    pub(crate) fn load(ctx: &Arc<Context>, bytes: &[u8]) -> Result<Self> {
        let mut index: BTreeMap<u16, usize> = BTreeMap::new();
        let mut channels = Vec::new();
        let mut messages = Vec::new();
        for m in mcap::MessageStream::new(bytes)? {
            let m = m?;
            let slot = match index.get(&m.channel.id) {
                Some(&slot) => slot,
                None => {
                    channels.push(raw_channel(ctx, &m.channel)?);
                    index.insert(m.channel.id, channels.len() - 1);
                    channels.len() - 1
                }
            };
            messages.push(Message {
                channel: slot,
                t: m.log_time,
                data: m.data.into_owned(),
            });
        }
        if messages.is_empty() {
            bail!("the recording holds no message");
        }
        messages.sort_by_key(|m| m.t);
        Ok(Self {
            start: messages[0].t,
            end: messages[messages.len() - 1].t,
            channels,
            messages,
        })
    }

    pub(crate) fn len(&self) -> usize {
        self.messages.len()
    }
}

fn raw_channel(ctx: &Arc<Context>, c: &mcap::Channel) -> Result<Arc<RawChannel>> {
    let schema = c
        .schema
        .as_ref()
        .map(|s| Schema::new(s.name.clone(), s.encoding.clone(), s.data.to_vec()));
    ctx.channel_builder(c.topic.clone())
        .message_encoding(c.message_encoding.clone())
        .schema(schema)
        .metadata(c.metadata.clone())
        .build_raw()
        .with_context(|| format!("replaying channel {}", c.topic))
}

/// Who needs each channel's latest message again: everyone after a seek,
/// one viewer on subscribing (`None`: all sinks, all channels).
type Reseed = (Option<SinkId>, Option<ChannelId>);

/// Where the playback is.
pub(crate) struct Player {
    rec: Recording,
    status: PlaybackStatus,
    speed: f32,
    /// Sim time shown, ns.
    now: u64,
    /// Wall instant and sim time from which playing counts.
    anchor: (Instant, u64),
    /// Index of the next message to send.
    cursor: usize,
    reseed: Vec<Reseed>,
    /// A state change not asked for (first viewer, end) to announce.
    announce: Option<PlaybackState>,
    started: bool,
}

impl Player {
    /// Paused at the recording's start until the first viewer connects.
    pub(crate) fn new(rec: Recording) -> Self {
        Self {
            now: rec.start,
            anchor: (Instant::now(), rec.start),
            rec,
            status: PlaybackStatus::Paused,
            speed: 1.0,
            cursor: 0,
            reseed: Vec::new(),
            announce: None,
            started: false,
        }
    }

    fn state(&self, did_seek: bool) -> PlaybackState {
        PlaybackState {
            status: self.status,
            current_time: self.now,
            playback_speed: self.speed,
            did_seek,
            request_id: None,
        }
    }

    /// Sim time due now while playing.
    fn due(&self) -> u64 {
        let (wall, sim) = self.anchor;
        let ahead = wall.elapsed().as_secs_f64() * 1e9 * f64::from(self.speed);
        (sim + ahead as u64).min(self.rec.end)
    }

    fn seek(&mut self, t: u64) {
        self.now = t.clamp(self.rec.start, self.rec.end);
        self.cursor = self.rec.messages.partition_point(|m| m.t < self.now);
        self.reseed.push((None, None));
    }

    /// Applies a request in Foxglove's order: seek, speed, play/pause.
    fn control(&mut self, req: &PlaybackControlRequest) -> PlaybackState {
        if self.status == PlaybackStatus::Playing {
            self.now = self.due();
        }
        let mut did_seek = false;
        if let Some(t) = req.seek_time {
            self.seek(t);
            did_seek = true;
        }
        if req.playback_speed.is_finite() && req.playback_speed > 0.0 {
            self.speed = req.playback_speed;
        }
        self.status = match req.playback_command {
            PlaybackCommand::Pause => PlaybackStatus::Paused,
            PlaybackCommand::Play => {
                if self.cursor >= self.rec.len() {
                    // Play at the end plays again from the start.
                    self.seek(self.rec.start);
                    did_seek = true;
                }
                PlaybackStatus::Playing
            }
        };
        self.started = true;
        self.anchor = (Instant::now(), self.now);
        self.state(did_seek)
    }

    /// Re-sends the latest message at or before `now` of each channel
    /// asked for.
    fn send_reseeds(&mut self) {
        for (sink, channel) in std::mem::take(&mut self.reseed) {
            let mut seen = vec![false; self.rec.channels.len()];
            for m in self.rec.messages[..self.cursor].iter().rev() {
                let c = &self.rec.channels[m.channel];
                if seen[m.channel] || channel.is_some_and(|id| id != c.id()) {
                    continue;
                }
                seen[m.channel] = true;
                c.log_with_meta_to_sink(&m.data, PartialMetadata::with_log_time(m.t), sink);
            }
        }
    }

    /// Sends what is due; returns the time to broadcast, if playing.
    pub(crate) fn tick(&mut self) -> Option<u64> {
        self.send_reseeds();
        if self.status != PlaybackStatus::Playing {
            return None;
        }
        self.now = self.due();
        while let Some(m) = self.rec.messages.get(self.cursor)
            && m.t <= self.now
        {
            let meta = PartialMetadata::with_log_time(m.t);
            self.rec.channels[m.channel].log_with_meta(&m.data, meta);
            self.cursor += 1;
        }
        if self.cursor >= self.rec.len() {
            self.status = PlaybackStatus::Ended;
            self.announce = Some(self.state(false));
        }
        Some(self.now)
    }

    /// A state change to announce to the viewers, once.
    pub(crate) fn take_announcement(&mut self) -> Option<PlaybackState> {
        self.announce.take()
    }
}

/// The server's listener: Foxglove's requests, viewers coming and
/// subscribing.
pub(crate) struct Controls(pub Arc<Mutex<Player>>);

impl Controls {
    fn player(&self) -> MutexGuard<'_, Player> {
        // A panic while holding the lock leaves a playable state.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl ServerListener for Controls {
    fn on_playback_control_request(&self, req: PlaybackControlRequest) -> Option<PlaybackState> {
        Some(self.player().control(&req))
    }

    fn on_client_connect(&self) {
        let mut p = self.player();
        if !p.started {
            // The first viewer sees the flight from its start.
            p.started = true;
            p.status = PlaybackStatus::Playing;
            p.anchor = (Instant::now(), p.now);
            p.announce = Some(p.state(false));
        }
    }

    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        self.player()
            .reseed
            .push((client.sink_id(), Some(channel.id())));
    }
}
