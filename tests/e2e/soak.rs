//! A short seeded soak: ten random runs of both methods, bundled and
//! generated swarms, on both clocks, on one host and across two (one over
//! a bad radio), under random faults (a killed world, a killed
//! orchestrator and a lost host among them, for this seed), each ending as
//! allowed (never a bare timeout) with nothing left behind. Without root
//! the two-host runs are not flown, and the table says so.

use crate::harness::{bin_dir, orchestrator, run_dir};

#[test]
fn a_ten_run_soak_ends_every_run_as_allowed_and_leaves_nothing() {
    let dir = run_dir("soak");
    let out = orchestrator(&[
        "soak",
        "--runs",
        "10",
        "--seed",
        "7",
        "--max-steps",
        "150",
        "--out",
        dir.to_str().unwrap(),
        "--bin-dir",
        bin_dir().to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert_eq!(stdout.matches("\nrun ").count() + 1, 10, "{stdout}");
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
        assert!(stdout.contains("runs not flown: 3"), "{stdout}");
    }
    assert!(!stdout.contains("NOT ALLOWED"), "{stdout}");
    assert!(
        stdout.contains("outcomes whose reason is a bare timeout: 0"),
        "{stdout}"
    );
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
