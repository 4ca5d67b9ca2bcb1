//! `orchestrator join <endpoint> --host <name>`: flies this host's part of a
//! swarm whose `up` runs on another machine. It starts this host's bridge,
//! which joins the main host (wire version and build checked there) and
//! receives the scenario; then this host's agents, under an iceoryx2 prefix
//! and step board of this host's own; and waits until they are done.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use model::scenario::{NeighbourGraph, Scenario};
use runtime::ipc::WAIT_SLICE;
use runtime::signal::Termination;

use crate::inject::Injector;
use crate::launch::{self, Proc};

/// `orchestrator join`'s arguments.
#[derive(Debug, clap::Args)]
pub struct JoinArgs {
    /// The main host's endpoint, as its `up --listen` gives it
    /// (`tcp/<ip>:<port>`).
    pub endpoint: String,
    /// This host's name: the scenario's `[[vehicles]] host`.
    #[arg(long)]
    pub host: String,
    /// Join a run of another build (containment then may disagree).
    #[arg(long)]
    pub allow_mixed_builds: bool,
    /// This host's run directory (default: `runs/join-<host>-<timestamp>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where the `agent` and `bridge` binaries are (default: beside this one).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// How long to wait for the main host to listen and answer, s.
    #[arg(long, default_value_t = shared::wire::JOIN_TIMEOUT_S, value_name = "S")]
    pub timeout: u64,
    /// Claim another wire version (to test the main host's refusal).
    #[arg(long, hide = true)]
    pub wire_version: Option<u16>,
}

/// Joins, flies this host's agents to the end; Ok once they all exited.
pub fn join(args: &JoinArgs, term: Termination) -> Result<()> {
    let bins = launch::bin_dir(args.bin_dir.as_deref())?;
    launch::check_binaries(&bins, &["agent", "bridge"])?;
    let dir = args.out.clone().unwrap_or_else(|| {
        let stamp = chrono::Local::now().format("%Y%m%d-%H%M%S%.3f");
        Path::new("runs").join(format!("join-{}-{stamp}", args.host))
    });
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("creating {}", dir.display()))?;
    crate::cleanup::stale_runs();
    let prefix = shared::run::prefix(std::process::id());
    let cfg = runtime::ipc::run_config(&prefix)?;
    let cfg_path = runtime::ipc::write_config(&cfg, &dir)?;
    let mut procs = vec![spawn_bridge(args, &bins, &dir, &prefix, &cfg_path)?];
    let clock = match await_bridge(&mut procs[0], &term) {
        Ok(clock) => clock,
        Err(e) => {
            launch::reap_all(&mut procs, Duration::from_secs(1));
            return Err(e);
        }
    };
    let scenario = match spawn_agents(args, &bins, &dir, (&cfg_path, &clock), &mut procs) {
        Ok(s) => s,
        Err(e) => {
            launch::reap_all(&mut procs, Duration::from_secs(1));
            return Err(e);
        }
    };
    eprintln!(
        "joined as host {}: agents {:?} flying ({})",
        args.host,
        scenario.vehicles_on(&args.host),
        dir.display()
    );
    let entry = registry_entry(args, &scenario, &dir, prefix, &procs);
    if let Err(e) = entry.publish() {
        tracing::warn!("run registry not written: {e:#}");
    }
    // This host's vehicles' kills and stalls: the scenario as the main
    // host flies it names them, this host's part injects them.
    let mine = scenario.vehicles_on(&args.host);
    let faults = scenario.faults.iter().map(|f| *f.get_ref());
    let injector = Injector::new(faults.filter(|f| mine.contains(&f.agent)));
    fly(&mut procs, &term, (entry.clone(), &dir), injector);
    entry.withdraw();
    Ok(())
}

/// Starts this host's agents (their scenario is the one the main host
/// sent); returns that scenario.
fn spawn_agents(
    args: &JoinArgs,
    bins: &Path,
    dir: &Path,
    (cfg_path, clock): (&Path, &str),
    procs: &mut Vec<Proc>,
) -> Result<Scenario> {
    let scenario = Scenario::load(&dir.join("scenario.toml"))?;
    let graph = NeighbourGraph::of(&scenario);
    let common = [
        "--scenario".to_string(),
        dir.join("scenario.toml").display().to_string(),
        "--iox-config".into(),
        cfg_path.display().to_string(),
        "--clock".into(),
        clock.to_string(),
    ];
    for id in scenario.vehicles_on(&args.host) {
        let row: Vec<String> = graph.neighbours(id).iter().map(u32::to_string).collect();
        let mut a = common.to_vec();
        a.extend([
            "--id".into(),
            id.to_string(),
            format!("--neighbours={}", row.join(",")),
            "--max-degree".into(),
            graph.max_degree().to_string(),
            // Loaded (and so checked) above.
            "--checked".into(),
        ]);
        let name = format!("agent-{id}");
        let log = dir.join(format!("logs/{name}.log"));
        procs.push(launch::spawn(&name, &bins.join("agent"), &a, &log)?);
    }
    Ok(scenario)
}

/// This host's part of the run as `orchestrator ls` shows it here.
fn registry_entry(
    args: &JoinArgs,
    scenario: &Scenario,
    dir: &Path,
    prefix: String,
    procs: &[Proc],
) -> crate::registry::RunEntry {
    crate::registry::RunEntry {
        run: format!("{} (host {})", scenario.name, args.host),
        run_dir: dir.display().to_string(),
        prefix,
        scenario: scenario.name.clone(),
        orchestrator_pid: std::process::id(),
        // The world flies on the main host.
        world_pid: 0,
        step: 0,
        agents: procs[1..]
            .iter()
            .filter_map(|p| {
                let id = p.name.strip_prefix("agent-")?.parse().ok()?;
                Some(crate::registry::AgentEntry {
                    id,
                    pid: p.pid(),
                    attribute: 0,
                })
            })
            .collect(),
    }
}

fn spawn_bridge(
    args: &JoinArgs,
    bins: &Path,
    dir: &Path,
    prefix: &str,
    cfg_path: &Path,
) -> Result<Proc> {
    let mut a: Vec<String> = vec![
        "join".into(),
        "--connect".into(),
        args.endpoint.clone(),
        "--host".into(),
        args.host.clone(),
        "--iox-config".into(),
        cfg_path.display().to_string(),
        "--prefix".into(),
        prefix.into(),
        "--build-id".into(),
        crate::hosts::build_id(bins)?,
        "--dir".into(),
        dir.display().to_string(),
        "--timeout".into(),
        args.timeout.to_string(),
    ];
    if args.allow_mixed_builds {
        a.push("--allow-mixed-builds".into());
    }
    if let Some(v) = args.wire_version {
        a.extend(["--wire-version".into(), v.to_string()]);
    }
    launch::spawn_piped(
        "bridge",
        &bins.join("bridge"),
        &a,
        &dir.join("logs/bridge.log"),
    )
}

/// Waits for the bridge's first line: `ready <clock>`, or why it was refused.
fn await_bridge(bridge: &mut Proc, term: &Termination) -> Result<String> {
    let stdout = bridge.child.stdout.take().context("the bridge's output")?;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    loop {
        if term.requested() {
            bail!("interrupted before the main host answered");
        }
        match rx.recv_timeout(WAIT_SLICE) {
            Ok(line) => {
                if let Some(clock) = line.strip_prefix("ready ") {
                    return Ok(clock.to_string());
                }
                if let Some(why) = line.strip_prefix("refused: ") {
                    bail!("the main host refused this host: {why}");
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let _ = bridge.child.wait().map(|s| bridge.exit = Some(s));
                bail!(
                    "the bridge exited ({}) before joining; see its log",
                    bridge.describe_exit()
                );
            }
        }
    }
}

/// Until every agent has exited (or Ctrl-C), then the bridge. On Ctrl-C the
/// bridge is told first: it tells the other hosts the run stops (so it ends
/// everywhere), and its going tells this host's agents their vehicles are.
fn fly(
    procs: &mut [Proc],
    term: &Termination,
    (mut entry, dir): (crate::registry::RunEntry, &Path),
    mut injector: Injector,
) {
    let mut events = Vec::new();
    while !term.requested() {
        let agents_left = procs[1..].iter_mut().any(|p| p.poll().is_none());
        if !agents_left || procs[0].poll().is_some() {
            break;
        }
        // The step this host flies, as its bridge last wrote it.
        let step = std::fs::read_to_string(dir.join(shared::run::JOINED_STEP_FILE))
            .ok()
            .and_then(|t| t.trim().parse().ok());
        if let Some(step) = step.filter(|s| *s != entry.step) {
            entry.step = step;
            if let Err(e) = entry.publish() {
                tracing::warn!("run registry not written: {e:#}");
            }
            injector.at(step, &mut procs[1..], &mut events);
        }
        std::thread::sleep(WAIT_SLICE);
    }
    if term.requested() && procs[0].poll().is_none() {
        eprintln!("interrupted: stopping the run on every host");
        // SAFETY: sending a signal to our own child's pid.
        unsafe { libc::kill(procs[0].pid() as i32, libc::SIGTERM) };
    }
    launch::reap_all(procs, Duration::from_secs(3));
    for p in procs.iter() {
        eprintln!("{}: {}", p.name, p.describe_exit());
    }
}
