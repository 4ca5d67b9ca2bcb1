//! Real time past the machine's capacity: refused before the start, or
//! flown with failsafes and an honest verdict; and real time beside a busy
//! machine (two busy loops), which must not cost a collision or a vehicle.

use std::process::{Child, Command};

use crate::harness::{
    Run, finish, orchestrator, orchestrator_command, run_dir, scenario_with, spawn_up, up,
};
use crate::machine::{self, Share};

/// Two busy loops, ended when dropped.
struct BusyLoops(Vec<Child>);

impl BusyLoops {
    fn start() -> Self {
        Self(
            (0..2)
                .map(|_| {
                    Command::new("sh")
                        .args(["-c", "while :; do :; done"])
                        .spawn()
                        .expect("a busy loop")
                })
                .collect(),
        )
    }
}

impl Drop for BusyLoops {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The ids of every `agent_lost` event.
fn lost(run: &Run) -> Vec<u64> {
    run.events("agent_lost")
        .iter()
        .map(|e| e["id"].as_u64().unwrap())
        .collect()
}

fn assert_flown_safely(run: &Run, what: &str, lost_ok: &[u64]) {
    let outcome = run.outcome();
    assert!(
        outcome.is_completed(),
        "{what}: {outcome}\n{}",
        run.stderr()
    );
    assert!(
        run.summary["collisions"].as_array().unwrap().is_empty(),
        "{what}: {outcome}"
    );
    assert_eq!(lost(run), lost_ok, "{what}: no living vehicle is lost");
    assert!(
        run.summary["real_time"]["ticks"].as_u64() > Some(0),
        "{what}: the ticks' lateness is recorded"
    );
}

#[test]
fn real_time_beside_two_busy_loops_flies_every_method_without_a_collision_or_a_loss() {
    // Its load is for its own flights alone.
    let _alone = machine::alone();
    let _busy = BusyLoops::start();
    let kill = "[[faults]]\nagent = 0\nat_step = 60\nkind = \"kill\"\n";
    let killed = scenario_with("scenarios/los-chokepoint.toml", "busy-kill", kill);
    let flights = [
        ("scenarios/los-chokepoint.toml", "busy-los"),
        ("scenarios/containment.toml", "busy-containment"),
        ("scenarios/containment-turn.toml", "busy-turn"),
        (killed.as_str(), "busy-los-killed-leader"),
    ];
    // Containment's 0.2 s steps at 4x real time: 50 ms ticks, as LOS's.
    let flying: Vec<_> = flights
        .iter()
        .map(|(file, name)| {
            let scale = if file.contains("containment") {
                "4"
            } else {
                "1"
            };
            spawn_up(file, name, &["--clock", "realtime", "--time-scale", scale])
        })
        .collect();
    for ((_, name), flying) in flights.iter().zip(flying) {
        let run = finish(flying);
        let killed_leader = name.ends_with("killed-leader");
        assert_flown_safely(&run, name, if killed_leader { &[0] } else { &[] });
        if killed_leader {
            let heirs: Vec<_> = run
                .events("attribute_change")
                .into_iter()
                .filter(|e| e["step"].as_u64() >= Some(60))
                .filter_map(|e| e["leader"].as_u64())
                .collect();
            assert!(
                heirs.first().is_some_and(|&h| h != 0),
                "{name}: a new leader takes over: {heirs:?}"
            );
        }
    }
}

/// A machine pinned at 2 ms a round trip keeps about one vehicle in real
/// time: `up` refuses the swarm with the estimate and the ways out, before
/// any process starts.
#[test]
fn a_swarm_past_the_machines_capacity_is_refused_before_any_agent_starts() {
    let dir = run_dir("over-capacity");
    let d = dir.display().to_string();
    let bins = crate::harness::bin_dir().display().to_string();
    let out = Command::new(crate::harness::bin_dir().join("orchestrator"))
        .current_dir(crate::harness::root())
        .env("SWARMPASS_ROUND_TRIP_US", "2000")
        .args(["up", "scenarios/los-follow.toml", "--clock", "realtime"])
        .args(["--out", &d, "--bin-dir", &bins])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    for needle in [
        "keeps about 1 vehicles",
        "the scenario has 5",
        "--clock lockstep",
        "--time-scale",
        "--force",
    ] {
        assert!(err.contains(needle), "{needle:?} missing from: {err}");
    }
    assert!(!dir.join("logs/world.log").exists(), "nothing was started");
    // Lock-step is never refused: it keeps no wall clock.
    let lockstep = orchestrator(&["check", "scenarios/los-follow.toml"]);
    assert!(lockstep.status.success());
}

/// Forced past the estimate, a swarm flies with the failsafes on; a time
/// scale that fits is accepted.
#[test]
fn forced_or_slowed_down_the_swarm_flies_and_the_verdict_says_how_late() {
    let dir = run_dir("forced");
    let d = dir.display().to_string();
    let bins = crate::harness::bin_dir().display().to_string();
    let args = [
        "up",
        "scenarios/los-follow.toml",
        "--clock",
        "realtime",
        "--force",
        "--time-scale",
        "2",
        "--out",
        &d,
        "--bin-dir",
        &bins,
    ];
    let share = Share::of(&args);
    let out = orchestrator_command(&args, &share)
        .env("SWARMPASS_ROUND_TRIP_US", "2000")
        .output()
        .unwrap();
    let run = crate::harness::load_run(dir, out);
    assert_flown_safely(&run, "forced", &[]);
    assert!(run.stderr().contains("flying anyway (--force)"));
    assert_eq!(run.summary["real_time"]["time_scale"], 2.0);
    // At twice real time the 176 steps take under 8.8 s of wall time.
    let wall = run.summary["flight_wall_time_s"].as_f64().unwrap();
    let sim = run.summary["sim_time_s"].as_f64().unwrap();
    assert!(wall < sim, "{wall} s of wall time for {sim} s simulated");
}

/// A stalled process is late, not lost: its neighbours keep clear of
/// where it was, its vehicle brakes on its stale command, and it flies on
/// when it wakes.
#[test]
fn a_stalled_agent_in_real_time_is_late_never_lost() {
    let stall = "[[faults]]\nagent = 0\nat_step = 40\nkind = \"stall\"\nms = 1500\n";
    let file = scenario_with("scenarios/los-follow.toml", "rt-stall", stall);
    let run = up(&file, "rt-stall", &["--clock", "realtime"]);
    let outcome = run.outcome();
    assert!(outcome.is_completed(), "{outcome}\n{}", run.stderr());
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());
    assert!(
        lost(&run).is_empty(),
        "the stalled leader was declared lost"
    );
    assert!(
        run.summary["real_time"]["held_vehicle_steps"].as_u64() > Some(0),
        "the stalled leader's vehicle held on its stale command"
    );
    assert!(
        outcome.to_string().contains("real time not kept"),
        "{outcome}"
    );
}
