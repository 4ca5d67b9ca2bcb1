//! The flight as Foxglove's own messages: the scene (obstacles, goals,
//! vehicles), the vehicle frames, the LiDAR scans and the log lines.
//! Pure functions of the run's data; the channels they go out on are in
//! `super::channels`.

use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, Duration, FrameTransform, FrameTransforms, LaserScan,
    Log, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp,
    Vector3, log::Level,
};
use model::scenario::{Leadership, Scenario};
use shared::msg::{LidarScan, RecordFlags, VehicleRecord};

const LEADER: [f64; 4] = [0.84, 0.15, 0.16, 1.0];
const FOLLOWER: [f64; 4] = [0.12, 0.47, 0.71, 1.0];
const DOWN: [f64; 4] = [0.5, 0.5, 0.5, 0.6];
const OBSTACLE: [f64; 4] = [0.55, 0.55, 0.6, 0.55];
const GOAL: [f64; 4] = [0.0, 0.6, 0.3, 0.8];
const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// What the scene needs to know about the run to draw a step: sim time,
/// who leads, sizes, the LiDAR's geometry.
pub struct SceneStyle {
    dt: f64,
    leadership: Leadership,
    radius: f64,
    fov: f64,
    offset: f64,
    /// Each agent's attribute from its latest beacon.
    attributes: Vec<u32>,
}

/// Sim time of `step` in ns (timestamps start at 0: Foxglove shows the
/// flight's own clock).
pub fn step_ns(dt: f64, step: u64) -> u64 {
    (step as f64 * dt * 1e9).round() as u64
}

/// `ns` as a protobuf timestamp (sim time never reaches 2^32 s).
pub fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

impl SceneStyle {
    pub fn new(s: &Scenario) -> Self {
        Self {
            dt: s.dt,
            leadership: s.leadership(),
            radius: s.collision_radius,
            fov: s.lidar.fov_deg.to_radians(),
            offset: s.lidar.offset,
            attributes: vec![0; s.vehicles.len()],
        }
    }

    pub fn ns(&self, step: u64) -> u64 {
        step_ns(self.dt, step)
    }

    /// Remembers agent `id`'s attribute (its label and colour).
    pub fn attribute(&mut self, id: u32, attribute: u32) {
        if let Some(a) = self.attributes.get_mut(id as usize) {
            *a = attribute;
        }
    }

    fn is_leader(&self, id: u32) -> bool {
        let attribute = self.attributes.get(id as usize).copied().unwrap_or(0);
        self.leadership.leads(id, attribute)
    }

    /// Every vehicle at one step: a sphere of the collision radius, its
    /// label, its velocity setpoint as an arrow.
    pub fn vehicles(&self, step: u64, records: &[VehicleRecord]) -> SceneUpdate {
        let t = stamp(self.ns(step));
        SceneUpdate {
            deletions: Vec::new(),
            entities: records.iter().map(|r| self.vehicle(t, r)).collect(),
        }
    }

    fn vehicle(&self, t: Timestamp, r: &VehicleRecord) -> SceneEntity {
        let down = r.flags.contains(RecordFlags::CRASHED) || !r.flags.contains(RecordFlags::LIVE);
        let leader = self.is_leader(r.id);
        let c = match (down, leader) {
            (true, _) => DOWN,
            (false, true) => LEADER,
            (false, false) => FOLLOWER,
        };
        let attribute = self.attributes.get(r.id as usize).copied().unwrap_or(0);
        let label = self.leadership.label(r.id, attribute);
        let [x, y, z] = r.position;
        let v = r.command;
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let arrows = (speed > 1e-3 && !down)
            .then(|| ArrowPrimitive {
                pose: Some(pose(r.position, direction_quat(v))),
                shaft_length: speed,
                shaft_diameter: 0.03,
                head_length: 0.1,
                head_diameter: 0.08,
                color: Some(colour([c[0], c[1], c[2], 0.8])),
            })
            .into_iter()
            .collect();
        SceneEntity {
            spheres: vec![SpherePrimitive {
                pose: Some(pose(r.position, IDENTITY)),
                size: Some(vec3([2.0 * self.radius; 3])),
                color: Some(colour(c)),
            }],
            texts: vec![text([x, y, z + self.radius + 0.15], &label, c)],
            arrows,
            ..entity(t, &format!("vehicle_{}", r.id))
        }
    }

    /// `world` → `vehicle_<i>` at one step: position and yaw (the scan
    /// plane stays level).
    pub fn transforms(&self, step: u64, records: &[VehicleRecord]) -> FrameTransforms {
        let t = stamp(self.ns(step));
        FrameTransforms {
            transforms: records
                .iter()
                .map(|r| FrameTransform {
                    timestamp: Some(t),
                    parent_frame_id: "world".into(),
                    child_frame_id: format!("vehicle_{}", r.id),
                    translation: Some(vec3(r.position)),
                    rotation: Some(quat(yaw_quat(yaw(r.attitude)))),
                })
                .collect(),
        }
    }

    /// Scanner `scanner` (0 front, 1 rear) of `s`, in frame `vehicle_<i>`,
    /// posed at ±`lidar.offset` facing forward / back; a range of 0 means
    /// no return. Ranges keep mm (a scan's ranges are most of the file).
    pub fn scan(&self, s: &LidarScan, scanner: usize) -> LaserScan {
        let beams = f64::from(s.beams.max(1));
        let start = -self.fov / 2.0;
        let (x, facing) = if scanner == 0 {
            (self.offset, IDENTITY)
        } else {
            (-self.offset, yaw_quat(std::f64::consts::PI))
        };
        let ranges = s
            .scanner(scanner)
            .iter()
            .map(|&r| {
                if r >= s.max_range || !r.is_finite() {
                    0.0
                } else {
                    (f64::from(r) * 1000.0).round() / 1000.0
                }
            })
            .collect();
        LaserScan {
            timestamp: Some(stamp(self.ns(s.stamp.step))),
            frame_id: format!("vehicle_{}", s.id),
            pose: Some(pose([x, 0.0, 0.0], facing)),
            start_angle: start,
            end_angle: start + (beams - 1.0) * self.fov / beams,
            ranges,
            intensities: Vec::new(),
        }
    }

    /// A log line of the run at `step`.
    pub fn log(&self, step: u64, level: Level, name: &str, message: &str) -> Log {
        Log {
            timestamp: Some(stamp(self.ns(step))),
            level: level as i32,
            message: message.into(),
            name: name.into(),
            file: String::new(),
            line: 0,
        }
    }
}

/// Obstacles (cubes) and goals (spheres and labels), at t = 0, forever.
pub fn static_scene(s: &Scenario) -> SceneUpdate {
    let t = stamp(0);
    let cubes = s
        .obstacles
        .iter()
        .map(|o| {
            let o = o.get_ref();
            let [hx, hy, hz] = o.half_extents();
            CubePrimitive {
                pose: Some(pose(o.center(), yaw_quat(o.yaw_deg.to_radians()))),
                size: Some(vec3([2.0 * hx, 2.0 * hy, 2.0 * hz])),
                color: Some(colour(OBSTACLE)),
            }
        })
        .collect();
    let goals = s.goal_list();
    let spheres = goals
        .iter()
        .map(|g| SpherePrimitive {
            pose: Some(pose(*g, IDENTITY)),
            size: Some(vec3([0.2; 3])),
            color: Some(colour(GOAL)),
        })
        .collect();
    let texts = goals
        .iter()
        .enumerate()
        .map(|(k, g)| text([g[0], g[1], g[2] + 0.3], &format!("goal {k}"), GOAL))
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![
            SceneEntity {
                cubes,
                ..entity(t, "obstacles")
            },
            SceneEntity {
                spheres,
                texts,
                ..entity(t, "goals")
            },
        ],
    }
}

/// An entity in frame `world` that lives until replaced (lifetime 0).
fn entity(t: Timestamp, id: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(t),
        frame_id: "world".into(),
        id: id.into(),
        lifetime: Some(Duration::default()),
        ..SceneEntity::default()
    }
}

fn vec3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

/// Quaternion from `[x, y, z, w]`.
fn quat(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

fn pose(p: [f64; 3], q: [f64; 4]) -> Pose {
    Pose {
        position: Some(vec3(p)),
        orientation: Some(quat(q)),
    }
}

fn colour(c: [f64; 4]) -> Color {
    Color {
        r: c[0],
        g: c[1],
        b: c[2],
        a: c[3],
    }
}

fn text(p: [f64; 3], s: &str, c: [f64; 4]) -> TextPrimitive {
    TextPrimitive {
        pose: Some(pose(p, IDENTITY)),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(colour([c[0], c[1], c[2], 1.0])),
        text: s.into(),
    }
}

/// Rotation about z by `yaw`, `[x, y, z, w]`.
fn yaw_quat(yaw: f64) -> [f64; 4] {
    let (s, c) = (yaw / 2.0).sin_cos();
    [0.0, 0.0, s, c]
}

/// Yaw of an attitude quaternion `(w, x, y, z)` (as the world's LiDAR uses it).
fn yaw([w, x, y, z]: [f64; 4]) -> f64 {
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// The rotation taking +x to the direction of `v` (yaw, then pitch).
fn direction_quat(v: [f64; 3]) -> [f64; 4] {
    let yaw = v[1].atan2(v[0]);
    let pitch = -v[2].atan2(v[0].hypot(v[1]));
    let (sy, cy) = (yaw / 2.0).sin_cos();
    let (sp, cp) = (pitch / 2.0).sin_cos();
    // q = q_yaw(z) * q_pitch(y)
    [-sy * sp, cy * sp, sy * cp, cy * cp]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_quat_turns_x_onto_the_vector() {
        for v in [
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [1.0, 1.0, 1.0],
            [-1.0, 0.2, -0.5],
        ] {
            let [x, y, z, w] = direction_quat(v);
            // Rotate (1, 0, 0) by q: first column of the rotation matrix.
            let r = [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y + w * z),
                2.0 * (x * z - w * y),
            ];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            for a in 0..3 {
                assert!((r[a] - v[a] / n).abs() < 1e-9, "{v:?}: {r:?}");
            }
        }
    }

    #[test]
    fn yaw_of_a_yaw_quaternion_is_that_yaw() {
        let [x, y, z, w] = yaw_quat(1.2);
        assert!((yaw([w, x, y, z]) - 1.2).abs() < 1e-12);
    }

    #[test]
    fn a_stamp_splits_seconds_and_nanoseconds() {
        assert_eq!(stamp(step_ns(0.05, 61)), Timestamp::new(3, 50_000_000));
    }
}
