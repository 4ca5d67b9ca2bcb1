//! The world's clock: lock-step (advance only when every live agent has
//! answered the step) or real-time (fixed period, latest command wins).
//!
//! The stepper talks to the other processes only through [`Ports`] and
//! reads the time only from a [`Clock`], so its unit tests (`tests.rs`)
//! drive it with an in-memory fake of both.

use std::collections::BTreeSet;
use std::time::Duration;

use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::RunCommand;
use shared::topic::RECORDER_WINDOW;

use crate::ports::{Arrival, Ports};
use crate::sim::{LastCommand, Sim};
use runtime::clock::Clock;
use runtime::ipc::Wake;

#[cfg(test)]
mod fake;
#[cfg(test)]
mod fuzz_tests;
#[cfg(test)]
mod tests;

use runtime::ipc::{SUSPECT_AFTER, WAIT_SLICE as SLICE};

/// Why the world stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The orchestrator said stop.
    Stopped,
    /// SIGINT/SIGTERM.
    Terminated,
    /// Every agent is gone.
    NoAgents,
}

/// How the stepper paces a run, from the scenario and the command line.
#[derive(Debug, Clone)]
pub struct StepperConfig {
    /// Scan once every this many steps (`[lidar] scan_every`).
    pub scan_every: u32,
    /// Steps after which the world waits for the recorder (process faults).
    pub sync_steps: BTreeSet<u64>,
    /// How many steps the world may run ahead of the recorder (profiling
    /// sets 0, so a run stops at an exact step); at most [`RECORDER_WINDOW`].
    pub window: u64,
    /// Real time: simulated seconds per wall-clock second (`up
    /// --time-scale`; 0.25 ticks every 4 `dt`).
    pub time_scale: f64,
    /// Real time: a command older than this many steps is not flown
    /// (`[realtime] command_timeout_s`, [`crate::failsafe`]).
    pub command_timeout_steps: u64,
}

impl Default for StepperConfig {
    fn default() -> Self {
        Self {
            scan_every: 1,
            sync_steps: BTreeSet::new(),
            window: RECORDER_WINDOW,
            time_scale: 1.0,
            command_timeout_steps: 10,
        }
    }
}

/// Real time: how the ticks kept their schedule, and how old the commands
/// flown were, so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Lateness {
    /// Ticks flown.
    pub ticks: u64,
    /// Ticks later than one period behind their schedule.
    pub late_ticks: u64,
    /// How late the current tick came.
    pub now: Duration,
    /// The latest tick, behind its schedule.
    pub worst: Duration,
    /// Vehicle-steps held on a stale command.
    pub held: u64,
    /// The oldest command flown, steps.
    pub oldest_command: u64,
}

pub struct Stepper<P: Ports, C: Clock> {
    pub sim: Sim,
    pub ports: P,
    clock: C,
    term: Termination,
    scan_every: u64,
    arrivals: Vec<Arrival>,
    /// Commands discarded as unfit (non-finite, future step, wrong id).
    pub bad_commands: u64,
    sync_steps: BTreeSet<u64>,
    /// Newest telemetry step the recorder has received.
    recorded: Option<u64>,
    window: u64,
    time_scale: f64,
    command_timeout_steps: u64,
    /// Real time: every tick's lateness, summed up.
    pub lateness: Lateness,
}

impl<P: Ports, C: Clock> Stepper<P, C> {
    pub fn new(sim: Sim, ports: P, clock: C, term: Termination, config: StepperConfig) -> Self {
        Self {
            sim,
            ports,
            clock,
            term,
            scan_every: config.scan_every as u64,
            arrivals: Vec::new(),
            bad_commands: 0,
            sync_steps: config.sync_steps,
            recorded: None,
            window: config.window,
            time_scale: config.time_scale,
            command_timeout_steps: config.command_timeout_steps,
            lateness: Lateness::default(),
        }
    }

    /// Waits for the orchestrator's start.
    pub fn wait_for_start(&mut self) -> Result<(), Exit> {
        loop {
            match self.ports.control() {
                Some(RunCommand::Start) => return Ok(()),
                Some(RunCommand::Stop) => return Err(Exit::Stopped),
                None => {}
            }
            self.check_signals()?;
            self.ports.wait(SLICE);
        }
    }

    pub fn run(&mut self, clock: ClockMode) -> Exit {
        let result = match clock {
            ClockMode::Lockstep => self.lockstep(),
            ClockMode::Realtime => self.realtime(),
        };
        result.err().unwrap_or(Exit::Stopped)
    }

    fn check_signals(&self) -> Result<(), Exit> {
        if self.term.requested() {
            return Err(Exit::Terminated);
        }
        Ok(())
    }

    fn check_control(&self) -> Result<(), Exit> {
        self.check_signals()?;
        match self.ports.control() {
            Some(RunCommand::Stop) => Err(Exit::Stopped),
            _ => Ok(()),
        }
    }

    fn publish_sensors(&mut self) {
        let with_scan = self.sim.step.is_multiple_of(self.scan_every);
        for i in 0..self.sim.vehicles.len() {
            if self.sim.vehicles[i].live {
                self.ports.publish_sensors(&self.sim, i, with_scan);
            }
        }
    }

    /// Applies the commands that arrived; in lock-step only those that
    /// answer the current step count as answers.
    fn take_commands(&mut self) {
        self.arrivals.clear();
        self.ports.drain_commands(&mut self.arrivals);
        let step = self.sim.step;
        for a in self.arrivals.drain(..) {
            // A command for a step that has not begun, from a vehicle it
            // does not name, or with non-finite numbers is never flown.
            let wrong_id = a.command.id as usize != a.index;
            let stale = self.sim.vehicles[a.index]
                .last_command
                .is_some_and(|r| a.command.stamp.step < r.stamp.step);
            if !a.command.is_sane() || a.command.stamp.step > step || wrong_id || stale {
                self.bad_commands += 1;
                tracing::warn!(agent = a.index, step, "discarded an unfit command");
                continue;
            }
            let v = &mut self.sim.vehicles[a.index];
            if v.crashed || !v.live {
                continue;
            }
            v.command = shared::msg::v3(a.command.velocity);
            v.last_command = Some(LastCommand {
                stamp: a.command.stamp,
                at_ns: a.at_ns,
                lease_steps: a.command.lease_steps.into(),
            });
        }
    }

    fn all_answered(&self) -> bool {
        let step = self.sim.step;
        self.sim
            .vehicles
            .iter()
            .filter(|v| v.live && !v.crashed)
            .all(|v| v.last_command.is_some_and(|r| r.stamp.step == step))
    }

    /// Drops vehicles whose agent node is dead or gone from the lock-step;
    /// their bodies leave the scene, so the survivors neither wait for nor
    /// collide with a vehicle nobody flies (docs/algorithms.md §4 and §7).
    fn drop_dead_agents(&mut self) -> Result<(), Exit> {
        let live: Vec<u32> = self
            .sim
            .vehicles
            .iter()
            .filter(|v| v.live)
            .map(|v| v.id)
            .collect();
        let gone = self.ports.gone(&live);
        for v in self.sim.vehicles.iter_mut().filter(|v| v.live) {
            if gone.contains(&v.id) {
                tracing::warn!(
                    agent = v.id,
                    step = self.sim.step,
                    "agent lost: dropped from lock-step"
                );
                v.live = false;
                v.crashed = true;
                v.command = nalgebra::Vector3::zeros();
            }
        }
        if self.sim.vehicles.iter().all(|v| !v.live) {
            return Err(Exit::NoAgents);
        }
        Ok(())
    }

    fn finish_step(&mut self) {
        let crashed = self.sim.detect_contacts();
        for (id, c) in &crashed {
            tracing::warn!(vehicle = id, contact = ?c, step = self.sim.step, "collision");
        }
        let contacts = self
            .sim
            .vehicles
            .iter()
            .filter(|v| v.contact.is_some())
            .count();
        self.ports.publish_telemetry(
            &self.sim,
            contacts as u32,
            self.bad_commands as u32,
            &self.lateness,
        );
        self.sim.integrate();
    }

    fn lockstep(&mut self) -> Result<(), Exit> {
        loop {
            self.check_control()?;
            // No agent can answer before its state is out.
            self.expect_commands();
            self.publish_sensors();
            self.await_commands()?;
            let step = self.sim.step;
            self.finish_step();
            // At a scheduled process fault the orchestrator acts on this
            // step's telemetry before the next step starts: reproducible.
            let window = if self.sync_steps.contains(&step) {
                0
            } else {
                self.window
            };
            self.await_recorder(step, window)?;
        }
    }

    fn await_commands(&mut self) -> Result<(), Exit> {
        let mut looked = self.clock.now();
        loop {
            self.take_commands();
            if self.all_answered() {
                return Ok(());
            }
            let woke = self.ports.wait(SLICE);
            self.check_control()?;
            // Listing the nodes reads a file per node: only a signalled
            // death, or a peer silent past SUSPECT_AFTER, is worth it (a
            // large swarm's step is slower than a slice; a wait can also
            // return early with nothing).
            if woke == Some(Wake::PeerDied) || self.clock.since(looked) >= SUSPECT_AFTER {
                looked = self.clock.now();
                self.drop_dead_agents()?;
                // Fewer to wait for: the loop re-reads the commands.
                self.expect_commands();
            }
        }
    }

    /// Tells the ports how many commands this step needs: one from every
    /// live vehicle that has not crashed.
    fn expect_commands(&mut self) {
        let need = self
            .sim
            .vehicles
            .iter()
            .filter(|v| v.live && !v.crashed)
            .count();
        self.ports.expect_commands(need as u32);
    }

    /// Keeps the world at most `window` steps ahead of the telemetry the
    /// recorder has received ([`RECORDER_WINDOW`] normally), so its buffers
    /// never overflow and no step goes unrecorded.
    fn await_recorder(&mut self, step: u64, window: u64) -> Result<(), Exit> {
        let mut waiting = false;
        loop {
            self.recorded = self.ports.recorder_progress().or(self.recorded);
            let caught_up = match self.recorded {
                Some(r) => r + window >= step,
                None => window > step,
            };
            if caught_up {
                if waiting {
                    self.ports.await_recorder(false);
                }
                return Ok(());
            }
            if !std::mem::replace(&mut waiting, true) {
                // Say so, then look once more before blocking: progress
                // sent before the recorder saw the flag rang no one.
                self.ports.await_recorder(true);
                continue;
            }
            self.ports.wait(SLICE);
            self.check_control()?;
        }
    }

    /// Real time: every `dt` (over the time scale) the world takes the
    /// newest command of each vehicle, holds those whose command is too old
    /// ([`crate::failsafe`]), integrates and publishes the next states,
    /// waking each agent once. Commands ring no one (the world would wake
    /// once per agent per step); a death does, through iceoryx2's clean-up
    /// of the dead node. Each tick records how late it came.
    fn realtime(&mut self) -> Result<(), Exit> {
        let period = Duration::from_secs_f64(self.sim.dt / self.time_scale);
        let mut next = self.clock.now();
        let mut looked = self.clock.now();
        loop {
            self.check_control()?;
            self.publish_sensors();
            next += period;
            while let Some(left) = next
                .checked_duration_since(self.clock.now())
                .filter(|d| !d.is_zero())
            {
                let woke = self.ports.wait_precisely(left);
                self.check_control()?;
                if woke == Some(Wake::PeerDied) {
                    self.drop_dead_agents()?;
                }
            }
            self.note_lateness(self.clock.since(next), period);
            self.take_commands();
            let ages = self.sim.hold_stale_commands(self.command_timeout_steps);
            self.lateness.held += ages.held;
            self.lateness.oldest_command = self.lateness.oldest_command.max(ages.oldest);
            // An agent silent for a while may have died with nobody to
            // clean it up and ring: listing costs a file read per node, so
            // it is done only then, and once per SUSPECT_AFTER at most. (At
            // once per slice, a 256-vehicle world whose agents lagged under
            // load spent its periods listing, 20 steps in 21 s.)
            let silent = self.silent_agents(period * 4);
            if silent && self.clock.since(looked) >= SUSPECT_AFTER {
                self.drop_dead_agents()?;
                looked = self.clock.now();
            }
            self.finish_step();
            // A world that fell behind does not try to catch up in a burst.
            if self.clock.now() > next + period {
                next = self.clock.now();
            }
        }
    }

    /// Real time: this tick came `late` behind its schedule.
    fn note_lateness(&mut self, late: Duration, period: Duration) {
        let l = &mut self.lateness;
        l.now = late;
        l.ticks += 1;
        l.late_ticks += u64::from(late > period);
        l.worst = l.worst.max(late);
        if late > period {
            tracing::warn!(
                step = self.sim.step,
                late_ms = late.as_secs_f64() * 1e3,
                "tick late"
            );
        }
    }

    /// Real time: whether a live vehicle's last command is older than `for_`
    /// (by the steps it answered).
    fn silent_agents(&self, for_: Duration) -> bool {
        let steps = (for_.as_secs_f64() / self.sim.dt).ceil() as u64;
        let step = self.sim.step;
        self.sim
            .vehicles
            .iter()
            .filter(|v| v.live && !v.crashed)
            .any(|v| {
                v.last_command
                    .map_or(step, |r| step.saturating_sub(r.stamp.step))
                    > steps
            })
    }
}
