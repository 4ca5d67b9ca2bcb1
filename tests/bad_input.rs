//! Bad input is refused before any process starts, with an error that names
//! the file, the field and the line.

use harness::{orchestrator, processes_mentioning, root, run_dir};

/// Writes `los-follow.toml` with `from` replaced by `to` and tries to fly it.
fn refused(name: &str, from: &str, to: &str) -> String {
    let base = std::fs::read_to_string(root().join("scenarios/los-follow.toml")).unwrap();
    assert!(base.contains(from), "test edit {from:?} does not apply");
    let dir = run_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, base.replacen(from, to, 1)).unwrap();
    let out_dir = dir.join("run");
    let out = orchestrator(&[
        "up",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{name}: expected a refusal");
    assert!(
        !out_dir.exists(),
        "{name}: a run directory was made for a refused scenario"
    );
    assert!(processes_mentioning(file.to_str().unwrap()).is_empty());
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        err.contains("bad.toml"),
        "{name}: the error does not name the file: {err}"
    );
    err
}

#[test]
fn unknown_field() {
    let e = refused(
        "unknown-field",
        "max_steps = 400",
        "max_steps = 400\nmax_stepz = 3",
    );
    assert!(e.contains("max_stepz") && e.contains("line 8"), "{e}");
}

#[test]
fn wrong_type() {
    let e = refused("wrong-type", "speed = 1.0 ", "speed = \"fast\" ");
    assert!(e.contains("speed") && e.contains("line 6"), "{e}");
}

#[test]
fn nan_position() {
    let e = refused(
        "nan",
        "position = [-5.0, -0.6, 2.5]",
        "position = [nan, -0.6, 2.5]",
    );
    assert!(
        e.contains("vehicles[2].position") && e.contains("bad.toml:40"),
        "{e}"
    );
}

#[test]
fn bad_quadrotor_override_names_the_vehicle_field_and_line() {
    let e = refused(
        "bad-vehicle-quadrotor",
        "position = [-5.0, -0.6, 2.5]",
        "position = [-5.0, -0.6, 2.5]\nquadrotor = { mass = 0.6, controller = { max_tilt_deg = 95.0 } }",
    );
    assert!(
        e.contains("bad.toml:41")
            && e.contains("`vehicles[2].quadrotor.controller.max_tilt_deg`")
            && e.contains("95"),
        "{e}"
    );
    let e = refused(
        "unknown-vehicle-quadrotor",
        "position = [-5.0, -0.6, 2.5]",
        "position = [-5.0, -0.6, 2.5]\nquadrotor = { mas = 0.6 }",
    );
    assert!(
        e.contains("bad.toml:41") && e.contains("`vehicles[2].quadrotor.mas`"),
        "{e}"
    );
}

#[test]
fn empty_goal_list() {
    let e = refused("no-goals", "goals = [[5.0, -0.15, 2.5]]", "goals = []");
    assert!(
        e.contains("goals") && e.contains("at least one goal") && e.contains("bad.toml:11"),
        "{e}"
    );
}

#[test]
fn two_vehicles_at_one_spot() {
    let e = refused(
        "same-spot",
        "position = [-4.2, -1.1, 2.5]",
        "position = [-4.0, 0.0, 2.2]",
    );
    assert!(
        e.contains("vehicles[1].position") && e.contains("closer"),
        "{e}"
    );
}

#[test]
fn missing_vehicles() {
    let base = std::fs::read_to_string(root().join("scenarios/los-follow.toml")).unwrap();
    let cut = base.find("[[vehicles]]").unwrap();
    let dir = run_dir("no-vehicles");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, &base[..cut]).unwrap();
    let out = orchestrator(&["check", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("bad.toml") && err.contains("vehicles"),
        "{err}"
    );
}

#[test]
fn missing_agent_binary_is_named_and_nothing_runs() {
    let dir = run_dir("missing-agent");
    let bins = dir.join("bin");
    std::fs::create_dir_all(&bins).unwrap();
    std::fs::copy(harness::bin_dir().join("world"), bins.join("world")).unwrap();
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
