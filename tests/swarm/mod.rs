//! One in-process swarm for the swarm methods' unit tests: every agent's
//! [`Method`] in one process, flown over the world's own physics and LiDAR
//! (`world::sim`: dynamics, contacts, scans) in lock-step, as the real
//! processes fly them (ARCHITECTURE.md, the step protocol):
//!
//! * the world serves step k's state (and scan, every `scan_every` steps)
//!   to every running agent;
//! * each agent observes with its neighbours' step k−1 beacons, broadcasts
//!   its step-k beacon, and decides once every living neighbour's step-k
//!   beacon is in;
//! * an agent killed after step k is found out by its neighbours at step
//!   k+1, between observe and decide (its beacon of k+1 never comes); its
//!   body is still in the scans of k+1 and leaves the scene as the world
//!   drops it from the lock-step, as `world::stepper` does;
//! * each agent's radio drops or corrupts its beacons as the scenario's
//!   channel faults say (`agent::radio::channel`), as the agents' own do;
//! * the world then detects contacts and integrates the commands.
//!
//! It lives in the tests crate because the agent never depends on the
//! world, not even for its tests.

use agent::radio::channel::Channel;
use model::method::{Method, Own};
use model::neighbours::Neighbours;
use model::scenario::Scenario;
use nalgebra::Vector3;
use shared::clock::ClockMode;
use shared::msg::{Beacon, LidarScan, Stamp, VehicleFlags};
use world::sim::{LastCommand, Sim};

/// N agents flown over one world.
pub(crate) struct Swarm<M: Method> {
    pub s: Scenario,
    pub agents: Vec<M>,
    pub world: Sim,
    nbrs: Vec<Neighbours>,
    /// Each agent's outgoing radio, with its channel faults.
    radios: Vec<Channel>,
    goals: Vec<Vector3<f64>>,
    /// Agents still taking part (not killed, not crashed).
    running: Vec<bool>,
    /// Killed after the last step: found out at the next one.
    pending: Vec<usize>,
    /// The step about to be flown.
    pub step: u64,
    /// Agents that hear no beacon at this step (a radio gone quiet for
    /// them alone, or an agent too late to read its neighbours).
    pub deaf: Vec<usize>,
    scan: Box<LidarScan>,
}

impl<M: Method> Swarm<M> {
    /// The world of `s`, with `build(s, id)` as every vehicle's method.
    pub(crate) fn new(s: Scenario, build: impl Fn(&Scenario, u32) -> M) -> Self {
        let n = s.vehicles.len() as u32;
        let agents = (0..n).map(|i| build(&s, i)).collect();
        let graph = model::scenario::NeighbourGraph::of(&s);
        let nbrs = (0..n)
            .map(|i| Neighbours::new(graph.neighbours(i).iter().copied(), n))
            .collect();
        Self {
            world: Sim::new(&s).expect("the scenario's world"),
            goals: s.goal_list().iter().map(|g| shared::msg::v3(*g)).collect(),
            running: vec![true; n as usize],
            radios: (0..n)
                .map(|i| Channel::new(s.channel_faults(i), ClockMode::Lockstep))
                .collect(),
            s,
            agents,
            nbrs,
            pending: Vec::new(),
            step: 0,
            deaf: Vec::new(),
            scan: Box::default(),
        }
    }

    /// Vehicle `i` as its agent sees itself at the current step.
    pub(crate) fn own(&self, i: usize) -> Own {
        Own::from_state(&self.world.state(i))
    }

    /// Vehicle `i`'s true position.
    pub(crate) fn position(&self, i: usize) -> Vector3<f64> {
        self.world.vehicles[i].body().position()
    }

    /// Vehicle `i`'s true velocity.
    pub(crate) fn velocity(&self, i: usize) -> Vector3<f64> {
        self.world.vehicles[i].body().velocity()
    }

    /// The agents still flying.
    pub(crate) fn living(&self) -> Vec<usize> {
        (0..self.agents.len())
            .filter(|&i| self.running[i])
            .collect()
    }

    /// The beacon agent `i` broadcasts at the current step.
    pub(crate) fn beacon(&self, i: usize) -> Beacon {
        let mut b = self.agents[i].beacon(&self.own(i));
        b.stamp = Stamp {
            step: self.step,
            sent_ns: 0,
        };
        b.id = i as u32;
        b.discarded = self.nbrs[i].discarded as u32;
        b
    }

    /// Kills agent `i` after the current step (its process gone).
    pub(crate) fn kill(&mut self, i: usize) {
        self.running[i] = false;
        self.pending.push(i);
    }

    /// Why the first agent that gave up did, if one has.
    pub(crate) fn failed(&self) -> Option<&str> {
        self.living()
            .into_iter()
            .find_map(|i| self.agents[i].failure())
    }

    /// One lock-step: sensors, observe, beacons, decide, contacts, physics.
    pub(crate) fn step(&mut self) {
        self.stop_crashed();
        let living = self.living();
        let scanning = self.step.is_multiple_of(self.s.lidar.scan_every as u64);
        for &i in &living {
            let own = self.own(i);
            let with_scan = scanning && self.world.vehicles[i].has_lidar;
            if with_scan {
                self.world.scan(i, &mut self.scan);
            }
            let scan = with_scan.then_some(&*self.scan);
            self.agents[i].observe(&own, scan, &self.nbrs[i], &self.goals);
        }
        let gone = std::mem::take(&mut self.pending);
        for &i in &gone {
            for n in &mut self.nbrs {
                n.mark_lost(i as u32);
            }
        }
        self.exchange_beacons(&living);
        for &i in &living {
            let own = self.own(i);
            let u = self.agents[i].decide(&own, &self.nbrs[i], &self.goals);
            let u = if shared::msg::all_finite(u.as_slice()) {
                u
            } else {
                Vector3::zeros()
            };
            self.answer(i, u);
        }
        // The world drops the dead from the lock-step: their bodies leave.
        for i in gone {
            let v = &mut self.world.vehicles[i];
            v.live = false;
            v.crashed = true;
            v.command = Vector3::zeros();
        }
        self.world.detect_contacts();
        self.world.integrate();
        self.step += 1;
    }

    /// A vehicle that touched something is down: its agent stops at the
    /// state that says so, and its neighbours find out at this step.
    fn stop_crashed(&mut self) {
        for i in self.living() {
            if self.world.state(i).flags.contains(VehicleFlags::CRASHED) {
                self.running[i] = false;
                self.pending.push(i);
            }
        }
    }

    fn exchange_beacons(&mut self, living: &[usize]) {
        let mut beacons: Vec<Beacon> = Vec::new();
        for &i in living {
            let sent = self.radios[i].transmit(self.beacon(i));
            if !sent.intact {
                self.agents[i].beacon_lost(self.step);
            }
            beacons.extend(sent.frame);
        }
        for &j in living.iter().filter(|j| !self.deaf.contains(j)) {
            for b in beacons.iter().filter(|b| b.id as usize != j) {
                self.nbrs[j].accept(b.id, *b, self.step);
            }
        }
    }

    fn answer(&mut self, i: usize, u: Vector3<f64>) {
        let v = &mut self.world.vehicles[i];
        v.command = u;
        v.last_command = Some(LastCommand {
            stamp: Stamp {
                step: self.step,
                sent_ns: 0,
            },
            at_ns: 0,
            // Lock-step: flown at its own step only.
            lease_steps: 0,
        });
    }

    /// Distance from vehicle `i`'s body to the nearest obstacle, m.
    pub(crate) fn wall_clearance(&self, i: usize) -> f64 {
        self.world.scene.distance(&self.position(i)) - self.world.radius
    }

    /// The two living vehicles nearest each other, centre to centre.
    pub(crate) fn closest_pair(&self) -> Option<(usize, usize, f64)> {
        let living = self.living();
        let mut best = None;
        for (k, &i) in living.iter().enumerate() {
            for &j in &living[k + 1..] {
                let d = (self.position(i) - self.position(j)).norm();
                if best.is_none_or(|(_, _, b)| d < b) {
                    best = Some((i, j, d));
                }
            }
        }
        best
    }

    /// A contact as `world::scene` counts one between vehicles: centres
    /// closer than two collision radii.
    pub(crate) fn contact(&self) -> Option<(usize, usize, f64)> {
        let r = self.world.radius;
        self.closest_pair().filter(|(_, _, d)| *d < 2.0 * r)
    }
}

/// A bundled scenario, by name.
pub(crate) fn scenario(name: &str) -> Scenario {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    Scenario::load(&path).unwrap()
}
