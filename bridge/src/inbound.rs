//! Frames from other hosts, published here as their senders would publish
//! them: each remote process has a stand-in node named like it (`agent-3`,
//! `world`, `orchestrator`), so node liveness reads as it would on one host,
//! and every publication is followed by the rings a local sender makes
//! (`runtime::ringing`).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use runtime::ipc::{self, Doorbell, Svc, Wake};
use runtime::ringing::Ringing;
use shared::msg::{Beacon, Command, LidarScan, Mission, Ready, RunControl, VehicleState};
use shared::topic::node_name;
use shared::wire::Packet;

use crate::error::BridgeError;
use crate::placement::VehiclePlacement;

/// A remote agent stood in for on this host.
struct AgentProxy {
    beacon: Publisher<Svc, Beacon, ()>,
    /// Its local neighbours' inboxes.
    neighbours: Vec<(u32, Doorbell)>,
    /// The main host only: what the world and the orchestrator hear of it.
    to_main: Option<ToMain>,
    // Dropped last: every port above belongs to it.
    _node: Node<Svc>,
}

struct ToMain {
    command: Publisher<Svc, Command, ()>,
    ready: Publisher<Svc, Ready, ()>,
    world: Doorbell,
    orchestrator: Doorbell,
}

/// A joined host: the world stood in for.
struct WorldStandIn {
    states: BTreeMap<u32, Publisher<Svc, VehicleState, ()>>,
    scans: BTreeMap<u32, Publisher<Svc, LidarScan, ()>>,
    /// The local agents' inboxes.
    agents: BTreeMap<u32, Doorbell>,
    /// The world's inbox here, which this bridge's outbound side listens
    /// to: rung when a step begins, so it counts that step's arrivals.
    outbound: Doorbell,
    _node: Node<Svc>,
}

/// A joined host: the orchestrator stood in for.
struct OrchestratorStandIn {
    mission: Publisher<Svc, Mission, ()>,
    control: Publisher<Svc, RunControl, ()>,
    /// The local agents' inboxes.
    agents: BTreeMap<u32, Doorbell>,
    _node: Node<Svc>,
}

pub(crate) struct Inbound {
    proxies: BTreeMap<u32, AgentProxy>,
    world_stand_in: Option<WorldStandIn>,
    orchestrator_stand_in: Option<OrchestratorStandIn>,
    /// Whom a remote sender's message rings here: as it would on one host.
    ringing: Ringing,
    /// Newest step whose states this bridge published (a joined host).
    pub(crate) step: Arc<AtomicU64>,
    /// The real world's inbox (the main host), rung when an agent is lost.
    world: Option<Doorbell>,
    /// `up --profile` (the main host): each remote command's end-to-end,
    /// state published -> command published here ([`crate::ping`]).
    pub(crate) end_to_end: Option<hdrhistogram::Histogram<u64>>,
    _own: Node<Svc>,
}

impl Inbound {
    /// `ringing`: the host's rule for whom a message wakes.
    pub(crate) fn open(
        cfg: &Config,
        plan: &VehiclePlacement,
        ringing: Ringing,
    ) -> Result<Self, BridgeError> {
        let t = &plan.topics;
        let own = ipc::node(cfg, &format!("{}-in", node_name::BRIDGE))?;
        let mut proxies = BTreeMap::new();
        for j in plan.proxied() {
            let node = ipc::node(cfg, &node_name::agent(j))?;
            let mut neighbours = Vec::new();
            for i in plan.local_neighbours(j) {
                neighbours.push((i, Doorbell::open(&node, &t.agent_inbox(i))?));
            }
            let to_main = if plan.is_main() {
                Some(ToMain {
                    command: ipc::publisher(&node, &t.command(j))?,
                    ready: ipc::publisher(&node, &t.ready())?,
                    world: Doorbell::open(&node, &t.world_inbox())?,
                    orchestrator: Doorbell::open(&node, &t.orchestrator_inbox())?,
                })
            } else {
                None
            };
            let proxy = AgentProxy {
                beacon: ipc::publisher(&node, &t.beacon(j))?,
                neighbours,
                to_main,
                _node: node,
            };
            proxies.insert(j, proxy);
        }
        let (world_stand_in, orchestrator_stand_in) = if plan.is_main() {
            (None, None)
        } else {
            (
                Some(WorldStandIn::open(cfg, plan)?),
                Some(OrchestratorStandIn::open(cfg, plan)?),
            )
        };
        let world = if plan.is_main() {
            Some(Doorbell::open(&own, &t.world_inbox())?)
        } else {
            None
        };
        Ok(Self {
            proxies,
            world_stand_in,
            orchestrator_stand_in,
            ringing,
            step: Arc::new(AtomicU64::new(0)),
            world,
            end_to_end: None,
            _own: own,
        })
    }

    /// Publishes `frame` from host `from` here, and rings as its sender
    /// would have.
    pub(crate) fn deliver(&mut self, frame: &Packet) {
        match frame {
            Packet::Beacon(b) => {
                if let Some(p) = self.proxies.get(&b.id) {
                    let _ = p.beacon.send_copy(*b);
                    let bells = p.neighbours.iter().map(|(i, bell)| (*i, bell));
                    self.ringing.after_beacon(b, bells);
                }
            }
            Packet::Command(c) => {
                if let Some(m) = self.proxies.get(&c.id).and_then(|p| p.to_main.as_ref()) {
                    let _ = m.command.send_copy(*c);
                    if let Some(h) = &mut self.end_to_end {
                        // Both instants are this host's: the state's stamp
                        // came back unchanged with the command.
                        let took = shared::clock::monotonic_ns().saturating_sub(c.answers.sent_ns);
                        h.saturating_record(took.max(1));
                    }
                    self.ringing.after_command(c.stamp.step, &m.world);
                }
            }
            Packet::Ready(r) => {
                if let Some(m) = self.proxies.get(&r.id).and_then(|p| p.to_main.as_ref()) {
                    let _ = m.ready.send_copy(*r);
                    m.orchestrator.ring(Wake::Ready);
                }
            }
            Packet::Lost(j) => self.lose(*j),
            // Kept by the relay, not published.
            Packet::Log { .. } => {}
            Packet::Mission(_) | Packet::Control(_) => {
                if let Some(o) = &self.orchestrator_stand_in {
                    o.deliver(frame);
                }
            }
            Packet::State(_) | Packet::Scan(_) => {
                if let Some(w) = &self.world_stand_in {
                    w.deliver(frame, &self.step);
                }
            }
        }
    }

    /// Agent `j` is gone from its host: its stand-in goes too, and whoever
    /// heard it looks (as iceoryx2's clean-up of a dead node would ring).
    pub(crate) fn lose(&mut self, j: u32) {
        let Some(p) = self.proxies.remove(&j) else {
            return;
        };
        // Rung after the node is gone, so that a listing finds it missing.
        let neighbours: Vec<u32> = p.neighbours.iter().map(|(i, _)| *i).collect();
        drop(p);
        tracing::info!(agent = j, "remote agent lost: its stand-in is gone");
        if let Some(w) = &self.world {
            w.ring(Wake::PeerDied);
        }
        self.ring_dead(&neighbours);
    }

    fn ring_dead(&self, agents: &[u32]) {
        // Any stand-in's doorbells reach these inboxes: the orchestrator's
        // on a joined host, a surviving proxy's on the main one (no node of
        // its own, which the inboxes have no room for).
        if let Some(o) = &self.orchestrator_stand_in {
            for i in agents {
                if let Some(bell) = o.agents.get(i) {
                    bell.ring(Wake::PeerDied);
                }
            }
            return;
        }
        for p in self.proxies.values() {
            for (i, bell) in &p.neighbours {
                if agents.contains(i) {
                    bell.ring(Wake::PeerDied);
                }
            }
        }
    }

    /// Every remote agent of `host` (per `plan`) is lost.
    pub(crate) fn lose_host(&mut self, plan: &VehiclePlacement, host: &str) {
        let ids: Vec<u32> = self
            .proxies
            .keys()
            .copied()
            .filter(|&j| plan.host(j) == host)
            .collect();
        for j in ids {
            self.lose(j);
        }
    }

    /// The main host is lost: its world's stand-in goes, so every local
    /// agent finds its vehicle lost.
    pub(crate) fn lose_main(&mut self) {
        if self.world_stand_in.take().is_some() {
            tracing::warn!("the main host is lost: its world's stand-in is gone");
            let all: Vec<u32> = self
                .orchestrator_stand_in
                .as_ref()
                .map(|o| o.agents.keys().copied().collect())
                .unwrap_or_default();
            self.ring_dead(&all);
        }
    }
}

impl WorldStandIn {
    fn open(cfg: &Config, plan: &VehiclePlacement) -> Result<Self, BridgeError> {
        let t = &plan.topics;
        let node = ipc::node(cfg, node_name::WORLD)?;
        let (mut states, mut scans, mut agents) =
            (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
        for i in plan.local() {
            states.insert(i, ipc::publisher(&node, &t.state(i))?);
            if plan.lidar[i as usize] {
                scans.insert(i, ipc::publisher(&node, &t.scan(i))?);
            }
            agents.insert(i, Doorbell::open(&node, &t.agent_inbox(i))?);
        }
        Ok(Self {
            states,
            scans,
            agents,
            outbound: Doorbell::open(&node, &t.world_inbox())?,
            _node: node,
        })
    }

    fn deliver(&self, frame: &Packet, step: &AtomicU64) {
        match frame {
            Packet::State(s) => {
                if s.stamp.step > step.load(Ordering::SeqCst) {
                    // Before anyone can answer this step: the outbound side
                    // counts its arrivals from now on.
                    step.store(s.stamp.step, Ordering::SeqCst);
                    self.outbound.ring(Wake::Sensor);
                }
                if let (Some(p), Some(bell)) = (self.states.get(&s.id), self.agents.get(&s.id)) {
                    let _ = p.send_copy(*s);
                    // The scan of the step, if any, came first: one ring.
                    bell.ring(Wake::Sensor);
                }
            }
            Packet::Scan(s) => {
                if let Some(p) = self.scans.get(&s.id) {
                    let _ = p.send_copy(**s);
                }
            }
            _ => {}
        }
    }
}

impl OrchestratorStandIn {
    fn open(cfg: &Config, plan: &VehiclePlacement) -> Result<Self, BridgeError> {
        let t = &plan.topics;
        let node = ipc::node(cfg, node_name::ORCHESTRATOR)?;
        let mut agents = BTreeMap::new();
        for i in plan.local() {
            agents.insert(i, Doorbell::open(&node, &t.agent_inbox(i))?);
        }
        Ok(Self {
            mission: ipc::publisher(&node, &t.mission())?,
            control: ipc::publisher(&node, &t.control())?,
            agents,
            _node: node,
        })
    }

    fn deliver(&self, frame: &Packet) {
        match frame {
            Packet::Mission(m) => {
                let _ = self.mission.send_copy(**m);
            }
            Packet::Control(c) => {
                let _ = self.control.send_copy(*c);
            }
            _ => return,
        }
        for bell in self.agents.values() {
            bell.ring(Wake::Control);
        }
    }
}
