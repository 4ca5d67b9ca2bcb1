//! The agent's one seam to the outside: its own vehicle (the world's
//! topics today, a flight controller tomorrow), its radio to the neighbours
//! and the ground station. The control code sees only this trait, so beacons
//! can travel over another transport (e.g. Zenoh between hosts) by adding an
//! implementation, without touching the control laws.

#[cfg(test)]
pub(crate) mod fake;
pub mod iox;

use std::time::Duration;

use runtime::ipc::Wake;
use shared::msg::{Beacon, Command, LidarScan, Mission, RunCommand, VehicleState};

/// Peers that are known to be gone. Only a death makes a peer gone, never
/// its silence: a slow machine makes every process late.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Health {
    /// Neighbours whose process is dead or gone.
    pub dead_neighbours: Vec<u32>,
    /// The vehicle (world or hardware) is gone.
    pub vehicle_lost: bool,
}

pub trait Link {
    /// The newest state of our own vehicle, if a new one arrived.
    fn state(&mut self) -> Option<VehicleState>;
    /// Takes in scans that arrived; returns the step of the newest one held.
    fn poll_scan(&mut self) -> Option<u64>;
    /// The newest scan held.
    fn last_scan(&self) -> Option<&LidarScan>;
    /// Sends the velocity setpoint to our vehicle.
    fn command(&mut self, c: &Command);
    /// Broadcasts our beacon to whoever listens.
    fn broadcast(&mut self, b: &Beacon);
    /// Lock-step: this agent needs `need` neighbour beacons of `step`
    /// before it can decide, so only the one completing them need wake it.
    /// Said before any of them can be sent (or, after losing a neighbour
    /// mid-step, for the current step, which the agent then re-reads).
    fn expect_beacons(&mut self, step: u64, need: u32);
    /// Neighbours' beacons that arrived since the last call, each with the
    /// id of the neighbour whose channel it came on.
    fn beacons(&mut self, out: &mut Vec<(u32, Beacon)>);
    /// The mission, once it is known.
    fn mission(&mut self) -> Option<Mission>;
    /// The newest run-control command.
    fn control(&mut self) -> Option<RunCommand>;
    /// Says we are ready to fly.
    fn announce_ready(&mut self);
    /// Which of `neighbours` are gone, and whether our vehicle is. Cheap
    /// (O(1) per neighbour asked about): it may be asked every step.
    fn health(&mut self, neighbours: &[u32]) -> Health;
    /// Blocks until something arrives or `timeout` passes; says what came:
    /// the most urgent of what rang ([`Wakes::most_urgent`], the one wait
    /// result of both seams), `None` if nothing did.
    ///
    /// [`Wakes::most_urgent`]: runtime::ipc::Wakes::most_urgent
    fn wait(&mut self, timeout: Duration) -> Option<Wake>;
}
