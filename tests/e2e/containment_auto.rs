//! `edges = "auto"` end to end: every agent process derives the topology
//! from the file on its own (the loader's derivation) and the swarm flies;
//! `check` refuses a polygon too small for its followers, saying by how much.

use crate::harness::{orchestrator, run_dir, up};
use shared::outcome::Outcome;

/// `gen containment` with `args`, its written-out edges replaced by
/// `edges = "auto"`, and `edit` applied; the file's path.
fn auto_file(name: &str, args: &[&str], edit: impl Fn(String) -> String) -> String {
    let mut all = vec!["gen", "containment"];
    all.extend_from_slice(args);
    let out = orchestrator(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let start = text.find("edges = [").expect("gen writes its edges out");
    let end = start + text[start..].find("\n]\n").expect("the list ends") + 3;
    let auto = edit(format!(
        "{}edges = \"auto\"\n{}",
        &text[..start],
        &text[end..]
    ));
    let dir = run_dir(&format!("{name}-scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, auto).unwrap();
    file.display().to_string()
}

#[test]
fn a_swarm_with_auto_edges_passes_its_gap() {
    let file = auto_file("auto-4x4", &["--leaders", "4", "--followers", "4"], |t| t);
    let check = orchestrator(&["check", &file]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let run = up(&file, "auto-4x4", &[]);
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert_eq!(run.summary["collisions"].as_array().unwrap().len(), 0);
}

#[test]
fn check_refuses_a_polygon_too_small_for_its_followers() {
    // 26 followers need a 6-gon of circumradius 2.5 m; at 1.5 m they do not
    // fit even at full width (the gap, sized for the larger one, asks for no
    // narrowing).
    let file = auto_file(
        "auto-crowded",
        &["--leaders", "6", "--followers", "26"],
        |t| {
            let at = t.find("circumradius = ").unwrap();
            let end = at + t[at..].find('\n').unwrap();
            format!("{}circumradius = 1.5{}", &t[..at], &t[end..])
        },
    );
    let out = orchestrator(&["check", &file]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`containment.edges`"), "{err}");
    assert!(
        err.contains("26 followers do not fit in the 6-leader polygon at full width 3.00 m"),
        "{err}"
    );
    assert!(err.contains("short of 2r + margin = 0.40 m"), "{err}");
}
