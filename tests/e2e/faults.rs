//! Process faults the foundation must survive: a killed
//! orchestrator takes its swarm with it, and the next run starts cleanly.

use shared::outcome::Outcome;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::harness::{alive, bin_dir, orchestrator_command, processes_mentioning, run_dir, up};
use crate::machine::Share;

#[test]
fn killing_the_orchestrator_takes_the_swarm_with_it() {
    let dir = run_dir("orchestrator-killed");
    let d = dir.display().to_string();
    let bins = bin_dir().display().to_string();
    let args = [
        "up",
        "scenarios/los-follow.toml",
        "--clock",
        "realtime",
        "--bin-dir",
        &bins,
        "--out",
        &d,
    ];
    let share = Share::of(&args);
    let mut orch = orchestrator_command(&args, &share)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the swarm is flying: every process has its log.
    let needle = dir.to_str().unwrap().to_string();
    let until = Instant::now() + Duration::from_secs(20);
    while processes_mentioning(&needle).len() < 6 {
        assert!(Instant::now() < until, "the swarm never came up");
        std::thread::sleep(Duration::from_millis(50));
    }
    let children = processes_mentioning(&needle);
    let prefix = shared::run::prefix(orch.id());
    orch.kill().unwrap();
    orch.wait().unwrap();
    let killed = Instant::now();
    while children.iter().any(|&p| alive(p)) {
        assert!(
            killed.elapsed() < Duration::from_secs(1),
            "a child outlived the orchestrator by 1 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // The next run cleans up after the dead one and completes.
    let next = up("scenarios/los-follow.toml", "after-kill", &[]);
    assert_eq!(next.outcome(), Outcome::Completed, "{}", next.stderr());
    for d in ["/tmp/iceoryx2/nodes", "/tmp/iceoryx2/services", "/dev/shm"] {
        let left: Vec<String> = std::fs::read_dir(d)
            .map(|r| {
                r.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        assert!(
            !left.iter().any(|n| n.starts_with(&prefix)),
            "stale resources of the killed run in {d}"
        );
    }
}
