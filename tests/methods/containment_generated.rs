//! Containment at scale: swarms made by `orchestrator gen containment`
//! (topology and weights derived, nothing hand-written) pass the gap sized
//! for them in lock-step, every follower inside the leaders' hull from the
//! moment the formation first completes, no two bodies touching.

use model::hull::ConvexHull;
use model::scenario::{Scenario, VehicleRole};

use crate::containment::{ContainmentSwarm, containment_swarm};
use orchestrator::generate::containment::{Request, scenario};

/// What a generated swarm's flight measured.
#[derive(Debug)]
struct Measured {
    steps: u64,
    done: bool,
    failed: Option<String>,
    min_separation: f64,
    min_clearance: f64,
    /// The narrowest the swarm flew, as a share of its full width.
    min_scale: f64,
    /// Follower-steps inside the hull after the formation first completed,
    /// and all follower-steps since.
    inside: (u64, u64),
}

fn fly(swarm: &mut ContainmentSwarm) -> Measured {
    let ids = |role| -> Vec<usize> {
        (0..swarm.s.vehicles.len())
            .filter(|&i| swarm.s.vehicles[i].get_ref().role == role)
            .collect()
    };
    let (leaders, followers) = (ids(VehicleRole::Leader), ids(VehicleRole::Follower));
    let mut m = Measured {
        steps: 0,
        done: false,
        failed: None,
        min_separation: f64::INFINITY,
        min_clearance: f64::INFINITY,
        min_scale: 1.0,
        inside: (0, 0),
    };
    let mut complete_once = false;
    while swarm.step < swarm.s.max_steps {
        swarm.step();
        if let Some(f) = swarm.failed() {
            m.failed = Some(f.to_string());
            break;
        }
        let d = swarm.closest_pair().map_or(f64::INFINITY, |(_, _, d)| d);
        m.min_separation = m.min_separation.min(d);
        for i in swarm.living() {
            m.min_clearance = m.min_clearance.min(swarm.wall_clearance(i));
        }
        m.min_scale = m.min_scale.min(swarm.agents[0].lateral_scale());
        complete_once |= swarm.agents[0].is_complete();
        if complete_once {
            let corners: Vec<_> = leaders.iter().map(|&i| swarm.position(i).xy()).collect();
            let hull = ConvexHull::new(&corners).expect("the leaders span an area");
            let inside = followers
                .iter()
                .filter(|&&i| hull.signed_clearance(&swarm.position(i).xy()) > 0.0)
                .count();
            m.inside.0 += inside as u64;
            m.inside.1 += followers.len() as u64;
        }
        if swarm.living().iter().all(|&i| swarm.agents[i].is_done()) {
            m.done = true;
            break;
        }
    }
    m.steps = swarm.step;
    m
}

fn generated(leaders: u16, followers: u16) -> Scenario {
    let text = scenario(&Request {
        leaders,
        followers,
        gap: Some(None),
        turn_deg: None,
    });
    Scenario::parse_with(&text, "generated", world::validate).expect("a valid scenario")
}

fn passes_its_gap(leaders: u16, followers: u16) {
    let s = generated(leaders, followers);
    let radius = s.collision_radius;
    let mut swarm = containment_swarm(s);
    let m = fly(&mut swarm);
    println!("{leaders}+{followers}: {m:?}");
    assert_eq!(m.failed, None, "{m:?}");
    assert!(m.done, "not done after {} steps: {m:?}", m.steps);
    assert!(m.min_separation >= 2.0 * radius, "{m:?}");
    assert!(m.min_clearance > 0.0, "{m:?}");
    // The gap is sized so that the swarm must narrow to pass it.
    assert!(m.min_scale < 0.8, "{m:?}");
    assert!(m.inside.1 > 0 && m.inside.0 == m.inside.1, "{m:?}");
}

#[test]
fn a_generated_6_plus_26_swarm_passes_its_gap() {
    passes_its_gap(6, 26);
}

#[test]
fn a_generated_8_plus_56_swarm_passes_its_gap() {
    passes_its_gap(8, 56);
}
