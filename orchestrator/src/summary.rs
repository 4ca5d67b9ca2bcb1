//! `summary.json`: what a run did, for people and for tests.

use std::collections::BTreeMap;

use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Deserializer, Serialize};
use shared::outcome::Outcome;

/// A run directory's `summary.json`, if the run left one: the one way
/// back from the file (plots, replay, the soak).
pub(crate) fn read(path: &Path) -> Result<Option<Summary>> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(Some(
            serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?,
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunEvent {
    pub step: u64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// Read back as written; an event of a kind a later build added reads as
/// [`EventKind::Later`] (its kind and fields), so an older `plot` still
/// draws a newer run. A known kind with bad fields is still an error.
impl<'de> Deserialize<'de> for RunEvent {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = serde_json::Value::deserialize(d)?;
        let step = v
            .get("step")
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| D::Error::missing_field("step"))?;
        let kind = v
            .get("kind")
            .and_then(serde_json::Value::as_str)
            .ok_or_else(|| D::Error::missing_field("kind"))?;
        let kind = match EventKind::KNOWN.contains(&kind) {
            true => EventKind::deserialize(&v).map_err(D::Error::custom)?,
            false => EventKind::Later(LaterEvent::of(kind, &v)),
        };
        Ok(Self { step, kind })
    }
}

/// An event of a kind this build does not know: its kind and its fields.
#[derive(Debug, Clone, PartialEq)]
pub struct LaterEvent {
    pub kind: String,
    pub fields: BTreeMap<String, serde_json::Value>,
}

impl LaterEvent {
    fn of(kind: &str, event: &serde_json::Value) -> Self {
        let fields = event
            .as_object()
            .into_iter()
            .flatten()
            .filter(|(k, _)| *k != "step" && *k != "kind")
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        Self {
            kind: kind.to_string(),
            fields,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// Read back only, never written ([`RunEvent`]'s reading).
    #[serde(skip)]
    Later(LaterEvent),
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

impl EventKind {
    /// The kinds this build writes, as `summary.json` names them.
    const KNOWN: [&'static str; 7] = [
        "attribute_change",
        "formation_change",
        "goal_reached",
        "agent_lost",
        "collision",
        "fault",
        "host_lost",
    ];

    /// Its name in `summary.json` (`kind`).
    pub fn name(&self) -> &str {
        match self {
            Self::Later(e) => &e.kind,
            Self::AttributeChange { .. } => "attribute_change",
            Self::FormationChange { .. } => "formation_change",
            Self::GoalReached { .. } => "goal_reached",
            Self::AgentLost { .. } => "agent_lost",
            Self::Collision { .. } => "collision",
            Self::Fault { .. } => "fault",
            Self::HostLost { .. } => "host_lost",
        }
    }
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

    #[test]
    fn a_later_kind_reads_with_its_fields_and_a_bad_known_one_is_refused() {
        let later: RunEvent =
            serde_json::from_str(r#"{"step": 3, "kind": "gust", "speed": 2.5}"#).unwrap();
        let EventKind::Later(e) = &later.kind else {
            panic!("{later:?}");
        };
        assert_eq!((later.step, e.kind.as_str()), (3, "gust"));
        assert_eq!(e.fields["speed"], 2.5);
        let bad = serde_json::from_str::<RunEvent>(r#"{"step": 3, "kind": "goal_reached"}"#);
        assert!(
            bad.unwrap_err().to_string().contains("goal"),
            "a missing field is named"
        );
    }

    #[test]
    fn every_kind_is_named_as_it_is_written() {
        let kinds = [
            EventKind::GoalReached { goal: 0 },
            EventKind::AgentLost { id: 1 },
            EventKind::Collision {
                vehicle: 1,
                with: "obstacle".into(),
            },
            EventKind::Fault {
                agent: 1,
                fault: "kill".into(),
            },
            EventKind::HostLost {
                host: "b".into(),
                vehicles: vec![1],
            },
            EventKind::FormationChange {
                from: "a".into(),
                to: "b".into(),
                by: 0,
            },
            EventKind::AttributeChange {
                changes: BTreeMap::new(),
                takeover: None,
                replanned_command_sent_ns: None,
            },
        ];
        assert_eq!(kinds.len(), EventKind::KNOWN.len());
        for kind in kinds {
            let json = serde_json::to_value(RunEvent {
                step: 0,
                kind: kind.clone(),
            })
            .unwrap();
            assert_eq!(json["kind"], kind.name());
            assert!(EventKind::KNOWN.contains(&kind.name()));
        }
    }
}
