//! No stranger on a run's topics: a process that is not part of
//! the run (this test's own), by the same user, opening a run's beacon or
//! command service to publish during the flight is refused by the service
//! itself, and the run's trace is the one it has without the stranger.

use std::time::{Duration, Instant};

use shared::msg::{Beacon, Command};
use shared::topic::Topics;

use crate::harness::{finish, scenario_with, spawn_up};

/// Agent 1 stops for 2 s after step 5 (lock-step waits for it, nothing
/// else changes): the stranger's moment, in both runs alike.
const STALL: &str = "[[faults]]\nagent = 1\nat_step = 5\nkind = \"stall\"\nms = 2000\n";

fn fly(name: &str, stranger: bool) -> Vec<u8> {
    let file = scenario_with("scenarios/los-follow.toml", name, STALL);
    let flying = spawn_up(&file, name, &[]);
    if stranger {
        let prefix = shared::run::prefix(flying.child.id());
        let trace = flying.dir.join("trace.csv");
        let until = Instant::now() + Duration::from_secs(60);
        while std::fs::read_to_string(&trace).map_or(0, |t| t.lines().count()) < 1 + 5 * 5 {
            assert!(Instant::now() < until, "the flight never reached step 5");
            std::thread::sleep(Duration::from_millis(10));
        }
        let cfg = runtime::ipc::run_config(&prefix).unwrap();
        let node = runtime::ipc::node(&cfg, "stranger").unwrap();
        // Sized as the run sizes them, so only the publisher limit refuses.
        let scenario = model::scenario::Scenario::load(std::path::Path::new(&file)).unwrap();
        let graph = model::scenario::NeighbourGraph::of(&scenario);
        let t = Topics::new(scenario.vehicles.len(), graph.max_degree());
        let beacon = runtime::ipc::publisher::<Beacon>(&node, &t.beacon(1));
        let command = runtime::ipc::publisher::<Command>(&node, &t.command(1));
        assert!(beacon.is_err(), "a stranger may publish agent 1's beacon");
        assert!(
            command.is_err(),
            "a stranger may publish agent 1's commands"
        );
    }
    let run = finish(flying);
    assert!(run.outcome().is_completed(), "{}", run.stderr());
    std::fs::read(run.dir.join("trace.csv")).unwrap()
}

#[test]
fn a_stranger_opening_a_beacon_or_command_service_to_publish_is_refused() {
    let alone = fly("stranger-none", false);
    let visited = fly("stranger-visits", true);
    assert!(alone == visited, "the stranger changed the trace");
}
