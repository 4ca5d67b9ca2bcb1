//! The radio's scheduled channel faults (`[[faults]]` of kind
//! `drop-beacons` / `corrupt-beacons`): what actually leaves the agent.

use shared::fault::{FaultKind, FaultSpec, channel_hits};
use shared::msg::{Beacon, BeaconFlags};
use shared::scenario::ClockMode;

/// The outgoing channel of one agent.
#[derive(Debug, Clone, Default)]
pub struct Channel {
    faults: Vec<FaultSpec>,
    lockstep: bool,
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
    pub fn transmit(&self, mut b: Beacon) -> Option<Beacon> {
        let step = b.stamp.step;
        for f in self.faults.iter().filter(|f| f.at_step <= step) {
            match f.kind() {
                Some(FaultKind::DropBeacons { percent })
                    if channel_hits(SEED, b.id, step, percent) =>
                {
                    return self.lockstep.then(|| Beacon {
                        stamp: b.stamp,
                        id: b.id,
                        flags: BeaconFlags::DROPPED,
                        ..Default::default()
                    });
                }
                Some(FaultKind::CorruptBeacons { percent })
                    if channel_hits(SEED ^ 1, b.id, step, percent) =>
                {
                    b.position[0] = f64::NAN;
                }
                _ => {}
            }
        }
        Some(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::fault::KindName;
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
        assert!(c.transmit(beacon(9)).unwrap().flags.is_empty());
        let marked = c.transmit(beacon(10)).unwrap();
        assert_eq!(marked.flags, BeaconFlags::DROPPED);
        let rt = Channel::new(
            vec![fault(KindName::DropBeacons, 100.0, 10)],
            ClockMode::Realtime,
        );
        assert!(rt.transmit(beacon(10)).is_none());
    }

    #[test]
    fn corrupted_beacons_carry_a_nan_their_receivers_discard() {
        let c = Channel::new(
            vec![fault(KindName::CorruptBeacons, 100.0, 0)],
            ClockMode::Lockstep,
        );
        assert!(!c.transmit(beacon(3)).unwrap().is_sane(5));
    }
}
