//! What local processes publish for remote ones, gathered and sent to the
//! hosts that need it. The bridge owns the step-board seats of the processes
//! it stands in for and keeps each one's need one above its arrivals, so
//! that every arrival wakes it; it drains in the reverse of publication
//! order and sends in publication order, so that a frame never overtakes
//! one it depends on.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::Result;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared::ipc::{self, Inbox, Svc, Wake, Wakes};
use shared::msg::{Beacon, Command, LidarScan, Mission, Ready, RunControl, VehicleState};
use shared::step_board::{Seat, StepBoard};
use shared::topic::node_name;
use shared::wire::Packet;

use crate::plan::Plan;

/// Whose inbox a listener of this bridge listens to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    World,
    Orchestrator,
    Agent(u32),
}

/// The inboxes of the processes stood in for here, each rung as it would
/// be for the process itself.
pub struct Inboxes(pub Vec<(Owner, Inbox)>);

impl Inboxes {
    pub fn open(node: &Node<Svc>, plan: &Plan) -> Result<Self> {
        let t = &plan.topics;
        let mut v = Vec::new();
        for j in plan.proxied() {
            v.push((Owner::Agent(j), Inbox::open(node, &t.agent_inbox(j))?));
        }
        if !plan.is_main() {
            v.push((Owner::World, Inbox::open(node, &t.world_inbox())?));
            v.push((
                Owner::Orchestrator,
                Inbox::open(node, &t.orchestrator_inbox())?,
            ));
        }
        Ok(Self(v))
    }

    /// What rang each inbox since the last look.
    pub fn take(&self) -> Vec<(Owner, Wakes)> {
        self.0.iter().map(|(o, i)| (*o, i.take())).collect()
    }
}

/// A frame to send, where, and its place in publication order.
pub struct Outgoing {
    pub to: Vec<String>,
    pub frame: Packet,
    sent_ns: u64,
    /// Within one instant: a scan before the state it comes with.
    rank: u8,
}

/// Subscribers to what crosses from this host.
pub struct Taps {
    states: BTreeMap<u32, Subscriber<Svc, VehicleState, ()>>,
    scans: BTreeMap<u32, Subscriber<Svc, LidarScan, ()>>,
    beacons: BTreeMap<u32, Subscriber<Svc, Beacon, ()>>,
    commands: BTreeMap<u32, Subscriber<Svc, Command, ()>>,
    ready: Option<Subscriber<Svc, Ready, ()>>,
    mission: Option<Subscriber<Svc, Mission, ()>>,
    control: Option<Subscriber<Svc, RunControl, ()>>,
    /// Seats this bridge owns: those of the processes it stands in for.
    seats: Vec<Seat>,
    board: Option<StepBoard>,
    /// Newest step whose states went out (main) or came in (a joined
    /// host's inbound side writes it).
    pub step: Arc<AtomicU64>,
    /// Who hears each local agent's beacons elsewhere.
    beacon_hosts: BTreeMap<u32, Vec<String>>,
    hosts: Vec<String>,
    peers: Vec<String>,
}

const BUF: usize = 16;

impl Taps {
    pub fn open(
        node: &Node<Svc>,
        plan: &Plan,
        board: Option<StepBoard>,
        step: Arc<AtomicU64>,
    ) -> Result<Self> {
        let t = &plan.topics;
        let main = plan.is_main();
        let (mut states, mut scans, mut beacons, mut commands) = (
            BTreeMap::new(),
            BTreeMap::new(),
            BTreeMap::new(),
            BTreeMap::new(),
        );
        let mut beacon_hosts = BTreeMap::new();
        let mut seats = Vec::new();
        for j in plan.proxied() {
            seats.push(Seat::Agent(j));
            if main {
                states.insert(j, ipc::subscriber(node, &t.state(j), BUF)?);
                if plan.lidar[j as usize] {
                    scans.insert(j, ipc::subscriber(node, &t.scan(j), BUF)?);
                }
            }
        }
        for i in plan.local() {
            // The main host's recorder hears every beacon; the main host
            // sends a beacon only where a neighbour flies.
            let hosts = if main {
                plan.neighbour_hosts(i, &[&plan.me])
            } else {
                vec![shared::scenario::MAIN_HOST.to_string()]
            };
            if !hosts.is_empty() {
                beacons.insert(i, ipc::subscriber(node, &t.beacon(i), BUF)?);
                beacon_hosts.insert(i, hosts);
            }
            if !main {
                commands.insert(i, ipc::subscriber(node, &t.command(i), BUF)?);
            }
        }
        if !main {
            seats.push(Seat::World);
        }
        Ok(Self {
            states,
            scans,
            beacons,
            commands,
            ready: (!main)
                .then(|| ipc::subscriber(node, &t.ready(), 2))
                .transpose()?,
            mission: main
                .then(|| ipc::subscriber(node, &t.mission(), 2))
                .transpose()?,
            control: main
                .then(|| ipc::subscriber(node, &t.control(), 2))
                .transpose()?,
            seats,
            board,
            step,
            beacon_hosts,
            hosts: plan.hosts.clone(),
            peers: plan.peers(),
        })
    }

    /// Sets the need of every seat this bridge owns one above its arrivals
    /// of the current step, so that the next arrival rings; re-reads a
    /// seat whose count moved meanwhile.
    pub fn expect_next(&self) {
        let Some(board) = &self.board else {
            return;
        };
        let step = self.step.load(Ordering::SeqCst) as u32;
        for &seat in &self.seats {
            loop {
                let (tag, count) = board.arrivals(seat);
                let seen = if tag == step { count } else { 0 };
                board.expect(seat, seen + 1);
                if board.arrivals(seat) == (tag, count) {
                    break;
                }
            }
        }
    }

    /// Everything to send after the wake-ups `rung`, in publication order.
    pub fn gather(&mut self, rung: &[(Owner, Wakes)]) -> Vec<Outgoing> {
        let mut out = Vec::new();
        // Reverse publication order: whatever a drained message depends on
        // was published before it, so it is drained after it, not missed.
        self.gather_control(&mut out);
        self.gather_commands(&mut out);
        self.gather_beacons(&mut out);
        let sensors: Vec<u32> = rung
            .iter()
            .filter_map(|(o, w)| match o {
                Owner::Agent(j) if w.contains(Wake::Sensor) => Some(*j),
                _ => None,
            })
            .collect();
        for j in sensors {
            self.gather_sensors(j, &mut out);
        }
        out.sort_by_key(|o| (o.sent_ns, o.rank));
        out
    }

    fn gather_control(&self, out: &mut Vec<Outgoing>) {
        let all = || self.peers.clone();
        if let Some(sub) = &self.control {
            while let Ok(Some(s)) = sub.receive() {
                out.push(outgoing(all(), Packet::Control(*s), s.stamp.sent_ns, 0));
            }
        }
        if let Some(sub) = &self.mission {
            while let Ok(Some(s)) = sub.receive() {
                out.push(outgoing(
                    all(),
                    Packet::Mission(Box::new(*s)),
                    s.stamp.sent_ns,
                    0,
                ));
            }
        }
        if let Some(sub) = &self.ready {
            while let Ok(Some(s)) = sub.receive() {
                out.push(outgoing(all(), Packet::Ready(*s), s.stamp.sent_ns, 0));
            }
        }
    }

    fn gather_commands(&self, out: &mut Vec<Outgoing>) {
        for sub in self.commands.values() {
            while let Ok(Some(s)) = sub.receive() {
                let to = vec![shared::scenario::MAIN_HOST.to_string()];
                out.push(outgoing(to, Packet::Command(*s), s.stamp.sent_ns, 0));
            }
        }
    }

    fn gather_beacons(&self, out: &mut Vec<Outgoing>) {
        for (i, sub) in &self.beacons {
            while let Ok(Some(s)) = sub.receive() {
                let to = self.beacon_hosts[i].clone();
                out.push(outgoing(to, Packet::Beacon(*s), s.stamp.sent_ns, 0));
            }
        }
    }

    /// The main host: vehicle `j`'s state (and scan) of the step its world
    /// rang for, to `j`'s host.
    fn gather_sensors(&mut self, j: u32, out: &mut Vec<Outgoing>) {
        let to = vec![self.hosts[j as usize].clone()];
        let Some(state) = self.states.get(&j).and_then(newest) else {
            return;
        };
        let at = state.stamp.sent_ns;
        if let Some(scan) = self.scans.get(&j).and_then(newest_scan)
            && scan.stamp.step == state.stamp.step
        {
            out.push(outgoing(to.clone(), Packet::Scan(scan), at, 0));
        }
        self.step.fetch_max(state.stamp.step, Ordering::SeqCst);
        out.push(outgoing(to, Packet::State(state), at, 1));
    }
}

fn outgoing(to: Vec<String>, frame: Packet, sent_ns: u64, rank: u8) -> Outgoing {
    Outgoing {
        to,
        frame,
        sent_ns,
        rank,
    }
}

fn newest(sub: &Subscriber<Svc, VehicleState, ()>) -> Option<VehicleState> {
    let mut last = None;
    while let Ok(Some(s)) = sub.receive() {
        last = Some(*s);
    }
    last
}

fn newest_scan(sub: &Subscriber<Svc, LidarScan, ()>) -> Option<Box<LidarScan>> {
    let mut last = None;
    while let Ok(Some(s)) = sub.receive() {
        last = Some(Box::new(*s));
    }
    last
}

/// The node of this bridge's outbound side.
pub fn node(cfg: &Config) -> Result<Node<Svc>> {
    Ok(ipc::node(cfg, &format!("{}-out", node_name::BRIDGE))?)
}
