//! The containment method's decisions that need no swarm. Those that fly
//! one are in the tests crate (`tests/methods/containment.rs`), over the
//! world's physics and LiDAR.

use std::path::Path;

use super::decide::loss_failure;
use super::*;
use crate::containment::{Reattach, shrink_to_survivors_with};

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
