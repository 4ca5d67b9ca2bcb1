//! A swarm across hosts, the orchestrator's part: `up --listen` starts the
//! main host's bridge and waits for the hosts the scenario names; what the
//! bridge records of them (`<run dir>/hosts/<host>.joined`, `.lost`) is
//! read back here. The bridge itself (Zenoh) is its own binary, so Zenoh
//! stays out of this crate (ARCHITECTURE.md, "Hosts").

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Result, bail};
use model::scenario::Scenario;
use shared::clock::ClockMode;

use crate::launch::{self, Proc};
use crate::summary::{EventKind, RunEvent};
use shared::outcome::Outcome;

/// `up`'s options for a swarm across hosts.
#[derive(Debug, Clone, clap::Args)]
pub struct HostArgs {
    /// Zenoh endpoint the other hosts join (`orchestrator join`), e.g.
    /// tcp/10.0.0.1:7447; needed when the scenario puts vehicles on other
    /// hosts (`[[vehicles]] host`).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// How long `up` waits for every host to join, s.
    #[arg(long, default_value_t = shared::wire::JOIN_TIMEOUT_S, value_name = "S")]
    pub join_timeout: u64,
}

impl HostArgs {
    pub fn join_timeout(&self) -> Duration {
        Duration::from_secs(self.join_timeout)
    }
}

/// Refuses a scenario with remote hosts but nothing to join, and the reverse.
pub(crate) fn check(scenario: &Scenario, args: &HostArgs) -> Result<()> {
    let remote = scenario.remote_hosts();
    match (&args.listen, remote.is_empty()) {
        (None, false) => bail!(
            "{} puts vehicles on host(s) {}: give `--listen tcp/<ip>:<port>` for them to join",
            scenario.name,
            remote.join(", ")
        ),
        (Some(_), true) => bail!(
            "--listen, but {} puts every vehicle on the main host (`[[vehicles]] host`)",
            scenario.name
        ),
        _ => Ok(()),
    }
}

/// Where the bridge records the hosts.
pub(crate) fn hosts_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("hosts")
}

pub(crate) fn has_joined(run_dir: &Path, host: &str) -> bool {
    hosts_dir(run_dir).join(format!("{host}.joined")).exists()
}

/// The hosts the bridge found lost, sorted, each with the step the world
/// was at then (as far as the bridge knew).
pub(crate) fn lost(run_dir: &Path) -> Vec<(String, Option<u64>)> {
    let mut v: Vec<(String, Option<u64>)> = std::fs::read_dir(hosts_dir(run_dir))
        .map(|d| {
            d.flatten()
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    let host = name.strip_suffix(".lost")?.to_string();
                    let step = std::fs::read_to_string(e.path()).ok()?.trim().parse().ok();
                    Some((host, step))
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The first host (by name) whose bridge said the run stops: it was told to
/// end there (Ctrl-C or a signal), so the run ends everywhere.
pub(crate) fn stopped_by(run_dir: &Path) -> Option<String> {
    let mut hosts: Vec<String> = std::fs::read_dir(hosts_dir(run_dir))
        .ok()?
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            Some(name.strip_suffix(".stopped")?.to_string())
        })
        .collect();
    hosts.sort();
    hosts.into_iter().next()
}

/// The build id of the swarm in `bins` (its agent binary), as the bridges
/// compare it, in hexadecimal.
pub(crate) fn build_id(bins: &Path) -> Result<String> {
    let agent = bins.join("agent");
    let id = shared::run::build_id(&agent)
        .map_err(|e| anyhow::anyhow!("reading {}: {e}", agent.display()))?;
    Ok(format!("{id:016x}"))
}

/// What the main host's bridge is started with.
pub(crate) struct ServePlan<'a> {
    pub bins: &'a Path,
    pub dir: &'a Path,
    pub scenario: &'a Path,
    pub iox_config: &'a Path,
    pub prefix: &'a str,
    pub clock: ClockMode,
    pub listen: &'a str,
    /// `up --profile`: the bridge measures the remote hops.
    pub profile: bool,
}

/// Starts the main host's bridge (`bridge serve`).
pub(crate) fn spawn_bridge(p: &ServePlan) -> Result<Proc> {
    let clock = p.clock.name();
    let mut args: Vec<String> = vec![
        "serve".into(),
        "--listen".into(),
        p.listen.into(),
        "--scenario".into(),
        p.scenario.display().to_string(),
        "--iox-config".into(),
        p.iox_config.display().to_string(),
        "--prefix".into(),
        p.prefix.into(),
        "--clock".into(),
        clock.into(),
        "--build-id".into(),
        build_id(p.bins)?,
        "--dir".into(),
        p.dir.display().to_string(),
    ];
    if p.profile {
        args.push("--profile".into());
    }
    launch::spawn(
        "bridge",
        &p.bins.join("bridge"),
        &args,
        &p.dir.join("logs/bridge.log"),
    )
}

/// Fails naming every host of `scenario` that has not joined within
/// `timeout`.
pub(crate) fn all_joined(scenario: &Scenario, run_dir: &Path, timeout: Duration) -> Result<()> {
    let missing: Vec<String> = scenario
        .remote_hosts()
        .into_iter()
        .filter(|h| !has_joined(run_dir, h))
        .map(|host| {
            let ids: Vec<String> = scenario
                .vehicles_on(&host)
                .iter()
                .map(u32::to_string)
                .collect();
            format!(
                "host {host} has not joined within {timeout:?} (run `orchestrator join <endpoint> \
                 --host {host}` there; vehicles {} fly there)",
                ids.join(", ")
            )
        })
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        bail!("{}", missing.join("; "))
    }
}

/// The agents not ready yet, each with its host.
pub(crate) fn missing(scenario: &Scenario, agents_missing: &[u32]) -> Vec<String> {
    agents_missing
        .iter()
        .map(|&i| format!("agent-{i} (host {})", scenario.host_of(i)))
        .collect()
}

/// A failed verdict says which hosts were lost before it.
pub(crate) fn name_lost(verdict: Outcome, events: &[RunEvent]) -> Outcome {
    let lost: Vec<String> = events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::HostLost { host, .. } => {
                Some(format!("host {host} was lost at step {}", e.step))
            }
            _ => None,
        })
        .collect();
    match verdict {
        Outcome::Failed(why) if !lost.is_empty() => {
            Outcome::Failed(format!("{why}; {}", lost.join(", ")))
        }
        v => v,
    }
}
