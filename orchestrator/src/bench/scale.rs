//! The bench's largest swarm: `grid-1024` in lock-step, its throughput and
//! what it holds of the machine mid-flight (memory, shared memory, open
//! files and maps per vehicle: the figures `orchestrator::preflight`
//! checks against before a run starts).

use std::fmt::Write as _;
use std::os::unix::fs::MetadataExt as _;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use super::{Flight, generated_swarm, memory_kib};

/// The swarm's size.
const VEHICLES: usize = 1024;
/// Sampled once the world is past this step: every process is up and flying.
const SAMPLE_AT_STEP: u64 = 20;

/// What the run's processes hold at one moment.
#[derive(Default)]
struct SwarmFootprint {
    world_rss_kib: u64,
    orchestrator_rss_kib: u64,
    /// Proportional set size of every process of the run, summed: shared
    /// pages counted once.
    pss_kib: u64,
    shm_bytes: u64,
    world_fds: usize,
    world_maps: usize,
    orchestrator_fds: usize,
    orchestrator_maps: usize,
}

pub(super) fn table(exe: &Path, work: &Path) -> Result<String> {
    let scenario = work.join(format!("grid-{VEHICLES}.toml"));
    std::fs::write(&scenario, generated_swarm(VEHICLES))?;
    let out = work.join(format!("run-grid-{VEHICLES}"));
    let started = Instant::now();
    let mut child = Command::new(exe)
        .arg("up")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    let footprint = sample_mid_flight(&mut child);
    let status = child.wait()?;
    let flight = Flight::read(&out, started.elapsed().as_secs_f64(), status)?;
    let footprint = footprint?;
    eprintln!(
        "grid-{VEHICLES}: {}, {:.1} steps/s",
        flight.outcome,
        flight.steps as f64 / flight.flight_s
    );
    Ok(render(&flight, &footprint))
}

fn render(f: &Flight, m: &SwarmFootprint) -> String {
    let mib = |kib: u64| kib as f64 / 1024.0;
    let per = |x: usize| x as f64 / VEHICLES as f64;
    let rate = f.steps as f64 / f.flight_s;
    let mut t = String::from(
        "| vehicles | outcome | steps | start-up s | flight s | steps/s | vehicle-steps/s | wake-ups per agent-step |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    let _ = writeln!(
        t,
        "| {VEHICLES} | {} | {} | {:.1} | {:.1} | {rate:.1} | {:.0} | {} |",
        f.outcome,
        f.steps,
        f.startup_s,
        f.flight_s,
        rate * VEHICLES as f64,
        f.wakeups.map_or("-".into(), |(a, _)| format!("{a:.2}")),
    );
    t.push_str(
        "\n| world RSS MiB | orchestrator RSS MiB | every process, PSS MiB | PSS per vehicle KiB | run's /dev/shm MiB | world fds / maps per vehicle | orchestrator fds / maps per vehicle |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let _ = writeln!(
        t,
        "| {:.1} | {:.1} | {:.0} | {:.0} | {:.1} | {:.1} / {:.1} | {:.1} / {:.1} |",
        mib(m.world_rss_kib),
        mib(m.orchestrator_rss_kib),
        mib(m.pss_kib),
        m.pss_kib as f64 / VEHICLES as f64,
        m.shm_bytes as f64 / f64::from(1 << 20),
        per(m.world_fds),
        per(m.world_maps),
        per(m.orchestrator_fds),
        per(m.orchestrator_maps),
    );
    t
}

/// Waits until the run is flying, then takes its footprint.
fn sample_mid_flight(child: &mut Child) -> Result<SwarmFootprint> {
    loop {
        if let Some(status) = child.try_wait()? {
            anyhow::bail!("the grid-{VEHICLES} run ended ({status}) before step {SAMPLE_AT_STEP}");
        }
        let runs = crate::registry::list();
        if let Some(run) = runs
            .iter()
            .find(|r| r.orchestrator_pid == child.id() && r.step >= SAMPLE_AT_STEP)
        {
            return footprint(run);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn footprint(run: &crate::registry::RunEntry) -> Result<SwarmFootprint> {
    let world = memory_kib(run.world_pid).context("world memory")?;
    let orchestrator = memory_kib(run.orchestrator_pid).context("orchestrator memory")?;
    let agents: u64 = run
        .agents
        .iter()
        .filter_map(|a| memory_kib(a.pid))
        .map(|(_, pss)| pss)
        .sum();
    Ok(SwarmFootprint {
        world_rss_kib: world.0,
        orchestrator_rss_kib: orchestrator.0,
        pss_kib: world.1 + orchestrator.1 + agents,
        shm_bytes: shm_bytes(&run.prefix),
        world_fds: open_files(run.world_pid),
        world_maps: maps(run.world_pid),
        orchestrator_fds: open_files(run.orchestrator_pid),
        orchestrator_maps: maps(run.orchestrator_pid),
    })
}

fn open_files(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, Iterator::count)
}

fn maps(pid: u32) -> usize {
    std::fs::read_to_string(format!("/proc/{pid}/maps")).map_or(0, |m| m.lines().count())
}

/// Bytes the run holds on tmpfs: its segments in `/dev/shm` (named with
/// its prefix) and its iceoryx2 root.
fn shm_bytes(prefix: &str) -> u64 {
    let segments: u64 = std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .filter_map(|e| e.metadata().ok())
        .map(|m| m.blocks() * 512)
        .sum();
    segments + tree_bytes(&runtime::ipc::run_root(prefix))
}

fn tree_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => tree_bytes(&e.path()),
            Ok(m) => m.blocks() * 512,
            Err(_) => 0,
        })
        .sum()
}
