//! A swarm method of one's own, flown on the in-process swarm: the example
//! of docs/adding-a-method.md, kept compiling and flying by this test.
//!
//! `Translate`: every vehicle flies the leader's way to each goal, keeping
//! its place in the starting formation (its offset from vehicle 0). It
//! needs no neighbour at all, which makes it the smallest thing that
//! answers the [`Method`] trait; a real method reads `neighbours`.

use model::method::{Method, Own};
use model::neighbours::Neighbours;
use model::scenario::Scenario;
use nalgebra::Vector3;
use shared::msg::{Beacon, BeaconFlags, LidarScan, a3, v3};

use crate::swarm::{Swarm, scenario};

/// Within this of its place at the last goal, a vehicle is done (m).
const ARRIVED_M: f64 = 0.05;

struct Translate {
    offset: Vector3<f64>,
    speed: f64,
    goal: usize,
    done: bool,
}

impl Translate {
    fn new(s: &Scenario, id: u32) -> Self {
        let start = |i: usize| v3(s.vehicles[i].get_ref().position);
        Self {
            offset: start(id as usize) - start(0),
            speed: s.speed,
            goal: 0,
            done: false,
        }
    }
}

impl Method for Translate {
    fn observe(
        &mut self,
        own: &Own,
        _: Option<&LidarScan>,
        _: &Neighbours,
        goals: &[Vector3<f64>],
    ) {
        let arrived = |g: &Vector3<f64>| (g + self.offset - own.position).norm() < ARRIVED_M;
        while self.goal + 1 < goals.len() && arrived(&goals[self.goal]) {
            self.goal += 1;
        }
        self.done = goals.last().is_some_and(arrived);
    }

    fn beacon(&self, own: &Own) -> Beacon {
        let mut flags = BeaconFlags::empty();
        flags.set(BeaconFlags::DONE, self.done);
        Beacon {
            goal_index: self.goal as u32,
            flags,
            position: a3(&own.position),
            velocity: a3(&own.velocity),
            ..Default::default()
        }
    }

    fn decide(&mut self, own: &Own, _: &Neighbours, goals: &[Vector3<f64>]) -> Vector3<f64> {
        let Some(goal) = goals.get(self.goal) else {
            return Vector3::zeros();
        };
        // Proportional near the place, at most the scenario's speed.
        let to = goal + self.offset - own.position;
        let v = to * 2.0;
        if v.norm() > self.speed {
            v.normalize() * self.speed
        } else {
            v
        }
    }

    fn failure(&self) -> Option<&str> {
        None
    }
}

#[test]
fn a_method_of_ones_own_flies_on_the_swarm() {
    let s = scenario("los-follow");
    let max = s.max_steps;
    let mut swarm = Swarm::new(s, Translate::new);
    let done = |swarm: &Swarm<Translate>| swarm.living().iter().all(|&i| swarm.agents[i].done);
    while swarm.step < max && !done(&swarm) {
        swarm.step();
        assert_eq!(swarm.contact(), None, "step {}", swarm.step);
    }
    assert!(done(&swarm), "not done after {} steps", swarm.step);
    let leader = swarm.position(0);
    let goal = v3(*swarm.s.goal_list().last().expect("a goal"));
    assert!(
        (leader - goal).norm() < ARRIVED_M,
        "leader at {leader:?}, goal {goal:?}"
    );
}
