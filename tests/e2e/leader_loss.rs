//! Lost agents, lost world, concurrent runs, bad
//! messages — real processes, lock-step.

use shared::outcome::Outcome;
use std::time::{Duration, Instant};

use crate::harness::{Run, alive, finish, ls, processes_mentioning, scenario_with, spawn_up, up};

fn kill_fault(agent: u32, step: u64) -> String {
    format!("[[faults]]\nagent = {agent}\nat_step = {step}\nkind = \"kill\"\n")
}

/// The step `agent` was lost, the first attribute change at or after it
/// and the leader that change names (LOS only: containment has none).
fn loss_and_takeover(run: &Run, agent: u32) -> (u64, u64, Option<u64>) {
    loss_and_takeover_since(run, agent, None)
}

/// As [`loss_and_takeover`], the take-over looked for from step `since`
/// (when the agent was killed) if given: in real time the survivors may
/// hear of a death before the orchestrator records it.
fn loss_and_takeover_since(run: &Run, agent: u32, since: Option<u64>) -> (u64, u64, Option<u64>) {
    let lost = run
        .events("agent_lost")
        .iter()
        .find(|e| e["id"] == agent)
        .map(|e| e["step"].as_u64().unwrap())
        .expect("an agent_lost event");
    let from = since.unwrap_or(lost).min(lost);
    let change = run
        .events("attribute_change")
        .into_iter()
        .find(|e| e["step"].as_u64().unwrap() >= from && e["leader"] != agent)
        .expect("an attribute change after the loss");
    (
        lost,
        change["step"].as_u64().unwrap(),
        change["leader"].as_u64(),
    )
}

fn assert_clean_pass(run: &Run, goals: u64) {
    assert_clean_pass_disagreeing_at_most(run, goals, 0);
}

/// In real time the survivors learn of a death each on its own clock: for
/// the steps between the first and the last to hear, they may hold two
/// assignments. That window must stay within the take-over bound.
const REALTIME_TAKEOVER_STEPS: u64 = 3;

/// The take-over bound of a real-time run: [`REALTIME_TAKEOVER_STEPS`] on
/// a machine that keeps the clock, plus the steps by which the machine ran
/// late (the oldest command a vehicle flew): on a loaded machine the
/// survivors' own ticks, and so their reading of the death, come late.
fn realtime_takeover_steps(run: &Run) -> u64 {
    let oldest = run.summary["real_time"]["oldest_command_s"]
        .as_f64()
        .expect("a real-time run reports the oldest command");
    let s = &run.summary;
    let dt = s["sim_time_s"].as_f64().unwrap() / s["steps"].as_f64().unwrap();
    REALTIME_TAKEOVER_STEPS + (oldest / dt).ceil() as u64
}

fn assert_clean_pass_disagreeing_at_most(run: &Run, goals: u64, steps: u64) {
    // In real time a loaded machine may not keep the clock: the verdict
    // then says so, and the swarm must still pass.
    assert!(run.outcome().is_completed(), "{}", run.stderr());
    assert_eq!(run.summary["goals_reached"], goals);
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());
    let disagreeing = run.summary["assignment_disagreements"].as_u64().unwrap();
    assert!(
        disagreeing <= steps,
        "{disagreeing} steps of disagreement, at most {steps} allowed"
    );
}

/// Attribute of each vehicle at step `k`, by id.
fn attributes_at(run: &Run, k: u64) -> Vec<(u32, u32)> {
    run.at(k).iter().map(|r| (r.id, r.attribute)).collect()
}

#[test]
fn los_leader_killed_at_step_60_is_replaced_within_3_steps() {
    let file = scenario_with(
        "scenarios/los-chokepoint.toml",
        "los-kill-leader",
        &kill_fault(0, 60),
    );
    let run = up(&file, "los-kill-leader", &[]);
    assert_clean_pass(&run, 2);
    let (lost, change, leader) = loss_and_takeover(&run, 0);
    let leader = leader.expect("LOS names the new leader");
    assert!(
        change - 60 <= 3,
        "new leader at step {change}, lost at {lost}"
    );
    assert_ne!(leader, 0);
    // The heir is the follower that outranked every other (the highest
    // attribute), and nobody else's attribute changed.
    let before = attributes_at(&run, 59);
    let heir = before
        .iter()
        .filter(|(id, _)| *id != 0)
        .max_by_key(|(_, a)| *a);
    assert_eq!(heir.map(|(id, _)| *id as u64), Some(leader));
    let after = attributes_at(&run, change + 1);
    for (id, a) in after
        .iter()
        .filter(|(id, _)| *id != 0 && *id as u64 != leader)
    {
        assert!(before.contains(&(*id, *a)), "vehicle {id} changed to {a}");
    }
    // Every survivor agrees from then on (no disagreement was counted) and
    // the new leader flies attribute 1 in the trace.
    let rows = run.at(change + 1);
    assert_eq!(
        rows.iter()
            .find(|r| r.id == leader as u32)
            .unwrap()
            .attribute,
        1
    );
    assert_eq!(
        rows.iter()
            .filter(|r| r.attribute == 1 && r.id != 0)
            .count(),
        1
    );
}

/// As the README shows it: a real-time flight, its leader's pid read from
/// `orchestrator ls` and killed with a plain `kill -9`.
#[test]
fn los_leader_killed_with_kill_9_from_ls() {
    let flying = spawn_up(
        "scenarios/los-chokepoint.toml",
        "los-kill-9",
        &["--clock", "realtime"],
    );
    let run_name = flying.run_name();
    let until = Instant::now() + Duration::from_secs(60);
    let (pid, seen) = loop {
        assert!(Instant::now() < until, "the run never showed in `ls`");
        let runs = ls();
        let leader = runs
            .iter()
            .find(|r| r["run"] == run_name.as_str())
            .and_then(|r| {
                let step = r["step"].as_u64().filter(|&s| s > 5)?;
                r["agents"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|a| a["attribute"] == 1)
                    .map(|a| (a["pid"].as_u64().unwrap() as i32, step))
            });
        if let Some(found) = leader {
            break found;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    // A plain kill -9, as from a shell.
    assert!(
        std::process::Command::new("kill")
            .args(["-9", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let run = finish(flying);
    assert_clean_pass_disagreeing_at_most(&run, 2, REALTIME_TAKEOVER_STEPS);
    let lost_id = run.summary["agents"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["pid"] == pid)
        .unwrap()["id"]
        .as_u64()
        .unwrap() as u32;
    let (lost, change, leader) = loss_and_takeover_since(&run, lost_id, Some(seen));
    let bound = realtime_takeover_steps(&run);
    assert!(
        change <= lost + bound,
        "lost at {lost}, new leader at {change}, at most {bound} steps allowed"
    );
    assert_ne!(leader.expect("LOS names the new leader"), lost_id as u64);
}

/// Killed before the line formation: its heir flies a spread slot, 0.8 m
/// off the line through the gap. It first takes the lost leader's place,
/// then passes the gap on that line.
#[test]
fn los_leader_killed_early_its_heir_rejoins_the_line_and_passes() {
    let file = scenario_with(
        "scenarios/los-chokepoint.toml",
        "los-kill-leader-early",
        &kill_fault(0, 8),
    );
    let run = up(&file, "los-kill-leader-early", &[]);
    assert_clean_pass(&run, 2);
    let (_, _, leader) = loss_and_takeover(&run, 0);
    let heir = leader.expect("LOS names the new leader") as u32;
    // Between the boxes (x in [2, 4]) the heir flies inside the 1.0 m gap
    // centred on y = -0.15 with its radius to spare.
    for r in run.of(heir).iter().filter(|r| (2.0..=4.0).contains(&r.x)) {
        assert!(
            (r.y + 0.15).abs() < 0.5 - 0.15,
            "heir at y = {:.2} at step {}",
            r.y,
            r.step
        );
    }
}

#[test]
fn los_follower_killed_leaves_its_slot_empty_until_the_goal() {
    let file = scenario_with(
        "scenarios/los-chokepoint.toml",
        "los-kill-follower",
        &kill_fault(2, 80),
    );
    let run = up(&file, "los-kill-follower", &[]);
    assert_clean_pass(&run, 2);
    // Nobody moves up into the lost slot: the first attribute change after
    // the loss is the goal's re-ranking, where the four hold 1..=4.
    let (lost, change, _) = loss_and_takeover(&run, 2);
    let goal = run.events("goal_reached")[0]["step"].as_u64().unwrap();
    assert_eq!(change, goal, "lost at {lost}");
    let kept: Vec<(u32, u32)> = attributes_at(&run, 79)
        .into_iter()
        .filter(|(id, _)| *id != 2)
        .collect();
    let after: Vec<(u32, u32)> = attributes_at(&run, lost + 1)
        .into_iter()
        .filter(|(id, _)| *id != 2)
        .collect();
    assert_eq!(after, kept);
    let mut attrs: Vec<u32> = run
        .at(change + 1)
        .iter()
        .filter(|r| r.id != 2)
        .map(|r| r.attribute)
        .collect();
    attrs.sort_unstable();
    assert_eq!(attrs, vec![1, 2, 3, 4]);
}

/// On the wall clock, the leader or a follower killed at several
/// steps (eight flights at once). Every flight completes with no collision
/// among the survivors, and they settle on one ranking: after a lost leader
/// a single heir is named until the next goal, after a lost follower nobody
/// changes attribute.
#[test]
fn los_losses_in_real_time_never_collide() {
    let cases = [
        ("los-follow", 0, 30),
        ("los-follow", 0, 60),
        ("los-follow", 2, 40),
        ("los-follow", 4, 80),
        ("los-chokepoint", 0, 60),
        ("los-chokepoint", 0, 200),
        ("los-chokepoint", 3, 150),
        ("los-chokepoint", 1, 320),
    ];
    let flying: Vec<_> = cases
        .iter()
        .map(|(sc, agent, step)| {
            let name = format!("rt-{sc}-kill-{agent}-at-{step}");
            let file = scenario_with(
                &format!("scenarios/{sc}.toml"),
                &name,
                &kill_fault(*agent, *step),
            );
            spawn_up(&file, &name, &["--clock", "realtime"])
        })
        .collect();
    for ((sc, agent, step), flying) in cases.iter().zip(flying) {
        let run = finish(flying);
        let what = format!("{sc}, agent {agent} killed at step {step}");
        assert!(run.outcome().is_completed(), "{what}: {}", run.stderr());
        assert!(
            run.summary["collisions"].as_array().unwrap().is_empty(),
            "{what}"
        );
        let leaders = leaders_named_after_loss(&run, *agent, *step, &what);
        let was_leader = attributes_at(&run, *step - 1).contains(&(*agent, 1));
        if was_leader {
            assert_eq!(leaders.len(), 1, "{what}: leaders named {leaders:?}");
            assert!(!leaders.contains(&(*agent as u64)), "{what}");
        } else {
            assert!(
                leaders.is_empty(),
                "{what}: attributes changed: {leaders:?}"
            );
        }
        let separation = run.summary["min_separation_m"].as_f64().unwrap();
        eprintln!(
            "{what}: {} steps, min separation {separation:.3} m",
            run.summary["steps"]
        );
    }
}

/// The leaders named by attribute changes from `step` (the kill) until the
/// first goal reached after `agent` was declared lost.
fn leaders_named_after_loss(
    run: &Run,
    agent: u32,
    step: u64,
    what: &str,
) -> std::collections::BTreeSet<u64> {
    let lost = run
        .events("agent_lost")
        .iter()
        .find(|e| e["id"] == agent)
        .map(|e| e["step"].as_u64().unwrap())
        .unwrap_or_else(|| panic!("{what}: no agent_lost event"));
    let next_goal = run
        .events("goal_reached")
        .iter()
        .map(|e| e["step"].as_u64().unwrap())
        .find(|g| *g >= lost)
        .unwrap_or(u64::MAX);
    run.events("attribute_change")
        .iter()
        .filter(|e| (&step..&next_goal).contains(&&e["step"].as_u64().unwrap()))
        .filter_map(|e| e["leader"].as_u64())
        .collect()
}

#[test]
fn world_killed_mid_run_every_agent_exits_and_the_run_fails() {
    let flying = spawn_up(
        "scenarios/los-follow.toml",
        "world-killed",
        &["--clock", "realtime"],
    );
    let run_name = flying.run_name();
    let until = Instant::now() + Duration::from_secs(60);
    let (world, agents) = loop {
        assert!(Instant::now() < until, "the run never showed in `ls`");
        if let Some(r) = ls()
            .into_iter()
            .find(|r| r["run"] == run_name.as_str() && r["step"].as_u64() > Some(10))
        {
            let agents: Vec<u32> = r["agents"]
                .as_array()
                .unwrap()
                .iter()
                .map(|a| a["pid"].as_u64().unwrap() as u32)
                .collect();
            break (r["world_pid"].as_u64().unwrap() as i32, agents);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    // SAFETY: killing the run's world, a pid `ls` just gave us.
    unsafe { libc::kill(world, libc::SIGKILL) };
    let killed = Instant::now();
    while agents.iter().any(|&p| alive(p)) {
        assert!(
            killed.elapsed() < Duration::from_secs(2),
            "an agent outlived the world by 2 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let run = finish(flying);
    assert!(
        run.outcome().to_string().starts_with("failed: world lost"),
        "{}",
        run.outcome()
    );
    assert!(processes_mentioning(run.dir.to_str().unwrap()).is_empty());
}

#[test]
fn two_concurrent_runs_match_solo_runs() {
    let solo = up("scenarios/los-chokepoint.toml", "solo", &[]);
    let a = spawn_up("scenarios/los-chokepoint.toml", "concurrent-a", &[]);
    let b = spawn_up("scenarios/los-chokepoint.toml", "concurrent-b", &[]);
    let (a, b) = (finish(a), finish(b));
    let trace = |r: &Run| std::fs::read_to_string(r.dir.join("trace.csv")).unwrap();
    for r in [&a, &b] {
        assert_eq!(r.outcome(), Outcome::Completed);
        assert!(
            trace(r) == trace(&solo),
            "{} differs from the solo run",
            r.dir.display()
        );
    }
    assert_ne!(a.summary["prefix"], b.summary["prefix"]);
}

#[test]
fn corrupted_and_dropped_beacons_are_counted_never_flown() {
    let faults = "[[faults]]\nagent = 3\nat_step = 10\nkind = \"corrupt-beacons\"\npercent = 20.0\n\n\
                  [[faults]]\nagent = 4\nat_step = 10\nkind = \"drop-beacons\"\npercent = 20.0\n";
    let file = scenario_with("scenarios/los-follow.toml", "bad-beacons", faults);
    let run = up(&file, "bad-beacons", &[]);
    assert_clean_pass(&run, 1);
    // Each of the 4 listeners discards every corrupted beacon of agent 3.
    let discarded = run.summary["discarded_beacons"].as_u64().unwrap();
    assert!(discarded >= 4 * 10, "only {discarded} discarded");
    assert_eq!(run.summary["discarded_commands"], 0);
}

/// Real time: from `kill -9` of the leader to the first command the new
/// leader sends. A measurement, not a pass/fail test: run with
/// `cargo test -p swarmpass-tests --test leader_loss -- --ignored --nocapture`.
#[test]
#[ignore]
fn realtime_takeover_latency() {
    let mut ms = Vec::new();
    for i in 0..10 {
        let name = format!("rt-takeover-{i}");
        let flying = spawn_up("scenarios/los-follow.toml", &name, &["--clock", "realtime"]);
        let run_name = flying.run_name();
        let pid = loop {
            let leader = ls()
                .into_iter()
                .find(|r| r["run"] == run_name.as_str() && r["step"].as_u64() > Some(40))
                .and_then(|r| {
                    r["agents"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .find(|a| a["attribute"] == 1)
                        .cloned()
                });
            if let Some(a) = leader {
                break a["pid"].as_u64().unwrap() as i32;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: plain syscalls on valid arguments.
        let killed_ns = unsafe {
            libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
            libc::kill(pid, libc::SIGKILL);
            ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
        };
        let run = finish(flying);
        let change = run
            .events("attribute_change")
            .into_iter()
            .find(|e| e["leader_command_sent_ns"].as_u64().unwrap_or(0) > killed_ns)
            .expect("a take-over");
        ms.push((change["leader_command_sent_ns"].as_u64().unwrap() - killed_ns) as f64 / 1e6);
    }
    ms.sort_by(f64::total_cmp);
    println!(
        "take-over latency over {} runs (ms): {ms:.1?}; median {:.1}",
        ms.len(),
        (ms[4] + ms[5]) / 2.0
    );
}

/// Whether point `p` is strictly inside the convex hull of `pts` (xy).
fn inside_hull(pts: &[(f64, f64)], p: (f64, f64)) -> bool {
    let mut pts = pts.to_vec();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull.len() >= 3 && (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], p) > 0.0)
}

/// Containment: leaders are vehicles 0..=3 (L5 front-right is vehicle 0),
/// followers 4..=7.
fn assert_followers_contained_after(run: &Run, from: u64, lost: u32) {
    let last = run.summary["steps"].as_u64().unwrap();
    for k in from..=last {
        let rows = run.at(k);
        let leaders: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.id < 4 && r.id != lost)
            .map(|r| (r.x, r.y))
            .collect();
        for f in rows.iter().filter(|r| r.id >= 4 && r.id != lost) {
            assert!(
                inside_hull(&leaders, (f.x, f.y)),
                "follower {} outside the leaders at step {k}",
                f.id
            );
        }
    }
}

#[test]
fn containment_front_leader_killed_before_the_gap_reforms_with_three() {
    let file = scenario_with(
        "scenarios/containment.toml",
        "cont-kill-leader",
        &kill_fault(0, 20),
    );
    let run = up(&file, "cont-kill-leader", &[]);
    assert_clean_pass(&run, 1);
    let (lost, change, leader) = loss_and_takeover(&run, 0);
    assert!(change <= lost + 3);
    assert_eq!(leader, None, "containment has no single leader to name");
    let clearance = run.summary["min_obstacle_clearance_m"].as_f64().unwrap() + 0.15;
    assert!(clearance >= 0.30, "{clearance}");
    // Once the three survivors have re-formed, the followers stay inside them.
    assert_followers_contained_after(&run, change + 40, 0);
}

#[test]
fn containment_follower_killed_the_rest_complete() {
    let file = scenario_with(
        "scenarios/containment.toml",
        "cont-kill-follower",
        &kill_fault(5, 30),
    );
    let run = up(&file, "cont-kill-follower", &[]);
    assert_clean_pass(&run, 1);
    let (_, change, _) = loss_and_takeover(&run, 5);
    assert_followers_contained_after(&run, change + 40, 5);
}
