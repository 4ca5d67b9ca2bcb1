//! The soak's draws: a run's swarm, clock, hosts and fault, all from one
//! seeded generator, so a seed always draws the same runs.

use anyhow::{Context, Result};
use model::scenario::Scenario;

use super::scenario::{self, SoakSwarm, Split};
use super::{BASES, Fault};

/// SplitMix64: seeded, dependency-free, the same draws everywhere.
pub(super) struct Dice(pub(super) u64);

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
pub(super) struct SoakRun {
    pub(super) swarm: SoakSwarm,
    pub(super) vehicles: usize,
    /// The narrowest gap on the swarm's path, as drawn (the truth a reason
    /// naming a gap is checked against).
    pub(super) gap_m: Option<f64>,
    pub(super) heading_deg: f64,
    pub(super) realtime: bool,
    /// Some vehicles on a second host, and how bad the radio to it is.
    pub(super) two_hosts: Option<Split>,
    pub(super) fault: Fault,
    pub(super) agent: u32,
    pub(super) at_step: u64,
}

impl SoakRun {
    pub(super) fn clock_name(&self) -> &'static str {
        if self.realtime {
            "realtime"
        } else {
            "lockstep"
        }
    }

    pub(super) fn hosts_name(&self) -> &'static str {
        if self.two_hosts.is_some() {
            "two hosts"
        } else {
            "one host"
        }
    }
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

/// A quarter of the runs fly some vehicles (each with even odds, at least
/// one on either side) on host b; half of those in real time cross a bad
/// radio (a delay of 2-30 ms, jitter up to a quarter of it, up to 10 % of
/// the beacons lost).
fn draw_hosts(dice: &mut Dice, vehicles: usize, realtime: bool) -> Option<Split> {
    if vehicles < 2 || dice.below(4) != 0 {
        return None;
    }
    let mut on_b: Vec<usize> = (0..vehicles).filter(|_| dice.below(2) == 0).collect();
    if on_b.is_empty() {
        on_b.push(dice.below(vehicles as u64) as usize);
    }
    if on_b.len() == vehicles {
        on_b.remove(dice.below(vehicles as u64) as usize);
    }
    let radio = (realtime && dice.below(2) == 0).then(|| {
        let delay_ms = dice.uniform(2.0, 30.0);
        scenario::RadioDraw {
            delay_ms,
            jitter_ms: dice.uniform(0.0, 0.25 * delay_ms),
            loss: dice.uniform(0.0, 0.1),
            seed: dice.below(1000),
        }
    });
    Some(Split { on_b, radio })
}

/// The fault of a run: any of [`Fault::ALL`], and across hosts also the
/// loss of host b.
fn draw_fault(dice: &mut Dice, two_hosts: bool) -> Fault {
    let n = Fault::ALL.len() as u64 + u64::from(two_hosts);
    Fault::ALL
        .get(dice.below(n) as usize)
        .copied()
        .unwrap_or(Fault::HostLost)
}

/// Draws a plan until its scenario passes `check` (a draw the checks
/// refuse is no run, just a redraw).
pub(super) fn draw(dice: &mut Dice, cap: Option<u64>) -> Result<(SoakRun, String)> {
    for _ in 0..50 {
        let (swarm, gap_m) = draw_swarm(dice);
        let los = matches!(&swarm, SoakSwarm::Bundled(b) if b.starts_with("los"));
        let mut plan = SoakRun {
            swarm,
            vehicles: if los { 2 + dice.below(4) as usize } else { 8 },
            gap_m,
            heading_deg: dice.uniform(-180.0, 180.0),
            realtime: dice.below(2) == 0,
            two_hosts: None,
            fault: Fault::None,
            agent: 0,
            at_step: 20 + dice.below(100),
        };
        let name = plan.swarm.name();
        let text = scenario::build(&plan_spec(&plan), cap)?;
        let Ok(s) = Scenario::parse_with(&text, &name, world::validate) else {
            continue;
        };
        plan.vehicles = s.vehicles.len();
        plan.gap_m = s.narrowest_gap_m();
        plan.two_hosts = draw_hosts(dice, plan.vehicles, plan.realtime);
        plan.fault = draw_fault(dice, plan.two_hosts.is_some());
        plan.agent = dice.below(plan.vehicles as u64) as u32;
        let text = match &plan.two_hosts {
            Some(h) => scenario::split(&text, h)?,
            None => text,
        };
        let text = format!("{text}\n{}", fault_toml(&plan, dice));
        Scenario::parse_with(&text, &name, world::validate)
            .with_context(|| format!("a drawn fault on {name}"))?;
        return Ok((plan, text));
    }
    anyhow::bail!("50 draws in a row were refused by the scenario checks")
}

fn plan_spec(p: &SoakRun) -> scenario::Variant {
    scenario::Variant {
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
        Fault::None | Fault::KillWorld | Fault::KillOrchestrator | Fault::HostLost => {
            return String::new();
        }
    };
    format!(
        "[[faults]]\nagent = {}\nat_step = {}\n{extra}\n",
        p.agent, p.at_step
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_draws_the_same_runs_on_both_clocks_and_both_hostings() {
        let draws = |seed| {
            let mut d = Dice(seed);
            (0..60)
                .map(|_| draw(&mut d, Some(150)).unwrap())
                .map(|(p, text)| (p.swarm.name(), p.realtime, p.fault, text))
                .collect::<Vec<_>>()
        };
        let a = draws(7);
        assert_eq!(a, draws(7));
        let realtime = a.iter().filter(|(_, rt, ..)| *rt).count();
        assert!((15..=45).contains(&realtime), "{realtime} of 60 real time");
        assert!(a.iter().any(|(n, ..)| n.starts_with("grid-")));
        assert!(a.iter().any(|(n, ..)| n.starts_with("gen-")));
        let split = a
            .iter()
            .filter(|(.., t)| t.contains("host = \"b\""))
            .count();
        assert!((5..=30).contains(&split), "{split} of 60 across hosts");
        assert!(a.iter().any(|(.., t)| t.contains("[network.radio]")));
        assert!(a.iter().any(|(_, _, f, _)| *f == Fault::HostLost));
    }

    #[test]
    fn host_b_flies_some_vehicles_but_never_all() {
        let mut d = Dice(3);
        for _ in 0..200 {
            let n = 2 + d.below(10) as usize;
            if let Some(h) = draw_hosts(&mut d, n, true) {
                assert!(!h.on_b.is_empty() && h.on_b.len() < n, "{h:?} of {n}");
                assert!(h.on_b.iter().all(|&i| i < n));
            }
        }
    }
}
