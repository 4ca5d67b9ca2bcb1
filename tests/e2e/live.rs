//! `up --live` serves the flight to a Foxglove viewer
//! while it flies, the vehicles where trace.csv has them; without a viewer
//! a lock-step run flies the same trace as without `--live`; a run with no
//! recording replays from its trace.

use crate::flight_record::replay_seeks;
use crate::foxglove_view::{Decoded, Received, Viewer, matches_trace, printed_address};
use crate::harness::{finish, spawn_up, up};

const SCENARIO: &str = "scenarios/los-follow.toml";
/// los-follow: dt = 0.05 s, 5 vehicles.
const DT_NS: u64 = 50_000_000;
const VEHICLES: usize = 5;

#[test]
fn a_viewer_sees_the_swarm_fly_live() {
    // Four times real time: long enough to connect, short for the suite.
    let args = ["--live", "127.0.0.1:0", "--speed", "4"];
    let mut flying = spawn_up(SCENARIO, "live-viewer", &args);
    let url = printed_address(&mut flying.child, "live: ");
    let mut viewer = Viewer::connect(&url);
    viewer.subscribe(&["/scene/vehicles", "/events"]);
    let mut scenes = Vec::new();
    let mut logs = Vec::new();
    loop {
        match viewer.next() {
            Received::Data { topic, t, data } => match viewer.decode(&topic, &data) {
                Decoded::Scene(u) => scenes.push((t / DT_NS, u)),
                Decoded::Log(l) => logs.push(l),
                other => panic!("{topic}: {other:?}"),
            },
            Received::Closed => break,
            Received::Playback { .. } => panic!("a live flight has no playback control"),
        }
    }
    let run = finish(flying);
    assert!(run.outcome().is_completed(), "{}", run.stderr());
    let last = run.rows.iter().map(|r| r.step).max().unwrap();
    let steps: Vec<u64> = scenes.iter().map(|(k, _)| *k).collect();
    assert!(
        steps.windows(2).all(|w| w[0] < w[1]),
        "steps in order, none twice"
    );
    let seen: Vec<&(u64, _)> = scenes.iter().filter(|(k, _)| *k <= last).collect();
    assert!(
        seen.len() as u64 > last / 2,
        "{} of {last} steps seen live",
        seen.len()
    );
    for (k, u) in seen {
        assert_eq!(matches_trace(u, *k, &run.rows), VEHICLES, "step {k}");
    }
    let events = run.summary["events"].as_array().unwrap().len();
    assert!(
        !logs.is_empty() || events == 0,
        "no /events line of {events} events"
    );
}

#[test]
fn live_without_a_viewer_flies_the_same_trace_and_a_trace_replays() {
    let plain = up(SCENARIO, "live-plain", &[]);
    let live = up(
        SCENARIO,
        "live-alone",
        &["--live", "127.0.0.1:0", "--speed", "1000"],
    );
    assert!(live.outcome().is_completed(), "{}", live.stderr());
    let trace = |run: &crate::harness::Run| std::fs::read(run.dir.join("trace.csv")).unwrap();
    assert!(
        trace(&plain) == trace(&live),
        "trace.csv differs with --live"
    );
    // No flight.mcap: replay records the trace afresh.
    assert!(!plain.dir.join("flight.mcap").exists());
    replay_seeks(&plain.dir, &plain.rows);
}
