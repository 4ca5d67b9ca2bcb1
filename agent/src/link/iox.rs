//! [`Link`] over iceoryx2: the world's topics for the vehicle, beacon topics
//! for the neighbours, the orchestrator's topics for the mission.

use std::time::Duration;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared::ipc::{self, Doorbell, Inbox, IpcError, Svc, Wake, Wakes};
use shared::msg::{
    Beacon, BeaconFlags, Command, LidarScan, Mission, Ready, RunCommand, RunControl, Stamp,
    VehicleState,
};
use shared::step_board::{Seat, StepBoard};
use shared::topic::{Topics, node_name};

use super::{Event, Health, Link};

pub struct IoxLink {
    cfg: Config,
    id: u32,
    inbox: Inbox,
    state: Subscriber<Svc, VehicleState, ()>,
    scan: Option<Subscriber<Svc, LidarScan, ()>>,
    scan_buf: Box<LidarScan>,
    has_scan: bool,
    command: Publisher<Svc, Command, ()>,
    world: Doorbell,
    beacon: Publisher<Svc, Beacon, ()>,
    neighbours: Vec<Doorbell>,
    beacons: Vec<Subscriber<Svc, Beacon, ()>>,
    neighbour_ids: Vec<u32>,
    obituaries: ipc::Obituaries,
    mission: Subscriber<Svc, Mission, ()>,
    control: Subscriber<Svc, RunControl, ()>,
    ready: Publisher<Svc, Ready, ()>,
    orchestrator: Doorbell,
    /// Lock-step only: who rings whom ([`StepBoard`]). Without it (real
    /// time) every beacon rings every neighbour and every command the world.
    board: Option<StepBoard>,
    // Dropped last: every port above belongs to it.
    _node: Node<Svc>,
}

impl IoxLink {
    /// Opens agent `id`'s ports among the run's topics `t`, hearing
    /// `neighbours`; `lidar`: whether its vehicle has a scanner; `board`:
    /// the run's step board, in lock-step.
    pub fn open(
        cfg: Config,
        t: &Topics,
        id: u32,
        neighbours: &[u32],
        lidar: bool,
        board: Option<StepBoard>,
    ) -> Result<Self, IpcError> {
        let node = ipc::node(&cfg, &node_name::agent(id))?;
        let mut bells = Vec::with_capacity(neighbours.len());
        let mut beacons = Vec::with_capacity(neighbours.len());
        for &j in neighbours {
            // We wake j when our beacon is out, and hear j's beacon.
            bells.push(Doorbell::open(&node, &t.agent_inbox(j))?);
            beacons.push(ipc::subscriber(&node, &t.beacon(j), 4)?);
        }
        Ok(Self {
            inbox: Inbox::open(&node, &t.agent_inbox(id))?,
            state: ipc::subscriber(&node, &t.state(id), 4)?,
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
            obituaries: ipc::Obituaries::default(),
            mission: ipc::subscriber(&node, &t.mission(), 2)?,
            control: ipc::subscriber(&node, &t.control(), 2)?,
            ready: ipc::publisher(&node, &t.ready())?,
            orchestrator: Doorbell::open(&node, &t.orchestrator_inbox())?,
            board,
            cfg,
            id,
            _node: node,
        })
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
        newest(&self.state)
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
        let last = self
            .board
            .as_ref()
            .is_none_or(|b| b.arrive(Seat::World, c.stamp.step));
        if last {
            self.world.ring(Wake::Command);
        }
    }

    fn broadcast(&mut self, b: &Beacon) {
        if let Err(e) = self.beacon.send_copy(*b) {
            tracing::warn!(agent = self.id, "beacon not sent: {e:?}");
        }
        // A sign-off is no step's beacon: everyone hears of it at once.
        let counted = !b.flags.contains(BeaconFlags::SIGNING_OFF);
        for (bell, &j) in self.neighbours.iter().zip(&self.neighbour_ids) {
            let last = match &self.board {
                Some(board) if counted => board.arrive(Seat::Agent(j), b.stamp.step),
                _ => true,
            };
            if last {
                bell.ring(Wake::Beacon);
            }
        }
    }

    fn expect_beacons(&mut self, _step: u64, need: u32) {
        if let Some(board) = &self.board {
            board.expect(Seat::Agent(self.id), need);
        }
    }

    fn beacons(&mut self, out: &mut Vec<(u32, Beacon)>) {
        for (sub, from) in self.beacons.iter().zip(&self.neighbour_ids) {
            while let Ok(Some(s)) = sub.receive() {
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
        let mut names: Vec<String> = neighbours.iter().map(|j| node_name::agent(*j)).collect();
        names.push(node_name::WORLD.to_string());
        let gone = self.obituaries.confirm(&self.cfg, &names);
        Health {
            dead_neighbours: neighbours
                .iter()
                .filter(|j| gone.contains(&node_name::agent(**j)))
                .copied()
                .collect(),
            vehicle_lost: gone.iter().any(|n| n == node_name::WORLD),
            unsure: self.obituaries.has_suspects(),
        }
    }

    fn wait(&mut self, timeout: Duration) -> Event {
        event(self.inbox.wait(timeout))
    }
}

/// The [`Event`] a wait's doorbells make, in the order [`Event`] gives.
fn event(woke: Wakes) -> Event {
    const NAMED: [(Wake, Event); 4] = [
        (Wake::PeerDied, Event::PeerDied),
        (Wake::Control, Event::Control),
        (Wake::Sensor, Event::Sensor),
        (Wake::Beacon, Event::Beacon),
    ];
    match NAMED.iter().find(|(w, _)| woke.contains(*w)) {
        Some((_, e)) => *e,
        None if woke.is_empty() => Event::Timeout,
        // No one rings an agent's inbox with another id; were one to,
        // something arrived all the same: it is named run control, after
        // which the protocol reads everything it waits on.
        None => Event::Control,
    }
}
