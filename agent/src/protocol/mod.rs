//! The agent's step protocol around a [`Method`]: sense, broadcast, hear the
//! neighbours, decide, command — in lock-step or against the wall clock.

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use shared::msg::{Beacon, BeaconFlags, Command, RunCommand, Stamp, VehicleFlags, VehicleState};
use shared::scenario::ClockMode;
use shared::signal::Termination;

use crate::link::{Event, Link};
use crate::method::{Method, Own};
use crate::profile::{self, Profile};
use crate::radio::channel::Channel;
use crate::radio::neighbours::Neighbours;

use shared::ipc::WAIT_SLICE as SLICE;

/// Lock-step: how long a neighbour may keep us waiting before we ask
/// whether its process still lives, unless a death was signalled. Listing
/// the run's nodes costs a file read per node, so a slow step (hundreds of
/// agents on two cores) must not set every agent listing them.
const SUSPECT_AFTER: Duration = Duration::from_secs(1);

/// How the agent's flight ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The orchestrator said stop.
    Stopped,
    /// SIGINT/SIGTERM.
    Terminated,
    /// No sensor data from the vehicle: holding, then exit.
    VehicleLost,
    /// Our vehicle touched something and is down.
    Crashed,
}

pub struct Pilot<'a> {
    pub id: u32,
    pub clock: ClockMode,
    pub scan_every: u64,
    pub has_lidar: bool,
    /// Real time: a neighbour silent this long is lost.
    pub lost_after: Duration,
    /// No state for this long (with the world's node gone) is a lost vehicle.
    pub vehicle_timeout: Duration,
    pub link: &'a mut dyn Link,
    pub method: &'a mut dyn Method,
    pub neighbours: Neighbours,
    pub term: Termination,
    goals: Vec<Vector3<f64>>,
    inbound: Vec<(u32, Beacon)>,
    heard_at: std::collections::BTreeMap<u32, Instant>,
    /// The step being answered.
    now: u64,
    /// What the radio actually sends (scheduled channel faults).
    pub channel: Channel,
    /// Latency histograms, when profiling.
    pub profile: Option<Profile>,
    /// The last beacon sent: repeated with `SIGNING_OFF` on the way out.
    last_beacon: Option<Beacon>,
    /// Real time: a neighbour not heard for this long is late (it missed a
    /// beacon), and worth a liveness check.
    pub late_after: Duration,
    /// Real time: how long after its own beacon an agent waits for its
    /// neighbours' beacons of the step before deciding on what it has.
    pub beacon_round: Duration,
    /// A wait reported a signalled death not yet looked into.
    peer_died: bool,
    /// When the agent last listed the nodes, and whether that listing left
    /// someone unconfirmed.
    looked: Instant,
    unsure: bool,
}

type Flow<T> = Result<T, Outcome>;

impl<'a> Pilot<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        id: u32,
        clock: ClockMode,
        scan_every: u32,
        has_lidar: bool,
        lost_after: Duration,
        link: &'a mut dyn Link,
        method: &'a mut dyn Method,
        neighbours: Neighbours,
        term: Termination,
    ) -> Self {
        Self {
            id,
            clock,
            scan_every: scan_every as u64,
            has_lidar,
            lost_after,
            vehicle_timeout: Duration::from_secs(2),
            link,
            method,
            neighbours,
            term,
            goals: Vec::new(),
            inbound: Vec::new(),
            heard_at: Default::default(),
            now: 0,
            channel: Channel::default(),
            profile: None,
            last_beacon: None,
            late_after: SLICE,
            beacon_round: Duration::ZERO,
            peer_died: false,
            looked: Instant::now(),
            unsure: false,
        }
    }

    /// Waits one slice, noting a signalled death for the next check.
    fn wait(&mut self) -> Event {
        let woke = self.link.wait(SLICE);
        self.peer_died |= woke == Event::PeerDied;
        woke
    }

    /// Which of `suspects` are dead, if a listing is due: after a signalled
    /// death, to confirm the last one, or once per [`SUSPECT_AFTER`] at
    /// most (a listing reads a file per node of the run).
    fn dead_among(&mut self, suspects: &[u32]) -> Vec<u32> {
        let due = self.peer_died || self.unsure || self.looked.elapsed() >= SUSPECT_AFTER;
        if suspects.is_empty() || !due {
            return Vec::new();
        }
        self.peer_died = false;
        self.looked = Instant::now();
        let health = self.link.health(suspects);
        self.unsure = health.unsure;
        health.dead_neighbours
    }

    /// Announces readiness, waits for the mission and the start, then flies
    /// until told to stop or the vehicle is gone.
    pub fn fly(&mut self) -> Outcome {
        self.link.announce_ready();
        let outcome = match self.await_start().and_then(|_| self.steps()) {
            Ok(()) => Outcome::Stopped,
            Err(o) => o,
        };
        self.sign_off();
        outcome
    }

    /// Tells the neighbours this vehicle is leaving, so none of them waits
    /// for it (a crashed vehicle's radio still works; a killed one says
    /// nothing and liveness finds it).
    fn sign_off(&mut self) {
        let Some(mut b) = self.last_beacon else {
            return;
        };
        b.stamp = Stamp::now(self.now);
        b.flags |= BeaconFlags::SIGNING_OFF;
        if let Some(sent) = self.channel.transmit(b) {
            self.link.broadcast(&sent);
        }
    }

    fn check_control(&mut self) -> Flow<()> {
        if self.term.requested() {
            return Err(Outcome::Terminated);
        }
        match self.link.control() {
            Some(RunCommand::Stop) => Err(Outcome::Stopped),
            _ => Ok(()),
        }
    }

    fn await_start(&mut self) -> Flow<()> {
        let mut started = false;
        let waiting = |started: bool, goals: &[Vector3<f64>]| !started || goals.is_empty();
        while waiting(started, &self.goals) {
            if let Some(m) = self.link.mission() {
                self.goals = m.goals().collect();
            }
            if self.term.requested() {
                return Err(Outcome::Terminated);
            }
            match self.link.control() {
                Some(RunCommand::Stop) => return Err(Outcome::Stopped),
                Some(RunCommand::Start) => started = true,
                None => {}
            }
            if waiting(started, &self.goals) {
                self.link.wait(SLICE);
            }
        }
        // Real time: a neighbour's silence counts from the start, not from
        // before it was ever heard.
        let now = Instant::now();
        let expected: Vec<u32> = self.neighbours.expected().collect();
        for j in expected {
            self.heard_at.insert(j, now);
        }
        Ok(())
    }

    fn steps(&mut self) -> Flow<()> {
        let mut last_step = None;
        loop {
            let state = self.await_state(last_step)?;
            last_step = Some(state.stamp.step);
            if state.flags.contains(VehicleFlags::CRASHED) {
                self.now = state.stamp.step;
                tracing::error!(agent = self.id, step = state.stamp.step, "vehicle crashed");
                return Err(Outcome::Crashed);
            }
            self.step(&state)?;
        }
    }

    /// One control step answering `state`.
    fn step(&mut self, state: &VehicleState) -> Flow<()> {
        let own = Own::from_state(state);
        self.now = own.step;
        let scanning = self.has_lidar && own.step.is_multiple_of(self.scan_every);
        let scan_ok = !scanning || self.await_scan(own.step)?;
        // Lock-step: observe(k) sees exactly the neighbours' step k−1
        // beacons (all in since the last step's wait); taking in the step-k
        // ones that happen to be out already would make the observation
        // depend on which neighbour ran first. Real time: the freshest.
        if self.clock == ClockMode::Realtime {
            self.take_beacons();
        }
        let scan = if scan_ok && scanning {
            self.link.last_scan()
        } else {
            None
        };
        let observe_from = shared::clock::monotonic_ns();
        self.method
            .observe(&own, scan, &self.neighbours, &self.goals);
        let observe_ns = shared::clock::monotonic_ns() - observe_from;
        let mut beacon = self.method.beacon(&own);
        beacon.stamp = Stamp::now(own.step);
        beacon.id = self.id;
        beacon.discarded = self.neighbours.discarded as u32;
        if let Some(sent) = self.channel.transmit(beacon) {
            self.link.broadcast(&sent);
        }
        self.last_beacon = Some(beacon);
        self.await_neighbours(own.step)?;
        let decide_from = shared::clock::monotonic_ns();
        // Real time: hold until every neighbour has been heard once (or is
        // lost). Lock-step has waited for every one's slot already.
        let v = if self.clock == ClockMode::Lockstep || self.neighbours.all_heard() {
            self.method.decide(&own, &self.neighbours, &self.goals)
        } else {
            Vector3::zeros()
        };
        let velocity = if shared::msg::all_finite(v.as_slice()) {
            shared::msg::a3(&v)
        } else {
            tracing::error!(
                agent = self.id,
                step = own.step,
                "method gave a non-finite command: holding"
            );
            [0.0; 3]
        };
        self.link.command(&Command {
            stamp: Stamp::now(own.step),
            answers: state.stamp,
            id: self.id,
            _pad: 0,
            velocity,
        });
        if let Some(p) = &mut self.profile {
            let now = shared::clock::monotonic_ns();
            p.compute
                .saturating_record((observe_ns + now.saturating_sub(decide_from)).max(1));
        }
        Ok(())
    }

    /// The next state after `last` (lock-step: exactly the next step).
    fn await_state(&mut self, last: Option<u64>) -> Flow<VehicleState> {
        let silent_since = Instant::now();
        let mut looked = silent_since;
        loop {
            self.check_control()?;
            if let Some(s) = self.link.state()
                && last.is_none_or(|l| s.stamp.step > l)
            {
                if let Some(p) = &mut self.profile {
                    profile::record(&mut p.state, s.stamp.sent_ns, shared::clock::monotonic_ns());
                }
                return Ok(s);
            }
            // The world's death reaches us as the orchestrator's stop, or
            // as a signalled death; only a long silence makes us look.
            let woke = self.wait();
            let long_silence =
                silent_since.elapsed() >= self.vehicle_timeout && looked.elapsed() >= SUSPECT_AFTER;
            if woke == Event::PeerDied || long_silence {
                looked = Instant::now();
                if self.link.health(&[]).vehicle_lost
                    || silent_since.elapsed() > self.vehicle_timeout * 5
                {
                    tracing::error!(
                        agent = self.id,
                        "no sensor data and the world is gone: holding, exiting"
                    );
                    return Err(Outcome::VehicleLost);
                }
            }
        }
    }

    /// Waits for this step's scan; false in real time if none came in time.
    fn await_scan(&mut self, step: u64) -> Flow<bool> {
        let started = Instant::now();
        loop {
            if self.link.poll_scan().is_some_and(|s| s >= step) {
                return Ok(true);
            }
            if self.clock == ClockMode::Realtime && started.elapsed() > SLICE {
                return Ok(false);
            }
            self.check_control()?;
            self.link.wait(SLICE);
        }
    }

    fn take_beacons(&mut self) {
        self.inbound.clear();
        self.link.beacons(&mut self.inbound);
        let now = Instant::now();
        let now_ns = shared::clock::monotonic_ns();
        for (from, b) in self.inbound.drain(..) {
            if let Some(p) = &mut self.profile {
                profile::record(&mut p.beacon, b.stamp.sent_ns, now_ns);
            }
            self.heard_at.insert(from, now);
            self.neighbours.accept(from, b, self.now);
        }
    }

    fn mark_lost(&mut self, ids: &[u32], step: u64, why: &str) {
        for &j in ids {
            if self.neighbours.mark_lost(j) {
                tracing::warn!(agent = self.id, neighbour = j, step, why, "neighbour lost");
            }
        }
    }

    /// Lock-step: every living neighbour's beacon of `step`. Real time: what
    /// has arrived; neighbours silent for `lost_after` are lost.
    fn await_neighbours(&mut self, step: u64) -> Flow<()> {
        if self.clock == ClockMode::Realtime {
            let until = Instant::now() + self.beacon_round;
            loop {
                self.take_beacons();
                let missing = self.neighbours.missing(step);
                let left = until.saturating_duration_since(Instant::now());
                if missing.is_empty() || left.is_zero() {
                    break;
                }
                self.link.wait(left);
            }
            let silent: Vec<u32> = self
                .neighbours
                .expected()
                .filter(|j| {
                    self.heard_at
                        .get(j)
                        .is_none_or(|t| t.elapsed() > self.lost_after)
                })
                .collect();
            self.mark_lost(&silent, step, "beacon silent");
            // A neighbour that missed a beacon may be dead: iceoryx2 knows
            // at once, without waiting for the silence timeout.
            let late: Vec<u32> = self
                .neighbours
                .expected()
                .filter(|j| !self.neighbours.is_lost(*j))
                .filter(|j| {
                    self.heard_at
                        .get(j)
                        .is_some_and(|t| t.elapsed() > self.late_after)
                })
                .collect();
            let dead = self.dead_among(&late);
            self.mark_lost(&dead, step, "node dead");
            return Ok(());
        }
        let waiting_since = Instant::now();
        loop {
            self.take_beacons();
            let missing = self.neighbours.missing(step);
            if missing.is_empty() {
                return Ok(());
            }
            self.check_control()?;
            // Slow is not dead: only a signalled death, or a neighbour that
            // keeps us waiting past SUSPECT_AFTER, is looked into.
            let woke = self.wait();
            let stalled =
                woke == Event::Timeout && (self.unsure || waiting_since.elapsed() >= SUSPECT_AFTER);
            if stalled || self.peer_died {
                let dead = self.dead_among(&missing);
                self.mark_lost(&dead, step, "node dead");
            }
        }
    }
}
