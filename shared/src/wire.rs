//! The byte format of what crosses between hosts (the bridge).
//!
//! Inside a host messages travel as `#[repr(C)]` values in shared memory; a
//! memcpy of them is no wire format, since two builds could lay a struct out
//! differently. Between hosts every message is encoded with serde in
//! [postcard](https://docs.rs/postcard)'s format (integers as varints, floats
//! as their little-endian bytes, no field names), behind a [`Header`]:
//!
//! | field | encoding |
//! |---|---|
//! | magic `SWPB` | 4 bytes |
//! | wire version ([`VERSION`]) | `u16`, little-endian, always 2 bytes |
//! | kind ([`Kind`]) | varint: the variant's index |
//! | sequence number on its stream (sender host -> receiver host) | varint |
//! | vehicle id the frame concerns ([`crate::msg::WORLD_ID`] for none) | varint |
//!
//! The body follows: the message's fields in declaration order ([`Lost`]:
//! none; a log: its name, then its bytes). Padding (`_pad`) is not sent.
//!
//! **Postcard is positional: field order is protocol.** Reordering, adding
//! or removing a field of a message that crosses (in [`crate::msg`]), of the
//! header or of the handshake, or a variant of [`Kind`], changes the bytes
//! without any compiler error: bump [`VERSION`] with it. The golden tests
//! (`wire/tests.rs`) fail when the bytes change.
//!
//! [`decode`] never panics. A wrong magic, version or kind, a body cut
//! short, bytes after its end, or a count beyond what the message holds is
//! a [`WireError`]. Numbers travel as they are (NaN too): the receiver
//! judges a message (`Beacon::is_sane`) exactly as if a local sender had
//! published it.
//!
//! The join handshake ([`JoinRequest`], [`JoinReply`]) has a magic of its
//! own, `SWPJ`. Its preamble and its refusal keep the layout every version
//! so far has used, so that a peer of another version is refused with a
//! message it can read: a request opens with the magic and its version
//! (`u16`); a reply with the magic and a verdict (`u32`: 0 refused, else
//! the wire version of the acceptance that follows); a refusal's reason is
//! its length (`u32`) and its UTF-8; all little-endian. The rest is
//! postcard.
//!
//! [`Lost`]: Packet::Lost

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::clock::ClockMode;
use crate::msg::{
    Beacon, Command, LidarScan, MAX_BEAMS, MAX_GOALS, Mission, Ready, RunControl, VehicleState,
};

/// The wire version this build speaks; a peer with another is refused.
pub const VERSION: u16 = 5;
/// The first bytes of every frame.
pub const MAGIC: [u8; 4] = *b"SWPB";
/// The first bytes of a join request or reply.
pub const JOIN_MAGIC: [u8; 4] = *b"SWPJ";
/// The largest log file a host sends (its tail beyond is left out).
pub const MAX_LOG_BYTES: usize = 8 << 20;
/// The longest log file name a host sends, in characters.
const MAX_LOG_NAME: usize = 64;

/// What a frame carries; on the wire, the variant's index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    Beacon,
    State,
    Scan,
    Command,
    Mission,
    Control,
    Ready,
    /// The agent of the frame's id is gone from its host (dead or left).
    Lost,
    /// A joined host's log file, sent to the main host at the end.
    Log,
}

/// The fixed part before every frame's body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub magic: [u8; 4],
    /// Fixed width, so that any version reads it.
    #[serde(with = "postcard::fixint::le")]
    pub version: u16,
    pub kind: Kind,
    /// Sequence number on its stream.
    pub seq: u64,
    /// The vehicle the frame concerns.
    pub id: u32,
}

/// What a frame and a join request open with, in every version.
#[derive(Deserialize)]
struct Preamble {
    magic: [u8; 4],
    #[serde(with = "postcard::fixint::le")]
    version: u16,
}

/// Why bytes are no frame (or no handshake), or a message no bytes.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum WireError {
    #[error("{what} is cut short")]
    Truncated { what: &'static str },
    #[error("{what} is malformed: {reason}")]
    Malformed {
        what: &'static str,
        #[source]
        reason: postcard::Error,
    },
    #[error("{what} has {extra} bytes after its end")]
    Trailing { what: &'static str, extra: usize },
    #[error("magic {got:02x?} is not {expected:02x?}: not a swarmpass peer")]
    Magic { got: [u8; 4], expected: [u8; 4] },
    #[error("wire version {got}, this build speaks {VERSION}")]
    Version { got: u16 },
    #[error("unknown frame kind {0}")]
    Kind(u32),
    #[error("field `{field}`: {message}")]
    Field {
        field: &'static str,
        message: String,
    },
    #[error("{what} cannot be encoded: {reason}")]
    Encode {
        what: &'static str,
        #[source]
        reason: postcard::Error,
    },
}

impl WireError {
    fn decoding(what: &'static str, reason: postcard::Error) -> Self {
        match reason {
            postcard::Error::DeserializeUnexpectedEnd => Self::Truncated { what },
            reason => Self::Malformed { what, reason },
        }
    }
}

/// One message between hosts.
#[derive(Debug, Clone)]
pub enum Packet {
    Beacon(Beacon),
    State(VehicleState),
    Scan(Box<LidarScan>),
    Command(Command),
    Mission(Box<Mission>),
    Control(RunControl),
    Ready(Ready),
    /// Agent `.0` is gone from its host.
    Lost(u32),
    /// A log file of the sending host: its name and contents (at most
    /// [`MAX_LOG_BYTES`]; an empty name ends the host's logs).
    Log {
        name: String,
        text: Vec<u8>,
    },
}

impl Packet {
    pub fn kind(&self) -> Kind {
        match self {
            Self::Beacon(_) => Kind::Beacon,
            Self::State(_) => Kind::State,
            Self::Scan(_) => Kind::Scan,
            Self::Command(_) => Kind::Command,
            Self::Mission(_) => Kind::Mission,
            Self::Control(_) => Kind::Control,
            Self::Ready(_) => Kind::Ready,
            Self::Lost(_) => Kind::Lost,
            Self::Log { .. } => Kind::Log,
        }
    }

    /// The vehicle the frame concerns ([`crate::msg::WORLD_ID`]: none).
    pub fn id(&self) -> u32 {
        match self {
            Self::Beacon(b) => b.id,
            Self::State(s) => s.id,
            Self::Scan(s) => s.id,
            Self::Command(c) => c.id,
            Self::Ready(r) => r.id,
            Self::Lost(id) => *id,
            Self::Mission(_) | Self::Control(_) | Self::Log { .. } => crate::msg::WORLD_ID,
        }
    }
}

/// A decoded frame with its stream sequence number.
#[derive(Debug, Clone)]
pub struct Envelope {
    pub seq: u64,
    pub frame: Packet,
}

/// `value` appended to `out`.
fn put<T: Serialize + ?Sized>(
    what: &'static str,
    value: &T,
    out: Vec<u8>,
) -> Result<Vec<u8>, WireError> {
    postcard::to_extend(value, out).map_err(|reason| WireError::Encode { what, reason })
}

/// A `T` from the start of `bytes`, and what follows it.
fn take<'a, T: Deserialize<'a>>(
    what: &'static str,
    bytes: &'a [u8],
) -> Result<(T, &'a [u8]), WireError> {
    postcard::take_from_bytes(bytes).map_err(|e| WireError::decoding(what, e))
}

/// A `T` that is all of `bytes`.
fn whole<'a, T: Deserialize<'a>>(what: &'static str, bytes: &'a [u8]) -> Result<T, WireError> {
    let (value, rest) = take(what, bytes)?;
    if !rest.is_empty() {
        return Err(WireError::Trailing {
            what,
            extra: rest.len(),
        });
    }
    Ok(value)
}

/// Encodes `frame` as sequence number `seq` of its stream.
pub fn encode(seq: u64, frame: &Packet) -> Result<Vec<u8>, WireError> {
    let header = Header {
        magic: MAGIC,
        version: VERSION,
        kind: frame.kind(),
        seq,
        id: frame.id(),
    };
    let out = put("frame header", &header, Vec::new())?;
    match frame {
        Packet::Beacon(b) => put("beacon", b, out),
        Packet::State(s) => put("state", s, out),
        Packet::Scan(s) => put("scan", s.as_ref(), out),
        Packet::Command(c) => put("command", c, out),
        Packet::Mission(m) => put("mission", m.as_ref(), out),
        Packet::Control(c) => put("run control", c, out),
        Packet::Ready(r) => put("ready", r, out),
        Packet::Lost(_) => Ok(out),
        Packet::Log { name, text } => {
            let end = name
                .char_indices()
                .nth(MAX_LOG_NAME)
                .map_or(name.len(), |(at, _)| at);
            let text = &text[..text.len().min(MAX_LOG_BYTES)];
            put("log", &(&name[..end], text), out)
        }
    }
}

/// Decodes one frame; refuses anything that is not exactly a frame of
/// this wire version.
pub fn decode(bytes: &[u8]) -> Result<Envelope, WireError> {
    let (header, body) = read_header(bytes)?;
    let frame = match header.kind {
        Kind::Beacon => Packet::Beacon(whole("beacon", body)?),
        Kind::State => Packet::State(whole("state", body)?),
        Kind::Scan => Packet::Scan(Box::new(whole("scan", body)?)),
        Kind::Command => Packet::Command(whole("command", body)?),
        Kind::Mission => Packet::Mission(Box::new(whole("mission", body)?)),
        Kind::Control => Packet::Control(whole("run control", body)?),
        Kind::Ready => Packet::Ready(whole("ready", body)?),
        Kind::Lost => {
            whole::<()>("lost", body)?;
            Packet::Lost(header.id)
        }
        Kind::Log => {
            let (name, text) = whole("log", body)?;
            Packet::Log { name, text }
        }
    };
    holds(&frame)?;
    if frame.id() != header.id {
        return Err(WireError::Field {
            field: "header.id",
            message: format!("{}, but the body is vehicle {}'s", header.id, frame.id()),
        });
    }
    Ok(Envelope {
        seq: header.seq,
        frame,
    })
}

/// The header of `bytes` and the body after it, checked in the order a
/// stranger is told apart: magic, version, then kind.
fn read_header(bytes: &[u8]) -> Result<(Header, &[u8]), WireError> {
    let what = "frame header";
    let (preamble, after) = take::<Preamble>(what, bytes)?;
    check_preamble(&preamble, MAGIC)?;
    take::<Header>(what, bytes).map_err(|e| {
        match (take::<u32>(what, after), take::<Kind>(what, after)) {
            // A number where the kind is, but no kind this build knows.
            (Ok((code, _)), Err(_)) => WireError::Kind(code),
            _ => e,
        }
    })
}

fn check_preamble(preamble: &Preamble, magic: [u8; 4]) -> Result<(), WireError> {
    if preamble.magic != magic {
        return Err(WireError::Magic {
            got: preamble.magic,
            expected: magic,
        });
    }
    if preamble.version != VERSION {
        return Err(WireError::Version {
            got: preamble.version,
        });
    }
    Ok(())
}

/// Refuses a count beyond what its message holds: the receiver would index
/// past it.
fn holds(frame: &Packet) -> Result<(), WireError> {
    let (field, n, max) = match frame {
        Packet::Scan(s) => ("scan.beams", s.beams as usize, MAX_BEAMS),
        Packet::Mission(m) => ("mission.goal_count", m.goal_count as usize, MAX_GOALS),
        Packet::Log { name, .. } if name.chars().count() > MAX_LOG_NAME => {
            ("log.name", name.chars().count(), MAX_LOG_NAME)
        }
        Packet::Log { text, .. } => ("log.text", text.len(), MAX_LOG_BYTES),
        _ => return Ok(()),
    };
    if n > max {
        return Err(WireError::Field {
            field,
            message: format!("{n} is more than the message holds ({max})"),
        });
    }
    Ok(())
}

/// How long, by default, the main host waits for the others to join
/// (`up --join-timeout`) and a joining host for the main one (`join
/// --timeout`), s: the same on both sides, whichever is started first.
pub const JOIN_TIMEOUT_S: u64 = 120;

/// A host asking to join a run (`orchestrator join`); on the wire after
/// [`JOIN_MAGIC`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinRequest {
    /// The wire version the joining host speaks; first and fixed width, so
    /// that any version reads it.
    #[serde(with = "postcard::fixint::le")]
    pub wire_version: u16,
    /// The joining host's build ([`crate::run::build_id`]).
    pub build_id: u64,
    /// Its name, as the scenario's `[[vehicles]] host` gives it.
    pub host: String,
    /// Whether it accepts a run of another build (`--allow-mixed-builds`).
    pub allow_mixed_builds: bool,
}

/// What an accepted host is told.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Welcome {
    /// The main host's build.
    pub build_id: u64,
    /// The run's name (its prefix on the main host).
    pub run: String,
    #[serde(with = "ClockOnWire")]
    pub clock: ClockMode,
    /// The scenario as flown (TOML text).
    pub scenario: String,
}

/// [`ClockMode`]'s encoding (serde's remote derive: the scenario's type
/// derives no `Serialize`). The variants' order here is protocol.
#[derive(Serialize, Deserialize)]
#[serde(remote = "ClockMode")]
enum ClockOnWire {
    Lockstep,
    Realtime,
}

/// The main host's answer to a [`JoinRequest`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JoinReply {
    Accepted(Welcome),
    /// Refused, and why.
    Refused(String),
}

/// The verdict of a refusal.
const REFUSED: u32 = 0;

impl JoinRequest {
    pub fn encode(&self) -> Result<Vec<u8>, WireError> {
        put("join request", self, JOIN_MAGIC.to_vec())
    }

    /// Reads a request; one of another wire version is
    /// [`WireError::Version`], since nothing after its version need be
    /// laid out as this build's.
    pub fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        let what = "join request";
        let (preamble, _) = take::<Preamble>(what, bytes)?;
        check_preamble(&preamble, JOIN_MAGIC)?;
        let (_, request) = whole::<([u8; 4], Self)>(what, bytes)?;
        Ok(request)
    }
}

impl JoinReply {
    pub fn encode(&self) -> Result<Vec<u8>, WireError> {
        let mut out = JOIN_MAGIC.to_vec();
        match self {
            Self::Accepted(welcome) => {
                out.extend_from_slice(&u32::from(VERSION).to_le_bytes());
                put("join reply", welcome, out)
            }
            Self::Refused(why) => {
                out.extend_from_slice(&REFUSED.to_le_bytes());
                let len = u32::try_from(why.len()).unwrap_or(u32::MAX);
                out.extend_from_slice(&len.to_le_bytes());
                out.extend_from_slice(&why.as_bytes()[..len as usize]);
                Ok(out)
            }
        }
    }

    pub fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        let what = "join reply";
        let rest = bytes
            .strip_prefix(&JOIN_MAGIC)
            .ok_or_else(|| WireError::Magic {
                got: first_four(bytes),
                expected: JOIN_MAGIC,
            })?;
        let (verdict, rest) = le_u32(what, rest)?;
        match verdict {
            REFUSED => {
                let (len, text) = le_u32("the refusal's reason", rest)?;
                if text.len() != len as usize {
                    return Err(WireError::Field {
                        field: "reply.reason",
                        message: format!("{} bytes, its length says {len}", text.len()),
                    });
                }
                String::from_utf8(text.to_vec())
                    .map(Self::Refused)
                    .map_err(|e| WireError::Field {
                        field: "reply.reason",
                        message: e.to_string(),
                    })
            }
            v if v == u32::from(VERSION) => whole(what, rest).map(Self::Accepted),
            other => Err(WireError::Field {
                field: "reply.verdict",
                message: format!(
                    "{other}: neither a refusal (0) nor an acceptance in wire version {VERSION}"
                ),
            }),
        }
    }
}

/// The first four bytes of `bytes` (zeros past its end), for an error.
fn first_four(bytes: &[u8]) -> [u8; 4] {
    let mut got = [0; 4];
    let n = bytes.len().min(4);
    got[..n].copy_from_slice(&bytes[..n]);
    got
}

/// A little-endian `u32` from the start of `bytes` (the handshake's fixed
/// layout), and what follows it.
fn le_u32<'a>(what: &'static str, bytes: &'a [u8]) -> Result<(u32, &'a [u8]), WireError> {
    let (head, rest) = bytes
        .split_first_chunk::<4>()
        .ok_or(WireError::Truncated { what })?;
    Ok((u32::from_le_bytes(*head), rest))
}

#[cfg(test)]
mod tests;
