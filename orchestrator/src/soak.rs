//! `orchestrator soak --runs N --seed S`: random scenarios of both methods
//! under seeded random faults, each flown by a child `orchestrator up`.
//!
//! A run draws a bundled scenario, then from it: the vehicle count (LOS:
//! 2..=5, the followers' slots cut to match), the chokepoint's width, a
//! heading (everything turned about the origin), the clock (real time for
//! the short LOS flight only, so a soak stays minutes long), and one fault:
//! none, a killed or stalled agent, dropped or corrupted beacons, a killed
//! world or a killed orchestrator. Every run must end within its bound with
//! `completed` or a named failure (no collision: a lost agent must never make
//! survivors collide), or, with its orchestrator killed, `interrupted` once
//! `clean` and `summary` have run; no process and no iceoryx2 file of it may
//! be left. The same seed draws the same runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use shared::scenario::Scenario;

/// `orchestrator soak`'s arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakArgs {
    /// How many runs.
    #[arg(long, default_value_t = 20)]
    pub runs: u32,
    /// Seed of every draw (scenarios and faults).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where the run directories go (`<out>/soak-<seed>/<run>`).
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// Cap on every scenario's `max_steps` (a run reaching it fails with a
    /// named reason, which is allowed): keeps a short soak short.
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// Where the `world` and `agent` binaries are (default: beside this one).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
}

/// Bundled scenarios a run is drawn from, with the chokepoint width range.
/// A containment swarm passes no gap narrower than its smallest safe width
/// plus a wall distance either side (1.67 m for the thesis rectangle, 1.80 m
/// for the hexagon, `agent::containment::scaling::ScalingLimits`); a draw
/// below it ends, rightly, with the swarm stuck before the gap, which tells
/// the soak nothing, so the draws start a LiDAR beam spacing or more above
/// it (a test in `tests/methods` holds them there). Gaps too narrow are
/// flown by the methods tests.
pub const BASES: [(&str, f64, f64); 5] = [
    ("los-follow", 0.0, 0.0),
    ("los-chokepoint", 0.8, 1.6),
    ("containment", 1.8, 2.6),
    ("containment-hexagon", 1.9, 2.6),
    ("containment-turn", 1.8, 2.6),
];

/// The fault a run is flown under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Fault {
    None,
    Kill,
    Stall,
    DropBeacons,
    CorruptBeacons,
    KillWorld,
    KillOrchestrator,
}

impl Fault {
    const ALL: [Fault; 7] = [
        Fault::None,
        Fault::Kill,
        Fault::Stall,
        Fault::DropBeacons,
        Fault::CorruptBeacons,
        Fault::KillWorld,
        Fault::KillOrchestrator,
    ];

    fn name(self) -> &'static str {
        match self {
            Fault::None => "none",
            Fault::Kill => "kill",
            Fault::Stall => "stall",
            Fault::DropBeacons => "drop-beacons",
            Fault::CorruptBeacons => "corrupt-beacons",
            Fault::KillWorld => "kill-world",
            Fault::KillOrchestrator => "kill-orchestrator",
        }
    }
}

/// SplitMix64: seeded, dependency-free, the same draws everywhere.
struct Dice(u64);

impl Dice {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One drawn run.
#[derive(Debug, Clone)]
struct SoakRun {
    base: &'static str,
    vehicles: usize,
    gap_m: Option<f64>,
    heading_deg: f64,
    realtime: bool,
    fault: Fault,
    agent: u32,
    at_step: u64,
}

/// How one run ended, as the table counts it.
#[derive(Debug, Clone)]
struct RunEnd {
    outcome: String,
    allowed: bool,
}

/// `orchestrator soak`: flies the runs, prints the table; whether every
/// run ended as allowed.
pub fn run(args: &SoakArgs) -> Result<bool> {
    let root = args.out.join(format!("soak-{}", args.seed));
    std::fs::create_dir_all(&root).with_context(|| format!("creating {}", root.display()))?;
    let mut dice = Dice(args.seed);
    let mut table: BTreeMap<Fault, Vec<RunEnd>> = BTreeMap::new();
    for r in 0..args.runs {
        let (plan, text) = draw(&mut dice, args.max_steps)?;
        let dir = root.join(format!("{r:04}-{}", plan.base));
        let ending = fly(args, &plan, &text, &dir)?;
        println!(
            "run {r:4} {:<20} n={} gap={} heading={:6.1} {} fault={}@{} agent {}: {}{}",
            plan.base,
            plan.vehicles,
            plan.gap_m.map_or("-".into(), |g| format!("{g:.2}")),
            plan.heading_deg,
            if plan.realtime {
                "realtime"
            } else {
                "lockstep"
            },
            plan.fault.name(),
            plan.at_step,
            plan.agent,
            ending.outcome,
            if ending.allowed {
                ""
            } else {
                "  <-- NOT ALLOWED"
            }
        );
        table.entry(plan.fault).or_default().push(ending);
    }
    print_table(&table);
    Ok(table.values().flatten().all(|e| e.allowed))
}

/// Draws a plan until its scenario passes `check` (a draw the checks
/// refuse is no run, just a redraw).
fn draw(dice: &mut Dice, cap: Option<u64>) -> Result<(SoakRun, String)> {
    for _ in 0..50 {
        let (base, lo, hi) = BASES[dice.below(BASES.len() as u64) as usize];
        let los = base.starts_with("los");
        let mut plan = SoakRun {
            base,
            vehicles: if los { 2 + dice.below(4) as usize } else { 8 },
            gap_m: (hi > 0.0).then(|| dice.uniform(lo, hi)),
            heading_deg: dice.uniform(-180.0, 180.0),
            realtime: base == "los-follow" && dice.below(2) == 0,
            fault: Fault::ALL[dice.below(Fault::ALL.len() as u64) as usize],
            agent: 0,
            at_step: 20 + dice.below(100),
        };
        let text = crate::soak_scenario::build(&plan_spec(&plan), cap)?;
        let Ok(s) = Scenario::parse_with(&text, base, world::validate) else {
            continue;
        };
        plan.vehicles = s.vehicles.len();
        plan.agent = dice.below(plan.vehicles as u64) as u32;
        let text = format!("{text}\n{}", fault_toml(&plan, dice));
        Scenario::parse_with(&text, base, world::validate)
            .with_context(|| format!("a drawn fault on {base}"))?;
        return Ok((plan, text));
    }
    anyhow::bail!("50 draws in a row were refused by the scenario checks")
}

fn plan_spec(p: &SoakRun) -> crate::soak_scenario::Variant {
    crate::soak_scenario::Variant {
        base: p.base,
        vehicles: p.vehicles,
        gap_m: p.gap_m,
        heading_deg: p.heading_deg,
    }
}

/// The `[[faults]]` entry of an in-scenario fault (none for the others).
fn fault_toml(p: &SoakRun, dice: &mut Dice) -> String {
    let extra = match p.fault {
        Fault::Kill => "kind = \"kill\"".to_string(),
        Fault::Stall => format!("kind = \"stall\"\nms = {}", 100 + dice.below(1400)),
        Fault::DropBeacons => format!(
            "kind = \"drop-beacons\"\npercent = {}.0",
            5 + dice.below(45)
        ),
        Fault::CorruptBeacons => {
            format!(
                "kind = \"corrupt-beacons\"\npercent = {}.0",
                5 + dice.below(45)
            )
        }
        Fault::None | Fault::KillWorld | Fault::KillOrchestrator => return String::new(),
    };
    format!(
        "[[faults]]\nagent = {}\nat_step = {}\n{extra}\n",
        p.agent, p.at_step
    )
}

/// Flies one run as a child `up`, injects the process faults the scenario
/// cannot hold, and judges how it ended.
fn fly(args: &SoakArgs, plan: &SoakRun, text: &str, dir: &Path) -> Result<RunEnd> {
    let _ = std::fs::remove_dir_all(dir);
    let file = dir.with_extension("toml");
    std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    let mut child = spawn_up(args, plan, &file, dir)?;
    let prefix = shared::run::prefix(child.id());
    let hung = watch(&mut child, plan, dir)?;
    let mut outcome = match hung {
        true => "hung: still flying at its bound".to_string(),
        false => read_outcome(dir),
    };
    if plan.fault == Fault::KillOrchestrator || hung {
        crate::cleanup::stale_runs();
        if let Ok(s) = crate::rebuild::rebuild(dir) {
            outcome = s.outcome.to_string();
        }
    }
    let left = leftovers(&prefix, dir);
    let allowed = !hung && left.is_empty() && allowed(plan.fault, &outcome);
    if !left.is_empty() {
        outcome.push_str(&format!(" [left behind: {}]", left.join(", ")));
    }
    Ok(RunEnd { outcome, allowed })
}

fn spawn_up(args: &SoakArgs, plan: &SoakRun, file: &Path, dir: &Path) -> Result<Child> {
    let exe = std::env::current_exe().context("finding the orchestrator's own executable")?;
    let mut cmd = Command::new(exe);
    cmd.arg("up").arg(file).arg("--out").arg(dir);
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

/// Waits for the child within the run's bound, killing the world or the
/// orchestrator once the trace reaches the fault's step; whether it hung.
fn watch(child: &mut Child, plan: &SoakRun, dir: &Path) -> Result<bool> {
    let bound = bound(plan, dir);
    let started = Instant::now();
    let mut fired = false;
    loop {
        if child.try_wait()?.is_some() {
            return Ok(false);
        }
        if started.elapsed() > bound {
            let _ = child.kill();
            child.wait()?;
            return Ok(true);
        }
        let process_fault = matches!(plan.fault, Fault::KillWorld | Fault::KillOrchestrator);
        if process_fault && !fired && trace_steps(dir, plan.vehicles) > plan.at_step {
            fired = true;
            match plan.fault {
                Fault::KillOrchestrator => {
                    let _ = child.kill();
                }
                _ => kill_world(dir),
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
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

fn read_outcome(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["outcome"].as_str().map(str::to_string))
        .unwrap_or_else(|| {
            let log = std::fs::read_to_string(dir.with_extension("log")).unwrap_or_default();
            let last = log
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("");
            format!("error: no summary.json ({last})")
        })
}

/// Whether `outcome` is one the run may end with under `fault`.
fn allowed(fault: Fault, outcome: &str) -> bool {
    let collided = outcome.contains("collided") || outcome.contains("hit an obstacle");
    match outcome.split_once(": ") {
        _ if outcome == "completed" => true,
        Some(("failed", why)) => !why.is_empty() && !collided,
        Some(("interrupted", _)) => fault == Fault::KillOrchestrator,
        _ => false,
    }
}

/// The run's files still in /dev/shm or /tmp/iceoryx2, and its processes.
fn leftovers(prefix: &str, dir: &Path) -> Vec<String> {
    let needle = dir.display().to_string();
    let until = Instant::now() + Duration::from_secs(3);
    // Children die with the orchestrator (PR_SET_PDEATHSIG): give them a moment.
    let mut procs = processes_mentioning(&needle);
    while !procs.is_empty() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
        procs = processes_mentioning(&needle);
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

fn print_table(table: &BTreeMap<Fault, Vec<RunEnd>>) {
    println!(
        "\n| fault | runs | completed | failed (named) | interrupted | not allowed |\n|---|---|---|---|---|---|"
    );
    for (fault, endings) in table {
        let count = |p: &dyn Fn(&RunEnd) -> bool| endings.iter().filter(|e| p(e)).count();
        println!(
            "| {} | {} | {} | {} | {} | {} |",
            fault.name(),
            endings.len(),
            count(&|e| e.outcome == "completed"),
            count(&|e| e.allowed && e.outcome.starts_with("failed")),
            count(&|e| e.allowed && e.outcome.starts_with("interrupted")),
            count(&|e| !e.allowed),
        );
    }
}
