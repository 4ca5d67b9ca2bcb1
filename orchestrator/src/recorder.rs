//! Turns telemetry and beacons into `trace.csv`, events and the verdict.
//!
//! The row of step k joins the world's record of step k (position, command)
//! with each agent's beacon of step k+1, which carries what it decided at
//! step k (attribute, formation, tracking error, flags). So step k is written
//! when telemetry k+1 arrives: by then every beacon k+1 is out.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;
use model::fault::FaultSpec;
use model::scenario::MethodTraits;
use shared::msg::{self, Beacon, BeaconFlags, Contact, RecordFlags, VehicleRecord};

use shared::outcome::Outcome;

use crate::ground::Frame;
use crate::reason::{self, Seen, Vigil};
use crate::summary::{Collision, EventKind, RunEvent, Takeover};
use crate::trace::{self, TraceRow};

#[derive(Default, Clone)]
struct AgentTrack {
    beacons: BTreeMap<u64, Beacon>,
    used: Option<Beacon>,
    max_error: f64,
    final_error: f64,
    live: bool,
    /// The vehicle is down (crashed, or its agent lost).
    down: bool,
    collided: bool,
    /// What is known to say whether it is stuck.
    vigil: Vigil,
}

pub struct Recorder {
    /// The method the swarm flies, as the recorder sees it: what "the
    /// leader" means, what a stuck run's words name.
    method: MethodTraits,
    formations: Vec<String>,
    max_steps: u64,
    goal_count: u32,
    pending: Option<Frame>,
    agents: Vec<AgentTrack>,
    trace: csv::Writer<std::fs::File>,
    pub events: Vec<RunEvent>,
    pub collisions: Vec<Collision>,
    pub min_separation: f64,
    pub min_clearance: f64,
    pub disagreements: u64,
    /// Commands the world discarded, as its latest telemetry says.
    pub bad_commands: u64,
    pub goals_reached: u32,
    pub last_step: u64,
    pub last_t: f64,
    pub verdict: Option<(u64, Outcome)>,
    /// The scenario's channel faults (drop, corrupt): named in a failure
    /// they preceded. The orchestrator's own are in `events`.
    channel_faults: Vec<FaultSpec>,
    /// The run's `logs/`, where a failed method's words are.
    logs: std::path::PathBuf,
    /// `why.txt` in the run directory, and what it says now.
    why_path: std::path::PathBuf,
    why: String,
}

/// What the recorder would say of the run if it ended now, kept in the
/// run directory (`why.txt`) so that `orchestrator summary` of a run whose
/// orchestrator died gives the same words.
pub const WHY_FILE: &str = "why.txt";

impl Recorder {
    pub fn new(
        run_dir: &Path,
        method: MethodTraits,
        vehicles: usize,
        formations: Vec<String>,
        max_steps: u64,
        goal_count: u32,
    ) -> Result<Self> {
        // The header is written here, not by `serialize`, so that a run
        // with no rows still has one.
        let mut trace = csv::WriterBuilder::new()
            .has_headers(false)
            .from_path(run_dir.join("trace.csv"))?;
        trace.write_record(trace::columns())?;
        Ok(Self {
            method,
            formations,
            max_steps,
            goal_count,
            pending: None,
            agents: vec![
                AgentTrack {
                    live: true,
                    ..Default::default()
                };
                vehicles
            ],
            trace,
            events: Vec::new(),
            collisions: Vec::new(),
            min_separation: f64::INFINITY,
            min_clearance: f64::INFINITY,
            disagreements: 0,
            bad_commands: 0,
            goals_reached: 0,
            last_step: 0,
            last_t: 0.0,
            verdict: None,
            channel_faults: Vec::new(),
            logs: run_dir.join("logs"),
            why_path: run_dir.join(WHY_FILE),
            why: String::new(),
        })
    }

    /// The scenario's channel faults, for the words of a failure.
    pub fn with_channel_faults(mut self, faults: Vec<FaultSpec>) -> Self {
        self.channel_faults = faults;
        self
    }

    pub fn beacon(&mut self, b: Beacon) {
        if let Some(a) = self.agents.get_mut(b.id as usize) {
            a.vigil.beacon(&b);
            a.beacons.insert(b.stamp.step, b);
        }
    }

    /// Takes in telemetry of step k; writes step k−1. Returns the last step
    /// fully stored, if any.
    pub fn frame(&mut self, f: Frame) -> Result<Option<u64>> {
        let k = f.header.stamp.step;
        self.bad_commands = f.header.bad_commands as u64;
        let done = match self.pending.take() {
            Some(prev) if self.verdict.is_none() => {
                self.store(&prev, k)?;
                Some(prev.header.stamp.step)
            }
            _ => None,
        };
        self.pending = Some(f);
        Ok(done)
    }

    fn formation_name(&self, i: u32) -> String {
        self.formations
            .get(i as usize)
            .cloned()
            .unwrap_or_else(|| format!("#{i}"))
    }

    /// Writes the rows of `frame` (step k) using beacons up to `next` (k+1).
    fn store(&mut self, frame: &Frame, next: u64) -> Result<()> {
        let k = frame.header.stamp.step;
        let previous: Vec<Option<Beacon>> = self.agents.iter().map(|a| a.used).collect();
        for a in &mut self.agents {
            a.used = a
                .beacons
                .range(..=next)
                .next_back()
                .map(|(_, b)| *b)
                .or(a.used);
            a.beacons = a.beacons.split_off(&next.saturating_sub(1));
        }
        for r in &frame.records {
            self.row(k, frame.header.t, r)?;
        }
        // Out with every step: after a kill -9 of the orchestrator the
        // trace holds every step up to it (`orchestrator summary`).
        self.trace.flush()?;
        self.note_losses(k, &frame.records);
        self.note_collisions(k, &frame.records);
        self.note_decisions(k, &previous, &frame.records);
        self.note_geometry(&frame.records);
        self.last_step = k;
        self.last_t = frame.header.t;
        self.judge(k, &frame.records);
        self.note_why(k)
    }

    /// Rewrites `why.txt` when its words change: the verdict's once there
    /// is one, else who is stuck where, waiting for what.
    fn note_why(&mut self, k: u64) -> Result<()> {
        let why = match &self.verdict {
            Some((_, v)) => self.outcome(v).to_string(),
            None => {
                let stuck = reason::stuck(self.method, k, &self.seen());
                let words = match stuck.is_empty() {
                    true => "every vehicle still moving".to_string(),
                    false => stuck.join("; "),
                };
                format!("at step {k}: {}", self.with_fault(words, k))
            }
        };
        if why != self.why {
            let tmp = self.why_path.with_extension("tmp");
            std::fs::write(&tmp, &why)?;
            std::fs::rename(&tmp, &self.why_path)?;
            self.why = why;
        }
        Ok(())
    }

    /// Every vehicle still flying, as the recorder last knew it.
    fn seen(&self) -> Vec<Seen<'_>> {
        (0u32..)
            .zip(&self.agents)
            .filter(|(_, a)| a.live && !a.down)
            .map(|(id, a)| Seen {
                id,
                vigil: &a.vigil,
                beacon: a.used.as_ref(),
            })
            .collect()
    }

    fn row(&mut self, k: u64, t: f64, r: &VehicleRecord) -> Result<()> {
        let a = &mut self.agents[r.id as usize];
        let b = a.used.unwrap_or_default();
        if r.flags.contains(RecordFlags::LIVE) {
            a.max_error = a.max_error.max(b.tracking_error);
            a.final_error = b.tracking_error;
        }
        let formation = self.formation_name(b.formation);
        let [x, y, z] = r.position;
        let [vx, vy, vz] = r.velocity;
        let [cmd_x, cmd_y, cmd_z] = r.command;
        let [qw, qx, qy, qz] = r.attitude;
        let (roll, pitch, yaw) =
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz))
                .euler_angles();
        let [motor_1, motor_2, motor_3, motor_4] = r.motor_speeds;
        self.trace.serialize(TraceRow {
            step: k,
            t,
            id: r.id,
            attribute: b.attribute,
            formation,
            x,
            y,
            z,
            vx,
            vy,
            vz,
            cmd_x,
            cmd_y,
            cmd_z,
            tracking_error: b.tracking_error,
            roll,
            pitch,
            yaw,
            motor_1,
            motor_2,
            motor_3,
            motor_4,
        })?;
        Ok(())
    }

    fn note_losses(&mut self, k: u64, records: &[VehicleRecord]) {
        for r in records {
            let live = r.flags.contains(RecordFlags::LIVE);
            let a = &mut self.agents[r.id as usize];
            // A vehicle that is down is out of the mission even while its
            // agent still takes part in the lock-step: the survivors'
            // verdict never waits on it.
            a.down = r.flags.contains(RecordFlags::CRASHED);
            a.vigil.position(k, r.position);
            if a.live && !live {
                self.events.push(RunEvent {
                    step: k,
                    kind: EventKind::AgentLost { id: r.id },
                });
            }
            a.live = live;
        }
    }

    fn note_collisions(&mut self, k: u64, records: &[VehicleRecord]) {
        for (r, contact) in records.iter().filter_map(|r| Some((r, r.contact.get()?))) {
            let a = &mut self.agents[r.id as usize];
            if a.collided {
                continue;
            }
            a.collided = true;
            let with = match contact {
                Contact::Obstacle => "obstacle".to_string(),
                Contact::Vehicle(j) => j.to_string(),
            };
            self.collisions.push(Collision {
                step: k,
                vehicle: r.id,
                with: with.clone(),
            });
            self.events.push(RunEvent {
                step: k,
                kind: EventKind::Collision {
                    vehicle: r.id,
                    with,
                },
            });
        }
    }

    fn living_beacons(&self) -> impl Iterator<Item = &Beacon> {
        self.agents
            .iter()
            .filter(|a| a.live && !a.down)
            .filter_map(|a| a.used.as_ref())
    }

    /// Attribute, formation and goal changes decided at step k.
    fn note_decisions(&mut self, k: u64, previous: &[Option<Beacon>], records: &[VehicleRecord]) {
        let leader = self.los_leader();
        self.note_attribute_change(k, previous, leader, records);
        self.note_disagreement();
        if let Some(leader) = leader {
            self.note_formation_change(k, previous, leader);
        }
        self.note_goals(k);
    }

    /// LOS's leader, the vehicle with attribute 1. Containment has none:
    /// there attribute 1 is a follower and the leaders are the polygon's
    /// vertices.
    fn los_leader(&self) -> Option<Beacon> {
        if !self.method.leads_by_attribute {
            return None;
        }
        // A vehicle lost this step may still claim 1 in its last beacon:
        // the freshest claim is the leader's.
        self.living_beacons()
            .filter(|b| b.attribute == 1)
            .max_by_key(|b| b.stamp.step)
            .copied()
    }

    fn note_attribute_change(
        &mut self,
        k: u64,
        previous: &[Option<Beacon>],
        leader: Option<Beacon>,
        records: &[VehicleRecord],
    ) {
        let mut changes = BTreeMap::new();
        for (a, prev) in self.agents.iter().zip(previous) {
            if let (Some(now), Some(prev)) = (a.used, prev)
                && now.attribute != prev.attribute
                && prev.attribute != 0
                && now.stamp.step > prev.stamp.step
            {
                changes.insert(now.id, [prev.attribute, now.attribute]);
            }
        }
        if changes.is_empty() {
            return;
        }
        let takeover = self.method.leads_by_attribute.then(|| Takeover {
            leader: leader.map(|b| b.id),
            leader_command_sent_ns: leader
                .and_then(|b| records.iter().find(|r| r.id == b.id))
                .map(|r| r.command_sent_ns)
                .filter(|&ns| ns != 0),
        });
        let replanned_command_sent_ns = records
            .iter()
            .filter(|r| changes.contains_key(&r.id) && r.command_sent_ns != 0)
            .map(|r| r.command_sent_ns)
            .min();
        self.events.push(RunEvent {
            step: k,
            kind: EventKind::AttributeChange {
                changes,
                takeover,
                replanned_command_sent_ns,
            },
        });
    }

    /// Living agents that hold different attribute assignments.
    fn note_disagreement(&mut self) {
        let hashes: std::collections::BTreeSet<u64> = self
            .living_beacons()
            .filter(|b| b.attribute != 0)
            .map(|b| b.assignment_hash)
            .collect();
        if hashes.len() > 1 {
            self.disagreements += 1;
        }
    }

    /// The LOS leader flies a new formation (`by`: its id).
    fn note_formation_change(&mut self, k: u64, previous: &[Option<Beacon>], leader: Beacon) {
        if let Some(prev) = previous[leader.id as usize].filter(|p| p.attribute == 1)
            && prev.formation != leader.formation
        {
            self.events.push(RunEvent {
                step: k,
                kind: EventKind::FormationChange {
                    from: self.formation_name(prev.formation),
                    to: self.formation_name(leader.formation),
                    by: leader.id,
                },
            });
        }
    }

    fn note_goals(&mut self, k: u64) {
        let reached = self
            .living_beacons()
            .map(|b| b.goal_index)
            .max()
            .unwrap_or(0);
        while self.goals_reached < reached {
            self.goals_reached += 1;
            self.events.push(RunEvent {
                step: k,
                kind: EventKind::GoalReached {
                    goal: self.goals_reached - 1,
                },
            });
        }
    }

    fn note_geometry(&mut self, records: &[VehicleRecord]) {
        let present: Vec<&VehicleRecord> = records
            .iter()
            .filter(|r| !r.flags.contains(RecordFlags::CRASHED))
            .collect();
        for (i, a) in present.iter().enumerate() {
            self.min_clearance = self.min_clearance.min(a.obstacle_clearance);
            for b in &present[i + 1..] {
                let d = (msg::v3(a.position) - msg::v3(b.position)).norm();
                self.min_separation = self.min_separation.min(d);
            }
        }
    }

    fn judge(&mut self, k: u64, records: &[VehicleRecord]) {
        if self.verdict.is_some() {
            return;
        }
        let living: Vec<&Beacon> = self.living_beacons().collect();
        let any_live = records.iter().any(|r| r.flags.contains(RecordFlags::LIVE));
        let any_flying = self.agents.iter().any(|a| a.live && !a.down);
        let verdict = if !any_live {
            Some(Outcome::Failed("every agent was lost".into()))
        } else if !any_flying {
            Some(Outcome::Failed("every vehicle is down".into()))
        } else if let Some(b) = living
            .iter()
            .find(|b| b.flags.contains(BeaconFlags::FAILED))
        {
            Some(Outcome::Failed(
                self.with_fault(reason::give_up_in(b, &self.logs), k),
            ))
        } else if !living.is_empty()
            && living.iter().all(|b| b.flags.contains(BeaconFlags::DONE))
            && self.goals_reached >= self.goal_count
        {
            Some(Outcome::Completed)
        } else if k + 1 >= self.max_steps {
            Some(Outcome::Failed(self.timeout(k)))
        } else {
            None
        };
        self.verdict = verdict.map(|v| (k, v));
    }

    /// `why`, and the fault that preceded step `k`, if one did.
    fn with_fault(&self, why: String, k: u64) -> String {
        match reason::fault_before(k, &self.channel_faults, &self.events) {
            Some(f) => format!("{why}, after {f}"),
            None => why,
        }
    }

    /// The words of a run that reached `max_steps` at step `k`: how far it
    /// got, who is stuck where waiting for what, and the fault before it.
    fn timeout(&self, k: u64) -> String {
        let stuck = reason::stuck(self.method, k, &self.seen());
        let mut why = format!(
            "timeout: {} of {} goals reached after {} steps",
            self.goals_reached, self.goal_count, self.max_steps
        );
        if stuck.is_empty() {
            why += "; every vehicle still moving: the mission needs more steps than max_steps";
        } else {
            why = format!("{why}; {}", stuck.join("; "));
        }
        self.with_fault(why, k)
    }

    /// The run's outcome as summary.json states it: `completed`, or
    /// `failed: <reason>`; a run with a collision fails, naming the first
    /// one (who, with whom, when) and the loss that preceded it.
    pub fn outcome(&self, verdict: &Outcome) -> Outcome {
        match (verdict, self.collision_note()) {
            (v, None) => v.clone(),
            (Outcome::Completed | Outcome::CompletedLate(_), Some(c)) => Outcome::Failed(c),
            (Outcome::Failed(why) | Outcome::Interrupted(why), Some(c)) => {
                Outcome::Failed(format!("{why}; {c}"))
            }
        }
    }

    /// "vehicles 5 and 6 collided at step 258, after agent 0 was lost at
    /// step 41 (and 1 more collision)".
    fn collision_note(&self) -> Option<String> {
        let first = self.collisions.first()?;
        let what = match first.with.parse::<u32>() {
            Ok(j) => format!("vehicles {} and {j} collided", first.vehicle),
            Err(_) => format!("vehicle {} hit an obstacle", first.vehicle),
        };
        let partner = |c: &Collision| {
            c.with == first.vehicle.to_string() && first.with == c.vehicle.to_string()
        };
        let more = self.collisions[1..]
            .iter()
            .filter(|c| !(c.step == first.step && partner(c)))
            .count();
        let loss = self.events.iter().rev().find_map(|e| match e.kind {
            EventKind::AgentLost { id } if e.step <= first.step => Some((id, e.step)),
            _ => None,
        });
        let mut note = format!("{what} at step {}", first.step);
        if let Some((id, step)) = loss {
            note += &format!(", after agent {id} was lost at step {step}");
        }
        if more > 0 {
            let s = if more == 1 { "" } else { "s" };
            note += &format!(" (and {more} more collision{s})");
        }
        Some(note)
    }

    /// Beacons discarded by all agents, from their latest beacons.
    pub fn discarded_beacons(&self) -> u64 {
        self.agents
            .iter()
            .filter_map(|a| a.used)
            .map(|b| b.discarded as u64)
            .sum()
    }

    pub fn agent_stats(&self, id: usize) -> (u32, f64, f64) {
        let a = &self.agents[id];
        (
            a.used.map_or(0, |b| b.attribute),
            a.max_error,
            a.final_error,
        )
    }

    pub fn flush(&mut self) -> Result<()> {
        self.trace.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::scenario::MethodKind;
    use shared::msg::{Stamp, TelemetryHeader};

    fn stamp(step: u64) -> Stamp {
        Stamp { step, sent_ns: 0 }
    }

    /// Step `step`'s telemetry: every vehicle live, vehicle i's command
    /// sent at 100 + i ns.
    fn frame(step: u64, vehicles: u32) -> Frame {
        let record = |id: u32| VehicleRecord {
            id,
            flags: RecordFlags::LIVE,
            contact: msg::ContactCode::default(),
            command_sent_ns: 100 + u64::from(id),
            ..Default::default()
        };
        Frame {
            header: TelemetryHeader {
                stamp: stamp(step),
                ..Default::default()
            },
            records: (0..vehicles).map(record).collect(),
        }
    }

    /// Vehicles 0 and 1 swap attributes 1 and 2 at step 2: the event.
    fn swap(method: MethodTraits) -> RunEvent {
        change_to(method, [2, 1])
    }

    /// Vehicles 0 and 1 hold attributes 1 and 2, then `after` from step 2.
    fn change_to(method: MethodTraits, after: [u32; 2]) -> RunEvent {
        let dir = tempfile::tempdir().unwrap();
        let mut rec = Recorder::new(dir.path(), method, 2, Vec::new(), 100, 1).unwrap();
        for (step, attributes) in [(0, [1, 2]), (1, [1, 2]), (2, after), (3, after)] {
            for (id, attribute) in (0..).zip(attributes) {
                rec.beacon(Beacon {
                    stamp: stamp(step),
                    id,
                    attribute,
                    ..Default::default()
                });
            }
            rec.frame(frame(step, 2)).unwrap();
        }
        let mut changes = rec
            .events
            .into_iter()
            .filter(|e| matches!(e.kind, EventKind::AttributeChange { .. }));
        let change = changes.next().expect("an attribute change");
        assert!(changes.next().is_none());
        change
    }

    #[test]
    fn los_attribute_change_names_the_vehicle_with_attribute_1() {
        let e = swap(MethodKind::Los.traits());
        let expected = Takeover {
            leader: Some(1),
            leader_command_sent_ns: Some(101),
        };
        assert!(
            matches!(&e.kind, EventKind::AttributeChange { takeover: Some(t), .. } if *t == expected),
            "{e:?}"
        );
        let json = serde_json::to_value(&e).unwrap();
        assert_eq!(json["leader"], 1);
        assert_eq!(json["leader_command_sent_ns"], 101);
    }

    #[test]
    fn los_attribute_change_without_attribute_1_writes_a_null_leader() {
        let e = change_to(MethodKind::Los.traits(), [2, 3]);
        let json = serde_json::to_value(&e).unwrap();
        assert!(json["leader"].is_null(), "{json}");
        assert!(json["leader_command_sent_ns"].is_null(), "{json}");
    }

    /// Vehicle 0 is lost at step 2, vehicles 1 and 2 collide at step 4 and
    /// vehicle 3 finishes the mission at step 6.
    #[test]
    fn a_run_with_a_crash_ends_when_the_survivors_are_done_and_names_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut rec =
            Recorder::new(dir.path(), MethodKind::Los.traits(), 4, Vec::new(), 1000, 1).unwrap();
        for step in 0..12 {
            let mut f = frame(step, 4);
            if step >= 2 {
                f.records[0].flags = RecordFlags::CRASHED;
            }
            if step >= 4 {
                for (i, j) in [(1, 2), (2, 1)] {
                    f.records[i].flags |= RecordFlags::CRASHED;
                    f.records[i].contact = (step == 4).then_some(Contact::Vehicle(j)).into();
                }
            }
            for id in 0..4 {
                let done = id == 3 && step >= 6;
                rec.beacon(Beacon {
                    stamp: stamp(step),
                    id,
                    attribute: id + 1,
                    goal_index: u32::from(done),
                    flags: if done {
                        BeaconFlags::DONE
                    } else {
                        BeaconFlags::empty()
                    },
                    ..Default::default()
                });
            }
            rec.frame(f).unwrap();
        }
        let (at, verdict) = rec.verdict.clone().expect("a verdict before max_steps");
        assert!(at <= 7, "verdict at step {at}");
        assert_eq!(
            rec.outcome(&verdict).to_string(),
            "failed: vehicles 1 and 2 collided at step 4, after agent 0 was lost at step 2"
        );
        let failed = Outcome::Failed("agent 3 gave up: fewer than 3 leaders are left".into());
        assert!(rec.outcome(&failed).to_string().starts_with("failed: agent 3 gave up: fewer than 3 leaders are left; vehicles 1 and 2 collided at step 4"));
    }

    #[test]
    fn a_run_whose_every_vehicle_is_down_fails_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let mut rec =
            Recorder::new(dir.path(), MethodKind::Los.traits(), 2, Vec::new(), 1000, 1).unwrap();
        for step in 0..6 {
            let mut f = frame(step, 2);
            if step >= 2 {
                f.records[0].flags |= RecordFlags::CRASHED;
                f.records[1].flags |= RecordFlags::CRASHED;
                f.records[0].contact = (step == 2).then_some(Contact::Vehicle(1)).into();
                f.records[1].contact = (step == 2).then_some(Contact::Vehicle(0)).into();
            }
            for id in 0..2 {
                rec.beacon(Beacon {
                    stamp: stamp(step),
                    id,
                    attribute: id + 1,
                    ..Default::default()
                });
            }
            rec.frame(f).unwrap();
        }
        let (at, verdict) = rec.verdict.clone().expect("a verdict");
        assert!(at <= 3, "verdict at step {at}");
        assert_eq!(
            rec.outcome(&verdict).to_string(),
            "failed: every vehicle is down; vehicles 0 and 1 collided at step 2"
        );
    }

    /// Vehicle 1 falls silent after step 3: at step 20 `why.txt` says so,
    /// for `orchestrator summary` of a run whose orchestrator dies there.
    #[test]
    fn why_txt_keeps_the_recorders_words_current() {
        let dir = tempfile::tempdir().unwrap();
        let mut rec =
            Recorder::new(dir.path(), MethodKind::Los.traits(), 2, Vec::new(), 1000, 1).unwrap();
        for step in 0..22 {
            for id in 0..2u32 {
                if id == 1 && step > 3 {
                    continue;
                }
                rec.beacon(Beacon {
                    stamp: stamp(step),
                    id,
                    attribute: id + 1,
                    ..Default::default()
                });
            }
            rec.frame(frame(step, 2)).unwrap();
        }
        let why = std::fs::read_to_string(dir.path().join(WHY_FILE)).unwrap();
        assert!(why.starts_with("at step 20: "), "{why}");
        assert!(
            why.contains("no whole beacon from vehicle 1 since step 3"),
            "{why}"
        );
    }

    #[test]
    fn containment_attribute_change_claims_no_leader() {
        // Attribute 1 is a follower there, not the leader.
        let e = swap(MethodKind::Containment.traits());
        let EventKind::AttributeChange {
            changes, takeover, ..
        } = &e.kind
        else {
            panic!("{e:?}");
        };
        assert_eq!(changes.get(&0), Some(&[1, 2]));
        assert_eq!(takeover, &None);
        let json = serde_json::to_value(&e).unwrap();
        assert!(json.get("leader").is_none(), "{json}");
        assert!(json.get("leader_command_sent_ns").is_none(), "{json}");
    }
}
