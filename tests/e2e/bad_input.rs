//! Bad input is refused before any process starts, with an error that names
//! the file, the field and the line.

use crate::harness::{bin_dir, fixture_path, orchestrator, processes_mentioning, run_dir};

/// Tries to fly the fixture `tests/fixtures/<fixture>.toml` (los-follow
/// with one defect); it must be refused, naming the file, before anything
/// starts. Returns the error.
fn refused(fixture: &str) -> String {
    let file = fixture_path(fixture);
    let out_dir = run_dir(fixture).join("run");
    let out = orchestrator(&[
        "up",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--bin-dir",
        bin_dir().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{fixture}: expected a refusal");
    assert!(
        !out_dir.exists(),
        "{fixture}: a run directory was made for a refused scenario"
    );
    assert!(processes_mentioning(file.to_str().unwrap()).is_empty());
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        err.contains(&format!("{fixture}.toml")),
        "{fixture}: the error does not name the file: {err}"
    );
    err
}

#[test]
fn unknown_field() {
    let e = refused("unknown-field");
    assert!(e.contains("max_stepz") && e.contains("line 8"), "{e}");
}

#[test]
fn wrong_type() {
    let e = refused("wrong-type");
    assert!(e.contains("speed") && e.contains("line 6"), "{e}");
}

#[test]
fn nan_position() {
    let e = refused("nan-position");
    assert!(
        e.contains("vehicles[2].position") && e.contains("nan-position.toml:40"),
        "{e}"
    );
}

#[test]
fn bad_quadrotor_override_names_the_vehicle_field_and_line() {
    let e = refused("bad-vehicle-quadrotor");
    assert!(
        e.contains("bad-vehicle-quadrotor.toml:41")
            && e.contains("`vehicles[2].quadrotor.controller.max_tilt_deg`")
            && e.contains("95"),
        "{e}"
    );
    let e = refused("unknown-vehicle-quadrotor");
    assert!(
        e.contains("unknown-vehicle-quadrotor.toml:41")
            && e.contains("`vehicles[2].quadrotor.mas`"),
        "{e}"
    );
}

#[test]
fn empty_goal_list() {
    let e = refused("no-goals");
    assert!(
        e.contains("goals") && e.contains("at least one goal") && e.contains("no-goals.toml:11"),
        "{e}"
    );
}

#[test]
fn two_vehicles_at_one_spot() {
    let e = refused("same-spot");
    assert!(
        e.contains("vehicles[1].position") && e.contains("closer"),
        "{e}"
    );
}

#[test]
fn missing_vehicles() {
    let file = fixture_path("no-vehicles");
    let out = orchestrator(&["check", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("no-vehicles.toml") && err.contains("vehicles"),
        "{err}"
    );
}

#[test]
fn missing_agent_binary_is_named_and_nothing_runs() {
    let dir = run_dir("missing-agent");
    let bins = dir.join("bin");
    std::fs::create_dir_all(&bins).unwrap();
    std::fs::copy(bin_dir().join("world"), bins.join("world")).unwrap();
    let out_dir = dir.join("run");
    let out = orchestrator(&[
        "up",
        "scenarios/los-follow.toml",
        "--out",
        out_dir.to_str().unwrap(),
        "--bin-dir",
        bins.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("`agent` binary is missing"), "{err}");
    assert!(processes_mentioning(bins.to_str().unwrap()).is_empty());
}
