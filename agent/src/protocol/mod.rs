//! The agent's step protocol around a [`Method`]: sense, broadcast, hear the
//! neighbours, decide, command — in lock-step (`lockstep.rs`) or against the
//! clock (`realtime.rs`). It reads the world only through a [`Link`], whose
//! waits return the most urgent [`Wake`], and time only through a [`Clock`], so its
//! unit tests fly it on a fake link and a fake clock.

pub(crate) mod fitness;
#[cfg(test)]
mod fuzz_tests;
mod lockstep;
mod realtime;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use model::scenario::Scenario;
use nalgebra::Vector3;
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{Beacon, BeaconFlags, Command, RunCommand, Stamp, VehicleFlags, VehicleState};

use crate::link::Link;
use crate::profile::{self, Profile};
use crate::radio::channel::Channel;
use model::failsafe::{self, Guarded, Staleness};
use model::method::{Method, Own};
use model::neighbours::Neighbours;
use runtime::clock::Clock;
use runtime::ipc::Wake;

use runtime::ipc::{SUSPECT_AFTER, WAIT_SLICE as SLICE};

/// Lock-step: how long one wait blocks. Every event that matters in
/// lock-step rings (a state, the step's last beacon, run control, a
/// death), so the timeout only paces the liveness checks; at a
/// [`WAIT_SLICE`](SLICE) an agent of a 1024-vehicle swarm, whose step takes
/// about 120 ms, woke twice per step for nothing.
const LOCKSTEP_WAIT: Duration = Duration::from_millis(250);

/// How the agent's flight ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    /// The orchestrator said stop.
    Stopped,
    /// SIGINT/SIGTERM.
    Terminated,
    /// No sensor data from the vehicle: holding, then exit.
    VehicleLost,
    /// Our vehicle touched something and is down.
    Crashed,
}

/// Everything a [`Pilot`] is told before it flies.
#[derive(Debug, Clone)]
pub struct PilotConfig {
    pub id: u32,
    pub mode: ClockMode,
    /// A scan is awaited every this many steps (with a LiDAR).
    pub scan_every: u64,
    pub has_lidar: bool,
    /// Who this agent hears, by the communication graph.
    pub neighbours: Vec<u32>,
    /// The largest attribute number a sane beacon carries.
    pub max_attribute: u32,
    /// No state for this long is worth asking whether the world is gone
    /// (its state topic orphaned); a world that lives is only late.
    pub vehicle_timeout: Duration,
    /// Real time: when a neighbour's beacon is too old to steer by
    /// (`[realtime] stale_after_s`).
    pub staleness: Staleness,
    /// Real time: how long after its own beacon an agent waits for its
    /// neighbours' beacons of the step (woken by the last of them), or
    /// `None` to decide at once on the freshest it holds, one wake-up a
    /// step. Containment waits: its replicated virtual leader and its
    /// judgement of the formation want the step's beacons, and without them
    /// it converges too slowly to pass (the hexagon does not).
    pub beacon_round: Option<Duration>,
    /// The control period on the wall clock: the scenario's `dt`, over the
    /// time scale in real time.
    pub period: Duration,
    /// Real time: a neighbour not heard for this long is late (it missed a
    /// beacon), and worth a liveness check.
    pub late_after: Duration,
    /// What the radio actually sends (scheduled channel faults).
    pub channel: Channel,
    /// Whether to keep latency histograms.
    pub profile: bool,
    /// Neighbours flying on another host: their stamps are another clock's,
    /// so their beacons are left out of the beacon hop.
    pub other_clocks: Vec<u32>,
}

impl PilotConfig {
    /// Vehicle `id`'s settings in `scenario`, flown on `mode`, hearing
    /// `neighbours` (its row of [`model::scenario::NeighbourGraph`]).
    pub fn new(scenario: &Scenario, id: u32, mode: ClockMode, neighbours: Vec<u32>) -> Self {
        let dt = scenario.dt;
        Self {
            id,
            mode,
            scan_every: scenario.lidar.scan_every as u64,
            has_lidar: scenario.has_lidar(id),
            neighbours,
            max_attribute: scenario.vehicles.len() as u32,
            vehicle_timeout: Duration::from_secs(2),
            staleness: Staleness::of(scenario),
            beacon_round: (scenario.method.traits().beacon_round)
                .then(|| Duration::from_secs_f64(dt / 4.0).min(Duration::from_millis(20))),
            period: Duration::from_secs_f64(dt),
            // Late: a whole beacon period missed, beyond the step's own jitter.
            late_after: Duration::from_secs_f64(2.0 * dt).max(SLICE),
            channel: Channel::new(scenario.channel_faults(id), mode),
            profile: false,
            other_clocks: (0..scenario.vehicles.len() as u32)
                .filter(|&j| scenario.host_of(j) != scenario.host_of(id))
                .collect(),
        }
    }

    /// The same on a wall clock that runs `scale` times as fast as the
    /// simulated one (`up --time-scale`: 0.25 ticks every 4 `dt`): every
    /// wall-clock wait stretches with the period.
    pub fn time_scaled(self, scale: f64) -> Self {
        let stretch = |d: Duration| d.div_f64(scale);
        Self {
            period: stretch(self.period),
            beacon_round: self.beacon_round.map(stretch),
            late_after: stretch(self.late_after),
            vehicle_timeout: stretch(self.vehicle_timeout),
            ..self
        }
    }
}

pub struct Pilot<'a> {
    cfg: PilotConfig,
    link: &'a mut dyn Link,
    method: &'a mut dyn Method,
    clock: &'a dyn Clock,
    term: Termination,
    pub neighbours: Neighbours,
    /// Latency histograms, when profiling.
    pub profile: Option<Profile>,
    goals: Vec<Vector3<f64>>,
    inbound: Vec<(u32, Beacon)>,
    heard_at: BTreeMap<u32, Instant>,
    /// The step being answered.
    now: u64,
    /// The last beacon sent: repeated with `SIGNING_OFF` on the way out.
    last_beacon: Option<Beacon>,
    /// A wait reported a signalled death not yet looked into.
    peer_died: bool,
    /// Real time: when a signalled death was first heard of that no look
    /// has found yet.
    death_heard: Option<Instant>,
    /// When the agent last asked who is gone.
    looked: Instant,
    /// Real time: decisions the stale-beacon guard changed, and the step
    /// it last said so in the log.
    pub guarded: u64,
    guard_logged: Option<u64>,
    /// The vehicle's states and scans discarded as unfit.
    pub unfit: fitness::Unfit,
}

type Flow<T> = Result<T, Ending>;

impl<'a> Pilot<'a> {
    pub fn new(
        cfg: PilotConfig,
        link: &'a mut dyn Link,
        method: &'a mut dyn Method,
        clock: &'a dyn Clock,
        term: Termination,
    ) -> Self {
        Self {
            neighbours: Neighbours::new(cfg.neighbours.iter().copied(), cfg.max_attribute),
            profile: cfg.profile.then(Profile::default),
            cfg,
            link,
            method,
            term,
            goals: Vec::new(),
            inbound: Vec::new(),
            heard_at: BTreeMap::new(),
            now: 0,
            last_beacon: None,
            peer_died: false,
            death_heard: None,
            looked: clock.now(),
            clock,
            guarded: 0,
            guard_logged: None,
            unfit: fitness::Unfit::default(),
        }
    }

    /// Waits one slice (real time: a period at least, so that a tick is
    /// what wakes it), noting a signalled death for the next check.
    fn wait(&mut self) -> Option<Wake> {
        let slice = match self.cfg.mode {
            ClockMode::Lockstep => LOCKSTEP_WAIT,
            ClockMode::Realtime => SLICE.max(2 * self.cfg.period),
        };
        let event = self.link.wait(slice);
        if event == Some(Wake::PeerDied) {
            self.peer_died = true;
            self.death_heard.get_or_insert(self.clock.now());
        }
        event
    }

    /// A signalled death no look found: looks again at the next step, for
    /// [`SUSPECT_AFTER`] at most.
    fn recheck_death(&mut self) {
        match self.death_heard {
            Some(t) if self.clock.since(t) < SUSPECT_AFTER => self.peer_died = true,
            _ => self.death_heard = None,
        }
    }

    /// Which of `suspects` are dead, if a look is due: after a signalled
    /// death, or once per [`SUSPECT_AFTER`]. A look reads one counter in
    /// shared memory per suspect ([`Link::health`]): O(1) per neighbour,
    /// whatever the swarm's size.
    fn dead_among(&mut self, suspects: &[u32]) -> Vec<u32> {
        let due = self.peer_died || self.clock.since(self.looked) >= SUSPECT_AFTER;
        if suspects.is_empty() || !due {
            return Vec::new();
        }
        self.peer_died = false;
        self.looked = self.clock.now();
        self.link.health(suspects).dead_neighbours
    }

    /// Announces readiness, waits for the mission and the start, then flies
    /// until told to stop or the vehicle is gone.
    pub fn fly(&mut self) -> Ending {
        if self.cfg.mode == ClockMode::Lockstep || self.cfg.beacon_round.is_some() {
            // Nobody sends a beacon before every process is ready.
            self.expect_beacons(0);
        }
        self.link.announce_ready();
        let ending = match self.await_start().and_then(|_| self.steps()) {
            Ok(()) => Ending::Stopped,
            Err(e) => e,
        };
        self.sign_off();
        ending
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
        if let Some(sent) = self.cfg.channel.transmit(b).frame {
            self.link.broadcast(&sent);
        }
    }

    fn check_control(&mut self) -> Flow<()> {
        if self.term.requested() {
            return Err(Ending::Terminated);
        }
        match self.link.control() {
            Some(RunCommand::Stop) => Err(Ending::Stopped),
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
                return Err(Ending::Terminated);
            }
            match self.link.control() {
                Some(RunCommand::Stop) => return Err(Ending::Stopped),
                Some(RunCommand::Start) => started = true,
                None => {}
            }
            if waiting(started, &self.goals) {
                // Whatever rang, the loop reads the mission and run control.
                self.link.wait(SLICE);
            }
        }
        // Real time: a neighbour's silence counts from the start, not from
        // before it was ever heard.
        let now = self.clock.now();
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
                tracing::error!(
                    agent = self.cfg.id,
                    step = state.stamp.step,
                    "vehicle crashed"
                );
                return Err(Ending::Crashed);
            }
            self.step(&state)?;
        }
    }

    /// One control step answering `state`.
    fn step(&mut self, state: &VehicleState) -> Flow<()> {
        let own = Own::from_state(state);
        self.now = own.step;
        let scanning = self.cfg.has_lidar && own.step.is_multiple_of(self.cfg.scan_every);
        let scan_ok = !scanning || self.await_scan(own.step)?;
        // Lock-step: observe(k) sees exactly the neighbours' step k−1
        // beacons (all in since the last step's wait); taking in the step-k
        // ones that happen to be out already would make the observation
        // depend on which neighbour ran first. Real time: the freshest.
        if self.cfg.mode == ClockMode::Realtime {
            self.take_beacons();
        }
        let scan = if scan_ok && scanning {
            self.unfit.scan(self.cfg.id, self.link.last_scan())
        } else {
            None
        };
        let observe_from = shared::clock::monotonic_ns();
        self.method
            .observe(&own, scan, &self.neighbours, &self.goals);
        let observe_ns = shared::clock::monotonic_ns() - observe_from;
        let mut beacon = self.method.beacon(&own);
        beacon.stamp = Stamp::now(own.step);
        beacon.id = self.cfg.id;
        beacon.discarded = self.neighbours.discarded as u32;
        let sent = self.cfg.channel.transmit(beacon);
        if let Some(frame) = sent.frame {
            self.link.broadcast(&frame);
        }
        if !sent.intact {
            self.method.beacon_lost(own.step);
        }
        self.last_beacon = Some(beacon);
        match self.cfg.mode {
            ClockMode::Lockstep => self.lockstep_round(own.step)?,
            ClockMode::Realtime => self.realtime_round(own.step),
        }
        let decide_from = shared::clock::monotonic_ns();
        // Real time: hold until every neighbour has been heard once (or is
        // lost). Lock-step has waited for every one's slot already.
        let v = match self.cfg.mode {
            ClockMode::Lockstep => self.method.decide(&own, &self.neighbours, &self.goals),
            ClockMode::Realtime if self.neighbours.all_heard() => {
                let v = self.method.decide(&own, &self.neighbours, &self.goals);
                if self.method.keeps_clear_of_stale() {
                    v
                } else {
                    self.guard(&own, v)
                }
            }
            ClockMode::Realtime => Vector3::zeros(),
        };
        self.send_command(&own, state, &v);
        if let Some(p) = &mut self.profile {
            let now = shared::clock::monotonic_ns();
            p.compute
                .saturating_record((observe_ns + now.saturating_sub(decide_from)).max(1));
        }
        Ok(())
    }

    /// Real time: the method's command `v`, unless stale inputs make it
    /// unsafe ([`failsafe::guard`]).
    fn guard(&mut self, own: &Own, v: Vector3<f64>) -> Vector3<f64> {
        let g = failsafe::guard(
            &own.position,
            own.step,
            &v,
            self.neighbours.alive(),
            &self.cfg.staleness,
        );
        if g != Guarded::AsDecided {
            self.guarded += 1;
            // Once per stretch of guarded steps, not every step.
            if self.guard_logged.is_none_or(|s| s + 1 < own.step) {
                tracing::warn!(agent = self.cfg.id, step = own.step, what = ?g, "stale inputs: guarding the command");
            }
            self.guard_logged = Some(own.step);
        }
        g.command(v)
    }

    /// How many steps past `own`'s state command `v` may be flown blind
    /// ([`failsafe::lease`]).
    fn lease(&self, own: &Own, v: &Vector3<f64>) -> u64 {
        match self.cfg.mode {
            // Nothing is flown late in lock-step: no lease is needed.
            ClockMode::Lockstep => self.cfg.staleness.command_timeout_steps,
            ClockMode::Realtime => failsafe::lease(
                &own.position,
                own.step,
                v,
                self.neighbours.alive(),
                &self.cfg.staleness,
            ),
        }
    }

    /// Sends velocity `v` answering `state` (`own`, as the method saw it),
    /// or a hover if `v` is not finite, leased for what is sent.
    fn send_command(&mut self, own: &Own, state: &VehicleState, v: &Vector3<f64>) {
        let step = state.stamp.step;
        let velocity = if shared::msg::all_finite(v.as_slice()) {
            *v
        } else {
            tracing::error!(
                agent = self.cfg.id,
                step,
                "method gave a non-finite command: holding"
            );
            Vector3::zeros()
        };
        let lease = self.lease(own, &velocity);
        self.link.command(&Command {
            stamp: Stamp::now(step),
            answers: state.stamp,
            id: self.cfg.id,
            lease_steps: u32::try_from(lease).unwrap_or(u32::MAX),
            velocity: shared::msg::a3(&velocity),
        });
    }

    /// The next state after `last` (lock-step: exactly the next step).
    fn await_state(&mut self, last: Option<u64>) -> Flow<VehicleState> {
        let silent_since = self.clock.now();
        let mut looked = silent_since;
        loop {
            self.check_control()?;
            if let Some(s) = self
                .link
                .state()
                .and_then(|s| self.unfit.state(self.cfg.id, s))
                && last.is_none_or(|l| s.stamp.step > l)
            {
                if let Some(p) = &mut self.profile {
                    profile::record(&mut p.state, s.stamp.sent_ns, shared::clock::monotonic_ns());
                }
                return Ok(s);
            }
            // The world's death reaches us as the orchestrator's stop, or
            // as a signalled death that orphans our state topic. A world
            // that lives is late, never gone: we hold (no command) and wait.
            let look = match self.wait() {
                Some(Wake::PeerDied) => true,
                _ => {
                    self.clock.since(silent_since) >= self.cfg.vehicle_timeout
                        && self.clock.since(looked) >= SUSPECT_AFTER
                }
            };
            if look {
                looked = self.clock.now();
                if self.link.health(&[]).vehicle_lost {
                    tracing::error!(
                        agent = self.cfg.id,
                        "no sensor data and the world is gone: holding, exiting"
                    );
                    return Err(Ending::VehicleLost);
                }
                if self.clock.since(silent_since) >= self.cfg.vehicle_timeout {
                    tracing::warn!(
                        agent = self.cfg.id,
                        silent_s = self.clock.since(silent_since).as_secs_f64(),
                        "no state from the world, which lives: waiting"
                    );
                }
            }
        }
    }

    /// Waits for this step's scan; false in real time if none came in time.
    fn await_scan(&mut self, step: u64) -> Flow<bool> {
        let started = self.clock.now();
        loop {
            if self.link.poll_scan().is_some_and(|s| s >= step) {
                return Ok(true);
            }
            if self.cfg.mode == ClockMode::Realtime && self.clock.since(started) > SLICE {
                return Ok(false);
            }
            self.check_control()?;
            // Whatever rang, the loop reads the scan and run control.
            self.link.wait(SLICE);
        }
    }

    fn take_beacons(&mut self) {
        self.inbound.clear();
        self.link.beacons(&mut self.inbound);
        let now = self.clock.now();
        let now_ns = shared::clock::monotonic_ns();
        for (from, b) in self.inbound.drain(..) {
            if let Some(p) = &mut self.profile
                && !self.cfg.other_clocks.contains(&from)
            {
                profile::record(&mut p.beacon, b.stamp.sent_ns, now_ns);
            }
            self.heard_at.insert(from, now);
            self.neighbours.accept(from, b, self.now);
        }
    }

    fn mark_lost(&mut self, ids: &[u32], step: u64, why: &str) {
        for &j in ids {
            if self.neighbours.mark_lost(j) {
                tracing::warn!(
                    agent = self.cfg.id,
                    neighbour = j,
                    step,
                    why,
                    "neighbour lost"
                );
            }
        }
    }
}
