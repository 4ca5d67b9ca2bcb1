//! `summary.json`: what a run did, for people and for tests.

use std::collections::BTreeMap;

use serde::Serialize;
use shared::outcome::Outcome;

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    /// `completed` or `failed: <reason>`.
    pub outcome: Outcome,
    pub goals_reached: u32,
    pub steps: u64,
    pub sim_time_s: f64,
    /// The whole run: processes started, flown and stopped, s.
    pub wall_time_s: f64,
    /// The flight alone: from the start command to the verdict, s.
    pub flight_wall_time_s: f64,
    pub collisions: Vec<Collision>,
    /// Smallest centre-to-centre distance between two vehicles (null: one vehicle).
    pub min_separation_m: Option<f64>,
    /// Smallest surface-to-obstacle distance of a vehicle (null: no obstacles).
    pub min_obstacle_clearance_m: Option<f64>,
    pub agents: Vec<AgentSummary>,
    pub events: Vec<Event>,
    /// Steps at which living agents disagreed on the attribute assignment.
    pub assignment_disagreements: u64,
    /// Beacons the agents discarded as unfit (non-finite, bad step, bad
    /// attribute), summed over agents.
    pub discarded_beacons: u64,
    /// Commands the world discarded as unfit.
    pub discarded_commands: u64,
    pub run_dir: String,
    pub prefix: String,
    pub world_pid: u32,
}

#[derive(Debug, Clone, Serialize)]
pub struct AgentSummary {
    pub id: u32,
    pub pid: u32,
    pub final_attribute: u32,
    pub max_tracking_error_m: f64,
    pub final_tracking_error_m: f64,
    pub exit: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Collision {
    pub step: u64,
    pub vehicle: u32,
    /// Another vehicle's id, or "obstacle".
    pub with: String,
}

/// One thing that happened, at the step it was decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    pub step: u64,
    #[serde(flatten)]
    pub kind: EventKind,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    AttributeChange {
        /// id -> [old, new] for every vehicle whose attribute changed.
        changes: BTreeMap<u32, [u32; 2]>,
        /// LOS only: containment has no single leader.
        #[serde(flatten)]
        takeover: Option<Takeover>,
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
}

/// Who leads after an LOS attribute change (attribute 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Takeover {
    /// The new leader's id; `null` if no living vehicle has attribute 1.
    pub leader: Option<u32>,
    /// When the leader sent its first command under the new assignment
    /// (CLOCK_MONOTONIC ns): for take-over latency in real time; `null`
    /// without a leader or before it has sent one.
    pub leader_command_sent_ns: Option<u64>,
}
