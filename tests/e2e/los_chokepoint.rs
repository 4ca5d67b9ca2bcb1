//! `los-chokepoint` as real processes, lock-step.

use crate::harness::{Run, fixture_path, orchestrator, root, run_dir, up};
use orchestrator::trace::TraceRow;
use shared::outcome::Outcome;

const BOX_X: (f64, f64) = (2.0, 4.0);

fn between_boxes(r: &TraceRow) -> bool {
    (BOX_X.0..=BOX_X.1).contains(&r.x)
}

/// The formation the leader flies at each step (attribute 1's row).
fn leader_formation(run: &Run, step: u64) -> String {
    run.at(step)
        .into_iter()
        .find(|r| r.attribute == 1)
        .unwrap()
        .formation
        .clone()
}

fn segments_cross(a0: &TraceRow, a1: &TraceRow, b0: &TraceRow, b1: &TraceRow) -> bool {
    let cross = |ox: f64, oy: f64, ax: f64, ay: f64, bx: f64, by: f64| {
        (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)
    };
    let d1 = cross(b0.x, b0.y, b1.x, b1.y, a0.x, a0.y);
    let d2 = cross(b0.x, b0.y, b1.x, b1.y, a1.x, a1.y);
    let d3 = cross(a0.x, a0.y, a1.x, a1.y, b0.x, b0.y);
    let d4 = cross(a0.x, a0.y, a1.x, a1.y, b1.x, b1.y);
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

#[test]
fn los_chokepoint_passes_both_ways_with_a_new_leader() {
    let run = up("scenarios/los-chokepoint.toml", "los-chokepoint", &[]);
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert_eq!(run.summary["goals_reached"], 2);
    let last = run.summary["steps"].as_u64().unwrap();

    // Every formation change: to the line before anyone is in the gap, back
    // to the spread only when nobody is between the boxes.
    let changes = run.events("formation_change");
    assert!(!changes.is_empty());
    for c in &changes {
        let step = c["step"].as_u64().unwrap();
        let rows = run.at(step);
        match c["to"].as_str().unwrap() {
            "line" => assert!(
                rows.iter().all(|r| r.x < BOX_X.0),
                "line too late at step {step}"
            ),
            "spread" => assert!(
                !rows.iter().any(|r| between_boxes(r)),
                "spread inside the gap at step {step}"
            ),
            other => panic!("unexpected formation {other}"),
        }
    }
    // Whenever someone is between the boxes, the line is in force.
    for step in 0..=last {
        if run.at(step).iter().any(|r| between_boxes(r)) {
            assert_eq!(leader_formation(&run, step), "line", "step {step}");
        }
    }

    // No collision; no vehicle centre within 0.30 m of a box.
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());
    let clearance = run.summary["min_obstacle_clearance_m"].as_f64().unwrap() + 0.15;
    assert!(
        clearance >= 0.30,
        "a vehicle came {clearance:.3} m from a box"
    );

    // At the first goal the leader becomes the vehicle nearest the second.
    let goal1 = run.events("goal_reached")[0]["step"].as_u64().unwrap();
    let change = run.events("attribute_change");
    let change = change
        .iter()
        .find(|e| e["step"] == goal1)
        .expect("attribute change at the first goal");
    let new_leader = change["leader"].as_u64().unwrap() as u32;
    let at_goal = run.at(goal1);
    let dist2 = |r: &TraceRow| (r.x + 6.5).powi(2) + (r.y + 0.15).powi(2) + (r.z - 2.8).powi(2);
    let nearest = at_goal
        .iter()
        .min_by(|a, b| dist2(a).total_cmp(&dist2(b)))
        .unwrap();
    assert_eq!(new_leader, nearest.id);
    // All agents agreed on every assignment.
    assert_eq!(run.summary["assignment_disagreements"], 0);

    // No two vehicles cross paths while the swarm turns back.
    for k in goal1..(goal1 + 80).min(last) {
        let (now, next) = (run.at(k), run.at(k + 1));
        for i in 0..now.len() {
            for j in i + 1..now.len() {
                assert!(
                    !segments_cross(now[i], next[i], now[j], next[j]),
                    "vehicles {} and {} cross at step {k}",
                    now[i].id,
                    now[j].id
                );
            }
        }
    }
}

#[test]
fn a_gap_too_narrow_for_the_line_stops_the_swarm_short_of_the_boxes() {
    // los-chokepoint with a 0.25 m gap centred on y = -0.15.
    let file = fixture_path("los-chokepoint-narrow-gap");
    let run = up(file.to_str().unwrap(), "narrow", &[]);
    let outcome = run.outcome().to_string();
    assert!(
        outcome.starts_with("failed") && outcome.contains("gap"),
        "{outcome}"
    );
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());
    let last = run.summary["steps"].as_u64().unwrap();
    assert!(
        run.at(last).iter().all(|r| r.x < BOX_X.0 - 0.3),
        "the swarm did not stop short"
    );
}

/// `los-chokepoint` with its gap `width` wide (still centred on y = −0.15,
/// the leader starting 0.15 m off that line), written under the test's run
/// directory.
fn with_gap(width: f64, name: &str) -> String {
    let text = std::fs::read_to_string(root().join("scenarios/los-chokepoint.toml")).unwrap();
    let (top, bottom) = (-0.15 + width / 2.0, -0.15 - width / 2.0);
    let text = text
        .replace(
            "min = [2.0, 0.35, 0.0]",
            &format!("min = [2.0, {top}, 0.0]"),
        )
        .replace(
            "max = [4.0, -0.65, 4.0]",
            &format!("max = [4.0, {bottom}, 4.0]"),
        );
    let dir = run_dir(&format!("{name}-scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("los-chokepoint.toml");
    std::fs::write(&file, text).unwrap();
    file.display().to_string()
}

#[test]
fn a_gap_just_wider_than_a_vehicle_needs_is_passed_and_one_just_narrower_refused_in_flight() {
    // A vehicle needs 2r + 0.1 = 0.40 m. 0.45 m: the line passes, both ways.
    let wide = with_gap(0.45, "gap-0.45");
    let run = up(&wide, "gap-0.45", &[]);
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert_eq!(run.summary["goals_reached"], 2);
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());

    // 0.35 m: `check` takes the file, the leader measures the gap in flight
    // and the run fails naming what it measured.
    let narrow = with_gap(0.35, "gap-0.35");
    let check = orchestrator(&["check", &narrow]);
    assert!(check.status.success(), "{check:?}");
    let run = up(&narrow, "gap-0.35", &[]);
    let outcome = run.outcome().to_string();
    assert!(outcome.starts_with("failed"), "{outcome}");
    let measured: f64 = outcome
        .split("gap ahead is ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("no measured width in {outcome}"));
    assert!((measured - 0.35).abs() <= 0.03, "{outcome}");
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());
}
