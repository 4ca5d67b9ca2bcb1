//! Who flies where, and so what this host's bridge relays: which remote
//! processes it stands in for here, and which hosts need what it hears.

use model::scenario::{MAIN_HOST, NeighbourGraph, RadioSpec, Scenario};
use shared::topic::Topics;

/// Who flies on which host, as one host's bridge sees the run: the host
/// of every vehicle, who hears whom, the topics, and what each carries.
pub struct VehiclePlacement {
    /// This host.
    pub(crate) me: String,
    /// The host of each vehicle, by id.
    pub(crate) hosts: Vec<String>,
    pub(crate) graph: NeighbourGraph,
    pub(crate) topics: Topics,
    /// Whether each vehicle carries the LiDAR.
    pub(crate) lidar: Vec<bool>,
    /// Whether the method waits out a beacon round in real time
    /// (containment), woken by the step board's count as in lock-step.
    pub(crate) beacon_round: bool,
    /// The scenario's bad radio between hosts (`[network] radio`).
    pub(crate) radio: Option<RadioSpec>,
}

impl VehiclePlacement {
    /// The run of `scenario` as host `me` sees it.
    pub fn new(scenario: &Scenario, me: &str) -> Self {
        let graph = NeighbourGraph::of(scenario);
        let n = scenario.vehicles.len() as u32;
        Self {
            me: me.to_string(),
            hosts: (0..n).map(|i| scenario.host_of(i).to_string()).collect(),
            topics: Topics::new(n as usize, graph.max_degree()),
            lidar: (0..n).map(|i| scenario.has_lidar(i)).collect(),
            beacon_round: scenario.method.traits().beacon_round,
            radio: scenario.network.radio,
            graph,
        }
    }

    pub(crate) fn is_main(&self) -> bool {
        self.me == MAIN_HOST
    }

    pub(crate) fn host(&self, id: u32) -> &str {
        &self.hosts[id as usize]
    }

    pub(crate) fn is_local(&self, id: u32) -> bool {
        self.host(id) == self.me
    }

    pub(crate) fn vehicles(&self) -> impl Iterator<Item = u32> + '_ {
        0..self.hosts.len() as u32
    }

    /// The agents flying on this host.
    pub(crate) fn local(&self) -> Vec<u32> {
        self.vehicles().filter(|&i| self.is_local(i)).collect()
    }

    /// The remote agents this host's bridge stands in for: on the main host
    /// every remote one (the world and the recorder hear them all), on
    /// another the remote neighbours of its own agents.
    pub(crate) fn proxied(&self) -> Vec<u32> {
        self.vehicles()
            .filter(|&j| !self.is_local(j))
            .filter(|&j| self.is_main() || self.neighbours(j).iter().any(|&i| self.is_local(i)))
            .collect()
    }

    pub(crate) fn neighbours(&self, id: u32) -> &[u32] {
        self.graph.neighbours(id)
    }

    /// `id`'s neighbours flying on this host.
    pub(crate) fn local_neighbours(&self, id: u32) -> Vec<u32> {
        self.neighbours(id)
            .iter()
            .copied()
            .filter(|&i| self.is_local(i))
            .collect()
    }

    /// The hosts other than `except` on which some neighbour of `id` flies,
    /// sorted.
    pub(crate) fn neighbour_hosts(&self, id: u32, except: &[&str]) -> Vec<String> {
        let mut hosts: Vec<String> = self
            .neighbours(id)
            .iter()
            .map(|&j| self.host(j).to_string())
            .filter(|h| !except.contains(&h.as_str()))
            .collect();
        hosts.sort();
        hosts.dedup();
        hosts
    }

    /// Every host of the run but this one, sorted.
    pub(crate) fn peers(&self) -> Vec<String> {
        let mut hosts: Vec<String> = self
            .hosts
            .iter()
            .filter(|h| **h != self.me)
            .cloned()
            .chain((!self.is_main()).then(|| MAIN_HOST.to_string()))
            .collect();
        hosts.sort();
        hosts.dedup();
        hosts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(hosts: &[Option<&str>]) -> Scenario {
        let mut text = String::from(
            "name = \"t\"\nmethod = \"los\"\ndt = 0.05\nspeed = 1.0\ngoals = [[5.0, 0.0, 2.0]]\n\
             [[formations]]\nname = \"spread\"\nslots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }, { attribute = 3, distance = 2.0, yaw_deg = 180.0 }, { attribute = 4, distance = 3.0, yaw_deg = 180.0 }]\n\
             [comms]\ngraph = { k-nearest = 1 }\n",
        );
        for (i, h) in hosts.iter().enumerate() {
            text += &format!(
                "[[vehicles]]\nposition = [{}.0, 0.0, 2.0]\nattribute = {}\n",
                -(i as i64),
                i + 1
            );
            if let Some(h) = h {
                text += &format!("host = \"{h}\"\n");
            }
        }
        Scenario::parse(&text, "t.toml").unwrap()
    }

    #[test]
    fn main_stands_in_for_every_remote_agent_a_host_only_for_neighbours() {
        // A line 0-1-2-3 (each hears its nearest), 2 and 3 on host b.
        let s = scenario(&[None, None, Some("b"), Some("b")]);
        let main = VehiclePlacement::new(&s, MAIN_HOST);
        assert_eq!(main.local(), [0, 1]);
        assert_eq!(main.proxied(), [2, 3]);
        assert_eq!(main.peers(), ["b"]);
        let b = VehiclePlacement::new(&s, "b");
        assert_eq!(b.local(), [2, 3]);
        let expected: Vec<u32> = (0..2)
            .filter(|&j| b.neighbours(j).iter().any(|&i| i >= 2))
            .collect();
        assert_eq!(b.proxied(), expected);
        assert_eq!(b.peers(), [MAIN_HOST]);
    }
}
