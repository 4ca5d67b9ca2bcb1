//! swarmpass's own messages, `swarmpass.Beacon` and `swarmpass.Command`:
//! JSON with a JSON schema (Foxglove has no type for them; its Raw
//! Messages and Plot panels read any JSON).

use foxglove::Schema;
use foxglove::bytes::BufMut;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use shared::msg::{Beacon, RecordFlags, VehicleRecord};

/// Sim time as Foxglove's JSON `time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JsonTime {
    pub sec: u64,
    pub nsec: u64,
}

impl JsonTime {
    pub fn of(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            nsec: ns % 1_000_000_000,
        }
    }
}

/// `{x, y, z}`, as Foxglove's panels expect vectors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JsonVector {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<[f64; 3]> for JsonVector {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

/// Every beacon an agent sent; NaN (no value yet) is `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BeaconMessage {
    pub timestamp: JsonTime,
    pub step: u64,
    pub id: u32,
    pub attribute: u32,
    pub formation: u32,
    pub goal_index: u32,
    pub flags: u32,
    /// The leader this agent follows, if it knows one.
    pub leader_id: Option<u32>,
    pub assignment_hash: String,
    pub position: JsonVector,
    pub velocity: JsonVector,
    pub tracking_error: Option<f64>,
    pub reference: JsonVector,
    pub reference_heading: Option<f64>,
    pub scale: Option<f64>,
    pub gap_m: Option<f64>,
    pub failure: u32,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl BeaconMessage {
    pub fn new(b: &Beacon, ns: u64) -> Self {
        Self {
            timestamp: JsonTime::of(ns),
            step: b.stamp.step,
            id: b.id,
            attribute: b.attribute,
            formation: b.formation,
            goal_index: b.goal_index,
            flags: b.flags.bits(),
            leader_id: b.leader_id.get(),
            assignment_hash: format!("{:016x}", b.assignment_hash),
            position: b.position.into(),
            velocity: b.velocity.into(),
            tracking_error: finite(b.tracking_error),
            reference: b.reference.into(),
            reference_heading: finite(b.reference_heading),
            scale: finite(b.scale),
            gap_m: finite(b.gap_m),
            failure: b.failure,
        }
    }
}

/// The velocity setpoint the world applied to a vehicle at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandMessage {
    pub timestamp: JsonTime,
    pub step: u64,
    pub id: u32,
    pub velocity: JsonVector,
    pub answered: bool,
}

impl CommandMessage {
    pub fn new(r: &VehicleRecord, step: u64, ns: u64) -> Self {
        Self {
            timestamp: JsonTime::of(ns),
            step,
            id: r.id,
            velocity: r.command.into(),
            answered: r.flags.contains(RecordFlags::ANSWERED),
        }
    }
}

/// Schema name and JSON schema of a swarmpass JSON message.
trait JsonSchema {
    const NAME: &'static str;
    fn schema() -> Value;
}

impl JsonSchema for BeaconMessage {
    const NAME: &'static str = "swarmpass.Beacon";
    fn schema() -> Value {
        let maybe = json!({"type": ["number", "null"]});
        object(
            Self::NAME,
            json!({
                "timestamp": time(), "step": int(), "id": int(),
                "attribute": int(), "formation": int(), "goal_index": int(),
                "flags": int(), "leader_id": {"type": ["integer", "null"]}, "assignment_hash": {"type": "string"},
                "position": vector3(), "velocity": vector3(),
                "tracking_error": maybe, "reference": vector3(),
                "reference_heading": maybe, "scale": maybe, "gap_m": maybe,
                "failure": int(),
            }),
        )
    }
}

impl JsonSchema for CommandMessage {
    const NAME: &'static str = "swarmpass.Command";
    fn schema() -> Value {
        object(
            Self::NAME,
            json!({
                "timestamp": time(), "step": int(), "id": int(),
                "velocity": vector3(), "answered": {"type": "boolean"},
            }),
        )
    }
}

/// Both messages go out as JSON under their JSON schema.
macro_rules! encode_as_json {
    ($($ty:ty),*) => {$(
        impl foxglove::Encode for $ty {
            type Error = serde_json::Error;

            fn get_schema() -> Option<Schema> {
                let schema = <$ty as JsonSchema>::schema().to_string();
                Some(Schema::new(<$ty as JsonSchema>::NAME, "jsonschema", schema.into_bytes()))
            }

            fn get_message_encoding() -> String {
                "json".into()
            }

            fn encode(&self, buf: &mut impl BufMut) -> Result<(), Self::Error> {
                serde_json::to_writer(buf.writer(), self)
            }
        }
    )*};
}

encode_as_json!(BeaconMessage, CommandMessage);

fn object(title: &str, props: Value) -> Value {
    json!({"title": title, "type": "object", "properties": props})
}

fn int() -> Value {
    json!({"type": "integer"})
}

fn time() -> Value {
    object("time", json!({"sec": int(), "nsec": int()}))
}

fn vector3() -> Value {
    let num = json!({"type": "number"});
    object("foxglove.Vector3", json!({"x": num, "y": num, "z": num}))
}
