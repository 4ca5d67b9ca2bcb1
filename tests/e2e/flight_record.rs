//! Issue 8 acceptance: `up --plot --record` on `los-chokepoint` leaves four
//! readable figures and a `flight.mcap` that the mcap crate reads back with
//! the expected channels and message counts.

use shared::outcome::Outcome;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::harness::up;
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

/// Steps (log time / dt) of the messages on each topic, and the schema names.
fn read_mcap(path: &Path) -> (BTreeMap<String, Vec<u64>>, BTreeMap<String, String>) {
    let bytes = std::fs::read(path).unwrap();
    let mut steps: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.expect("a readable message");
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let _: serde_json::Value = serde_json::from_slice(&schema.data).expect("schema is JSON");
        let msg: serde_json::Value = serde_json::from_slice(&m.data).expect("message is JSON");
        assert!(msg.is_object(), "{}", m.channel.topic);
        assert_eq!(m.log_time % DT_NS, 0, "{}: sim time", m.channel.topic);
        schemas.insert(m.channel.topic.clone(), schema.name.clone());
        steps
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.log_time / DT_NS);
    }
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let stats = summary.stats.expect("statistics");
    let total: usize = steps.values().map(Vec::len).sum();
    assert_eq!(stats.message_count as usize, total);
    (steps, schemas)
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
    let (steps, schemas) = read_mcap(&run.dir.join("flight.mcap"));
    let schema = |topic: &str| schemas.get(topic).map(String::as_str);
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
fn a_scan_message_is_a_laser_scan_with_returns_from_the_boxes() {
    // Reuses nothing: a short look at one recording's content.
    let run = up(SCENARIO, "flight-record-scan", &["--record"]);
    assert!(!run.dir.join("top.png").exists(), "no --plot, no figures");
    let bytes = std::fs::read(run.dir.join("flight.mcap")).unwrap();
    let mut hits = 0;
    let mut beams = None;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/vehicle/0/lidar/front" {
            continue;
        }
        let scan: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(scan["frame_id"], "vehicle_0");
        let ranges = scan["ranges"].as_array().unwrap();
        beams.get_or_insert(ranges.len());
        assert_eq!(Some(ranges.len()), beams);
        let start = scan["start_angle"].as_f64().unwrap();
        assert!(
            (start + 120f64.to_radians()).abs() < 1e-9,
            "240° field of view"
        );
        hits += ranges.iter().filter(|r| r.as_f64().unwrap() > 0.0).count();
    }
    assert_eq!(beams, Some(684));
    assert!(
        hits > 1000,
        "the leader's front scanner sees the boxes: {hits} returns"
    );
}
