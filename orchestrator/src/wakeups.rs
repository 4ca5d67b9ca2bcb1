//! How often the run's processes blocked and were woken during the flight:
//! their voluntary context switches (Linux `/proc/<pid>/status`), per
//! vehicle-step for the agents and per step for the world. A process that
//! waits for a message and is woken for it switches once; messaging that
//! wakes a process for nothing it can act on shows up here.

use serde::{Deserialize, Serialize};

/// Voluntary context switches of the world and of every agent, by pid
/// order of the run's processes (the world first).
#[derive(Debug, Clone)]
pub(crate) struct Switches(Vec<Option<u64>>);

/// Wake-ups per step over a flight (`summary.json`'s `wakeups`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wakeups {
    /// Per living agent per step, averaged over the agents.
    pub agent_per_step: f64,
    /// The world's, per step.
    pub world_per_step: f64,
}

fn voluntary(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("voluntary_ctxt_switches:"))
        .and_then(|v| v.trim().parse().ok())
}

impl Switches {
    /// Reads the counters of `pids` (the world's first) now.
    pub(crate) fn sample(pids: impl IntoIterator<Item = u32>) -> Self {
        Self(pids.into_iter().map(voluntary).collect())
    }

    /// The wake-ups from `self` to `later` over `steps` steps; agents that
    /// died in between (no later counter) are left out. None without
    /// `/proc` or steps.
    pub(crate) fn since(&self, later: &Switches, steps: u64) -> Option<Wakeups> {
        let deltas: Vec<Option<u64>> = self
            .0
            .iter()
            .zip(&later.0)
            .map(|(a, b)| Some(b.as_ref()?.saturating_sub(*a.as_ref()?)))
            .collect();
        let (world, agents) = deltas.split_first()?;
        let agents: Vec<u64> = agents.iter().flatten().copied().collect();
        if steps == 0 || agents.is_empty() {
            return None;
        }
        let steps = steps as f64;
        Some(Wakeups {
            agent_per_step: agents.iter().sum::<u64>() as f64 / agents.len() as f64 / steps,
            world_per_step: (*world)? as f64 / steps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wakeups_average_the_agents_that_lived_and_count_the_world_alone() {
        let before = Switches(vec![Some(10), Some(0), Some(5), Some(7)]);
        let after = Switches(vec![Some(110), Some(200), Some(205), None]);
        let w = before.since(&after, 100).unwrap();
        assert_eq!(w.world_per_step, 1.0);
        assert_eq!(w.agent_per_step, 2.0);
        assert!(before.since(&after, 0).is_none());
    }

    #[test]
    fn this_process_has_a_counter() {
        let s = Switches::sample([std::process::id()]);
        assert!(s.0[0].is_some());
    }
}
