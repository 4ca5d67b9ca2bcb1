//! Python methods flown as real processes (docs/adding-a-method.md, "Your
//! method in Python"): the examples of `examples/python/` (the LOS port in
//! lock-step and real time, alone and beside a Rust leader, against the
//! all-Rust flight; the potential field); a method that raises,
//! returns the wrong type or a NaN ends the run in words that name it; a
//! missing file, a syntax error or a class without the four calls is
//! refused before anything starts; nothing is left running.

use std::path::{Path, PathBuf};

use crate::harness::{Run, bin_dir, orchestrator, processes_mentioning, root, run_dir, up};
use shared::outcome::Outcome;

/// A Python fixture, absolute.
fn fixture(file: &str) -> PathBuf {
    root().join("tests/fixtures/python").join(file)
}

/// `scenarios/los-follow.toml` with the vehicles `python` names flying
/// class `class` of `source` (with `settings`), the rest the Rust LOS
/// method; written into the test's own folder, returns its path.
fn los_follow_with(
    name: &str,
    python: &[usize],
    source: &Path,
    class: &str,
    settings: &str,
) -> String {
    let text = std::fs::read_to_string(root().join("scenarios/los-follow.toml")).unwrap();
    let mut parts = text.split("[[vehicles]]");
    let mut out = parts.next().unwrap().to_string();
    for (i, v) in parts.enumerate() {
        let own = if python.contains(&i) {
            "\nmethod = \"python\""
        } else {
            ""
        };
        out.push_str(&format!("[[vehicles]]{own}{v}"));
    }
    out.push_str(&format!(
        "\n[python]\nfile = {:?}\nclass = {class:?}\nsettings = {settings}\n",
        source.display().to_string()
    ));
    let dir = run_dir(&format!("{name}-scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, out).unwrap();
    file.display().to_string()
}

/// Largest distance between the two runs' positions, row by row, m.
fn farthest_apart(a: &Run, b: &Run) -> f64 {
    assert_eq!(a.rows.len(), b.rows.len(), "runs of different lengths");
    a.rows
        .iter()
        .zip(&b.rows)
        .map(|(r, s)| {
            assert_eq!((r.step, r.id), (s.step, s.id));
            let d: f64 = (0..3).map(|i| (r.pos()[i] - s.pos()[i]).powi(2)).sum();
            d.sqrt()
        })
        .fold(0.0, f64::max)
}

/// No process of the run outlived it: its Python children name the run
/// directory's scenario on their command line.
fn nothing_left(run: &Run) {
    for pid in run.pids() {
        assert!(
            !crate::harness::alive(pid),
            "process {pid} outlived the run"
        );
    }
    let left = processes_mentioning(run.dir.to_str().unwrap());
    assert!(left.is_empty(), "processes {left:?} outlived the run");
}

#[test]
fn python_followers_fly_the_rust_leaders_swarm_as_rust_followers_do() {
    let rust = up("scenarios/los-follow.toml", "py-rust-reference", &[]);
    assert_eq!(rust.outcome(), Outcome::Completed, "{}", rust.stderr());
    // The mixed swarm (los-follow but for its followers' `method`): the
    // Rust leader (vehicle 0) and four Python followers.
    let mixed = up("examples/python/los-follow-mixed.toml", "py-mixed", &[]);
    assert_eq!(mixed.outcome(), Outcome::Completed, "{}", mixed.stderr());
    // The port does the Rust laws' operations in their order: the same
    // floating-point results (eq. 3.3-3.16), so the same flight to 1e-9 m.
    let apart = farthest_apart(&rust, &mixed);
    assert!(apart <= 1e-9, "the Python followers flew {apart:e} m off");
    nothing_left(&mixed);
}

#[test]
fn a_python_swarm_repeats_to_the_byte_in_lock_step() {
    let file = "examples/python/los-follow-python.toml";
    let first = up(file, "py-all-1", &[]);
    let second = up(file, "py-all-2", &[]);
    assert_eq!(first.outcome(), Outcome::Completed, "{}", first.stderr());
    let trace = |r: &Run| std::fs::read(r.dir.join("trace.csv")).unwrap();
    assert_eq!(
        trace(&first),
        trace(&second),
        "trace.csv differs between runs"
    );
    nothing_left(&second);
    // The Python leader flies the Rust one's open-field law too.
    let rust = up("scenarios/los-follow.toml", "py-all-rust", &[]);
    let apart = farthest_apart(&rust, &first);
    assert!(apart <= 1e-9, "the Python swarm flew {apart:e} m off");
}

#[test]
fn a_python_swarm_flies_in_real_time() {
    let run = up(
        "examples/python/los-follow-python.toml",
        "py-rt",
        &["--clock", "realtime"],
    );
    assert!(run.outcome().is_completed(), "{}", run.stderr());
    assert_eq!(run.summary["collisions"].as_array().unwrap().len(), 0);
    nothing_left(&run);
}

/// Line of `source` marked `# fails:<kind>`.
fn marked_line(source: &Path, kind: &str) -> usize {
    let text = std::fs::read_to_string(source).unwrap();
    let mark = format!("# fails:{kind}");
    1 + text.lines().position(|l| l.contains(&mark)).unwrap()
}

/// Line of `def <name>` in `source`.
fn def_line(source: &Path, name: &str) -> usize {
    let text = std::fs::read_to_string(source).unwrap();
    let def = format!("def {name}(");
    1 + text.lines().position(|l| l.contains(&def)).unwrap()
}

/// Flies los-follow with Python followers of which vehicle 3 fails as
/// `fail` says at step 10; returns the run's failure words.
fn fails(fail: &str) -> (Run, String) {
    let source = fixture("failing.py");
    let settings = format!("{{ fail = {fail:?}, agent = 3, at_step = 10 }}");
    let name = format!("py-fail-{fail}");
    let file = los_follow_with(&name, &[1, 2, 3, 4], &source, "Failing", &settings);
    let run = up(&file, &name, &[]);
    nothing_left(&run);
    let Outcome::Failed(why) = run.outcome() else {
        panic!(
            "{fail}: not a failure: {:?}\n{}",
            run.outcome(),
            run.stderr()
        );
    };
    (run, why)
}

#[test]
fn an_exception_ends_the_run_naming_its_type_and_line() {
    let (run, why) = fails("raise");
    let line = marked_line(&fixture("failing.py"), "raise");
    assert_eq!(
        why,
        format!("agent 3's method raised ZeroDivisionError at failing.py:{line}")
    );
    let log = std::fs::read_to_string(run.dir.join("logs/agent-3.log")).unwrap();
    assert!(
        log.contains("Traceback (most recent call last)") && log.contains("ZeroDivisionError"),
        "no traceback in agent 3's log:\n{log}"
    );
}

#[test]
fn a_velocity_of_the_wrong_type_is_refused() {
    let (_, why) = fails("wrong-type");
    let line = def_line(&fixture("failing.py"), "decide");
    assert_eq!(
        why,
        format!(
            "agent 3's method decide() returned a velocity: str, not 3 numbers (failing.py:{line})"
        )
    );
}

#[test]
fn a_nan_velocity_is_refused() {
    let (_, why) = fails("nan");
    let line = def_line(&fixture("failing.py"), "decide");
    assert!(
        why.starts_with("agent 3's method decide() returned a velocity: not finite (nan")
            && why.ends_with(&format!("(failing.py:{line})")),
        "{why}"
    );
}

#[test]
fn a_method_that_gives_up_says_why() {
    let (_, why) = fails("give-up");
    assert_eq!(why, "agent 3's method gave up at step 10: no way through");
}

/// `orchestrator check` and `up` on a scenario whose `[python]` names
/// `source` and `class`: both refuse (exit 2) before anything starts;
/// returns check's error.
fn refused(name: &str, source: &Path, class: &str) -> String {
    let file = los_follow_with(name, &[1, 2, 3, 4], source, class, "{}");
    let check = orchestrator(&["check", &file]);
    assert_eq!(check.status.code(), Some(2), "{name}: check did not refuse");
    let out_dir = run_dir(name).join("run");
    let up = orchestrator(&[
        "up",
        &file,
        "--out",
        out_dir.to_str().unwrap(),
        "--bin-dir",
        bin_dir().to_str().unwrap(),
    ]);
    assert_eq!(up.status.code(), Some(2), "{name}: up did not refuse");
    assert!(!out_dir.exists(), "{name}: a run directory was made");
    assert!(processes_mentioning(&file).is_empty());
    let err = String::from_utf8_lossy(&check.stderr).into_owned();
    // The `[python]` table is the last of the file: its `file` line.
    let text = std::fs::read_to_string(&file).unwrap();
    let table = 1 + text.lines().position(|l| l == "[python]").unwrap();
    let at = |field: &str| table + if field == "file" { 1 } else { 2 };
    let field = if err.contains("python.class") {
        "class"
    } else {
        "file"
    };
    assert!(
        err.contains(&format!("{name}.toml:{}", at(field))),
        "{name}: the error names not the scenario's line: {err}"
    );
    err
}

#[test]
fn a_missing_python_file_is_refused() {
    let e = refused("py-missing", &fixture("no_such_method.py"), "Any");
    assert!(
        e.contains("python.file") && e.contains("no_such_method.py"),
        "{e}"
    );
}

#[test]
fn a_syntax_error_is_refused_with_its_line() {
    let e = refused("py-syntax", &fixture("syntax_error.py"), "Broken");
    assert!(e.contains("syntax_error.py:2: SyntaxError"), "{e}");
}

#[test]
fn a_class_without_the_four_calls_is_refused() {
    let e = refused("py-incomplete", &fixture("incomplete.py"), "NoDecide");
    assert!(
        e.contains("python.class") && e.contains("incomplete.py:4") && e.contains("no decide"),
        "{e}"
    );
    let e = refused("py-no-class", &fixture("incomplete.py"), "Absent");
    assert!(e.contains("defines no class Absent"), "{e}");
}

#[test]
fn the_potential_field_example_follows_the_rust_leader_without_a_collision() {
    let run = up(
        "examples/python/los-follow-potential.toml",
        "py-potential",
        &[],
    );
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert_eq!(run.summary["collisions"].as_array().unwrap().len(), 0);
    assert!(run.summary["min_separation_m"].as_f64().unwrap() > 0.30);
    nothing_left(&run);
}

#[test]
fn a_python_method_slower_than_dt_is_a_late_agent_in_real_time() {
    // Vehicle 3's decide takes 0.2 s (four periods) from step 10: the world
    // does not wait for it, it flies its last command, the swarm goes on.
    let source = fixture("failing.py");
    let settings = "{ fail = \"slow\", agent = 3, at_step = 10, sleep_s = 0.2 }";
    let file = los_follow_with("py-slow", &[1, 2, 3, 4], &source, "Failing", settings);
    let run = up(&file, "py-slow", &["--clock", "realtime"]);
    assert!(run.outcome().is_completed(), "{}", run.stderr());
    let oldest = run.summary["real_time"]["oldest_command_s"]
        .as_f64()
        .unwrap();
    assert!(
        oldest >= 0.2,
        "the slow agent's commands were {oldest} s old at most"
    );
    nothing_left(&run);
}

#[test]
fn a_python_agent_killed_takes_its_python_process_with_it() {
    let source = root().join("examples/python/los_follower.py");
    let file = los_follow_with("py-kill", &[1, 2, 3, 4], &source, "LosFollower", "{}");
    let kill = "\n[[faults]]\nagent = 2\nat_step = 40\nkind = \"kill\"\n";
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, format!("{text}{kill}")).unwrap();
    let run = up(&file, "py-kill", &[]);
    // The survivors fly on, the lost follower's slot empty (LOS, as in Rust).
    assert!(run.outcome().is_completed(), "{}", run.stderr());
    assert_eq!(run.events("agent_lost").len(), 1, "{}", run.stderr());
    nothing_left(&run);
}
