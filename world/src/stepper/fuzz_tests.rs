//! Commands nobody fit sends (NaN, ±inf, huge, another's id, a step not
//! begun, a step already answered), put on a vehicle's command channel
//! before its real answer at every step: the world panics on none, discards
//! and counts every one, and flies both vehicles exactly as without them.

use model::scenario::Scenario;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{Command, Stamp};

use super::fake::{FakePorts, Forger, ScriptedAgent, Sent};
use super::tests::TWO_VEHICLES;
use super::{Exit, Stepper, StepperConfig};
use crate::ports::Arrival;
use crate::sim::Sim;
use runtime::clock::FakeClock;

const STEPS: usize = 12;

/// One way a command is unfit.
#[derive(Debug, Clone, Copy)]
enum CommandFlaw {
    /// `value` on `axis` (NaN, ±inf, beyond any vehicle).
    Velocity { axis: usize, value: f64 },
    /// Claims to be vehicle `id` (never its channel's).
    WrongId { id: u32 },
    /// A step `ahead` steps not yet begun.
    Future { ahead: u64 },
    /// A step before the one the vehicle last answered.
    Stale,
}

fn flaw() -> impl Strategy<Value = CommandFlaw> {
    let value = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e300),
        Just(-1e4),
        (1e3f64..1e308).prop_map(|x| x * 1.000_001),
    ];
    prop_oneof![
        (0usize..3, value).prop_map(|(axis, value)| CommandFlaw::Velocity { axis, value }),
        prop_oneof![Just(0u32), 2u32..10, Just(u32::MAX)]
            .prop_map(|id| CommandFlaw::WrongId { id }),
        prop_oneof![1u64..5, Just(u64::MAX / 2)].prop_map(|ahead| CommandFlaw::Future { ahead }),
        Just(CommandFlaw::Stale),
    ]
}

/// The unfit command `flaw` makes on vehicle `channel`'s channel at `step`.
fn forged(flaw: CommandFlaw, step: u64, channel: usize) -> Command {
    let mut c = Command {
        stamp: Stamp { step, sent_ns: 0 },
        id: channel as u32,
        velocity: [0.5, -0.5, 0.0],
        ..Default::default()
    };
    match flaw {
        CommandFlaw::Velocity { axis, value } => c.velocity[axis] = value,
        CommandFlaw::WrongId { id } => c.id = if id as usize == channel { 7 } else { id },
        CommandFlaw::Future { ahead } => c.stamp.step = step + ahead,
        // Step 0 has nothing before it: a step not begun instead.
        CommandFlaw::Stale if step < 2 => c.stamp.step = step + 1,
        CommandFlaw::Stale => c.stamp.step = step - 2,
    }
    c
}

fn fly(forge: Option<Vec<CommandFlaw>>) -> (Vec<Sent>, u64) {
    let scenario = Scenario::parse(TWO_VEHICLES, "fuzz.toml").expect("the pair parses");
    let sim = Sim::new(&scenario).expect("the pair builds");
    let clock = FakeClock::default();
    let agents = vec![
        ScriptedAgent::steady([1.0, 0.0, 0.0]),
        ScriptedAgent::steady([0.0, 1.0, 0.0]),
    ];
    let mut ports = FakePorts::new(agents, clock.clone(), STEPS);
    ports.forged = forge.map(|flaws| {
        Box::new(move |step: u64, i: usize| {
            // Vehicle 1's channel only: vehicle 0 is the fit neighbour.
            if i != 1 {
                return vec![];
            }
            let flaw = flaws[step as usize % flaws.len()];
            vec![Arrival {
                index: i,
                command: forged(flaw, step, i),
                at_ns: 0,
            }]
        }) as Forger
    });
    let term = Termination::install().expect("signal handlers");
    let mut s = Stepper::new(sim, ports, clock, term, StepperConfig::default());
    assert_eq!(s.run(ClockMode::Lockstep), Exit::Stopped);
    (std::mem::take(&mut s.ports.telemetry), s.bad_commands)
}

#[test]
fn unfit_commands_are_discarded_counted_and_change_no_trajectory() {
    let (clean, none) = fly(None);
    assert_eq!((clean.len(), none), (STEPS, 0));
    let mut runner = TestRunner::new(Config {
        cases: 64,
        rng_seed: RngSeed::Fixed(18),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&proptest::collection::vec(flaw(), 1..6), |flaws| {
        let (dirty, bad) = fly(Some(flaws));
        prop_assert_eq!(&dirty, &clean, "garbage changed a trajectory");
        // One forged command a step: steps 0..STEPS-1 answered, the stop
        // comes before the last step's state is answered.
        prop_assert!(bad >= (STEPS - 1) as u64, "only {} counted", bad);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}
