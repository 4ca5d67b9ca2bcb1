//! `summary.json`: what a run did, for people and for tests.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};
use shared::outcome::Outcome;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    /// `completed` or `failed: <reason>`.
    pub outcome: Outcome,
    pub goals_reached: u32,
    pub steps: u64,
    pub sim_time_s: f64,
    /// The whole run: processes started, flown and stopped, s.
    pub wall_time_s: f64,
    /// Start-up: from spawning the first process to the start command,
    /// once every process is ready, s.
    pub startup_s: f64,
    /// The flight alone: from the start command to the verdict, s.
    pub flight_wall_time_s: f64,
    /// How often the processes were woken during the flight (null where
    /// `/proc` is missing).
    #[serde(default)]
    pub wakeups: Option<crate::wakeups::Wakeups>,
    pub collisions: Vec<Collision>,
    /// Smallest centre-to-centre distance between two vehicles (null: one vehicle).
    pub min_separation_m: Option<f64>,
    /// Smallest surface-to-obstacle distance of a vehicle (null: no obstacles).
    pub min_obstacle_clearance_m: Option<f64>,
    pub agents: Vec<AgentSummary>,
    pub events: Vec<RunEvent>,
    /// Steps at which living agents disagreed on the attribute assignment.
    pub assignment_disagreements: u64,
    /// Beacons the agents discarded as unfit (non-finite, bad step, bad
    /// attribute), summed over agents.
    pub discarded_beacons: u64,
    /// Commands the world discarded as unfit.
    pub discarded_commands: u64,
    /// Real time: how late the ticks came and how old the commands flown
    /// were (null in lock-step).
    #[serde(default)]
    pub real_time: Option<crate::real_time::RealTime>,
    pub run_dir: String,
    pub prefix: String,
    pub world_pid: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AgentSummary {
    pub id: u32,
    /// The host its agent flew on (`main`: the one that ran `up`).
    #[serde(default = "main_host")]
    pub host: String,
    /// Its process id on that host (0: another host's, see its log there).
    pub pid: u32,
    pub final_attribute: u32,
    pub max_tracking_error_m: f64,
    pub final_tracking_error_m: f64,
    pub exit: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    pub step: u64,
    pub vehicle: u32,
    /// Another vehicle's id, or "obstacle".
    pub with: String,
}

/// One thing that happened, at the step it was decided.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEvent {
    pub step: u64,
    #[serde(flatten)]
    pub kind: EventKind,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    AttributeChange {
        /// id -> [old, new] for every vehicle whose attribute changed.
        #[serde(deserialize_with = "id_keys")]
        changes: BTreeMap<u32, [u32; 2]>,
        /// LOS only: containment has no single leader (and writes no
        /// `leader` key, which reads back as `None`).
        #[serde(flatten, deserialize_with = "takeover_if_leader_key")]
        takeover: Option<Takeover>,
        /// When the first vehicle whose attribute changed sent its command
        /// under the new assignment (CLOCK_MONOTONIC ns): the end of a
        /// take-over after a loss, for either method.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        replanned_command_sent_ns: Option<u64>,
    },
    FormationChange {
        from: String,
        to: String,
        by: u32,
    },
    GoalReached {
        goal: u32,
    },
    AgentLost {
        id: u32,
    },
    Collision {
        vehicle: u32,
        with: String,
    },
    /// A scheduled fault the orchestrator injected.
    Fault {
        agent: u32,
        fault: String,
    },
    /// Another host (or its bridge) fell silent beyond the lease: every
    /// vehicle flying there is lost.
    HostLost {
        host: String,
        vehicles: Vec<u32>,
    },
}

/// Who leads after an LOS attribute change (attribute 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Takeover {
    /// The new leader's id; `null` if no living vehicle has attribute 1.
    pub leader: Option<u32>,
    /// When the leader sent its first command under the new assignment
    /// (CLOCK_MONOTONIC ns): for take-over latency in real time; `null`
    /// without a leader or before it has sent one.
    pub leader_command_sent_ns: Option<u64>,
}

/// What `orchestrator up` prints when the run is over.
impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self;
        writeln!(f, "{}: {}", s.scenario, s.outcome)?;
        writeln!(
            f,
            "  {} goal(s) reached in {} steps ({:.2} s simulated, {:.2} s wall, {:.1}x real time)",
            s.goals_reached,
            s.steps,
            s.sim_time_s,
            s.wall_time_s,
            s.sim_time_s / s.wall_time_s.max(1e-9)
        )?;
        let metres = |x: Option<f64>| x.map_or("-".to_string(), |m| format!("{m:.3} m"));
        writeln!(
            f,
            "  collisions: {}   min separation: {}   min obstacle clearance: {}",
            s.collisions.len(),
            metres(s.min_separation_m),
            metres(s.min_obstacle_clearance_m)
        )?;
        for e in &s.events {
            if let EventKind::HostLost { host, vehicles } = &e.kind {
                writeln!(
                    f,
                    "  host {host} lost at step {}: vehicles {vehicles:?}",
                    e.step
                )?;
            }
        }
        for a in &s.agents {
            let on = if a.host == model::scenario::MAIN_HOST {
                String::new()
            } else {
                format!(" on host {}", a.host)
            };
            writeln!(
                f,
                "  agent {:>2}{on} (pid {:>7}): attribute {:>2}  max tracking error {:.3} m  final {:.3} m  [{}]",
                a.id,
                a.pid,
                a.final_attribute,
                a.max_tracking_error_m,
                a.final_tracking_error_m,
                a.exit
            )?;
        }
        writeln!(f, "  run directory: {}", s.run_dir)?;
        Ok(())
    }
}

/// JSON writes the ids as string keys; inside a tagged enum serde hands
/// them over as strings, so they are parsed here.
fn id_keys<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<u32, [u32; 2]>, D::Error> {
    BTreeMap::<String, [u32; 2]>::deserialize(d)?
        .into_iter()
        .map(|(id, v)| Ok((id.parse().map_err(serde::de::Error::custom)?, v)))
        .collect()
}

/// A [`Takeover`]'s keys as read: `Some(None)` for a key that is there
/// with `null`, `None` for one that is not.
#[derive(Deserialize)]
struct TakeoverKeys {
    #[serde(default, deserialize_with = "present")]
    leader: Option<Option<u32>>,
    #[serde(default, deserialize_with = "present")]
    leader_command_sent_ns: Option<Option<u64>>,
}

fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

/// The flattened takeover is there iff the event has a `leader` key, so a
/// summary reads back as it was written.
fn takeover_if_leader_key<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Takeover>, D::Error> {
    let keys = TakeoverKeys::deserialize(d)?;
    Ok(keys.leader.map(|leader| Takeover {
        leader,
        leader_command_sent_ns: keys.leader_command_sent_ns.flatten(),
    }))
}

fn main_host() -> String {
    model::scenario::MAIN_HOST.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_read_back_as_they_were_written() {
        let changes = BTreeMap::from([(0, [1, 2]), (4, [2, 1])]);
        let events = vec![
            RunEvent {
                step: 295,
                kind: EventKind::AttributeChange {
                    changes: changes.clone(),
                    takeover: Some(Takeover {
                        leader: Some(4),
                        leader_command_sent_ns: None,
                    }),
                    replanned_command_sent_ns: Some(77),
                },
            },
            RunEvent {
                step: 300,
                kind: EventKind::AttributeChange {
                    changes: changes.clone(),
                    takeover: Some(Takeover {
                        leader: None,
                        leader_command_sent_ns: None,
                    }),
                    replanned_command_sent_ns: None,
                },
            },
            RunEvent {
                step: 310,
                kind: EventKind::AttributeChange {
                    changes,
                    takeover: None,
                    replanned_command_sent_ns: Some(5),
                },
            },
            RunEvent {
                step: 39,
                kind: EventKind::FormationChange {
                    from: "spread".into(),
                    to: "line".into(),
                    by: 0,
                },
            },
        ];
        let text = serde_json::to_string(&events).unwrap();
        assert!(text.contains(r#""leader":4"#) && text.contains(r#""leader":null"#));
        let back: Vec<RunEvent> = serde_json::from_str(&text).unwrap();
        assert_eq!(back, events);
    }
}
