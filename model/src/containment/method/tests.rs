//! The containment method's decisions that need no swarm. Those that fly
//! one are in the tests crate (`tests/methods/containment.rs`), over the
//! world's physics and LiDAR.

use std::path::Path;

use super::decide::loss_failure;
use super::*;
use crate::containment::{loss::Reattach, loss::shrink_to_survivors_with};

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    Scenario::load(&path).unwrap()
}

#[test]
fn attributes_follow_file_order_and_v_starts_where_the_scenario_says() {
    let s = scenario("containment");
    let a: Vec<u16> = (0..8)
        .map(|i| Containment::new(&s, i).unwrap().attribute().unwrap().get())
        .collect();
    assert_eq!(a, vec![5, 6, 7, 8, 1, 2, 3, 4]);
    let c = Containment::new(&s, 0).unwrap();
    assert_eq!(c.virtual_position(), Vector3::new(-4.1, 0.0, 2.5));
    let own = Own {
        id: 0,
        step: 0,
        position: Vector3::new(-5.1, 0.375, 2.5),
        velocity: Vector3::zeros(),
        yaw: 0.0,
    };
    let b = c.beacon(&own);
    assert_eq!(
        (b.attribute, b.leader_id.get(), b.goal_index, b.scale),
        (5, Some(0), 0, 1.0)
    );
    assert_eq!(b.reference, [-4.1, 0.0, 2.5]);
    assert!(
        !b.flags.contains(BeaconFlags::FORMATION_COMPLETE),
        "nothing decided yet"
    );
}

#[test]
fn without_a_section_the_method_is_refused() {
    let mut s = scenario("containment");
    s.containment = None;
    assert!(matches!(Containment::new(&s, 0), Err(BuildError::NoSpec)));
}

#[test]
fn loss_errors_map_to_beacon_failure_codes() {
    // F2 hears only F1; losing F1 cuts it off from every leader.
    let f = crate::containment::loss::fixtures::chain();
    let alive = [false, true, true, true, true];
    let cut = shrink_to_survivors_with(&f, &alive, Reattach::Never, 0.4).unwrap_err();
    assert_eq!(loss_failure(&cut), Failure::FollowerCutOff);
    let few = shrink_to_survivors_with(&f, &[true, true, false, true, true], Reattach::Never, 0.4)
        .unwrap_err();
    assert_eq!(loss_failure(&few), Failure::TooFewLeaders);
}

/// A beacon of vehicle `id` at `step`, at `p` flying `v`.
fn heard(id: u32, step: u64, p: [f64; 3], v: [f64; 3]) -> Beacon {
    Beacon {
        id,
        stamp: shared::msg::Stamp { step, sent_ns: 0 },
        position: p,
        velocity: v,
        ..Default::default()
    }
}

#[test]
fn in_real_time_a_follower_does_not_fly_into_a_silent_one_where_it_stopped() {
    // F4 (vehicle 7) follows F2 (vehicle 5) in a column at 0.5 m/s. F2's
    // agent stalled after its beacon of step 16; the world flew its last
    // command 2 steps more (it answered step 15) or 3 and holds it at
    // x = 0.4 or 0.5, where F4 at step 20 is 0.4 m behind. Brought forward
    // for all 4 steps F2 would be at x = 0.6 and moving away, and F4 would
    // fly on to 0.3 m of it.
    let s = scenario("containment");
    let mut m = crate::registry::build(&s, 7, shared::clock::ClockMode::Realtime).unwrap();
    let u = [0.5, 0.0, 0.0];
    let mut n = Neighbours::new([1, 3, 4, 5], 8);
    n.accept(5, heard(5, 16, [0.2, 0.0, 2.25], u), 16);
    // F4 rests at the weighted mean of its neighbours with F2 brought
    // forward, so that its law flies it straight on.
    n.accept(4, heard(4, 20, [2.0, -1.2, 2.25], u), 20);
    n.accept(1, heard(1, 20, [0.0, 1.2, 2.25], u), 20);
    n.accept(3, heard(3, 20, [-1.3, 0.0, 2.25], u), 20);
    let own = Own {
        id: 7,
        step: 20,
        position: Vector3::new(0.0, 0.0, 2.25),
        velocity: Vector3::from(u),
        yaw: 0.0,
    };
    let v = m.decide(&own, &n, &[Vector3::new(9.5, 0.0, 2.5)]);
    let spec = s.containment.as_ref().unwrap();
    let clearance = ContainmentSetup::new(spec, s.collision_radius)
        .unwrap()
        .clearance;
    let sep = Separation::for_clearance(&clearance, s.dt);
    let stopped = Vector3::new(0.4, 0.0, 2.25);
    let closest = crate::containment::separation::min_distance(&(own.position - stopped), &v, s.dt);
    assert!(
        closest >= sep.distance_m - 1e-9,
        "F4 flies {v:?} to within {closest:.3} m of where F2 may have stopped"
    );
    assert!(v.x > 0.1, "it still closes up to the margin: {v:?}");
    assert!(m.keeps_clear_of_stale(), "and is not guarded after it");
}
