//! Garbage through the fake link: unfit beacons (NaN, ±inf, huge numbers,
//! another's id, a step not begun or long past, flags never defined, an
//! attribute out of range, a forged sign-off or dropped slot, a stranger's
//! channel) before a neighbour's real beacon every step, and unfit states
//! and scans from the vehicle. Nothing panics, every unfit message is
//! discarded and counted, and the fit agent commands exactly what it
//! commands without them.

use std::time::Duration;

use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{
    Beacon, BeaconFlags, Command, LidarScan, MAX_BEAMS, Mission, RunCommand, Stamp, VehicleState,
};

use super::{Ending, Pilot, PilotConfig};
use crate::link::fake::{FakeLink, Incoming};
use crate::radio::channel::Channel;
use model::method::{Method, Own};
use model::neighbours::Neighbours;
use runtime::clock::FakeClock;

const STEPS: u64 = 8;
const MAX_ATTRIBUTE: u32 = 3;

/// Flies toward the mean of its neighbours' positions: any beacon taken in
/// that should not have been moves its command.
#[derive(Default)]
struct Averager {
    scans_seen: usize,
}

impl Method for Averager {
    fn observe(&mut self, _: &Own, scan: Option<&LidarScan>, _: &Neighbours, _: &[Vector3<f64>]) {
        self.scans_seen += usize::from(scan.is_some());
    }

    fn beacon(&self, own: &Own) -> Beacon {
        Beacon {
            attribute: 1,
            position: shared::msg::a3(&own.position),
            ..Default::default()
        }
    }

    fn decide(&mut self, own: &Own, n: &Neighbours, _: &[Vector3<f64>]) -> Vector3<f64> {
        let (sum, count) = n.alive().fold((Vector3::zeros(), 0.0), |(s, c), b| {
            (
                s + shared::msg::v3(b.position) + shared::msg::v3(b.velocity),
                c + 1.0,
            )
        });
        sum / f64::max(count, 1.0) - own.position
    }

    fn failure(&self) -> Option<&str> {
        None
    }
}

fn pilot_config(has_lidar: bool) -> PilotConfig {
    PilotConfig {
        id: 0,
        mode: ClockMode::Lockstep,
        scan_every: 1,
        has_lidar,
        neighbours: vec![1, 2],
        max_attribute: MAX_ATTRIBUTE,
        staleness: model::failsafe::Staleness {
            after_steps: 10,
            dt: 0.05,
            command_timeout_steps: 10,
            keep_out_m: 0.8,
            contact_m: 0.3,
        },
        vehicle_timeout: Duration::from_secs(2),
        late_after: Duration::from_millis(100),
        beacon_round: Some(Duration::from_millis(12)),
        period: Duration::from_millis(50),
        channel: Channel::default(),
        profile: false,
        other_clocks: Vec::new(),
    }
}

fn fit_state(step: u64) -> VehicleState {
    VehicleState {
        stamp: Stamp { step, sent_ns: 0 },
        attitude: [1.0, 0.0, 0.0, 0.0],
        position: [0.1 * step as f64, 0.0, 2.0],
        ..Default::default()
    }
}

fn fit_beacon(id: u32, step: u64) -> Beacon {
    Beacon {
        id,
        stamp: Stamp { step, sent_ns: 0 },
        attribute: id + 1,
        position: [id as f64, 0.5 * step as f64, 2.0],
        velocity: [0.0, 0.5, 0.0],
        ..Default::default()
    }
}

fn fit_scan(step: u64) -> Box<LidarScan> {
    Box::new(LidarScan {
        stamp: Stamp { step, sent_ns: 0 },
        beams: 8,
        max_range: 4.0,
        ..Default::default()
    })
}

/// One way a beacon is unfit.
#[derive(Debug, Clone, Copy)]
enum BeaconFlaw {
    /// `value` in field `field` (position, velocity, reference, ...).
    Number {
        field: usize,
        value: f64,
    },
    WrongId {
        id: u32,
    },
    Future {
        ahead: u64,
    },
    /// Older than the newest already taken from that neighbour.
    Stale,
    UndefinedFlags {
        bits: u32,
    },
    Attribute {
        value: u32,
    },
    /// `SIGNING_OFF` or `DROPPED` under another's id.
    ForgedFlag {
        sign_off: bool,
    },
    /// On a channel the agent does not listen to.
    Stranger {
        from: u32,
    },
}

fn flaw() -> impl Strategy<Value = BeaconFlaw> {
    let value = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e300),
        Just(-2e6)
    ];
    prop_oneof![
        3 => (0usize..8, value).prop_map(|(field, value)| BeaconFlaw::Number { field, value }),
        1 => prop_oneof![Just(0u32), Just(1), 3u32..100, Just(u32::MAX)]
            .prop_map(|id| BeaconFlaw::WrongId { id }),
        1 => prop_oneof![1u64..4, Just(u64::MAX - STEPS)].prop_map(|ahead| BeaconFlaw::Future { ahead }),
        1 => Just(BeaconFlaw::Stale),
        1 => (10u32..32).prop_map(|b| BeaconFlaw::UndefinedFlags { bits: 1 << b }),
        1 => prop_oneof![Just(MAX_ATTRIBUTE + 1), Just(u32::MAX)]
            .prop_map(|value| BeaconFlaw::Attribute { value }),
        1 => any::<bool>().prop_map(|sign_off| BeaconFlaw::ForgedFlag { sign_off }),
        1 => prop_oneof![Just(0u32), 3u32..50].prop_map(|from| BeaconFlaw::Stranger { from }),
    ]
}

/// The unfit beacon `flaw` makes of neighbour 2's step-`step` beacon, and
/// the channel it arrives on.
fn forged(flaw: BeaconFlaw, step: u64) -> Incoming {
    let mut b = fit_beacon(2, step);
    let mut channel = 2;
    match flaw {
        BeaconFlaw::Number { field, value } => match field {
            0..=2 => b.position[field] = value,
            3..=5 => b.velocity[field - 3] = value,
            6 => b.reference[1] = value,
            _ => b.reference_velocity[2] = value,
        },
        BeaconFlaw::WrongId { id } => b.id = if id == 2 { 1 } else { id },
        BeaconFlaw::Future { ahead } => b.stamp.step = step + ahead,
        // Step k−1's is the newest taken (a repeat of it is not unfit);
        // before step 2 nothing is older: a step not begun instead.
        BeaconFlaw::Stale if step < 2 => b.stamp.step = step + 1,
        BeaconFlaw::Stale => b.stamp.step = step - 2,
        BeaconFlaw::UndefinedFlags { bits } => b.flags = BeaconFlags::from_bits_retain(bits),
        BeaconFlaw::Attribute { value } => b.attribute = value,
        BeaconFlaw::ForgedFlag { sign_off } => {
            b.id = 1;
            b.flags = if sign_off {
                BeaconFlags::SIGNING_OFF
            } else {
                BeaconFlags::DROPPED
            };
        }
        BeaconFlaw::Stranger { from } => channel = from,
    }
    Incoming::Beacon(channel, b)
}

/// Steps `0..STEPS` with neighbours 1 and 2, each step's batches at once:
/// `junk` (if any) lands with neighbour 2's beacon, just before it.
fn scripted(clock: &FakeClock, junk: &[BeaconFlaw]) -> FakeLink {
    let mut link = FakeLink::new(clock.clone());
    link.deliver(vec![
        Incoming::Mission(Box::new(Mission::new(&[[10.0, 0.0, 2.0]]))),
        Incoming::Control(RunCommand::Start),
        Incoming::State(fit_state(0)),
    ]);
    for k in 0..STEPS {
        let mut second: Vec<Incoming> = junk.iter().map(|f| forged(*f, k)).collect();
        second.push(Incoming::Beacon(2, fit_beacon(2, k)));
        link.schedule(Duration::ZERO, vec![Incoming::Beacon(1, fit_beacon(1, k))]);
        link.schedule(Duration::ZERO, second);
        link.schedule(Duration::ZERO, vec![Incoming::State(fit_state(k + 1))]);
    }
    link.schedule(Duration::ZERO, vec![Incoming::Control(RunCommand::Stop)]);
    link
}

/// Flies `link`: how it ended, the velocities commanded, beacons discarded.
fn fly(
    link: &mut FakeLink,
    clock: &FakeClock,
    has_lidar: bool,
) -> (Ending, Vec<[f64; 3]>, u64, Averager) {
    let mut method = Averager::default();
    let term = Termination::install().expect("signal handlers");
    let mut pilot = Pilot::new(pilot_config(has_lidar), link, &mut method, clock, term);
    let ending = pilot.fly();
    let discarded = pilot.neighbours.discarded + pilot.unfit.states + pilot.unfit.scans;
    drop(pilot);
    let velocities = link
        .commands
        .iter()
        .map(|(_, c): &(_, Command)| c.velocity)
        .collect();
    (ending, velocities, discarded, method)
}

#[test]
fn a_neighbours_garbage_is_discarded_counted_and_changes_no_command() {
    let clock = FakeClock::new();
    let (ending, clean, none, _) = fly(&mut scripted(&clock, &[]), &clock, false);
    assert_eq!(
        (ending, clean.len() as u64, none),
        (Ending::Stopped, STEPS, 0)
    );
    let mut runner = TestRunner::new(Config {
        cases: 64,
        rng_seed: RngSeed::Fixed(18),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&proptest::collection::vec(flaw(), 1..5), |junk| {
        let clock = FakeClock::new();
        let (ending, dirty, discarded, _) = fly(&mut scripted(&clock, &junk), &clock, false);
        prop_assert_eq!(ending, Ending::Stopped);
        prop_assert_eq!(&dirty, &clean, "garbage changed a command");
        prop_assert_eq!(
            discarded,
            STEPS * junk.len() as u64,
            "every unfit beacon counted"
        );
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn unfit_states_and_scans_from_the_vehicle_are_discarded_and_counted() {
    let clock = FakeClock::new();
    let mut link = FakeLink::new(clock.clone());
    let mut nan = fit_state(0);
    nan.velocity[0] = f64::NAN;
    let not_mine = VehicleState {
        id: 5,
        ..fit_state(0)
    };
    let mut overfull = fit_scan(0);
    overfull.beams = (MAX_BEAMS + 1) as u32;
    link.deliver(vec![
        Incoming::Mission(Box::new(Mission::new(&[[10.0, 0.0, 2.0]]))),
        Incoming::Control(RunCommand::Start),
    ]);
    link.schedule(Duration::ZERO, vec![Incoming::State(nan)]);
    link.schedule(Duration::ZERO, vec![Incoming::State(not_mine)]);
    link.schedule(Duration::ZERO, vec![Incoming::Scan(overfull)]);
    link.schedule(Duration::ZERO, vec![Incoming::State(fit_state(0))]);
    for id in [1, 2] {
        link.schedule(
            Duration::ZERO,
            vec![Incoming::Beacon(id, fit_beacon(id, 0))],
        );
    }
    link.schedule(
        Duration::ZERO,
        vec![Incoming::Scan(fit_scan(1)), Incoming::State(fit_state(1))],
    );
    for id in [1, 2] {
        link.schedule(
            Duration::ZERO,
            vec![Incoming::Beacon(id, fit_beacon(id, 1))],
        );
    }
    link.schedule(Duration::ZERO, vec![Incoming::Control(RunCommand::Stop)]);
    let (ending, commands, discarded, method) = fly(&mut link, &clock, true);
    assert_eq!(ending, Ending::Stopped);
    assert_eq!(commands.len(), 2, "both fit steps answered");
    assert_eq!(discarded, 3, "two states and a scan");
    assert_eq!(method.scans_seen, 1, "only the fit scan was observed");
}
