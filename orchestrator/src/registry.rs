//! Which runs are flying on this machine: one JSON file per run under
//! `/tmp/swarmpass-<uid>/runs/` (owner-only), written by its orchestrator, read by `ls` and
//! `kill`. A file whose orchestrator is dead is stale and removed.

use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AgentEntry {
    pub id: u32,
    pub pid: u32,
    /// Current attribute as its beacons say (0: not assigned yet).
    pub attribute: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunEntry {
    /// The run directory's name.
    pub run: String,
    pub run_dir: String,
    pub prefix: String,
    pub scenario: String,
    pub orchestrator_pid: u32,
    pub world_pid: u32,
    pub step: u64,
    pub agents: Vec<AgentEntry>,
}

/// This user's runs: another user's are neither listed nor readable.
fn dir() -> PathBuf {
    // SAFETY: getuid has no preconditions and cannot fail.
    let uid = unsafe { libc::getuid() };
    PathBuf::from(format!("/tmp/swarmpass-{uid}/runs"))
}

fn path_of(prefix: &str) -> PathBuf {
    dir().join(format!("{prefix}.json"))
}

fn alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks that the pid exists.
    unsafe { libc::kill(pid as i32, 0) == 0 }
}

impl RunEntry {
    /// Writes (or rewrites) this run's file atomically.
    pub fn publish(&self) -> Result<()> {
        let d = dir();
        if let Some(parent) = d.parent() {
            runtime::ipc::make_private_dir(parent)?;
        }
        runtime::ipc::make_private_dir(&d)?;
        let tmp = d.join(format!(".{}.tmp", self.prefix));
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(&tmp)?;
        std::io::Write::write_all(&mut file, &serde_json::to_vec_pretty(self)?)?;
        std::fs::rename(&tmp, path_of(&self.prefix))?;
        Ok(())
    }

    pub fn withdraw(&self) {
        let _ = std::fs::remove_file(path_of(&self.prefix));
    }

    /// Whether `key` names this run: its name, directory, prefix or
    /// orchestrator pid.
    fn matches(&self, key: &str) -> bool {
        key == self.run
            || key == self.run_dir
            || key == self.prefix
            || key == self.orchestrator_pid.to_string()
    }
}

/// Every run whose orchestrator is alive (stale files are removed).
pub fn list() -> Vec<RunEntry> {
    let Ok(entries) = std::fs::read_dir(dir()) else {
        return Vec::new();
    };
    let mut runs: Vec<RunEntry> = entries
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
        .filter_map(|e| {
            let run: RunEntry = serde_json::from_slice(&std::fs::read(e.path()).ok()?).ok()?;
            if alive(run.orchestrator_pid) {
                Some(run)
            } else {
                let _ = std::fs::remove_file(e.path());
                None
            }
        })
        .collect();
    runs.sort_by(|a, b| a.run.cmp(&b.run));
    runs
}

/// The running run named by `key`.
pub fn find(key: &str) -> Result<RunEntry> {
    let runs = list();
    let found: Vec<&RunEntry> = runs.iter().filter(|r| r.matches(key)).collect();
    match found.as_slice() {
        [one] => Ok((*one).clone()),
        [] => bail!(
            "no running run named {key:?} (running: {})",
            runs.iter()
                .map(|r| r.run.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        _ => bail!("{key:?} names several runs; use the prefix or the orchestrator pid"),
    }
}

/// `orchestrator ls`.
pub fn print(json: bool) -> Result<()> {
    let runs = list();
    if json {
        println!("{}", serde_json::to_string_pretty(&runs)?);
        return Ok(());
    }
    if runs.is_empty() {
        println!("no runs flying");
    }
    for r in &runs {
        println!(
            "{}  scenario {}  step {}  orchestrator pid {}  world pid {}  prefix {}",
            r.run, r.scenario, r.step, r.orchestrator_pid, r.world_pid, r.prefix
        );
        for a in &r.agents {
            let state = if alive(a.pid) { "" } else { "  (gone)" };
            println!(
                "  agent {:>3}  pid {:>7}  attribute {:>3}{state}",
                a.id, a.pid, a.attribute
            );
        }
    }
    Ok(())
}

/// `orchestrator kill <run> <agent>`: SIGKILL, as a crash would.
pub fn kill(run: &str, agent: u32) -> Result<()> {
    let r = find(run)?;
    let a = r
        .agents
        .iter()
        .find(|a| a.id == agent)
        .with_context(|| format!("run {} has no agent {agent}", r.run))?;
    // SAFETY: sending SIGKILL to a pid the run's registry names.
    if unsafe { libc::kill(a.pid as i32, libc::SIGKILL) } != 0 {
        bail!(
            "agent {agent} (pid {}) of {}: {}",
            a.pid,
            r.run,
            std::io::Error::last_os_error()
        );
    }
    println!("killed agent {agent} (pid {}) of {}", a.pid, r.run);
    Ok(())
}
