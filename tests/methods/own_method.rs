//! A swarm method of one's own, flown on the in-process swarm: the example
//! of docs/adding-a-method.md, kept compiling and flying by this test.
//!
//! `Translate`: every vehicle flies the leader's way to each goal, keeping
//! its place in the starting formation (its offset from vehicle 0). It
//! needs no neighbour at all, which makes it the smallest thing that
//! answers the [`Method`] trait; a real method reads `neighbours`.
//!
//! It is a third method the orchestrator has never heard of: its flight is
//! recorded by the orchestrator's own recorder, shown by the live view's
//! scene and drawn by the plots, through nothing but its [`MethodTraits`]
//! (no attribute leadership, no virtual leader), as a method added to the
//! registry would be.

use model::method::{Method, Own};
use model::neighbours::Neighbours;
use model::scenario::{LidarDefault, MethodTraits, Scenario};
use nalgebra::Vector3;
use orchestrator::flight_record::scene::SceneStyle;
use orchestrator::ground::Frame;
use orchestrator::recorder::Recorder;
use shared::msg::{
    Beacon, BeaconFlags, LidarScan, RecordFlags, Stamp, TelemetryHeader, VehicleRecord, a3, v3,
};

use crate::swarm::{Swarm, scenario};

/// Within this of its place at the last goal, a vehicle is done (m).
const ARRIVED_M: f64 = 0.05;

/// How the processes around it see `Translate`: what a third
/// `MethodKind::traits` arm would say.
const TRANSLATE: MethodTraits = MethodTraits {
    leads_by_attribute: false,
    beacon_round: false,
    lidar: LidarDefault::Everyone,
    virtual_leader: false,
};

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

/// Step `swarm.step`'s telemetry, as the world would publish it.
fn frame(swarm: &Swarm<Translate>) -> Frame {
    let record = |i: usize| VehicleRecord {
        id: i as u32,
        flags: RecordFlags::LIVE,
        position: a3(&swarm.position(i)),
        velocity: a3(&swarm.velocity(i)),
        attitude: [1.0, 0.0, 0.0, 0.0],
        obstacle_clearance: swarm.wall_clearance(i),
        ..Default::default()
    };
    Frame {
        header: TelemetryHeader {
            stamp: Stamp {
                step: swarm.step,
                sent_ns: 0,
            },
            ..Default::default()
        },
        records: (0..swarm.s.vehicles.len()).map(record).collect(),
    }
}

#[test]
fn a_third_method_is_recorded_shown_and_plotted_by_its_traits_alone() {
    let s = scenario("los-follow");
    let dir = tempfile::tempdir().unwrap();
    let source =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/los-follow.toml");
    std::fs::copy(source, dir.path().join("scenario.toml")).unwrap();
    let n = s.vehicles.len();
    let goals = s.goal_list().len() as u32;
    let mut rec = Recorder::new(dir.path(), TRANSLATE, n, Vec::new(), s.max_steps, goals).unwrap();
    let mut scene = SceneStyle::new(&s);
    let mut swarm = Swarm::new(s, Translate::new);
    let mut stored = None;
    while swarm.step < 200 {
        for i in 0..n {
            rec.beacon(swarm.beacon(i));
            scene.attribute(i as u32, swarm.beacon(i).attribute);
        }
        let f = frame(&swarm);
        let update = scene.vehicles(swarm.step, &f.records);
        assert_eq!(update.entities.len(), n, "one entity per vehicle");
        stored = rec.frame(f).unwrap().or(stored);
        swarm.step();
    }
    rec.flush().unwrap();
    assert_eq!(stored, Some(198), "every step but the last is stored");
    let trace = std::fs::read_to_string(dir.path().join("trace.csv")).unwrap();
    assert_eq!(
        trace.lines().count(),
        1 + 199 * n,
        "a header and a row per vehicle-step"
    );
    let pictures = orchestrator::plot::run_dir::plot_run(dir.path()).unwrap();
    assert!(!pictures.is_empty());
    for p in pictures {
        assert!(
            std::fs::metadata(&p).unwrap().len() > 1000,
            "{} is drawn",
            p.display()
        );
    }
}
