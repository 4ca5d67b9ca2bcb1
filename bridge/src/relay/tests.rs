//! The relay over the in-memory transport, without a network: what leaves
//! a host leaves in publication order, numbered; a gap stops lock-step.

use std::cell::RefCell;
use std::collections::{BTreeSet, VecDeque};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;

use model::scenario::Scenario;
use shared::msg::{Beacon, Command, Ready, Stamp, VehicleState};

use super::*;
use crate::outbound::{Drains, Tap};
use crate::transport::memory::MemoryHub;

/// Four vehicles in a line, each hearing its nearest (0-1-2-3); 2 and 3
/// fly on host b.
fn scenario() -> Scenario {
    let mut text = String::from(
        "name = \"t\"\nmethod = \"los\"\ndt = 0.05\nspeed = 1.0\ngoals = [[5.0, 0.0, 2.0]]\n\
         [[formations]]\nname = \"spread\"\nslots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }, { attribute = 3, distance = 2.0, yaw_deg = 180.0 }, { attribute = 4, distance = 3.0, yaw_deg = 180.0 }]\n\
         [comms]\ngraph = { k-nearest = 1 }\n",
    );
    for i in 0..4 {
        text += &format!(
            "[[vehicles]]\nposition = [-{i}.0, 0.0, 2.0]\nattribute = {}\n",
            i + 1
        );
        if i >= 2 {
            text += "host = \"b\"\n";
        }
    }
    Scenario::parse(&text, "t.toml").unwrap()
}

/// What the fake local processes have published and the bridge not taken.
#[derive(Default)]
struct Published {
    states: VecDeque<VehicleState>,
    beacons: VecDeque<Beacon>,
    commands: VecDeque<Command>,
    /// Monotonic send time, ns.
    clock: u64,
    /// Steps published so far.
    steps: u64,
}

/// Steps the fake processes publish.
const STEPS: u64 = 20;

impl Published {
    fn is_empty(&self) -> bool {
        self.states.is_empty() && self.beacons.is_empty() && self.commands.is_empty()
    }

    fn stamp(&mut self) -> Stamp {
        self.clock += 1;
        Stamp {
            step: self.steps,
            sent_ns: self.clock,
        }
    }
}

/// The local processes' next step, published in their order.
type Step = fn(&mut Published);

/// A topic the fake processes publish on. The bridge races them: whenever
/// it finds a topic empty while it has taken all they published, they
/// publish their next step, between two of its drains.
struct FakeTap<T> {
    published: Rc<RefCell<Published>>,
    next_step: Step,
    pick: fn(&mut Published) -> Option<T>,
}

impl<T> Tap<T> for FakeTap<T> {
    fn take(&self) -> Option<T> {
        let mut p = self.published.borrow_mut();
        let got = (self.pick)(&mut p);
        if got.is_none() && p.is_empty() && p.steps < STEPS {
            (self.next_step)(&mut p);
            p.steps += 1;
        }
        got
    }
}

fn fake<T: 'static>(
    published: &Rc<RefCell<Published>>,
    next_step: Step,
    pick: fn(&mut Published) -> Option<T>,
) -> Box<dyn Tap<T>> {
    Box::new(FakeTap {
        published: published.clone(),
        next_step,
        pick,
    })
}

/// Gathers until the fake processes are done, sending over the memory
/// transport from `plan`'s host; returns the frames `to` receives, each
/// with its sequence number.
fn relay_outbound(plan: &VehiclePlacement, drains: Drains, sensed: &[u32]) -> Vec<(u64, Packet)> {
    let hub = MemoryHub::default();
    let to = if plan.is_main() { "b" } else { MAIN_HOST };
    let mut inlet = hub.host(to).inlet().unwrap();
    let here = hub.host(&plan.me);
    let streams = Streams::declare(&here, &plan.me, &plan.peers(), None).unwrap();
    let mut taps = Taps::new(drains, plan, None, Arc::new(AtomicU64::new(0)));
    for _ in 0..4 * STEPS {
        for o in taps.gather(sensed) {
            for host in &o.to {
                streams.send(host, &o.frame);
            }
        }
    }
    std::iter::from_fn(|| inlet.next(Duration::ZERO).unwrap())
        .map(|d| {
            assert_eq!(d.from, plan.me);
            let e = wire::decode(&d.bytes).unwrap();
            (e.seq, e.frame)
        })
        .collect()
}

fn seqs(frames: &[(u64, Packet)]) -> Vec<u64> {
    frames.iter().map(|(seq, _)| *seq).collect()
}

#[test]
fn a_joined_host_drains_commands_before_beacons_so_none_leaves_before_its_beacon() {
    let plan = VehiclePlacement::new(&scenario(), "b");
    let published = Rc::new(RefCell::new(Published::default()));
    // Agent 2's step: its beacon, then its command.
    let agent: Step = |p| {
        let stamp = p.stamp();
        p.beacons.push_back(Beacon {
            stamp,
            id: 2,
            ..Default::default()
        });
        let stamp = p.stamp();
        p.commands.push_back(Command {
            stamp,
            id: 2,
            ..Default::default()
        });
    };
    let drains = Drains {
        beacons: [(2, fake(&published, agent, |p| p.beacons.pop_front()))].into(),
        commands: [(2, fake(&published, agent, |p| p.commands.pop_front()))].into(),
        ..Drains::default()
    };
    let frames = relay_outbound(&plan, drains, &[]);
    assert_eq!(seqs(&frames), (0..2 * STEPS).collect::<Vec<_>>());
    let mut beacons = BTreeSet::new();
    for (_, frame) in &frames {
        match frame {
            Packet::Beacon(b) => assert!(beacons.insert(b.stamp.step)),
            Packet::Command(c) => assert!(
                beacons.contains(&c.stamp.step),
                "command {} left before its beacon",
                c.stamp.step
            ),
            other => panic!("{other:?} crossed"),
        }
    }
    assert_eq!(beacons.len() as u64, STEPS);
}

#[test]
fn the_main_host_drains_beacons_before_sensors_so_none_leaves_before_its_state() {
    let plan = VehiclePlacement::new(&scenario(), MAIN_HOST);
    let published = Rc::new(RefCell::new(Published::default()));
    // The world's state of remote vehicle 2, then local agent 1's beacon
    // of the same step (its neighbour 2 flies on b).
    let world_then_agent: Step = |p| {
        let stamp = p.stamp();
        p.states.push_back(VehicleState {
            stamp,
            id: 2,
            ..Default::default()
        });
        let stamp = p.stamp();
        p.beacons.push_back(Beacon {
            stamp,
            id: 1,
            ..Default::default()
        });
    };
    let drains = Drains {
        states: [(
            2,
            fake(&published, world_then_agent, |p| p.states.pop_front()),
        )]
        .into(),
        beacons: [(
            1,
            fake(&published, world_then_agent, |p| p.beacons.pop_front()),
        )]
        .into(),
        ..Drains::default()
    };
    let frames = relay_outbound(&plan, drains, &[2]);
    assert_eq!(seqs(&frames), (0..2 * STEPS).collect::<Vec<_>>());
    let mut states = BTreeSet::new();
    for (_, frame) in &frames {
        match frame {
            Packet::State(s) => assert!(states.insert(s.stamp.step)),
            Packet::Beacon(b) => assert!(
                states.contains(&b.stamp.step),
                "beacon {} left before the state of its step",
                b.stamp.step
            ),
            other => panic!("{other:?} crossed"),
        }
    }
    assert_eq!(states.len() as u64, STEPS);
}

#[test]
fn frames_cross_whole_and_numbered_in_the_order_sent() {
    let hub = MemoryHub::default();
    let mut inlet = hub.host(MAIN_HOST).inlet().unwrap();
    let streams = Streams::declare(&hub.host("b"), "b", &[MAIN_HOST.to_string()], None).unwrap();
    let sent = [
        Packet::Ready(Ready {
            stamp: Stamp::now(0),
            id: 2,
            _pad: 0,
        }),
        Packet::Command(Command {
            stamp: Stamp::now(4),
            id: 3,
            velocity: [1.0, -2.0, 0.5],
            ..Default::default()
        }),
        Packet::Lost(3),
    ];
    for frame in &sent {
        streams.send(MAIN_HOST, frame);
    }
    for (seq, frame) in sent.iter().enumerate() {
        let d = inlet.next(Duration::ZERO).unwrap().expect("a frame");
        assert_eq!(d.from, "b");
        let e = wire::decode(&d.bytes).unwrap();
        assert_eq!(e.seq, seq as u64);
        assert_eq!(
            wire::encode(0, &e.frame).unwrap(),
            wire::encode(0, frame).unwrap()
        );
    }
    assert_eq!(inlet.next(Duration::ZERO).unwrap(), None);
}

/// A run's iceoryx2 and step board of its own, removed at the end.
struct LocalRun {
    prefix: String,
    dir: PathBuf,
}

impl LocalRun {
    fn new(tag: u32) -> Self {
        // A number where a run has its orchestrator's pid: one root each.
        let prefix = format!("swarmpass_{}{tag:02}_", std::process::id());
        StepBoard::create(&prefix, scenario().vehicles.len()).unwrap();
        let dir = std::env::temp_dir().join(&prefix);
        std::fs::create_dir_all(&dir).unwrap();
        Self { prefix, dir }
    }

    fn ipc(&self) -> LocalIpc {
        LocalIpc {
            cfg: runtime::ipc::run_config(&self.prefix).unwrap(),
            prefix: self.prefix.clone(),
        }
    }
}

impl Drop for LocalRun {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(runtime::ipc::run_root(&self.prefix));
        let _ = std::fs::remove_dir_all(&self.dir);
        // What iceoryx2 leaves in /dev/shm under the run's prefix.
        for e in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[test]
fn a_gap_in_a_stream_stops_lock_step_naming_the_host() {
    let run = LocalRun::new(1);
    let plan = VehiclePlacement::new(&scenario(), MAIN_HOST);
    let hub = MemoryHub::default();
    let main = hub.host(MAIN_HOST);
    // Host b listens (the main host tells it what it must), and sends
    // frames 0 and 2: frame 1 never comes.
    let _b_listens = hub.host("b").inlet().unwrap();
    let to_main = hub.host("b").outlet(MAIN_HOST).unwrap();
    let b = std::thread::spawn(move || {
        while !to_main.peer_listens() {
            std::thread::sleep(Duration::from_millis(5));
        }
        for (seq, id) in [(0, 2), (2, 3)] {
            let ready = Packet::Ready(Ready {
                stamp: Stamp::now(0),
                id,
                _pad: 0,
            });
            to_main.send(wire::encode(seq, &ready).unwrap()).unwrap();
        }
    });
    let side = Side::Main {
        hosts_dir: run.dir.clone(),
        profile: None,
    };
    let term = Termination::install().unwrap();
    let relay = Relay::new(&plan, &main, run.ipc(), ClockMode::Lockstep, side, term).unwrap();
    let err = relay.run(|| Ok(())).unwrap_err();
    b.join().unwrap();
    assert!(
        matches!(&err, BridgeError::OutOfSequence { host, got: 2, expected: 1 } if host == "b"),
        "{err}"
    );
    assert!(err.to_string().contains("lock-step cannot go on"), "{err}");
}
