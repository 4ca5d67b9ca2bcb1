//! `up --plot --record` on `los-chokepoint`
//! leaves four readable figures and a `flight.mcap` (zstd chunks, under
//! 5 MB) that the mcap crate reads back with the expected channels and
//! message counts, every message decoding with the schema it names; and
//! `orchestrator replay` serves it with seek.

use shared::outcome::Outcome;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use foxglove::messages::{LaserScan, SceneUpdate};

use crate::foxglove_view::{Decoded, Received, Viewer, decode, matches_trace, printed_address};
use crate::harness::{bin_dir, root, up};
use orchestrator::figure;

const SCENARIO: &str = "scenarios/los-chokepoint.toml";
const VEHICLES: u32 = 5;
/// los-chokepoint: dt = 0.05 s, LiDAR on every vehicle, a scan every step.
const DT_NS: u64 = 50_000_000;
const SCAN_EVERY: u64 = 1;

fn check_figures(dir: &Path) {
    // 5 vehicles, so 4 follower panels: tracking_error.png is 1600 x 1000.
    for (name, size) in [
        ("top.png", (1600, 1000)),
        ("tracking_error.png", (1600, 1000)),
        ("leader_velocity.png", (1600, 1000)),
        ("separation.png", (1600, 900)),
    ] {
        let png = figure::decode(&dir.join(name)).unwrap();
        assert_eq!((png.width, png.height), size, "{name}");
        let top = png.commonest_share();
        assert!(png.colours() > 20, "{name}: only {} colours", png.colours());
        assert!(top < 0.95, "{name}: one colour covers {:.1}%", top * 100.0);
    }
}

/// A recording read back: the steps (log time / dt) of the messages on
/// each topic, the schema names, and the vehicles' scene of each step.
struct ReadBack {
    steps: BTreeMap<String, Vec<u64>>,
    schemas: BTreeMap<String, String>,
    vehicles: Vec<(u64, SceneUpdate)>,
    front_scans: Vec<LaserScan>,
}

/// Reads `path` with the mcap crate, decoding every message with the
/// schema its channel names (`foxglove_view::decode`).
fn read_mcap(path: &Path) -> ReadBack {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd", "every chunk is compressed");
        assert!(c.compressed_size < c.uncompressed_size);
    }
    let mut rec = ReadBack {
        steps: BTreeMap::new(),
        schemas: BTreeMap::new(),
        vehicles: Vec::new(),
        front_scans: Vec::new(),
    };
    let mut total = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.expect("a readable message");
        let topic = m.channel.topic.clone();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(m.log_time % DT_NS, 0, "{topic}: sim time");
        let step = m.log_time / DT_NS;
        match decode(schema, &m.data) {
            Decoded::Scene(u) if topic == "/scene/vehicles" => rec.vehicles.push((step, u)),
            Decoded::Scan(s) if topic == "/vehicle/0/lidar/front" => rec.front_scans.push(s),
            Decoded::Beacon(b) => {
                assert_eq!(b.step, step, "{topic}");
                assert_eq!(topic, format!("/agent/{}/beacon", b.id));
            }
            Decoded::Command(c) => assert_eq!(c.step, step, "{topic}"),
            Decoded::Transforms(tf) => {
                assert_eq!(tf.transforms.len(), VEHICLES as usize, "{topic}");
                assert!(tf.transforms.iter().all(|f| f.rotation.is_some()));
            }
            _ => {}
        }
        rec.schemas.insert(topic.clone(), schema.name.clone());
        rec.steps.entry(topic).or_default().push(step);
        total += 1;
    }
    let stats = summary.stats.expect("statistics");
    assert_eq!(stats.message_count as usize, total);
    rec
}

/// Exactly one message per step in `0..=last` (a run may record a step or
/// two beyond the last one stored).
fn once_per_step(topic: &str, steps: &[u64], last: u64, every: u64) {
    let set: BTreeSet<u64> = steps.iter().copied().collect();
    assert_eq!(set.len(), steps.len(), "{topic}: a step twice");
    let missing: Vec<u64> = (0..=last)
        .filter(|k| k % every == 0 && !set.contains(k))
        .collect();
    assert!(
        missing.is_empty(),
        "{topic}: no message at steps {missing:?}"
    );
    let extra: Vec<u64> = set
        .range(..=last)
        .filter(|k| *k % every != 0)
        .copied()
        .collect();
    assert!(
        extra.is_empty(),
        "{topic}: messages off the period at {extra:?}"
    );
}

#[test]
fn plot_and_record_los_chokepoint() {
    let run = up(SCENARIO, "flight-record", &["--plot", "--record"]);
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    check_figures(&run.dir);

    let last = run.summary["steps"].as_u64().unwrap();
    let path = run.dir.join("flight.mcap");
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < 5_000_000, "flight.mcap is {size} bytes");
    let rec = read_mcap(&path);
    let (steps, schemas) = (&rec.steps, &rec.schemas);
    let schema = |topic: &str| schemas.get(topic).map(String::as_str);
    // The scene shows each vehicle where trace.csv has it.
    let checked: usize = rec
        .vehicles
        .iter()
        .filter(|(k, _)| *k <= last)
        .map(|(k, u)| matches_trace(u, *k, &run.rows))
        .sum();
    assert_eq!(checked, run.rows.len());
    assert_eq!(schema("/scene/static"), Some("foxglove.SceneUpdate"));
    assert_eq!(steps["/scene/static"], vec![0]);
    assert_eq!(schema("/scene/vehicles"), Some("foxglove.SceneUpdate"));
    once_per_step("/scene/vehicles", &steps["/scene/vehicles"], last, 1);
    assert_eq!(schema("/tf"), Some("foxglove.FrameTransforms"));
    once_per_step("/tf", &steps["/tf"], last, 1);
    for i in 0..VEHICLES {
        for topic in [format!("/agent/{i}/beacon"), format!("/agent/{i}/command")] {
            once_per_step(&topic, &steps[&topic], last, 1);
        }
        assert_eq!(
            schema(&format!("/agent/{i}/beacon")),
            Some("swarmpass.Beacon")
        );
        assert_eq!(
            schema(&format!("/agent/{i}/command")),
            Some("swarmpass.Command")
        );
        for scanner in ["front", "rear"] {
            let topic = format!("/vehicle/{i}/lidar/{scanner}");
            assert_eq!(schema(&topic), Some("foxglove.LaserScan"));
            once_per_step(&topic, &steps[&topic], last, SCAN_EVERY);
        }
    }
    // One log line per event in summary.json, plus the outcome.
    assert_eq!(schema("/events"), Some("foxglove.Log"));
    let events = run.summary["events"].as_array().unwrap().len();
    assert_eq!(steps["/events"].len(), events + 1);
    let topics: Vec<&String> = steps.keys().collect();
    assert_eq!(topics.len(), 4 + 4 * VEHICLES as usize, "{topics:?}");
}

#[test]
fn a_scan_message_is_a_laser_scan_with_returns_from_the_boxes_and_replay_seeks() {
    // Reuses nothing: a short look at one recording's content.
    let run = up(SCENARIO, "flight-record-scan", &["--record"]);
    assert!(!run.dir.join("top.png").exists(), "no --plot, no figures");
    let rec = read_mcap(&run.dir.join("flight.mcap"));
    let mut hits = 0;
    let mut beams = None;
    for scan in &rec.front_scans {
        assert_eq!(scan.frame_id, "vehicle_0");
        beams.get_or_insert(scan.ranges.len());
        assert_eq!(Some(scan.ranges.len()), beams);
        assert!(
            (scan.start_angle + 120f64.to_radians()).abs() < 1e-9,
            "240° field of view"
        );
        hits += scan.ranges.iter().filter(|&&r| r > 0.0).count();
    }
    assert_eq!(beams, Some(684));
    assert!(
        hits > 1000,
        "the leader's front scanner sees the boxes: {hits} returns"
    );
    replay_seeks(&run.dir, &run.rows);
}

/// `orchestrator replay` serves the recording; a seek to mid-flight plays
/// on from there, the vehicles where trace.csv has them.
pub(crate) fn replay_seeks(dir: &Path, rows: &[orchestrator::trace::TraceRow]) {
    let mut child = std::process::Command::new(bin_dir().join("orchestrator"))
        .current_dir(root())
        .args(["replay", dir.to_str().unwrap(), "--addr", "127.0.0.1:0"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starting replay");
    let url = printed_address(&mut child, "replay: ");
    let mut viewer = Viewer::connect(&url);
    viewer.subscribe(&["/scene/vehicles"]);
    let last = rows.iter().map(|r| r.step).max().unwrap();
    let seek_step = last / 2;
    let seek = seek_step * DT_NS;
    viewer.play_from(seek, 4.0);
    let (mut seeked, mut after) = (false, 0);
    while after < 5 {
        match viewer.next() {
            Received::Playback {
                status,
                t,
                did_seek: true,
            } => {
                assert_eq!(t, seek, "the seek lands where asked");
                assert_eq!(status, 0, "playing after the seek");
                seeked = true;
            }
            Received::Data { topic, t, data } if seeked && t >= seek => {
                let Decoded::Scene(u) = viewer.decode(&topic, &data) else {
                    panic!("{topic}: not a scene update");
                };
                assert!(t / DT_NS <= last, "beyond the trace");
                assert_eq!(matches_trace(&u, t / DT_NS, rows), VEHICLES as usize);
                after += 1;
            }
            Received::Closed => panic!("replay closed the connection"),
            _ => {}
        }
    }
    child.kill().unwrap();
    child.wait().unwrap();
}
