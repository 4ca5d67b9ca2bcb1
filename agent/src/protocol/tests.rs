//! The step protocol flown on the fake link and the fake clock, with a
//! method that only records what it was shown.

use std::time::Duration;

use nalgebra::Vector3;
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{
    Beacon, BeaconFlags, LidarScan, Mission, RunCommand, Stamp, VehicleFlags, VehicleState,
};

use super::{Ending, Pilot, PilotConfig};
use crate::link::fake::{FakeLink, Incoming};
use crate::radio::channel::Channel;
use model::method::{Method, Own};
use model::neighbours::Neighbours;
use runtime::clock::FakeClock;

/// What a method was shown at one step: (step, [(neighbour, its beacon's step)]).
type Seen = (u64, Vec<(u32, u64)>);

/// A method that records the neighbours' beacons it sees and flies +x.
#[derive(Default)]
struct Witness {
    observed: Vec<Seen>,
    decided: Vec<Seen>,
}

fn seen(step: u64, n: &Neighbours) -> Seen {
    (step, n.alive().map(|b| (b.id, b.stamp.step)).collect())
}

impl Method for Witness {
    fn observe(
        &mut self,
        own: &Own,
        _scan: Option<&LidarScan>,
        neighbours: &Neighbours,
        _goals: &[Vector3<f64>],
    ) {
        self.observed.push(seen(own.step, neighbours));
    }

    fn beacon(&self, own: &Own) -> Beacon {
        Beacon {
            attribute: 1,
            position: shared::msg::a3(&own.position),
            ..Default::default()
        }
    }

    fn decide(
        &mut self,
        own: &Own,
        neighbours: &Neighbours,
        _goals: &[Vector3<f64>],
    ) -> Vector3<f64> {
        self.decided.push(seen(own.step, neighbours));
        Vector3::x()
    }

    fn failure(&self) -> Option<&str> {
        None
    }
}

const DT: Duration = Duration::from_millis(50);

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

/// Agent 0 hearing `neighbours`, with the timing rules of a 50 ms step.
fn config(mode: ClockMode, neighbours: &[u32]) -> PilotConfig {
    PilotConfig {
        id: 0,
        mode,
        scan_every: 1,
        has_lidar: false,
        neighbours: neighbours.to_vec(),
        max_attribute: 3,
        staleness: model::failsafe::Staleness {
            after_steps: 10,
            dt: 0.05,
            command_timeout_steps: 10,
            keep_out_m: 0.8,
            contact_m: 0.3,
        },
        vehicle_timeout: Duration::from_secs(2),
        late_after: 2 * DT,
        beacon_round: None,
        period: DT,
        channel: Channel::default(),
        profile: false,
        other_clocks: Vec::new(),
    }
}

fn state(step: u64) -> Incoming {
    Incoming::State(VehicleState {
        stamp: Stamp { step, sent_ns: 0 },
        attitude: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    })
}

fn beacon(id: u32, step: u64) -> Incoming {
    Incoming::Beacon(
        id,
        Beacon {
            id,
            stamp: Stamp { step, sent_ns: 0 },
            attribute: 1,
            ..Default::default()
        },
    )
}

/// A link on which the mission and the start are in, and step 0's state.
fn started_link(clock: &FakeClock) -> FakeLink {
    let mut link = FakeLink::new(clock.clone());
    link.deliver(vec![
        Incoming::Mission(Box::new(Mission::new(&[[10.0, 0.0, 0.0]]))),
        Incoming::Control(RunCommand::Start),
        state(0),
    ]);
    link
}

/// How a flight went.
struct Flown {
    ending: Ending,
    method: Witness,
    lost: Vec<u32>,
}

fn fly(cfg: PilotConfig, link: &mut FakeLink, clock: &FakeClock) -> Flown {
    let mut method = Witness::default();
    let term = Termination::install().expect("signal handlers");
    let mut pilot = Pilot::new(cfg, link, &mut method, clock, term);
    let ending = pilot.fly();
    let n = &pilot.neighbours;
    let lost = n.expected().filter(|j| n.is_lost(*j)).collect();
    drop(pilot);
    Flown {
        ending,
        method,
        lost,
    }
}

/// The steps the agent's commands answered, and when they were sent.
fn commands(link: &FakeLink) -> Vec<(Duration, u64)> {
    link.commands
        .iter()
        .map(|(t, c)| (*t, c.answers.step))
        .collect()
}

#[test]
fn lockstep_observes_step_k_minus_1_and_decides_on_every_step_k_beacon() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    // Everything lands at once, one batch per wait, in this order.
    for batch in [
        vec![beacon(1, 0)],
        vec![beacon(2, 0)],
        // Neighbour 1 ran first: its step-1 beacon is out with our state.
        vec![state(1), beacon(1, 1)],
        vec![beacon(2, 1)],
        vec![Incoming::Control(RunCommand::Stop)],
    ] {
        link.schedule(Duration::ZERO, batch);
    }
    let f = fly(config(ClockMode::Lockstep, &[1, 2]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(
        f.method.observed,
        vec![(0, vec![]), (1, vec![(1, 0), (2, 0)])],
        "observe(k) sees exactly the step k-1 beacons"
    );
    assert_eq!(
        f.method.decided,
        vec![(0, vec![(1, 0), (2, 0)]), (1, vec![(1, 1), (2, 1)])],
        "decide(k) waits for every neighbour's step-k beacon"
    );
    assert_eq!(commands(&link).len(), 2);
    assert!(link.health_checks.is_empty(), "slow is not dead");
    assert!(f.lost.is_empty());
}

/// A link on which neighbour 1 answers steps 0 and 1 and neighbour 2's
/// death in step 0 is signalled, all 10 ms in; then a stop.
fn neighbour_2_dies_in_step_0(clock: &FakeClock) -> FakeLink {
    let mut link = started_link(clock);
    for batch in [
        vec![beacon(1, 0)],
        vec![Incoming::Dies(2)],
        vec![state(1)],
        vec![beacon(1, 1)],
        vec![Incoming::Control(RunCommand::Stop)],
    ] {
        link.schedule(ms(10), batch);
    }
    link
}

#[test]
fn lockstep_a_neighbour_whose_death_is_signalled_is_lost_at_once() {
    let clock = FakeClock::new();
    let mut link = neighbour_2_dies_in_step_0(&clock);
    let f = fly(config(ClockMode::Lockstep, &[1, 2]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(f.lost, vec![2]);
    assert_eq!(link.health_checks, vec![vec![2]]);
    assert_eq!(
        f.method.decided,
        vec![(0, vec![(1, 0)]), (1, vec![(1, 1)])],
        "it goes on without the dead one"
    );
    assert_eq!(commands(&link), vec![(ms(10), 0), (ms(10), 1)]);
}

/// The step board wakes an agent once, on the last beacon it needs: the
/// agent must say how many it needs before any can be sent, and lower the
/// count the moment it gives a neighbour up (it then reads the beacons
/// itself, since the one that completed the lower count rang no one).
#[test]
fn lockstep_tells_the_link_how_many_beacons_each_step_needs() {
    let clock = FakeClock::new();
    let mut link = neighbour_2_dies_in_step_0(&clock);
    let f = fly(config(ClockMode::Lockstep, &[1, 2]), &mut link, &clock);
    assert_eq!(f.lost, vec![2]);
    assert_eq!(
        link.expected,
        vec![(0, 2), (0, 1), (1, 1), (2, 1)],
        "2 before the start; 1 once 2 died mid-step 0, for the rest of 0 and after"
    );
    // Each need was said before the command that lets the next step begin.
    let (first_command, _) = link.commands[0];
    assert!(first_command >= ms(10));
}

#[test]
fn realtime_needs_no_count() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.schedule(DT, vec![Incoming::Control(RunCommand::Stop)]);
    fly(config(ClockMode::Realtime, &[1]), &mut link, &clock);
    assert!(link.expected.is_empty());
}

#[test]
fn lockstep_a_neighbour_that_dies_unsignalled_is_looked_into_after_a_second() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.deliver(vec![beacon(1, 0), Incoming::Vanishes(2)]);
    let later = Duration::from_secs(3);
    link.schedule(later, vec![state(1), beacon(1, 1)]);
    link.schedule(later, vec![Incoming::Control(RunCommand::Stop)]);
    let f = fly(config(ClockMode::Lockstep, &[1, 2]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(f.lost, vec![2]);
    let sent = commands(&link);
    assert_eq!(sent.len(), 2);
    assert_eq!(
        sent[0].0,
        runtime::ipc::SUSPECT_AFTER,
        "it waited, then looked"
    );
    assert_eq!(sent[1], (later, 1));
}

/// Real time: both neighbours heard in step 0; in step 1 neighbour 2's
/// beacon comes 30 ms after the state; then a stop.
fn neighbour_2_late_in_step_1(clock: &FakeClock) -> FakeLink {
    let mut link = started_link(clock);
    link.schedule(ms(5), vec![beacon(1, 0), beacon(2, 0)]);
    link.schedule(ms(50), vec![state(1)]);
    link.schedule(ms(52), vec![beacon(1, 1)]);
    link.schedule(ms(80), vec![beacon(2, 1)]);
    link.schedule(ms(100), vec![state(2)]);
    link.schedule(ms(101), vec![beacon(1, 2), beacon(2, 2)]);
    link.schedule(ms(150), vec![Incoming::Control(RunCommand::Stop)]);
    link
}

#[test]
fn realtime_decides_at_once_on_the_freshest_beacons_and_keeps_a_late_neighbour() {
    let clock = FakeClock::new();
    let mut link = neighbour_2_late_in_step_1(&clock);
    let f = fly(config(ClockMode::Realtime, &[1, 2]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(
        commands(&link),
        vec![(ms(0), 0), (ms(50), 1), (ms(100), 2)],
        "every step is answered as its state comes: nobody waits a beacon round"
    );
    assert_eq!(
        f.method.decided,
        vec![(1, vec![(1, 0), (2, 0)]), (2, vec![(1, 1), (2, 1)])],
        "step 0 holds (nobody heard yet); then each step decides on what is in"
    );
    assert!(f.lost.is_empty(), "late is not lost");
    assert!(link.health_checks.is_empty(), "no death was signalled");
}

#[test]
fn realtime_with_a_beacon_round_decides_when_the_step_is_heard_or_the_round_is_over() {
    let clock = FakeClock::new();
    let mut link = neighbour_2_late_in_step_1(&clock);
    let round = DT / 4;
    let cfg = PilotConfig {
        beacon_round: Some(round),
        ..config(ClockMode::Realtime, &[1, 2])
    };
    let f = fly(cfg, &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(
        commands(&link),
        vec![(ms(5), 0), (ms(50) + round, 1), (ms(101), 2)],
        "step 1 is decided when the beacon round is over"
    );
    assert_eq!(f.method.decided[1], (1, vec![(1, 1), (2, 0)]));
    assert_eq!(
        f.method.observed[2],
        (2, vec![(1, 1), (2, 1)]),
        "the late beacon is taken in"
    );
    assert!(f.lost.is_empty(), "late is not lost");
    assert_eq!(
        link.expected,
        vec![(0, 2), (1, 2), (2, 2), (3, 2)],
        "each round tells the link the next step's count, so the last beacon rings"
    );
}

#[test]
fn realtime_a_signalled_death_is_lost_at_the_next_step_not_after_the_silence() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.deliver(vec![beacon(1, 0), beacon(2, 0)]);
    link.schedule(ms(50), vec![state(1), beacon(1, 1), beacon(2, 1)]);
    link.schedule(ms(70), vec![Incoming::Dies(2)]);
    link.schedule(ms(100), vec![state(2), beacon(1, 2)]);
    link.schedule(ms(150), vec![Incoming::Control(RunCommand::Stop)]);
    let f = fly(config(ClockMode::Realtime, &[1, 2]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(f.lost, vec![2]);
    // The first look asks after the vehicle only (the death rang while the
    // agent waited for its state), the second after every neighbour.
    assert_eq!(
        link.health_checks,
        vec![vec![], vec![1, 2]],
        "one look at the neighbours, at step 2, at every one not lost"
    );
    assert_eq!(f.method.decided.last().map(|d| d.0), Some(2));
}

/// Neighbour `id`'s beacon of `step`, sent from `position`.
fn beacon_at(id: u32, step: u64, position: [f64; 3]) -> Incoming {
    let Incoming::Beacon(_, mut b) = beacon(id, step) else {
        unreachable!()
    };
    b.position = position;
    Incoming::Beacon(id, b)
}

/// Real time: neighbour 1 answers every step from far away; neighbour 2,
/// heard once at step 0 from `at_2`, falls silent (a stalled process) for
/// 12 steps; then a stop.
fn neighbour_2_silent(clock: &FakeClock, at_2: [f64; 3]) -> FakeLink {
    let mut link = started_link(clock);
    link.deliver(vec![
        beacon_at(1, 0, [0.0, 9.0, 0.0]),
        beacon_at(2, 0, at_2),
    ]);
    for step in 1..=12 {
        let t = DT * step as u32;
        link.schedule(t, vec![state(step), beacon_at(1, step, [0.0, 9.0, 0.0])]);
    }
    link.schedule(ms(640), vec![Incoming::Control(RunCommand::Stop)]);
    link
}

/// The x part of each command the agent sent, by the step it answered.
fn command_x(link: &FakeLink) -> Vec<(u64, f64)> {
    link.commands
        .iter()
        .map(|(_, c)| (c.answers.step, c.velocity[0]))
        .collect()
}

#[test]
fn realtime_a_silent_neighbour_is_late_never_lost() {
    let clock = FakeClock::new();
    let mut link = neighbour_2_silent(&clock, [0.0, -9.0, 0.0]);
    let f = fly(config(ClockMode::Realtime, &[1, 2]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert!(f.lost.is_empty(), "600 ms of silence from a living process");
    assert_eq!(commands(&link).len(), 13, "no step is skipped");
    let (step, last) = f.method.decided.last().expect("decided");
    assert_eq!((*step, last.as_slice()), (12, &[(1, 12), (2, 0)][..]));
    // Far away, the stale neighbour changes nothing: +x all along.
    assert!(command_x(&link)[1..].iter().all(|(_, x)| *x == 1.0));
    assert!(
        link.health_checks.iter().all(|asked| asked == &[2]),
        "only the late one is looked into: {:?}",
        link.health_checks
    );
}

#[test]
fn realtime_a_stale_neighbour_ahead_is_not_flown_into() {
    let clock = FakeClock::new();
    // Neighbour 2 last heard 0.5 m ahead (+x), where the method flies.
    let mut link = neighbour_2_silent(&clock, [0.5, 0.0, 0.0]);
    let f = fly(config(ClockMode::Realtime, &[1, 2]), &mut link, &clock);
    assert!(f.lost.is_empty());
    let x = command_x(&link);
    // Stale past 10 steps (0.5 s): from step 11 on nothing closes on it.
    assert!(x[1..=10].iter().all(|(_, x)| *x == 1.0), "{x:?}");
    assert_eq!(&x[11..], &[(11, 0.0), (12, 0.0)]);
}

#[test]
fn realtime_a_command_closing_on_a_neighbour_is_leased_short() {
    let clock = FakeClock::new();
    // Neighbour 2 at rest 0.62 m ahead: flying at it at 1 m/s, we touch
    // it (0.3 m) in 0.32 s, 6.4 steps.
    let mut link = neighbour_2_silent(&clock, [0.62, 0.0, 0.0]);
    fly(config(ClockMode::Realtime, &[1, 2]), &mut link, &clock);
    let rt: Vec<(u64, u32)> = link
        .commands
        .iter()
        .map(|(_, c)| (c.answers.step, c.lease_steps))
        .collect();
    // Six whole steps to contact, one to stop: five flown blind.
    assert!(rt[1..=10].iter().all(|(_, l)| *l == 5), "{rt:?}");
    // Stale from step 11 on, it is not closed on: the whole timeout.
    assert_eq!(&rt[11..], &[(11, 10), (12, 10)]);
}

#[test]
fn a_late_world_is_waited_for_never_given_up() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.schedule(ms(1), vec![beacon(1, 0)]);
    // Twenty seconds without a state: the world lives, only late.
    link.schedule(Duration::from_secs(20), vec![state(1), beacon(1, 1)]);
    link.schedule(
        Duration::from_secs(20),
        vec![Incoming::Control(RunCommand::Stop)],
    );
    let f = fly(config(ClockMode::Realtime, &[1]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert_eq!(commands(&link).len(), 2, "it flew on once the state came");
}

#[test]
fn a_stop_mid_round_ends_the_flight_with_a_signing_off_beacon() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.schedule(ms(200), vec![Incoming::Control(RunCommand::Stop)]);
    let f = fly(config(ClockMode::Lockstep, &[1]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert!(link.ready);
    assert!(link.commands.is_empty(), "step 0 was never decided");
    let flags: Vec<(u64, BeaconFlags)> = link
        .broadcasts
        .iter()
        .map(|(_, b)| (b.stamp.step, b.flags))
        .collect();
    assert_eq!(
        flags,
        vec![(0, BeaconFlags::empty()), (0, BeaconFlags::SIGNING_OFF)]
    );
}

#[test]
fn a_stop_before_the_start_ends_the_flight_having_sent_nothing() {
    let clock = FakeClock::new();
    let mut link = FakeLink::new(clock.clone());
    link.schedule(ms(70), vec![Incoming::Control(RunCommand::Stop)]);
    let f = fly(config(ClockMode::Lockstep, &[1]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Stopped);
    assert!(link.broadcasts.is_empty() && link.commands.is_empty());
}

#[test]
fn a_crashed_vehicle_ends_the_flight_and_signs_off() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.schedule(ms(1), vec![beacon(1, 0)]);
    let Incoming::State(mut crashed) = state(1) else {
        unreachable!()
    };
    crashed.flags = VehicleFlags::CRASHED;
    link.schedule(ms(50), vec![Incoming::State(crashed)]);
    let f = fly(config(ClockMode::Lockstep, &[1]), &mut link, &clock);
    assert_eq!(f.ending, Ending::Crashed);
    let (_, bye) = link.broadcasts.last().expect("a sign-off");
    assert!(bye.flags.contains(BeaconFlags::SIGNING_OFF));
    assert_eq!(bye.stamp.step, 1);
}

#[test]
fn a_vehicle_whose_world_died_is_lost() {
    let clock = FakeClock::new();
    let mut link = started_link(&clock);
    link.schedule(ms(1), vec![beacon(1, 0)]);
    link.schedule(ms(30), vec![Incoming::VehicleGone]);
    let f = fly(config(ClockMode::Lockstep, &[1]), &mut link, &clock);
    assert_eq!(f.ending, Ending::VehicleLost);
    assert_eq!(commands(&link), vec![(ms(1), 0)]);
}
