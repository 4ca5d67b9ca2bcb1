//! The bridge's two sides at work. The inbound side (the caller's thread)
//! takes every other host's frames in stream order and publishes them
//! here. The outbound side (a thread of its own, since iceoryx2 ports stay
//! in the thread that made them) waits on the stood-in processes' inboxes
//! and sends what local processes published for remote ones. Both watch
//! for losses: a local agent gone (node liveness) is announced to the other
//! hosts, and a remote host that lapses loses all its agents here.

mod records;
mod watch;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use iceoryx2::prelude::*;
use model::scenario::MAIN_HOST;
use runtime::ipc::{Svc, WAIT_SLICE, Wake};
use runtime::ringing::Ringing;
use runtime::signal::Termination;
use runtime::step_board::StepBoard;
use shared::clock::ClockMode;
use shared::msg::RunCommand;
use shared::wire::{self, Packet};

use self::records::{Logs, StepNote};
use self::watch::Watch;
use crate::error::BridgeError;
use crate::inbound::Inbound;
use crate::outbound::{Inboxes, Taps};
use crate::placement::VehiclePlacement;
use crate::streams::Streams;
use crate::transport::{Delivery, HostTransport, Inlet};

/// The outbound side's look-again period in real time.
const REALTIME_SLICE: Duration = Duration::from_millis(1);

/// This host's iceoryx2: its configuration, and its prefix (each host has
/// its own).
pub struct LocalIpc {
    pub cfg: Config,
    pub prefix: String,
}

/// Which end of the run this bridge serves, and what it keeps there.
pub enum Side {
    /// The main host: its run directory's `hosts/` (who stopped or was
    /// lost), and with `up --profile` where the remote hops go.
    Main {
        hosts_dir: PathBuf,
        profile: Option<PathBuf>,
    },
    /// A joined host: where it keeps the step it flies (for `orchestrator
    /// ls` there and the faults `join` injects there).
    Joined { step_file: PathBuf },
}

/// One host's bridge between its iceoryx2 processes and the other hosts.
pub struct Relay<'a> {
    plan: &'a VehiclePlacement,
    transport: &'a dyn HostTransport,
    streams: Streams,
    ipc: LocalIpc,
    clock: ClockMode,
    side: Side,
    term: Termination,
    stop: AtomicBool,
}

impl<'a> Relay<'a> {
    /// The relay of `plan`'s host over `transport`, with a stream to every
    /// peer (through the scenario's bad radio in real time).
    pub fn new(
        plan: &'a VehiclePlacement,
        transport: &'a dyn HostTransport,
        ipc: LocalIpc,
        clock: ClockMode,
        side: Side,
        term: Termination,
    ) -> Result<Self, BridgeError> {
        let radio = plan.radio.filter(|_| clock == ClockMode::Realtime);
        if plan.radio.is_some() && radio.is_none() {
            // Lock-step loses nothing and waits for everything: a delay
            // would only slow it.
            tracing::warn!(
                "[network] radio applies in real time only; lock-step flies the link as it is"
            );
        }
        Ok(Self {
            streams: Streams::declare(transport, &plan.me, &plan.peers(), radio)?,
            plan,
            transport,
            ipc,
            clock,
            side,
            term,
            stop: AtomicBool::new(false),
        })
    }

    fn hosts_dir(&self) -> Option<&Path> {
        match &self.side {
            Side::Main { hosts_dir, .. } => Some(hosts_dir),
            Side::Joined { .. } => None,
        }
    }

    fn profile(&self) -> Option<&Path> {
        match &self.side {
            Side::Main { profile, .. } => profile.as_deref(),
            Side::Joined { .. } => None,
        }
    }

    fn step_file(&self) -> Option<&Path> {
        match &self.side {
            Side::Joined { step_file } => Some(step_file),
            Side::Main { .. } => None,
        }
    }

    /// Whom what arrives from other hosts rings here: the agents' own rule.
    fn ringing(&self) -> Result<Ringing, BridgeError> {
        let vehicles = self.plan.hosts.len();
        let (round, prefix) = (self.plan.beacon_round, &self.ipc.prefix);
        Ok(Ringing::open(self.clock, round, prefix, vehicles)?)
    }

    /// The step board, where this host's agents count arrivals: always in
    /// lock-step, in real time for a beacon round's beacons only (as
    /// [`Ringing`] counts them).
    fn board(&self) -> Result<Option<StepBoard>, BridgeError> {
        let counted = self.clock == ClockMode::Lockstep || self.plan.beacon_round;
        let vehicles = self.plan.hosts.len();
        Ok(counted
            .then(|| StepBoard::open(&self.ipc.prefix, vehicles))
            .transpose()?)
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

    /// Waits up to `timeout` until `host` takes this host's frames.
    pub fn await_peer(&self, host: &str, timeout: Duration) -> Result<(), BridgeError> {
        self.streams.await_peer(host, timeout)
    }

    /// Runs both sides until the run stops (or this process is told to);
    /// `ready` is called once every port exists.
    pub fn run(&self, ready: impl FnOnce() -> Result<(), BridgeError>) -> Result<(), BridgeError> {
        let mut inbound = Inbound::open(&self.ipc.cfg, self.plan, self.ringing()?)?;
        inbound.end_to_end = self.profile().map(|_| crate::ping::histogram());
        let step = inbound.step.clone();
        let (opened_tx, opened) = mpsc::channel::<()>();
        std::thread::scope(|s| -> Result<(), BridgeError> {
            let out = s.spawn(move || {
                let r = self.outbound(step, &opened_tx);
                if r.is_err() {
                    self.stop.store(true, Ordering::SeqCst);
                }
                r
            });
            // No word: the outbound side ended before its ports existed,
            // and says why below.
            let result = match opened.recv() {
                Ok(()) => ready().and_then(|()| self.inbound(&mut inbound)),
                Err(_) => Ok(()),
            };
            self.stop.store(true, Ordering::SeqCst);
            let out = out
                .join()
                .map_err(|_| BridgeError::Gone("the outbound side"))?;
            result.and(out)
        })?;
        if let (Some(dir), Some(h)) = (self.profile(), &inbound.end_to_end) {
            crate::ping::write(h, &dir.join("remote.hdr"))?;
        }
        Ok(())
    }

    fn inbound(&self, inbound: &mut Inbound) -> Result<(), BridgeError> {
        let mut inlet = self.transport.inlet()?;
        let mut next_seq: BTreeMap<String, u64> = BTreeMap::new();
        let mut lost: BTreeSet<String> = BTreeSet::new();
        let mut logs = Logs::default();
        let mut step = StepNote::default();
        while !self.term.requested()
            && !logs.finished(self.stop.load(Ordering::SeqCst), self.plan, &lost)
        {
            if let Some(d) = inlet.next(WAIT_SLICE)? {
                match self.take(inbound, &d, &mut next_seq)? {
                    Packet::Log { name, text } => {
                        logs.keep(self.hosts_dir(), &d.from, &name, &text);
                    }
                    Packet::State(s) => step.note(self.step_file(), s.stamp.step),
                    _ => {}
                }
            }
            self.hosts_lapsed(inlet.as_mut(), inbound, &mut lost);
        }
        Ok(())
    }

    fn hosts_lapsed(
        &self,
        inlet: &mut dyn Inlet,
        inbound: &mut Inbound,
        lost: &mut BTreeSet<String>,
    ) {
        for host in inlet.lapsed() {
            if host != self.plan.me && lost.insert(host.clone()) {
                self.host_lost(inbound, &host);
            }
        }
    }

    /// One frame, published here; returns it.
    fn take(
        &self,
        inbound: &mut Inbound,
        d: &Delivery,
        next_seq: &mut BTreeMap<String, u64>,
    ) -> Result<Packet, BridgeError> {
        let from = d.from.as_str();
        let e = wire::decode(&d.bytes).map_err(|source| BridgeError::Frame {
            host: from.to_string(),
            source,
        })?;
        let expected = next_seq.entry(from.to_string()).or_insert(0);
        if e.seq != *expected {
            let gap = BridgeError::OutOfSequence {
                host: from.to_string(),
                got: e.seq,
                expected: *expected,
            };
            if self.clock == ClockMode::Lockstep {
                return Err(gap);
            }
            tracing::warn!("{gap}");
        }
        *expected = e.seq + 1;
        inbound.deliver(&e.frame);
        self.pass_on(from, &e.frame);
        Ok(e.frame)
    }

    /// What a frame from host `from` makes this host tell the others.
    fn pass_on(&self, from: &str, frame: &Packet) {
        match frame {
            // The main host relays beacons between two other hosts.
            Packet::Beacon(b) if self.plan.is_main() => {
                for host in self.plan.neighbour_hosts(b.id, &[MAIN_HOST, from]) {
                    self.streams.send(&host, frame);
                }
            }
            Packet::Lost(j) if self.plan.is_main() => {
                for host in self.plan.neighbour_hosts(*j, &[MAIN_HOST, from]) {
                    self.streams.send(&host, frame);
                }
            }
            Packet::Control(c) if c.command() == Some(RunCommand::Stop) => {
                if self.plan.is_main() {
                    self.stopped_by(from, frame);
                }
                self.stop.store(true, Ordering::SeqCst);
            }
            _ => {}
        }
    }

    /// The main host: host `from` was told to end (Ctrl-C or a signal
    /// there) and sent `stop`: `up` reads `hosts/<from>.stopped` and ends
    /// the run; the other hosts hear the stop at once.
    fn stopped_by(&self, from: &str, stop: &Packet) {
        tracing::warn!(host = from, "host {from} stops the run");
        if let Some(dir) = self.hosts_dir() {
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

    /// Says what the radio lost on each stream (the bridge's log).
    pub fn report(&self) {
        self.streams.report();
    }

    /// A joined host, at the end: once its agents are gone, sends their
    /// logs (in `<dir>/logs/`) and its own to the main host.
    pub fn send_logs(&self, dir: &Path) {
        records::send_logs(&self.ipc.cfg, self.plan, dir, &self.streams);
    }

    fn host_lost(&self, inbound: &mut Inbound, host: &str) {
        tracing::warn!(host, "host lost: its bridge's lease lapsed");
        if host == MAIN_HOST {
            inbound.lose_main();
            self.stop.store(true, Ordering::SeqCst);
            return;
        }
        if let Some(dir) = self.hosts_dir() {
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

    fn outbound(&self, step: Arc<AtomicU64>, opened: &mpsc::Sender<()>) -> Result<(), BridgeError> {
        let node = crate::outbound::node(&self.ipc.cfg)?;
        let inboxes = Inboxes::open(&node, self.plan)?;
        let mut taps = Taps::open(&node, self.plan, self.board()?, step)?;
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .map_err(|e| BridgeError::iceoryx("waitset", e))?;
        let _guards = inboxes
            .0
            .iter()
            .map(|(_, i)| ws.attach_notification(i.listener()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| BridgeError::iceoryx("waitset", e))?;
        let _ = opened.send(());
        let mut watch = Watch::new(self.plan);
        while !self.term.requested() && !self.stop.load(Ordering::SeqCst) {
            let slice = self.outbound_slice();
            ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, slice)
                .map_err(|e| BridgeError::iceoryx("waitset", e))?;
            let rung = inboxes.take();
            let peer_died = rung.iter().any(|(_, w)| w.contains(Wake::PeerDied));
            self.send_what_crosses(&mut taps, &inboxes, rung);
            if peer_died || watch.due() {
                for (j, to) in watch.gone(&self.ipc.cfg, self.plan) {
                    for host in to {
                        self.streams.send(&host, &Packet::Lost(j));
                    }
                }
            }
        }
        Ok(())
    }

    /// Sends what the wake-ups `rung` brought, and what came meanwhile
    /// while the step moved on.
    fn send_what_crosses(
        &self,
        taps: &mut Taps,
        inboxes: &Inboxes,
        mut rung: Vec<(crate::outbound::Owner, runtime::ipc::Wakes)>,
    ) {
        loop {
            taps.expect_next();
            let before = taps.step.load(Ordering::SeqCst);
            for o in taps.gather(&crate::outbound::sensed(&rung)) {
                let stop =
                    matches!(&o.frame, Packet::Control(c) if c.command() == Some(RunCommand::Stop));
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
    }
}

#[cfg(test)]
mod tests;
