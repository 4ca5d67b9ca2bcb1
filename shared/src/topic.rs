//! The names and limits of every service of a run.
//!
//! Every process derives a topic from the same inputs (vehicle count, the
//! neighbour graph's largest degree, id), so whoever creates a service asks
//! for the same limits as everyone who opens it (iceoryx2: the creator's
//! values stick, an opener asking for more fails). A vehicle's own topics are
//! sized by the degree, not the swarm: their shared memory grows with N, not
//! N². Names read as a map of the swarm in `iox2 service list`.

/// Per-service capacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Publishers (pub-sub) or notifiers (events).
    pub publishers: usize,
    /// Subscribers (pub-sub) or listeners (events).
    pub subscribers: usize,
    pub nodes: usize,
    /// Largest subscriber buffer.
    pub buffer: usize,
    /// Samples a late subscriber still receives.
    pub history: usize,
}

/// A service name with its limits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic {
    pub name: String,
    pub limits: Limits,
}

/// Publishers of a service one process owns (the agent its beacon and
/// commands, the world its vehicle's state and scan): exactly that one, so
/// a stranger opening it to publish is refused by iceoryx2 itself
/// (subscribers keep room for tools such as `iox2 service hz`).
pub const SOLE_PUBLISHER: usize = 1;

/// How far (in steps) the world may run ahead of the recorder in lock-step.
/// The recorder's subscriber buffers hold twice that, so nothing is lost.
pub const RECORDER_WINDOW: u64 = 8;
const RECORDER_BUFFER: usize = 2 * RECORDER_WINDOW as usize + 2;

/// The topics of a swarm of `vehicles` vehicles in which nobody has more
/// than `degree` neighbours.
#[derive(Debug, Clone, Copy)]
pub struct Topics {
    pub vehicles: usize,
    pub degree: usize,
}

impl Topics {
    pub fn new(vehicles: usize, degree: usize) -> Self {
        Self { vehicles, degree }
    }

    fn point_to_point(name: String) -> Topic {
        Topic {
            name,
            limits: Limits {
                publishers: SOLE_PUBLISHER,
                subscribers: 3,
                nodes: 4,
                buffer: 4,
                history: 0,
            },
        }
    }

    /// World -> agent `id`: its vehicle's state.
    pub fn state(&self, id: u32) -> Topic {
        Self::point_to_point(format!("swarmpass/vehicle/{id}/state"))
    }

    /// World -> agent `id` (and the recorder with `up --record`, which may
    /// lag up to `RECORDER_WINDOW` steps): its LiDAR scans.
    pub fn scan(&self, id: u32) -> Topic {
        let mut t = Self::point_to_point(format!("swarmpass/vehicle/{id}/lidar"));
        t.limits.buffer = RECORDER_BUFFER;
        t
    }

    /// Agent `id` -> world: its velocity setpoint.
    pub fn command(&self, id: u32) -> Topic {
        Self::point_to_point(format!("swarmpass/agent/{id}/command"))
    }

    /// Agent `id` -> its neighbours (and the recorder, and one monitoring
    /// tool such as `iox2 service hz`): its beacon.
    pub fn beacon(&self, id: u32) -> Topic {
        let n = self.degree;
        Topic {
            name: format!("swarmpass/agent/{id}/beacon"),
            limits: Limits {
                publishers: SOLE_PUBLISHER,
                subscribers: n + 2,
                nodes: n + 3,
                buffer: RECORDER_BUFFER,
                history: 0,
            },
        }
    }

    /// An inbox `ringers` processes ring, with room for the world, the
    /// orchestrator and two cleaners of a dead node (each rings `PeerDied`
    /// through a notifier of its own).
    fn inbox(name: String, ringers: usize) -> Topic {
        let n = ringers;
        Topic {
            name,
            limits: Limits {
                publishers: n + 4,
                subscribers: 2,
                nodes: n + 4,
                buffer: 0,
                history: 0,
            },
        }
    }

    /// Event: wakes agent `id`.
    pub fn agent_inbox(&self, id: u32) -> Topic {
        Self::inbox(format!("swarmpass/agent/{id}/inbox"), self.degree)
    }

    /// Event: wakes the world.
    pub fn world_inbox(&self) -> Topic {
        Self::inbox("swarmpass/world/inbox".into(), self.vehicles)
    }

    /// Event: wakes the orchestrator.
    pub fn orchestrator_inbox(&self) -> Topic {
        Self::inbox("swarmpass/orchestrator/inbox".into(), self.vehicles)
    }

    fn broadcast(&self, name: &str, history: usize) -> Topic {
        let n = self.vehicles;
        Topic {
            name: name.into(),
            limits: Limits {
                publishers: 2,
                subscribers: n + 3,
                nodes: n + 4,
                buffer: 4,
                history,
            },
        }
    }

    /// Orchestrator -> all: the mission's goals.
    pub fn mission(&self) -> Topic {
        self.broadcast("swarmpass/orchestrator/mission", 1)
    }

    /// Orchestrator -> all: start and stop.
    pub fn control(&self) -> Topic {
        self.broadcast("swarmpass/orchestrator/control", 1)
    }

    /// World -> recorder: every vehicle's record of each step.
    pub fn telemetry(&self) -> Topic {
        Topic {
            name: "swarmpass/world/telemetry".into(),
            limits: Limits {
                publishers: 2,
                subscribers: 3,
                nodes: 4,
                buffer: RECORDER_BUFFER,
                history: 0,
            },
        }
    }

    /// Every process -> orchestrator: ready to fly.
    pub fn ready(&self) -> Topic {
        let n = self.vehicles;
        Topic {
            name: "swarmpass/orchestrator/ready".into(),
            limits: Limits {
                publishers: n + 2,
                subscribers: 2,
                nodes: n + 3,
                buffer: 2,
                history: 0,
            },
        }
    }

    /// Recorder -> world: the last step stored.
    pub fn progress(&self) -> Topic {
        Self::point_to_point("swarmpass/orchestrator/progress".into())
    }
}

/// Node names, as `iox2 node list` shows them and liveness checks find them.
pub mod node_name {
    pub const WORLD: &str = "world";
    pub const ORCHESTRATOR: &str = "orchestrator";
    /// A host's bridge (its own nodes; it also stands in for remote
    /// processes under their names).
    pub const BRIDGE: &str = "bridge";

    pub fn agent(id: u32) -> String {
        format!("agent-{id}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_say_who_talks_to_whom() {
        let t = Topics::new(5, 4);
        assert_eq!(t.state(3).name, "swarmpass/vehicle/3/state");
        assert_eq!(t.beacon(0).name, "swarmpass/agent/0/beacon");
        assert_eq!(t.agent_inbox(4).name, "swarmpass/agent/4/inbox");
    }

    #[test]
    fn recorder_buffer_covers_its_window() {
        let t = Topics::new(5, 2);
        assert!(t.beacon(0).limits.buffer as u64 > RECORDER_WINDOW);
        assert!(t.telemetry().limits.buffer as u64 > RECORDER_WINDOW);
        assert!(t.scan(0).limits.buffer as u64 > RECORDER_WINDOW);
        // Every neighbour may subscribe to a beacon, plus the recorder.
        assert!(t.beacon(0).limits.subscribers > 2 + 1);
        // Every vehicle rings the world.
        assert!(t.world_inbox().limits.publishers > 5);
    }
}
