//! The world's clock: lock-step (advance only when every live agent has
//! answered the step) or real-time (fixed period, latest command wins).

use std::time::{Duration, Instant};

use shared::ipc::{self, Wake};
use shared::msg::RunCommand;
use shared::scenario::ClockMode;
use shared::signal::Termination;
use shared::topic::{RECORDER_WINDOW, node_name};

use crate::ports::{Arrival, Ports};
use crate::sim::Sim;

use shared::ipc::WAIT_SLICE as SLICE;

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

pub struct Stepper {
    pub sim: Sim,
    pub ports: Ports,
    pub term: Termination,
    scan_every: u64,
    arrivals: Vec<Arrival>,
    /// Commands discarded as unfit (non-finite, future step, wrong id).
    pub bad_commands: u64,
    /// Steps after which the world waits for the recorder (process faults).
    sync_steps: std::collections::BTreeSet<u64>,
    /// Newest telemetry step the recorder has received.
    recorded: Option<u64>,
    /// How many steps the world may run ahead of the recorder (profiling
    /// sets 0, so a run stops at an exact step).
    pub window: u64,
    obituaries: ipc::Obituaries,
}

impl Stepper {
    pub fn new(
        sim: Sim,
        ports: Ports,
        term: Termination,
        scan_every: u32,
        sync_steps: std::collections::BTreeSet<u64>,
    ) -> Self {
        Self {
            sim,
            ports,
            term,
            scan_every: scan_every as u64,
            arrivals: Vec::new(),
            bad_commands: 0,
            sync_steps,
            recorded: None,
            window: RECORDER_WINDOW,
            obituaries: ipc::Obituaries::removing_the_dead(),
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
            self.ports.inbox.wait(SLICE);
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
            if !a.command.is_sane() || a.command.stamp.step > step || wrong_id {
                self.bad_commands += 1;
                tracing::warn!(agent = a.index, step, "discarded an unfit command");
                continue;
            }
            let v = &mut self.sim.vehicles[a.index];
            if v.crashed || !v.live {
                continue;
            }
            v.command = shared::msg::v3(a.command.velocity);
            v.last_command = Some((a.command.stamp, a.at_ns));
        }
    }

    fn all_answered(&self) -> bool {
        let step = self.sim.step;
        self.sim
            .vehicles
            .iter()
            .filter(|v| v.live && !v.crashed)
            .all(|v| v.last_command.is_some_and(|(s, _)| s.step == step))
    }

    /// Drops vehicles whose agent node is dead or gone from the lock-step;
    /// their bodies leave the scene (SPEC §7: leader loss).
    fn drop_dead_agents(&mut self) -> Result<(), Exit> {
        let names: Vec<String> = self
            .sim
            .vehicles
            .iter()
            .filter(|v| v.live)
            .map(|v| node_name::agent(v.id))
            .collect();
        let gone = self.obituaries.confirm(&self.ports.cfg, &names);
        for v in self.sim.vehicles.iter_mut().filter(|v| v.live) {
            if gone.contains(&node_name::agent(v.id)) {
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
        self.ports
            .publish_telemetry(&self.sim, contacts as u32, self.bad_commands as u32);
        self.sim.integrate();
    }

    fn lockstep(&mut self) -> Result<(), Exit> {
        loop {
            self.check_control()?;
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
        let mut looked = Instant::now();
        loop {
            self.take_commands();
            if self.all_answered() {
                return Ok(());
            }
            let woke = self.ports.inbox.wait(SLICE);
            self.check_control()?;
            // Listing the nodes reads a file per node: only a signalled
            // death or a whole slice without every answer is worth it (a
            // wait can also return early with nothing).
            if woke.contains(Wake::PeerDied) || looked.elapsed() >= SLICE {
                looked = Instant::now();
                self.drop_dead_agents()?;
            }
        }
    }

    /// Keeps the world at most `window` steps ahead of the telemetry the
    /// recorder has received ([`RECORDER_WINDOW`] normally), so its buffers
    /// never overflow and no step goes unrecorded.
    fn await_recorder(&mut self, step: u64, window: u64) -> Result<(), Exit> {
        loop {
            self.recorded = self.ports.recorder_progress().or(self.recorded);
            let caught_up = match self.recorded {
                Some(r) => r + window >= step,
                None => window > step,
            };
            if caught_up {
                return Ok(());
            }
            self.ports.inbox.wait(SLICE);
            self.check_control()?;
        }
    }

    fn realtime(&mut self) -> Result<(), Exit> {
        let period = Duration::from_secs_f64(self.sim.dt);
        let mut next = Instant::now();
        let mut last_liveness = Instant::now();
        loop {
            self.check_control()?;
            self.publish_sensors();
            next += period;
            while let Some(left) = next.checked_duration_since(Instant::now()) {
                let woke = self.ports.inbox.wait(left);
                self.take_commands();
                self.check_control()?;
                if woke.contains(Wake::PeerDied) {
                    self.drop_dead_agents()?;
                }
            }
            if last_liveness.elapsed() > SLICE * 2 {
                self.drop_dead_agents()?;
                last_liveness = Instant::now();
            }
            self.finish_step();
            // A world that fell behind does not try to catch up in a burst.
            if Instant::now() > next + period {
                next = Instant::now();
            }
        }
    }
}
