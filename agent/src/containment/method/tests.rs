use std::path::Path;

use nalgebra::Vector2;
use shared::msg::Stamp;

use super::decide::loss_failure;
use super::*;
use crate::containment::sim::Block;
use crate::containment::{ConvexHull, Reattach, shrink_to_survivors_with};

/// Hit distance of a ray on a vehicle's sphere cut by the scan plane.
fn ray_circle(o: &Vector2<f64>, dir: &Vector2<f64>, c: &Vector2<f64>, r: f64) -> Option<f64> {
    let oc = c - o;
    let along = oc.dot(dir);
    let d2 = oc.norm_squared() - along * along;
    (along > 0.0 && d2 <= r * r).then(|| along - (r * r - d2).sqrt())
}

/// Every agent in one process, stepped as the pilot steps them, over a
/// kinematic world with a 2-D LiDAR of the SPEC §1 geometry.
struct Swarm {
    s: Scenario,
    agents: Vec<Containment>,
    nbrs: Vec<Neighbours>,
    pos: Vec<Vector3<f64>>,
    vel: Vec<Vector3<f64>>,
    alive: Vec<bool>,
    goals: Vec<Vector3<f64>>,
    blocks: Vec<Block>,
    step: u64,
    /// Killed but not yet found out: survivors mark them lost after
    /// their next `observe`, as the pilot does when the world's wait
    /// for the dead agent's command expires.
    pending: Vec<usize>,
    /// Print every agent's state from this step on (debugging aid:
    /// `SWARM_TRACE_FROM=<step> cargo test -p swarmpass-agent <test>
    /// -- --nocapture`).
    verbose_from: Option<u64>,
}

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    Scenario::load(&path).unwrap()
}

impl Swarm {
    fn new(s: Scenario) -> Self {
        let n = s.vehicles.len() as u32;
        let agents = (0..n).map(|i| Containment::new(&s, i).unwrap()).collect();
        let nbrs = (0..n)
            .map(|i| Neighbours::new(s.neighbours(i), n))
            .collect();
        let pos = s
            .vehicles
            .iter()
            .map(|v| shared::msg::v3(v.get_ref().position))
            .collect();
        let blocks = s.obstacles.iter().map(|o| Block::of(o.get_ref())).collect();
        Self {
            goals: s.goal_list().iter().map(|g| shared::msg::v3(*g)).collect(),
            vel: vec![Vector3::zeros(); n as usize],
            alive: vec![true; n as usize],
            s,
            agents,
            nbrs,
            pos,
            blocks,
            step: 0,
            pending: Vec::new(),
            verbose_from: std::env::var("SWARM_TRACE_FROM")
                .ok()
                .and_then(|k| k.parse().ok()),
        }
    }

    fn own(&self, i: usize) -> Own {
        Own {
            id: i as u32,
            step: self.step,
            position: self.pos[i],
            velocity: self.vel[i],
            yaw: 0.0,
        }
    }

    fn scan(&self, i: usize) -> Box<LidarScan> {
        let spec = &self.s.lidar;
        let mut scan = Box::<LidarScan>::default();
        scan.beams = spec.beams;
        scan.max_range = spec.max_range as f32;
        let fov = spec.fov_deg.to_radians();
        for sc in 0..2 {
            let (sign, facing) = if sc == 0 {
                (1.0, 0.0)
            } else {
                (-1.0, std::f64::consts::PI)
            };
            let origin = self.pos[i].xy() + Vector2::new(sign * spec.offset, 0.0);
            for k in 0..spec.beams as usize {
                let a = facing - fov / 2.0 + k as f64 * fov / spec.beams as f64;
                let dir = Vector2::new(a.cos(), a.sin());
                let t = self.hit(i, &origin, &dir).min(spec.max_range);
                scan.ranges[sc][k] = t as f32;
            }
        }
        scan
    }

    fn hit(&self, i: usize, o: &Vector2<f64>, dir: &Vector2<f64>) -> f64 {
        let r = self.s.collision_radius;
        let boxes = self.blocks.iter().filter_map(|b| b.ray(o, dir));
        let bodies = (0..self.pos.len())
            .filter(|&j| j != i && self.alive[j] && (self.pos[j].z - self.pos[i].z).abs() < r)
            .filter_map(|j| ray_circle(o, dir, &self.pos[j].xy(), r));
        boxes.chain(bodies).fold(f64::INFINITY, f64::min)
    }

    fn living(&self) -> Vec<usize> {
        (0..self.agents.len()).filter(|&i| self.alive[i]).collect()
    }

    /// One lock-step: observe, broadcast, hear everyone, decide, fly.
    fn step(&mut self) {
        let living = self.living();
        for &i in &living {
            let own = self.own(i);
            let scan = self.s.has_lidar(i as u32).then(|| self.scan(i));
            let (agent, n) = (&mut self.agents[i], &self.nbrs[i]);
            agent.observe(&own, scan.as_deref(), n, &self.goals);
        }
        for i in std::mem::take(&mut self.pending) {
            for n in &mut self.nbrs {
                n.mark_lost(i as u32);
            }
        }
        let beacons: Vec<Beacon> = living.iter().map(|&i| self.beacon(i)).collect();
        for &j in &living {
            for b in beacons.iter().filter(|b| b.id as usize != j) {
                self.nbrs[j].accept(b.id, *b, self.step);
            }
        }
        let u: Vec<(usize, Vector3<f64>)> = living
            .iter()
            .map(|&i| {
                let own = self.own(i);
                (i, self.agents[i].decide(&own, &self.nbrs[i], &self.goals))
            })
            .collect();
        for (i, u) in u {
            self.pos[i] += self.s.dt * u;
            self.vel[i] = u;
        }
        self.step += 1;
    }

    fn beacon(&self, i: usize) -> Beacon {
        let mut b = self.agents[i].beacon(&self.own(i));
        b.id = i as u32;
        b.stamp = Stamp {
            step: self.step,
            sent_ns: 0,
        };
        b
    }

    /// Kills vehicle `i` after the current step: survivors find out at
    /// the next one, between observe and decide.
    fn kill(&mut self, i: usize) {
        self.alive[i] = false;
        self.pending.push(i);
    }

    fn all_done(&self) -> bool {
        self.living().iter().all(|&i| self.agents[i].done)
    }

    fn failed(&self) -> Option<&str> {
        self.living().iter().find_map(|&i| self.agents[i].failure())
    }

    /// Every living agent holds the same V, scale and attributes.
    fn assert_agree(&self) {
        let living = self.living();
        let first = &self.agents[living[0]];
        for &i in &living[1..] {
            let a = &self.agents[i];
            assert_eq!(a.v.position, first.v.position, "V, step {}", self.step);
            assert_eq!(
                a.lateral_scale(),
                first.lateral_scale(),
                "scale, step {}",
                self.step
            );
            assert_eq!(a.digest(), first.digest(), "attributes, step {}", self.step);
        }
    }

    fn ids_with(&self, role: VehicleRole) -> Vec<usize> {
        let ids = self.living().into_iter();
        ids.filter(|&i| self.s.vehicles[i].get_ref().role == role)
            .collect()
    }

    /// Smallest distance of a follower inside the leaders' xy hull.
    fn containment_margin(&self) -> f64 {
        let corners: Vec<_> = self
            .ids_with(VehicleRole::Leader)
            .iter()
            .map(|&i| self.pos[i].xy())
            .collect();
        let hull = ConvexHull::new(&corners).unwrap();
        let followers = self.ids_with(VehicleRole::Follower);
        followers
            .iter()
            .map(|&i| hull.signed_clearance(&self.pos[i].xy()))
            .fold(f64::INFINITY, f64::min)
    }

    fn wall_clearance(&self) -> f64 {
        let d = self
            .living()
            .into_iter()
            .flat_map(|i| self.blocks.iter().map(move |b| (i, b)));
        d.map(|(i, b)| b.distance(&self.pos[i].xy()) - self.s.collision_radius)
            .fold(f64::INFINITY, f64::min)
    }

    fn separation(&self) -> f64 {
        self.closest_pair().map_or(f64::INFINITY, |(_, _, d)| d)
    }

    /// The two living vehicles nearest each other, centre to centre.
    fn closest_pair(&self) -> Option<(usize, usize, f64)> {
        let living = self.living();
        let mut best = None;
        for (k, &i) in living.iter().enumerate() {
            for &j in &living[k + 1..] {
                let d = (self.pos[i] - self.pos[j]).norm();
                if best.is_none_or(|(_, _, b)| d < b) {
                    best = Some((i, j, d));
                }
            }
        }
        best
    }

    /// A contact as `world::scene` counts one: centres closer than
    /// two collision radii.
    fn contact(&self) -> Option<(usize, usize, f64)> {
        let r = self.s.collision_radius;
        self.closest_pair().filter(|(_, _, d)| *d < 2.0 * r)
    }

    /// One line per living agent: id, attribute, position, velocity.
    fn print_step(&self) {
        for i in self.living() {
            let (p, v) = (self.pos[i], self.vel[i]);
            let a = self.agents[i].attribute().map_or(0, |a| a.get());
            println!(
                "k={} id={i} a={a} p=({:.3},{:.3}) v=({:.3},{:.3}) V=({:.3},{:.3}) s={:.3} c={}",
                self.step,
                p.x,
                p.y,
                v.x,
                v.y,
                self.agents[i].v.position.x,
                self.agents[i].v.position.y,
                self.agents[i].lateral_scale(),
                self.agents[i].complete,
            );
        }
    }
}

/// What a flight measured.
#[derive(Debug, Default)]
struct Flight {
    steps: u64,
    min_margin: f64,
    min_wall: f64,
    min_separation: f64,
    min_scale: f64,
    /// The first contact: step, the pair, centre distance.
    contact: Option<(u64, usize, usize, f64)>,
}

/// Flies until every agent is done, someone fails, two vehicles touch,
/// or `max` steps.
fn fly(swarm: &mut Swarm, max: u64) -> Flight {
    let mut f = Flight {
        min_margin: f64::INFINITY,
        min_wall: f64::INFINITY,
        min_separation: f64::INFINITY,
        min_scale: 1.0,
        ..Default::default()
    };
    let mut complete_once = false;
    while swarm.step < max && !swarm.all_done() && swarm.failed().is_none() {
        swarm.step();
        swarm.assert_agree();
        let any = &swarm.agents[swarm.living()[0]];
        complete_once |= any.complete;
        if complete_once {
            f.min_margin = f.min_margin.min(swarm.containment_margin());
        }
        f.min_wall = f.min_wall.min(swarm.wall_clearance());
        f.min_separation = f.min_separation.min(swarm.separation());
        f.min_scale = f.min_scale.min(any.lateral_scale());
        if swarm.verbose_from.is_some_and(|k| swarm.step >= k) {
            swarm.print_step();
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
fn open_field_every_copy_of_v_agrees_and_followers_stay_contained() {
    let mut s = scenario("containment");
    s.obstacles.clear();
    let mut swarm = Swarm::new(s);
    let f = fly(&mut swarm, 600);
    assert!(swarm.all_done(), "{f:?}");
    assert!(f.min_margin > 0.0, "{f:?}");
    assert!(f.min_separation > 0.3, "{f:?}");
    let v = swarm.agents[0].virtual_position();
    assert!((v - Vector3::new(9.5, 0.0, 2.5)).norm() < 0.2, "{v}");
}

#[test]
fn thesis_chokepoint_shrinks_passes_and_restores() {
    let mut swarm = Swarm::new(scenario("containment"));
    let f = fly(&mut swarm, 1500);
    assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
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
    let mut swarm = Swarm::new(s);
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
    let mut swarm = Swarm::new(scenario("containment-turn"));
    let before: Vec<_> = swarm.agents.iter().map(|a| a.attribute()).collect();
    let f = fly(&mut swarm, 3000);
    assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
    let after: Vec<_> = swarm.agents.iter().map(|a| a.attribute()).collect();
    assert_ne!(before, after);
    assert_eq!(swarm.agents[0].goal_index, 2);
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

#[test]
fn losing_a_leader_shrinks_to_the_survivors() {
    let mut s = scenario("containment");
    s.obstacles.clear();
    let mut swarm = Swarm::new(s);
    fly(&mut swarm, 60);
    swarm.kill(0); // L5, the front-right leader and scaler
    let f = fly(&mut swarm, 800);
    assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
    let roster = swarm.agents[1].setup.formation.roster();
    assert_eq!((roster.followers(), roster.leaders()), (4, 3));
    // L7 (id 2) was promoted to the front-right vertex: the new scaler.
    assert!(swarm.agents[2].is_scaler(2));
    assert!(f.min_separation > 0.3, "{f:?}");
}

#[test]
fn fewer_than_three_leaders_fail_with_a_reason() {
    let mut s = scenario("containment");
    s.obstacles.clear();
    let mut swarm = Swarm::new(s);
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

/// Issue 5: L5 (vehicle 0), the front-right leader and scaler, dies
/// before the gap; L7 takes its vertex and the three shrink through.
#[test]
fn front_right_leader_lost_before_the_gap_the_three_pass_it() {
    let mut swarm = Swarm::new(scenario("containment"));
    fly(&mut swarm, 21);
    swarm.kill(0);
    let f = fly(&mut swarm, 1500);
    assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
    let roster = swarm.agents[1].setup.formation.roster();
    assert_eq!((roster.followers(), roster.leaders()), (4, 3));
    assert!(swarm.agents[1].is_scaler(2), "L7 is the new front-right");
    assert!(f.min_scale < 0.34, "{f:?}");
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

/// Issue 5: F2 (vehicle 5) dies; the other three stay inside the hull
/// (with F2's edges gone F1 and F3 used to rest on the rectangle's
/// edge, so the formation was never complete again).
#[test]
fn follower_lost_the_rest_close_up_and_pass() {
    let mut swarm = Swarm::new(scenario("containment"));
    fly(&mut swarm, 31);
    swarm.kill(5);
    let f = fly(&mut swarm, 1500);
    assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
    let roster = swarm.agents[0].setup.formation.roster();
    assert_eq!((roster.followers(), roster.leaders()), (3, 4));
    assert!(
        f.min_wall > 0.3 && f.min_margin > 0.0 && f.min_separation > 0.3,
        "{f:?}"
    );
}

/// Two leaders lost one after the other: the second loss leaves two.
#[test]
fn two_leaders_lost_fail_with_too_few_leaders() {
    let mut swarm = Swarm::new(scenario("containment"));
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
    let mut apart = Swarm::new(scenario("containment-hexagon"));
    fly(&mut apart, 30);
    let mut together = Swarm::new(scenario("containment-hexagon"));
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
    assert_eq!(a.setup.formation, b.setup.formation);
    assert_eq!(a.assignment, b.assignment);
}

#[test]
fn hexagon_passes_and_turns() {
    let mut swarm = Swarm::new(scenario("containment-hexagon"));
    let f = fly(&mut swarm, 3000);
    assert!(swarm.all_done(), "{f:?} {:?}", swarm.failed());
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
        let mut swarm = Swarm::new(scenario(name));
        let f = fly(&mut swarm, 3000);
        assert!(swarm.all_done(), "{name}: {f:?}");
        for a in &swarm.agents {
            assert_eq!(a.yielded, 0, "{name}: agent {}", a.id);
            assert!(a.crossing.is_empty(), "{name}: agent {}", a.id);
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
            let mut swarm = Swarm::new(s.clone());
            fly(&mut swarm, at + 1);
            swarm.kill(who);
            let f = fly(&mut swarm, 3000);
            let what = format!("{name}, vehicle {who} lost at step {at}: {f:?}");
            assert_eq!(f.contact, None, "{what}");
            assert_eq!(swarm.failed(), None, "{what}");
            assert!(swarm.all_done(), "{what}");
            assert_eq!(
                swarm.agents[swarm.living()[0]].goal_index,
                s.goal_list().len()
            );
            assert!(f.min_separation >= sep.distance_m - 1e-9, "{what}");
            assert!(f.min_wall > 0.25, "{what}");
        }
    }
}

/// Issue 17: before the gap, in it, leaving it (a rear leader dragged
/// back by a leader crossing to its new vertex used to clip the wall).
#[test]
fn containment_any_single_loss_flies_on() {
    every_single_loss("containment", &[5, 40, 170, 210]);
}

/// Issue 17: before the first gap, in it, before and after the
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
    let mut swarm = Swarm::new(scenario("containment-turn"));
    fly(&mut swarm, 41);
    swarm.kill(0);
    while swarm.agents[1].goal_index == 0 && swarm.step < 1000 {
        swarm.step();
        assert_eq!(swarm.contact(), None, "step {}", swarm.step);
    }
    let turned = swarm.step;
    let f = fly(&mut swarm, turned + 5);
    assert_eq!((f.contact, swarm.failed()), (None, None), "{f:?}");
    assert_eq!(swarm.agents[1].goal_index, 1, "past the first goal");
    swarm.kill(1);
    swarm.step();
    assert_eq!(swarm.contact(), None);
    for i in swarm.living() {
        let b = swarm.beacon(i);
        assert!(b.flags.contains(BeaconFlags::FAILED), "agent {i}");
        assert_eq!(Failure::from_code(b.failure), Some(Failure::TooFewLeaders));
    }
}
