//! Whether a run ended as the soak allows: completed, a named failure
//! without a collision, or interrupted when its orchestrator was killed.

use super::Fault;
use super::draw::SoakRun;

/// Whether `outcome` is one run `plan` may end with: completed, a named
/// failure without a collision (not a bare timeout, not a gap named
/// narrower than the drawn one by more than a beam spacing), or
/// interrupted when its orchestrator was killed.
pub(super) fn allowed(plan: &SoakRun, outcome: &str) -> bool {
    let collided = outcome.contains("collided") || outcome.contains("hit an obstacle");
    match outcome.split_once(": ") {
        _ if outcome == "completed" => true,
        Some(("completed, real time not kept", _)) => true,
        Some(("failed", why)) => {
            !why.is_empty() && !collided && !bare_timeout(outcome) && gap_true(plan, why)
        }
        Some(("interrupted", _)) => plan.fault == Fault::KillOrchestrator,
        _ => false,
    }
}

/// Whether the run completed (in real time kept or not).
pub(super) fn completed(outcome: &str) -> bool {
    outcome == "completed" || outcome.starts_with("completed, real time not kept")
}

/// `failed: timeout: 1 of 2 goals reached after 600 steps` and nothing
/// more: no word on who is stuck or why.
pub fn bare_timeout(outcome: &str) -> bool {
    outcome
        .strip_prefix("failed: timeout: ")
        .is_some_and(|rest| rest.ends_with(" steps") && !rest.contains(';'))
}

/// A LiDAR beam's spacing at its range (the default scanner: 4 m, 240°
/// over 684 beams), m: how far a measured gap may read narrower.
const BEAM_SPACING_M: f64 = 4.0 * (240.0 / 684.0) * std::f64::consts::PI / 180.0;

/// Whether a gap the reason names ("the gap ahead is 1.60 m") is, within a
/// beam spacing, no narrower than the one drawn.
fn gap_true(plan: &SoakRun, why: &str) -> bool {
    let named = why
        .split_once("the gap ahead is ")
        .and_then(|(_, rest)| rest.split_once(" m"))
        .and_then(|(x, _)| x.parse::<f64>().ok());
    match (named, plan.gap_m) {
        (Some(named), Some(drawn)) => named >= drawn - BEAM_SPACING_M,
        _ => true,
    }
}

#[cfg(test)]
mod tests {
    use super::super::scenario::SoakSwarm;
    use super::*;

    fn plan(gap_m: Option<f64>) -> SoakRun {
        SoakRun {
            swarm: SoakSwarm::Bundled("containment"),
            vehicles: 8,
            gap_m,
            heading_deg: 0.0,
            realtime: false,
            two_hosts: None,
            fault: Fault::DropBeacons,
            agent: 4,
            at_step: 79,
        }
    }

    #[test]
    fn a_bare_timeout_or_a_false_gap_is_not_allowed() {
        let p = plan(Some(2.56));
        assert!(!allowed(
            &p,
            "failed: timeout: 0 of 1 goals reached after 1500 steps"
        ));
        assert!(allowed(
            &p,
            "failed: timeout: 0 of 1 goals reached after 1500 steps; no whole beacon from vehicle 4 since step 79"
        ));
        let false_gap = "failed: agent 0 stopped the swarm at step 90: the gap ahead is 1.59 m, this formation needs 1.67 m";
        assert!(!allowed(&p, false_gap));
        assert!(allowed(&plan(Some(1.60)), false_gap));
        assert!(!allowed(&p, "interrupted: the orchestrator died"));
    }

    #[test]
    fn a_late_completion_is_allowed_and_counted_as_completed() {
        let late = "completed, real time not kept: simulated time ran at 0.89x the wall clock";
        assert!(allowed(&plan(None), late));
        assert!(completed(late));
        assert!(!completed("failed: agent 0 gave up"));
    }
}
