//! The world's iceoryx2 ports: it publishes each vehicle's state and scan,
//! receives each agent's command, and reports telemetry to the recorder.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared::ipc::{self, Doorbell, Inbox, IpcError, Svc, Wake};
use shared::msg::{
    Command, LidarScan, Progress, Ready, RunCommand, RunControl, Stamp, TelemetryHeader,
    VehicleRecord, VehicleState, WORLD_ID,
};
use shared::topic::{Topics, node_name};

use crate::sim::Sim;

pub struct Ports {
    pub cfg: Config,
    pub inbox: Inbox,
    states: Vec<Publisher<Svc, VehicleState, ()>>,
    scans: Vec<Option<Publisher<Svc, LidarScan, ()>>>,
    commands: Vec<Subscriber<Svc, Command, ()>>,
    agents: Vec<Doorbell>,
    orchestrator: Doorbell,
    telemetry: Publisher<Svc, [VehicleRecord], TelemetryHeader>,
    progress: Subscriber<Svc, Progress, ()>,
    control: Subscriber<Svc, RunControl, ()>,
    ready: Publisher<Svc, Ready, ()>,
    /// When each vehicle's state of the current step went out.
    state_sent_ns: Vec<u64>,
    // Dropped last: every port above belongs to it.
    _node: Node<Svc>,
}

/// A command that arrived, with its arrival time.
pub struct Arrival {
    pub index: usize,
    pub command: Command,
    pub at_ns: u64,
}

impl Ports {
    pub fn open(cfg: Config, sim: &Sim) -> Result<Self, IpcError> {
        let n = sim.vehicles.len();
        let t = Topics::new(n);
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
            commands.push(ipc::subscriber(&node, &t.command(v.id), 4)?);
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

    /// The newest run-control command, if any arrived.
    pub fn control(&self) -> Option<RunCommand> {
        let mut last = None;
        while let Ok(Some(s)) = self.control.receive() {
            last = s.command().or(last);
        }
        last
    }

    /// Newest step the recorder has stored.
    pub fn recorder_progress(&self) -> Option<u64> {
        let mut last = None;
        while let Ok(Some(s)) = self.progress.receive() {
            last = Some(s.stamp.step);
        }
        last
    }

    /// Publishes vehicle `i`'s state (and scan, if `with_scan`) and wakes its
    /// agent.
    pub fn publish_sensors(&mut self, sim: &Sim, i: usize, with_scan: bool) {
        let state = sim.state(i);
        self.state_sent_ns[i] = state.stamp.sent_ns;
        let _ = self.states[i].send_copy(state);
        // Wake the agent for the state at once: it may start while the
        // world still casts this vehicle's rays.
        self.agents[i].ring(Wake::Sensor);
        if with_scan && let Some(p) = &self.scans[i] {
            // The rays are cast straight into the loaned shared-memory
            // sample: no copy of the 8 KiB scan on its way to the agent.
            match p.loan() {
                Ok(mut sample) => {
                    sim.scan(i, &mut sample);
                    let _ = sample.send();
                }
                Err(e) => tracing::warn!(vehicle = i, step = sim.step, "scan not loaned: {e:?}"),
            }
            self.agents[i].ring(Wake::Sensor);
        }
    }

    /// Every command waiting in the subscribers, oldest first per agent.
    pub fn drain_commands(&self, out: &mut Vec<Arrival>) {
        for (index, sub) in self.commands.iter().enumerate() {
            while let Ok(Some(s)) = sub.receive() {
                out.push(Arrival {
                    index,
                    command: *s,
                    at_ns: shared::clock::monotonic_ns(),
                });
            }
        }
    }

    /// Publishes the step's telemetry and wakes the recorder.
    pub fn publish_telemetry(&self, sim: &Sim, contacts: u32, bad_commands: u32) {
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
            _pad: 0,
        };
        let _ = sample.send();
        self.orchestrator.ring(Wake::Telemetry);
    }
}
