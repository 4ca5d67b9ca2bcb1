//! `orchestrator bench`: lock-step throughput, the largest real-time swarm
//! that keeps its deadlines, LiDAR rays per second and per-process memory,
//! written as Markdown tables into `BENCHMARKS.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use model::scenario::Scenario;
use nalgebra::Vector3;

mod environment;
mod python;
mod scale;
mod takeover;

/// The bench's `grid-N` swarm, made by `orchestrator gen grid N`.
pub use crate::generate::grid::scenario as generated_swarm;

struct Flight {
    steps: u64,
    /// Processes started, flown, stopped.
    wall_s: f64,
    /// The flight alone (start command to verdict).
    flight_s: f64,
    /// Spawn to start, every process ready.
    startup_s: f64,
    /// Voluntary context switches per agent-step and per world step.
    wakeups: Option<(f64, f64)>,
    sim_s: f64,
    outcome: String,
    collisions: usize,
    /// `agent_lost` events.
    lost: usize,
    /// Real time: ticks late by more than a period, as a share; the worst, s.
    late: Option<(f64, f64)>,
}

fn fly(exe: &Path, scenario: &Path, out: &Path, extra: &[&str]) -> Result<Flight> {
    let started = Instant::now();
    let status = Command::new(exe)
        .arg("up")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()?;
    Flight::read(out, started.elapsed().as_secs_f64(), status)
}

impl Flight {
    /// The run at `out` from its summary.json; `wall`: spawn to exit.
    fn read(out: &Path, wall: f64, status: std::process::ExitStatus) -> Result<Self> {
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("summary.json"))
                .with_context(|| format!("{} ({status})", out.display()))?,
        )?;
        Ok(Flight {
            steps: s["steps"].as_u64().unwrap_or(0) + 1,
            wall_s: wall,
            flight_s: s["flight_wall_time_s"].as_f64().unwrap_or(wall),
            startup_s: s["startup_s"].as_f64().unwrap_or(f64::NAN),
            wakeups: s["wakeups"]["agent_per_step"]
                .as_f64()
                .zip(s["wakeups"]["world_per_step"].as_f64()),
            sim_s: s["sim_time_s"].as_f64().unwrap_or(0.0),
            outcome: s["outcome"].as_str().unwrap_or("?").to_string(),
            collisions: s["collisions"].as_array().map_or(0, Vec::len),
            lost: s["events"].as_array().map_or(0, |e| {
                e.iter().filter(|e| e["kind"] == "agent_lost").count()
            }),
            late: s["real_time"]["late_ticks"]
                .as_f64()
                .zip(s["real_time"]["ticks"].as_f64())
                .map(|(l, t)| l / t.max(1.0))
                .zip(s["real_time"]["worst_late_s"].as_f64()),
        })
    }
}

fn lockstep_table(exe: &Path, work: &Path) -> Result<String> {
    let mut t = String::from(
        "| swarm | vehicles | outcome | steps | start-up s | whole run s | flight s | steps/s | vehicle-steps/s | x real time | wake-ups per agent-step | world wake-ups per step |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut cases: Vec<(String, PathBuf)> = ["los-follow", "los-chokepoint", "containment"]
        .iter()
        .map(|n| (n.to_string(), PathBuf::from(format!("scenarios/{n}.toml"))))
        .collect();
    for n in [32, 64, 128, 256] {
        let p = work.join(format!("grid-{n}.toml"));
        std::fs::write(&p, generated_swarm(n))?;
        cases.push((format!("grid-{n} (k = 8)"), p));
    }
    cases.extend(crate::generate::bench_containment(work)?);
    for (name, path) in cases {
        let n = Scenario::load(&path)?.vehicles.len();
        let f = fly(
            exe,
            &path,
            &work.join(format!("run-{}", name.replace(' ', "_"))),
            &[],
        )?;
        let rate = f.steps as f64 / f.flight_s;
        let outcome = match f.collisions {
            0 => f.outcome.clone(),
            c => format!("{} ({c} contacts)", f.outcome),
        };
        let (agent_wakes, world_wakes) = f.wakeups.map_or(("-".into(), "-".into()), |(a, w)| {
            (format!("{a:.2}"), format!("{w:.2}"))
        });
        let _ = writeln!(
            t,
            "| {name} | {n} | {outcome} | {} | {:.2} | {:.2} | {:.3} | {rate:.0} | {:.0} | {:.0} | {agent_wakes} | {world_wakes} |",
            f.steps,
            f.startup_s,
            f.wall_s,
            f.flight_s,
            rate * n as f64,
            f.sim_s / f.flight_s
        );
        eprintln!(
            "lock-step {name}: {rate:.0} steps/s, whole run {:.2} s",
            f.wall_s
        );
    }
    Ok(t)
}

/// One real-time flight of a generated swarm.
struct RealtimeCase {
    /// Share of live vehicle-steps whose command missed the step.
    missed: f64,
    /// End-to-end (state out to command out) p99, ms.
    p99_ms: f64,
    /// End-to-end p50 and the paced one-way baseline hop's p50, µs.
    p50_us: f64,
    paced_us: f64,
    /// Voluntary context switches per agent-step.
    wakeups: Option<f64>,
    /// The whole flight: outcome, collisions, vehicles lost, late ticks.
    flight: Flight,
}

impl RealtimeCase {
    fn within_budget(&self) -> bool {
        self.missed < 0.001 && self.p99_ms < 5.0
    }
}

/// A real-time run of the generated `n` swarm, its whole mission (the
/// outcome is the verdict of a flight, not of a cut-off).
fn realtime_case(exe: &Path, work: &Path, n: usize) -> Result<RealtimeCase> {
    let p = work.join(format!("rt-grid-{n}.toml"));
    std::fs::write(&p, generated_swarm(n))?;
    let out = work.join(format!("rt-run-{n}"));
    // Past the estimate too: the table shows what happens there.
    let flight = fly(
        exe,
        &p,
        &out,
        &["--clock", "realtime", "--profile", "--force"],
    )?;
    let latency: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("latency.json"))?)?;
    let e2e = &latency["hops"]["end_to_end"];
    // Commands that answered their step vs vehicle-steps flown.
    let rows = std::fs::read_to_string(out.join("trace.csv"))?
        .lines()
        .count()
        .saturating_sub(1) as f64;
    let answered = e2e["count"].as_f64().unwrap_or(0.0);
    Ok(RealtimeCase {
        missed: ((rows - answered) / rows.max(1.0)).max(0.0),
        p99_ms: e2e["p99_us"].as_f64().unwrap_or(f64::INFINITY) / 1e3,
        p50_us: e2e["p50_us"].as_f64().unwrap_or(f64::NAN),
        paced_us: latency["baseline_paced"]["p50_us"]
            .as_f64()
            .unwrap_or(f64::NAN),
        wakeups: flight.wakeups.map(|(a, _)| a),
        flight,
    })
}

fn realtime_table(exe: &Path, work: &Path) -> Result<String> {
    let mut t = String::from(
        "| vehicles | missed steps | end-to-end p50 µs | paced hop p50 µs | p50 / hop | end-to-end p99 ms | wake-ups per agent-step | within budget | outcome | collisions | lost | late ticks (worst) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let estimate = crate::capacity::Estimate::measure()?;
    let (mut largest, mut largest_clean) = (0, 0);
    let (mut budget_holds, mut clean_holds) = (true, true);
    for n in [8, 16, 32, 64, 128, 256, 512] {
        let case = realtime_case(exe, work, n)?;
        let ok = case.within_budget();
        let _ = writeln!(
            t,
            "| {n} | {:.3} % | {:.0} | {:.0} | {:.1} | {:.2} | {} | {} | {} | {} | {} | {} |",
            case.missed * 100.0,
            case.p50_us,
            case.paced_us,
            case.p50_us / case.paced_us,
            case.p99_ms,
            case.wakeups.map_or("-".into(), |w| format!("{w:.2}")),
            if ok { "yes" } else { "no" },
            case.flight.outcome.split(':').next().unwrap_or("?"),
            case.flight.collisions,
            case.flight.lost,
            case.flight.late.map_or("-".into(), |(share, worst)| {
                format!("{:.1} % ({worst:.2} s)", share * 100.0)
            }),
        );
        eprintln!(
            "real time {n}: missed {:.3} %, p99 {:.2} ms",
            case.missed * 100.0,
            case.p99_ms
        );
        // The largest N up to which every smaller swarm held too.
        budget_holds &= ok;
        clean_holds &= case.missed == 0.0;
        if budget_holds {
            largest = n;
        }
        if clean_holds {
            largest_clean = n;
        }
        if !budget_holds && !clean_holds && case.missed > 0.01 {
            break;
        }
    }
    let _ = writeln!(
        t,
        "\nLargest swarm within budget (< 0.1 % missed, p99 < 5 ms): **{largest}** vehicles; \
         largest with no missed step: **{largest_clean}**. `up` estimated **{}** vehicles \
         at 20 Hz on this machine (round trip {:.1} µs; `orchestrator::capacity`) and refuses \
         more without `--force`; the table flies them forced.",
        estimate.vehicles(0.05, 1.0),
        estimate.round_trip.as_secs_f64() * 1e6,
    );
    Ok(t)
}

/// Rays per second of one scanner implementation marching a vehicle up to
/// the gap of `name`'s scene and through it, beside its neighbours.
fn rays_per_second(name: &str, planar: bool) -> Result<(f64, f64)> {
    let s = Scenario::load(Path::new(&format!("scenarios/{name}.toml")))?;
    let obstacles: Vec<_> = s.obstacles.iter().map(|o| o.get_ref().clone()).collect();
    let scene = world::scene::Scene::new(&obstacles);
    let lidar = world::lidar::Lidar::new(&s.lidar);
    let start: Vec<Vector3<f64>> = s
        .vehicles
        .iter()
        .map(|v| shared::msg::v3(v.get_ref().position))
        .collect();
    let mut out = Box::new([[0.0f32; shared::msg::MAX_BEAMS]; shared::msg::SCANNERS]);
    let scans = if planar { 20_000 } else { 2_000 };
    let started = Instant::now();
    for k in 0..scans {
        // The whole swarm marches through the scene in its start layout.
        let shift = Vector3::new(10.0 * k as f64 / scans as f64, 0.0, 0.0);
        let p = start[0] + shift;
        let others: Vec<Vector3<f64>> = start[1..].iter().map(|q| q + shift).collect();
        let view = world::lidar::View {
            scene: &scene,
            position: p,
            yaw: 0.0,
            others: &others,
            radius: s.collision_radius,
        };
        if planar {
            lidar.scan(&view, &mut out);
        } else {
            lidar.scan_3d(&view, &mut out);
        }
    }
    let secs = started.elapsed().as_secs_f64();
    let rays = (scans * shared::msg::SCANNERS * lidar.beams()) as f64;
    Ok((rays, rays / secs))
}

fn rays_table() -> Result<String> {
    let mut t = String::from(
        "| scene | planar scanner rays/s | parry3d 3-D ray casts rays/s | speed-up |\n|---|---|---|---|\n",
    );
    for name in ["los-chokepoint", "containment-turn"] {
        let (_, planar) = rays_per_second(name, true)?;
        let (_, parry) = rays_per_second(name, false)?;
        let _ = writeln!(
            t,
            "| {name} | {:.1} M | {:.1} M | {:.0}x |",
            planar / 1e6,
            parry / 1e6,
            planar / parry
        );
        eprintln!(
            "rays {name}: {:.1} M/s planar, {:.1} M/s parry3d",
            planar / 1e6,
            parry / 1e6
        );
    }
    Ok(t)
}

/// RSS and PSS (KiB) of a process, from /proc.
fn memory_kib(pid: u32) -> Option<(u64, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/smaps_rollup")).ok()?;
    let field = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
    };
    Some((field("Rss:")?, field("Pss:")?))
}

fn memory_table(exe: &Path, work: &Path) -> Result<String> {
    let out = work.join("mem-run");
    let mut child = Command::new(exe)
        .args([
            "up",
            "scenarios/los-chokepoint.toml",
            "--clock",
            "realtime",
            "--out",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()?;
    std::thread::sleep(Duration::from_secs(4));
    let runs = crate::registry::list();
    let run = runs
        .iter()
        .find(|r| r.orchestrator_pid == child.id())
        .context("the memory run is not listed")?;
    let world = memory_kib(run.world_pid).context("world memory")?;
    let agent = memory_kib(run.agents[1].pid).context("agent memory")?;
    let orch = memory_kib(child.id()).context("orchestrator memory")?;
    let _ = child.kill();
    let _ = child.wait();
    let mut t = String::from("| process | RSS MiB | PSS MiB |\n|---|---|---|\n");
    for (name, (rss, pss)) in [
        ("world", world),
        ("agent (LiDAR follower)", agent),
        ("orchestrator", orch),
    ] {
        let _ = writeln!(
            t,
            "| {name} | {:.1} | {:.1} |",
            rss as f64 / 1024.0,
            pss as f64 / 1024.0
        );
    }
    Ok(t)
}

/// One part of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Part {
    Lockstep,
    Realtime,
    Lidar,
    Memory,
    Takeover,
    Scale,
    Environment,
    Python,
}

/// Runs `parts` (all when empty) and writes them as `BENCHMARKS.md` at
/// `out`.
pub fn run(out: &Path, parts: &[Part]) -> Result<()> {
    let exe = std::env::current_exe()?;
    let work = std::env::temp_dir().join(format!("swarmpass-bench-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    let wanted = |p: Part| parts.is_empty() || parts.contains(&p);
    let mut md = format!(
        "# Benchmarks\n\nMeasured by `orchestrator bench` ({profile} build) on this machine: {} cores. \
         Reproduce with\n\n```sh\ncargo build --release --workspace && ./target/release/orchestrator bench\n```\n\n",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    if wanted(Part::Lockstep) {
        md.push_str(LOCKSTEP_TEXT);
        md.push_str(&lockstep_table(&exe, &work)?);
    }
    if wanted(Part::Scale) {
        md.push_str(SCALE_TEXT);
        md.push_str(&scale::table(&exe, &work)?);
    }
    if wanted(Part::Realtime) {
        md.push_str(REALTIME_TEXT);
        md.push_str(&realtime_table(&exe, &work)?);
    }
    if wanted(Part::Takeover) {
        md.push_str(TAKEOVER_TEXT);
        md.push_str(&takeover::table(&exe, &work)?);
    }
    if wanted(Part::Environment) {
        md.push_str(ENVIRONMENT_TEXT);
        md.push_str(&environment::table(&exe, &work)?);
    }
    if wanted(Part::Python) {
        md.push_str(PYTHON_TEXT);
        md.push_str(&python::table(&exe, &work)?);
    }
    if wanted(Part::Lidar) {
        md.push_str(LIDAR_TEXT);
        md.push_str(&rays_table()?);
    }
    if wanted(Part::Memory) {
        md.push_str(MEMORY_TEXT);
        md.push_str(&memory_table(&exe, &work)?);
    }
    std::fs::write(out, &md)?;
    println!("{md}");
    let _ = std::fs::remove_dir_all(&work);
    Ok(())
}

const LOCKSTEP_TEXT: &str = "## Lock-step throughput\n\nEvery agent a process; the world steps only when all have answered. \
    `grid-N`: a leader and N − 1 followers in a grid (`orchestrator gen grid N` prints it), \
    communication graph = 8 nearest, followers without LiDAR. `containment L + F (gen)`: \
    `orchestrator gen containment --leaders L --followers F`, through the gap sized for it.\n\n";
const SCALE_TEXT: &str = "\n## 1024 vehicles in lock-step\n\n`grid-1024`, 1026 processes on this machine. \
    The footprint is sampled once the run is past step 20, from `/proc/<pid>/smaps_rollup`, `/proc/<pid>/fd` \
    and `/proc/<pid>/maps` of each process and the run's files on `/dev/shm`; `orchestrator::preflight` \
    checks a swarm's size against the per-vehicle figures before a run starts.\n\n";
const REALTIME_TEXT: &str = "\n## Real time\n\nThe same generated swarms at dt = 50 ms against the wall clock, each its whole mission (176 steps), \
    flown with `--force` past `up`'s estimate too. `outcome` is the verdict's first words (`completed, real time \
    not kept` when the world's ticks came late, simulated time fell below 0.95x, or a vehicle held on a stale \
    command); `lost`: vehicles declared lost (none: only a death loses one); `late ticks`: ticks more than a \
    period behind their schedule, and the worst.\n\n";
const TAKEOVER_TEXT: &str = "\n## Take-over in real time\n\nFrom `kill -9` of a leader (by the bench, \
    once the run is past step 40, as `orchestrator kill` would) to the first command a survivor sends under \
    the new assignment (`replanned_command_sent_ns` of the run's `attribute_change` event); dt = 50 ms.\n\n";
const ENVIRONMENT_TEXT: &str = "\n## In the air\n\nEvery bundled scenario on `dynamics = \"quadrotor\"`, \
    lock-step, in a mean wind of 0, 0.5, 1 and 2 m/s (gusts `gust_std_mps` a third of it, time constant 2 s; \
    seed 1 blows from 30°, seed 2 from 200°), with downwash, and noise 0, 1x and 2x of 0.02 m on positions, \
    0.05 m/s on velocities and 0.01 m on ranges; `steps / calm`: the worst completed run against the same \
    file in still air with no noise (its first row); clearance is of the vehicle's surface.\n\n";
const LIDAR_TEXT: &str = "\n## LiDAR\n\nOne thread, 2 × 684 beams a scan, the scanning vehicle and its neighbours \
    (in their start layout) marching 10 m through the scene: its boxes and the other vehicles. \
    The planar scanner (`world::lidar::Lidar::scan`) is what the world runs; the parry3d column \
    casts the same beams as 3-D rays (`Lidar::scan_3d`, the reference its tests compare against).\n\n";
const PYTHON_TEXT: &str = "\n## Python methods\n\nlos-follow in lock-step with its four followers flying \
    the Rust LOS method, then the Python port (`examples/python/los-follow-mixed.toml`), one Python child per \
    agent: CPU (user + system) of the follower agents and their children, per agent-step, start-up left out \
    (each swarm flown whole and for 40 steps; the difference over the difference in steps).\n\n";
const MEMORY_TEXT: &str = "\n## Memory\n\nDuring a real-time `los-chokepoint` flight, from `/proc/<pid>/smaps_rollup`.\n\n";
