//! An in-memory [`Link`] on a [`FakeClock`]: a test scripts what arrives
//! when (the vehicle's states, the neighbours' beacons, run control, deaths),
//! flies the step protocol against it in one thread, and reads back what the
//! agent sent. Time passes only in [`Link::wait`]: a wait that nothing
//! scripted ends moves the clock by its whole timeout, so real-time rules
//! (lateness, silence, signalled deaths) run exactly, without sleeping.

use std::collections::{BTreeSet, VecDeque};
use std::time::{Duration, Instant};

use shared::msg::{Beacon, Command, LidarScan, Mission, RunCommand, VehicleState};

use runtime::ipc::Wake;

use super::{Health, Link};
use runtime::clock::{Clock, FakeClock};

/// One thing that reaches the agent (or happens to a peer).
#[derive(Debug, Clone)]
pub(crate) enum Incoming {
    /// The vehicle's state.
    State(VehicleState),
    /// The vehicle's LiDAR scan.
    Scan(Box<LidarScan>),
    /// A beacon on neighbour `.0`'s channel.
    Beacon(u32, Beacon),
    /// The mission.
    Mission(Box<Mission>),
    /// A run-control command.
    Control(RunCommand),
    /// Neighbour `.0`'s process dies and its death is signalled (a wait
    /// reports [`Wake::PeerDied`]); [`Link::health`] lists it dead.
    Dies(u32),
    /// Neighbour `.0`'s process dies unsignalled: only [`Link::health`]
    /// finds it.
    Vanishes(u32),
    /// The vehicle (the world's node) is gone, and its death signalled.
    VehicleGone,
}

impl Incoming {
    /// What a wait reports for this arrival, if it rings at all.
    fn event(&self) -> Option<Wake> {
        match self {
            Self::State(_) | Self::Scan(_) => Some(Wake::Sensor),
            Self::Beacon(..) => Some(Wake::Beacon),
            Self::Mission(_) | Self::Control(_) => Some(Wake::Control),
            Self::Dies(_) | Self::VehicleGone => Some(Wake::PeerDied),
            Self::Vanishes(_) => None,
        }
    }
}

/// The wake a batch of arrivals makes: the most urgent, as a real inbox's
/// wait names it ([`Wake::URGENCY`]).
fn event_of(arrivals: &[Incoming]) -> Option<Wake> {
    let rank = |w: &Wake| Wake::URGENCY.iter().position(|u| u == w);
    arrivals.iter().filter_map(Incoming::event).min_by_key(rank)
}

/// Arrivals that land together, `at` after the link was made.
#[derive(Debug)]
struct Batch {
    at: Duration,
    arrivals: Vec<Incoming>,
}

/// The fake link. Outbound traffic is kept, stamped with the fake time
/// since the link was made.
#[derive(Debug)]
pub(crate) struct FakeLink {
    clock: FakeClock,
    start: Instant,
    script: VecDeque<Batch>,
    state: Option<VehicleState>,
    scan: Option<Box<LidarScan>>,
    beacons: Vec<(u32, Beacon)>,
    mission: Option<Mission>,
    control: Option<RunCommand>,
    dead: BTreeSet<u32>,
    vehicle_lost: bool,
    /// A wait past this much fake time means the agent hangs: it panics.
    pub give_up_after: Duration,
    /// Commands sent to the vehicle.
    pub commands: Vec<(Duration, Command)>,
    /// Beacons broadcast.
    pub broadcasts: Vec<(Duration, Beacon)>,
    /// Each [`Link::expect_beacons`]: the step and the beacons needed.
    pub expected: Vec<(u64, u32)>,
    /// Whether the agent said it is ready.
    pub ready: bool,
    /// Each [`Link::health`] question: the neighbours asked about.
    pub health_checks: Vec<Vec<u32>>,
    /// Each wait's event, in order.
    pub events: Vec<Option<Wake>>,
}

impl FakeLink {
    pub(crate) fn new(clock: FakeClock) -> Self {
        Self {
            start: clock.now(),
            clock,
            script: VecDeque::new(),
            state: None,
            scan: None,
            beacons: Vec::new(),
            mission: None,
            control: None,
            dead: BTreeSet::new(),
            vehicle_lost: false,
            give_up_after: Duration::from_secs(60),
            commands: Vec::new(),
            broadcasts: Vec::new(),
            expected: Vec::new(),
            ready: false,
            health_checks: Vec::new(),
            events: Vec::new(),
        }
    }

    /// Makes `arrivals` land `at` after the link was made (after the ones
    /// already scheduled for the same time). Each batch ends one wait, so
    /// batches at the same time are read by successive waits, in order.
    pub(crate) fn schedule(&mut self, at: Duration, arrivals: Vec<Incoming>) -> &mut Self {
        let i = self.script.partition_point(|b| b.at <= at);
        self.script.insert(i, Batch { at, arrivals });
        self
    }

    /// Makes `arrivals` land right away, before any wait.
    pub(crate) fn deliver(&mut self, arrivals: Vec<Incoming>) -> &mut Self {
        for a in arrivals {
            self.land(a);
        }
        self
    }

    /// Fake time since the link was made.
    pub(crate) fn elapsed(&self) -> Duration {
        self.clock.since(self.start)
    }

    fn land(&mut self, a: Incoming) {
        match a {
            Incoming::State(s) => self.state = Some(s),
            Incoming::Scan(s) => self.scan = Some(s),
            Incoming::Beacon(from, b) => self.beacons.push((from, b)),
            Incoming::Mission(m) => self.mission = Some(*m),
            Incoming::Control(c) => self.control = Some(c),
            Incoming::Dies(j) | Incoming::Vanishes(j) => {
                self.dead.insert(j);
            }
            Incoming::VehicleGone => self.vehicle_lost = true,
        }
    }
}

impl Link for FakeLink {
    fn state(&mut self) -> Option<VehicleState> {
        self.state.take()
    }

    fn poll_scan(&mut self) -> Option<u64> {
        self.scan.as_ref().map(|s| s.stamp.step)
    }

    fn last_scan(&self) -> Option<&LidarScan> {
        self.scan.as_deref()
    }

    fn command(&mut self, c: &Command) {
        self.commands.push((self.elapsed(), *c));
    }

    fn broadcast(&mut self, b: &Beacon) {
        self.broadcasts.push((self.elapsed(), *b));
    }

    fn expect_beacons(&mut self, step: u64, need: u32) {
        self.expected.push((step, need));
    }

    fn beacons(&mut self, out: &mut Vec<(u32, Beacon)>) {
        out.append(&mut self.beacons);
    }

    fn mission(&mut self) -> Option<Mission> {
        self.mission.take()
    }

    fn control(&mut self) -> Option<RunCommand> {
        self.control.take()
    }

    fn announce_ready(&mut self) {
        self.ready = true;
    }

    fn health(&mut self, neighbours: &[u32]) -> Health {
        self.health_checks.push(neighbours.to_vec());
        Health {
            dead_neighbours: neighbours
                .iter()
                .filter(|j| self.dead.contains(j))
                .copied()
                .collect(),
            vehicle_lost: self.vehicle_lost,
        }
    }

    fn wait(&mut self, timeout: Duration) -> Option<Wake> {
        let deadline = self.clock.now() + timeout;
        let event = loop {
            let due = self
                .script
                .front()
                .is_some_and(|b| self.start + b.at <= deadline);
            let Some(batch) = due.then(|| self.script.pop_front()).flatten() else {
                self.clock.advance_to(deadline);
                break None;
            };
            self.clock.advance_to(self.start + batch.at);
            let event = event_of(&batch.arrivals);
            for a in batch.arrivals {
                self.land(a);
            }
            if event.is_some() {
                break event;
            }
        };
        assert!(
            self.elapsed() <= self.give_up_after,
            "the agent is still waiting after {:?} of fake time: it hangs",
            self.give_up_after
        );
        self.events.push(event);
        event
    }
}
