//! The containment method flown by every agent in one process over the
//! world's physics and LiDAR ([`crate::swarm`]): the unit tests of its
//! decisions that need a whole swarm (thesis ch. 5-6; docs/algorithms.md).

use model::containment::method::{Containment, VirtualRule};
use model::containment::separation::Separation;
use model::containment::setup::ContainmentSetup;
use model::hull::ConvexHull;
use model::method::Method;
use model::scenario::{Scenario, VehicleRole};
use nalgebra::Vector3;
use shared::msg::{BeaconFlags, Failure};

use crate::swarm::{Swarm, scenario};

/// Every vehicle flying the containment method.
pub(crate) type ContainmentSwarm = Swarm<Containment>;

/// The swarm of scenario `s`.
pub(crate) fn containment_swarm(s: Scenario) -> ContainmentSwarm {
    Swarm::new(s, |s, i| Containment::new(s, i).unwrap())
}

fn all_done(swarm: &ContainmentSwarm) -> bool {
    swarm.living().iter().all(|&i| swarm.agents[i].is_done())
}

/// Every living agent holds the same V, scale and attributes.
fn assert_agree(swarm: &ContainmentSwarm) {
    let living = swarm.living();
    let first = &swarm.agents[living[0]];
    for &i in &living[1..] {
        let a = &swarm.agents[i];
        let k = swarm.step;
        assert_eq!(
            a.virtual_position(),
            first.virtual_position(),
            "V, step {k}"
        );
        assert_eq!(a.lateral_scale(), first.lateral_scale(), "scale, step {k}");
        assert_eq!(a.digest(), first.digest(), "attributes, step {k}");
    }
}

fn ids_with(swarm: &ContainmentSwarm, role: VehicleRole) -> Vec<usize> {
    let ids = swarm.living().into_iter();
    ids.filter(|&i| swarm.s.vehicles[i].get_ref().role == role)
        .collect()
}

/// Smallest distance of a follower inside the leaders' xy hull.
fn containment_margin(swarm: &ContainmentSwarm) -> f64 {
    let corners: Vec<_> = ids_with(swarm, VehicleRole::Leader)
        .iter()
        .map(|&i| swarm.position(i).xy())
        .collect();
    let hull = ConvexHull::new(&corners).unwrap();
    ids_with(swarm, VehicleRole::Follower)
        .iter()
        .map(|&i| hull.signed_clearance(&swarm.position(i).xy()))
        .fold(f64::INFINITY, f64::min)
}

fn wall_clearance(swarm: &ContainmentSwarm) -> f64 {
    let living = swarm.living().into_iter();
    living
        .map(|i| swarm.wall_clearance(i))
        .fold(f64::INFINITY, f64::min)
}

fn separation(swarm: &ContainmentSwarm) -> f64 {
    swarm.closest_pair().map_or(f64::INFINITY, |(_, _, d)| d)
}

/// One line per living agent: id, attribute, position, velocity, V, scale.
fn print_step(swarm: &ContainmentSwarm) {
    for i in swarm.living() {
        let (p, v, a) = (swarm.position(i), swarm.velocity(i), &swarm.agents[i]);
        let n = a.attribute().map_or(0, |a| a.get());
        let vl = a.virtual_position();
        println!(
            "k={} id={i} a={n} p=({:.3},{:.3}) v=({:.3},{:.3}) V=({:.3},{:.3}) s={:.3} c={}",
            swarm.step,
            p.x,
            p.y,
            v.x,
            v.y,
            vl.x,
            vl.y,
            a.lateral_scale(),
            a.is_complete(),
        );
    }
}

/// What a flight measured.
#[derive(Debug, Default)]
struct FlightMeasures {
    steps: u64,
    min_margin: f64,
    min_wall: f64,
    min_separation: f64,
    min_scale: f64,
    /// The first contact: step, the pair, centre distance.
    contact: Option<(u64, usize, usize, f64)>,
}

/// Flies until every agent is done, someone fails, two vehicles touch,
/// or `max` steps. `SWARM_TRACE_FROM=<step>` prints every agent's state
/// from that step on (with `-- --nocapture`).
fn fly(swarm: &mut ContainmentSwarm, max: u64) -> FlightMeasures {
    let mut f = FlightMeasures {
        min_margin: f64::INFINITY,
        min_wall: f64::INFINITY,
        min_separation: f64::INFINITY,
        min_scale: 1.0,
        ..Default::default()
    };
    let verbose_from: Option<u64> = std::env::var("SWARM_TRACE_FROM")
        .ok()
        .and_then(|k| k.parse().ok());
    let mut complete_once = false;
    while swarm.step < max && !all_done(swarm) && swarm.failed().is_none() {
        swarm.step();
        assert_agree(swarm);
        let any = &swarm.agents[swarm.living()[0]];
        complete_once |= any.is_complete();
        if complete_once {
            f.min_margin = f.min_margin.min(containment_margin(swarm));
        }
        f.min_scale = f.min_scale.min(any.lateral_scale());
        f.min_wall = f.min_wall.min(wall_clearance(swarm));
        f.min_separation = f.min_separation.min(separation(swarm));
        if verbose_from.is_some_and(|k| swarm.step >= k) {
            print_step(swarm);
        }
        if let Some((i, j, d)) = swarm.contact() {
            f.contact = Some((swarm.step, i, j, d));
            break;
        }
    }
    f.steps = swarm.step;
    println!("{f:?} failed: {:?}", swarm.failed());
    f
}

#[test]
fn open_field_every_copy_of_v_agrees_and_followers_stay_contained() {
    let mut s = scenario("containment");
    s.obstacles.clear();
    let mut swarm = containment_swarm(s);
    let f = fly(&mut swarm, 600);
    assert!(all_done(&swarm), "{f:?}");
    assert!(f.min_margin > 0.0, "{f:?}");
    assert!(f.min_separation > 0.3, "{f:?}");
    let v = swarm.agents[0].virtual_position();
    assert!((v - Vector3::new(9.5, 0.0, 2.5)).norm() < 0.2, "{v}");
}

#[test]
fn thesis_chokepoint_shrinks_passes_and_restores() {
    let mut swarm = containment_swarm(scenario("containment"));
    let f = fly(&mut swarm, 1500);
    assert!(all_done(&swarm), "{f:?} {:?}", swarm.failed());
    assert!(f.min_scale < 1.0 / 3.0 + 1e-9, "{f:?}");
    assert_eq!(
        swarm.agents[3].lateral_scale(),
        1.0,
        "restored after the gap"
    );
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

#[test]
fn a_gap_too_narrow_fails_with_a_reason() {
    let mut s = scenario("containment");
    s.obstacles[0].get_mut().min[1] = 0.3;
    s.obstacles[1].get_mut().max[1] = -0.3;
    let mut swarm = containment_swarm(s);
    let f = fly(&mut swarm, 1500);
    let why = swarm
        .failed()
        .unwrap_or_else(|| panic!("no failure: {f:?}"))
        .to_string();
    assert!(
        why.contains("blocked") || why.contains("impassable"),
        "{why}"
    );
    let scaler = swarm
        .agents
        .iter()
        .position(|a| a.failure().is_some())
        .unwrap();
    assert!(swarm.beacon(scaler).flags.contains(BeaconFlags::FAILED));
    assert!(f.min_wall > 0.3, "{f:?}");
}

#[test]
fn the_turn_relabels_every_agent_alike() {
    let mut swarm = containment_swarm(scenario("containment-turn"));
    let before: Vec<_> = swarm.agents.iter().map(|a| a.attribute()).collect();
    let f = fly(&mut swarm, 3000);
    assert!(all_done(&swarm), "{f:?} {:?}", swarm.failed());
    let after: Vec<_> = swarm.agents.iter().map(|a| a.attribute()).collect();
    assert_ne!(before, after);
    assert_eq!(swarm.agents[0].goal_index(), 2);
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

/// Real time: the keeper announces the attribute change at a goal in its
/// beacons until it has re-labelled, a step or two. An agent that heard
/// none of those (late on a loaded machine, it read the keeper's beacon of
/// the step before and then the one after) must re-label all the same,
/// from the same step's beacons, or it keeps the old attributes for good
/// and two vehicles hold each of two slots.
#[test]
fn in_real_time_an_agent_that_missed_the_announcement_relabels_alike() {
    let s = scenario("containment-turn");
    let mut swarm = Swarm::new(s, |s, i| {
        Containment::new(s, i)
            .unwrap()
            .with_rule(VirtualRule::Keeper)
    });
    swarm.step();
    let keeper = swarm.beacon(0).leader_id.get().expect("a keeper") as usize;
    let deaf = (keeper + 3) % swarm.agents.len();
    let announced = (0..3000).find(|_| {
        swarm.step();
        swarm.beacon(keeper).flags.contains(BeaconFlags::RELABEL)
    });
    assert!(announced.is_some(), "no re-label announced");
    // Deaf while the keeper announces and re-labels.
    swarm.deaf = vec![deaf];
    while swarm.beacon(keeper).flags.contains(BeaconFlags::RELABEL) {
        swarm.step();
    }
    swarm.step();
    swarm.deaf.clear();
    // The keeper's V reaches the others a step late here, so not
    // `fly`'s agreement to the bit: the same attributes at every step
    // from the deaf one's re-label on, and no contact.
    let agreed = |swarm: &ContainmentSwarm| {
        let d = swarm.agents[keeper].digest();
        swarm.agents.iter().all(|a| a.digest() == d)
    };
    while !agreed(&swarm) && swarm.step < 3000 {
        swarm.step();
    }
    let relabelled = swarm.step;
    while swarm.step < 3000 && !all_done(&swarm) && swarm.failed().is_none() {
        swarm.step();
        assert!(
            agreed(&swarm),
            "attributes split again at step {}",
            swarm.step
        );
        assert_eq!(swarm.contact(), None, "step {}", swarm.step);
    }
    assert!(all_done(&swarm), "{:?}", swarm.failed());
    assert!(relabelled < 3000, "the deaf agent kept its attributes");
    assert_eq!(swarm.agents[deaf].goal_index(), 2);
}

#[test]
fn losing_a_leader_shrinks_to_the_survivors() {
    let mut s = scenario("containment");
    s.obstacles.clear();
    let mut swarm = containment_swarm(s);
    fly(&mut swarm, 60);
    swarm.kill(0); // L5, the front-right leader and scaler
    let f = fly(&mut swarm, 800);
    assert!(all_done(&swarm), "{f:?} {:?}", swarm.failed());
    let roster = swarm.agents[1].formation().roster();
    assert_eq!((roster.followers(), roster.leaders()), (4, 3));
    // L7 (id 2) was promoted to the front-right vertex: the new scaler.
    assert!(swarm.agents[2].scaler() == Some(2));
    assert!(f.min_separation > 0.3, "{f:?}");
}

#[test]
fn fewer_than_three_leaders_fail_with_a_reason() {
    let mut s = scenario("containment");
    s.obstacles.clear();
    let mut swarm = containment_swarm(s);
    fly(&mut swarm, 30);
    swarm.kill(1);
    swarm.kill(3);
    swarm.step();
    let why = swarm.agents[4].failure().unwrap();
    assert!(why.contains("only 2 leaders survive"), "{why}");
    let b = swarm.beacon(4);
    assert!(b.flags.contains(BeaconFlags::FAILED));
    assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
}

/// L5 (vehicle 0), the front-right leader and scaler, dies
/// before the gap; L7 takes its vertex and the three shrink through.
#[test]
fn front_right_leader_lost_before_the_gap_the_three_pass_it() {
    let mut swarm = containment_swarm(scenario("containment"));
    fly(&mut swarm, 21);
    swarm.kill(0);
    let f = fly(&mut swarm, 1500);
    assert!(all_done(&swarm), "{f:?} {:?}", swarm.failed());
    let roster = swarm.agents[1].formation().roster();
    assert_eq!((roster.followers(), roster.leaders()), (4, 3));
    assert!(
        swarm.agents[1].scaler() == Some(2),
        "L7 is the new front-right"
    );
    assert!(f.min_scale < 0.34, "{f:?}");
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

/// F2 (vehicle 5) dies; the other three stay inside the hull
/// (with F2's edges gone F1 and F3 used to rest on the rectangle's
/// edge, so the formation was never complete again).
#[test]
fn follower_lost_the_rest_close_up_and_pass() {
    let mut swarm = containment_swarm(scenario("containment"));
    fly(&mut swarm, 31);
    swarm.kill(5);
    let f = fly(&mut swarm, 1500);
    assert!(all_done(&swarm), "{f:?} {:?}", swarm.failed());
    let roster = swarm.agents[0].formation().roster();
    assert_eq!((roster.followers(), roster.leaders()), (3, 4));
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

/// Two leaders lost one after the other: the second loss leaves two.
#[test]
fn two_leaders_lost_fail_with_too_few_leaders() {
    let mut swarm = containment_swarm(scenario("containment"));
    fly(&mut swarm, 21);
    swarm.kill(0);
    fly(&mut swarm, 41);
    assert!(swarm.failed().is_none());
    swarm.kill(1);
    swarm.step();
    for i in swarm.living() {
        let b = swarm.beacon(i);
        assert!(b.flags.contains(BeaconFlags::FAILED), "agent {i}");
        assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
    }
}

/// Survivors in real time may notice two losses at one step or at two:
/// either way they must end with the same formation.
#[test]
fn losses_noticed_apart_or_together_shrink_alike() {
    let mut apart = containment_swarm(scenario("containment-hexagon"));
    fly(&mut apart, 30);
    let mut together = containment_swarm(scenario("containment-hexagon"));
    fly(&mut together, 30);
    apart.kill(1);
    apart.step();
    apart.kill(7);
    apart.step();
    together.kill(1);
    together.kill(7);
    together.step();
    let (a, b) = (&apart.agents[0], &together.agents[0]);
    assert!(a.failure().is_none() && b.failure().is_none());
    assert_eq!(a.formation(), b.formation());
    assert_eq!(a.assignment(), b.assignment());
}

#[test]
fn hexagon_passes_and_turns() {
    let mut swarm = containment_swarm(scenario("containment-hexagon"));
    let f = fly(&mut swarm, 3000);
    assert!(all_done(&swarm), "{f:?} {:?}", swarm.failed());
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

/// The laws' command is flown bit for bit whenever no two bodies come
/// within the separation distance, and without a loss nobody crosses
/// and every re-labelling keeps its least-distance match: the bundled
/// flights are the thesis's.
#[test]
fn without_a_loss_nobody_yields() {
    for name in ["containment", "containment-turn", "containment-hexagon"] {
        let mut swarm = containment_swarm(scenario(name));
        let f = fly(&mut swarm, 3000);
        assert!(all_done(&swarm), "{name}: {f:?}");
        for (i, a) in swarm.agents.iter().enumerate() {
            assert_eq!(a.yielded(), 0, "{name}: agent {i}");
            assert!(a.crossing().is_empty(), "{name}: agent {i}");
        }
    }
}

/// Every vehicle of `name` lost, one per flight, after each of `steps`:
/// the survivors fly the mission to its last goal with no contact and
/// no wall touched. Vehicles are never closer than the separation
/// distance (containment::separation) once the loss is known.
fn every_single_loss(name: &str, steps: &[u64]) {
    let s = scenario(name);
    let sep = Separation::for_clearance(
        &ContainmentSetup::new(s.containment.as_ref().unwrap(), s.collision_radius)
            .unwrap()
            .clearance,
        s.dt,
    );
    for who in 0..s.vehicles.len() {
        for &at in steps {
            let mut swarm = containment_swarm(s.clone());
            fly(&mut swarm, at + 1);
            swarm.kill(who);
            let f = fly(&mut swarm, 3000);
            let what = format!("{name}, vehicle {who} lost at step {at}: {f:?}");
            assert_eq!(f.contact, None, "{what}");
            assert_eq!(swarm.failed(), None, "{what}");
            assert!(all_done(&swarm), "{what}");
            assert_eq!(
                swarm.agents[swarm.living()[0]].goal_index(),
                s.goal_list().len()
            );
            assert!(f.min_separation >= sep.distance_m - 1e-9, "{what}");
            assert!(f.min_wall > 0.25, "{what}");
        }
    }
}

/// Before the gap, in it, leaving it (a rear leader dragged
/// back by a leader crossing to its new vertex used to clip the wall).
#[test]
fn containment_any_single_loss_flies_on() {
    every_single_loss("containment", &[5, 40, 170, 210]);
}

/// Before the first gap, in it, before and after the
/// re-labelling at the first goal (step 229), in the second gap.
#[test]
fn containment_turn_any_single_loss_flies_on() {
    every_single_loss("containment-turn", &[40, 170, 220, 235, 280]);
}

/// Before the gap, in it, before and after the re-labelling (step 271).
#[test]
fn containment_hexagon_any_single_loss_flies_on() {
    every_single_loss("containment-hexagon", &[40, 165, 260, 285]);
}

/// A second leader lost after the re-labelling leaves two: every
/// survivor gives up at that step, before anyone touches.
#[test]
fn a_second_leader_lost_after_the_turn_fails_at_once() {
    let mut swarm = containment_swarm(scenario("containment-turn"));
    fly(&mut swarm, 41);
    swarm.kill(0);
    while swarm.agents[1].goal_index() == 0 && swarm.step < 1000 {
        swarm.step();
        assert_eq!(swarm.contact(), None, "step {}", swarm.step);
    }
    let turned = swarm.step;
    let f = fly(&mut swarm, turned + 5);
    assert_eq!((f.contact, swarm.failed()), (None, None), "{f:?}");
    assert_eq!(swarm.agents[1].goal_index(), 1, "past the first goal");
    swarm.kill(1);
    swarm.step();
    assert_eq!(swarm.contact(), None);
    for i in swarm.living() {
        let b = swarm.beacon(i);
        assert!(b.flags.contains(BeaconFlags::FAILED), "agent {i}");
        assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
    }
}

/// `name` with a channel fault on `agent` from step 79 on, as the soak
/// draws them.
fn with_radio_fault(name: &str, agent: u32, kind: &str, percent: f64) -> Scenario {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    let text = std::fs::read_to_string(path).unwrap();
    let fault = format!(
        "\n[[faults]]\nagent = {agent}\nat_step = 79\nkind = \"{kind}\"\npercent = {percent:.1}\n"
    );
    Scenario::parse(&(text + &fault), name).unwrap()
}

#[test]
fn one_vehicles_lost_or_corrupted_beacons_the_swarm_flies_on_agreeing() {
    // The scaler (L5, id 0), a rear leader (L8, id 3), a follower (F1,
    // id 4): every copy of V, the scale and the attributes stay one, and
    // the swarm passes the gap.
    for kind in ["drop-beacons", "corrupt-beacons"] {
        for agent in [0, 3, 4] {
            let s = with_radio_fault("containment", agent, kind, 30.0);
            let mut swarm = containment_swarm(s);
            let f = fly(&mut swarm, 1500);
            let what = format!("{kind} on agent {agent}: {f:?} {:?}", swarm.failed());
            assert!(all_done(&swarm), "{what}");
            assert!(f.contact.is_none() && f.min_wall > 0.3, "{what}");
        }
    }
}
