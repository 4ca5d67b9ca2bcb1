//! The frames between an agent and its Python runner: little-endian, fixed
//! layouts, every `f64` as its 8 bytes (Python's `struct.pack('<d')`), so a
//! number crosses exactly and a lock-step run stays reproducible to the
//! byte. The runner's side is `runtime/python/swarmpass.py` (`Decoder`,
//! `pack_beacon`); the layouts here and there must agree, which flying the
//! Python port against `agent::los` over the real runner checks (`tests.rs`).

use std::f64::consts::PI;

use model::scenario::LidarSpec;
use nalgebra::{Vector2, Vector3};
use shared::msg::{Beacon, BeaconFlags, LidarScan, MaybeId, SCANNERS, Stamp};

use model::method::Own;
use model::neighbours::Neighbours;

/// What a frame carries, its first byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum FrameKind {
    Init = 1,
    Observe = 2,
    Decide = 3,
    Ready = 10,
    BeaconReply = 11,
    CommandReply = 12,
    ErrorReply = 13,
}

impl FrameKind {
    pub(crate) fn from_byte(b: u8) -> Option<Self> {
        [
            Self::Init,
            Self::Observe,
            Self::Decide,
            Self::Ready,
            Self::BeaconReply,
            Self::CommandReply,
            Self::ErrorReply,
        ]
        .into_iter()
        .find(|k| *k as u8 == b)
    }
}

/// Bytes of a frame's header: kind (u8), payload length (u32).
pub(crate) const HEADER: usize = 5;

/// A frame being written.
#[derive(Debug, Default)]
pub(crate) struct PyFrame(pub Vec<u8>);

impl PyFrame {
    /// Starts a frame of `kind` (its length is patched in by [`PyFrame::finish`]).
    pub(crate) fn start(&mut self, kind: FrameKind) {
        self.0.clear();
        self.0.push(kind as u8);
        self.0.extend_from_slice(&[0; 4]);
    }

    pub(crate) fn finish(&mut self) -> &[u8] {
        let n = (self.0.len() - HEADER) as u32;
        self.0[1..HEADER].copy_from_slice(&n.to_le_bytes());
        &self.0
    }

    fn u8(&mut self, v: u8) {
        self.0.push(v);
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
    fn v3(&mut self, v: &[f64; 3]) {
        v.iter().for_each(|x| self.f64(*x));
    }
    pub(crate) fn bytes(&mut self, b: &[u8]) {
        self.0.extend_from_slice(b);
    }

    pub(crate) fn own(&mut self, o: &Own) {
        self.u32(o.id);
        self.u64(o.step);
        self.v3(&shared::msg::a3(&o.position));
        self.v3(&shared::msg::a3(&o.velocity));
        self.f64(o.yaw);
    }

    /// `scan` as seen from `own` through `mount`: per scanner its origin,
    /// first beam's world angle and field of view (beam k at
    /// `first + k fov / beams`, as `perception::chokepoint::Mount` casts
    /// them), then the ranges.
    pub(crate) fn scan(&mut self, scan: Option<&LidarScan>, own: &Own, mount: &ScanMount) {
        let Some(scan) = scan else {
            self.u8(0);
            return;
        };
        self.u8(1);
        let beams = (scan.beams as usize).min(shared::msg::MAX_BEAMS);
        self.u32(beams as u32);
        self.f32(scan.max_range);
        for s in 0..SCANNERS {
            let (sign, facing) = if s == 0 { (1.0, 0.0) } else { (-1.0, PI) };
            let origin = own.position.xy()
                + sign * mount.offset * Vector2::new(own.yaw.cos(), own.yaw.sin());
            self.f64(origin.x);
            self.f64(origin.y);
            self.f64(own.yaw + facing - mount.fov / 2.0);
            self.f64(mount.fov);
            scan.scanner(s).iter().for_each(|r| self.f32(*r));
        }
    }

    pub(crate) fn beacon(&mut self, b: &Beacon) {
        self.u32(b.id);
        self.u64(b.stamp.step);
        for v in [b.attribute, b.formation, b.goal_index, b.flags.bits()] {
            self.u32(v);
        }
        self.u32(b.leader_id.get().unwrap_or(u32::MAX));
        self.u64(b.assignment_hash);
        self.v3(&b.position);
        self.v3(&b.velocity);
        self.f64(b.tracking_error);
        self.v3(&b.reference);
        self.v3(&b.reference_velocity);
        self.u64(b.reference_step);
        self.u64(b.relabel_step);
        for v in [
            b.reference_heading,
            b.scale,
            b.gap_m,
            b.needed_m,
            b.offset_m,
        ] {
            self.f64(v);
        }
        self.u32(b.failure);
        self.u32(b.discarded);
    }

    /// The living neighbours' latest beacons (id order), then the lost.
    pub(crate) fn neighbours(&mut self, n: &Neighbours) {
        let alive: Vec<&Beacon> = n.alive().collect();
        self.u32(alive.len() as u32);
        alive.into_iter().for_each(|b| self.beacon(b));
        let lost: Vec<u32> = n.expected().filter(|j| n.is_lost(*j)).collect();
        self.u32(lost.len() as u32);
        lost.into_iter().for_each(|j| self.u32(j));
    }

    pub(crate) fn goals(&mut self, goals: &[Vector3<f64>]) {
        self.u32(goals.len() as u32);
        goals.iter().for_each(|g| self.v3(&shared::msg::a3(g)));
    }
}

/// Where the LiDAR's two scanners sit on the body (`[lidar]`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScanMount {
    pub fov: f64,
    pub offset: f64,
}

impl ScanMount {
    pub(crate) fn new(spec: &LidarSpec) -> Self {
        Self {
            fov: spec.fov_deg.to_radians(),
            offset: spec.offset,
        }
    }
}

/// Reads little-endian fields off a reply.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let (head, rest) = self.0.split_first_chunk::<N>()?;
        self.0 = rest;
        Some(*head)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.take().map(f64::from_le_bytes)
    }
    fn v3(&mut self) -> Option<[f64; 3]> {
        Some([self.f64()?, self.f64()?, self.f64()?])
    }
}

/// The beacon a runner replied with (its `id` and `stamp` are the
/// protocol's to fill in); `None` if the record is short or its flags
/// undefined.
pub(crate) fn read_beacon(bytes: &[u8]) -> Option<Beacon> {
    let mut r = Reader(bytes);
    let (_id, _step) = (r.u32()?, r.u64()?);
    let (attribute, formation, goal_index) = (r.u32()?, r.u32()?, r.u32()?);
    let flags = BeaconFlags::from_bits(r.u32()?)?;
    let leader = r.u32()?;
    Some(Beacon {
        stamp: Stamp::default(),
        id: 0,
        attribute,
        formation,
        goal_index,
        flags,
        leader_id: MaybeId::from((leader != u32::MAX).then_some(leader)),
        assignment_hash: r.u64()?,
        position: r.v3()?,
        velocity: r.v3()?,
        tracking_error: r.f64()?,
        reference: r.v3()?,
        reference_velocity: r.v3()?,
        reference_step: r.u64()?,
        relabel_step: r.u64()?,
        reference_heading: r.f64()?,
        scale: r.f64()?,
        gap_m: r.f64()?,
        needed_m: r.f64()?,
        offset_m: r.f64()?,
        failure: r.u32()?,
        discarded: r.u32()?,
    })
}

/// A runner's answer to a decide frame: the velocity and, if the method
/// gave up, why.
pub(crate) fn read_command(bytes: &[u8]) -> Option<(Vector3<f64>, Option<String>)> {
    let mut r = Reader(bytes);
    let v = r.v3()?;
    let (&gave_up, why) = r.0.split_first()?;
    let why = (gave_up != 0).then(|| String::from_utf8_lossy(why).into_owned());
    Some((shared::msg::v3(v), why))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bytes of one beacon record (`BEACON` in the runner).
    const BEACON_BYTES: usize = 208;

    #[test]
    fn a_beacon_record_has_the_runners_size_and_reads_back() {
        let b = Beacon {
            attribute: 3,
            flags: BeaconFlags::AVOIDING | BeaconFlags::DONE,
            leader_id: MaybeId::from(Some(0)),
            position: [1.0 / 3.0, -2.5, 1e-300],
            gap_m: f64::INFINITY,
            reference_step: u64::MAX,
            ..Default::default()
        };
        let mut f = PyFrame::default();
        f.beacon(&b);
        assert_eq!(f.0.len(), BEACON_BYTES);
        let back = read_beacon(&f.0).unwrap();
        assert_eq!(back.position, b.position);
        assert_eq!((back.attribute, back.flags), (3, b.flags));
        assert_eq!(back.leader_id.get(), Some(0));
        assert_eq!(back.gap_m, f64::INFINITY);
        assert!(read_beacon(&f.0[..BEACON_BYTES - 1]).is_none());
    }

    #[test]
    fn a_frame_says_its_kind_and_length() {
        let mut f = PyFrame::default();
        f.start(FrameKind::Decide);
        f.goals(&[Vector3::new(1.0, 2.0, 3.0)]);
        let bytes = f.finish();
        assert_eq!(FrameKind::from_byte(bytes[0]), Some(FrameKind::Decide));
        assert_eq!(u32::from_le_bytes(bytes[1..5].try_into().unwrap()), 28);
    }
}
