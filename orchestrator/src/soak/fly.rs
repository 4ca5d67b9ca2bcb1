//! Flying one soak run: a child `orchestrator up` (and, across hosts, a
//! child `orchestrator join` on host b), the process faults a scenario
//! cannot hold injected from outside, and what the run left behind.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use model::scenario::Scenario;

use super::draw::SoakRun;
use super::hosts::Namespaces;
use super::{Fault, RunEnd, SoakArgs, verdict};

/// The processes of one run: `up`, and `join` on host b across hosts.
struct Processes {
    up: Child,
    join: Option<Child>,
    /// Dropped last: deleting the namespaces ends what is left in them.
    hosts: Option<Namespaces>,
}

/// Flies one run, injects the process faults the scenario cannot hold, and
/// judges how it ended.
pub(super) fn fly(args: &SoakArgs, plan: &SoakRun, text: &str, dir: &Path) -> Result<RunEnd> {
    let dir = std::path::absolute(dir).context("the run directory's absolute path")?;
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(b_dir(&dir));
    let file = dir.with_extension("toml");
    std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    let mut flight = match launch(args, plan, &file, &dir)? {
        Ok(f) => f,
        Err(why) => return Ok(RunEnd::skipped(why)),
    };
    let prefix = shared::run::prefix(flight.up.id());
    let hung = watch(&mut flight, plan, &dir)?;
    if let Some(join) = &mut flight.join {
        settle(join, Duration::from_secs(30))?;
    }
    let (mut outcome, mut collisions) = match hung {
        true => ("hung: still flying at its bound".to_string(), 0),
        false => read_outcome(&dir),
    };
    if plan.fault == Fault::KillOrchestrator || hung {
        crate::cleanup::stale_runs();
        if let Ok(s) = crate::rebuild::rebuild(&dir) {
            (outcome, collisions) = (s.outcome.to_string(), s.collisions.len());
        }
    }
    let left = leftovers(&prefix, &dir, flight.hosts.as_ref());
    let allowed = !hung && left.is_empty() && collisions == 0 && verdict::allowed(plan, &outcome);
    if !left.is_empty() {
        outcome.push_str(&format!(" [left behind: {}]", left.join(", ")));
    }
    Ok(RunEnd {
        outcome,
        allowed,
        collisions,
        skipped: None,
    })
}

/// Host b's run directory, beside the main host's.
fn b_dir(dir: &Path) -> PathBuf {
    let mut b = dir.as_os_str().to_owned();
    b.push("-b");
    PathBuf::from(b)
}

/// Starts the run's processes; `Ok(Err(why))` where two hosts cannot be
/// made here.
fn launch(
    args: &SoakArgs,
    plan: &SoakRun,
    file: &Path,
    dir: &Path,
) -> Result<Result<Processes, String>> {
    let exe = std::env::current_exe().context("finding the orchestrator's own executable")?;
    let Some(split) = &plan.two_hosts else {
        let up = spawn_up(args, plan, Command::new(&exe), file, dir, &[])?;
        return Ok(Ok(Processes {
            up,
            join: None,
            hosts: None,
        }));
    };
    let hosts = match Namespaces::create() {
        Ok(h) => h,
        Err(e) => return Ok(Err(format!("two hosts cannot be made here: {e}"))),
    };
    let listen = ["--listen", &hosts.endpoint(), "--join-timeout", "60"];
    let up = spawn_up(args, plan, hosts.on_main(&exe), file, dir, &listen)?;
    let bins = args.bin_dir.clone().unwrap_or_else(|| exe_dir(&exe));
    let root = std::path::absolute(&args.out)?;
    let line = format!(
        "{} join {} --host b --out {} --bin-dir {}",
        exe.display(),
        hosts.endpoint(),
        b_dir(dir).display(),
        bins.display()
    );
    let keep = [bins.as_path(), &exe_dir(&exe), &root];
    let log = std::fs::File::create(b_dir(dir).with_extension("log"))?;
    let join = hosts
        .on_b(&keep, &line)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .with_context(|| {
            format!(
                "starting `orchestrator join` for {:?} on host b",
                split.on_b
            )
        })?;
    Ok(Ok(Processes {
        up,
        join: Some(join),
        hosts: Some(hosts),
    }))
}

fn exe_dir(exe: &Path) -> PathBuf {
    exe.parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// `up` on `cmd` (the orchestrator, maybe inside a namespace), with
/// `extra` arguments.
fn spawn_up(
    args: &SoakArgs,
    plan: &SoakRun,
    mut cmd: Command,
    file: &Path,
    dir: &Path,
    extra: &[&str],
) -> Result<Child> {
    cmd.arg("up").arg(file).arg("--out").arg(dir).args(extra);
    if plan.realtime {
        cmd.args(["--clock", "realtime"]);
    }
    if let Some(b) = &args.bin_dir {
        cmd.arg("--bin-dir").arg(b);
    }
    let log = std::fs::File::create(dir.with_extension("log"))?;
    cmd.stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .context("starting `orchestrator up`")
}

/// Waits for `up` within the run's bound, killing the world, the
/// orchestrator or host b once the trace reaches the fault's step; whether
/// it hung.
fn watch(flight: &mut Processes, plan: &SoakRun, dir: &Path) -> Result<bool> {
    let bound = bound(plan, dir);
    let started = Instant::now();
    let mut fired = false;
    loop {
        if flight.up.try_wait()?.is_some() {
            return Ok(false);
        }
        if started.elapsed() > bound {
            let _ = flight.up.kill();
            flight.up.wait()?;
            return Ok(true);
        }
        let process_fault = matches!(
            plan.fault,
            Fault::KillWorld | Fault::KillOrchestrator | Fault::HostLost
        );
        if process_fault && !fired && trace_steps(dir, plan.vehicles) > plan.at_step {
            fired = true;
            match plan.fault {
                Fault::KillOrchestrator => {
                    let _ = flight.up.kill();
                }
                // Every process of host b dies with its orchestrator
                // (PR_SET_PDEATHSIG).
                Fault::HostLost => {
                    if let Some(join) = &mut flight.join {
                        let _ = join.kill();
                    }
                }
                _ => kill_world(dir),
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits for `child` at most `limit`, then kills it.
fn settle(child: &mut Child, limit: Duration) -> Result<()> {
    let until = Instant::now() + limit;
    while child.try_wait()?.is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            child.wait()?;
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// How long a run may take: its steps at the wall clock's pace in real
/// time, else two minutes (lock-step runs take seconds), plus start-up.
fn bound(plan: &SoakRun, dir: &Path) -> Duration {
    let flight = std::fs::read_to_string(dir.with_extension("toml"))
        .ok()
        .and_then(|t| Scenario::parse(&t, "soak").ok())
        .map_or(60.0, |s| s.max_steps as f64 * s.dt);
    let secs = if plan.realtime {
        flight * 1.5 + 60.0
    } else {
        120.0
    };
    Duration::from_secs_f64(secs)
}

/// Whole steps in the run's trace so far.
fn trace_steps(dir: &Path, vehicles: usize) -> u64 {
    let lines = std::fs::read_to_string(dir.join("trace.csv")).map_or(0, |t| t.lines().count());
    (lines.saturating_sub(1) / vehicles.max(1)) as u64
}

fn kill_world(dir: &Path) {
    let want = dir.display().to_string();
    for r in crate::registry::list() {
        if Path::new(&r.run_dir) == dir || r.run_dir.ends_with(&want) {
            // SAFETY: sends a signal; no memory is touched.
            unsafe { libc::kill(r.world_pid as i32, libc::SIGKILL) };
        }
    }
}

/// The run's outcome and how many collisions it had, from its summary.
fn read_outcome(dir: &Path) -> (String, usize) {
    if let Ok(Some(s)) = crate::summary::read(&dir.join("summary.json")) {
        return (s.outcome.to_string(), s.collisions.len());
    }
    let log = std::fs::read_to_string(dir.with_extension("log")).unwrap_or_default();
    let last = log
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("");
    (format!("error: no summary.json ({last})"), 0)
}

/// The run's files still in /dev/shm or /tmp/iceoryx2, and its processes
/// (on host b too, and any left in its namespaces).
fn leftovers(prefix: &str, dir: &Path, hosts: Option<&Namespaces>) -> Vec<String> {
    // Host b's run directory starts with the main host's.
    let needle = dir.display().to_string();
    let until = Instant::now() + Duration::from_secs(3);
    // Children die with the orchestrator (PR_SET_PDEATHSIG): give them a moment.
    let still = || {
        let mut p = processes_mentioning(&needle);
        p.extend(hosts.map(Namespaces::pids).unwrap_or_default());
        p.sort_unstable();
        p.dedup();
        p
    };
    let mut procs = still();
    while !procs.is_empty() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
        procs = still();
    }
    let mut left = crate::cleanup::files_of(prefix);
    left.extend(procs.iter().map(|p| format!("process {p}")));
    left
}

fn processes_mentioning(needle: &str) -> Vec<u32> {
    let Ok(proc_dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    proc_dir
        .flatten()
        .filter_map(|e| {
            let pid = e.file_name().to_string_lossy().parse::<u32>().ok()?;
            let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
            let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
            // A zombie is dead, only not yet reaped by its parent.
            let zombie = stat.rsplit(") ").next().is_some_and(|s| s.starts_with('Z'));
            (String::from_utf8_lossy(&cmd).contains(needle) && !zombie).then_some(pid)
        })
        .collect()
}
