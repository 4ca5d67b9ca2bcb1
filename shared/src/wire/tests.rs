use proptest::prelude::*;

use super::*;
use crate::msg::{BeaconFlags, MaybeId, RunCommand, SCANNERS, Stamp, VehicleFlags, WORLD_ID};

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
        lease_steps: 4,
        velocity: [1.0, -0.5, 0.0],
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn encoded(seq: u64, frame: &Packet) -> Vec<u8> {
    encode(seq, frame).unwrap()
}

#[test]
fn a_command_has_these_bytes_on_the_wire() {
    // Written out by hand from the format in the module's doc: a change of
    // these bytes is a new wire version.
    let golden = concat!(
        "53575042", // magic
        "0500",     // version, fixed width
        "03",       // kind: Command is variant 3
        "2a",       // seq 42
        "03",       // id
        "07",
        "888e98a8c0e0808101", // stamp: step 7, sent_ns 0x0102030405060708
        "07",
        "09", // answers
        "03", // id
        "04", // lease_steps
        "000000000000f03f",
        "000000000000e0bf",
        "0000000000000000", // velocity
    );
    let bytes = encoded(42, &Packet::Command(command()));
    assert_eq!(hex(&bytes), golden);
    let back = decode(&bytes).unwrap();
    assert_eq!(back.seq, 42);
    let Packet::Command(c) = back.frame else {
        panic!("not a command: {back:?}")
    };
    assert_eq!(
        (c.id, c.stamp, c.answers, c.lease_steps, c.velocity),
        (3, command().stamp, command().answers, 4, command().velocity)
    );
}

#[test]
fn a_lost_agent_is_a_bare_header() {
    let bytes = encoded(1, &Packet::Lost(5));
    // Magic, version, kind (Lost is variant 7), seq, id; no body.
    assert_eq!(hex(&bytes), concat!("53575042", "0500", "07", "01", "05"));
    assert!(matches!(decode(&bytes).unwrap().frame, Packet::Lost(5)));
}

const STAMP: Stamp = Stamp {
    step: 300,
    sent_ns: 1 << 40,
};

/// A beacon with each field set apart from its default.
fn beacon() -> Beacon {
    Beacon {
        stamp: STAMP,
        id: 4,
        attribute: 2,
        formation: 1,
        goal_index: 3,
        flags: BeaconFlags::DONE | BeaconFlags::RELABEL,
        leader_id: MaybeId::from(Some(0)),
        assignment_hash: 0xfeed_f00d,
        position: [1.5, -2.0, 3.25],
        velocity: [0.5, 0.0, -0.125],
        tracking_error: 0.75,
        reference: [9.0, 8.0, 7.0],
        reference_velocity: [0.1, 0.2, 0.3],
        reference_step: 299,
        relabel_step: 250,
        reference_heading: -1.0,
        scale: 0.8,
        gap_m: f64::INFINITY,
        needed_m: 1.67,
        offset_m: -0.2,
        failure: 5,
        discarded: 2,
    }
}

/// One message of every kind, each field set apart from its default.
fn one_of_each() -> Vec<Packet> {
    let stamp = STAMP;
    let state = VehicleState {
        stamp,
        id: 4,
        flags: VehicleFlags::CRASHED,
        t: 15.0,
        position: [1.0, 2.0, 3.0],
        velocity: [-1.0, 0.0, 1.0],
        attitude: [1.0, 0.0, 0.0, 0.0],
        body_rates: [0.01, 0.02, 0.03],
    };
    let mut scan = Box::<LidarScan>::default();
    scan.stamp = stamp;
    scan.id = 4;
    scan.beams = 3;
    scan.max_range = 12.0;
    scan.ranges[0][..3].copy_from_slice(&[1.0, 2.0, 12.0]);
    scan.ranges[1][..3].copy_from_slice(&[12.0, 0.5, 0.25]);
    let mut mission = Box::new(Mission::new(&[[5.0, 0.0, 2.0], [10.0, 1.0, 2.0]]));
    mission.stamp = stamp;
    let mut control = RunControl::new(RunCommand::Stop);
    control.stamp = stamp;
    vec![
        Packet::Beacon(beacon()),
        Packet::State(state),
        Packet::Scan(scan),
        Packet::Command(command()),
        Packet::Mission(mission),
        Packet::Control(control),
        Packet::Ready(Ready {
            stamp,
            id: 4,
            _pad: 0,
        }),
        Packet::Lost(4),
        Packet::Log {
            name: "agent-4.log".into(),
            text: b"step 1\n".to_vec(),
        },
    ]
}

#[test]
fn every_kind_keeps_its_encoding() {
    // Length and FNV-1a digest of each kind's encoding of one fixed message:
    // reordering a field in `msg` changes them. Regenerate them only with a
    // new VERSION.
    let pinned: [(Kind, usize, u64); 9] = [
        (Kind::Beacon, 179, 0x2f7c_5a78_974e_fa4a),
        (Kind::State, 131, 0xccda_8814_4552_273f),
        (Kind::Scan, 8215, 0x294d_e2fe_a55f_367f),
        (Kind::Command, 47, 0x0559_3f27_8c43_b73f),
        (Kind::Mission, 790, 0xbc93_36be_19c1_8aff),
        (Kind::Control, 22, 0xfddf_eb5e_7fbb_661b),
        (Kind::Ready, 18, 0x4955_4cc1_f02c_bdf5),
        (Kind::Lost, 9, 0x7266_df22_6581_5382),
        (Kind::Log, 33, 0xd245_d308_702f_478f),
    ];
    let got: Vec<(Kind, usize, u64)> = one_of_each()
        .iter()
        .map(|f| {
            let bytes = encoded(11, f);
            (f.kind(), bytes.len(), crate::digest::bytes(&bytes))
        })
        .collect();
    assert_eq!(got, pinned, "the wire's bytes changed: bump VERSION");
}

#[test]
fn every_kind_round_trips() {
    for frame in one_of_each() {
        let bytes = encoded(5, &frame);
        let back = decode(&bytes).unwrap();
        assert_eq!(back.seq, 5);
        assert_eq!(back.frame.kind(), frame.kind());
        assert_eq!(encoded(5, &back.frame), bytes, "{:?}", frame.kind());
    }
}

#[test]
fn a_log_travels_whole_and_a_lying_length_is_refused() {
    let log = Packet::Log {
        name: "agent-3.log".into(),
        text: b"step 1\nstep 2\n".to_vec(),
    };
    let bytes = encoded(9, &log);
    let Packet::Log { name, text } = decode(&bytes).unwrap().frame else {
        panic!("kind changed")
    };
    assert_eq!(
        (name.as_str(), text.as_slice()),
        ("agent-3.log", b"step 1\nstep 2\n".as_slice())
    );
    // The text's length (one byte, after the header and the name) made
    // longer, then shorter, than the text.
    let at = bytes.len() - b"step 1\nstep 2\n".len() - 1;
    let mut long = bytes.clone();
    long[at] += 1;
    assert_eq!(
        decode(&long).unwrap_err(),
        WireError::Truncated { what: "log" }
    );
    let mut short = bytes;
    short[at] -= 1;
    assert_eq!(
        decode(&short).unwrap_err(),
        WireError::Trailing {
            what: "log",
            extra: 1
        }
    );
}

#[test]
fn wrong_magic_version_kind_or_length_is_refused() {
    let good = encoded(3, &Packet::Command(command()));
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
    assert_eq!(
        decode(&good[..good.len() - 1]).unwrap_err(),
        WireError::Truncated { what: "command" }
    );
    let mut long = good.clone();
    long.push(0);
    assert_eq!(
        decode(&long).unwrap_err(),
        WireError::Trailing {
            what: "command",
            extra: 1
        }
    );
    assert_eq!(
        decode(&good[..3]).unwrap_err(),
        WireError::Truncated {
            what: "frame header"
        }
    );
    // The header's id must be the body's.
    let mut bad = good;
    bad[8] = 4;
    assert!(matches!(
        decode(&bad),
        Err(WireError::Field {
            field: "header.id",
            ..
        })
    ));
}

#[test]
fn counts_beyond_what_a_message_holds_are_refused() {
    let mut scan = Box::<LidarScan>::default();
    scan.beams = MAX_BEAMS as u32 + 1;
    assert!(matches!(
        decode(&encoded(0, &Packet::Scan(scan))),
        Err(WireError::Field {
            field: "scan.beams",
            ..
        })
    ));
    let mut mission = Box::new(Mission::new(&[]));
    mission.goal_count = MAX_GOALS as u32 + 1;
    assert!(matches!(
        decode(&encoded(0, &Packet::Mission(mission))),
        Err(WireError::Field {
            field: "mission.goal_count",
            ..
        })
    ));
}

fn welcome() -> JoinReply {
    JoinReply::Accepted(Welcome {
        build_id: 7,
        run: "swarmpass_12_".into(),
        clock: ClockMode::Realtime,
        scenario: "name = \"x\"\n".into(),
    })
}

#[test]
fn the_handshake_round_trips_and_refuses_strangers() {
    let req = JoinRequest {
        wire_version: VERSION,
        build_id: 0xdead_beef,
        host: "b".into(),
        allow_mixed_builds: true,
    };
    assert_eq!(JoinRequest::decode(&req.encode().unwrap()).unwrap(), req);
    for reply in [
        welcome(),
        JoinReply::Refused("host c is not in the scenario".into()),
    ] {
        assert_eq!(JoinReply::decode(&reply.encode().unwrap()).unwrap(), reply);
    }
    assert!(matches!(
        JoinRequest::decode(b"SWPB\x01\x00"),
        Err(WireError::Magic { .. })
    ));
    let mut extra = req.encode().unwrap();
    extra.push(1);
    assert!(matches!(
        JoinRequest::decode(&extra),
        Err(WireError::Trailing { .. })
    ));
    let mut extra = welcome().encode().unwrap();
    extra.push(1);
    assert!(matches!(
        JoinReply::decode(&extra),
        Err(WireError::Trailing { .. })
    ));
}

#[test]
fn the_handshake_opens_as_in_every_version() {
    // What every version reads: a request's magic and version, a reply's
    // magic and verdict, a refusal's reason.
    let req = JoinRequest {
        wire_version: VERSION,
        build_id: 1,
        host: "b".into(),
        allow_mixed_builds: false,
    };
    // Magic, version; then build 1, host "b", mixed builds refused.
    assert_eq!(
        hex(&req.encode().unwrap()),
        concat!("5357504a", "0500", "01", "0162", "00")
    );
    let refusal = JoinReply::Refused("no".into()).encode().unwrap();
    assert_eq!(refusal, b"SWPJ\0\0\0\0\x02\0\0\0no");
    assert_eq!(hex(&welcome().encode().unwrap()[..8]), "5357504a05000000");
    // A request of wire version 2, laid out as that version did: refused
    // for its version, whatever follows.
    let mut v2 = b"SWPJ\x02\x00".to_vec();
    v2.extend_from_slice(&7u64.to_le_bytes());
    v2.extend_from_slice(&1u32.to_le_bytes());
    v2.extend_from_slice(&1u32.to_le_bytes());
    v2.push(b'b');
    assert_eq!(
        JoinRequest::decode(&v2).unwrap_err(),
        WireError::Version { got: 2 }
    );
    // An acceptance of another version is not read as this one's.
    let mut v2_welcome = b"SWPJ\x01\0\0\0".to_vec();
    v2_welcome.extend_from_slice(&7u64.to_le_bytes());
    assert!(matches!(
        JoinReply::decode(&v2_welcome),
        Err(WireError::Field {
            field: "reply.verdict",
            ..
        })
    ));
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
        let e = decode(&encoded(seq, &Packet::Beacon(b))).unwrap();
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
        let Packet::State(back) = decode(&encoded(1, &Packet::State(s))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!((back.stamp, back.id, back.flags.bits()), (stamp, id, flags));
        prop_assert_eq!(bits(&[[back.t].as_slice(), &back.position, &back.velocity, &back.attitude, &back.body_rates].concat()),
            bits(&[[t].as_slice(), &p, &v, &q, &p].concat()));
        let c = Command { stamp, answers: stamp, id, lease_steps: id, velocity: v };
        let Packet::Command(back) = decode(&encoded(2, &Packet::Command(c))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!((back.stamp, back.answers, back.id, back.lease_steps, bits(&back.velocity)), (stamp, stamp, id, id, bits(&v)));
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
        let Packet::Scan(back) = decode(&encoded(3, &Packet::Scan(scan.clone()))).unwrap().frame else {
            panic!("kind changed")
        };
        prop_assert_eq!((back.id, back.beams, back.max_range), (scan.id, scan.beams, scan.max_range));
        for s in 0..SCANNERS {
            prop_assert_eq!(back.scanner(s), scan.scanner(s));
        }
        let m = Mission::new(&goals);
        let Packet::Mission(back) = decode(&encoded(4, &Packet::Mission(Box::new(m)))).unwrap().frame else {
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
    fn a_valid_header_over_any_body_never_panics(
        kind in 0usize..9, seq in any::<u64>(), body in prop::collection::vec(any::<u8>(), 0..300),
    ) {
        let kinds = [Kind::Beacon, Kind::State, Kind::Scan, Kind::Command, Kind::Mission,
            Kind::Control, Kind::Ready, Kind::Lost, Kind::Log];
        let header = Header { magic: MAGIC, version: VERSION, kind: kinds[kind], seq, id: WORLD_ID };
        let mut bytes = postcard::to_allocvec(&header).unwrap();
        bytes.extend_from_slice(&body);
        let _ = decode(&bytes);
    }
}
