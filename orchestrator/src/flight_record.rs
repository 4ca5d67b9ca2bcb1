//! `up --record`: `flight.mcap`, the flight as Foxglove plays it.
//!
//! JSON messages, timestamps in sim time (step · dt, from 0), channels:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/scene/static` | `foxglove.SceneUpdate` | obstacles (cubes) and goals, once at t = 0 |
//! | `/scene/vehicles` | `foxglove.SceneUpdate` | every step: a sphere of the collision radius per vehicle coloured by role (leader red, follower blue, down grey), its label, its velocity setpoint as an arrow |
//! | `/tf` | `foxglove.FrameTransforms` | every step: `world` → `vehicle_<i>` (position and yaw; the scan plane stays level) |
//! | `/vehicle/<i>/lidar/front`, `/vehicle/<i>/lidar/rear` | `foxglove.LaserScan` | every scan of a LiDAR vehicle: one channel per scanner, in frame `vehicle_<i>`, posed at ±`lidar.offset` facing forward / back; a range of 0 means no return |
//! | `/agent/<i>/beacon` | `swarmpass.Beacon` (JSON schema) | every beacon agent i sent |
//! | `/agent/<i>/command` | `swarmpass.Command` (JSON schema) | the velocity setpoint the world applied to vehicle i at each step (from telemetry) |
//! | `/events` | `foxglove.Log` | the recorder's events (as in `summary.json`) and the outcome |
//!
//! Chunks are not compressed (mcap without zstd/lz4 builds no C code).
//! A write error disables the recording (with a warning) without stopping
//! the flight; [`FlightRecord::finish`] reports it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use mcap::records::{MessageHeader, Metadata};
use serde_json::{Value, json};
use shared::msg::{Beacon, LidarScan, RecordFlags, VehicleRecord};
use shared::outcome::Outcome;
use shared::scenario::{self, MethodKind, Scenario};

use crate::ground::Frame;
use crate::summary::RunEvent;

/// File name inside the run directory.
pub const FILE: &str = "flight.mcap";

const LEADER: [f64; 4] = [0.84, 0.15, 0.16, 1.0];
const FOLLOWER: [f64; 4] = [0.12, 0.47, 0.71, 1.0];
const DOWN: [f64; 4] = [0.5, 0.5, 0.5, 0.6];
const OBSTACLE: [f64; 4] = [0.55, 0.55, 0.6, 0.55];
const GOAL: [f64; 4] = [0.0, 0.6, 0.3, 0.8];

/// Writes `flight.mcap`, or does nothing when recording is off.
pub struct FlightRecord {
    inner: Option<Inner>,
}

struct Channels {
    scene_static: u16,
    scene_vehicles: u16,
    tf: u16,
    events: u16,
    beacons: Vec<u16>,
    commands: Vec<u16>,
    /// Front and rear scanner of each LiDAR vehicle.
    scans: Vec<Option<[u16; 2]>>,
}

struct Inner {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    ch: Channels,
    sequence: u32,
    dt: f64,
    method: MethodKind,
    radius: f64,
    followers: Vec<bool>,
    fov: f64,
    offset: f64,
    /// Each agent's attribute from its latest beacon.
    attributes: Vec<u32>,
    /// Events already written.
    events_seen: usize,
    last_step: u64,
    error: Option<String>,
}

impl FlightRecord {
    /// A recorder that records nothing.
    pub fn off() -> Self {
        Self { inner: None }
    }

    /// Starts `<run_dir>/flight.mcap` for `scenario` if `on`.
    pub fn open(run_dir: &Path, scenario: &Scenario, on: bool) -> Result<Self> {
        if !on {
            return Ok(Self::off());
        }
        let path = run_dir.join(FILE);
        let file = File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let inner =
            Inner::start(path, BufWriter::new(file), scenario).context("starting flight.mcap")?;
        Ok(Self { inner: Some(inner) })
    }

    fn with(&mut self, f: impl FnOnce(&mut Inner) -> mcap::McapResult<()>) {
        let Some(inner) = self.inner.as_mut() else {
            return;
        };
        if inner.error.is_some() {
            return;
        }
        if let Err(e) = f(inner) {
            tracing::warn!("{}: recording stopped: {e}", inner.path.display());
            inner.error = Some(e.to_string());
        }
    }

    /// A beacon as the recorder received it.
    pub fn beacon(&mut self, b: &Beacon) {
        self.with(|i| i.beacon(b));
    }

    /// One step's telemetry: scene, transforms, commands.
    pub fn frame(&mut self, f: &Frame) {
        self.with(|i| i.frame(f));
    }

    /// One LiDAR scan (both scanners).
    pub fn scan(&mut self, s: &LidarScan) {
        self.with(|i| i.scan(s));
    }

    /// The events in `all` not written yet (the recorder's growing list).
    pub fn events(&mut self, all: &[RunEvent]) {
        self.with(|i| i.events(all));
    }

    /// Logs the outcome and closes the file; `Some(path)` if one was written.
    pub fn finish(self, outcome: &Outcome) -> Result<Option<PathBuf>> {
        let Some(mut inner) = self.inner else {
            return Ok(None);
        };
        if let Some(e) = inner.error.take() {
            return Err(anyhow!("{}: recording stopped: {e}", inner.path.display()));
        }
        let level = if outcome.is_completed() { 2 } else { 4 };
        let step = inner.last_step;
        inner.log(step, level, "outcome", &outcome.to_string())?;
        inner
            .writer
            .finish()
            .with_context(|| format!("finishing {}", inner.path.display()))?;
        Ok(Some(inner.path))
    }
}

impl Inner {
    fn start(path: PathBuf, out: BufWriter<File>, s: &Scenario) -> mcap::McapResult<Self> {
        let options = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("swarmpass ", env!("CARGO_PKG_VERSION")));
        let mut w = options.create(out)?;
        let ch = Channels::add(&mut w, s)?;
        write_metadata(&mut w, s)?;
        let n = s.vehicles.len() as u32;
        let mut inner = Self {
            path,
            writer: w,
            ch,
            sequence: 0,
            dt: s.dt,
            method: s.method,
            radius: s.collision_radius,
            followers: s
                .vehicles
                .iter()
                .map(|v| v.get_ref().role == scenario::VehicleRole::Follower)
                .collect(),
            fov: s.lidar.fov_deg.to_radians(),
            offset: s.lidar.offset,
            attributes: vec![0; n as usize],
            events_seen: 0,
            last_step: 0,
            error: None,
        };
        let world = inner.static_scene(s);
        inner.write(inner.ch.scene_static, 0, &world)?;
        Ok(inner)
    }

    fn ns(&self, step: u64) -> u64 {
        (step as f64 * self.dt * 1e9).round() as u64
    }

    fn write(&mut self, channel_id: u16, step: u64, msg: &Value) -> mcap::McapResult<()> {
        self.write_raw(channel_id, step, msg.to_string().as_bytes())
    }

    fn write_raw(&mut self, channel_id: u16, step: u64, data: &[u8]) -> mcap::McapResult<()> {
        let t = self.ns(step);
        self.sequence = self.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence: self.sequence,
                log_time: t,
                publish_time: t,
            },
            data,
        )
    }

    fn stamp(&self, step: u64) -> Value {
        let t = self.ns(step);
        json!({"sec": t / 1_000_000_000, "nsec": t % 1_000_000_000})
    }

    fn is_leader(&self, id: u32) -> bool {
        match self.method {
            MethodKind::Los => self.attributes.get(id as usize) == Some(&1),
            MethodKind::Containment => !self.followers.get(id as usize).copied().unwrap_or(false),
        }
    }

    fn static_scene(&self, s: &Scenario) -> Value {
        let t = self.stamp(0);
        let cubes: Vec<Value> = s
            .obstacles
            .iter()
            .map(|o| {
                let o = o.get_ref();
                let [hx, hy, hz] = o.half_extents();
                json!({
                    "pose": pose(o.center(), yaw_quat(o.yaw_deg.to_radians())),
                    "size": vec3([2.0 * hx, 2.0 * hy, 2.0 * hz]),
                    "color": colour(OBSTACLE),
                })
            })
            .collect();
        let goals = s.goal_list();
        let spheres: Vec<Value> = goals
            .iter()
            .map(|g| {
                json!({"pose": pose(*g, IDENTITY), "size": vec3([0.2; 3]), "color": colour(GOAL)})
            })
            .collect();
        let texts: Vec<Value> = goals
            .iter()
            .enumerate()
            .map(|(k, g)| text([g[0], g[1], g[2] + 0.3], &format!("goal {k}"), GOAL))
            .collect();
        json!({
            "deletions": [],
            "entities": [
                entity(&t, "obstacles", json!({"cubes": cubes})),
                entity(&t, "goals", json!({"spheres": spheres, "texts": texts})),
            ],
        })
    }

    fn beacon(&mut self, b: &Beacon) -> mcap::McapResult<()> {
        let Some(&channel) = self.ch.beacons.get(b.id as usize) else {
            return Ok(());
        };
        self.attributes[b.id as usize] = b.attribute;
        let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        let msg = json!({
            "timestamp": self.stamp(b.stamp.step),
            "step": b.stamp.step,
            "id": b.id,
            "attribute": b.attribute,
            "formation": b.formation,
            "goal_index": b.goal_index,
            "flags": b.flags.bits(),
            "leader_id": b.leader_id.get(),
            "assignment_hash": format!("{:016x}", b.assignment_hash),
            "position": vec3(b.position),
            "velocity": vec3(b.velocity),
            "tracking_error": finite(b.tracking_error),
            "reference": vec3(b.reference),
            "reference_heading": finite(b.reference_heading),
            "scale": finite(b.scale),
            "gap_m": finite(b.gap_m),
            "failure": b.failure,
        });
        self.write(channel, b.stamp.step, &msg)
    }

    fn frame(&mut self, f: &Frame) -> mcap::McapResult<()> {
        let k = f.header.stamp.step;
        self.last_step = self.last_step.max(k);
        let t = self.stamp(k);
        let mut entities = Vec::with_capacity(f.records.len());
        let mut transforms = Vec::with_capacity(f.records.len());
        for r in &f.records {
            entities.push(self.vehicle_entity(&t, r));
            transforms.push(json!({
                "timestamp": t,
                "parent_frame_id": "world",
                "child_frame_id": format!("vehicle_{}", r.id),
                "translation": vec3(r.position),
                "rotation": yaw_quat(yaw(r.attitude)),
            }));
        }
        let scene = json!({"deletions": [], "entities": entities});
        self.write(self.ch.scene_vehicles, k, &scene)?;
        self.write(self.ch.tf, k, &json!({ "transforms": transforms }))?;
        for r in f
            .records
            .iter()
            .filter(|r| r.flags.contains(RecordFlags::LIVE))
        {
            let Some(&channel) = self.ch.commands.get(r.id as usize) else {
                continue;
            };
            let msg = json!({
                "timestamp": t,
                "step": k,
                "id": r.id,
                "velocity": vec3(r.command),
                "answered": r.flags.contains(RecordFlags::ANSWERED),
            });
            self.write(channel, k, &msg)?;
        }
        Ok(())
    }

    fn vehicle_entity(&self, t: &Value, r: &VehicleRecord) -> Value {
        let down = r.flags.contains(RecordFlags::CRASHED) || !r.flags.contains(RecordFlags::LIVE);
        let leader = self.is_leader(r.id);
        let c = match (down, leader) {
            (true, _) => DOWN,
            (false, true) => LEADER,
            (false, false) => FOLLOWER,
        };
        let attribute = self.attributes.get(r.id as usize).copied().unwrap_or(0);
        let label = match (self.method, leader) {
            (MethodKind::Los, true) => format!("{} leader", r.id),
            (MethodKind::Los, false) => format!("{} F{attribute}", r.id),
            (MethodKind::Containment, true) => format!("{} L{attribute}", r.id),
            (MethodKind::Containment, false) => format!("{} F{attribute}", r.id),
        };
        let [x, y, z] = r.position;
        let d = 2.0 * self.radius;
        let mut body = json!({
            "spheres": [{"pose": pose(r.position, IDENTITY), "size": vec3([d; 3]), "color": colour(c)}],
            "texts": [text([x, y, z + self.radius + 0.15], &label, c)],
        });
        let v = r.command;
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if speed > 1e-3 && !down {
            body["arrows"] = json!([{
                "pose": pose(r.position, direction_quat(v)),
                "shaft_length": speed,
                "shaft_diameter": 0.03,
                "head_length": 0.1,
                "head_diameter": 0.08,
                "color": colour([c[0], c[1], c[2], 0.8]),
            }]);
        }
        entity(t, &format!("vehicle_{}", r.id), body)
    }

    fn scan(&mut self, s: &LidarScan) -> mcap::McapResult<()> {
        let Some(Some(channels)) = self.ch.scans.get(s.id as usize).copied() else {
            return Ok(());
        };
        let k = s.stamp.step;
        let t = self.ns(k);
        let beams = s.beams.max(1) as f64;
        let start = -self.fov / 2.0;
        let end = start + (beams - 1.0) * self.fov / beams;
        for (scanner, channel) in channels.into_iter().enumerate() {
            let (x, facing) = if scanner == 0 {
                (self.offset, IDENTITY)
            } else {
                (-self.offset, yaw_quat(std::f64::consts::PI))
            };
            // Built by hand: 2 x 684 numbers per scan, every scan step.
            let mut out = String::with_capacity(16 * 1024);
            let _ = write!(
                out,
                r#"{{"timestamp":{{"sec":{},"nsec":{}}},"frame_id":"vehicle_{}","pose":{},"start_angle":{start},"end_angle":{end},"ranges":["#,
                t / 1_000_000_000,
                t % 1_000_000_000,
                s.id,
                pose([x, 0.0, 0.0], facing),
            );
            for (j, &r) in s.scanner(scanner).iter().enumerate() {
                if j > 0 {
                    out.push(',');
                }
                if r >= s.max_range || !r.is_finite() {
                    out.push('0');
                } else {
                    let _ = write!(out, "{}", (f64::from(r) * 1000.0).round() / 1000.0);
                }
            }
            out.push_str(r#"],"intensities":[]}"#);
            self.write_raw(channel, k, out.as_bytes())?;
        }
        Ok(())
    }

    fn events(&mut self, all: &[RunEvent]) -> mcap::McapResult<()> {
        let new: Vec<RunEvent> = all.get(self.events_seen..).unwrap_or(&[]).to_vec();
        self.events_seen = all.len();
        for e in new {
            let fields = serde_json::to_value(&e).unwrap_or(Value::Null);
            let kind = fields["kind"].as_str().unwrap_or("event").to_string();
            let level = if kind == "collision" || kind == "agent_lost" {
                3
            } else {
                2
            };
            self.log(e.step, level, &kind, &fields.to_string())?;
        }
        Ok(())
    }

    /// A `foxglove.Log` line: level 2 info, 3 warning, 4 error.
    fn log(&mut self, step: u64, level: u8, name: &str, message: &str) -> mcap::McapResult<()> {
        let msg = json!({
            "timestamp": self.stamp(step),
            "level": level,
            "message": message,
            "name": name,
            "file": "",
            "line": 0,
        });
        self.write(self.ch.events, step, &msg)
    }
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

fn vec3(v: [f64; 3]) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

/// Quaternion as `[x, y, z, w]`.
fn quat(q: [f64; 4]) -> Value {
    json!({"x": q[0], "y": q[1], "z": q[2], "w": q[3]})
}

fn pose(p: [f64; 3], q: [f64; 4]) -> Value {
    json!({"position": vec3(p), "orientation": quat(q)})
}

fn colour(c: [f64; 4]) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
}

fn text(p: [f64; 3], s: &str, c: [f64; 4]) -> Value {
    json!({
        "pose": pose(p, IDENTITY),
        "billboard": true,
        "font_size": 14.0,
        "scale_invariant": true,
        "color": colour([c[0], c[1], c[2], 1.0]),
        "text": s,
    })
}

/// A scene entity with every primitive list present (empty unless given).
fn entity(t: &Value, id: &str, primitives: Value) -> Value {
    let mut e = json!({
        "timestamp": t,
        "frame_id": "world",
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [],
        "lines": [], "triangles": [], "texts": [], "models": [],
    });
    if let (Some(e), Some(p)) = (e.as_object_mut(), primitives.as_object()) {
        for (k, v) in p {
            e.insert(k.clone(), v.clone());
        }
    }
    e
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

/// JSON schemas of the messages (the subset of fields written).
mod schemas {
    use serde_json::{Value, json};

    fn object(title: &str, props: Value) -> Value {
        json!({"title": title, "type": "object", "properties": props})
    }

    fn num() -> Value {
        json!({"type": "number"})
    }

    fn int() -> Value {
        json!({"type": "integer"})
    }

    fn time() -> Value {
        object("time", json!({"sec": int(), "nsec": int()}))
    }

    fn vector3() -> Value {
        object(
            "foxglove.Vector3",
            json!({"x": num(), "y": num(), "z": num()}),
        )
    }

    fn quaternion() -> Value {
        object(
            "foxglove.Quaternion",
            json!({"x": num(), "y": num(), "z": num(), "w": num()}),
        )
    }

    fn pose() -> Value {
        object(
            "foxglove.Pose",
            json!({"position": vector3(), "orientation": quaternion()}),
        )
    }

    fn color() -> Value {
        object(
            "foxglove.Color",
            json!({"r": num(), "g": num(), "b": num(), "a": num()}),
        )
    }

    fn array(items: Value) -> Value {
        json!({"type": "array", "items": items})
    }

    fn shape(title: &str) -> Value {
        object(
            title,
            json!({"pose": pose(), "size": vector3(), "color": color()}),
        )
    }

    pub fn scene_update() -> Value {
        let text = object(
            "foxglove.TextPrimitive",
            json!({
                "pose": pose(), "billboard": {"type": "boolean"}, "font_size": num(),
                "scale_invariant": {"type": "boolean"}, "color": color(), "text": {"type": "string"},
            }),
        );
        let arrow = object(
            "foxglove.ArrowPrimitive",
            json!({
                "pose": pose(), "shaft_length": num(), "shaft_diameter": num(),
                "head_length": num(), "head_diameter": num(), "color": color(),
            }),
        );
        let entity = object(
            "foxglove.SceneEntity",
            json!({
                "timestamp": time(), "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": time(), "frame_locked": {"type": "boolean"},
                "metadata": array(object("foxglove.KeyValuePair", json!({"key": {"type": "string"}, "value": {"type": "string"}}))),
                "arrows": array(arrow), "cubes": array(shape("foxglove.CubePrimitive")),
                "spheres": array(shape("foxglove.SpherePrimitive")),
                "cylinders": array(json!({})), "lines": array(json!({})),
                "triangles": array(json!({})), "texts": array(text), "models": array(json!({})),
            }),
        );
        let deletion = object(
            "foxglove.SceneEntityDeletion",
            json!({"timestamp": time(), "type": int(), "id": {"type": "string"}}),
        );
        object(
            "foxglove.SceneUpdate",
            json!({"deletions": array(deletion), "entities": array(entity)}),
        )
    }

    pub fn frame_transforms() -> Value {
        let tf = object(
            "foxglove.FrameTransform",
            json!({
                "timestamp": time(), "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"}, "translation": vector3(), "rotation": quaternion(),
            }),
        );
        object("foxglove.FrameTransforms", json!({"transforms": array(tf)}))
    }

    pub fn laser_scan() -> Value {
        object(
            "foxglove.LaserScan",
            json!({
                "timestamp": time(), "frame_id": {"type": "string"}, "pose": pose(),
                "start_angle": num(), "end_angle": num(),
                "ranges": array(num()), "intensities": array(num()),
            }),
        )
    }

    pub fn log() -> Value {
        object(
            "foxglove.Log",
            json!({
                "timestamp": time(), "level": int(), "message": {"type": "string"},
                "name": {"type": "string"}, "file": {"type": "string"}, "line": int(),
            }),
        )
    }

    pub fn beacon() -> Value {
        object(
            "swarmpass.Beacon",
            json!({
                "timestamp": time(), "step": int(), "id": int(),
                "attribute": int(), "formation": int(), "goal_index": int(),
                "flags": int(), "leader_id": int(), "assignment_hash": {"type": "string"},
                "position": vector3(), "velocity": vector3(),
                "tracking_error": {"type": ["number", "null"]}, "reference": vector3(),
                "reference_heading": {"type": ["number", "null"]},
                "scale": {"type": ["number", "null"]}, "gap_m": {"type": ["number", "null"]},
                "failure": int(),
            }),
        )
    }

    pub fn command() -> Value {
        object(
            "swarmpass.Command",
            json!({
                "timestamp": time(), "step": int(), "id": int(),
                "velocity": vector3(), "answered": {"type": "boolean"},
            }),
        )
    }
}

impl Channels {
    /// One schema per message kind, one channel per topic and vehicle.
    fn add<W: std::io::Write + std::io::Seek>(
        w: &mut mcap::Writer<W>,
        s: &Scenario,
    ) -> mcap::McapResult<Self> {
        let json = "json";
        let none = BTreeMap::new();
        let schema = |w: &mut mcap::Writer<_>, name: &str, body: Value| {
            w.add_schema(name, "jsonschema", body.to_string().as_bytes())
        };
        let scene = schema(w, "foxglove.SceneUpdate", schemas::scene_update())?;
        let tf = schema(w, "foxglove.FrameTransforms", schemas::frame_transforms())?;
        let scan = schema(w, "foxglove.LaserScan", schemas::laser_scan())?;
        let log = schema(w, "foxglove.Log", schemas::log())?;
        let beacon = schema(w, "swarmpass.Beacon", schemas::beacon())?;
        let command = schema(w, "swarmpass.Command", schemas::command())?;
        let n = s.vehicles.len() as u32;
        let per = |w: &mut mcap::Writer<_>, schema_id, topic: &dyn Fn(u32) -> String| {
            (0..n)
                .map(|i| w.add_channel(schema_id, &topic(i), json, &none))
                .collect::<mcap::McapResult<Vec<u16>>>()
        };
        let beacons = per(w, beacon, &|i| format!("/agent/{i}/beacon"))?;
        let commands = per(w, command, &|i| format!("/agent/{i}/command"))?;
        let lidar_meta = BTreeMap::from([
            ("max_range_m".to_string(), s.lidar.max_range.to_string()),
            ("beams".to_string(), s.lidar.beams.to_string()),
            ("no_return".to_string(), "0".to_string()),
        ]);
        let scans = (0..n)
            .map(|i| {
                if !s.has_lidar(i) {
                    return Ok(None);
                }
                let front = format!("/vehicle/{i}/lidar/front");
                let rear = format!("/vehicle/{i}/lidar/rear");
                Ok(Some([
                    w.add_channel(scan, &front, json, &lidar_meta)?,
                    w.add_channel(scan, &rear, json, &lidar_meta)?,
                ]))
            })
            .collect::<mcap::McapResult<Vec<_>>>()?;
        Ok(Channels {
            scene_static: w.add_channel(scene, "/scene/static", json, &none)?,
            scene_vehicles: w.add_channel(scene, "/scene/vehicles", json, &none)?,
            tf: w.add_channel(tf, "/tf", json, &none)?,
            events: w.add_channel(log, "/events", json, &none)?,
            beacons,
            commands,
            scans,
        })
    }
}

/// The run's facts a player shows before any message: scenario, method, step.
fn write_metadata<W: std::io::Write + std::io::Seek>(
    w: &mut mcap::Writer<W>,
    s: &Scenario,
) -> mcap::McapResult<()> {
    let n = s.vehicles.len();
    w.write_metadata(&Metadata {
        name: "swarmpass".into(),
        metadata: BTreeMap::from([
            ("scenario".to_string(), s.name.clone()),
            (
                "method".to_string(),
                format!("{:?}", s.method).to_lowercase(),
            ),
            ("dt_s".to_string(), s.dt.to_string()),
            ("vehicles".to_string(), n.to_string()),
            ("scan_every".to_string(), s.lidar.scan_every.to_string()),
            (
                "collision_radius_m".to_string(),
                s.collision_radius.to_string(),
            ),
        ]),
    })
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
}
