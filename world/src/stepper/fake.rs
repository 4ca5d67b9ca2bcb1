//! An in-memory [`Ports`] for the stepper's tests: scripted agents answer
//! the states the stepper publishes, and every wait advances a
//! [`FakeClock`] by the time it would have taken.

use std::collections::VecDeque;
use std::time::Duration;

use shared::msg::{Command, RunCommand, Stamp};

use crate::ports::{Arrival, Ports};
use crate::sim::Sim;
use crate::stepper::Lateness;
use runtime::clock::FakeClock;
use runtime::ipc::Wake;

/// Makes the forged commands of (step, vehicle).
pub(super) type Forger = Box<dyn FnMut(u64, usize) -> Vec<Arrival>>;

/// How one scripted agent answers the state of step k.
pub(super) struct ScriptedAgent {
    /// The velocity setpoints it sends for step k (several: the last one is
    /// the newest; none: it stays silent that step).
    pub answer: Box<dyn FnMut(u64) -> Vec<[f64; 3]>>,
    /// Waits of the stepper before an answer arrives (0: at once).
    pub delay_waits: usize,
    /// From this step on its process is dead: it answers nothing and a
    /// liveness check finds it gone.
    pub dies_at: Option<u64>,
}

impl ScriptedAgent {
    /// Answers every step with `velocity`, at once.
    pub(super) fn steady(velocity: [f64; 3]) -> Self {
        Self {
            answer: Box::new(move |_| vec![velocity]),
            delay_waits: 0,
            dies_at: None,
        }
    }
}

/// What the stepper's telemetry said at one step.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Sent {
    pub step: u64,
    /// Every vehicle's position, as integrated up to this step.
    pub positions: Vec<[f64; 3]>,
    /// Every vehicle's command at this step (what it flies to the next).
    pub commands: Vec<[f64; 3]>,
    pub live: Vec<bool>,
    /// Which vehicles hold on a stale command.
    pub failsafe: Vec<bool>,
    /// How late the tick came, ns.
    pub late_ns: u64,
}

pub(super) struct FakePorts {
    pub agents: Vec<ScriptedAgent>,
    pub clock: FakeClock,
    /// A stop is published once this many telemetry samples went out.
    pub stop_after: usize,
    /// Every telemetry sample, in order.
    pub telemetry: Vec<Sent>,
    /// How many waits the stepper made.
    pub waits: usize,
    /// How many times the stepper asked who is gone (a node listing on
    /// the real ports: a file read per node of the run).
    pub listings: usize,
    /// Each [`Ports::expect_commands`]: the commands needed.
    pub expected: Vec<u32>,
    /// Messages nobody fit sends, put in flight on (step, vehicle) before
    /// that vehicle's own answers (a neighbour's garbage, a forger's).
    pub forged: Option<Forger>,
    /// The world itself is held this long while publishing the states of
    /// that step (descheduled on a loaded machine).
    pub held_at: Option<(u64, Duration)>,
    /// Commands on their way: (waits left, arrival).
    in_flight: VecDeque<(usize, Arrival)>,
    step: u64,
}

impl FakePorts {
    pub(super) fn new(agents: Vec<ScriptedAgent>, clock: FakeClock, stop_after: usize) -> Self {
        Self {
            agents,
            clock,
            stop_after,
            telemetry: Vec::new(),
            waits: 0,
            listings: 0,
            expected: Vec::new(),
            forged: None,
            held_at: None,
            in_flight: VecDeque::new(),
            step: 0,
        }
    }

    fn dead(&self, id: u32) -> bool {
        self.agents[id as usize]
            .dies_at
            .is_some_and(|at| self.step >= at)
    }
}

impl Ports for FakePorts {
    fn control(&self) -> Option<RunCommand> {
        (self.telemetry.len() >= self.stop_after).then_some(RunCommand::Stop)
    }

    fn recorder_progress(&self) -> Option<u64> {
        self.telemetry.last().map(|t| t.step)
    }

    fn publish_sensors(&mut self, sim: &Sim, i: usize, _with_scan: bool) {
        self.step = sim.step;
        if let Some((step, d)) = self.held_at
            && step == sim.step
            && i == 0
        {
            self.clock.advance(d);
        }
        if self.dead(i as u32) {
            return;
        }
        if let Some(forge) = &mut self.forged {
            for a in forge(sim.step, i) {
                self.in_flight.push_back((0, a));
            }
        }
        let agent = &mut self.agents[i];
        for velocity in (agent.answer)(sim.step) {
            let command = Command {
                stamp: Stamp::now(sim.step),
                id: i as u32,
                velocity,
                // No lease of its own: as long as the world's timeout.
                lease_steps: u32::MAX,
                ..Default::default()
            };
            let arrival = Arrival {
                index: i,
                command,
                at_ns: 0,
            };
            self.in_flight.push_back((agent.delay_waits, arrival));
        }
    }

    fn drain_commands(&mut self, out: &mut Vec<Arrival>) {
        let (due, later): (VecDeque<_>, VecDeque<_>) =
            self.in_flight.drain(..).partition(|(left, _)| *left == 0);
        self.in_flight = later;
        out.extend(due.into_iter().map(|(_, a)| a));
    }

    fn publish_telemetry(
        &mut self,
        sim: &Sim,
        _contacts: u32,
        _bad_commands: u32,
        late: &Lateness,
    ) {
        let v3 = |v: nalgebra::Vector3<f64>| [v.x, v.y, v.z];
        self.telemetry.push(Sent {
            step: sim.step,
            positions: sim
                .vehicles
                .iter()
                .map(|v| v3(v.body().position()))
                .collect(),
            commands: sim.vehicles.iter().map(|v| v3(v.command)).collect(),
            live: sim.vehicles.iter().map(|v| v.live).collect(),
            failsafe: sim.vehicles.iter().map(|v| v.failsafe).collect(),
            late_ns: late.now.as_nanos() as u64,
        });
    }

    /// Something due arrives a millisecond into the wait; otherwise the
    /// whole timeout passes (at least a microsecond: no wait is free).
    fn wait(&mut self, timeout: Duration) -> Option<Wake> {
        self.waits += 1;
        for (left, _) in self.in_flight.iter_mut() {
            *left = left.saturating_sub(1);
        }
        if self.in_flight.iter().any(|(left, _)| *left == 0) {
            self.clock.advance(timeout.min(Duration::from_millis(1)));
            Some(Wake::Command)
        } else {
            self.clock.advance(timeout.max(Duration::from_micros(1)));
            None
        }
    }

    fn expect_commands(&mut self, need: u32) {
        self.expected.push(need);
    }

    fn await_recorder(&mut self, _waiting: bool) {}

    fn gone(&mut self, agents: &[u32]) -> Vec<u32> {
        self.listings += 1;
        agents.iter().copied().filter(|&id| self.dead(id)).collect()
    }
}
