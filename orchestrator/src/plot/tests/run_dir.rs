//! A run directory as the orchestrator leaves it -> `PlotInput` -> PNGs.

use std::path::{Path, PathBuf};

use crate::plot::Role;
use crate::plot::run_dir::{load, plot_run};

const HEADER: &str =
    "step,t,id,attribute,formation,x,y,z,vx,vy,vz,cmd_x,cmd_y,cmd_z,tracking_error";

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name)
}

/// `vehicles` vehicles flying +x for `steps` steps; vehicle 0 has attribute 1
/// until `swap`, then vehicle 1 does.
fn run_dir(scenario_file: &str, vehicles: u32, steps: u64, swap: u64) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(scenario(scenario_file), dir.path().join("scenario.toml")).unwrap();
    let mut csv = format!("{HEADER}\n");
    for k in 0..steps {
        for id in 0..vehicles {
            let attribute = match (id, k >= swap) {
                (0, false) | (1, true) => 1,
                (0, true) => 2,
                (1, false) => 2,
                _ => id + 1,
            };
            let (x, y) = (-5.0 + 0.05 * k as f64, id as f64 * 0.5 - 1.0);
            let e = if attribute == 1 { 0.0 } else { 0.1 };
            csv.push_str(&format!(
                "{k},{t},{id},{attribute},spread,{x},{y},2.5,1.0,0,0,1.0,0,0,{e}\n",
                t = k as f64 * 0.05
            ));
        }
    }
    std::fs::write(dir.path().join("trace.csv"), csv).unwrap();
    let summary = serde_json::json!({
        "scenario": scenario_file,
        "outcome": "completed",
        "goals_reached": 1,
        "steps": steps,
        "sim_time_s": steps as f64 * 0.05,
        "wall_time_s": 1.0,
        "startup_s": 0.1,
        "flight_wall_time_s": 0.9,
        "collisions": [],
        "min_separation_m": 0.5,
        "min_obstacle_clearance_m": null,
        "agents": [],
        "assignment_disagreements": 0,
        "discarded_beacons": 0,
        "discarded_commands": 0,
        "run_dir": "",
        "prefix": "",
        "world_pid": 1,
        // A later build's kind among them ("fault_injected").
        "events": [
            {"step": 10, "kind": "formation_change", "from": "spread", "to": "line", "by": 0},
            {"step": swap, "kind": "attribute_change", "changes": {"0": [1, 2], "1": [2, 1]}, "leader": 1},
            {"step": swap, "kind": "goal_reached", "goal": 0},
            {"step": 30, "kind": "fault_injected", "agent": 3, "fault": "kill"},
        ],
    });
    std::fs::write(dir.path().join("summary.json"), summary.to_string()).unwrap();
    dir
}

#[test]
fn los_roles_follow_attribute_1_and_events_get_labels() {
    let dir = run_dir("los-chokepoint.toml", 5, 60, 40);
    let input = load(dir.path()).unwrap();
    assert_eq!(input.title, "los-chokepoint (completed)");
    assert_eq!(input.dt, 0.05);
    assert_eq!(input.obstacles.len(), 2);
    assert_eq!(input.obstacles[0].min, [2.0, 0.35, 0.0]);
    assert_eq!(input.goals.len(), 2);
    let role = |step: u64, id: u32| {
        input
            .rows
            .iter()
            .find(|r| r.step == step && r.id == id)
            .unwrap()
            .role
    };
    assert_eq!(role(0, 0), Role::Leader);
    assert_eq!(role(0, 1), Role::Follower);
    assert_eq!(role(50, 0), Role::Follower);
    assert_eq!(role(50, 1), Role::Leader);
    let labels: Vec<&str> = input.events.iter().map(|e| e.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "spread -> line",
            "leader → vehicle 1, 2 re-numbered",
            "goal 0 reached",
            "fault injected: agent 3, fault kill",
        ]
    );
}

#[test]
fn containment_roles_come_from_the_scenario() {
    let dir = run_dir("containment-turn.toml", 8, 20, 100);
    let input = load(dir.path()).unwrap();
    // Vehicles 0-3 are leaders, 4-7 followers, whatever their attribute.
    for r in &input.rows {
        let want = if r.id < 4 {
            Role::Leader
        } else {
            Role::Follower
        };
        assert_eq!(r.role, want, "vehicle {}", r.id);
    }
}

#[test]
fn plot_run_writes_four_pngs_into_the_run_directory() {
    let dir = run_dir("los-chokepoint.toml", 5, 60, 40);
    let paths = plot_run(dir.path()).unwrap();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.strip_prefix(dir.path()).unwrap().display().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "top.png",
            "tracking_error.png",
            "leader_velocity.png",
            "separation.png"
        ]
    );
    assert!(paths.iter().all(|p| p.metadata().unwrap().len() > 10_000));
}

#[test]
fn without_summary_json_there_are_no_events_and_no_outcome() {
    let dir = run_dir("los-chokepoint.toml", 2, 5, 100);
    std::fs::remove_file(dir.path().join("summary.json")).unwrap();
    let input = load(dir.path()).unwrap();
    assert_eq!(input.title, "los-chokepoint");
    assert!(input.events.is_empty());
}

#[test]
fn a_directory_without_a_scenario_is_not_a_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let err = load(dir.path()).unwrap_err();
    assert!(
        format!("{err:#}").contains("not a run directory"),
        "{err:#}"
    );
}
