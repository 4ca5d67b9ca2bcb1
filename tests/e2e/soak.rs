//! A short seeded soak (issue 18): ten random runs of both methods under
//! random faults (a killed world and a killed orchestrator among them, for
//! this seed), each ending as allowed with nothing left behind.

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
    for fault in ["kill-world", "kill-orchestrator", "| kill |"] {
        assert!(stdout.contains(fault), "seed 7 draws {fault}: {stdout}");
    }
    assert!(!stdout.contains("NOT ALLOWED"), "{stdout}");
}
