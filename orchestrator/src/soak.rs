//! `orchestrator soak --runs N --seed S`: random scenarios of both methods
//! under seeded random faults, each flown by a child `orchestrator up`.
//!
//! A run draws its swarm (a bundled scenario, an LOS grid of `gen grid`, a
//! containment swarm of `gen containment` with its gap and maybe a turn),
//! then from it: the vehicle count (bundled LOS: 2..=5, the followers'
//! slots cut to match), the chokepoint's width (bundled), a heading
//! (everything turned about the origin), the clock (lock-step or real time,
//! half each), and one fault: none, a killed or stalled agent, dropped or
//! corrupted beacons, a killed world or a killed orchestrator. Every run
//! must end within its bound with `completed` or a named failure (no
//! collision: a lost agent must never make survivors collide; no bare
//! `timeout`; a gap named narrower than the one drawn by more than a beam
//! spacing is a false reason), or, with its orchestrator killed,
//! `interrupted` once `clean` and `summary` have run; no process and no
//! iceoryx2 file of it may be left. The same seed draws the same runs, and
//! `--only RUN` flies one of them again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use shared::scenario::Scenario;

use crate::soak_scenario::SoakSwarm;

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
    /// Fly only run RUN of the seed's draws (to replay one).
    #[arg(long, value_name = "RUN")]
    pub only: Option<u32>,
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
    swarm: SoakSwarm,
    vehicles: usize,
    /// The narrowest gap on the swarm's path, as drawn (the truth a reason
    /// naming a gap is checked against).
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
    let mut table: BTreeMap<(Fault, &'static str), Vec<RunEnd>> = BTreeMap::new();
    for r in 0..args.runs {
        let (plan, text) = draw(&mut dice, args.max_steps)?;
        if args.only.is_some_and(|only| only != r) {
            continue;
        }
        let dir = root.join(format!("{r:04}-{}", plan.swarm.name()));
        let ending = fly(args, &plan, &text, &dir)?;
        println!(
            "run {r:4} {:<20} n={} gap={} heading={:6.1} {} fault={}@{} agent {}: {}{}",
            plan.swarm.name(),
            plan.vehicles,
            plan.gap_m.map_or("-".into(), |g| format!("{g:.2}")),
            plan.heading_deg,
            clock_name(&plan),
            plan.fault.name(),
            plan.at_step,
            plan.agent,
            ending.outcome,
            if ending.allowed {
                String::new()
            } else {
                format!("  <-- NOT ALLOWED: {}", replay(args, r))
            }
        );
        table
            .entry((plan.fault, clock_name(&plan)))
            .or_default()
            .push(ending);
    }
    print_table(&table);
    Ok(table.values().flatten().all(|e| e.allowed))
}

fn clock_name(plan: &SoakRun) -> &'static str {
    if plan.realtime {
        "realtime"
    } else {
        "lockstep"
    }
}

/// The command that flies run `r` again.
fn replay(args: &SoakArgs, r: u32) -> String {
    let cap = args
        .max_steps
        .map_or(String::new(), |m| format!(" --max-steps {m}"));
    format!(
        "replay: orchestrator soak --runs {} --seed {}{cap} --only {r}",
        r + 1,
        args.seed
    )
}

/// The swarms a run is drawn from: the bundled ones, an LOS grid and a
/// generated containment swarm.
fn draw_swarm(dice: &mut Dice) -> (SoakSwarm, Option<f64>) {
    let k = dice.below(BASES.len() as u64 + 2) as usize;
    if let Some(&(base, lo, hi)) = BASES.get(k) {
        return (
            SoakSwarm::Bundled(base),
            (hi > 0.0).then(|| dice.uniform(lo, hi)),
        );
    }
    if k == BASES.len() {
        return (SoakSwarm::Grid(6 + dice.below(19) as usize), None);
    }
    let turn_deg = (dice.below(2) == 0).then(|| dice.uniform(-120.0, 120.0).round());
    let swarm = SoakSwarm::Containment {
        leaders: 4 + dice.below(3) as u16,
        followers: 2 + dice.below(9) as u16,
        turn_deg,
    };
    (swarm, None)
}

/// Draws a plan until its scenario passes `check` (a draw the checks
/// refuse is no run, just a redraw).
fn draw(dice: &mut Dice, cap: Option<u64>) -> Result<(SoakRun, String)> {
    for _ in 0..50 {
        let (swarm, gap_m) = draw_swarm(dice);
        let los = matches!(&swarm, SoakSwarm::Bundled(b) if b.starts_with("los"));
        let mut plan = SoakRun {
            swarm,
            vehicles: if los { 2 + dice.below(4) as usize } else { 8 },
            gap_m,
            heading_deg: dice.uniform(-180.0, 180.0),
            realtime: dice.below(2) == 0,
            fault: Fault::ALL[dice.below(Fault::ALL.len() as u64) as usize],
            agent: 0,
            at_step: 20 + dice.below(100),
        };
        let name = plan.swarm.name();
        let text = crate::soak_scenario::build(&plan_spec(&plan), cap)?;
        let Ok(s) = Scenario::parse_with(&text, &name, world::validate) else {
            continue;
        };
        plan.vehicles = s.vehicles.len();
        plan.gap_m = s.narrowest_gap_m();
        plan.agent = dice.below(plan.vehicles as u64) as u32;
        let text = format!("{text}\n{}", fault_toml(&plan, dice));
        Scenario::parse_with(&text, &name, world::validate)
            .with_context(|| format!("a drawn fault on {name}"))?;
        return Ok((plan, text));
    }
    anyhow::bail!("50 draws in a row were refused by the scenario checks")
}

fn plan_spec(p: &SoakRun) -> crate::soak_scenario::Variant {
    crate::soak_scenario::Variant {
        swarm: p.swarm.clone(),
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
    let allowed = !hung && left.is_empty() && allowed(plan, &outcome);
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

/// Whether `outcome` is one run `plan` may end with: completed, a named
/// failure without a collision (not a bare timeout, not a gap named
/// narrower than the drawn one by more than a beam spacing), or
/// interrupted when its orchestrator was killed.
fn allowed(plan: &SoakRun, outcome: &str) -> bool {
    let collided = outcome.contains("collided") || outcome.contains("hit an obstacle");
    match outcome.split_once(": ") {
        _ if outcome == "completed" => true,
        Some(("failed", why)) => {
            !why.is_empty() && !collided && !bare_timeout(outcome) && gap_true(plan, why)
        }
        Some(("interrupted", _)) => plan.fault == Fault::KillOrchestrator,
        _ => false,
    }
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

fn print_table(table: &BTreeMap<(Fault, &'static str), Vec<RunEnd>>) {
    println!(
        "\n| fault | clock | runs | completed | failed (named) | interrupted | not allowed |\n|---|---|---|---|---|---|---|"
    );
    for ((fault, clock), endings) in table {
        let count = |p: &dyn Fn(&RunEnd) -> bool| endings.iter().filter(|e| p(e)).count();
        println!(
            "| {} | {clock} | {} | {} | {} | {} | {} |",
            fault.name(),
            endings.len(),
            count(&|e| e.outcome == "completed"),
            count(&|e| e.allowed && e.outcome.starts_with("failed")),
            count(&|e| e.allowed && e.outcome.starts_with("interrupted")),
            count(&|e| !e.allowed),
        );
    }
    let bare = table
        .values()
        .flatten()
        .filter(|e| bare_timeout(&e.outcome))
        .count();
    println!("\noutcomes whose reason is a bare timeout: {bare}");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(gap_m: Option<f64>) -> SoakRun {
        SoakRun {
            swarm: SoakSwarm::Bundled("containment"),
            vehicles: 8,
            gap_m,
            heading_deg: 0.0,
            realtime: false,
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
    fn the_same_seed_draws_the_same_runs_on_both_clocks() {
        let draws = |seed| {
            let mut d = Dice(seed);
            (0..40)
                .map(|_| draw(&mut d, Some(150)).unwrap())
                .map(|(p, text)| (p.swarm.name(), p.realtime, text))
                .collect::<Vec<_>>()
        };
        let a = draws(7);
        assert_eq!(a, draws(7));
        let realtime = a.iter().filter(|(_, rt, _)| *rt).count();
        assert!((10..=30).contains(&realtime), "{realtime} of 40 real time");
        assert!(a.iter().any(|(n, ..)| n.starts_with("grid-")));
        assert!(a.iter().any(|(n, ..)| n.starts_with("gen-")));
    }
}
