//! A Foxglove viewer for the tests: reads flight.mcap back and decodes
//! every message with the schema it names, and speaks the Foxglove
//! WebSocket protocol (`foxglove.sdk.v1`) to `up --live` and `replay`.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::Child;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use foxglove::messages::{FrameTransforms, LaserScan, Log, SceneUpdate};
use foxglove::{Decode, Encode};
use orchestrator::flight_record::json::{BeaconMessage, CommandMessage};
use orchestrator::trace::TraceRow;
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// One message of a recording or a live stream, decoded.
#[derive(Debug)]
pub(crate) enum Decoded {
    Scene(SceneUpdate),
    Transforms(FrameTransforms),
    Scan(LaserScan),
    Log(Log),
    Beacon(BeaconMessage),
    Command(CommandMessage),
}

/// Decodes a protobuf message as `T`, checking the schema stored with it
/// is the SDK's own for `T`.
fn protobuf<T: Decode + Encode>(schema: &mcap::Schema, data: &[u8]) -> T {
    let own = T::get_schema().unwrap();
    assert_eq!(schema.encoding, own.encoding, "{}", schema.name);
    assert!(
        *schema.data == *own.data,
        "{}: not the SDK's schema",
        schema.name
    );
    T::decode(data).unwrap_or_else(|e| panic!("{}: {e}", schema.name))
}

fn json<T: Encode + serde::de::DeserializeOwned>(schema: &mcap::Schema, data: &[u8]) -> T {
    let own = T::get_schema().unwrap();
    assert_eq!(schema.encoding, "jsonschema", "{}", schema.name);
    assert!(
        *schema.data == *own.data,
        "{}: not swarmpass's schema",
        schema.name
    );
    let _: serde_json::Value = serde_json::from_slice(&schema.data).expect("schema is JSON");
    serde_json::from_slice(data).unwrap_or_else(|e| panic!("{}: {e}", schema.name))
}

/// Decodes `data` with the schema its channel names.
pub(crate) fn decode(schema: &mcap::Schema, data: &[u8]) -> Decoded {
    match schema.name.as_str() {
        "foxglove.SceneUpdate" => Decoded::Scene(protobuf(schema, data)),
        "foxglove.FrameTransforms" => Decoded::Transforms(protobuf(schema, data)),
        "foxglove.LaserScan" => Decoded::Scan(protobuf(schema, data)),
        "foxglove.Log" => Decoded::Log(protobuf(schema, data)),
        "swarmpass.Beacon" => Decoded::Beacon(json(schema, data)),
        "swarmpass.Command" => Decoded::Command(json(schema, data)),
        other => panic!("unknown schema {other}"),
    }
}

/// Asserts each vehicle of a `/scene/vehicles` update at `step` is where
/// trace.csv says; returns how many were checked.
pub(crate) fn matches_trace(update: &SceneUpdate, step: u64, rows: &[TraceRow]) -> usize {
    let mut checked = 0;
    for r in rows.iter().filter(|r| r.step == step) {
        let id = format!("vehicle_{}", r.id);
        let e = update.entities.iter().find(|e| e.id == id);
        let e = e.unwrap_or_else(|| panic!("step {step}: no {id}"));
        let p = e.spheres[0].pose.unwrap().position.unwrap();
        assert_eq!([p.x, p.y, p.z], r.pos(), "step {step}, {id}");
        checked += 1;
    }
    checked
}

/// What a viewer receives.
pub(crate) enum Received {
    Data {
        topic: String,
        t: u64,
        data: Vec<u8>,
    },
    Playback {
        status: u8,
        t: u64,
        did_seek: bool,
    },
    Closed,
}

/// A viewer connected to a Foxglove WebSocket server.
pub(crate) struct Viewer {
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    /// Advertised channels: topic -> (id, schema).
    pub channels: BTreeMap<String, (u64, mcap::Schema<'static>)>,
    subscriptions: BTreeMap<u32, String>,
}

/// The `ws://host:port` a child prints on stderr as `<prefix> ws://...`;
/// stderr is then drained by a thread.
pub(crate) fn printed_address(child: &mut Child, prefix: &str) -> String {
    let stderr = child.stderr.take().expect("stderr piped");
    let (tx, rx) = mpsc::channel();
    let prefix = prefix.to_string();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.strip_prefix(&prefix) {
                let addr = rest.split_whitespace().next().unwrap_or("").to_string();
                let _ = tx.send(addr);
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(60))
        .expect("the address printed")
}

impl Viewer {
    pub(crate) fn connect(url: &str) -> Self {
        let mut req = url.into_client_request().unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (ws, _) = tungstenite::connect(req).expect("connecting to the Foxglove server");
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        }
        Self {
            ws,
            channels: BTreeMap::new(),
            subscriptions: BTreeMap::new(),
        }
    }

    fn advertised(&mut self, text: &str) {
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        if v["op"] != "advertise" {
            return;
        }
        for c in v["channels"].as_array().unwrap() {
            let schema_text = c["schema"].as_str().unwrap_or("");
            let data = if c["schemaEncoding"] == "protobuf" {
                base64_decode(schema_text)
            } else {
                schema_text.as_bytes().to_vec()
            };
            let schema = mcap::Schema {
                id: 0,
                name: c["schemaName"].as_str().unwrap().into(),
                encoding: c["schemaEncoding"].as_str().unwrap().into(),
                data: data.into(),
            };
            let topic = c["topic"].as_str().unwrap().to_string();
            self.channels
                .insert(topic, (c["id"].as_u64().unwrap(), schema));
        }
    }

    /// The next data message or playback state (advertisements are noted).
    pub(crate) fn next(&mut self) -> Received {
        loop {
            let Ok(msg) = self.ws.read() else {
                return Received::Closed;
            };
            match msg {
                Message::Text(t) => self.advertised(&t),
                Message::Binary(b) if b[0] == 0x01 => {
                    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                    let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                    let topic = self.subscriptions.get(&sub).cloned().unwrap_or_default();
                    let data = b[13..].to_vec();
                    return Received::Data { topic, t, data };
                }
                Message::Binary(b) if b[0] == 0x05 => {
                    let t = u64::from_le_bytes(b[2..10].try_into().unwrap());
                    let did_seek = b[14] != 0;
                    return Received::Playback {
                        status: b[1],
                        t,
                        did_seek,
                    };
                }
                Message::Close(_) => return Received::Closed,
                _ => {}
            }
        }
    }

    /// Subscribes to `topics` once all are advertised.
    pub(crate) fn subscribe(&mut self, topics: &[&str]) {
        let deadline = Instant::now() + Duration::from_secs(30);
        while !topics.iter().all(|t| self.channels.contains_key(*t)) {
            assert!(Instant::now() < deadline, "never advertised: {topics:?}");
            let msg = self.ws.read().expect("advertisements");
            if let Message::Text(t) = msg {
                self.advertised(&t);
            }
        }
        let subs: Vec<serde_json::Value> = topics
            .iter()
            .enumerate()
            .map(|(k, t)| {
                self.subscriptions.insert(k as u32 + 1, t.to_string());
                serde_json::json!({"id": k + 1, "channelId": self.channels[*t].0})
            })
            .collect();
        let op = serde_json::json!({"op": "subscribe", "subscriptions": subs});
        self.ws.send(Message::text(op.to_string())).unwrap();
    }

    /// Decodes a data message of `topic` with its advertised schema.
    pub(crate) fn decode(&self, topic: &str, data: &[u8]) -> Decoded {
        decode(&self.channels[topic].1, data)
    }

    /// Asks to play at `speed` from `seek` (Foxglove's playback control).
    pub(crate) fn play_from(&mut self, seek: u64, speed: f32) {
        let mut b = vec![0x03, 0x00];
        b.extend_from_slice(&speed.to_le_bytes());
        b.push(1);
        b.extend_from_slice(&seek.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        self.ws.send(Message::binary(b)).unwrap();
    }
}

/// Standard base64 (the protocol's encoding of binary schemas).
fn base64_decode(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let digits: Vec<u8> = s.bytes().filter(|&c| c != b'=').map(value).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for chunk in digits.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (k, &d)| n | (u32::from(d) << (18 - 6 * k)));
        let bytes = n.to_be_bytes();
        out.extend_from_slice(&bytes[1..chunk.len()]);
    }
    out
}
