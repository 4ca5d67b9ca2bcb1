//! Nothing lost, nothing left: a `kill -9` of the orchestrator
//! leaves a trace of every step up to it, `orchestrator summary` rebuilds
//! summary.json from it, `orchestrator clean` removes what the run left in
//! /dev/shm and /tmp/iceoryx2; a finished run leaves nothing there; a run
//! directory that cannot be written is refused before any process starts.

use std::time::{Duration, Instant};

use crate::harness::{orchestrator, processes_mentioning, spawn_up, up};
use orchestrator::trace;

/// Files under /dev/shm and /tmp/iceoryx2 (node directories' too) that
/// belong to the run with `prefix`.
fn leftovers(prefix: &str) -> Vec<String> {
    orchestrator::cleanup::files_of(prefix)
}

#[test]
fn after_a_kill_9_the_trace_holds_every_step_summary_rebuilds_clean_removes() {
    let crate::harness::Flying {
        child: mut orch,
        dir,
        share: _share,
    } = spawn_up(
        "scenarios/los-follow.toml",
        "kill-9-trace",
        &["--clock", "realtime"],
    );
    let prefix = shared::run::prefix(orch.id());
    let trace_path = dir.join("trace.csv");
    let lines = || {
        std::fs::read_to_string(&trace_path)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let until = Instant::now() + Duration::from_secs(60);
    while lines() < 1 + 5 * 40 {
        assert!(Instant::now() < until, "the flight never reached step 40");
        std::thread::sleep(Duration::from_millis(20));
    }
    let seen = lines();
    orch.kill().unwrap();
    orch.wait().unwrap();
    // Every step up to the kill, each with every vehicle, none torn.
    let rows = trace::read(&trace_path).expect("a whole trace");
    assert!(
        rows.len() + 1 >= seen,
        "rows written before the kill were lost"
    );
    let last = rows.last().unwrap().step;
    for k in 0..=last {
        let at = rows.iter().filter(|r| r.step == k).count();
        assert_eq!(at, 5, "step {k} of {last} has {at} rows");
    }
    let out = orchestrator(&["summary", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let outcome = s["outcome"].as_str().unwrap();
    assert!(outcome.starts_with("interrupted"), "{outcome}");
    assert_eq!(s["steps"].as_u64(), Some(last + 1));
    // The children die with the orchestrator; their files stay until clean.
    let until = Instant::now() + Duration::from_secs(5);
    while !processes_mentioning(dir.to_str().unwrap()).is_empty() {
        assert!(Instant::now() < until, "a child outlived the orchestrator");
        std::thread::sleep(Duration::from_millis(20));
    }
    let clean = orchestrator(&["clean"]);
    assert!(clean.status.success());
    assert_eq!(leftovers(&prefix), Vec::<String>::new(), "left after clean");
}

#[test]
fn a_finished_run_leaves_nothing_and_an_unwritable_run_dir_starts_nothing() {
    let run = up("scenarios/los-follow.toml", "leaves-nothing", &[]);
    let prefix = run.summary["prefix"].as_str().unwrap().to_string();
    assert!(prefix.starts_with("swarmpass_"), "{prefix}");
    assert_eq!(
        leftovers(&prefix),
        Vec::<String>::new(),
        "left by a finished run"
    );
    // /proc takes no directories, not even root's.
    let bins = crate::harness::bin_dir().to_str().unwrap();
    let out = orchestrator(&[
        "up",
        "scenarios/los-follow.toml",
        "--out",
        "/proc/swarmpass-no-run",
        "--bin-dir",
        bins,
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("/proc/swarmpass-no-run"), "{stderr}");
    assert!(
        !stderr.contains("exited"),
        "no process was started: {stderr}"
    );
}
