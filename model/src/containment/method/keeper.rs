//! Who advances the virtual leader V, and how the others stay with it when
//! beacons arrive at different ages (real time).
//!
//! In lock-step every agent advances its own copy of V by the same rule from
//! the same step-k beacons, so all copies agree to the bit
//! ([`VirtualRule::Replicated`]). On the wall clock the beacons an agent
//! holds at its step k are of steps k−1 or k, depending on who ran first:
//! replicated copies drift apart by a step of V's motion, each agent then
//! judges the formation against its own copy, and the formation is never
//! complete for everyone again — V stops for good. So in real time one agent
//! advances V, its **keeper** ([`VirtualRule::Keeper`]): the front-right
//! leader, which already runs the shrink/restore machine and broadcasts the
//! scale. It broadcasts V (position at its step, heading, velocity) in every
//! beacon; every other agent adopts the keeper's V brought forward to its own
//! step. The keeper is a role, not a process: after a loss it is whoever the
//! survivors' formation puts at the front-right vertex, and it carries on
//! from its own copy.
//!
//! The attribute change at a goal must also come out the same everywhere,
//! but it depends on every vehicle's position. The keeper announces it
//! ([`BeaconFlags::RELABEL`]) with the step S it was decided at; every agent
//! holds and re-labels from the beacons of exactly step S (kept for a while
//! in [`Neighbours::at`]) and its own position at S — the same inputs, so
//! the same result, whenever each gets them. The keeper announces only
//! until it has re-labelled itself, and an agent late by a step or two may
//! read none of those beacons: the keeper's beacons go on naming the step
//! its current attributes came from, and an agent that finds the keeper a
//! goal ahead re-labels from that step all the same.

use std::collections::VecDeque;

use nalgebra::Vector3;
use shared::msg::{BeaconFlags, v3};

use super::{Containment, Virtual};
use crate::containment::{attribute::LeaderIndex, polygon::Heading};
use crate::method::Own;
use crate::neighbours::{HISTORY_STEPS, Neighbours};

/// Who advances the virtual leader.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VirtualRule {
    /// Every agent, identically, from the same step's beacons (lock-step).
    #[default]
    Replicated,
    /// The front-right leader; the others adopt its broadcast (real time).
    Keeper,
}

/// This vehicle's own recent positions, by step.
#[derive(Debug, Default)]
pub(super) struct Track(VecDeque<(u64, Vector3<f64>, Vector3<f64>)>);

impl Track {
    fn record(&mut self, own: &Own) {
        if self.0.len() == HISTORY_STEPS {
            self.0.pop_front();
        }
        self.0.push_back((own.step, own.position, own.velocity));
    }

    /// The earliest record of `step` or later, as the beacons have it.
    fn at(&self, step: u64) -> Option<(u64, Vector3<f64>, Vector3<f64>)> {
        let evicted = self.0.len() == HISTORY_STEPS && self.0.front()?.0 > step;
        if evicted {
            return None;
        }
        self.0.iter().find(|(s, _, _)| *s >= step).copied()
    }
}

impl Containment {
    /// Whether this agent moves V itself at its decisions.
    pub(super) fn advances_v(&self, id: u32) -> bool {
        match self.rule {
            VirtualRule::Replicated => true,
            VirtualRule::Keeper => self.is_scaler(id),
        }
    }

    /// Real time, before the laws: follows the keeper's V, goal and
    /// re-label; returns whether this agent holds still this step.
    pub(super) fn keep_up(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> bool {
        self.own_track.record(own);
        if !self.advances_v(own.id) && self.follow_keeper(own, n, goals) {
            return true;
        }
        let Some(step) = self.relabel else {
            return false;
        };
        self.holding = true;
        let positions = self.positions_at(step, n).or_else(|| {
            // Someone's beacons of that step never came: re-label from what
            // we know now rather than hold for ever (agents may disagree).
            let late = own.step > step + HISTORY_STEPS as u64 / 2;
            late.then(|| self.newest_positions(own, n)).flatten()
        });
        if let Some(positions) = positions {
            self.relabel = None;
            self.relabeled_at = Some(step);
            self.relabel_from(own.step, &positions, goals);
        }
        true
    }

    /// Adopts the keeper's V (brought forward to our step), its re-label
    /// announcement and its end of the mission; true once done.
    fn follow_keeper(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> bool {
        let keeper = self
            .holder(LeaderIndex::FRONT_RIGHT)
            .and_then(|id| n.get(id));
        let Some(b) = keeper.copied() else {
            return false;
        };
        if b.goal_index as usize >= goals.len() && !self.done {
            self.goal_index = goals.len();
            self.done = true;
            self.holding = true;
            tracing::info!(
                agent = self.id,
                step = own.step,
                "the keeper is at the last goal: holding"
            );
        }
        if self.done {
            return true;
        }
        if self.missed_the_announcement(&b) {
            tracing::info!(
                agent = self.id,
                step = own.step,
                from = b.relabel_step,
                "the keeper re-labelled unannounced to us: re-labelling alike"
            );
            self.relabel = Some(b.relabel_step);
            return false;
        }
        if b.goal_index as usize != self.goal_index {
            return false;
        }
        let age = own.step as f64 - b.stamp.step as f64;
        let velocity = v3(b.reference_velocity);
        self.v = Virtual {
            position: v3(b.reference) + age * self.dt * velocity,
            heading: Heading::from_angle(b.reference_heading),
        };
        self.v_velocity = velocity;
        if b.flags.contains(BeaconFlags::RELABEL) && self.relabel.is_none() {
            self.relabel = Some(b.relabel_step);
        }
        false
    }

    /// Whether keeper beacon `b` is a goal ahead of us with its re-label
    /// done: we read none of the beacons that announced it (on a loaded
    /// machine, the one before and the one after). It names the step it
    /// re-labelled from, whose beacons we still hold a while.
    fn missed_the_announcement(&self, b: &shared::msg::Beacon) -> bool {
        self.relabel.is_none()
            && b.goal_index as usize == self.goal_index + 1
            && !b.flags.contains(BeaconFlags::RELABEL)
    }

    /// The keeper at V's goal: the last one ends the mission; any other is
    /// announced for a re-label from this step's beacons. Everyone else
    /// waits for the keeper's word.
    pub(super) fn announce_goal(&mut self, step: u64, goals: &[Vector3<f64>]) {
        self.holding = true;
        self.v_velocity = Vector3::zeros();
        if !self.advances_v(self.id) || self.relabel.is_some() {
            return;
        }
        if self.goal_index + 1 >= goals.len() {
            self.goal_index = goals.len();
            self.done = true;
            tracing::info!(agent = self.id, step, "last goal reached: holding");
            return;
        }
        tracing::info!(
            agent = self.id,
            step,
            goal = self.goal_index,
            "goal reached: re-label announced"
        );
        self.relabel = Some(step);
    }

    /// Every vehicle's newest known position, indexed by attribute.
    fn newest_positions(&self, own: &Own, n: &Neighbours) -> Option<Vec<Vector3<f64>>> {
        tracing::warn!(
            agent = self.id,
            step = own.step,
            "re-label from the newest positions: a beacon of the agreed step is missing"
        );
        let table = self.kinematics(own, n);
        let roster = self.setup.formation.roster();
        roster
            .vehicle_attributes()
            .map(|a| table.get(&a).map(|k| k.position))
            .collect()
    }

    /// Every vehicle's position at `step` (indexed by attribute): from its
    /// earliest beacon of that step or later (our own track for us, which
    /// holds what our beacons said), brought back to `step` at its velocity;
    /// `None` while one is missing.
    fn positions_at(&self, step: u64, n: &Neighbours) -> Option<Vec<Vector3<f64>>> {
        let roster = self.setup.formation.roster();
        let back_to =
            |(at, p, v): (u64, Vector3<f64>, Vector3<f64>)| p - (at - step) as f64 * self.dt * v;
        roster
            .vehicle_attributes()
            .map(|a| {
                let id = self
                    .assignment
                    .iter()
                    .find_map(|(id, x)| (*x == a).then_some(*id))?;
                let sample = if id == self.id {
                    self.own_track.at(step)
                } else {
                    n.at(id, step)
                        .map(|b| (b.stamp.step, v3(b.position), v3(b.velocity)))
                };
                sample.map(back_to)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_track_holds_recent_steps_only() {
        let mut t = Track::default();
        for step in (0..50).filter(|s| *s != 30) {
            t.record(&Own {
                id: 0,
                step,
                position: Vector3::new(step as f64, 0.0, 0.0),
                velocity: Vector3::zeros(),
                yaw: 0.0,
            });
        }
        assert_eq!(t.at(49).map(|r| r.1.x), Some(49.0));
        assert_eq!(t.at(30).map(|r| r.0), Some(31), "step 30 was skipped");
        assert_eq!(t.at(3), None, "older than the track");
    }
}
