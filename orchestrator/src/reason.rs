//! Why a run failed, in words a user can act on: an agent's failure from
//! its beacon (who stopped the swarm, at which step, why, with the
//! numbers), the fault before it, and at `max_steps` who is stuck where,
//! waiting for what ([`Vigil`]).

use model::fault::{FaultKind, FaultSpec};
use model::scenario::MethodTraits;
use shared::msg::{self, Beacon, BeaconFlags, Failure};

use crate::summary::{EventKind, RunEvent};

/// A vehicle that moved less than this since a step has stood still, m.
const STILL_M: f64 = 0.1;
/// Steps without a whole beacon, or standing still, before it counts.
const STUCK_STEPS: u64 = 10;

/// Where agent `id` writes why its method failed ([`Failure::Method`]: a
/// Python method raised, returned what cannot be flown, or gave up), in
/// the run directory's `logs/`.
pub(crate) fn last_words_file(logs: &std::path::Path, id: u32) -> std::path::PathBuf {
    logs.join(format!("agent-{id}.why"))
}

/// What agent `b.id` says about why it gave up, from its beacon (sent at
/// `b.stamp.step`, the step after it decided) and, for a failed method,
/// its last words in `logs` ([`last_words_file`]).
pub(crate) fn give_up_in(b: &Beacon, logs: &std::path::Path) -> String {
    let words = std::fs::read_to_string(last_words_file(logs, b.id));
    match (Failure::from_code(b.failure), words) {
        (Some(Failure::Method), Ok(w)) if !w.trim().is_empty() => {
            format!("agent {}'s method {}", b.id, w.trim())
        }
        _ => give_up(b),
    }
}

/// What agent `b.id` says about why it gave up, from its beacon (sent at
/// `b.stamp.step`, the step after it decided).
pub(crate) fn give_up(b: &Beacon) -> String {
    let (who, step) = (b.id, b.stamp.step.saturating_sub(1));
    let stopped = format!("agent {who} stopped the swarm at step {step}");
    match Failure::from_code(b.failure) {
        Some(Failure::GapTooNarrow) if b.needed_m > 0.0 => format!(
            "{stopped}: the gap ahead is {:.2} m, this formation needs {:.2} m",
            b.gap_m, b.needed_m
        ),
        Some(Failure::GapTooNarrow) => format!(
            "{stopped}: the gap ahead is {:.2} m, narrower than the swarm can pass",
            b.gap_m
        ),
        Some(Failure::PathBlocked) => format!(
            "{stopped}: the path ahead stays blocked with the formation at its narrowest \
             safe width, and no gap of the {:.2} m it needs is in sight",
            b.needed_m
        ),
        Some(Failure::GapOffPath) => format!(
            "{stopped}: the gap ahead ({:.2} m) lies {:.2} m {} of the swarm's path, and \
             narrowing alone cannot pass it",
            b.gap_m,
            b.offset_m.abs(),
            if b.offset_m > 0.0 { "left" } else { "right" }
        ),
        Some(Failure::BlownOffTrack) => format!(
            "{stopped} short: the wind holds it {:.2} m off its track, more than its wall \
             margin, so the swarm cannot keep clear of the obstacles",
            b.offset_m
        ),
        Some(Failure::Method) => {
            format!("agent {who}'s method failed at step {step} (see logs/agent-{who}.log)")
        }
        Some(f) => format!("agent {who} gave up at step {step}: {}", f.describe()),
        None => format!("agent {who} gave up at step {step} (see its log)"),
    }
}

/// The last fault before `step`, in words: a scheduled channel fault of
/// the scenario, or one the orchestrator injected, or a host lost.
pub(crate) fn fault_before(
    step: u64,
    channel: &[FaultSpec],
    events: &[RunEvent],
) -> Option<String> {
    let channel = channel
        .iter()
        .filter(|f| f.at_step <= step)
        .filter_map(|f| {
            let (what, percent) = match f.kind()? {
                FaultKind::DropBeacons { percent } => ("drop-beacons", percent),
                FaultKind::CorruptBeacons { percent } => ("corrupt-beacons", percent),
                _ => return None,
            };
            let words = format!(
                "{what} {percent:.0} % on agent {} from step {}",
                f.agent, f.at_step
            );
            Some((f.at_step, words))
        });
    let injected = events
        .iter()
        .filter(|e| e.step <= step)
        .filter_map(|e| match &e.kind {
            EventKind::Fault { agent, fault } => Some((
                e.step,
                format!("{fault} of agent {agent} at step {}", e.step),
            )),
            EventKind::HostLost { host, vehicles } => Some((
                e.step,
                format!(
                    "host {host} lost at step {} (vehicles {vehicles:?})",
                    e.step
                ),
            )),
            _ => None,
        });
    channel
        .chain(injected)
        .max_by_key(|(at, _)| *at)
        .map(|(_, what)| what)
}

/// What the recorder keeps of one vehicle to say, at `max_steps`, whether
/// and how it is stuck.
#[derive(Debug, Clone, Default)]
pub(crate) struct Vigil {
    /// Step of its last beacon that came whole (not dropped, not unfit).
    last_whole: Option<u64>,
    /// Where it stood at `still_since`, and since when it has stayed
    /// within [`STILL_M`] of there.
    anchor: Option<[f64; 3]>,
    still_since: u64,
    /// Containment: the virtual leader in its beacons, and since when it
    /// has not moved.
    reference: [f64; 3],
    reference_since: u64,
}

impl Vigil {
    pub(crate) fn beacon(&mut self, b: &Beacon) {
        let step = b.stamp.step;
        if b.flags.contains(BeaconFlags::DROPPED) || !b.is_sane(u32::MAX) {
            return;
        }
        self.last_whole = Some(self.last_whole.map_or(step, |s| s.max(step)));
        if (msg::v3(b.reference) - msg::v3(self.reference)).norm() > 1e-6 {
            self.reference = b.reference;
            self.reference_since = step;
        }
    }

    pub(crate) fn position(&mut self, step: u64, p: [f64; 3]) {
        let moved = self
            .anchor
            .is_none_or(|a| (msg::v3(a) - msg::v3(p)).norm() > STILL_M);
        if moved {
            self.anchor = Some(p);
            self.still_since = step;
        }
    }
}

/// One living vehicle as the recorder last knew it.
pub(crate) struct Seen<'a> {
    pub id: u32,
    pub vigil: &'a Vigil,
    pub beacon: Option<&'a Beacon>,
}

/// Who is stuck where, waiting for what, at step `k`: the words after
/// "timeout: ..." (empty: nothing the recorder can name is stuck).
pub(crate) fn stuck(method: MethodTraits, k: u64, seen: &[Seen<'_>]) -> Vec<String> {
    let old = |s: u64| s + STUCK_STEPS <= k;
    let mut out = Vec::new();
    for s in seen {
        match s.vigil.last_whole {
            None => out.push(format!("no whole beacon from vehicle {} at all", s.id)),
            Some(w) if old(w) => out.push(format!(
                "no whole beacon from vehicle {} since step {w}",
                s.id
            )),
            _ => {}
        }
    }
    if method.virtual_leader {
        out.extend(virtual_leader(k, seen));
    } else if let Some(l) = seen
        .iter()
        .find(|s| s.beacon.is_some_and(|b| b.attribute == 1))
    {
        out.extend(los_leader(k, l));
    }
    let still: Vec<String> = seen
        .iter()
        .filter(|s| old(s.vigil.still_since))
        .map(|s| s.id.to_string())
        .collect();
    if !still.is_empty() {
        let since = seen.iter().map(|s| s.vigil.still_since).min().unwrap_or(0);
        out.push(format!(
            "vehicles {} have stood still (within {STILL_M} m) since step {since} or later",
            still.join(", ")
        ));
    }
    out
}

/// Containment: whether V holds, and what every agent says about it.
fn virtual_leader(k: u64, seen: &[Seen<'_>]) -> Option<String> {
    let since = seen
        .iter()
        .filter(|s| s.beacon.is_some())
        .map(|s| s.vigil.reference_since)
        .max()?;
    if since + STUCK_STEPS > k {
        return None;
    }
    let with = |flag: BeaconFlags, has: bool| -> Vec<String> {
        seen.iter()
            .filter(|s| s.beacon.is_some_and(|b| b.flags.contains(flag) == has))
            .map(|s| s.id.to_string())
            .collect()
    };
    let mut why = Vec::new();
    let incomplete = with(BeaconFlags::FORMATION_COMPLETE, false);
    if !incomplete.is_empty() {
        why.push(format!(
            "agents {} find the formation incomplete",
            incomplete.join(", ")
        ));
    }
    for s in seen {
        if let Some(b) = s
            .beacon
            .filter(|b| b.flags.contains(BeaconFlags::PATH_BLOCKED))
        {
            let gap = if b.gap_m.is_finite() {
                format!(" (gap measured {:.2} m, scale {:.2})", b.gap_m, b.scale)
            } else {
                format!(" (no gap measured, scale {:.2})", b.scale)
            };
            why.push(format!("agent {} finds the path ahead blocked{gap}", b.id));
        }
    }
    if why.is_empty() {
        why.push("every agent finds the formation complete and the path clear".into());
    }
    Some(format!(
        "the virtual leader has held since step {since}: {}",
        why.join("; ")
    ))
}

/// LOS: where the leader is and what it says.
fn los_leader(k: u64, l: &Seen<'_>) -> Option<String> {
    let b = l.beacon?;
    let mut what = Vec::new();
    for (flag, words) in [
        (BeaconFlags::HOLDING, "holding"),
        (BeaconFlags::AVOIDING, "yielding to another vehicle"),
        (BeaconFlags::OBSTACLE_SEEN, "seeing an obstacle"),
    ] {
        if b.flags.contains(flag) {
            what.push(words.to_string());
        }
    }
    if b.gap_m.is_finite() {
        what.push(format!("the gap ahead measured {:.2} m", b.gap_m));
    }
    let still = l.vigil.still_since + STUCK_STEPS <= k;
    if !still && what.is_empty() {
        return None;
    }
    let [x, y, _] = b.position;
    let standing = if still {
        format!(
            " has stood at ({x:.2}, {y:.2}) since step {}",
            l.vigil.still_since
        )
    } else {
        format!(" is at ({x:.2}, {y:.2})")
    };
    let tail = if what.is_empty() {
        String::new()
    } else {
        format!(", {}", what.join(", "))
    };
    Some(format!(
        "the leader, agent {},{standing} flying for goal {}{tail}",
        b.id, b.goal_index
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::fault::KindName;
    use shared::msg::Stamp;

    fn beacon(id: u32, step: u64) -> Beacon {
        Beacon {
            id,
            stamp: Stamp { step, sent_ns: 0 },
            ..Default::default()
        }
    }

    #[test]
    fn a_narrow_gap_refusal_carries_its_numbers_and_step() {
        let mut b = beacon(0, 213);
        b.failure = Failure::GapTooNarrow as u32;
        b.gap_m = 1.6;
        b.needed_m = 1.67;
        assert_eq!(
            give_up(&b),
            "agent 0 stopped the swarm at step 212: the gap ahead is 1.60 m, this formation needs 1.67 m"
        );
        b.failure = Failure::GapOffPath as u32;
        b.offset_m = -0.42;
        assert!(give_up(&b).contains("lies 0.42 m right of the swarm's path"));
        b.failure = Failure::BlownOffTrack as u32;
        b.offset_m = 0.61;
        assert!(
            give_up(&b).starts_with(
                "agent 0 stopped the swarm at step 212 short: the wind holds it 0.61 m off"
            ),
            "{}",
            give_up(&b)
        );
    }

    #[test]
    fn the_fault_before_is_the_latest_one() {
        let drop = FaultSpec {
            agent: 4,
            at_step: 79,
            kind: KindName::DropBeacons,
            ms: None,
            percent: Some(30.0),
        };
        let kill = RunEvent {
            step: 90,
            kind: EventKind::Fault {
                agent: 2,
                fault: "kill".into(),
            },
        };
        assert_eq!(fault_before(50, &[drop], std::slice::from_ref(&kill)), None);
        assert_eq!(
            fault_before(80, &[drop], std::slice::from_ref(&kill)).unwrap(),
            "drop-beacons 30 % on agent 4 from step 79"
        );
        assert_eq!(
            fault_before(95, &[drop], &[kill]).unwrap(),
            "kill of agent 2 at step 90"
        );
    }

    #[test]
    fn a_silent_vehicle_and_a_held_virtual_leader_are_named() {
        let mut quiet = Vigil::default();
        let mut talker = Vigil::default();
        for k in 0..100 {
            let mut b = beacon(1, k);
            b.reference = [(k.min(40)) as f64, 0.0, 2.0];
            talker.beacon(&b);
            talker.position(k, [k as f64, 0.0, 2.0]);
            if k < 79 {
                quiet.beacon(&beacon(4, k));
            }
            quiet.position(k, [k as f64, 1.0, 2.0]);
        }
        let last = beacon(1, 99);
        let seen = [
            Seen {
                id: 1,
                vigil: &talker,
                beacon: Some(&last),
            },
            Seen {
                id: 4,
                vigil: &quiet,
                beacon: None,
            },
        ];
        let words = stuck(model::scenario::MethodKind::Containment.traits(), 99, &seen).join("; ");
        assert!(
            words.contains("no whole beacon from vehicle 4 since step 78"),
            "{words}"
        );
        assert!(
            words.contains("the virtual leader has held since step 40"),
            "{words}"
        );
        assert!(
            words.contains("agents 1 find the formation incomplete"),
            "{words}"
        );
    }
}
