//! Any N: the generated grid swarm of `orchestrator gen grid` (a leader and its
//! followers in a grid, each agent hearing only its 8 nearest) flies to its
//! goal in lock-step on fixed attributes and the leader's relayed state.
//! Most followers never hear the leader; they must still hold their slots.

use crate::harness::{orchestrator, run_dir, up};
use shared::outcome::Outcome;

/// The floor for CI: a swarm of 64 processes on two cores.
const N: usize = 64;

#[test]
fn a_grid_swarm_on_eight_neighbours_each_flies_in_formation() {
    let out = orchestrator(&["gen", "grid", &N.to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = run_dir("grid-scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("grid.toml");
    std::fs::write(&file, &out.stdout).unwrap();
    let run = up(file.to_str().unwrap(), "grid", &[]);
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert_eq!(run.summary["collisions"].as_array().unwrap().len(), 0);
    // Eight rows deep: the back rows are many hops from the leader.
    let leader = run.of(0);
    let last = leader.last().unwrap().step;
    assert!(last > 100, "{last}");
    let far: Vec<u32> = (1..N as u32)
        .filter(|&id| {
            let a = &run.of(id)[0];
            (a.x.powi(2) + a.y.powi(2)).sqrt() > 3.0
        })
        .collect();
    assert!(far.len() >= 4, "{far:?}");
    // Every follower, relayed or not, keeps its slot within 0.15 m (three
    // steps of the leader's 1 m/s flight: the leader's state reaches the
    // back rows over up to eight relays) from step 10 on, ends on it, and
    // all of them moved with the leader.
    let last_step = leader.last().unwrap().step;
    for id in 1..N as u32 {
        let rows = run.of(id);
        let worst = rows
            .iter()
            .filter(|r| r.step >= 10)
            .map(|r| r.tracking_error)
            .fold(0.0, f64::max);
        assert!(worst < 0.15, "vehicle {id}: tracking error {worst:.3} m");
        let end = rows.iter().find(|r| r.step == last_step).unwrap();
        assert!(
            end.tracking_error < 0.01,
            "vehicle {id} ends {:.3} m off its slot",
            end.tracking_error
        );
        let moved = rows.last().unwrap().x - rows[0].x;
        assert!(
            moved > 0.8 * (leader.last().unwrap().x - leader[0].x),
            "vehicle {id} moved {moved:.2} m"
        );
    }
}
