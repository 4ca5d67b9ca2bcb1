//! The bridge's two sides at work: the inbound side (this thread) takes the
//! frames of every other host in stream order and publishes them here; the
//! outbound side (a thread of its own: iceoryx2 ports stay in the thread
//! that made them) waits on the stood-in processes' inboxes and sends what
//! local processes published for remote ones. Both also watch for losses:
//! local agents gone (node liveness) are announced to the other hosts; a
//! remote host whose liveliness token lapses loses all its agents here.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use iceoryx2::prelude::*;
use shared::ipc::{Obituaries, Svc, WAIT_SLICE, Wake};
use shared::msg::RunCommand;
use shared::ringing::Ringing;
use shared::scenario::{ClockMode, MAIN_HOST};
use shared::signal::Termination;
use shared::step_board::StepBoard;
use shared::topic::node_name;
use shared::wire::{self, Packet};
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::sample::SampleKind;

use crate::inbound::Inbound;
use crate::net::{self, Streams};
use crate::outbound::{Inboxes, Taps};
use crate::plan::Plan;

/// The outbound side's look-again period in real time.
const REALTIME_SLICE: Duration = Duration::from_millis(1);

/// Everything both sides share.
pub struct Relay<'a> {
    pub plan: &'a Plan,
    pub run: String,
    pub session: zenoh::Session,
    pub streams: Streams,
    pub cfg: Config,
    pub prefix: String,
    pub clock: ClockMode,
    pub term: Termination,
    /// The main host: where each lost host is recorded
    /// (`<run dir>/hosts/<host>.lost`).
    pub hosts_dir: Option<PathBuf>,
    pub stop: AtomicBool,
    /// `up --profile` (the main host): where the remote hops go.
    pub profile: Option<PathBuf>,
    /// A joined host: where the step it flies is kept (`<run dir>/step`,
    /// for `orchestrator ls` there and the faults `join` injects there),
    /// from the states it relays.
    pub step_file: Option<PathBuf>,
}

impl Relay<'_> {
    /// Whom what arrives from other hosts rings here: the agents' own rule.
    fn ringing(&self) -> Result<Ringing> {
        let vehicles = self.plan.hosts.len();
        Ringing::open(self.clock, self.plan.beacon_round, &self.prefix, vehicles)
            .map_err(Into::into)
    }

    /// The step board, where this host's agents count arrivals: always in
    /// lock-step, in real time for a beacon round's beacons only (as
    /// [`Ringing`] counts them).
    fn board(&self) -> Result<Option<StepBoard>> {
        let counted = self.clock == ClockMode::Lockstep || self.plan.beacon_round;
        counted
            .then(|| StepBoard::open(&self.prefix, self.plan.hosts.len()))
            .transpose()
            .map_err(Into::into)
    }

    /// How long the outbound side sleeps when nothing rings. In real time
    /// nothing rings for a command (the world takes the newest at its tick),
    /// nor for a beacon without a beacon round: the bridge looks often, so
    /// that what a remote process needs leaves within a millisecond.
    fn outbound_slice(&self) -> Duration {
        match self.clock {
            ClockMode::Lockstep => WAIT_SLICE,
            ClockMode::Realtime => REALTIME_SLICE,
        }
    }

    /// Runs both sides until the run stops (or this process is told to);
    /// `ready` is called once every port exists.
    pub fn run(&self, ready: impl FnOnce() -> Result<()>) -> Result<()> {
        let mut inbound = Inbound::open(&self.cfg, self.plan, self.ringing()?)?;
        inbound.end_to_end = self.profile.as_ref().map(|_| crate::ping::histogram());
        let step = inbound.step.clone();
        let (tx, rx) = mpsc::channel::<Result<()>>();
        std::thread::scope(|s| -> Result<()> {
            let out = s.spawn(move || {
                let r = self.outbound(step, &tx);
                if r.is_err() {
                    self.stop.store(true, Ordering::SeqCst);
                }
                let _ = tx.send(r.as_ref().map(|_| ()).map_err(|e| anyhow!("{e:#}")));
                r
            });
            let opened = rx.recv().map_err(|_| anyhow!("the outbound side died"))?;
            let result = opened
                .and_then(|()| ready())
                .and_then(|()| self.inbound(&mut inbound));
            self.stop.store(true, Ordering::SeqCst);
            let out = out
                .join()
                .map_err(|_| anyhow!("the outbound side panicked"))?;
            result.and(out)
        })?;
        if let (Some(dir), Some(h)) = (&self.profile, &inbound.end_to_end) {
            crate::ping::write(h, &dir.join("remote.hdr"))?;
        }
        Ok(())
    }

    fn inbound(&self, inbound: &mut Inbound) -> Result<()> {
        let me = &self.plan.me;
        let sub = self
            .session
            .declare_subscriber(format!("sp/{}/d/{me}/*", self.run))
            .with(FifoChannel::new(65536))
            .wait()
            .map_err(|e| anyhow!("zenoh subscriber: {e}"))?;
        let (lost_tx, lost_rx) = mpsc::channel::<String>();
        let _live = self
            .session
            .liveliness()
            .declare_subscriber(net::alive_key(&self.run, "*"))
            .callback(move |s| {
                if s.kind() == SampleKind::Delete
                    && let Some(host) = s.key_expr().as_str().rsplit('/').next()
                {
                    let _ = lost_tx.send(host.to_string());
                }
            })
            .wait()
            .map_err(|e| anyhow!("zenoh liveliness subscriber: {e}"))?;
        let mut next_seq: BTreeMap<String, u64> = BTreeMap::new();
        let mut lost: BTreeSet<String> = BTreeSet::new();
        let mut logs = Logs::default();
        let mut step = StepNote::default();
        while !self.term.requested() && !logs.finished(self, &lost) {
            let sample = sub
                .recv_timeout(WAIT_SLICE)
                .map_err(|e| anyhow!("zenoh subscriber: {e}"))?;
            if let Some(sample) = sample {
                let key = sample.key_expr().as_str().to_string();
                let from = key.rsplit('/').next().unwrap_or("").to_string();
                let bytes = sample.payload().to_bytes();
                match self.take(inbound, &from, &bytes, &mut next_seq)? {
                    Packet::Log { name, text } => {
                        logs.keep(self.hosts_dir.as_deref(), &from, &name, &text);
                    }
                    Packet::State(s) => step.note(self.step_file.as_deref(), s.stamp.step),
                    _ => {}
                }
            }
            while let Ok(host) = lost_rx.try_recv() {
                if host != *me && lost.insert(host.clone()) {
                    self.host_lost(inbound, &host);
                }
            }
        }
        Ok(())
    }

    /// One frame from host `from`, published here; returns it.
    fn take(
        &self,
        inbound: &mut Inbound,
        from: &str,
        bytes: &[u8],
        next_seq: &mut BTreeMap<String, u64>,
    ) -> Result<Packet> {
        let e = wire::decode(bytes).with_context(|| format!("a frame from host {from}"))?;
        let expected = next_seq.entry(from.to_string()).or_insert(0);
        if e.seq != *expected {
            let msg = format!("host {from}: frame {} came, {} was next", e.seq, *expected);
            if self.clock == ClockMode::Lockstep {
                bail!("{msg}: lock-step cannot go on without it");
            }
            tracing::warn!("{msg}");
        }
        *expected = e.seq + 1;
        inbound.deliver(&e.frame);
        match &e.frame {
            // The main host relays beacons between two other hosts.
            Packet::Beacon(b) if self.plan.is_main() => {
                for host in self.plan.neighbour_hosts(b.id, &[MAIN_HOST, from]) {
                    self.streams.send(&host, &e.frame);
                }
            }
            Packet::Lost(j) if self.plan.is_main() => {
                for host in self.plan.neighbour_hosts(*j, &[MAIN_HOST, from]) {
                    self.streams.send(&host, &e.frame);
                }
            }
            Packet::Control(c) if c.command() == Some(RunCommand::Stop) => {
                if self.plan.is_main() {
                    self.stopped_by(from, &e.frame);
                }
                self.stop.store(true, Ordering::SeqCst);
            }
            _ => {}
        }
        Ok(e.frame)
    }

    /// The main host: host `from` was told to end (Ctrl-C or a signal
    /// there) and sent `stop`: `up` reads `hosts/<from>.stopped` and ends
    /// the run; the other hosts hear the stop at once.
    fn stopped_by(&self, from: &str, stop: &Packet) {
        tracing::warn!(host = from, "host {from} stops the run");
        if let Some(dir) = &self.hosts_dir {
            let _ = std::fs::write(dir.join(format!("{from}.stopped")), "");
        }
        for host in self.plan.peers().iter().filter(|h| *h != from) {
            self.streams.send(host, stop);
        }
    }

    /// This bridge was told to end (Ctrl-C or a signal here) while the run
    /// went on: every other host hears the run stops, so that it ends
    /// everywhere rather than losing this host's vehicles.
    pub fn tell_the_end(&self) {
        if !self.term.requested() {
            return;
        }
        let stop = Packet::Control(shared::msg::RunControl::new(RunCommand::Stop));
        for host in self.plan.peers() {
            self.streams.send(&host, &stop);
        }
    }

    fn host_lost(&self, inbound: &mut Inbound, host: &str) {
        tracing::warn!(host, "host lost: its bridge's lease lapsed");
        if host == MAIN_HOST {
            inbound.lose_main();
            self.stop.store(true, Ordering::SeqCst);
            return;
        }
        if let Some(dir) = &self.hosts_dir {
            // The step the world was at: the states last relayed.
            let step = inbound.step.load(Ordering::SeqCst);
            let _ = std::fs::write(dir.join(format!("{host}.lost")), step.to_string());
        }
        for j in self.plan.vehicles().filter(|&j| self.plan.host(j) == host) {
            // The main host tells the others, as if the host had said so.
            if self.plan.is_main() {
                for other in self.plan.neighbour_hosts(j, &[MAIN_HOST, host]) {
                    self.streams.send(&other, &Packet::Lost(j));
                }
            }
        }
        inbound.lose_host(self.plan, host);
    }

    fn outbound(
        &self,
        step: std::sync::Arc<std::sync::atomic::AtomicU64>,
        opened: &mpsc::Sender<Result<()>>,
    ) -> Result<()> {
        let node = crate::outbound::node(&self.cfg)?;
        let inboxes = Inboxes::open(&node, self.plan)?;
        let mut taps = Taps::open(&node, self.plan, self.board()?, step)?;
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .map_err(|e| anyhow!("waitset: {e:?}"))?;
        let _guards = inboxes
            .0
            .iter()
            .map(|(_, i)| ws.attach_notification(i.listener()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow!("waitset: {e:?}"))?;
        let _ = opened.send(Ok(()));
        let mut watch = Watch::new(self.plan);
        while !self.term.requested() && !self.stop.load(Ordering::SeqCst) {
            let slice = self.outbound_slice();
            ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, slice)
                .map_err(|e| anyhow!("waitset: {e:?}"))?;
            let mut rung = inboxes.take();
            let peer_died = rung.iter().any(|(_, w)| w.contains(Wake::PeerDied));
            loop {
                taps.expect_next();
                let before = taps.step.load(Ordering::SeqCst);
                for o in taps.gather(&rung) {
                    let stop = matches!(&o.frame, Packet::Control(c) if c.command() == Some(RunCommand::Stop));
                    for host in &o.to {
                        self.streams.send(host, &o.frame);
                    }
                    if stop {
                        self.stop.store(true, Ordering::SeqCst);
                    }
                }
                if taps.step.load(Ordering::SeqCst) == before {
                    break;
                }
                // A new step: count its arrivals, and take what came meanwhile.
                rung = inboxes.take();
            }
            if peer_died || watch.due() {
                for (j, to) in watch.gone(&self.cfg, self.plan) {
                    for host in to {
                        self.streams.send(&host, &Packet::Lost(j));
                    }
                }
            }
        }
        Ok(())
    }
}

/// The main host, once the run stops: the joined hosts' logs, kept in
/// The newest step a joined host flies, written out at every new one.
#[derive(Default)]
struct StepNote {
    step: Option<u64>,
}

impl StepNote {
    fn note(&mut self, file: Option<&std::path::Path>, step: u64) {
        let (Some(file), true) = (file, self.step.is_none_or(|s| step > s)) else {
            return;
        };
        self.step = Some(step);
        let tmp = file.with_extension("tmp");
        let wrote =
            std::fs::write(&tmp, step.to_string()).and_then(|()| std::fs::rename(&tmp, file));
        if let Err(e) = wrote {
            tracing::warn!("{}: {e}", file.display());
        }
    }
}

/// `<run dir>/logs/<host>/` until every host sent its last (or a deadline).
#[derive(Default)]
struct Logs {
    done: BTreeSet<String>,
    stopped: Option<Instant>,
}

/// How long the main host's bridge waits for the other hosts' logs.
const LOGS_WAIT: Duration = Duration::from_millis(2500);

impl Logs {
    fn keep(&mut self, hosts_dir: Option<&std::path::Path>, host: &str, name: &str, text: &[u8]) {
        let Some(run_dir) = hosts_dir.and_then(std::path::Path::parent) else {
            return;
        };
        if name.is_empty() {
            self.done.insert(host.to_string());
            return;
        }
        // A name, never a path: what a peer sends stays in its folder.
        let file = std::path::Path::new(name).file_name().unwrap_or_default();
        let dir = run_dir.join("logs").join(host);
        if let Err(e) =
            std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(dir.join(file), text))
        {
            tracing::warn!(host, "log {name} not kept: {e}");
        }
    }

    /// Whether the inbound side is done: at the stop on a joined host; on
    /// the main one once every host still there sent its logs.
    fn finished(&mut self, relay: &Relay, lost: &BTreeSet<String>) -> bool {
        if !relay.stop.load(Ordering::SeqCst) {
            return false;
        }
        if !relay.plan.is_main() {
            return true;
        }
        let since = *self.stopped.get_or_insert_with(Instant::now);
        let waiting = relay
            .plan
            .peers()
            .into_iter()
            .any(|h| !self.done.contains(&h) && !lost.contains(&h));
        !waiting || since.elapsed() > LOGS_WAIT
    }
}

/// A joined host, at the end: once its agents are gone, sends their logs
/// and its own to the main host.
pub fn send_logs(cfg: &Config, plan: &Plan, dir: &std::path::Path, streams: &Streams) {
    let names: Vec<String> = plan.local().into_iter().map(node_name::agent).collect();
    let until = Instant::now() + Duration::from_millis(1500);
    while Instant::now() < until {
        let nodes = shared::ipc::node_liveness(cfg, shared::ipc::Cleanup::Leave);
        if names.iter().all(|n| !shared::ipc::is_alive(&nodes, n)) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("logs"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    for f in files {
        let (Some(name), Ok(mut text)) = (f.file_name(), std::fs::read(&f)) else {
            continue;
        };
        text.truncate(wire::MAX_LOG_BYTES);
        let name = name.to_string_lossy().into_owned();
        streams.send(MAIN_HOST, &Packet::Log { name, text });
    }
    streams.send(
        MAIN_HOST,
        &Packet::Log {
            name: String::new(),
            text: Vec::new(),
        },
    );
}

/// Liveness of this host's own agents, announced to the hosts that hear
/// them when they go.
struct Watch {
    alive: BTreeSet<u32>,
    obituaries: Obituaries,
    last: Instant,
}

/// How often the bridge lists its host's nodes when nothing rang.
const WATCH_EVERY: Duration = Duration::from_millis(100);

impl Watch {
    fn new(plan: &Plan) -> Self {
        Self {
            alive: plan.local().into_iter().collect(),
            // On the main host the world removes what the dead left; on a
            // joined one nobody else would.
            obituaries: if plan.is_main() {
                Obituaries::default()
            } else {
                Obituaries::removing_the_dead()
            },
            last: Instant::now(),
        }
    }

    fn due(&self) -> bool {
        self.last.elapsed() >= WATCH_EVERY
    }

    /// Local agents confirmed gone since the last look, each with the
    /// hosts to tell.
    fn gone(&mut self, cfg: &Config, plan: &Plan) -> Vec<(u32, Vec<String>)> {
        self.last = Instant::now();
        let ids: Vec<u32> = self.alive.iter().copied().collect();
        let names: Vec<String> = ids.iter().map(|&i| node_name::agent(i)).collect();
        let gone = self.obituaries.confirm(cfg, &names);
        ids.into_iter()
            .filter(|&i| gone.contains(&node_name::agent(i)))
            .map(|i| {
                self.alive.remove(&i);
                let to = if plan.is_main() {
                    plan.neighbour_hosts(i, &[MAIN_HOST])
                } else {
                    vec![MAIN_HOST.to_string()]
                };
                tracing::info!(agent = i, "local agent gone; telling {to:?}");
                (i, to)
            })
            .collect()
    }
}
