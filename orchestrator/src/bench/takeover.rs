//! Take-over in real time: from `kill -9` of a leader to the first command
//! the survivors send under their new assignment, over several runs, in
//! control periods. The bench kills the process itself, as a user would
//! with `orchestrator kill`, and reads the end of the take-over from the
//! run's `attribute_change` event (`replanned_command_sent_ns`).

use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use model::scenario::Scenario;

/// Runs per case.
const RUNS: usize = 10;

/// One case: a bundled scenario and the attribute of the leader killed.
struct KillCase {
    name: &'static str,
    scenario: &'static str,
    /// The attribute whose holder is killed once the run is past step 40.
    attribute: u32,
}

const CASES: [KillCase; 2] = [
    KillCase {
        name: "LOS leader",
        scenario: "scenarios/los-follow.toml",
        attribute: 1,
    },
    KillCase {
        name: "containment leader next to V (keeper)",
        scenario: "scenarios/containment.toml",
        // Followers 1..=4, leaders 5..=8; the front-right leader is 5.
        attribute: 5,
    },
];

/// The table of take-over latencies, in control periods.
pub(super) fn table(exe: &Path, work: &Path) -> Result<String> {
    let mut t = String::from(
        "| leader killed | runs | median periods | worst periods | median ms | worst ms |\n|---|---|---|---|---|---|\n",
    );
    for case in &CASES {
        let dt = Scenario::load(Path::new(case.scenario))?.dt;
        let mut ms = Vec::with_capacity(RUNS);
        for i in 0..RUNS {
            let out = work.join(format!("takeover-{}-{i}", case.attribute));
            ms.push(one_run(exe, case, &out)?);
        }
        ms.sort_by(f64::total_cmp);
        let median = (ms[RUNS / 2 - 1] + ms[RUNS / 2]) / 2.0;
        let worst = ms[RUNS - 1];
        let period = dt * 1e3;
        let _ = writeln!(
            t,
            "| {} | {RUNS} | {:.2} | {:.2} | {median:.1} | {worst:.1} |",
            case.name,
            median / period,
            worst / period
        );
        eprintln!("take-over {}: {ms:.1?} ms", case.name);
    }
    Ok(t)
}

/// Flies `case` in real time, kills its leader past step 40 and returns
/// the take-over latency in ms.
fn one_run(exe: &Path, case: &KillCase, out: &Path) -> Result<f64> {
    let mut child = Command::new(exe)
        .args(["up", case.scenario, "--clock", "realtime", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    let pid = leader_pid(child.id(), case.attribute);
    let killed_ns = pid.map(|pid| {
        let at = shared::clock::monotonic_ns();
        // SAFETY: a signal to a pid the run's registry entry just gave.
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        at
    });
    let _ = child.wait();
    let Some(killed_ns) = killed_ns else {
        bail!(
            "{}: no leader with attribute {} to kill",
            case.scenario,
            case.attribute
        );
    };
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json"))
            .with_context(|| format!("{}", out.display()))?,
    )?;
    let end = summary["events"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|e| e["kind"] == "attribute_change")
        .filter_map(|e| e["replanned_command_sent_ns"].as_u64())
        .find(|&ns| ns > killed_ns)
        .with_context(|| format!("{}: no take-over after the kill", out.display()))?;
    Ok((end - killed_ns) as f64 / 1e6)
}

/// The pid of the agent holding `attribute` once the run of orchestrator
/// `orchestrator` is past step 40 (None if it never is, within 30 s).
fn leader_pid(orchestrator: u32, attribute: u32) -> Option<u32> {
    let until = Instant::now() + Duration::from_secs(30);
    while Instant::now() < until {
        let leader = crate::registry::list()
            .into_iter()
            .filter(|r| r.orchestrator_pid == orchestrator && r.step > 40)
            .find_map(|r| r.agents.into_iter().find(|a| a.attribute == attribute));
        if let Some(a) = leader {
            return Some(a.pid);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}
