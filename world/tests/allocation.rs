//! The world's per-step path allocates nothing once warmed up
//! (ARCHITECTURE.md, "Cost of a step"): the lock-step stepper flies each bundled
//! LOS scenario's vehicles (LiDAR scans, contacts, integration, telemetry)
//! for a few hundred steps over ports whose agents answer every state at
//! once, and a counting global allocator counts what this thread allocates
//! in between. What iceoryx2 allocates inside its own ports is not counted
//! here (ARCHITECTURE.md says what it is).

use std::cell::Cell;
use std::time::Duration;

use model::scenario::Scenario;
use runtime::allocations::{Counting, allocations};
use runtime::clock::WallClock;
use runtime::ipc::Wake;
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{Command, LidarScan, RunCommand, Stamp};
use world::ports::{Arrival, Ports};
use world::sim::Sim;
use world::stepper::{Exit, Lateness, Stepper, StepperConfig};

#[global_allocator]
static COUNTING: Counting = Counting;

/// Steps flown before counting starts (buffers reach their size).
const WARM_UP: u64 = 50;
/// Steps counted.
const COUNTED: u64 = 300;

/// Every agent answers its state at once with a slow drift (+x, so the
/// vehicles keep their spacing), the recorder keeps up, nobody dies; the
/// orchestrator says stop once the counted steps are flown.
struct Answering {
    /// The commands answering the states published this step.
    answers: Vec<Arrival>,
    /// The one scan buffer every scan is cast into.
    scan: Box<LidarScan>,
    /// Telemetry published, i.e. steps finished.
    finished: Cell<u64>,
    /// Allocations counted when the warm-up ended and when the count did.
    counted: [Option<u64>; 2],
}

impl Ports for Answering {
    fn control(&self) -> Option<RunCommand> {
        match self.finished.get() {
            0 => Some(RunCommand::Start),
            n if n > WARM_UP + COUNTED => Some(RunCommand::Stop),
            _ => None,
        }
    }

    fn recorder_progress(&self) -> Option<u64> {
        self.finished.get().checked_sub(1)
    }

    fn publish_sensors(&mut self, sim: &Sim, i: usize, with_scan: bool) {
        let _state = sim.state(i);
        if with_scan && sim.vehicles[i].has_lidar {
            sim.scan(i, &mut self.scan);
        }
        self.answers.push(Arrival {
            index: i,
            command: Command {
                stamp: Stamp {
                    step: sim.step,
                    sent_ns: 0,
                },
                answers: Stamp {
                    step: sim.step,
                    sent_ns: 0,
                },
                id: i as u32,
                lease_steps: 10,
                velocity: [0.05, 0.0, 0.0],
            },
            at_ns: 0,
        });
    }

    fn drain_commands(&mut self, out: &mut Vec<Arrival>) {
        out.append(&mut self.answers);
    }

    fn publish_telemetry(&mut self, sim: &Sim, _: u32, _: u32, _: &Lateness) {
        for i in 0..sim.vehicles.len() {
            let _record = sim.record(i);
        }
        let n = self.finished.get() + 1;
        self.finished.set(n);
        if n == WARM_UP {
            self.counted[0] = Some(allocations());
        }
        if n == WARM_UP + COUNTED {
            self.counted[1] = Some(allocations());
        }
    }

    fn wait(&mut self, _: Duration) -> Option<Wake> {
        Some(Wake::Command)
    }

    fn gone(&mut self, _: &[u32]) -> Vec<u32> {
        Vec::new()
    }

    fn expect_commands(&mut self, _: u32) {}

    fn await_recorder(&mut self, _: bool) {}
}

/// Allocations of the world's steps after the warm-up, in `scenario`.
fn allocations_of(scenario: &str) -> u64 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../scenarios/{scenario}.toml"));
    let s = Scenario::load(&path).expect("a bundled scenario");
    let sim = Sim::new(&s).expect("its world");
    let ports = Answering {
        answers: Vec::with_capacity(s.vehicles.len()),
        scan: Box::default(),
        finished: Cell::new(0),
        counted: [None; 2],
    };
    let config = StepperConfig {
        scan_every: s.lidar.scan_every,
        ..StepperConfig::default()
    };
    let term = Termination::install().expect("signal handlers");
    let mut stepper = Stepper::new(sim, ports, WallClock, term, config);
    assert_eq!(
        stepper.run(ClockMode::Lockstep),
        Exit::Stopped,
        "{scenario}"
    );
    let [from, to] = stepper.ports.counted;
    to.zip(from)
        .map(|(t, f)| t - f)
        .expect("the counted steps flown")
}

#[test]
fn a_world_step_allocates_nothing() {
    let counts: Vec<(&str, u64)> = ["los-follow", "los-chokepoint"]
        .into_iter()
        .map(|s| (s, allocations_of(s)))
        .collect();
    assert!(
        counts.iter().all(|(_, n)| *n == 0),
        "allocations in {COUNTED} steps after {WARM_UP}: {counts:?}"
    );
}
