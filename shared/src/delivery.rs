//! What a sender does after publishing, in lock-step and in real time: count
//! its arrival on the step board and ring the owner only if it completed
//! the owner's need; without a board (real time, but a beacon round's
//! beacons) ring no one, the owner reads the newest when it wakes. The bridge does
//! exactly this when it publishes a remote sender's message on its host, so
//! that no process can tell a remote peer from a local one (ARCHITECTURE.md,
//! "Step protocol" and "Hosts"); the agent's link does the same inline.

use crate::ipc::{Doorbell, Wake};
use crate::msg::{Beacon, BeaconFlags};
use crate::step_board::{Seat, StepBoard};

/// After publishing beacon `b`: rings each neighbour `(id, bell)` whose
/// count on `board` it completes (none without a board). A sign-off is no
/// step's beacon: it rings everyone.
pub fn after_beacon<'a>(
    board: Option<&StepBoard>,
    b: &Beacon,
    neighbours: impl IntoIterator<Item = (u32, &'a Doorbell)>,
) {
    let counted = !b.flags.contains(BeaconFlags::SIGNING_OFF);
    for (j, bell) in neighbours {
        let last = match board {
            _ if !counted => true,
            Some(board) => board.arrive(Seat::Agent(j), b.stamp.step),
            None => false,
        };
        if last {
            bell.ring(Wake::Beacon);
        }
    }
}

/// After publishing a command of step `step`: rings the world if it was the
/// last it needs on the lock-step `board` (real time: no board, no ring; the
/// world takes the newest at its tick).
pub fn after_command(board: Option<&StepBoard>, step: u64, world: &Doorbell) {
    if board.is_some_and(|b| b.arrive(Seat::World, step)) {
        world.ring(Wake::Command);
    }
}
