//! The thesis's containment runs (ch. 5-6: tables 5.1-5.2 start, the
//! 2.0 m chokepoint, the turn) flown by every agent's containment method
//! over the world, with the thesis rectangle and its spacing-gain table.
//! These were once flown by a simulator of the laws alone (one process
//! deciding for everyone); the assertions are that simulator's.

use model::containment::spec::SpacingGain;
use model::hull::ConvexHull;
use model::scenario::{Scenario, VehicleRole};
use nalgebra::Vector3;
use shared::msg::Failure;

use crate::containment::{ContainmentSwarm, containment_swarm as swarm};
use crate::swarm::scenario;

/// The thesis's first goal.
const GOAL1: [f64; 3] = [9.5, 0.0, 2.5];

/// The bundled thesis scenario with its boxes' gap set to `gap` (two
/// boxes x ∈ [2, 4], the gap centred on y = 0), or none.
fn thesis(gap: Option<f64>) -> Scenario {
    let mut s = scenario("containment");
    match gap {
        Some(gap) => {
            s.obstacles[0].get_mut().min[1] = gap / 2.0;
            s.obstacles[1].get_mut().max[1] = -gap / 2.0;
        }
        None => s.obstacles.clear(),
    }
    s
}

/// What a run measured, as the laws-only simulator did.
#[derive(Debug)]
struct ThesisRun {
    steps: u64,
    /// Nearest obstacle to any body centre, m.
    min_wall_m: f64,
    /// Nearest two body centres, m.
    min_pair_m: f64,
    min_lateral: f64,
    /// The formation was complete at the last decision before the end.
    complete: bool,
    /// Steps at which a goal's attribute change was made.
    reassigned_at: Vec<u64>,
    /// Largest leader travel from the attribute change until the
    /// formation was complete again.
    settle_travel_m: Option<f64>,
}

fn leaders(swarm: &ContainmentSwarm) -> Vec<usize> {
    let v = &swarm.s.vehicles;
    (0..v.len())
        .filter(|&i| v[i].get_ref().role == VehicleRole::Leader)
        .collect()
}

/// Flies until V's last goal, a failure or `max` steps.
fn run(swarm: &mut ContainmentSwarm, max: u64) -> ThesisRun {
    let mut r = ThesisRun {
        steps: 0,
        min_wall_m: f64::INFINITY,
        min_pair_m: f64::INFINITY,
        min_lateral: 1.0,
        complete: false,
        reassigned_at: Vec::new(),
        settle_travel_m: None,
    };
    let mut at_reassign: Option<Vec<Vector3<f64>>> = None;
    let n = swarm.agents.len();
    while swarm.step < max && !swarm.agents[0].is_done() && swarm.failed().is_none() {
        let goal = swarm.agents[0].goal_index();
        r.complete = swarm.agents[0].is_complete();
        swarm.step();
        if swarm.agents[0].goal_index() != goal && !swarm.agents[0].is_done() {
            r.reassigned_at.push(swarm.step);
            at_reassign = Some((0..n).map(|i| swarm.position(i)).collect());
        }
        if let Some(start) = &at_reassign
            && r.settle_travel_m.is_none()
            && swarm.agents[0].is_complete()
        {
            let travel = leaders(swarm)
                .into_iter()
                .map(|i| (swarm.position(i) - start[i]).norm());
            r.settle_travel_m = Some(travel.fold(0.0, f64::max));
        }
        for i in 0..n {
            r.min_wall_m = r
                .min_wall_m
                .min(swarm.wall_clearance(i) + swarm.world.radius);
        }
        let pair = swarm.closest_pair().map_or(f64::INFINITY, |(_, _, d)| d);
        r.min_pair_m = r.min_pair_m.min(pair);
        r.min_lateral = r.min_lateral.min(swarm.agents[0].lateral_scale());
    }
    r.steps = swarm.step;
    println!("{r:?} failed: {:?}", swarm.failed());
    r
}

/// Every follower strictly inside the leaders' xy hull.
fn followers_inside(swarm: &ContainmentSwarm) -> bool {
    let corners: Vec<_> = leaders(swarm)
        .iter()
        .map(|&i| swarm.position(i).xy())
        .collect();
    let hull = ConvexHull::new(&corners).unwrap();
    let v = &swarm.s.vehicles;
    (0..v.len())
        .filter(|&i| v[i].get_ref().role == VehicleRole::Follower)
        .all(|i| hull.strictly_contains(&swarm.position(i).xy()))
}

fn check_open_field(gain: SpacingGain) {
    let mut s = thesis(None);
    s.containment.as_mut().unwrap().spacing_gain = gain;
    let radius = s.collision_radius;
    let mut swarm = swarm(s);
    let r = run(&mut swarm, 2000);
    let v = swarm.agents[0].virtual_position();
    assert!(swarm.agents[0].is_done(), "{gain:?}: V at {v} after {r:?}");
    assert!((v - Vector3::from(GOAL1)).norm() < 0.2, "{v}");
    assert!(r.complete, "{gain:?}");
    assert!(followers_inside(&swarm));
    assert!(r.min_pair_m > 2.0 * radius, "{gain:?}: {r:?}");
}

#[test]
fn containment_open_field_reaches_goal() {
    check_open_field(SpacingGain::Off);
    check_open_field(SpacingGain::ThesisTable);
}

#[test]
fn containment_formation_completes_before_v_moves() {
    let mut swarm = swarm(thesis(None));
    let start = swarm.agents[0].virtual_position();
    let mut first_move = None;
    for _ in 0..400 {
        let was_complete = swarm.agents[0].is_complete();
        swarm.step();
        if first_move.is_none() && swarm.agents[0].virtual_position() != start {
            assert!(was_complete);
            first_move = Some(swarm.step);
        }
    }
    let step = first_move.expect("V starts moving");
    println!("formation complete, V moves from step {step}");
    assert!(step > 1);
}

#[test]
fn containment_chokepoint_shrinks_and_passes() {
    let s = thesis(Some(2.0));
    let radius = s.collision_radius;
    let mut swarm = swarm(s);
    let r = run(&mut swarm, 3000);
    assert_eq!(swarm.failed(), None);
    assert!(swarm.agents[0].is_done(), "{r:?}");
    assert!(r.min_lateral <= 0.5 + 1e-9, "{r:?}");
    assert!(r.min_wall_m > radius, "{r:?}");
    assert!(r.min_pair_m > 2.0 * radius, "{r:?}");
}

#[test]
fn containment_restores_width_once_nothing_is_in_view() {
    let mut s = thesis(Some(2.0));
    *s.goals.get_mut() = vec![[14.0, 0.0, 2.5]];
    let mut swarm = swarm(s);
    let r = run(&mut swarm, 3000);
    assert!(swarm.agents[0].is_done() && r.min_lateral < 0.6, "{r:?}");
    assert_eq!(swarm.agents[0].lateral_scale(), 1.0);
    assert!(r.complete && followers_inside(&swarm));
}

#[test]
fn containment_narrow_gap_reports_impassable() {
    let s = thesis(Some(0.8));
    let radius = s.collision_radius;
    let mut swarm = swarm(s);
    let r = run(&mut swarm, 3000);
    let why = swarm
        .failed()
        .unwrap_or_else(|| panic!("{r:?}"))
        .to_string();
    let scaler = swarm.agents[0].scaler().unwrap() as usize;
    let b = swarm.beacon(scaler);
    assert_eq!(
        Failure::from_code(b.failure),
        Some(Failure::GapTooNarrow),
        "{why}"
    );
    // "the gap is {gap} m, the swarm needs {needed} m"
    let number = |after: &str| -> f64 {
        let tail = &why[why.find(after).unwrap() + after.len()..];
        tail.split(' ').next().unwrap().parse().unwrap()
    };
    let needed_m = number("needs ");
    assert!(
        b.gap_m < needed_m && b.gap_m >= 0.8 - 1e-9,
        "{} {needed_m}",
        b.gap_m
    );
    assert!(r.min_wall_m > radius, "{r:?}");
}

#[test]
fn containment_turn_changes_heading_without_rotating() {
    let s = scenario("containment-turn");
    let radius = s.collision_radius;
    let mut swarm = swarm(s);
    let r = run(&mut swarm, 6000);
    assert_eq!(swarm.failed(), None, "{r:?}");
    assert!(swarm.agents[0].is_done(), "{r:?}");
    assert_eq!(r.reassigned_at.len(), 1);
    // Rotating the rectangle ~102° about V would carry the rear leaders
    // ~4.9 m; re-labelling leaves them little to do.
    let travel = r.settle_travel_m.expect("complete again after the turn");
    assert!(travel < 1.5, "{travel}");
    assert!(followers_inside(&swarm));
    assert!(r.min_wall_m > radius, "{r:?}");
    assert!(r.min_pair_m > 2.0 * radius, "{r:?}");
}
