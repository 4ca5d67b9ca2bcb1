use proptest::prelude::*;

use super::*;
use crate::msg::{RunCommand, WORLD_ID};

fn command() -> Command {
    Command {
        stamp: Stamp {
            step: 7,
            sent_ns: 0x0102_0304_0506_0708,
        },
        answers: Stamp {
            step: 7,
            sent_ns: 9,
        },
        id: 3,
        _pad: 0,
        velocity: [1.0, -0.5, 0.0],
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn a_command_has_these_bytes_on_the_wire() {
    // Written out by hand from the format in the module's doc: a change of
    // these bytes is a new wire version.
    let golden = concat!(
        "53575042",
        "0200",
        "0400",
        "2a00000000000000",
        "03000000",
        "3c000000", // header
        "0700000000000000",
        "0807060504030201", // stamp
        "0700000000000000",
        "0900000000000000", // answers
        "03000000",         // id
        "000000000000f03f",
        "000000000000e0bf",
        "0000000000000000", // velocity
    );
    let bytes = encode(42, &Packet::Command(command()));
    assert_eq!(hex(&bytes), golden);
    let back = decode(&bytes).unwrap();
    assert_eq!(back.seq, 42);
    let Packet::Command(c) = back.frame else {
        panic!("not a command: {back:?}")
    };
    assert_eq!(
        (c.id, c.stamp, c.answers, c.velocity),
        (3, command().stamp, command().answers, command().velocity)
    );
}

#[test]
fn a_lost_agent_is_a_bare_header() {
    let bytes = encode(1, &Packet::Lost(5));
    assert_eq!(
        hex(&bytes),
        "535750420200080001000000000000000500000000000000"
    );
    assert!(matches!(decode(&bytes).unwrap().frame, Packet::Lost(5)));
}

#[test]
fn a_log_travels_whole_and_a_lying_length_is_refused() {
    let log = Packet::Log {
        name: "agent-3.log".into(),
        text: b"step 1\nstep 2\n".to_vec(),
    };
    let bytes = encode(9, &log);
    let Packet::Log { name, text } = decode(&bytes).unwrap().frame else {
        panic!("kind changed")
    };
    assert_eq!(
        (name.as_str(), text.as_slice()),
        ("agent-3.log", b"step 1\nstep 2\n".as_slice())
    );
    let mut bad = bytes.clone();
    let at = HEADER_BYTES + 4 + "agent-3.log".len();
    bad[at] += 1;
    assert!(matches!(
        decode(&bad),
        Err(WireError::Length { .. } | WireError::Short { .. })
    ));
}

#[test]
fn fixed_bodies_have_their_documented_sizes() {
    let sizes = [
        (Packet::Beacon(Beacon::default()), 216),
        (Packet::State(VehicleState::default()), 136),
        (Packet::Command(Command::default()), 60),
        (Packet::Control(RunControl::new(RunCommand::Start)), 20),
    ];
    for (frame, body) in sizes {
        assert_eq!(
            encode(0, &frame).len(),
            HEADER_BYTES + body,
            "{:?}",
            frame.kind()
        );
    }
}

#[test]
fn wrong_magic_version_kind_or_length_is_refused() {
    let good = encode(3, &Packet::Command(command()));
    let mut bad = good.clone();
    bad[0] = b'X';
    assert!(matches!(decode(&bad), Err(WireError::Magic { .. })));
    let mut bad = good.clone();
    bad[4] = 9;
    assert_eq!(decode(&bad).unwrap_err(), WireError::Version { got: 9 });
    let mut bad = good.clone();
    bad[6] = 99;
    assert_eq!(decode(&bad).unwrap_err(), WireError::Kind(99));
    // A command's body cut short, or one byte too long.
    assert!(matches!(
        decode(&good[..good.len() - 1]),
        Err(WireError::Length { .. })
    ));
    let mut long = good.clone();
    long.push(0);
    assert!(matches!(decode(&long), Err(WireError::Length { .. })));
    assert!(matches!(decode(&good[..10]), Err(WireError::Short { .. })));
    // The header's id must be the body's.
    let mut bad = good;
    bad[16] = 4;
    assert!(matches!(
        decode(&bad),
        Err(WireError::Field {
            field: "header.id",
            ..
        })
    ));
}

#[test]
fn a_scan_with_more_beams_than_it_holds_is_refused() {
    let mut scan = Box::<LidarScan>::default();
    scan.beams = 4;
    let mut bytes = encode(0, &Packet::Scan(scan));
    bytes[HEADER_BYTES + 20..HEADER_BYTES + 24]
        .copy_from_slice(&(MAX_BEAMS as u32 + 1).to_le_bytes());
    assert!(matches!(
        decode(&bytes),
        Err(WireError::Field {
            field: "scan.beams",
            ..
        })
    ));
}

#[test]
fn the_handshake_round_trips_and_refuses_strangers() {
    let req = JoinRequest {
        wire_version: VERSION,
        build_id: 0xdead_beef,
        host: "b".into(),
        allow_mixed_builds: true,
    };
    assert_eq!(JoinRequest::decode(&req.encode()).unwrap(), req);
    for reply in [
        JoinReply::Accepted {
            run: "swarmpass_12_".into(),
            scenario: "name = \"x\"\n".into(),
            clock: "lockstep".into(),
            build_id: 7,
        },
        JoinReply::Refused("host c is not in the scenario".into()),
    ] {
        assert_eq!(JoinReply::decode(&reply.encode()).unwrap(), reply);
    }
    assert!(matches!(
        JoinRequest::decode(b"SWPB\x01\x00"),
        Err(WireError::Magic { .. })
    ));
    let mut extra = req.encode();
    extra.push(1);
    assert!(JoinRequest::decode(&extra).is_err());
}

fn any_stamp() -> impl Strategy<Value = Stamp> {
    (any::<u64>(), any::<u64>()).prop_map(|(step, sent_ns)| Stamp { step, sent_ns })
}

fn any_v3() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(any::<f64>())
}

fn any_beacon() -> impl Strategy<Value = Beacon> {
    (
        (any_stamp(), any::<[u32; 6]>(), any::<u64>()),
        (any_v3(), any_v3(), any_v3(), any_v3()),
        (any::<[u64; 2]>(), any::<[f64; 6]>(), any::<[u32; 2]>()),
    )
        .prop_map(
            |((stamp, u, hash), (p, v, r, rv), (steps, f, tail))| Beacon {
                stamp,
                id: u[0],
                attribute: u[1],
                formation: u[2],
                goal_index: u[3],
                flags: BeaconFlags::from_bits_retain(u[4]),
                leader_id: MaybeId::from((u[5] != u32::MAX).then_some(u[5])),
                assignment_hash: hash,
                position: p,
                velocity: v,
                tracking_error: f[0],
                reference: r,
                reference_velocity: rv,
                reference_step: steps[0],
                relabel_step: steps[1],
                reference_heading: f[1],
                scale: f[2],
                gap_m: f[3],
                needed_m: f[4],
                offset_m: f[5],
                failure: tail[0],
                discarded: tail[1],
            },
        )
}

/// Bit patterns, so NaNs compare too.
fn bits(xs: &[f64]) -> Vec<u64> {
    xs.iter().map(|x| x.to_bits()).collect()
}

fn beacon_fields(b: &Beacon) -> (Stamp, [u32; 7], u64, Vec<u64>, [u64; 2], [u32; 2]) {
    let floats: Vec<f64> = [b.position, b.velocity, b.reference, b.reference_velocity]
        .concat()
        .into_iter()
        .chain([
            b.tracking_error,
            b.reference_heading,
            b.scale,
            b.gap_m,
            b.needed_m,
            b.offset_m,
        ])
        .collect();
    (
        b.stamp,
        [
            b.id,
            b.attribute,
            b.formation,
            b.goal_index,
            b.flags.bits(),
            b.leader_id.get().unwrap_or(u32::MAX),
            0,
        ],
        b.assignment_hash,
        bits(&floats),
        [b.reference_step, b.relabel_step],
        [b.failure, b.discarded],
    )
}

proptest! {
    #[test]
    fn beacons_round_trip_bit_for_bit(b in any_beacon(), seq in any::<u64>()) {
        let e = decode(&encode(seq, &Packet::Beacon(b))).unwrap();
        prop_assert_eq!(e.seq, seq);
        let Packet::Beacon(back) = e.frame else { panic!("kind changed") };
        prop_assert_eq!(beacon_fields(&back), beacon_fields(&b));
    }

    #[test]
    fn states_and_commands_round_trip(
        stamp in any_stamp(), id in any::<u32>(), flags in any::<u32>(),
        p in any_v3(), v in any_v3(), q in any::<[f64; 4]>(), t in any::<f64>(),
    ) {
        let s = VehicleState { stamp, id, flags: VehicleFlags::from_bits_retain(flags), t,
            position: p, velocity: v, attitude: q, body_rates: p };
        let Packet::State(back) = decode(&encode(1, &Packet::State(s))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!((back.stamp, back.id, back.flags.bits()), (stamp, id, flags));
        prop_assert_eq!(bits(&[[back.t].as_slice(), &back.position, &back.velocity, &back.attitude, &back.body_rates].concat()),
            bits(&[[t].as_slice(), &p, &v, &q, &p].concat()));
        let c = Command { stamp, answers: stamp, id, _pad: 0, velocity: v };
        let Packet::Command(back) = decode(&encode(2, &Packet::Command(c))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!((back.stamp, back.answers, back.id, bits(&back.velocity)), (stamp, stamp, id, bits(&v)));
    }

    #[test]
    fn scans_and_missions_round_trip(
        beams in 0usize..=MAX_BEAMS, seed in any::<u32>(), goals in prop::collection::vec(any_v3(), 0..=MAX_GOALS),
    ) {
        let mut scan = Box::<LidarScan>::default();
        scan.id = seed;
        scan.beams = beams as u32;
        scan.max_range = 12.5;
        for (s, scanner) in scan.ranges.iter_mut().enumerate() {
            for (k, r) in scanner[..beams].iter_mut().enumerate() {
                *r = (seed as f32) * 0.001 + (s * 7 + k) as f32;
            }
        }
        let Packet::Scan(back) = decode(&encode(3, &Packet::Scan(scan.clone()))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!((back.id, back.beams, back.max_range), (scan.id, scan.beams, scan.max_range));
        for s in 0..SCANNERS {
            prop_assert_eq!(back.scanner(s), scan.scanner(s));
        }
        let m = Mission::new(&goals);
        let Packet::Mission(back) = decode(&encode(4, &Packet::Mission(Box::new(m)))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!(back.goal_count, m.goal_count);
        prop_assert_eq!(bits(&back.goals.concat()), bits(&m.goals.concat()));
    }

    #[test]
    fn any_bytes_decode_or_are_refused_without_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = decode(&bytes);
        let _ = JoinRequest::decode(&bytes);
        let _ = JoinReply::decode(&bytes);
    }

    #[test]
    fn a_valid_header_over_any_body_never_panics(kind in 0u16..10, body in prop::collection::vec(any::<u8>(), 0..300)) {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.extend_from_slice(&kind.to_le_bytes());
        bytes.extend_from_slice(&0u64.to_le_bytes());
        bytes.extend_from_slice(&WORLD_ID.to_le_bytes());
        bytes.extend_from_slice(&(body.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&body);
        let _ = decode(&bytes);
    }
}
