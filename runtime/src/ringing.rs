//! Whom a sender wakes after publishing, in lock-step and in real time:
//! one rule for every sender on a host. The agent's link follows it for
//! its own beacons and commands, and the bridge follows it when it
//! publishes a remote sender's message here, so that no process can tell a
//! remote peer from a local one (ARCHITECTURE.md, "Step protocol" and
//! "Hosts").
//!
//! * A sender counts its arrival on the [`StepBoard`] and rings the owner
//!   only if it completed the owner's need.
//! * Without a board (real time, but a beacon round's beacons) it rings no
//!   one: the owner reads the newest when it wakes.
//! * A sign-off is no step's beacon: it rings everyone at once.

use crate::ipc::{Doorbell, Wake};
use crate::step_board::{BoardError, Seat, StepBoard};
use shared::clock::ClockMode;
use shared::msg::{Beacon, BeaconFlags};

/// Whom beacons and commands wake on this host.
pub enum Ringing {
    /// Lock-step: the last neighbour beacon of a step wakes each neighbour,
    /// the last command of a step wakes the world.
    Lockstep(StepBoard),
    /// Real time with a beacon round: the last beacon of a step wakes a
    /// neighbour waiting out its round; commands wake no one (the world
    /// takes the newest at its tick).
    BeaconRound(StepBoard),
    /// Real time on the freshest beacons: nothing rings; the world's tick
    /// wakes each agent once a step.
    Silent,
}

impl Ringing {
    /// The rule for `clock` (with or without a beacon round), its board
    /// opened under the run's `prefix` for `vehicles` seats where one
    /// counts.
    pub fn open(
        clock: ClockMode,
        beacon_round: bool,
        prefix: &str,
        vehicles: usize,
    ) -> Result<Self, BoardError> {
        Ok(match (clock, beacon_round) {
            (ClockMode::Lockstep, _) => Self::Lockstep(StepBoard::open(prefix, vehicles)?),
            (ClockMode::Realtime, true) => Self::BeaconRound(StepBoard::open(prefix, vehicles)?),
            (ClockMode::Realtime, false) => Self::Silent,
        })
    }

    /// The board beacons count on, if any.
    fn beacon_board(&self) -> Option<&StepBoard> {
        match self {
            Self::Lockstep(b) | Self::BeaconRound(b) => Some(b),
            Self::Silent => None,
        }
    }

    /// Before a step's beacons: `owner` waits for `need` of them.
    pub fn expect_beacons(&self, owner: u32, need: u32) {
        if let Some(board) = self.beacon_board() {
            board.expect(Seat::Agent(owner), need);
        }
    }

    /// After publishing beacon `b`: rings each neighbour `(id, bell)` whose
    /// count it completes.
    pub fn after_beacon<'a>(
        &self,
        b: &Beacon,
        neighbours: impl IntoIterator<Item = (u32, &'a Doorbell)>,
    ) {
        let counted = !b.flags.contains(BeaconFlags::SIGNING_OFF);
        for (j, bell) in neighbours {
            let last = match self.beacon_board() {
                _ if !counted => true,
                Some(board) => board.arrive(Seat::Agent(j), b.stamp.step),
                None => false,
            };
            if last {
                bell.ring(Wake::Beacon);
            }
        }
    }

    /// After publishing a command of step `step`: rings the world if it was
    /// the last it needs (lock-step only; in real time the world takes the
    /// newest at its tick).
    pub fn after_command(&self, step: u64, world: &Doorbell) {
        if let Self::Lockstep(board) = self
            && board.arrive(Seat::World, step)
        {
            world.ring(Wake::Command);
        }
    }
}
