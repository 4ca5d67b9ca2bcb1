//! What local processes publish for remote ones, gathered and sent to the
//! hosts that need it. The bridge owns the step-board seats of the processes
//! it stands in for and keeps each one's need one above its arrivals, so
//! that every arrival wakes it; it drains in the reverse of publication
//! order and sends in publication order, so that a frame never overtakes
//! one it depends on.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use runtime::ipc::{self, Inbox, Svc, Wake, Wakes};
use runtime::step_board::{Seat, StepBoard};
use shared::msg::{Beacon, Command, LidarScan, Mission, Ready, RunControl, VehicleState};
use shared::topic::node_name;
use shared::wire::Packet;

use crate::error::BridgeError;
use crate::placement::VehiclePlacement;

/// Whose inbox a listener of this bridge listens to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Owner {
    World,
    Orchestrator,
    Agent(u32),
}

/// The inboxes of the processes stood in for here, each rung as it would
/// be for the process itself.
pub(crate) struct Inboxes(pub(crate) Vec<(Owner, Inbox)>);

impl Inboxes {
    pub(crate) fn open(node: &Node<Svc>, plan: &VehiclePlacement) -> Result<Self, BridgeError> {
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
    pub(crate) fn take(&self) -> Vec<(Owner, Wakes)> {
        self.0.iter().map(|(o, i)| (*o, i.take())).collect()
    }
}

/// A frame to send, where, and its place in publication order.
pub(crate) struct Outgoing {
    pub(crate) to: Vec<String>,
    pub(crate) frame: Packet,
    sent_ns: u64,
    /// Within one instant: a scan before the state it comes with.
    rank: u8,
}

/// One local topic as the bridge drains it: an iceoryx2 subscriber, or a
/// queue in the tests.
pub(crate) trait Tap<T> {
    /// The oldest message not yet taken.
    fn take(&self) -> Option<T>;
}

impl<T: Copy + std::fmt::Debug + ZeroCopySend + 'static> Tap<T> for Subscriber<Svc, T, ()> {
    fn take(&self) -> Option<T> {
        self.receive().ok().flatten().map(|s| *s)
    }
}

/// The local topics whose messages cross from this host, by kind.
#[derive(Default)]
pub(crate) struct Drains {
    pub(crate) states: BTreeMap<u32, Box<dyn Tap<VehicleState>>>,
    pub(crate) scans: BTreeMap<u32, Box<dyn Tap<LidarScan>>>,
    pub(crate) beacons: BTreeMap<u32, Box<dyn Tap<Beacon>>>,
    pub(crate) commands: BTreeMap<u32, Box<dyn Tap<Command>>>,
    pub(crate) ready: Option<Box<dyn Tap<Ready>>>,
    pub(crate) mission: Option<Box<dyn Tap<Mission>>>,
    pub(crate) control: Option<Box<dyn Tap<RunControl>>>,
}

fn tap<T: Copy + std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Svc>,
    topic: &shared::topic::Topic,
    buffer: usize,
) -> Result<Box<dyn Tap<T>>, BridgeError> {
    Ok(Box::new(ipc::subscriber::<T>(node, topic, buffer)?))
}

impl Drains {
    /// Subscribers to what crosses from this host per `plan`.
    fn open(node: &Node<Svc>, plan: &VehiclePlacement) -> Result<Self, BridgeError> {
        let t = &plan.topics;
        let main = plan.is_main();
        let mut d = Self::default();
        if main {
            for j in plan.proxied() {
                d.states.insert(j, tap(node, &t.state(j), BUF)?);
                if plan.lidar[j as usize] {
                    d.scans.insert(j, tap(node, &t.scan(j), BUF)?);
                }
            }
            d.mission = Some(tap(node, &t.mission(), 2)?);
            d.control = Some(tap(node, &t.control(), 2)?);
        } else {
            d.ready = Some(tap(node, &t.ready(), 2)?);
        }
        for i in plan.local() {
            if !beacon_hosts(plan, i).is_empty() {
                d.beacons.insert(i, tap(node, &t.beacon(i), BUF)?);
            }
            if !main {
                d.commands.insert(i, tap(node, &t.command(i), BUF)?);
            }
        }
        Ok(d)
    }
}

/// The hosts that hear local agent `i`'s beacons: the main host's recorder
/// hears every beacon; the main host sends one only where a neighbour flies.
fn beacon_hosts(plan: &VehiclePlacement, i: u32) -> Vec<String> {
    if plan.is_main() {
        plan.neighbour_hosts(i, &[&plan.me])
    } else {
        vec![model::scenario::MAIN_HOST.to_string()]
    }
}

/// What crosses from this host, and the step-board seats the bridge owns.
pub(crate) struct Taps {
    drains: Drains,
    /// Seats this bridge owns: those of the processes it stands in for.
    seats: Vec<Seat>,
    board: Option<StepBoard>,
    /// Newest step whose states went out (main) or came in (a joined
    /// host's inbound side writes it).
    pub(crate) step: Arc<AtomicU64>,
    /// Who hears each local agent's beacons elsewhere.
    beacon_hosts: BTreeMap<u32, Vec<String>>,
    hosts: Vec<String>,
    peers: Vec<String>,
}

const BUF: usize = 16;

impl Taps {
    pub(crate) fn open(
        node: &Node<Svc>,
        plan: &VehiclePlacement,
        board: Option<StepBoard>,
        step: Arc<AtomicU64>,
    ) -> Result<Self, BridgeError> {
        Ok(Self::new(Drains::open(node, plan)?, plan, board, step))
    }

    /// Taps on `drains`, routed per `plan`.
    pub(crate) fn new(
        drains: Drains,
        plan: &VehiclePlacement,
        board: Option<StepBoard>,
        step: Arc<AtomicU64>,
    ) -> Self {
        let mut seats: Vec<Seat> = plan.proxied().into_iter().map(Seat::Agent).collect();
        if !plan.is_main() {
            seats.push(Seat::World);
        }
        let beacon_hosts = drains
            .beacons
            .keys()
            .map(|&i| (i, beacon_hosts(plan, i)))
            .collect();
        Self {
            drains,
            seats,
            board,
            step,
            beacon_hosts,
            hosts: plan.hosts.clone(),
            peers: plan.peers(),
        }
    }

    /// Sets the need of every seat this bridge owns one above its arrivals
    /// of the current step, so that the next arrival rings; re-reads a
    /// seat whose count moved meanwhile.
    pub(crate) fn expect_next(&self) {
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

    /// Everything to send, in publication order; `sensed`: the remote
    /// vehicles whose sensors the world rang for ([`sensed`]).
    pub(crate) fn gather(&mut self, sensed: &[u32]) -> Vec<Outgoing> {
        let mut out = Vec::new();
        // Reverse publication order: whatever a drained message depends on
        // was published before it, so it is drained after it, not missed.
        self.gather_control(&mut out);
        self.gather_commands(&mut out);
        self.gather_beacons(&mut out);
        for &j in sensed {
            self.gather_sensors(j, &mut out);
        }
        out.sort_by_key(|o| (o.sent_ns, o.rank));
        out
    }

    fn gather_control(&self, out: &mut Vec<Outgoing>) {
        let all = || self.peers.clone();
        let d = &self.drains;
        if let Some(tap) = &d.control {
            while let Some(s) = tap.take() {
                out.push(outgoing(all(), Packet::Control(s), s.stamp.sent_ns, 0));
            }
        }
        if let Some(tap) = &d.mission {
            while let Some(s) = tap.take() {
                let at = s.stamp.sent_ns;
                out.push(outgoing(all(), Packet::Mission(Box::new(s)), at, 0));
            }
        }
        if let Some(tap) = &d.ready {
            while let Some(s) = tap.take() {
                out.push(outgoing(all(), Packet::Ready(s), s.stamp.sent_ns, 0));
            }
        }
    }

    fn gather_commands(&self, out: &mut Vec<Outgoing>) {
        for tap in self.drains.commands.values() {
            while let Some(s) = tap.take() {
                let to = vec![model::scenario::MAIN_HOST.to_string()];
                out.push(outgoing(to, Packet::Command(s), s.stamp.sent_ns, 0));
            }
        }
    }

    fn gather_beacons(&self, out: &mut Vec<Outgoing>) {
        for (i, tap) in &self.drains.beacons {
            while let Some(s) = tap.take() {
                let to = self.beacon_hosts.get(i).cloned().unwrap_or_default();
                out.push(outgoing(to, Packet::Beacon(s), s.stamp.sent_ns, 0));
            }
        }
    }

    /// The main host: vehicle `j`'s state (and scan) of the step its world
    /// rang for, to `j`'s host.
    fn gather_sensors(&mut self, j: u32, out: &mut Vec<Outgoing>) {
        let to = vec![self.hosts[j as usize].clone()];
        let Some(state) = self.drains.states.get(&j).and_then(|t| newest(t.as_ref())) else {
            return;
        };
        let at = state.stamp.sent_ns;
        if let Some(scan) = self.drains.scans.get(&j).and_then(|t| newest(t.as_ref()))
            && scan.stamp.step == state.stamp.step
        {
            out.push(outgoing(to.clone(), Packet::Scan(Box::new(scan)), at, 0));
        }
        self.step.fetch_max(state.stamp.step, Ordering::SeqCst);
        out.push(outgoing(to, Packet::State(state), at, 1));
    }
}

/// The stood-in agents whose inbox the world rang for new sensors.
pub(crate) fn sensed(rung: &[(Owner, Wakes)]) -> Vec<u32> {
    rung.iter()
        .filter_map(|(o, w)| match o {
            Owner::Agent(j) if w.contains(Wake::Sensor) => Some(*j),
            _ => None,
        })
        .collect()
}

fn outgoing(to: Vec<String>, frame: Packet, sent_ns: u64, rank: u8) -> Outgoing {
    Outgoing {
        to,
        frame,
        sent_ns,
        rank,
    }
}

/// The newest message on `tap`; the older ones are dropped.
fn newest<T>(tap: &dyn Tap<T>) -> Option<T> {
    std::iter::from_fn(|| tap.take()).last()
}

/// The node of this bridge's outbound side.
pub(crate) fn node(cfg: &Config) -> Result<Node<Svc>, BridgeError> {
    Ok(ipc::node(cfg, &format!("{}-out", node_name::BRIDGE))?)
}
