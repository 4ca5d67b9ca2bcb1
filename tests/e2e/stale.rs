//! Real time, neighbours gone silent (docs/algorithms.md §8): a stalled
//! containment agent's vehicle flies on and stops where the world holds it,
//! and a vehicle whose beacons are lost flies on unheard. Nobody may fly
//! into either, nor into a vehicle one of them holds up. Each fixture is a
//! soak draw that collided before; the runs end at `max_steps`, past the
//! collision, and only the absence of contact is asserted (timing on a
//! loaded machine is no part of it).

use crate::harness::{Run, fixture_path, up};

fn fly(fixture: &str) -> Run {
    let file = fixture_path(fixture).display().to_string();
    up(&file, &format!("stale-{fixture}"), &["--clock", "realtime"])
}

fn assert_no_collision(run: &Run) {
    let collisions = run.summary["collisions"].as_array().unwrap();
    assert!(
        collisions.is_empty(),
        "{}\n{collisions:?}\n{}",
        run.outcome(),
        run.stderr()
    );
}

/// F4 flies 0.46 m behind F2 when F2's agent stalls for a second: F2's
/// vehicle flies its last command until the world holds it, and F4 had
/// flown past where F2 was last heard.
#[test]
fn a_stalled_containment_follower_is_not_flown_into() {
    let run = fly("containment-stall");
    assert_no_collision(&run);
    assert!(
        run.summary["real_time"]["held_vehicle_steps"].as_u64() > Some(0),
        "the stalled follower's vehicle was held: {}",
        run.outcome()
    );
}

/// Four of F1's beacons in a row are lost at the gap: the followers behind
/// it must not stop dead in front of the rear leader behind them, which
/// outranks them and counts on them flying on.
#[test]
fn followers_behind_a_silent_one_are_not_stopped_in_front_of_a_leader() {
    let run = fly("hexagon-drop-beacons");
    assert_no_collision(&run);
}
