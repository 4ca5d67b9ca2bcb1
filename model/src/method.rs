//! What a swarm method must answer each step, whatever its laws.

use nalgebra::Vector3;
use shared::msg::{Beacon, LidarScan, VehicleState};

use crate::neighbours::Neighbours;

/// The agent's own vehicle at this step, from its state topic.
#[derive(Debug, Clone, Copy)]
pub struct Own {
    pub id: u32,
    pub step: u64,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub yaw: f64,
}

impl Own {
    pub fn from_state(s: &VehicleState) -> Self {
        let [w, x, y, z] = s.attitude;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        Self {
            id: s.id,
            step: s.stamp.step,
            position: shared::msg::v3(s.position),
            velocity: shared::msg::v3(s.velocity),
            yaw: q.euler_angles().2,
        }
    }
}

/// A swarm method: LOS leader-follower or formation-containment.
pub trait Method {
    /// Step k, before broadcasting: take in the agent's own scan (if this
    /// step has one) against what it knows of its neighbours so far.
    fn observe(
        &mut self,
        own: &Own,
        scan: Option<&LidarScan>,
        neighbours: &Neighbours,
        goals: &[Vector3<f64>],
    );
    /// Step k: the beacon to broadcast (stamp and id are filled in by the
    /// caller).
    fn beacon(&self, own: &Own) -> Beacon;
    /// Step k, once every living neighbour's step-k beacon is in: the
    /// velocity setpoint.
    fn decide(
        &mut self,
        own: &Own,
        neighbours: &Neighbours,
        goals: &[Vector3<f64>],
    ) -> Vector3<f64>;
    /// Why the mission cannot be flown, once the method knows.
    fn failure(&self) -> Option<&str>;
    /// Step k, after broadcasting: the radio says this step's beacon did
    /// not reach the neighbours as sent (a channel fault), so they decide
    /// step k on an older one. A method whose agents must all decide on the
    /// same inputs needs to know; the default ignores it.
    fn beacon_lost(&mut self, _step: u64) {}
    /// Real time: whether `decide` itself keeps clear of neighbours whose
    /// beacons are stale. If not, the step protocol removes from its
    /// command what closes on them ([`crate::failsafe::guard`]). A method
    /// whose vehicles yield to one another by rank must say yes and do it
    /// itself: a command changed after the decision is one that those it
    /// outranks cannot foresee, and they fly into it.
    fn keeps_clear_of_stale(&self) -> bool {
        false
    }
}
