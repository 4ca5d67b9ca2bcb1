//! The byte format of what crosses between hosts (the bridge).
//!
//! Inside a host messages travel as `#[repr(C)]` values in shared memory; a
//! memcpy of them is no wire format, since two builds could lay a struct out
//! differently. Between hosts every message is written field by field, in
//! declaration order, little-endian, behind a fixed header:
//!
//! | bytes | field |
//! |---|---|
//! | 4 | magic `SWPB` |
//! | 2 | wire version ([`VERSION`]) |
//! | 2 | kind ([`Kind`]) |
//! | 8 | sequence number on its stream (sender host -> receiver host) |
//! | 4 | vehicle id the frame concerns ([`crate::msg::WORLD_ID`] for none) |
//! | 4 | body length |
//!
//! Decoding never panics: a wrong magic, version or kind, a length that
//! disagrees with the kind, or a count beyond what the message holds is a
//! [`WireError`]. The join handshake ([`JoinRequest`], [`JoinReply`]) has a
//! magic of its own, `SWPJ`, so that a peer of another wire version is
//! refused with a message it can still read.

use thiserror::Error;

use crate::msg::{
    Beacon, BeaconFlags, Command, LidarScan, MAX_BEAMS, MAX_GOALS, MaybeId, Mission, Ready,
    RunControl, SCANNERS, Stamp, VehicleFlags, VehicleState,
};

/// The wire version this build speaks; a peer with another is refused.
pub const VERSION: u16 = 2;
/// The first bytes of every frame.
pub const MAGIC: [u8; 4] = *b"SWPB";
/// The first bytes of a join request or reply.
pub const JOIN_MAGIC: [u8; 4] = *b"SWPJ";
/// Bytes of the frame header.
pub const HEADER_BYTES: usize = 24;

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum Kind {
    Beacon = 1,
    State = 2,
    Scan = 3,
    Command = 4,
    Mission = 5,
    Control = 6,
    Ready = 7,
    /// The agent of the frame's id is gone from its host (dead or left).
    Lost = 8,
    /// A joined host's log file, sent to the main host at the end.
    Log = 9,
}

impl Kind {
    fn from_code(code: u16) -> Option<Self> {
        Some(match code {
            1 => Self::Beacon,
            2 => Self::State,
            3 => Self::Scan,
            4 => Self::Command,
            5 => Self::Mission,
            6 => Self::Control,
            7 => Self::Ready,
            8 => Self::Lost,
            9 => Self::Log,
            _ => return None,
        })
    }
}

/// Why bytes are no frame (or no handshake).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum WireError {
    #[error("{got} bytes, shorter than the {need} bytes of a {what}")]
    Short {
        what: &'static str,
        need: usize,
        got: usize,
    },
    #[error("magic {got:02x?} is not {expected:02x?}: not a swarmpass peer")]
    Magic { got: [u8; 4], expected: [u8; 4] },
    #[error("wire version {got}, this build speaks {VERSION}")]
    Version { got: u16 },
    #[error("unknown frame kind {0}")]
    Kind(u16),
    #[error("a {kind:?} frame of {got} body bytes; it takes {expected}")]
    Length {
        kind: Kind,
        expected: usize,
        got: usize,
    },
    #[error("field `{field}`: {message}")]
    Field {
        field: &'static str,
        message: String,
    },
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

/// The largest log file a host sends (its tail beyond is left out).
pub const MAX_LOG_BYTES: usize = 8 << 20;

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

/// Little-endian writer.
#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64s(&mut self, vs: &[f64]) {
        vs.iter().for_each(|v| self.f64(*v));
    }
    fn stamp(&mut self, s: Stamp) {
        self.u64(s.step);
        self.u64(s.sent_ns);
    }
    fn text(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }
}

/// Little-endian reader over a body whose length was checked.
struct Reader<'a> {
    b: &'a [u8],
    what: &'static str,
}

impl<'a> Reader<'a> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        if self.b.len() < N {
            return Err(WireError::Short {
                what: self.what,
                need: N,
                got: self.b.len(),
            });
        }
        let (head, rest) = self.b.split_at(N);
        self.b = rest;
        let mut a = [0u8; N];
        a.copy_from_slice(head);
        Ok(a)
    }
    fn u16(&mut self) -> Result<u16, WireError> {
        self.take().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Result<u32, WireError> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64, WireError> {
        self.take().map(u64::from_le_bytes)
    }
    fn f32(&mut self) -> Result<f32, WireError> {
        self.take().map(f32::from_le_bytes)
    }
    fn f64(&mut self) -> Result<f64, WireError> {
        self.take().map(f64::from_le_bytes)
    }
    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], WireError> {
        let mut a = [0.0; N];
        for v in &mut a {
            *v = self.f64()?;
        }
        Ok(a)
    }
    fn stamp(&mut self) -> Result<Stamp, WireError> {
        Ok(Stamp {
            step: self.u64()?,
            sent_ns: self.u64()?,
        })
    }
    fn text(&mut self, field: &'static str) -> Result<String, WireError> {
        let len = self.u32()? as usize;
        if self.b.len() < len {
            return Err(WireError::Short {
                what: field,
                need: len,
                got: self.b.len(),
            });
        }
        let (head, rest) = self.b.split_at(len);
        self.b = rest;
        String::from_utf8(head.to_vec()).map_err(|e| WireError::Field {
            field,
            message: e.to_string(),
        })
    }
}

/// Body bytes of the kinds of fixed size.
const BEACON_BODY: usize = 16 + 6 * 4 + 8 + 8 * 3 * 4 + 8 + 8 * 2 + 8 * 5 + 4 * 2;
const STATE_BODY: usize = 16 + 4 + 4 + 8 + 8 * 3 + 8 * 3 + 8 * 4 + 8 * 3;
const COMMAND_BODY: usize = 16 + 16 + 4 + 8 * 3;
const CONTROL_BODY: usize = 16 + 4;
const READY_BODY: usize = 16 + 4;
/// A scan's body before its ranges; a mission's before its goals.
const SCAN_HEAD: usize = 16 + 4 + 4 + 4;
const MISSION_HEAD: usize = 16 + 4;

fn put_beacon(o: &mut Writer, b: &Beacon) {
    o.stamp(b.stamp);
    for v in [b.id, b.attribute, b.formation, b.goal_index, b.flags.bits()] {
        o.u32(v);
    }
    o.u32(b.leader_id.get().unwrap_or(u32::MAX));
    o.u64(b.assignment_hash);
    o.f64s(&b.position);
    o.f64s(&b.velocity);
    o.f64(b.tracking_error);
    o.f64s(&b.reference);
    o.f64s(&b.reference_velocity);
    o.u64(b.reference_step);
    o.u64(b.relabel_step);
    o.f64(b.reference_heading);
    o.f64(b.scale);
    o.f64(b.gap_m);
    o.f64(b.needed_m);
    o.f64(b.offset_m);
    o.u32(b.failure);
    o.u32(b.discarded);
}

fn get_beacon(i: &mut Reader) -> Result<Beacon, WireError> {
    let stamp = i.stamp()?;
    let (id, attribute, formation, goal_index) = (i.u32()?, i.u32()?, i.u32()?, i.u32()?);
    // Undefined bits travel as they are: the receiver judges the beacon
    // (`Beacon::is_sane`) exactly as if a local neighbour had sent it.
    let flags = BeaconFlags::from_bits_retain(i.u32()?);
    let leader = i.u32()?;
    Ok(Beacon {
        stamp,
        id,
        attribute,
        formation,
        goal_index,
        flags,
        leader_id: MaybeId::from((leader != u32::MAX).then_some(leader)),
        assignment_hash: i.u64()?,
        position: i.f64s()?,
        velocity: i.f64s()?,
        tracking_error: i.f64()?,
        reference: i.f64s()?,
        reference_velocity: i.f64s()?,
        reference_step: i.u64()?,
        relabel_step: i.u64()?,
        reference_heading: i.f64()?,
        scale: i.f64()?,
        gap_m: i.f64()?,
        needed_m: i.f64()?,
        offset_m: i.f64()?,
        failure: i.u32()?,
        discarded: i.u32()?,
    })
}

fn put_state(o: &mut Writer, s: &VehicleState) {
    o.stamp(s.stamp);
    o.u32(s.id);
    o.u32(s.flags.bits());
    o.f64(s.t);
    o.f64s(&s.position);
    o.f64s(&s.velocity);
    o.f64s(&s.attitude);
    o.f64s(&s.body_rates);
}

fn get_state(i: &mut Reader) -> Result<VehicleState, WireError> {
    Ok(VehicleState {
        stamp: i.stamp()?,
        id: i.u32()?,
        flags: VehicleFlags::from_bits_retain(i.u32()?),
        t: i.f64()?,
        position: i.f64s()?,
        velocity: i.f64s()?,
        attitude: i.f64s()?,
        body_rates: i.f64s()?,
    })
}

fn put_scan(o: &mut Writer, s: &LidarScan) {
    o.stamp(s.stamp);
    o.u32(s.id);
    let beams = (s.beams as usize).min(MAX_BEAMS);
    o.u32(beams as u32);
    o.f32(s.max_range);
    for scanner in &s.ranges {
        scanner[..beams].iter().for_each(|r| o.f32(*r));
    }
}

fn get_scan(i: &mut Reader) -> Result<Box<LidarScan>, WireError> {
    let mut s = Box::<LidarScan>::default();
    s.stamp = i.stamp()?;
    s.id = i.u32()?;
    s.beams = i.u32()?;
    s.max_range = i.f32()?;
    for scanner in &mut s.ranges {
        for r in &mut scanner[..s.beams as usize] {
            *r = i.f32()?;
        }
    }
    Ok(s)
}

fn put_command(o: &mut Writer, c: &Command) {
    o.stamp(c.stamp);
    o.stamp(c.answers);
    o.u32(c.id);
    o.f64s(&c.velocity);
}

fn get_command(i: &mut Reader) -> Result<Command, WireError> {
    Ok(Command {
        stamp: i.stamp()?,
        answers: i.stamp()?,
        id: i.u32()?,
        _pad: 0,
        velocity: i.f64s()?,
    })
}

fn put_mission(o: &mut Writer, m: &Mission) {
    o.stamp(m.stamp);
    let n = (m.goal_count as usize).min(MAX_GOALS);
    o.u32(n as u32);
    m.goals[..n].iter().for_each(|g| o.f64s(g));
}

fn get_mission(i: &mut Reader) -> Result<Box<Mission>, WireError> {
    let mut m = Box::new(Mission::new(&[]));
    m.stamp = i.stamp()?;
    m.goal_count = i.u32()?;
    for g in &mut m.goals[..m.goal_count as usize] {
        *g = i.f64s()?;
    }
    Ok(m)
}

/// The body length a frame of `kind` must have, given its first bytes
/// (`head`: the count a scan or mission gives); an error if `head` is too
/// short to tell or the count is more than the message holds.
fn body_len(kind: Kind, head: &[u8]) -> Result<usize, WireError> {
    let count_at = |at: usize, max: usize, field: &'static str| -> Result<usize, WireError> {
        let bytes = head.get(at..at + 4).ok_or(WireError::Short {
            what: "frame body",
            need: at + 4,
            got: head.len(),
        })?;
        let n = u32::from_le_bytes(bytes.try_into().unwrap_or_default()) as usize;
        if n > max {
            return Err(WireError::Field {
                field,
                message: format!("{n} is more than the message holds ({max})"),
            });
        }
        Ok(n)
    };
    Ok(match kind {
        Kind::Beacon => BEACON_BODY,
        Kind::State => STATE_BODY,
        Kind::Command => COMMAND_BODY,
        Kind::Control => CONTROL_BODY,
        Kind::Ready => READY_BODY,
        Kind::Lost => 0,
        Kind::Scan => SCAN_HEAD + 4 * SCANNERS * count_at(20, MAX_BEAMS, "scan.beams")?,
        Kind::Mission => MISSION_HEAD + 24 * count_at(16, MAX_GOALS, "mission.goal_count")?,
        Kind::Log => {
            let name = count_at(0, 255, "log.name")?;
            4 + name + 4 + count_at(4 + name, MAX_LOG_BYTES, "log.text")?
        }
    })
}

/// Encodes `frame` as sequence number `seq` of its stream.
pub fn encode(seq: u64, frame: &Packet) -> Vec<u8> {
    let mut body = Writer::default();
    match frame {
        Packet::Beacon(b) => put_beacon(&mut body, b),
        Packet::State(s) => put_state(&mut body, s),
        Packet::Scan(s) => put_scan(&mut body, s),
        Packet::Command(c) => put_command(&mut body, c),
        Packet::Mission(m) => put_mission(&mut body, m),
        Packet::Control(c) => {
            body.stamp(c.stamp);
            body.u32(c.command);
        }
        Packet::Ready(r) => {
            body.stamp(r.stamp);
            body.u32(r.id);
        }
        Packet::Lost(_) => {}
        Packet::Log { name, text } => {
            let name: String = name.chars().take(64).collect();
            body.text(&name);
            let n = text.len().min(MAX_LOG_BYTES);
            body.u32(n as u32);
            body.0.extend_from_slice(&text[..n]);
        }
    }
    let mut o = Writer(Vec::with_capacity(HEADER_BYTES + body.0.len()));
    o.0.extend_from_slice(&MAGIC);
    o.u16(VERSION);
    o.u16(frame.kind() as u16);
    o.u64(seq);
    o.u32(frame.id());
    o.u32(body.0.len() as u32);
    o.0.extend_from_slice(&body.0);
    o.0
}

/// The message in `body`, whose length fits `kind`.
fn body_of(kind: Kind, id: u32, body: &[u8]) -> Result<Packet, WireError> {
    let mut i = Reader {
        b: body,
        what: "frame body",
    };
    Ok(match kind {
        Kind::Beacon => Packet::Beacon(get_beacon(&mut i)?),
        Kind::State => Packet::State(get_state(&mut i)?),
        Kind::Scan => Packet::Scan(get_scan(&mut i)?),
        Kind::Command => Packet::Command(get_command(&mut i)?),
        Kind::Mission => Packet::Mission(get_mission(&mut i)?),
        Kind::Control => Packet::Control(RunControl {
            stamp: i.stamp()?,
            command: i.u32()?,
            _pad: 0,
        }),
        Kind::Ready => Packet::Ready(Ready {
            stamp: i.stamp()?,
            id: i.u32()?,
            _pad: 0,
        }),
        Kind::Lost => Packet::Lost(id),
        Kind::Log => {
            let name = i.text("log.name")?;
            let n = i.u32()? as usize;
            Packet::Log {
                name,
                text: i.b[..n].to_vec(),
            }
        }
    })
}

/// Decodes one frame; refuses anything that is not exactly a frame of
/// this wire version.
pub fn decode(bytes: &[u8]) -> Result<Envelope, WireError> {
    let mut h = Reader {
        b: bytes,
        what: "frame header",
    };
    let magic: [u8; 4] = h.take()?;
    if magic != MAGIC {
        return Err(WireError::Magic {
            got: magic,
            expected: MAGIC,
        });
    }
    let version = h.u16()?;
    if version != VERSION {
        return Err(WireError::Version { got: version });
    }
    let code = h.u16()?;
    let kind = Kind::from_code(code).ok_or(WireError::Kind(code))?;
    let (seq, id, len) = (h.u64()?, h.u32()?, h.u32()? as usize);
    let body = h.b;
    let expected = body_len(kind, body)?;
    if len != expected || body.len() != expected {
        return Err(WireError::Length {
            kind,
            expected,
            got: body.len(),
        });
    }
    let frame = body_of(kind, id, body)?;
    if frame.id() != id {
        return Err(WireError::Field {
            field: "header.id",
            message: format!("{id}, but the body is vehicle {}'s", frame.id()),
        });
    }
    Ok(Envelope { seq, frame })
}

/// A host asking to join a run (`orchestrator join`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JoinRequest {
    /// The wire version the joining host speaks.
    pub wire_version: u16,
    /// The joining host's build ([`crate::run::build_id`]).
    pub build_id: u64,
    /// Its name, as the scenario's `[[vehicles]] host` gives it.
    pub host: String,
    /// Whether it accepts a run of another build (`--allow-mixed-builds`).
    pub allow_mixed_builds: bool,
}

/// The main host's answer to a [`JoinRequest`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JoinReply {
    /// Welcome: the run's name (its prefix on the main host), the scenario
    /// as flown (TOML text), the clock (`lockstep` or `realtime`), and the
    /// main host's build.
    Accepted {
        run: String,
        scenario: String,
        clock: String,
        build_id: u64,
    },
    /// Refused, and why.
    Refused(String),
}

impl JoinRequest {
    pub fn encode(&self) -> Vec<u8> {
        let mut o = Writer(JOIN_MAGIC.to_vec());
        o.u16(self.wire_version);
        o.u64(self.build_id);
        o.u32(u32::from(self.allow_mixed_builds));
        o.text(&self.host);
        o.0
    }

    /// Reads a request; a request of another wire version still decodes
    /// (its version is all the answer needs), anything else must be whole.
    pub fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        let mut i = join_reader(bytes, "join request")?;
        let r = Self {
            wire_version: i.u16()?,
            build_id: i.u64()?,
            allow_mixed_builds: i.u32()? != 0,
            host: i.text("join.host")?,
        };
        trailing(&i)?;
        Ok(r)
    }
}

impl JoinReply {
    pub fn encode(&self) -> Vec<u8> {
        let mut o = Writer(JOIN_MAGIC.to_vec());
        match self {
            Self::Accepted {
                run,
                scenario,
                clock,
                build_id,
            } => {
                o.u32(1);
                o.u64(*build_id);
                o.text(run);
                o.text(clock);
                o.text(scenario);
            }
            Self::Refused(why) => {
                o.u32(0);
                o.text(why);
            }
        }
        o.0
    }

    pub fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        let mut i = join_reader(bytes, "join reply")?;
        let r = match i.u32()? {
            1 => Self::Accepted {
                build_id: i.u64()?,
                run: i.text("reply.run")?,
                clock: i.text("reply.clock")?,
                scenario: i.text("reply.scenario")?,
            },
            0 => Self::Refused(i.text("reply.reason")?),
            other => {
                return Err(WireError::Field {
                    field: "reply.verdict",
                    message: format!("{other} is neither 0 (refused) nor 1 (accepted)"),
                });
            }
        };
        trailing(&i)?;
        Ok(r)
    }
}

fn join_reader<'a>(bytes: &'a [u8], what: &'static str) -> Result<Reader<'a>, WireError> {
    let mut i = Reader { b: bytes, what };
    let magic: [u8; 4] = i.take()?;
    if magic != JOIN_MAGIC {
        return Err(WireError::Magic {
            got: magic,
            expected: JOIN_MAGIC,
        });
    }
    Ok(i)
}

fn trailing(i: &Reader) -> Result<(), WireError> {
    if i.b.is_empty() {
        Ok(())
    } else {
        Err(WireError::Field {
            field: i.what,
            message: format!("{} bytes after its end", i.b.len()),
        })
    }
}

#[cfg(test)]
mod tests;
