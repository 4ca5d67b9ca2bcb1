//! A short seeded soak: ten random runs of both methods, bundled and
//! generated swarms, on both clocks, under random faults (a killed world
//! and a killed orchestrator among them, for this seed), each ending as
//! allowed (never a bare timeout) with nothing left behind.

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
    assert!(!stdout.contains("NOT ALLOWED"), "{stdout}");
    assert!(
        stdout.contains("outcomes whose reason is a bare timeout: 0"),
        "{stdout}"
    );
}
