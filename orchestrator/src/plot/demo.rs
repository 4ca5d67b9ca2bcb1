//! A synthetic run for tests, benchmarks and trying the figures out: a
//! formation flies a weaving path past two boxes, changes formation twice and
//! hands the leader attribute over once; with six or more vehicles the last
//! one is lost at 85 % of the run. Near misses closer than the collision
//! radius are reported as `collision` events.

use crate::plot::{EventLabel, Obstacle, PlotInput, Role, Sample};
use crate::trace::TraceRow;
use std::f64::consts::TAU;

const DT: f64 = 0.02;
const GAIN: f64 = 0.03;
const RADIUS: f64 = 0.3;

/// `vehicles` vehicles (≥ 1) over `steps` steps; with `virtual_leader` the
/// anchor is also recorded as a [`Role::VirtualLeader`] row (`id = u32::MAX`).
pub(super) fn synthetic_run(vehicles: usize, steps: u64, virtual_leader: bool) -> PlotInput {
    let steps = steps.max(2);
    let at = |f: f64| (f * steps as f64) as u64;
    let mut events = vec![
        event(at(0.35), "formation_change", "spread -> line"),
        event(at(0.6), "formation_change", "line -> spread"),
        event(at(0.7), "attribute_change", "leader 0 -> 1"),
        event(steps - 1, "goal_reached", "goal 1"),
    ];
    let mut sim = DemoFlight::new(vehicles.max(1), steps);
    if let Some((id, step)) = sim.lost {
        events.push(event(step, "agent_lost", &format!("vehicle {id} lost")));
    }
    let mut rows = Vec::with_capacity(steps as usize * (vehicles + 1));
    for k in 0..steps {
        sim.step(k, &mut rows, virtual_leader);
    }
    events.extend(collisions(&rows));
    events.sort_by_key(|e| e.step);
    PlotInput {
        title: format!("Synthetic run ({} vehicles)", vehicles.max(1)),
        obstacles: vec![
            Obstacle {
                min: [15.0, -9.0, 0.0],
                max: [23.0, -1.5, 6.0],
                yaw_deg: 0.0,
            },
            Obstacle {
                min: [47.0, 1.5, 0.0],
                max: [55.0, 9.0, 6.0],
                yaw_deg: 0.0,
            },
        ],
        goals: vec![[70.0, 0.0, 2.0]],
        collision_radius: RADIUS,
        rows,
        events,
        dt: DT,
        gone: sim
            .lost
            .map(|(id, at)| (id as u32, at))
            .into_iter()
            .collect(),
    }
}

fn event(step: u64, kind: &str, label: &str) -> EventLabel {
    EventLabel {
        step,
        kind: kind.to_string(),
        label: label.to_string(),
    }
}

/// `collision` events where two vehicles first come closer than `RADIUS`.
fn collisions(rows: &[Sample]) -> Vec<EventLabel> {
    let mut out = Vec::new();
    let mut was_close = false;
    for step_rows in rows.chunk_by(|a, b| a.step == b.step) {
        let close = closest_pair(step_rows).filter(|(d, _, _)| *d < RADIUS);
        if let (Some((_, a, b)), false) = (close, was_close) {
            out.push(event(step_rows[0].step, "collision", &format!("{a} ↔ {b}")));
        }
        was_close = close.is_some();
    }
    out
}

fn closest_pair(rows: &[Sample]) -> Option<(f64, u32, u32)> {
    let vehicles: Vec<&Sample> = rows
        .iter()
        .filter(|r| r.role != Role::VirtualLeader)
        .collect();
    let mut best: Option<(f64, u32, u32)> = None;
    for (i, a) in vehicles.iter().enumerate() {
        for b in &vehicles[i + 1..] {
            let d = (0..3)
                .map(|k| (a.pos()[k] - b.pos()[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            if best.is_none_or(|(bd, _, _)| d < bd) {
                best = Some((d, a.id, b.id));
            }
        }
    }
    best
}

struct DemoFlight {
    n: usize,
    steps: u64,
    pos: Vec<[f64; 3]>,
    lost: Option<(usize, u64)>,
}

impl DemoFlight {
    fn new(n: usize, steps: u64) -> DemoFlight {
        let lost = (n >= 6).then_some((n - 1, (0.85 * steps as f64) as u64));
        let mut sim = DemoFlight {
            n,
            steps,
            pos: Vec::new(),
            lost,
        };
        sim.pos = (0..n).map(|i| sim.desired(0, i)).collect();
        sim
    }

    /// The anchor (leader) path: 70 m along x, weaving ±6 m in y.
    fn anchor(&self, k: u64) -> ([f64; 3], f64) {
        let s = k as f64 / (self.steps - 1) as f64;
        let p = [
            70.0 * s,
            6.0 * (TAU * s).sin(),
            2.0 + 0.4 * (3.0 * TAU * s).sin(),
        ];
        let heading = (6.0 * TAU * (TAU * s).cos()).atan2(70.0);
        (p, heading)
    }

    fn leader(&self, k: u64) -> usize {
        usize::from(k >= (0.7 * self.steps as f64) as u64 && self.n > 1)
    }

    /// Formation slot of vehicle `i` (0 = leader) at step `k`.
    fn slot(&self, k: u64, i: usize) -> usize {
        match (self.leader(k), i) {
            (1, 0) => 1,
            (1, 1) => 0,
            _ => i,
        }
    }

    fn formation(&self, k: u64) -> &'static str {
        let s = k as f64 / self.steps as f64;
        if (0.35..0.6).contains(&s) {
            "line"
        } else {
            "spread"
        }
    }

    fn desired(&self, k: u64, i: usize) -> [f64; 3] {
        let (a, heading) = self.anchor(k);
        let slot = self.slot(k, i);
        let line = self.formation(k) == "line";
        let rank = slot.div_ceil(2) as f64;
        let side = if slot % 2 == 1 { 1.0 } else { -1.0 };
        let (back, lateral) = if line {
            (2.2 * slot as f64, 0.0)
        } else {
            (2.0 * rank, 2.5 * rank * side)
        };
        let (c, sn) = (heading.cos(), heading.sin());
        [
            a[0] - back * c - lateral * sn,
            a[1] - back * sn + lateral * c,
            a[2],
        ]
    }

    fn step(&mut self, k: u64, rows: &mut Vec<Sample>, virtual_leader: bool) {
        let leader = self.leader(k);
        for i in 0..self.n {
            if self.lost.is_some_and(|(id, at)| id == i && k >= at) {
                continue;
            }
            let want = self.desired(k, i);
            let old = self.pos[i];
            let (a, _) = self.anchor(k);
            let (b, _) = self.anchor(k + 1);
            let new: [f64; 3] =
                std::array::from_fn(|d| old[d] + (b[d] - a[d]) + GAIN * (want[d] - old[d]));
            self.pos[i] = new;
            let err = (0..3)
                .map(|d| (want[d] - old[d]).powi(2))
                .sum::<f64>()
                .sqrt();
            let role = if i == leader {
                Role::Leader
            } else {
                Role::Follower
            };
            let mut r = row(k, i as u32, role, old, new, err);
            r.row.formation = self.formation(k).to_string();
            rows.push(r);
        }
        if virtual_leader {
            let (a, _) = self.anchor(k);
            let (b, _) = self.anchor(k + 1);
            rows.push(row(k, u32::MAX, Role::VirtualLeader, a, b, 0.0));
        }
    }
}

fn row(k: u64, id: u32, role: Role, pos: [f64; 3], next: [f64; 3], err: f64) -> Sample {
    let vel = std::array::from_fn(|d| (next[d] - pos[d]) / DT);
    let [x, y, z] = pos;
    let [vx, vy, vz] = vel;
    Sample {
        row: TraceRow {
            step: k,
            t: k as f64 * DT,
            id,
            attribute: u32::from(role == Role::Leader),
            formation: String::from("spread"),
            x,
            y,
            z,
            vx,
            vy,
            vz,
            cmd_x: vx,
            cmd_y: vy,
            cmd_z: vz,
            tracking_error: if role == Role::Follower { err } else { 0.0 },
            ..TraceRow::default()
        },
        role,
    }
}
