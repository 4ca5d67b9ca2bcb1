//! The radio's scheduled channel faults (`[[faults]]` of kind
//! `drop-beacons` / `corrupt-beacons`): what actually leaves the agent.

use model::fault::{FaultKind, FaultSpec, channel_hits};
use shared::clock::ClockMode;
use shared::msg::{Beacon, BeaconFlags};

/// The outgoing channel of one agent.
#[derive(Debug, Clone, Default)]
pub struct Channel {
    faults: Vec<FaultSpec>,
    lockstep: bool,
}

/// What the channel did with one beacon.
#[derive(Debug, Clone, Copy)]
pub struct Transmission {
    /// What leaves the radio: the beacon, corrupted, a `DROPPED` slot
    /// (lock-step), or nothing (lost in real time).
    pub frame: Option<Beacon>,
    /// Whether the neighbours get the beacon as it was handed in. The
    /// sender knows (a radio that hears its own slot hears what they hear):
    /// a method whose neighbours must decide on what it decides on needs to.
    pub intact: bool,
}

/// Seed of the channel's loss pattern: fixed, so runs repeat.
const SEED: u64 = 0x5EED_5A4A;

impl Channel {
    pub fn new(faults: Vec<FaultSpec>, clock: ClockMode) -> Self {
        Self {
            faults,
            lockstep: clock == ClockMode::Lockstep,
        }
    }

    /// What is sent for beacon `b`: itself, corrupted, nothing (real time),
    /// or — in lock-step — an empty slot marked `DROPPED` so the receivers
    /// know the slot passed without it (a slotted radio knows that too).
    pub fn transmit(&self, mut b: Beacon) -> Transmission {
        let step = b.stamp.step;
        let mut intact = true;
        for f in self.faults.iter().filter(|f| f.at_step <= step) {
            match f.kind() {
                Some(FaultKind::DropBeacons { percent })
                    if channel_hits(SEED, b.id, step, percent) =>
                {
                    let frame = self.lockstep.then(|| Beacon {
                        stamp: b.stamp,
                        id: b.id,
                        flags: BeaconFlags::DROPPED,
                        ..Default::default()
                    });
                    return Transmission {
                        frame,
                        intact: false,
                    };
                }
                Some(FaultKind::CorruptBeacons { percent })
                    if channel_hits(SEED ^ 1, b.id, step, percent) =>
                {
                    b.position[0] = f64::NAN;
                    intact = false;
                }
                _ => {}
            }
        }
        Transmission {
            frame: Some(b),
            intact,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::fault::KindName;
    use shared::msg::Stamp;

    fn fault(kind: KindName, percent: f64, at_step: u64) -> FaultSpec {
        FaultSpec {
            agent: 1,
            at_step,
            kind,
            ms: None,
            percent: Some(percent),
        }
    }

    fn beacon(step: u64) -> Beacon {
        Beacon {
            id: 1,
            stamp: Stamp { step, sent_ns: 0 },
            attribute: 2,
            ..Default::default()
        }
    }

    #[test]
    fn drops_from_the_fault_step_on_as_marked_slots_in_lockstep() {
        let c = Channel::new(
            vec![fault(KindName::DropBeacons, 100.0, 10)],
            ClockMode::Lockstep,
        );
        let before = c.transmit(beacon(9));
        assert!(before.intact && before.frame.unwrap().flags.is_empty());
        let marked = c.transmit(beacon(10));
        assert!(!marked.intact);
        assert_eq!(marked.frame.unwrap().flags, BeaconFlags::DROPPED);
        let rt = Channel::new(
            vec![fault(KindName::DropBeacons, 100.0, 10)],
            ClockMode::Realtime,
        );
        assert!(rt.transmit(beacon(10)).frame.is_none());
    }

    #[test]
    fn corrupted_beacons_carry_a_nan_their_receivers_discard() {
        let c = Channel::new(
            vec![fault(KindName::CorruptBeacons, 100.0, 0)],
            ClockMode::Lockstep,
        );
        let t = c.transmit(beacon(3));
        assert!(!t.intact && !t.frame.unwrap().is_sane(5));
    }
}
