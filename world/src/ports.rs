//! What the world's stepper exchanges with the other processes, as a trait
//! ([`Ports`]): it publishes each vehicle's state and scan, receives each
//! agent's command, reports telemetry to the recorder, waits on its inbox and
//! asks which agents are gone. [`IoxPorts`] is the iceoryx2 implementation;
//! the stepper's unit tests drive an in-memory one.

use std::time::Duration;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use runtime::ipc::{self, Doorbell, Feed, Inbox, IpcError, Obituaries, Suspect, Svc, Wake};
use runtime::step_board::{Seat, StepBoard};
use shared::msg::{
    Command, LidarScan, Progress, Ready, RunCommand, RunControl, Stamp, TelemetryHeader,
    VehicleRecord, VehicleState, WORLD_ID,
};
use shared::topic::{Topics, node_name};

use crate::sim::Sim;
use crate::stepper::Lateness;

/// The stepper's side of the step protocol (ARCHITECTURE.md, "Step
/// protocol"): everything it sends, receives and waits for.
pub trait Ports {
    /// The newest run-control command, if any arrived.
    fn control(&self) -> Option<RunCommand>;
    /// Newest step the recorder has stored, if it reported since last asked.
    fn recorder_progress(&self) -> Option<u64>;
    /// Publishes vehicle `i`'s state (and scan, if `with_scan`) and wakes
    /// its agent.
    fn publish_sensors(&mut self, sim: &Sim, i: usize, with_scan: bool);
    /// Every command that arrived since the last call, oldest first per
    /// agent.
    fn drain_commands(&mut self, out: &mut Vec<Arrival>);
    /// Publishes the step's telemetry (with how the ticks kept time so
    /// far) and wakes the recorder.
    fn publish_telemetry(&mut self, sim: &Sim, contacts: u32, bad_commands: u32, late: &Lateness);
    /// Blocks until something arrives or `timeout` passes.
    fn wait(&mut self, timeout: Duration) -> Option<Wake>;
    /// Like [`Ports::wait`], but ends on time (real time's tick): a coarse
    /// wait may oversleep by a share of the period.
    fn wait_precisely(&mut self, timeout: Duration) -> Option<Wake> {
        self.wait(timeout)
    }
    /// Which of `agents` (ids) are confirmed gone: dead or cleaned up.
    fn gone(&mut self, agents: &[u32]) -> Vec<u32>;
    /// Lock-step: the world needs `need` commands of the step it is about
    /// to publish (or, after dropping an agent mid-step, of the current
    /// one, which it then re-reads), so only the last of them wakes it.
    fn expect_commands(&mut self, need: u32);
    /// The world blocks on the recorder (`true`) or no longer does: only
    /// then does the recorder's progress wake it.
    fn await_recorder(&mut self, waiting: bool);
}

/// The world's iceoryx2 ports.
pub struct IoxPorts {
    cfg: Config,
    inbox: Inbox,
    states: Vec<Publisher<Svc, VehicleState, ()>>,
    scans: Vec<Option<Publisher<Svc, LidarScan, ()>>>,
    commands: Vec<Feed<Command>>,
    agents: Vec<Doorbell>,
    orchestrator: Doorbell,
    telemetry: Publisher<Svc, [VehicleRecord], TelemetryHeader>,
    progress: Subscriber<Svc, Progress, ()>,
    control: Subscriber<Svc, RunControl, ()>,
    ready: Publisher<Svc, Ready, ()>,
    /// When each vehicle's state of the current step went out.
    state_sent_ns: Vec<u64>,
    obituaries: Obituaries,
    /// Lock-step only: who rings whom ([`StepBoard`]).
    board: Option<StepBoard>,
    // Dropped last: every port above belongs to it.
    _node: Node<Svc>,
}

/// A command that arrived, with its arrival time.
pub struct Arrival {
    pub index: usize,
    pub command: Command,
    pub at_ns: u64,
}

impl IoxPorts {
    /// Opens the world's ports among the run's topics `t`; `board`: the
    /// run's step board, in lock-step.
    pub fn open(
        cfg: Config,
        t: &Topics,
        sim: &Sim,
        board: Option<StepBoard>,
    ) -> Result<Self, IpcError> {
        let n = sim.vehicles.len();
        let node = ipc::node(&cfg, node_name::WORLD)?;
        let mut states = Vec::with_capacity(n);
        let mut scans = Vec::with_capacity(n);
        let mut commands = Vec::with_capacity(n);
        let mut agents = Vec::with_capacity(n);
        for v in &sim.vehicles {
            states.push(ipc::publisher(&node, &t.state(v.id))?);
            scans.push(if v.has_lidar {
                Some(ipc::publisher(&node, &t.scan(v.id))?)
            } else {
                None
            });
            commands.push(Feed::open(&node, &t.command(v.id), 4)?);
            agents.push(Doorbell::open(&node, &t.agent_inbox(v.id))?);
        }
        Ok(Self {
            inbox: Inbox::open(&node, &t.world_inbox())?,
            orchestrator: Doorbell::open(&node, &t.orchestrator_inbox())?,
            telemetry: ipc::slice_publisher(&node, &t.telemetry(), n)?,
            progress: ipc::subscriber(&node, &t.progress(), 4)?,
            control: ipc::subscriber(&node, &t.control(), 4)?,
            ready: ipc::publisher(&node, &t.ready())?,
            states,
            scans,
            commands,
            agents,
            state_sent_ns: vec![0; n],
            obituaries: Obituaries::removing_the_dead(),
            board,
            cfg,
            _node: node,
        })
    }

    /// Tells the orchestrator the world's ports exist.
    pub fn announce_ready(&self) -> Result<(), IpcError> {
        let r = Ready {
            stamp: Stamp::now(0),
            id: WORLD_ID,
            _pad: 0,
        };
        self.ready.send_copy(r).map_err(|e| IpcError::Service {
            service: "swarmpass/orchestrator/ready".into(),
            reason: format!("{e:?}"),
        })?;
        self.orchestrator.ring(Wake::Ready);
        Ok(())
    }
}

impl Ports for IoxPorts {
    fn control(&self) -> Option<RunCommand> {
        let mut last = None;
        while let Ok(Some(s)) = self.control.receive() {
            last = s.command().or(last);
        }
        last
    }

    fn recorder_progress(&self) -> Option<u64> {
        let mut last = None;
        while let Ok(Some(s)) = self.progress.receive() {
            last = Some(s.stamp.step);
        }
        last
    }

    fn publish_sensors(&mut self, sim: &Sim, i: usize, with_scan: bool) {
        let state = sim.state(i);
        self.state_sent_ns[i] = state.stamp.sent_ns;
        let _ = self.states[i].send_copy(state);
        let scanning = with_scan && self.scans[i].is_some();
        if !scanning {
            self.agents[i].ring(Wake::Sensor);
        }
        if scanning && let Some(p) = &self.scans[i] {
            // The rays are cast straight into the loaned shared-memory
            // sample: no copy of the 8 KiB scan on its way to the agent.
            match p.loan() {
                Ok(mut sample) => {
                    sim.scan(i, &mut sample);
                    let _ = sample.send();
                }
                Err(e) => tracing::warn!(vehicle = i, step = sim.step, "scan not loaned: {e:?}"),
            }
            // One wake-up for state and scan: a scanning agent waits for
            // both anyway.
            self.agents[i].ring(Wake::Sensor);
        }
    }

    fn drain_commands(&mut self, out: &mut Vec<Arrival>) {
        for (index, feed) in self.commands.iter().enumerate() {
            while let Ok(Some(s)) = feed.subscriber.receive() {
                out.push(Arrival {
                    index,
                    command: *s,
                    at_ns: shared::clock::monotonic_ns(),
                });
            }
        }
    }

    fn publish_telemetry(&mut self, sim: &Sim, contacts: u32, bad_commands: u32, late: &Lateness) {
        let ns = |d: Duration| d.as_nanos().min(u64::MAX as u128) as u64;
        let narrow = |n: u64| n.min(u32::MAX as u64) as u32;
        let n = sim.vehicles.len();
        let Ok(sample) = self.telemetry.loan_slice_uninit(n) else {
            tracing::warn!(step = sim.step, "telemetry sample could not be loaned");
            return;
        };
        let mut sample = sample.write_from_fn(|i| VehicleRecord {
            state_sent_ns: self.state_sent_ns[i],
            ..sim.record(i)
        });
        *sample.user_header_mut() = TelemetryHeader {
            stamp: Stamp::now(sim.step),
            t: sim.t(),
            vehicles: n as u32,
            contacts,
            bad_commands,
            late_ticks: narrow(late.late_ticks),
            late_ns: ns(late.now),
            worst_late_ns: ns(late.worst),
            held_vehicle_steps: late.held,
            oldest_command_age: narrow(late.oldest_command),
            _pad: 0,
        };
        let _ = sample.send();
        self.orchestrator.ring(Wake::Telemetry);
    }

    fn wait(&mut self, timeout: Duration) -> Option<Wake> {
        self.inbox.wait(timeout).most_urgent()
    }

    fn wait_precisely(&mut self, timeout: Duration) -> Option<Wake> {
        self.inbox.wait_precisely(timeout).most_urgent()
    }

    fn expect_commands(&mut self, need: u32) {
        if let Some(board) = &self.board {
            board.expect(Seat::World, need);
        }
    }

    fn await_recorder(&mut self, waiting: bool) {
        if let Some(board) = &self.board {
            board.await_recorder(waiting);
        }
    }

    /// An agent whose command topic lost its publisher is gone for certain
    /// (it closed its node, or died and was cleaned up). Otherwise lists the
    /// nodes (removing what the dead left, which rings `PeerDied` in the dead
    /// node's neighbours' inboxes); a node must be missing from two listings
    /// in a row to count as gone.
    fn gone(&mut self, agents: &[u32]) -> Vec<u32> {
        // An agent's command topic is the world's feed from it.
        let suspects: Vec<Suspect<u32>> = agents
            .iter()
            .map(|&id| Suspect {
                key: id,
                node: node_name::agent(id),
                orphaned: self.commands.get(id as usize).is_some_and(Feed::orphaned),
            })
            .collect();
        self.obituaries.gone(&self.cfg, &suspects)
    }
}
