//! `orchestrator soak --runs N --seed S`: random scenarios of both methods
//! under seeded random faults, each flown by a child `orchestrator up`.
//!
//! A run draws its swarm (a bundled scenario, an LOS grid of `gen grid`, a
//! containment swarm of `gen containment` with its gap and maybe a turn),
//! then from it: the vehicle count (bundled LOS: 2..=5, the followers'
//! slots cut to match), the chokepoint's width (bundled), a heading
//! (everything turned about the origin), the clock (lock-step or real time,
//! half each), the hosts (a quarter of the runs fly some vehicles on a
//! second host, `soak::hosts`, half of those in real time over a bad
//! radio), and one fault: none, a killed or stalled agent, dropped or
//! corrupted beacons, a killed world, a killed orchestrator, or across
//! hosts the loss of host b. Every run
//! must end within its bound with `completed` or a named failure (no
//! collision: a lost agent must never make survivors collide; no bare
//! `timeout`; a gap named narrower than the one drawn by more than a beam
//! spacing is a false reason), or, with its orchestrator killed,
//! `interrupted` once `clean` and `summary` have run; no process and no
//! iceoryx2 file of it may be left. The same seed draws the same runs, and
//! `--only RUN` flies one of them again.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};

mod draw;
mod fly;
pub mod hosts;
pub mod scenario;
mod verdict;

pub use verdict::bare_timeout;

use draw::{Dice, SoakRun, draw};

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
    /// Fly only the runs `r` with `r % N == K` of the same draws: N soaks,
    /// `--shard 0/N` to `--shard N-1/N`, fly the seed's runs between them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
}

/// One of N shares of a soak's runs (`--shard K/N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    index: u32,
    count: u32,
}

impl Shard {
    fn flies(self, run: u32) -> bool {
        run % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?}: expected K/N with 0 <= K < N, as in 0/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (k.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
        if index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// Bundled scenarios a run is drawn from, with the chokepoint width range.
/// A containment swarm passes no gap narrower than its smallest safe width
/// plus a wall distance either side (1.67 m for the thesis rectangle, 1.80 m
/// for the hexagon, `model::containment::scaling::ScalingLimits`); a draw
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
    /// Across hosts: host b's orchestrator killed, and with it its agents.
    HostLost,
}

impl Fault {
    /// The faults of a run on one host (across hosts: these and
    /// [`Fault::HostLost`]).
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
            Fault::HostLost => "host-lost",
        }
    }
}

/// How one run ended, as the table counts it.
#[derive(Debug, Clone)]
struct RunEnd {
    outcome: String,
    allowed: bool,
    /// Collisions in its summary.
    collisions: usize,
    /// Why the run was not flown (two hosts need root).
    skipped: Option<String>,
}

impl RunEnd {
    fn skipped(why: String) -> Self {
        Self {
            outcome: format!("skipped: {why}"),
            allowed: true,
            collisions: 0,
            skipped: Some(why),
        }
    }
}

/// The table's rows: a fault, a clock, one host or two.
type Row = (Fault, &'static str, &'static str);

/// `orchestrator soak`: flies the runs, prints the table; whether every
/// run ended as allowed.
pub fn run(args: &SoakArgs) -> Result<bool> {
    let root = args.out.join(format!("soak-{}", args.seed));
    std::fs::create_dir_all(&root).with_context(|| format!("creating {}", root.display()))?;
    // A soak killed mid-run could not remove its two hosts: the leftover
    // check below would count them against this one.
    hosts::remove_stale();
    let mut dice = Dice(args.seed);
    let mut table: BTreeMap<Row, Vec<RunEnd>> = BTreeMap::new();
    for r in 0..args.runs {
        let (plan, text) = draw(&mut dice, args.max_steps)?;
        let skip_shard = args.shard.is_some_and(|sh| !sh.flies(r));
        if args.only.is_some_and(|only| only != r) || skip_shard {
            continue;
        }
        let dir = root.join(format!("{r:04}-{}", plan.swarm.name()));
        let ending = fly::fly(args, &plan, &text, &dir)?;
        println!(
            "run {r:4} {:<20} n={} gap={} heading={:6.1} {}{} fault={}@{} agent {}: {}{}",
            plan.swarm.name(),
            plan.vehicles,
            plan.gap_m.map_or("-".into(), |g| format!("{g:.2}")),
            plan.heading_deg,
            plan.clock_name(),
            hosts_note(&plan),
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
            .entry((plan.fault, plan.clock_name(), plan.hosts_name()))
            .or_default()
            .push(ending);
    }
    print_table(&table);
    Ok(table.values().flatten().all(|e| e.allowed))
}

/// Which vehicles fly on host b, and over what radio (nothing on one host).
fn hosts_note(plan: &SoakRun) -> String {
    let Some(split) = &plan.two_hosts else {
        return String::new();
    };
    let radio = split.radio.map_or(String::new(), |r| {
        format!(
            " radio {:.0}±{:.0} ms {:.0} % lost",
            r.delay_ms,
            r.jitter_ms,
            100.0 * r.loss
        )
    });
    format!(" host b {:?}{radio}", split.on_b)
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

fn print_table(table: &BTreeMap<Row, Vec<RunEnd>>) {
    println!(
        "\n| fault | clock | hosts | runs | completed | failed (named) | interrupted | collisions | not allowed | not flown |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for ((fault, clock, hosts), endings) in table {
        let count = |p: &dyn Fn(&RunEnd) -> bool| endings.iter().filter(|e| p(e)).count();
        println!(
            "| {} | {clock} | {hosts} | {} | {} | {} | {} | {} | {} | {} |",
            fault.name(),
            endings.len(),
            count(&|e| verdict::completed(&e.outcome)),
            count(&|e| e.allowed && e.outcome.starts_with("failed")),
            count(&|e| e.allowed && e.outcome.starts_with("interrupted")),
            endings.iter().map(|e| e.collisions).sum::<usize>(),
            count(&|e| !e.allowed),
            count(&|e| e.skipped.is_some()),
        );
    }
    let all = || table.values().flatten();
    let bare = all().filter(|e| bare_timeout(&e.outcome)).count();
    println!("\noutcomes whose reason is a bare timeout: {bare}");
    if let Some(why) = all().find_map(|e| e.skipped.as_ref()) {
        let n = all().filter(|e| e.skipped.is_some()).count();
        println!("runs not flown: {n} ({why})");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_share_the_runs_and_bad_ones_are_named() {
        let shards: Vec<Shard> = (0..3).map(|k| format!("{k}/3").parse().unwrap()).collect();
        for r in 0..30 {
            assert_eq!(shards.iter().filter(|s| s.flies(r)).count(), 1);
        }
        for bad in ["3/3", "1", "a/2", "1/0"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("K/N"), "{e}");
        }
    }
}
