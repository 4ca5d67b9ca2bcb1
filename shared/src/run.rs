//! A run's name on this machine: the iceoryx2 `global.prefix` that keeps
//! its services and nodes apart from every other run's.
//!
//! A prefix is `swarmpass_<orchestrator pid>_`; the orchestrator's latency
//! baseline (`up --profile`) uses `swarmpass_<pid>_baseline_`. Every
//! process that builds or reads a prefix goes through these functions.

/// A joined host's run directory keeps the step that host flies in this
/// file (written by its bridge from the states it relays, read by
/// `orchestrator join` for `orchestrator ls` there).
pub const JOINED_STEP_FILE: &str = "step";

/// What every prefix starts with.
pub const PREFIX_START: &str = "swarmpass_";

/// The prefix of the run whose orchestrator is `pid`.
pub fn prefix(pid: u32) -> String {
    format!("{PREFIX_START}{pid}_")
}

/// The prefix of that orchestrator's latency baseline ping-pong.
pub fn baseline_prefix(pid: u32) -> String {
    format!("{}baseline_", prefix(pid))
}

/// The orchestrator pid a file or service name of some run begins with.
pub fn orchestrator_of(name: &str) -> Option<u32> {
    let rest = name.strip_prefix(PREFIX_START)?;
    rest.split('_').next()?.parse().ok()
}

/// The build of a host's swarm, as the join handshake compares it: the
/// FNV-1a digest of its `agent` binary. Containment's lock-step agreement
/// needs every agent to do the same floating-point operations; the same
/// binary does.
pub fn build_id(agent_binary: &std::path::Path) -> std::io::Result<u64> {
    std::fs::read(agent_binary).map(|b| crate::digest::bytes(&b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prefix_names_its_orchestrator_and_so_does_its_baseline() {
        assert_eq!(prefix(42), "swarmpass_42_");
        assert_eq!(orchestrator_of(&prefix(42)), Some(42));
        assert_eq!(orchestrator_of(&baseline_prefix(42)), Some(42));
        assert_eq!(
            orchestrator_of("swarmpass_42_node.0_10_0.global_mgmt"),
            Some(42)
        );
        assert_eq!(orchestrator_of("iox2_other"), None);
        assert_eq!(orchestrator_of("swarmpass_x_"), None);
    }
}
