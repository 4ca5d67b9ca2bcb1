//! Containment after a loss. Any one leader of
//! `containment-turn` and `containment-hexagon` killed before the first
//! gap, in it, just before the goal where the swarm re-labels and just
//! after it: the survivors fly on through the gaps and the re-labelling
//! to the last goal, with no collision. Real processes, lock-step.

use crate::harness::{Run, scenario_with, up};
use shared::outcome::Outcome;

fn kill_fault(agent: u32, step: u64) -> String {
    format!("[[faults]]\nagent = {agent}\nat_step = {step}\nkind = \"kill\"\n")
}

/// Every leader of `scenario` killed at `step`, one run each.
fn every_leader_lost(scenario: &str, leaders: u32, step: u64) {
    let stem = scenario
        .trim_start_matches("scenarios/")
        .trim_end_matches(".toml");
    for leader in 0..leaders {
        let name = format!("{stem}-kill-{leader}-at-{step}");
        let file = scenario_with(scenario, &name, &kill_fault(leader, step));
        let run = up(&file, &name, &[]);
        assert_flies_on(&run, leader, &name);
    }
}

fn assert_flies_on(run: &Run, lost: u32, name: &str) {
    assert_eq!(
        run.outcome(),
        Outcome::Completed,
        "{name}: {}",
        run.stderr()
    );
    assert_eq!(run.summary["goals_reached"], 2, "{name}");
    let collisions = run.summary["collisions"].as_array().unwrap();
    assert!(collisions.is_empty(), "{name}: {collisions:?}");
    assert_eq!(run.summary["assignment_disagreements"], 0, "{name}");
    let lost_events = run.events("agent_lost");
    assert!(
        lost_events.iter().any(|e| e["id"] == lost),
        "{name}: {lost_events:?}"
    );
    // The survivors keep the separation distance (two radii plus half the
    // 0.1 m margin) between each other, and off the walls.
    let separation = run.summary["min_separation_m"].as_f64().unwrap();
    assert!(separation > 0.34, "{name}: {separation}");
    let clearance = run.summary["min_obstacle_clearance_m"].as_f64().unwrap();
    assert!(clearance > 0.2, "{name}: {clearance}");
}

// containment-turn: the first gap is flown from about step 150 to 200, the
// swarm re-labels at the first goal at step 229 (without a loss).

#[test]
fn turn_leader_lost_before_the_gap() {
    every_leader_lost("scenarios/containment-turn.toml", 4, 40);
}

#[test]
fn turn_leader_lost_in_the_gap() {
    every_leader_lost("scenarios/containment-turn.toml", 4, 170);
}

#[test]
fn turn_leader_lost_before_the_relabelling() {
    every_leader_lost("scenarios/containment-turn.toml", 4, 220);
}

#[test]
fn turn_leader_lost_after_the_relabelling() {
    every_leader_lost("scenarios/containment-turn.toml", 4, 240);
}

// containment-hexagon: the gap from about step 140 to 195, the re-labelling
// at step 271.

#[test]
fn hexagon_leader_lost_before_the_gap() {
    every_leader_lost("scenarios/containment-hexagon.toml", 6, 40);
}

#[test]
fn hexagon_leader_lost_in_the_gap() {
    every_leader_lost("scenarios/containment-hexagon.toml", 6, 165);
}

#[test]
fn hexagon_leader_lost_before_the_relabelling() {
    every_leader_lost("scenarios/containment-hexagon.toml", 6, 260);
}

#[test]
fn hexagon_leader_lost_after_the_relabelling() {
    every_leader_lost("scenarios/containment-hexagon.toml", 6, 285);
}
