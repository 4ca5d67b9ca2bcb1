//! Pure-code runs of the thesis scenarios (SPEC §6 `containment`,
//! `containment-turn`) with the kinematic model `p += dt·u`, every agent's
//! law evaluated as its own process would, and a coarse 2-D LiDAR stand-in.

use nalgebra::{Vector2, Vector3};
use shared::scenario::ObstacleSpec;

use super::attribute::{Attribute, Post};
use super::formation::{Formation, formation_status};
use super::law::{Gains, Kinematics, THESIS_DT_S, follower_command, leader_command};
use super::polygon::Heading;
use super::reassign::reassign_at_goal;
use super::scaling::{
    PATH_HALF_WIDTH_M, Scaling, ScalingDecision, ScanSummary, SpacingGain, measure_corridor,
    path_blocked, spacing_vector,
};
use super::virtual_leader::{THESIS_VIRTUAL_SPEED_M_S, VirtualMotion, goal_reached};
use shared::hull::ConvexHull;

const RADIUS_M: f64 = 0.15;
const LIDAR_RANGE_M: f64 = 4.0;
const BEAMS: usize = 720;

/// An axis-aligned box in xy, floor to ceiling.
#[derive(Clone, Copy, Debug)]
pub struct Block {
    pub min: Vector2<f64>,
    pub max: Vector2<f64>,
}

impl Block {
    /// A scenario's obstacle, seen from above.
    pub fn of(o: &ObstacleSpec) -> Self {
        Self {
            min: Vector2::new(o.min[0], o.min[1]),
            max: Vector2::new(o.max[0], o.max[1]),
        }
    }

    /// Distance from `p` to the box (0 inside).
    pub fn distance(&self, p: &Vector2<f64>) -> f64 {
        let d = Vector2::new(
            (self.min.x - p.x).max(p.x - self.max.x).max(0.0),
            (self.min.y - p.y).max(p.y - self.max.y).max(0.0),
        );
        d.norm()
    }

    /// Slab-method ray hit distance along unit `dir`.
    pub fn ray(&self, o: &Vector2<f64>, dir: &Vector2<f64>) -> Option<f64> {
        let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
        for k in 0..2 {
            let inv = 1.0 / dir[k];
            let (a, b) = ((self.min[k] - o[k]) * inv, (self.max[k] - o[k]) * inv);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        (t0 <= t1).then_some(t0)
    }
}

fn block(x: (f64, f64), y: (f64, f64)) -> Block {
    Block {
        min: Vector2::new(x.0, y.0),
        max: Vector2::new(x.1, y.1),
    }
}

/// Two boxes x ∈ [2, 4], gap `gap` centred on y = 0 (SPEC §6).
pub fn chokepoint_x(gap: f64) -> Vec<Block> {
    vec![
        block((2.0, 4.0), (gap / 2.0, 6.0)),
        block((2.0, 4.0), (-6.0, -gap / 2.0)),
    ]
}

/// Returns within range, all unexplained (no vehicles in this stand-in).
fn scan(blocks: &[Block], from: &Vector2<f64>) -> Vec<Vector2<f64>> {
    (0..BEAMS)
        .filter_map(|k| {
            let a = std::f64::consts::TAU * k as f64 / BEAMS as f64;
            let dir = Vector2::new(a.cos(), a.sin());
            let t = blocks
                .iter()
                .filter_map(|b| b.ray(from, &dir))
                .fold(f64::INFINITY, f64::min);
            (t < LIDAR_RANGE_M).then(|| from + t * dir)
        })
        .collect()
}

pub struct Sim {
    pub formation: Formation,
    /// Indexed by attribute: vehicles 1..=N, then V.
    pub kin: Vec<Kinematics>,
    pub heading: Heading,
    pub goals: Vec<Vector3<f64>>,
    pub goal: usize,
    pub scaling: Scaling,
    pub gain: SpacingGain,
    pub blocks: Vec<Block>,
    pub done: bool,
    pub steps: usize,
    pub min_wall_m: f64,
    pub min_pair_m: f64,
    pub min_lateral: f64,
    pub impassable: Option<ScalingDecision>,
    pub reassigned_at: Vec<usize>,
    /// Positions when attributes last changed (indexed by new attribute).
    pub at_reassign: Vec<Vector3<f64>>,
    /// Largest leader travel from the attribute change until complete again.
    pub settle_travel_m: Option<f64>,
}

fn v3(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

impl Sim {
    /// SPEC §6 `containment` initial positions (tables 5.1-5.2).
    pub fn thesis(goals: Vec<Vector3<f64>>, blocks: Vec<Block>, gain: SpacingGain) -> Self {
        let start = [
            v3(-5.65, -0.4, 2.25),
            v3(-6.0, 2.0, 2.25),
            v3(-6.5, -0.8, 2.25),
            v3(-6.8, 2.2, 2.25),
            v3(-5.1, 0.375, 2.5),
            v3(-5.5, 1.45, 2.5),
            v3(-7.4, 0.525, 2.5),
            v3(-7.5, 1.7, 2.5),
            v3(-4.1, 0.0, 2.5),
        ];
        let kin = start
            .iter()
            .map(|&position| Kinematics {
                position,
                velocity: Vector3::zeros(),
            })
            .collect();
        let formation = Formation::thesis();
        let heading = Heading::towards(&start[8], &goals[0]).expect("goal ahead");
        let scaling = Scaling::thesis(&formation);
        Self {
            formation,
            kin,
            heading,
            goals,
            goal: 0,
            scaling,
            gain,
            blocks,
            done: false,
            steps: 0,
            min_wall_m: f64::INFINITY,
            min_pair_m: f64::INFINITY,
            min_lateral: 1.0,
            impassable: None,
            reassigned_at: Vec::new(),
            at_reassign: Vec::new(),
            settle_travel_m: None,
        }
    }

    fn v(&self) -> Attribute {
        self.formation.roster().virtual_leader()
    }

    pub fn v_pos(&self) -> Vector3<f64> {
        self.kin[self.v().index()].position
    }

    pub fn run(&mut self, max_steps: usize) {
        while !self.done && self.steps < max_steps && self.impassable.is_none() {
            self.step();
        }
    }

    pub fn step(&mut self) {
        self.steps += 1;
        let goal = self.goals[self.goal];
        if goal_reached(&self.v_pos(), &goal) {
            return self.at_goal();
        }
        self.heading = Heading::towards(&self.v_pos(), &goal).unwrap_or(self.heading);
        let complete = self.complete();
        if complete && !self.at_reassign.is_empty() && self.settle_travel_m.is_none() {
            self.settle_travel_m = Some(self.leader_travel());
        }
        let blocked = complete && self.decide();
        let vi = self.v().index();
        let motion = VirtualMotion {
            speed: THESIS_VIRTUAL_SPEED_M_S,
            dt: THESIS_DT_S,
        };
        self.kin[vi].velocity = motion.velocity(&self.v_pos(), &goal, complete && !blocked);
        let commands = self.commands();
        for (k, u) in commands.into_iter().enumerate() {
            self.kin[k].velocity = u;
        }
        for k in &mut self.kin {
            k.position += THESIS_DT_S * k.velocity;
        }
        self.record();
    }

    /// Hold for the step in which attributes change (listing B.1 line 493).
    fn at_goal(&mut self) {
        if self.goal + 1 == self.goals.len() {
            self.done = true;
            return;
        }
        let n = self.formation.roster().vehicles();
        let positions: Vec<_> = self.kin[..n].iter().map(|k| k.position).collect();
        let re = reassign_at_goal(&self.formation, &positions, &self.goals[self.goal + 1]).unwrap();
        self.kin = re.permutation.permute(&self.kin);
        self.kin
            .iter_mut()
            .for_each(|k| k.velocity = Vector3::zeros());
        let vi = self.v().index();
        self.kin[vi].position = re.virtual_position;
        self.heading = re.heading;
        self.goal += 1;
        self.reassigned_at.push(self.steps);
        self.at_reassign = self.kin.iter().map(|k| k.position).collect();
    }

    fn complete(&self) -> bool {
        let c = self
            .formation
            .constraints(self.heading, self.scaling.scale());
        formation_status(self.formation.topology(), &c, &self.kin)
            .unwrap()
            .is_complete()
    }

    /// Scaling state machine; returns whether V must hold.
    fn decide(&mut self) -> bool {
        let summary = self.scan_summary();
        let d = self.scaling.update(&summary);
        if matches!(
            d,
            ScalingDecision::Impassable { .. } | ScalingDecision::Stuck { .. }
        ) {
            self.impassable = Some(d);
        }
        self.min_lateral = self.min_lateral.min(self.scaling.lateral());
        !d.virtual_may_move()
    }

    fn scan_summary(&self) -> ScanSummary {
        let r = self.formation.roster();
        let mut summary = ScanSummary::default();
        let mut front_points = Vec::new();
        for (k, l) in r.leader_attributes().enumerate() {
            let p = self.kin[l.index()].position.xy();
            let pts = scan(&self.blocks, &p);
            summary.any_detection |= !pts.is_empty();
            if k < 2 {
                summary.front_blocked |= path_blocked(&p, self.heading, &pts, PATH_HALF_WIDTH_M);
                front_points.extend(pts);
            }
        }
        let ahead = self.formation.polygon().front_forward();
        summary.corridor = measure_corridor(&self.v_pos().xy(), self.heading, &front_points, ahead);
        summary
    }

    fn commands(&self) -> Vec<Vector3<f64>> {
        let (f, r) = (&self.formation, self.formation.roster());
        let c = f.constraints(self.heading, self.scaling.scale());
        let s = spacing_vector(self.gain, &c, &self.kin);
        let gains = Gains::default();
        r.vehicle_attributes()
            .map(|a| match r.post(a) {
                Some(Post::Follower) => follower_command(f.topology(), a, &self.kin, &gains),
                _ => leader_command(f.topology(), &c, &s, a, &self.kin, &gains),
            })
            .collect::<Result<_, _>>()
            .unwrap()
    }

    fn record(&mut self) {
        let n = self.formation.roster().vehicles();
        for (k, a) in self.kin[..n].iter().enumerate() {
            let p = a.position.xy();
            for b in &self.blocks {
                self.min_wall_m = self.min_wall_m.min(b.distance(&p));
            }
            for other in &self.kin[k + 1..n] {
                self.min_pair_m = self.min_pair_m.min((other.position - a.position).norm());
            }
        }
    }

    fn leader_travel(&self) -> f64 {
        let r = self.formation.roster();
        r.leader_attributes()
            .map(|l| (self.kin[l.index()].position - self.at_reassign[l.index()]).norm())
            .fold(0.0, f64::max)
    }

    pub fn followers_inside(&self) -> bool {
        let r = self.formation.roster();
        let corners: Vec<_> = r
            .leader_attributes()
            .map(|l| self.kin[l.index()].position.xy())
            .collect();
        let hull = ConvexHull::new(&corners).unwrap();
        r.follower_attributes()
            .all(|f| hull.strictly_contains(&self.kin[f.index()].position.xy()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goal1() -> Vector3<f64> {
        v3(9.5, 0.0, 2.5)
    }

    fn check_open_field(gain: SpacingGain) {
        let mut sim = Sim::thesis(vec![goal1()], vec![], gain);
        sim.run(2000);
        assert!(
            sim.done,
            "{gain:?}: V at {} after {} steps",
            sim.v_pos(),
            sim.steps
        );
        assert!((sim.v_pos() - goal1()).norm() < 0.2);
        assert!(sim.complete(), "{gain:?}");
        assert!(sim.followers_inside());
        assert!(
            sim.min_pair_m > 2.0 * RADIUS_M,
            "{gain:?}: {}",
            sim.min_pair_m
        );
        println!(
            "{gain:?}: {} steps, closest pair {:.3} m",
            sim.steps, sim.min_pair_m
        );
    }

    #[test]
    fn containment_open_field_reaches_goal() {
        check_open_field(SpacingGain::Off);
        check_open_field(SpacingGain::ThesisTable);
    }

    #[test]
    fn containment_formation_completes_before_v_moves() {
        let mut sim = Sim::thesis(vec![goal1()], vec![], SpacingGain::ThesisTable);
        let start = sim.v_pos();
        let mut first_move = None;
        for _ in 0..400 {
            let was_complete = sim.complete();
            sim.step();
            if first_move.is_none() && sim.v_pos() != start {
                assert!(was_complete);
                first_move = Some(sim.steps);
            }
        }
        let step = first_move.expect("V starts moving");
        println!("formation complete, V moves from step {step}");
        assert!(step > 1);
    }

    #[test]
    fn containment_chokepoint_shrinks_and_passes() {
        let mut sim = Sim::thesis(vec![goal1()], chokepoint_x(2.0), SpacingGain::ThesisTable);
        sim.run(3000);
        assert_eq!(sim.impassable, None);
        assert!(sim.done, "V at {} after {} steps", sim.v_pos(), sim.steps);
        assert!(sim.min_lateral <= 0.5 + 1e-9, "{}", sim.min_lateral);
        assert!(sim.min_wall_m > RADIUS_M, "{}", sim.min_wall_m);
        assert!(sim.min_pair_m > 2.0 * RADIUS_M, "{}", sim.min_pair_m);
        println!(
            "chokepoint: {} steps, lateral down to {:.3}, wall clearance {:.3}, closest pair {:.3}",
            sim.steps, sim.min_lateral, sim.min_wall_m, sim.min_pair_m
        );
    }

    #[test]
    fn containment_restores_width_once_nothing_is_in_view() {
        let goal = v3(14.0, 0.0, 2.5);
        let mut sim = Sim::thesis(vec![goal], chokepoint_x(2.0), SpacingGain::ThesisTable);
        sim.run(3000);
        assert!(sim.done && sim.min_lateral < 0.6);
        assert_eq!(sim.scaling.lateral(), 1.0);
        assert!(sim.complete() && sim.followers_inside());
    }

    #[test]
    fn containment_narrow_gap_reports_impassable() {
        let mut sim = Sim::thesis(vec![goal1()], chokepoint_x(0.8), SpacingGain::ThesisTable);
        sim.run(3000);
        let Some(ScalingDecision::Impassable { gap_m, needed_m }) = sim.impassable else {
            panic!("{:?}", sim.impassable)
        };
        assert!(
            gap_m < needed_m && gap_m >= 0.8 - 1e-9,
            "{gap_m} {needed_m}"
        );
        assert!(sim.min_wall_m > RADIUS_M);
    }

    #[test]
    fn containment_turn_changes_heading_without_rotating() {
        let goals = vec![goal1(), v3(8.0, 7.224, 2.5)];
        let mut blocks = chokepoint_x(2.0);
        blocks.extend([
            block((2.0, 6.8), (4.5, 5.5)),
            block((9.2, 14.0), (4.5, 5.5)),
        ]);
        let mut sim = Sim::thesis(goals, blocks, SpacingGain::ThesisTable);
        sim.run(6000);
        assert_eq!(sim.impassable, None, "V at {}", sim.v_pos());
        assert!(sim.done, "V at {} after {} steps", sim.v_pos(), sim.steps);
        assert_eq!(sim.reassigned_at.len(), 1);
        // Rotating the rectangle ~102° about V would carry the rear leaders
        // ~4.9 m; re-labelling leaves them little to do.
        let travel = sim.settle_travel_m.expect("complete again after the turn");
        assert!(travel < 1.5, "{travel}");
        assert!(sim.followers_inside());
        assert!(sim.min_wall_m > RADIUS_M, "{}", sim.min_wall_m);
        assert!(sim.min_pair_m > 2.0 * RADIUS_M, "{}", sim.min_pair_m);
        println!(
            "turn: {} steps (reassigned at {:?}), settle travel {travel:.3}, lateral down to {:.3}, wall {:.3}, pair {:.3}",
            sim.steps, sim.reassigned_at, sim.min_lateral, sim.min_wall_m, sim.min_pair_m
        );
    }
}
