//! Scheduled faults (`[[faults]]` in a scenario), so a test can kill, stall
//! or degrade an agent reproducibly.
//!
//! Who injects what: the orchestrator kills (SIGKILL) and stalls
//! (SIGSTOP/SIGCONT) agent processes when the recorder sees the step; the
//! agent's own radio drops or corrupts its outgoing beacons (a channel
//! fault, simulated where the channel is).

use serde::Deserialize;

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// SIGKILL the agent's process.
    Kill,
    /// Freeze the agent's process for `ms` milliseconds.
    Stall { ms: u64 },
    /// Lose `percent` % of the agent's beacons from then on.
    DropBeacons { percent: f64 },
    /// Corrupt (NaN position) `percent` % of the agent's beacons from then on.
    CorruptBeacons { percent: f64 },
}

/// The `kind` key of a fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KindName {
    Kill,
    Stall,
    DropBeacons,
    CorruptBeacons,
}

/// One scheduled fault, as written: `{ agent = 0, at_step = 60, kind = "kill" }`,
/// `kind = "stall", ms = 300`, `kind = "drop-beacons", percent = 25.0`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// The vehicle id (index in the scenario's vehicle list).
    pub agent: u32,
    /// The step at which it happens (after the agent answered that step).
    pub at_step: u64,
    pub kind: KindName,
    /// Stall length, ms (`stall` only).
    pub ms: Option<u64>,
    /// Share of beacons hit, % (`drop-beacons`, `corrupt-beacons`).
    pub percent: Option<f64>,
}

impl FaultSpec {
    /// What the fault does; `None` if its parameters do not fit its kind.
    pub fn kind(&self) -> Option<FaultKind> {
        Some(match (self.kind, self.ms, self.percent) {
            (KindName::Kill, None, None) => FaultKind::Kill,
            (KindName::Stall, Some(ms), None) => FaultKind::Stall { ms },
            (KindName::DropBeacons, None, Some(percent)) => FaultKind::DropBeacons { percent },
            (KindName::CorruptBeacons, None, Some(percent)) => {
                FaultKind::CorruptBeacons { percent }
            }
            _ => return None,
        })
    }

    /// Whether the orchestrator injects it (as opposed to the agent's radio).
    pub fn is_process_fault(&self) -> bool {
        matches!(self.kind, KindName::Kill | KindName::Stall)
    }

    /// The problem with this fault in a swarm of `vehicles`, if any.
    pub fn problem(&self, vehicles: usize) -> Option<String> {
        if self.agent as usize >= vehicles {
            return Some(format!(
                "agent {} does not exist (vehicles 0..{vehicles})",
                self.agent
            ));
        }
        match self.kind() {
            None => Some(format!(
                "kind {:?} takes {}",
                self.kind,
                match self.kind {
                    KindName::Kill => "no `ms` or `percent`",
                    KindName::Stall => "`ms` only",
                    _ => "`percent` only",
                }
            )),
            Some(FaultKind::DropBeacons { percent } | FaultKind::CorruptBeacons { percent })
                if !(0.0..=100.0).contains(&percent) =>
            {
                Some(format!("percent must be 0..=100, got {percent}"))
            }
            _ => None,
        }
    }
}

/// Whether beacon `step` of `agent` is hit by a `percent` % channel fault:
/// a hash of (seed, agent, step), the same in every process and every run.
pub fn channel_hits(seed: u64, agent: u32, step: u64, percent: f64) -> bool {
    // SplitMix64 of the three: cheap, well mixed, dependency-free.
    let mut z = seed
        ^ (agent as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ step.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z % 10_000) as f64 / 100.0 < percent
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_hits_about_the_asked_share_and_is_repeatable() {
        let hits = (0..10_000).filter(|&k| channel_hits(7, 3, k, 30.0)).count();
        assert!((2_700..3_300).contains(&hits), "{hits}");
        assert_eq!(channel_hits(7, 3, 42, 30.0), channel_hits(7, 3, 42, 30.0));
        assert!(!(0..1000).any(|k| channel_hits(7, 3, k, 0.0)));
        assert!((0..1000).all(|k| channel_hits(7, 3, k, 100.0)));
    }

    #[test]
    fn faults_parse_from_toml() {
        #[derive(Deserialize)]
        struct F {
            faults: Vec<FaultSpec>,
        }
        let f: F = toml::from_str(
            r#"
faults = [
  { agent = 0, at_step = 60, kind = "kill" },
  { agent = 2, at_step = 10, kind = "stall", ms = 300 },
  { agent = 1, at_step = 0, kind = "drop-beacons", percent = 25.0 },
]"#,
        )
        .unwrap();
        assert_eq!(f.faults[0].kind(), Some(FaultKind::Kill));
        assert_eq!(f.faults[1].kind(), Some(FaultKind::Stall { ms: 300 }));
        assert!(f.faults[0].is_process_fault() && !f.faults[2].is_process_fault());
        assert!(f.faults[2].problem(3).is_none());
        assert!(f.faults[2].problem(1).is_some());
        let wrong = FaultSpec {
            ms: Some(3),
            ..f.faults[0]
        };
        assert!(wrong.problem(3).unwrap().contains("no `ms`"));
    }
}
