//! [`Link`] over iceoryx2: the world's topics for the vehicle, beacon topics
//! for the neighbours, the orchestrator's topics for the mission.

use std::time::Duration;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use runtime::ipc::{self, Doorbell, Feed, Inbox, IpcError, Svc, Wake};
use runtime::ringing::Ringing;
use shared::msg::{
    Beacon, Command, LidarScan, Mission, Ready, RunCommand, RunControl, Stamp, VehicleState,
};
use shared::topic::{Topics, node_name};

use super::{Health, Link};

pub struct IoxLink {
    id: u32,
    inbox: Inbox,
    state: Feed<VehicleState>,
    scan: Option<Subscriber<Svc, LidarScan, ()>>,
    scan_buf: Box<LidarScan>,
    has_scan: bool,
    command: Publisher<Svc, Command, ()>,
    world: Doorbell,
    beacon: Publisher<Svc, Beacon, ()>,
    neighbours: Vec<Doorbell>,
    beacons: Vec<Feed<Beacon>>,
    neighbour_ids: Vec<u32>,
    mission: Subscriber<Svc, Mission, ()>,
    control: Subscriber<Svc, RunControl, ()>,
    ready: Publisher<Svc, Ready, ()>,
    orchestrator: Doorbell,
    ringing: Ringing,
    // Dropped last: every port above belongs to it.
    _node: Node<Svc>,
}

impl IoxLink {
    /// Opens agent `id`'s ports among the run's topics `t`, hearing
    /// `neighbours`; `lidar`: whether its vehicle has a scanner; `ringing`:
    /// whom its beacons and commands wake.
    pub fn open(
        cfg: Config,
        t: &Topics,
        id: u32,
        neighbours: &[u32],
        lidar: bool,
        ringing: Ringing,
    ) -> Result<Self, IpcError> {
        let node = ipc::node(&cfg, &node_name::agent(id))?;
        let mut bells = Vec::with_capacity(neighbours.len());
        let mut beacons = Vec::with_capacity(neighbours.len());
        for &j in neighbours {
            // We wake j when our beacon is out, and hear j's beacon.
            bells.push(Doorbell::open(&node, &t.agent_inbox(j))?);
            beacons.push(Feed::open(&node, &t.beacon(j), 4)?);
        }
        Ok(Self {
            inbox: Inbox::open(&node, &t.agent_inbox(id))?,
            state: Feed::open(&node, &t.state(id), 4)?,
            scan: if lidar {
                Some(ipc::subscriber(&node, &t.scan(id), 4)?)
            } else {
                None
            },
            scan_buf: Box::default(),
            has_scan: false,
            command: ipc::publisher(&node, &t.command(id))?,
            world: Doorbell::open(&node, &t.world_inbox())?,
            beacon: ipc::publisher(&node, &t.beacon(id))?,
            neighbours: bells,
            beacons,
            neighbour_ids: neighbours.to_vec(),
            mission: ipc::subscriber(&node, &t.mission(), 2)?,
            control: ipc::subscriber(&node, &t.control(), 2)?,
            ready: ipc::publisher(&node, &t.ready())?,
            orchestrator: Doorbell::open(&node, &t.orchestrator_inbox())?,
            ringing,
            id,
            _node: node,
        })
    }
}

impl IoxLink {
    fn beacon_feed(&self, j: u32) -> Option<&Feed<Beacon>> {
        let at = self.neighbour_ids.iter().position(|&n| n == j)?;
        self.beacons.get(at)
    }
}

fn newest<T: Copy + std::fmt::Debug + ZeroCopySend>(sub: &Subscriber<Svc, T, ()>) -> Option<T> {
    let mut last = None;
    while let Ok(Some(s)) = sub.receive() {
        last = Some(*s);
    }
    last
}

impl Link for IoxLink {
    fn state(&mut self) -> Option<VehicleState> {
        newest(&self.state.subscriber)
    }

    fn poll_scan(&mut self) -> Option<u64> {
        let sub = self.scan.as_ref()?;
        while let Ok(Some(s)) = sub.receive() {
            *self.scan_buf = *s;
            self.has_scan = true;
        }
        self.has_scan.then_some(self.scan_buf.stamp.step)
    }

    fn last_scan(&self) -> Option<&LidarScan> {
        self.has_scan.then_some(&*self.scan_buf)
    }

    fn command(&mut self, c: &Command) {
        if let Err(e) = self.command.send_copy(*c) {
            tracing::warn!(agent = self.id, "command not sent: {e:?}");
        }
        self.ringing.after_command(c.stamp.step, &self.world);
    }

    fn broadcast(&mut self, b: &Beacon) {
        if let Err(e) = self.beacon.send_copy(*b) {
            tracing::warn!(agent = self.id, "beacon not sent: {e:?}");
        }
        let bells = self.neighbour_ids.iter().copied().zip(&self.neighbours);
        self.ringing.after_beacon(b, bells);
    }

    fn expect_beacons(&mut self, _step: u64, need: u32) {
        self.ringing.expect_beacons(self.id, need);
    }

    fn beacons(&mut self, out: &mut Vec<(u32, Beacon)>) {
        for (sub, from) in self.beacons.iter().zip(&self.neighbour_ids) {
            while let Ok(Some(s)) = sub.subscriber.receive() {
                out.push((*from, *s));
            }
        }
    }

    fn mission(&mut self) -> Option<Mission> {
        newest(&self.mission)
    }

    fn control(&mut self) -> Option<RunCommand> {
        let mut last = None;
        while let Ok(Some(s)) = self.control.receive() {
            last = s.command().or(last);
        }
        last
    }

    fn announce_ready(&mut self) {
        let r = Ready {
            stamp: Stamp::now(0),
            id: self.id,
            _pad: 0,
        };
        if let Err(e) = self.ready.send_copy(r) {
            tracing::warn!(agent = self.id, "ready not sent: {e:?}");
        }
        self.orchestrator.ring(Wake::Ready);
    }

    fn health(&mut self, neighbours: &[u32]) -> Health {
        // A neighbour's beacon topic, and the world's state topic for this
        // vehicle, are this agent's feeds from them: a feed with no
        // publisher left belongs to a process that is gone (it closed its
        // node, or died and was cleaned up: on the main host by the
        // orchestrator's death watch, elsewhere by the host's bridge). Read
        // from shared memory, one counter per feed; the agent never lists
        // the run's nodes, which costs a file read per node.
        Health {
            dead_neighbours: neighbours
                .iter()
                .copied()
                .filter(|&j| self.beacon_feed(j).is_some_and(Feed::orphaned))
                .collect(),
            vehicle_lost: self.state.orphaned(),
        }
    }

    fn wait(&mut self, timeout: Duration) -> Option<Wake> {
        self.inbox.wait(timeout).most_urgent()
    }
}
