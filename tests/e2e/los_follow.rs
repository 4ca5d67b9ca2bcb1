//! `los-follow` flown as real processes, lock-step.

use crate::harness::{processes_mentioning, up};
use shared::outcome::Outcome;

#[test]
fn los_follow_flies_in_formation_to_the_goal() {
    let run = up("scenarios/los-follow.toml", "los-follow", &[]);
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert!(run.output.status.success());

    // Six distinct processes: five agents and the world.
    let mut pids = run.pids();
    pids.sort_unstable();
    pids.dedup();
    assert_eq!(pids.len(), 6, "{pids:?}");

    // The leader reaches the goal (within the 0.30 m tolerance).
    assert_eq!(run.summary["goals_reached"], 1);
    let leader = run.summary["agents"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["final_attribute"] == 1)
        .unwrap();
    let leader_id = leader["id"].as_u64().unwrap() as u32;
    let last = *run.of(leader_id).last().unwrap();
    let to_goal =
        ((last.x - 5.0).powi(2) + (last.y + 0.15).powi(2) + (last.z - 2.5).powi(2)).sqrt();
    assert!(
        to_goal <= 0.30 + 1e-9,
        "leader ends {to_goal:.3} m from the goal"
    );
    let goal_step = run.events("goal_reached")[0]["step"].as_u64().unwrap();

    // Every follower: error falls below 0.1 m by step 20 and stays below
    // 0.03 m from step 50 until the leader reaches the goal.
    for id in (0..5).filter(|&i| i != leader_id) {
        let rows = run.of(id);
        let start = rows[0].tracking_error;
        assert!(
            rows[20].tracking_error < 0.1,
            "follower {id} at step 20: {}",
            rows[20].tracking_error
        );
        assert!(
            rows[20].tracking_error < start,
            "follower {id} error did not fall"
        );
        for r in &rows[50..goal_step as usize] {
            assert!(
                r.tracking_error < 0.03,
                "follower {id} at step {}: {}",
                r.step,
                r.tracking_error
            );
        }
    }

    // No collision.
    assert_eq!(run.summary["collisions"].as_array().unwrap().len(), 0);
    assert!(run.summary["min_separation_m"].as_f64().unwrap() > 0.30);

    // Every child reaped, nothing left in the process table.
    for pid in run.pids() {
        assert!(
            !crate::harness::alive(pid),
            "process {pid} outlived the run"
        );
    }
    assert!(processes_mentioning(run.dir.to_str().unwrap()).is_empty());
}

#[test]
fn the_kinematic_world_applies_the_listing_update_exactly() {
    let run = up("scenarios/los-follow.toml", "los-follow-exact", &[]);
    // p(k+1) = p(k) + dt v(k): the next row's position from this row's command.
    for id in 0..5 {
        let rows = run.of(id);
        for w in rows.windows(2) {
            let (a, b) = (w[0], w[1]);
            for (p0, v, p1) in [
                (a.x, a.cmd_x, b.x),
                (a.y, a.cmd_y, b.y),
                (a.z, a.cmd_z, b.z),
            ] {
                assert_eq!(p1, p0 + 0.05 * v, "vehicle {id} step {}", a.step);
            }
        }
    }
}
