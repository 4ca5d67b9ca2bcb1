//! A run directory as a [`PlotInput`]: `trace.csv` for the rows,
//! `scenario.toml` for obstacles, goals, radius, Δt and who is a leader,
//! `summary.json` (if there) for the outcome and the events.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use model::scenario::{self, Scenario};
use serde_json::Value;

use crate::plot::{EventLabel, Obstacle, PlotInput, Role, read_trace_csv, render};
use crate::summary::{self, EventKind, LaterEvent, Summary};

/// Writes `top.png`, `tracking_error.png`, `leader_velocity.png` and
/// `separation.png` into `dir`; returns their paths.
pub fn plot_run(dir: &Path) -> Result<Vec<PathBuf>> {
    let input = load(dir)?;
    render(&input, dir).with_context(|| format!("plotting {}", dir.display()))
}

/// Reads the run directory `dir`.
pub fn load(dir: &Path) -> Result<PlotInput> {
    let scenario_path = dir.join("scenario.toml");
    let scenario = Scenario::load(&scenario_path)
        .with_context(|| format!("{} is not a run directory", dir.display()))?;
    let summary = summary::read(&dir.join("summary.json"))?;
    let roles = roles(&scenario);
    let rows = read_trace_csv(dir.join("trace.csv"), &roles)?;
    let outcome = summary.as_ref().map(|s| s.outcome.to_string());
    let los = scenario.method.traits().leads_by_attribute;
    let events = summary.as_ref().map(|s| events(s, los)).unwrap_or_default();
    Ok(PlotInput {
        title: match outcome {
            Some(o) => format!("{} ({o})", scenario.name),
            None => scenario.name.clone(),
        },
        obstacles: scenario
            .obstacles
            .iter()
            .map(|o| footprint(o.get_ref()))
            .collect(),
        goals: scenario.goal_list().to_vec(),
        collision_radius: scenario.collision_radius,
        rows,
        gone: summary.as_ref().map(gone).unwrap_or_default(),
        events,
        dt: scenario.dt,
    })
}

/// Who is a leader, at a step ([`Scenario::leadership`]).
pub fn roles(scenario: &Scenario) -> impl Fn(u32, u32) -> Role + use<> {
    let leadership = scenario.leadership();
    move |id: u32, attribute: u32| match leadership.leads(id, attribute) {
        true => Role::Leader,
        false => Role::Follower,
    }
}

/// The box as the scenario gives it, yaw and all.
fn footprint(o: &scenario::ObstacleSpec) -> Obstacle {
    Obstacle {
        min: o.min,
        max: o.max,
        yaw_deg: o.yaw_deg,
    }
}

/// Who stopped flying, from `summary.json`'s events: a lost agent from the
/// step it was lost at, a vehicle that hit something from that step (the
/// world stops a crashed body where it hit).
fn gone(summary: &Summary) -> BTreeMap<u32, u64> {
    let mut out = BTreeMap::new();
    for e in &summary.events {
        let id = match e.kind {
            EventKind::AgentLost { id } => id,
            EventKind::Collision { vehicle, .. } => vehicle,
            _ => continue,
        };
        out.entry(id)
            .and_modify(|s: &mut u64| *s = (*s).min(e.step))
            .or_insert(e.step);
    }
    out
}

/// `summary.json`'s events with a short label each (`los`: the run's
/// attribute 1 is its leader); one of a kind this build does not know (a
/// later kind) is labelled with its kind and fields.
pub fn events(summary: &Summary, los: bool) -> Vec<EventLabel> {
    summary
        .events
        .iter()
        .map(|e| EventLabel {
            step: e.step,
            kind: e.kind.name().to_string(),
            label: label(&e.kind, los),
        })
        .collect()
}

fn label(kind: &EventKind, los: bool) -> String {
    match kind {
        EventKind::Later(e) => later_label(e),
        EventKind::FormationChange { from, to, .. } => format!("{from} -> {to}"),
        EventKind::AttributeChange {
            changes, takeover, ..
        } => {
            let n = changes.len();
            match takeover.as_ref().and_then(|t| t.leader) {
                Some(l) if los => format!("leader → vehicle {l}, {n} re-numbered"),
                _ => format!("{n} attributes changed"),
            }
        }
        EventKind::GoalReached { goal } => format!("goal {goal} reached"),
        EventKind::AgentLost { id } => format!("vehicle {id} lost"),
        EventKind::Collision { vehicle, with } if with == "obstacle" => {
            format!("vehicle {vehicle} hit an obstacle")
        }
        EventKind::Collision { vehicle, with } => format!("vehicle {vehicle} hit vehicle {with}"),
        EventKind::Fault { agent, fault } => format!("fault: agent {agent}, fault {fault}"),
        EventKind::HostLost { host, vehicles } => {
            format!("host {host} lost: vehicles {vehicles:?}")
        }
    }
}

/// A kind added after this build: the kind and its fields.
fn later_label(e: &LaterEvent) -> String {
    let value = |v: &Value| match v {
        Value::Null => "none".to_string(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let fields: Vec<String> = e
        .fields
        .iter()
        .map(|(k, v)| format!("{k} {}", value(v)))
        .collect();
    let name = e.kind.replace('_', " ");
    if fields.is_empty() {
        name
    } else {
        format!("{name}: {}", fields.join(", "))
    }
}
