//! Neighbours just lost, as bodies that may still be there.
//!
//! A neighbour whose agent died is dropped from the radio table at once,
//! but its body leaves the scene later: in the simulator when the world
//! notices the death (in real time a few control periods on), on real
//! hardware when it lands or falls. Until then the LiDAR still sees it, and
//! a return that no *living* neighbour explains reads as an obstacle — in
//! LOS the body of a killed leader flying on ahead of its heir looks like a
//! gap too narrow to pass. So an agent keeps each lost neighbour's last
//! beacon for a while and explains returns near where that body would be by
//! now, flying on at its last velocity.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use shared::msg::v3;

use crate::neighbours::Neighbours;

/// How long a lost neighbour's body is expected to linger, s.
pub(crate) const LINGER_S: f64 = 1.0;

/// Where a neighbour was last heard: position, velocity, step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LastHeard {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    step: u64,
}

/// The neighbours heard last step, and the ghosts of those lost since.
#[derive(Debug, Clone)]
pub(crate) struct Ghosts {
    heard: BTreeMap<u32, LastHeard>,
    /// Lost neighbour -> its last sighting and the step it was noticed lost.
    lost: BTreeMap<u32, (LastHeard, u64)>,
    linger_steps: u64,
    dt: f64,
}

impl Ghosts {
    /// For a control period of `dt` seconds.
    pub(crate) fn new(dt: f64) -> Self {
        let linger_steps = if dt > 0.0 {
            (LINGER_S / dt).ceil() as u64
        } else {
            0
        };
        Self {
            heard: BTreeMap::new(),
            lost: BTreeMap::new(),
            linger_steps,
            dt,
        }
    }

    /// Takes in the living neighbours at `step`: whoever was heard before
    /// and is gone now becomes a ghost; ghosts older than [`LINGER_S`] fade.
    pub(crate) fn update(&mut self, step: u64, n: &Neighbours) {
        // `heard` becomes the living neighbours in place: their set changes
        // rarely, so a step allocates nothing (a map built anew each step
        // did).
        for (id, last) in &self.heard {
            if n.get(*id).is_none() && n.is_lost(*id) {
                self.lost.entry(*id).or_insert((*last, step));
            }
        }
        self.heard.retain(|id, _| n.get(*id).is_some());
        for b in n.alive() {
            let s = LastHeard {
                position: v3(b.position),
                velocity: v3(b.velocity),
                step: b.stamp.step,
            };
            self.heard.insert(b.id, s);
        }
        let linger = self.linger_steps;
        self.lost
            .retain(|_, (_, noticed)| step.saturating_sub(*noticed) <= linger);
    }

    /// Where each ghost's body is at `step`, flown on at its last velocity.
    pub(crate) fn positions(&self, step: u64) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.lost.values().map(move |(s, _)| {
            let age = step.saturating_sub(s.step) as f64 * self.dt;
            s.position + age * s.velocity
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::msg::{Beacon, Stamp};

    fn beacon(id: u32, step: u64, x: f64) -> Beacon {
        Beacon {
            id,
            stamp: Stamp { step, sent_ns: 0 },
            attribute: 1,
            position: [x, 0.0, 2.0],
            velocity: [1.0, 0.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn a_lost_neighbour_lingers_flying_on_then_fades() {
        let dt = 0.1;
        let mut n = Neighbours::new([1, 2], 3);
        let mut g = Ghosts::new(dt);
        n.accept(1, beacon(1, 0, 0.0), 0);
        n.accept(2, beacon(2, 0, 5.0), 0);
        g.update(0, &n);
        assert_eq!(g.positions(0).count(), 0);
        n.mark_lost(1);
        g.update(1, &n);
        let at: Vec<f64> = g.positions(5).map(|p| p.x).collect();
        assert_eq!(at.len(), 1);
        assert!((at[0] - 0.5).abs() < 1e-12, "{at:?}");
        g.update(1 + (LINGER_S / dt).ceil() as u64, &n);
        assert_eq!(g.positions(20).count(), 1, "still within the linger time");
        g.update(2 + (LINGER_S / dt).ceil() as u64, &n);
        assert_eq!(g.positions(21).count(), 0, "faded");
    }

    #[test]
    fn a_neighbour_merely_not_heard_this_step_is_no_ghost() {
        let mut n = Neighbours::new([1], 3);
        let mut g = Ghosts::new(0.05);
        n.accept(1, beacon(1, 0, 0.0), 0);
        g.update(0, &n);
        g.update(1, &n);
        assert_eq!(g.positions(1).count(), 0);
    }
}
