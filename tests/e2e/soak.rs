//! A short seeded soak, its shards flown side by side: ten random runs of
//! both methods, bundled and generated swarms, on both clocks, on one host
//! and across two (one over a bad radio), under random faults (a killed
//! world, a killed orchestrator and a lost host among them, for this
//! seed), each ending as allowed (never a bare timeout) with nothing left
//! behind. Without root the two-host runs are not flown, and the table
//! says so.

use crate::harness::{bin_dir, orchestrator_command, run_dir};
use crate::machine::Share;

/// Shards flown side by side: the runs mostly wait on the wall clock.
const SHARDS: usize = 3;

#[test]
fn a_ten_run_soak_ends_every_run_as_allowed_and_leaves_nothing() {
    let stdout = fly_shards();
    let flown = stdout.lines().filter(|l| l.starts_with("run ")).count();
    assert_eq!(flown, 10, "{stdout}");
    for fault in [
        "kill-world",
        "kill-orchestrator",
        "| kill |",
        "| lockstep |",
        "| realtime |",
        "grid-",
        "gen-",
    ] {
        assert!(stdout.contains(fault), "seed 7 draws {fault}: {stdout}");
    }
    let root = is_root();
    for fault in ["| two hosts |", "host-lost", " radio "] {
        assert!(stdout.contains(fault), "seed 7 draws {fault}: {stdout}");
    }
    if !root {
        let not_flown: usize = stdout
            .lines()
            .filter_map(|l| l.strip_prefix("runs not flown: "))
            .map(|n| {
                n.split_whitespace()
                    .next()
                    .unwrap()
                    .parse::<usize>()
                    .unwrap()
            })
            .sum();
        assert_eq!(not_flown, 3, "{stdout}");
    }
    assert!(!stdout.contains("NOT ALLOWED"), "{stdout}");
    assert_eq!(
        stdout
            .matches("outcomes whose reason is a bare timeout: 0")
            .count(),
        SHARDS,
        "{stdout}"
    );
}

/// Flies the soak's shards side by side; their stdout, shard after shard.
fn fly_shards() -> String {
    let dir = run_dir("soak");
    let (out, bins) = (dir.display().to_string(), bin_dir().display().to_string());
    // One share for all: they fly some runs on the wall clock.
    let share = Share::wall_clock();
    let flying: Vec<_> = (0..SHARDS)
        .map(|k| {
            let shard = format!("{k}/{SHARDS}");
            let mut args = vec!["soak", "--runs", "10", "--seed", "7", "--max-steps", "150"];
            args.extend(["--shard", &shard, "--out", &out, "--bin-dir", &bins]);
            orchestrator_command(&args, &share)
                .stdout(std::process::Stdio::piped())
                .spawn()
                .expect("starting a soak shard")
        })
        .collect();
    let mut stdout = String::new();
    for child in flying {
        let out = child.wait_with_output().expect("a soak shard");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{text}");
        stdout.push_str(&text);
    }
    stdout
}

/// Whether this test runs as root (two hosts need network namespaces).
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Uid:"))
                .map(|ids| ids.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}
