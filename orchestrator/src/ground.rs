//! The orchestrator's iceoryx2 ports: it publishes the mission and run
//! control, and listens to telemetry and beacons to record the flight.

use runtime::step_board::StepBoard;
use std::time::Duration;

use anyhow::Result;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use runtime::ipc::{self, Doorbell, Inbox, Svc, Wake};
use shared::msg::{
    Beacon, LidarScan, Mission, Progress, Ready, RunCommand, RunControl, Stamp, TelemetryHeader,
    VehicleRecord,
};
use shared::topic::{Topics, node_name};

pub struct Ground {
    pub inbox: Inbox,
    mission: Publisher<Svc, Mission, ()>,
    control: Publisher<Svc, RunControl, ()>,
    progress: Publisher<Svc, Progress, ()>,
    ready: Subscriber<Svc, Ready, ()>,
    telemetry: Subscriber<Svc, [VehicleRecord], TelemetryHeader>,
    beacons: Vec<Subscriber<Svc, Beacon, ()>>,
    /// LiDAR scans, only when recording (`subscribe_scans`).
    scans: Option<Vec<Subscriber<Svc, LidarScan, ()>>>,
    bells: Vec<Doorbell>,
    world: Doorbell,
    topics: Topics,
    board: StepBoard,
    _node: Node<Svc>,
}

/// One step's telemetry, copied out of shared memory.
pub struct Frame {
    pub header: TelemetryHeader,
    pub records: Vec<VehicleRecord>,
}

impl Ground {
    pub fn open(cfg: Config, t: Topics, board: StepBoard) -> Result<Self> {
        let vehicles = t.vehicles;
        let node = ipc::node(&cfg, node_name::ORCHESTRATOR)?;
        let ids = 0..vehicles as u32;
        Ok(Self {
            inbox: Inbox::open(&node, &t.orchestrator_inbox())?,
            mission: ipc::publisher(&node, &t.mission())?,
            control: ipc::publisher(&node, &t.control())?,
            progress: ipc::publisher(&node, &t.progress())?,
            ready: ipc::subscriber(&node, &t.ready(), 2)?,
            telemetry: ipc::slice_subscriber(&node, &t.telemetry(), usize::MAX)?,
            beacons: ids
                .clone()
                .map(|i| ipc::subscriber(&node, &t.beacon(i), usize::MAX))
                .collect::<Result<_, _>>()?,
            scans: None,
            bells: ids
                .map(|i| Doorbell::open(&node, &t.agent_inbox(i)))
                .collect::<Result<_, _>>()?,
            world: Doorbell::open(&node, &t.world_inbox())?,
            topics: t,
            board,
            _node: node,
        })
    }

    fn ring_all(&self) {
        self.world.ring(Wake::Control);
        for b in &self.bells {
            b.ring(Wake::Control);
        }
    }

    pub fn publish_mission(&self, m: Mission) -> Result<()> {
        self.mission
            .send_copy(m)
            .map_err(|e| anyhow::anyhow!("publishing the mission: {e:?}"))?;
        self.ring_all();
        Ok(())
    }

    pub fn publish_control(&self, c: RunCommand) {
        if let Err(e) = self.control.send_copy(RunControl::new(c)) {
            tracing::warn!("run control {c:?} not sent: {e:?}");
        }
        self.ring_all();
    }

    /// Tells the world the recorder has stored `step`; wakes it only if it
    /// blocks on the recorder (lock-step: otherwise it reads the progress
    /// when it next looks).
    pub fn publish_progress(&self, step: u64) {
        let _ = self.progress.send_copy(Progress {
            stamp: Stamp::now(step),
        });
        if self.board.world_awaits_recorder() {
            self.world.ring(Wake::Progress);
        }
    }

    /// Ids of the processes that said they are ready since the last call.
    pub fn ready(&self, out: &mut Vec<u32>) {
        while let Ok(Some(r)) = self.ready.receive() {
            out.push(r.id);
        }
    }

    /// The next telemetry frame, if one is waiting.
    pub fn telemetry(&self) -> Option<Frame> {
        let s = self.telemetry.receive().ok()??;
        Some(Frame {
            header: *s.user_header(),
            records: s.payload().to_vec(),
        })
    }

    pub fn beacons(&self, mut sink: impl FnMut(Beacon)) {
        for sub in &self.beacons {
            while let Ok(Some(b)) = sub.receive() {
                sink(*b);
            }
        }
    }

    /// Subscribes to the scans of vehicles `ids` (for `up --record`); call
    /// before the world starts.
    pub fn subscribe_scans(&mut self, ids: impl IntoIterator<Item = u32>) -> Result<()> {
        let t = self.topics;
        self.scans = Some(
            ids.into_iter()
                .map(|i| ipc::subscriber(&self._node, &t.scan(i), usize::MAX))
                .collect::<Result<_, _>>()?,
        );
        Ok(())
    }

    /// Every scan waiting, oldest first per vehicle (none unless subscribed).
    pub fn scans(&self, mut sink: impl FnMut(&LidarScan)) {
        for sub in self.scans.iter().flatten() {
            while let Ok(Some(s)) = sub.receive() {
                sink(&s);
            }
        }
    }

    pub fn wait(&self, d: Duration) -> ipc::Wakes {
        self.inbox.wait(d)
    }
}
