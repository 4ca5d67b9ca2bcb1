//! The LOS leader-follower method (thesis ch. 3-4) flown by every agent in
//! one process over the world ([`crate::swarm`]): the same swarm flies
//! either method, or one of your own.

use model::los::method::LeaderFollower;
use model::method::Method;
use shared::msg::BeaconFlags;

use crate::swarm::{Swarm, scenario};

/// Flies bundled scenario `name` to its `max_steps`, or until every agent
/// is done; no vehicle may touch another, none may give up.
fn flies_to_the_goal(name: &str) {
    let s = scenario(name);
    let max = s.max_steps;
    let mut swarm = Swarm::new(s, LeaderFollower::new);
    let done = |swarm: &Swarm<LeaderFollower>| {
        let living = swarm.living();
        let flags = living.iter().map(|&i| swarm.beacon(i).flags);
        flags.into_iter().all(|f| f.contains(BeaconFlags::DONE))
    };
    while swarm.step < max && !done(&swarm) {
        swarm.step();
        assert_eq!(swarm.contact(), None, "{name}, step {}", swarm.step);
        let failed = swarm
            .living()
            .into_iter()
            .find_map(|i| swarm.agents[i].failure());
        assert_eq!(failed, None, "{name}, step {}", swarm.step);
    }
    assert!(done(&swarm), "{name}: not done after {} steps", swarm.step);
    println!("{name}: done at step {}", swarm.step);
}

#[test]
fn los_follow_reaches_the_goal_without_contact() {
    flies_to_the_goal("los-follow");
}

#[test]
fn los_chokepoint_passes_without_contact() {
    flies_to_the_goal("los-chokepoint");
}
