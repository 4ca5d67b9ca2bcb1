//! `orchestrator summary <run-dir>`: a `summary.json` rebuilt from what a
//! run wrote before its orchestrator died (`kill -9`, power loss). The
//! recorder flushes `trace.csv` after every step, so the trace holds every
//! step up to the kill; the verdict was never reached, so the outcome is
//! `interrupted: ...`, saying how far the trace goes and the recorder's
//! last words on the run (`why.txt`: who was stuck where, waiting for
//! what, or the verdict it had reached).

use std::path::Path;

use anyhow::{Context, Result, bail};
use model::scenario::Scenario;
use shared::outcome::Outcome;

use crate::summary::{AgentSummary, Summary};
use crate::trace::{self, TraceRow};

/// Rebuilds and writes `run_dir/summary.json`; refuses a run that has one.
pub fn rebuild(run_dir: &Path) -> Result<Summary> {
    let out = run_dir.join("summary.json");
    if out.exists() {
        bail!(
            "{}: the run has its summary already (its orchestrator reached a verdict)",
            out.display()
        );
    }
    let scenario_path = run_dir.join("scenario.toml");
    let scenario = Scenario::load(&scenario_path)?;
    let mut rows = Vec::new();
    // A kill in the middle of a write tears the last line: keep the rows
    // before it and say so.
    let torn = trace::read_with_roles(run_dir.join("trace.csv"), |row, _| {
        rows.push(row);
        Ok(())
    })
    .err();
    let summary = summarise(&scenario, &rows, torn.map(|e| e.to_string()), run_dir);
    std::fs::write(&out, serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("writing {}", out.display()))?;
    Ok(summary)
}

fn summarise(scenario: &Scenario, rows: &[TraceRow], torn: Option<String>, dir: &Path) -> Summary {
    let last = rows.last();
    let steps = last.map_or(0, |r| r.step + 1);
    let mut what = match last {
        Some(r) => format!("the orchestrator died; trace.csv ends at step {}", r.step),
        None => "the orchestrator died before trace.csv held a step".to_string(),
    };
    if let Some(e) = torn {
        what.push_str(&format!(" (then: {e})"));
    }
    // What the recorder said of the run as it went (`why.txt`).
    if let Ok(why) = std::fs::read_to_string(dir.join(crate::recorder::WHY_FILE)) {
        what.push_str(&format!("; the recorder's last word: {}", why.trim()));
    }
    Summary {
        scenario: scenario.name.clone(),
        outcome: Outcome::Interrupted(what),
        goals_reached: 0,
        steps,
        sim_time_s: last.map_or(0.0, |r| r.t),
        wall_time_s: 0.0,
        startup_s: 0.0,
        flight_wall_time_s: 0.0,
        wakeups: None,
        collisions: Vec::new(),
        min_separation_m: min_separation(rows),
        min_obstacle_clearance_m: None,
        agents: agents(scenario.vehicles.len(), rows),
        events: Vec::new(),
        assignment_disagreements: 0,
        discarded_beacons: 0,
        discarded_commands: 0,
        real_time: None,
        run_dir: dir.display().to_string(),
        prefix: String::new(),
        world_pid: 0,
    }
}

/// Each vehicle's last attribute and tracking errors, as the trace has them.
fn agents(n: usize, rows: &[TraceRow]) -> Vec<AgentSummary> {
    (0..n as u32)
        .map(|id| {
            let own: Vec<&TraceRow> = rows.iter().filter(|r| r.id == id).collect();
            AgentSummary {
                host: model::scenario::MAIN_HOST.to_string(),
                id,
                pid: 0,
                final_attribute: own.last().map_or(0, |r| r.attribute),
                max_tracking_error_m: own.iter().map(|r| r.tracking_error).fold(0.0, f64::max),
                final_tracking_error_m: own.last().map_or(0.0, |r| r.tracking_error),
                exit: "unknown (orchestrator died)".into(),
            }
        })
        .collect()
}

/// Smallest centre distance between two vehicles at one step.
fn min_separation(rows: &[TraceRow]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for step in rows.chunk_by(|a, b| a.step == b.step) {
        for (i, a) in step.iter().enumerate() {
            for b in &step[i + 1..] {
                let d = (0..3)
                    .map(|k| (a.pos()[k] - b.pos()[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                best = Some(best.map_or(d, |m| m.min(d)));
            }
        }
    }
    best
}
