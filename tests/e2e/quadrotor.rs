//! The thesis scenarios flown on `dynamics =
//! "quadrotor"` (rigid bodies with their own autopilot) as real processes,
//! lock-step, beside the same files flown kinematic; downwash between
//! vehicles; a seeded environment replays exactly; the extra trace columns.
//!
//! Each bundled scenario is flown from a temporary copy with only
//! `dynamics = "kinematic"` replaced (plus, where a test says so, an
//! `[environment]` table); the bundled files are not touched.
//!
//! Obstacle clearance is asserted on the vehicle's *surface*: the summary's
//! `min_obstacle_clearance_m` (centre distance minus the 0.15 m collision
//! radius) must stay at or above 0.20 m, i.e. centres at least 0.35 m from
//! every box.

use shared::outcome::Outcome;
use std::path::PathBuf;

use crate::harness::{Run, fixture_path, root, run_dir, up};
use orchestrator::trace::TraceRow;

const RADIUS: f64 = 0.15;
/// No vehicle's surface within this of a box, m.
const MIN_SURFACE_CLEARANCE: f64 = 0.20;

/// The bundled scenario `file` as text, flown on `dynamics`, with `extra`
/// appended (TOML tables).
fn scenario_text(file: &str, dynamics: &str, extra: &str) -> String {
    let text = std::fs::read_to_string(root().join(file)).unwrap();
    assert!(text.contains("dynamics = \"kinematic\""), "{file}");
    let text = text.replace(
        "dynamics = \"kinematic\"",
        &format!("dynamics = \"{dynamics}\""),
    );
    format!("{text}\n{extra}\n")
}

/// Writes `text` as `<name>.toml` in a fresh folder; returns its path.
fn write_variant(name: &str, text: &str) -> String {
    let dir = run_dir(&format!("{name}-scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let file: PathBuf = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    file.to_str().unwrap().to_string()
}

fn fly(name: &str, text: &str) -> Run {
    up(&write_variant(name, text), name, &[])
}

/// Its `trace.csv`, the rigid-body columns included.
fn trace(run: &Run) -> &[TraceRow] {
    &run.rows
}

/// What the note reports of one run.
#[derive(Debug)]
struct Figures {
    outcome: Outcome,
    goals: u64,
    /// Largest tracking error of a follower (LOS) or constraint error of a
    /// leader (containment) over the whole run, m.
    max_error: f64,
    /// The same from step `settled` on (LOS: after the initial gathering).
    max_error_settled: f64,
    min_separation: f64,
    /// Surface clearance (centre distance − radius); ∞ without obstacles.
    min_clearance: f64,
    collisions: usize,
}

fn figures(run: &Run, los: bool, settled: u64) -> Figures {
    let rows = trace(run);
    let tracked = |r: &&TraceRow| !(los && r.attribute == 1);
    let max_from = |from: u64| {
        rows.iter()
            .filter(tracked)
            .filter(|r| r.step >= from)
            .map(|r| r.tracking_error)
            .fold(0.0, f64::max)
    };
    Figures {
        outcome: run.outcome(),
        goals: run.summary["goals_reached"].as_u64().unwrap_or(0),
        max_error: max_from(0),
        max_error_settled: max_from(settled),
        min_separation: run.summary["min_separation_m"].as_f64().unwrap(),
        min_clearance: run.summary["min_obstacle_clearance_m"]
            .as_f64()
            .unwrap_or(f64::INFINITY),
        collisions: run.summary["collisions"].as_array().unwrap().len(),
    }
}

/// Flies `file` kinematic and on quadrotors; asserts the acceptance: same
/// outcome, no collision, surface clearance ≥ 0.20 m.
fn passes_like_kinematic(file: &str, los: bool) -> (Figures, Figures) {
    let name = file
        .trim_start_matches("scenarios/")
        .trim_end_matches(".toml");
    // LOS: after the followers gather (the thesis listing's followers settle
    // by step 50, as README.md's los-follow summary shows);
    // containment: 10 s in, after the leaders close their polygon.
    let settled = 50;
    let kin = fly(
        &format!("{name}-kinematic"),
        &scenario_text(file, "kinematic", ""),
    );
    let quad = fly(
        &format!("{name}-quadrotor"),
        &scenario_text(file, "quadrotor", ""),
    );
    let (k, q) = (figures(&kin, los, settled), figures(&quad, los, settled));
    for (model, f) in [("kinematic", &k), ("quadrotor", &q)] {
        println!(
            "{name} {model}: {}, max error {:.3} m ({:.3} m from step {settled}), \
             min separation {:.3} m, min surface clearance {:.3} m",
            f.outcome, f.max_error, f.max_error_settled, f.min_separation, f.min_clearance
        );
    }
    assert_eq!(k.outcome, Outcome::Completed, "{}", kin.stderr());
    assert_eq!(q.outcome, k.outcome, "{}", quad.stderr());
    assert_eq!(q.goals, k.goals);
    assert_eq!(q.collisions, 0, "{:?}", quad.summary["collisions"]);
    assert!(q.min_separation > 2.0 * RADIUS, "{}", q.min_separation);
    assert!(
        q.min_clearance >= MIN_SURFACE_CLEARANCE,
        "a quadrotor's surface came {:.3} m from a box",
        q.min_clearance
    );
    // The trace carries the rigid body: attitude and spinning rotors.
    let rows = trace(&quad);
    assert!(
        rows.iter()
            .any(|r| r.roll.abs() > 1e-3 || r.pitch.abs() > 1e-3)
    );
    assert!(rows.iter().all(|r| r.yaw.is_finite()));
    assert!(
        rows.iter()
            .all(|r| [r.motor_1, r.motor_2, r.motor_3, r.motor_4]
                .iter()
                .all(|w| *w > 100.0)),
        "a rotor stopped"
    );
    (k, q)
}

#[test]
fn los_follow_on_quadrotors_completes_like_kinematic() {
    let (kin, _) = passes_like_kinematic("scenarios/los-follow.toml", true);
    // Kinematic points write the same columns, all zeros.
    let run = up("scenarios/los-follow.toml", "los-follow-columns", &[]);
    let header = std::fs::read_to_string(run.dir.join("trace.csv")).unwrap();
    let header = header.lines().next().unwrap();
    assert!(
        header.ends_with(",tracking_error,roll,pitch,yaw,motor_1,motor_2,motor_3,motor_4"),
        "{header}"
    );
    let rows = trace(&run);
    assert!(rows.iter().all(|r| {
        [
            r.roll, r.pitch, r.yaw, r.motor_1, r.motor_2, r.motor_3, r.motor_4,
        ]
        .iter()
        .all(|v| *v == 0.0)
    }));
    assert_eq!(kin.outcome, Outcome::Completed);
}

#[test]
fn containment_on_quadrotors_completes_like_kinematic() {
    passes_like_kinematic("scenarios/containment.toml", false);
}

#[test]
fn containment_turn_on_quadrotors_completes_like_kinematic() {
    passes_like_kinematic("scenarios/containment-turn.toml", false);
}

/// The line formation on rigid bodies. The LOS laws presume a vehicle that
/// reverses its velocity within one 0.05 s step: followers catch up at up
/// to 2 m/s (eq. 3.14 with k_p = 1), the line spaces them 0.8 m apart,
/// exactly the avoidance radius, and eq. 3.16 backs a vehicle away at the
/// speed of the one it yields to even when that one is moving away — while a
/// 0.5 kg quadrotor under a 35° tilt limit brakes at under 7 m/s². Flown
/// as the thesis wrote them, two followers collide at step 138. On
/// `dynamics = "quadrotor"` the agent uses its braking-aware laws instead
/// (`[los] brake_accel`, `response_time`, defaults for this vehicle in
/// `model::scenario`): the yield triggers at contact plus stopping distance,
/// matches the closing speed, catch-up is capped to what can stop before the
/// radius, and the LOS gains are floored at the distance flown in the
/// response time (`model::los::avoidance`, `model::los::law::LosGains`). The scenario
/// file is the same; only `dynamics` changes.
#[test]
fn los_chokepoint_on_quadrotors_completes_like_kinematic() {
    passes_like_kinematic("scenarios/los-chokepoint.toml", true);
}

// ---------------------------------------------------------------------------
// Downwash
// ---------------------------------------------------------------------------

/// Half-angle and reach of the wake (the `[environment]` defaults).
const WAKE_HALF_ANGLE_DEG: f64 = 15.0;
const WAKE_REACH: f64 = 1.5;
/// arm_length + rotor_radius of the default vehicle, m.
const VEHICLE_RADIUS: f64 = 0.27;

/// `los-follow` reduced to its leader and one follower whose slot is
/// stacked under it: 0.6 m from the leader at ψ = 180°, φ = 80° (eq. 3.4),
/// i.e. 0.59 m below and 0.10 m behind — inside the leader's wake. In the
/// bundled file the followers start 0.3 m *above* the leader and their
/// slots are level with it, so nobody is ever below anyone: there is no
/// downwash to see. The leader, its start, goal, speed and gains are the
/// bundled ones; the follower starts at the bundled second vehicle's x, y,
/// at its slot's height.
fn stacked_follow(avoidance: bool, downwash: bool) -> String {
    let fixture = if avoidance {
        "stacked-follow"
    } else {
        "stacked-follow-no-avoidance"
    };
    let text = std::fs::read_to_string(fixture_path(fixture)).unwrap();
    format!("{text}\n[environment]\ndownwash = {downwash}\n")
}

/// Per step: (follower z, whether it was inside the leader's wake cone).
fn follower_track(run: &Run) -> Vec<(f64, bool)> {
    let rows = trace(run);
    let steps = rows.iter().map(|r| r.step).max().unwrap();
    (0..=steps)
        .filter_map(|k| {
            let at: Vec<&TraceRow> = rows.iter().filter(|r| r.step == k).collect();
            let leader = at.iter().find(|r| r.attribute == 1)?;
            let follower = at.iter().find(|r| r.attribute == 2)?;
            let dz = leader.z - follower.z;
            let lateral = (leader.x - follower.x).hypot(leader.y - follower.y);
            let cone = VEHICLE_RADIUS + dz * WAKE_HALF_ANGLE_DEG.to_radians().tan();
            let inside = dz > 0.0 && dz < WAKE_REACH && lateral <= cone;
            Some((follower.z, inside))
        })
        .collect()
}

/// Largest height the follower lost to the wake: max over steps of
/// z(calm air) − z(downwash), same avoidance setting.
fn height_lost(calm: &[(f64, bool)], washed: &[(f64, bool)]) -> f64 {
    calm.iter()
        .zip(washed)
        .map(|((a, _), (b, _))| a - b)
        .fold(0.0, f64::max)
}

#[test]
fn downwash_sinks_a_follower_under_the_leader_unless_avoidance_moves_it_away() {
    let fly_case = |avoidance: bool, downwash: bool| {
        let name = format!("stacked-avoid-{avoidance}-downwash-{downwash}");
        let run = fly(&name, &stacked_follow(avoidance, downwash));
        assert_eq!(
            run.outcome(),
            Outcome::Completed,
            "{name}: {}",
            run.stderr()
        );
        assert!(run.summary["collisions"].as_array().unwrap().is_empty());
        follower_track(&run)
    };

    // Avoidance off: the follower holds its slot under the leader, in the
    // wake, and is pushed down.
    let (calm, washed) = (fly_case(false, false), fly_case(false, true));
    let steps_in_wake = washed.iter().filter(|(_, inside)| *inside).count();
    let lost_without = height_lost(&calm, &washed);
    // Avoidance on (eq. 3.15-3.16): it yields whenever it comes within
    // 0.8 m of the leader horizontally, so it never gets under it.
    let (calm_a, washed_a) = (fly_case(true, false), fly_case(true, true));
    let lost_with = height_lost(&calm_a, &washed_a);
    println!(
        "height lost to downwash: {lost_without:.4} m without avoidance \
         ({steps_in_wake} steps in the wake), {lost_with:.4} m with it"
    );
    assert!(steps_in_wake > 50, "only {steps_in_wake} steps in the wake");
    assert!(lost_without > 0.05, "lost {lost_without} m");
    assert!(washed_a.iter().all(|(_, inside)| !inside));
    assert!(lost_with < 1e-3, "lost {lost_with} m with avoidance");
}

// ---------------------------------------------------------------------------
// Environment: determinism, validation
// ---------------------------------------------------------------------------

const GUSTY: &str = "[environment]\nseed = 2024\ndownwash = true\n\
                     wind = [0.5, -0.3, 0.0]\ngust_std_mps = 0.4\ngust_time_constant_s = 1.5\n\
                     position_noise_std_m = 0.01\nvelocity_noise_std_mps = 0.02\n\
                     range_noise_std_m = 0.01\n";

#[test]
fn a_seeded_windy_noisy_run_replays_exactly() {
    let text = scenario_text("scenarios/los-follow.toml", "quadrotor", GUSTY);
    let a = fly("gusty-a", &text);
    let b = fly("gusty-b", &text);
    let trace_a = std::fs::read_to_string(a.dir.join("trace.csv")).unwrap();
    let trace_b = std::fs::read_to_string(b.dir.join("trace.csv")).unwrap();
    assert!(trace_a.lines().count() > 100);
    assert!(trace_a == trace_b, "two runs of one seed differ");
    assert_eq!(a.outcome(), b.outcome());
    // Another seed: other gusts and noise, another flight.
    let c = fly("gusty-c", &text.replace("seed = 2024", "seed = 2025"));
    let trace_c = std::fs::read_to_string(c.dir.join("trace.csv")).unwrap();
    assert!(trace_a != trace_c, "the seed changed nothing");
    // And the environment does something: calm air flies otherwise.
    let calm = fly(
        "gusty-calm",
        &scenario_text("scenarios/los-follow.toml", "quadrotor", ""),
    );
    let trace_calm = std::fs::read_to_string(calm.dir.join("trace.csv")).unwrap();
    assert!(trace_a != trace_calm);
    println!(
        "gusty los-follow: {} ({:?} steps), calm: {}",
        a.outcome(),
        a.summary["steps"],
        calm.outcome()
    );
}

#[test]
fn a_bad_environment_is_refused_naming_the_field() {
    for (line, field) in [
        ("range_noise_std_m = -0.1", "environment.range_noise_std_m"),
        (
            "gust_time_constant_s = 0.0",
            "environment.gust_time_constant_s",
        ),
        (
            "downwash_cone_half_angle_deg = 95.0",
            "environment.downwash_cone_half_angle_deg",
        ),
        ("wind = [1.0, nan, 0.0]", "environment.wind[1]"),
        ("downwash = true\nsed = 3", "sed"),
    ] {
        let text = scenario_text(
            "scenarios/los-follow.toml",
            "quadrotor",
            &format!("[environment]\n{line}\n"),
        );
        let file = write_variant("bad-environment", &text);
        let out = crate::harness::orchestrator(&["check", &file]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{line}: accepted");
        assert!(stderr.contains(field), "{line}: {stderr}");
    }
}
