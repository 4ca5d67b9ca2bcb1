//! The step protocol driven through the fake ports and a manual clock.

use model::scenario::Scenario;

use runtime::signal::Termination;
use shared::clock::ClockMode;

use super::fake::{FakePorts, ScriptedAgent};
use super::{Exit, Stepper, StepperConfig};
use crate::sim::Sim;
use runtime::clock::{Clock, FakeClock};

/// Two vehicles, a leader and its follower 1 m behind (also the fuzz
/// tests' swarm).
pub(super) const TWO_VEHICLES: &str = r#"
name = "stepper"
method = "los"
dt = 0.05
speed = 1.0
goals = [[5.0, 0.0, 2.0]]

[[formations]]
name = "spread"
slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]

[[vehicles]]
position = [0.0, 0.0, 2.0]

[[vehicles]]
position = [-1.0, 0.0, 2.0]
"#;

const DT: f64 = 0.05;

fn stepper(agents: Vec<ScriptedAgent>, stop_after: usize) -> Stepper<FakePorts, FakeClock> {
    stepper_with(agents, stop_after, StepperConfig::default())
}

fn stepper_with(
    agents: Vec<ScriptedAgent>,
    stop_after: usize,
    config: StepperConfig,
) -> Stepper<FakePorts, FakeClock> {
    let scenario = Scenario::parse(TWO_VEHICLES, "stepper.toml").unwrap();
    let sim = Sim::new(&scenario).unwrap();
    let clock = FakeClock::default();
    let ports = FakePorts::new(agents, clock.clone(), stop_after);
    let term = Termination::install().unwrap();
    Stepper::new(sim, ports, clock, term, config)
}

/// Answers only step 0, with `first` then `second` (the newer).
fn answers_step_0_only(first: [f64; 3], second: [f64; 3]) -> ScriptedAgent {
    ScriptedAgent {
        answer: Box::new(move |step| match step {
            0 => vec![first, second],
            _ => vec![],
        }),
        delay_waits: 0,
        dies_at: None,
    }
}

#[test]
fn lockstep_waits_for_every_live_agents_command_before_integrating() {
    let late = ScriptedAgent {
        delay_waits: 3,
        ..ScriptedAgent::steady([0.0, 1.0, 0.0])
    };
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), late], 2);
    assert_eq!(s.run(ClockMode::Lockstep), Exit::Stopped);
    let sent = &s.ports.telemetry;
    assert_eq!(sent.len(), 2);
    assert!(s.ports.waits >= 3, "the late answer needs waits");
    // Step 0 integrated with both answers, the late one included.
    assert_eq!(sent[0].commands, vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    assert_eq!(sent[1].positions[0], [DT, 0.0, 2.0]);
    assert_eq!(sent[1].positions[1], [-1.0, DT, 2.0]);
}

#[test]
fn a_dead_agent_is_dropped_from_the_lockstep_and_its_body_from_the_scene() {
    let dying = ScriptedAgent {
        dies_at: Some(1),
        ..ScriptedAgent::steady([0.0, 1.0, 0.0])
    };
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), dying], 3);
    assert_eq!(s.run(ClockMode::Lockstep), Exit::Stopped);
    let sent = &s.ports.telemetry;
    assert_eq!(sent.len(), 3, "the survivor keeps stepping");
    assert_eq!(sent[0].live, vec![true, true]);
    assert_eq!(sent[1].live, vec![true, false]);
    assert!(s.sim.vehicles[1].crashed, "its body left the scene");
    assert_eq!(sent[1].commands[1], [0.0; 3]);
    assert_eq!(
        sent[2].positions[1], sent[1].positions[1],
        "nobody flies it"
    );
    assert_eq!(sent[2].positions[0], [2.0 * DT, 0.0, 2.0]);
}

/// The step board wakes the world once, on the last command it needs: it
/// must say, before each step's states go out, how many it needs, and lower
/// the count as soon as it drops an agent.
#[test]
fn lockstep_tells_the_ports_how_many_commands_each_step_needs() {
    let dying = ScriptedAgent {
        dies_at: Some(1),
        ..ScriptedAgent::steady([0.0, 1.0, 0.0])
    };
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), dying], 3);
    assert_eq!(s.run(ClockMode::Lockstep), Exit::Stopped);
    let expected = &s.ports.expected;
    assert_eq!(
        expected[..2],
        [2, 2],
        "both for step 0 and (until dropped) step 1"
    );
    assert_eq!(
        expected.last(),
        Some(&1),
        "one once the dead one is dropped"
    );
    assert!(
        expected.windows(2).all(|w| w[1] <= w[0]),
        "nobody is waited for again: {expected:?}"
    );
}

#[test]
fn every_agent_gone_ends_the_lockstep() {
    let dying = |v| ScriptedAgent {
        dies_at: Some(1),
        ..ScriptedAgent::steady(v)
    };
    let mut s = stepper(vec![dying([1.0, 0.0, 0.0]), dying([0.0, 1.0, 0.0])], 10);
    assert_eq!(s.run(ClockMode::Lockstep), Exit::NoAgents);
    assert_eq!(s.ports.telemetry.len(), 1);
}

#[test]
fn realtime_applies_the_latest_command_and_holds_it_when_none_arrives() {
    let a = answers_step_0_only([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
    let b = answers_step_0_only([0.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
    let mut s = stepper(vec![a, b], 3);
    let t0 = s.clock.now();
    assert_eq!(s.run(ClockMode::Realtime), Exit::Stopped);
    let sent = &s.ports.telemetry;
    assert_eq!(sent.len(), 3);
    for t in sent {
        assert_eq!(t.commands, vec![[2.0, 0.0, 0.0], [0.0, -1.0, 0.0]]);
    }
    assert_eq!(sent[2].positions[0], [2.0 * DT * 2.0, 0.0, 2.0]);
    // Each tick waited out its period on the clock.
    assert!(s.clock.since(t0).as_secs_f64() >= 3.0 * DT - 1e-9);
}

/// Offboard loss: a command that answers a state more than the timeout old
/// is not flown; the vehicle brakes to a hover, the other flies on.
#[test]
fn realtime_a_stale_command_brakes_its_vehicle_to_a_hover() {
    let config = StepperConfig {
        command_timeout_steps: 4,
        ..StepperConfig::default()
    };
    let a = ScriptedAgent::steady([1.0, 0.0, 0.0]);
    let b = answers_step_0_only([0.0, 1.0, 0.0], [0.0, 2.0, 0.0]);
    let mut s = stepper_with(vec![a, b], 8, config);
    assert_eq!(s.run(ClockMode::Realtime), Exit::Stopped);
    let sent = &s.ports.telemetry;
    for t in &sent[..=4] {
        assert_eq!(
            t.commands[1],
            [0.0, 2.0, 0.0],
            "step {}: still young",
            t.step
        );
        assert!(!t.failsafe[1]);
    }
    for t in &sent[5..] {
        assert_eq!(t.commands[1], [0.0; 3], "step {}: held", t.step);
        assert_eq!(t.failsafe, vec![false, true]);
    }
    let y = |k: usize| sent[k].positions[1][1];
    assert_eq!(y(7), y(6), "it hovers where it braked");
    assert_eq!(
        sent[7].commands[0],
        [1.0, 0.0, 0.0],
        "the fresh one flies on"
    );
}

/// The world's ticks are on time unless the world itself is held, and the
/// tick it was held at says by how much.
#[test]
fn realtime_a_late_tick_is_recorded() {
    let mut s = stepper(
        vec![
            ScriptedAgent::steady([1.0, 0.0, 0.0]),
            ScriptedAgent::steady([0.0, 1.0, 0.0]),
        ],
        6,
    );
    // Held 0.2 s (4 periods) while publishing step 3's states.
    s.ports.held_at = Some((3, std::time::Duration::from_millis(200)));
    assert_eq!(s.run(ClockMode::Realtime), Exit::Stopped);
    let late: Vec<u64> = s.ports.telemetry.iter().map(|t| t.late_ns).collect();
    let period_ns = (DT * 1e9) as u64;
    assert!(late[..3].iter().all(|&l| l < period_ns / 10), "{late:?}");
    assert!(
        late[3] >= 150_000_000,
        "step 3 came 0.15 s late or more: {late:?}"
    );
    assert!(
        late[4..].iter().all(|&l| l < period_ns / 10),
        "no burst: {late:?}"
    );
    assert_eq!(s.lateness.ticks, 6);
    assert_eq!(s.lateness.late_ticks, 1);
    assert!(s.lateness.worst.as_secs_f64() >= 0.15);
}

#[test]
fn realtime_does_not_wait_for_a_silent_agent() {
    let silent = ScriptedAgent {
        answer: Box::new(|_| vec![]),
        delay_waits: 0,
        dies_at: None,
    };
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), silent], 4);
    assert_eq!(s.run(ClockMode::Realtime), Exit::Stopped);
    let sent = &s.ports.telemetry;
    assert_eq!(sent.len(), 4);
    assert!(sent.iter().all(|t| t.commands[1] == [0.0; 3]));
    assert!(sent.iter().all(|t| t.live == vec![true, true]));
}

/// Asking who is gone lists every node of the run; a world whose agents
/// lag (hundreds of them on two cores) must not spend its periods doing it.
#[test]
fn a_silent_agent_is_looked_into_once_per_suspect_after_not_every_slice() {
    let silent = || ScriptedAgent {
        answer: Box::new(|_| vec![]),
        delay_waits: 0,
        dies_at: None,
    };
    // 3 s of real time: 60 periods.
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), silent()], 60);
    assert_eq!(s.run(ClockMode::Realtime), Exit::Stopped);
    let most = (3.0 / runtime::ipc::SUSPECT_AFTER.as_secs_f64()).ceil() as usize + 1;
    assert!(
        (1..=most).contains(&s.ports.listings),
        "{} listings in 3 s",
        s.ports.listings
    );
    // Lock-step: an agent that keeps the step waiting 3 s (60 slices).
    let slow = ScriptedAgent {
        delay_waits: 60,
        ..ScriptedAgent::steady([0.0, 1.0, 0.0])
    };
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), slow], 1);
    assert_eq!(s.run(ClockMode::Lockstep), Exit::Stopped);
    assert!(
        (1..=most).contains(&s.ports.listings),
        "{} listings while one step waited 3 s",
        s.ports.listings
    );
}

#[test]
fn realtime_drops_an_agent_that_died_unannounced() {
    let dying = ScriptedAgent {
        dies_at: Some(2),
        ..ScriptedAgent::steady([0.0, 1.0, 0.0])
    };
    let mut s = stepper(vec![ScriptedAgent::steady([1.0, 0.0, 0.0]), dying], 60);
    assert_eq!(s.run(ClockMode::Realtime), Exit::Stopped);
    let last = s.ports.telemetry.last().unwrap();
    assert_eq!(last.live, vec![true, false], "found by its silence");
}

#[test]
fn a_stop_ends_the_run() {
    for clock in [ClockMode::Lockstep, ClockMode::Realtime] {
        let mut s = stepper(
            vec![
                ScriptedAgent::steady([1.0, 0.0, 0.0]),
                ScriptedAgent::steady([0.0, 1.0, 0.0]),
            ],
            0,
        );
        assert_eq!(s.wait_for_start(), Err(Exit::Stopped));
        assert_eq!(s.run(clock), Exit::Stopped);
        assert!(s.ports.telemetry.is_empty(), "{clock:?}");
        let mut s = stepper(
            vec![
                ScriptedAgent::steady([1.0, 0.0, 0.0]),
                ScriptedAgent::steady([0.0, 1.0, 0.0]),
            ],
            1,
        );
        assert_eq!(s.run(clock), Exit::Stopped);
        assert_eq!(s.ports.telemetry.len(), 1, "{clock:?}");
    }
}
