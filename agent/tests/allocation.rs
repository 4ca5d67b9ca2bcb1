//! An agent's per-step path allocates nothing once warmed up
//! (ARCHITECTURE.md, "Cost of a step"): each bundled LOS vehicle's [`Pilot`]
//! flies a few hundred lock-step steps over a link that plays the rest of
//! the swarm from buffers made before the flight, and a counting global
//! allocator counts what this thread allocates in between.

use std::time::Duration;

use agent::link::{Health, Link};
use agent::protocol::{Ending, Pilot, PilotConfig};
use model::scenario::{NeighbourGraph, Scenario};
use runtime::allocations::{Counting, allocations};
use runtime::clock::WallClock;
use runtime::ipc::Wake;
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{
    Beacon, Command, LidarScan, MAX_BEAMS, Mission, RunCommand, Stamp, VehicleFlags, VehicleState,
};

#[global_allocator]
static COUNTING: Counting = Counting;

/// Steps flown before counting starts (buffers reach their size).
const WARM_UP: u64 = 50;
/// Steps counted.
const COUNTED: u64 = 300;

/// The rest of the swarm as one vehicle's link sees it in lock-step: the
/// world serves the vehicle's state (flown kinematically from its
/// commands) and a scan of open space whenever one is due; every neighbour
/// hovers where the scenario starts it and beacons every step, its beacon of
/// step k in once this vehicle's own is out (as the step board has it).
struct PlayedSwarm {
    id: u32,
    dt: f64,
    has_lidar: bool,
    /// The neighbours' beacons, their stamps set each step.
    neighbours: Vec<Beacon>,
    goals: Vec<[f64; 3]>,
    position: [f64; 3],
    velocity: [f64; 3],
    /// The step whose state is served next, and whether it is out.
    step: u64,
    state_out: bool,
    beacons_out: bool,
    scan: Box<LidarScan>,
    started: bool,
    /// Allocations counted when the current step's state went out.
    at_state: u64,
    /// Each step's allocations, and whether its decision changed the
    /// assignment or the goal (its successor's beacon says so): a new
    /// assignment is a new map, and allocates.
    steps: Vec<(u64, bool)>,
    /// The assignment digest and goal the last beacon carried.
    last_said: Option<(u64, u32)>,
}

impl PlayedSwarm {
    fn new(s: &Scenario, id: u32, neighbours: &[u32]) -> Self {
        let start = |j: u32| s.vehicles[j as usize].get_ref().position;
        let mut scan = Box::<LidarScan>::default();
        scan.max_range = s.lidar.max_range as f32;
        scan.beams = s.lidar.beams;
        for ranges in scan.ranges.iter_mut() {
            ranges[..MAX_BEAMS.min(s.lidar.beams as usize)].fill(s.lidar.max_range as f32);
        }
        Self {
            id,
            dt: s.dt,
            has_lidar: s.has_lidar(id),
            neighbours: neighbours
                .iter()
                .map(|&j| Beacon {
                    id: j,
                    position: start(j),
                    ..Default::default()
                })
                .collect(),
            goals: s.goal_list().to_vec(),
            position: start(id),
            velocity: [0.0; 3],
            step: 0,
            state_out: false,
            beacons_out: false,
            scan,
            started: false,
            at_state: 0,
            steps: Vec::with_capacity((WARM_UP + COUNTED + 4) as usize),
            last_said: None,
        }
    }

    /// Closes the last step's count as the next state goes out.
    fn note_count(&mut self) {
        let now = allocations();
        if self.step > 0 {
            let changed = self.steps.last().is_some_and(|(_, c)| *c);
            if let Some(last) = self.steps.last_mut() {
                *last = (now - self.at_state, changed);
            }
        }
        self.steps.push((0, false));
        self.at_state = now;
    }

    /// Allocations of the counted steps that changed nothing, and how many
    /// counted steps changed the assignment or the goal.
    fn counted(&self) -> (u64, usize) {
        let counted = &self.steps[WARM_UP as usize..(WARM_UP + COUNTED) as usize];
        let quiet = counted.iter().filter(|(_, changed)| !changed);
        let changes = counted.iter().filter(|(_, changed)| *changed).count();
        (quiet.map(|(n, _)| n).sum(), changes)
    }
}

impl Link for PlayedSwarm {
    fn state(&mut self) -> Option<VehicleState> {
        if self.state_out || !self.started {
            return None;
        }
        self.state_out = true;
        self.beacons_out = false;
        self.note_count();
        self.scan.stamp = Stamp::now(self.step);
        Some(VehicleState {
            stamp: Stamp::now(self.step),
            id: self.id,
            flags: VehicleFlags::empty(),
            t: self.step as f64 * self.dt,
            position: self.position,
            velocity: self.velocity,
            attitude: [1.0, 0.0, 0.0, 0.0],
            body_rates: [0.0; 3],
        })
    }

    fn poll_scan(&mut self) -> Option<u64> {
        self.has_lidar.then_some(self.scan.stamp.step)
    }

    fn last_scan(&self) -> Option<&LidarScan> {
        self.has_lidar.then_some(&*self.scan)
    }

    fn command(&mut self, c: &Command) {
        for k in 0..3 {
            self.position[k] += self.dt * c.velocity[k];
        }
        self.velocity = c.velocity;
        self.step += 1;
        self.state_out = false;
    }

    fn broadcast(&mut self, b: &Beacon) {
        self.beacons_out = self.state_out;
        let said = (b.assignment_hash, b.goal_index);
        if self.last_said.is_some_and(|last| last != said) {
            // The previous step's decision changed what this one says.
            let previous = self.steps.len().checked_sub(2);
            if let Some(s) = previous.and_then(|i| self.steps.get_mut(i)) {
                s.1 = true;
            }
        }
        self.last_said = Some(said);
    }

    fn expect_beacons(&mut self, _: u64, _: u32) {}

    fn beacons(&mut self, out: &mut Vec<(u32, Beacon)>) {
        if !std::mem::take(&mut self.beacons_out) {
            return;
        }
        for b in &mut self.neighbours {
            b.stamp = Stamp::now(self.step);
            out.push((b.id, *b));
        }
    }

    fn mission(&mut self) -> Option<Mission> {
        Some(Mission::new(&self.goals))
    }

    fn control(&mut self) -> Option<RunCommand> {
        if !std::mem::replace(&mut self.started, true) {
            return Some(RunCommand::Start);
        }
        (self.step > WARM_UP + COUNTED).then_some(RunCommand::Stop)
    }

    fn announce_ready(&mut self) {}

    fn health(&mut self, _: &[u32]) -> Health {
        Health::default()
    }

    fn wait(&mut self, _: Duration) -> Option<Wake> {
        // Everything the protocol waits for is there when it looks.
        None
    }
}

/// Allocations of vehicle `id`'s steps after the warm-up that changed
/// neither its assignment nor its goal, in `scenario`; and how many did.
fn allocations_of(scenario: &str, id: u32) -> (u64, usize) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../scenarios/{scenario}.toml"));
    let s = Scenario::load(&path).expect("a bundled scenario");
    let neighbours = NeighbourGraph::of(&s).neighbours(id).to_vec();
    let cfg = PilotConfig::new(&s, id, ClockMode::Lockstep, neighbours.clone());
    let mut link = PlayedSwarm::new(&s, id, &neighbours);
    let mut method = model::registry::build(&s, id, ClockMode::Lockstep).expect("its method");
    let term = Termination::install().expect("signal handlers");
    let ending = Pilot::new(cfg, &mut link, method.as_mut(), &WallClock, term).fly();
    assert_eq!(ending, Ending::Stopped, "{scenario}, vehicle {id}");
    link.counted()
}

#[test]
fn an_los_vehicle_step_allocates_nothing() {
    let counts: Vec<(&str, u32, (u64, usize))> = ["los-follow", "los-chokepoint"]
        .into_iter()
        .flat_map(|s| (0..5).map(move |id| (s, id, allocations_of(s, id))))
        .collect();
    assert!(
        counts.iter().all(|(_, _, (n, _))| *n == 0),
        "allocations in {COUNTED} steps after {WARM_UP} (scenario, vehicle, (count, steps \
         that changed the assignment or goal)): {counts:?}"
    );
    // The steps that did change something are few: the rest were counted.
    assert!(
        counts.iter().all(|(_, _, (_, changed))| *changed < 5),
        "{counts:?}"
    );
}
