//! The containment method's observe half: the agent's own LiDAR, and the
//! scaler's shrink/restore state machine (listing B.5, B.1 l. 336-368).

use nalgebra::{Vector2, Vector3};
use shared::msg::{Beacon, BeaconFlags, Failure, LidarScan};

use crate::containment::{
    attribute::LeaderIndex, scaling::ScalingDecision, scaling::ScanSummary,
    scaling::measure_corridor, scaling::path_blocked,
};
use crate::method::Own;
use crate::neighbours::Neighbours;
use crate::perception::chokepoint::{Mount, unexplained};

use super::{Containment, Look, STALL_PATIENCE_STEPS};

impl Containment {
    /// Returns nothing known explains (listing B.2): neighbours are placed
    /// where their last beacon puts them at this step, at its velocity: the
    /// scan is a step newer than their beacons, or more when one was lost
    /// on the way (a vehicle whose beacons are lost is still no obstacle).
    fn obstacle_points(
        &self,
        mount: &Mount,
        own: &Own,
        scan: &LidarScan,
        n: &Neighbours,
    ) -> Vec<Vector2<f64>> {
        let returns = mount.returns(scan, &own.position, own.yaw);
        let known: Vec<Vector3<f64>> = n
            .alive()
            .map(|b| {
                let age = own.step.saturating_sub(b.stamp.step).max(1) as f64;
                shared::msg::v3(b.position) + age * self.dt * shared::msg::v3(b.velocity)
            })
            .collect();
        unexplained(&returns, &known, None, self.setup.ignore_radius_m)
    }

    /// Whether `p` lies where the swarm at its default width would fly:
    /// across V's path within the polygon's lateral range plus the wall
    /// distance, and not behind the rear vertices. Only such returns keep
    /// the constraints shrunk ("detects anything", thesis ch. 5); a wall left
    /// behind does not.
    fn in_band(&self, p: &Vector2<f64>) -> bool {
        let local = self.v.heading.to_local(&(p - self.v.position.xy()));
        let polygon = self.setup.formation.polygon();
        let (lo, hi) = polygon.lateral_range();
        let rear = polygon.slots().iter().map(|s| s.at.x).fold(0.0, f64::min);
        let w = self.setup.clearance.wall_distance_m();
        (lo - w..=hi + w).contains(&local.y) && local.x >= rear - w
    }

    pub(super) fn look_at(
        &self,
        mount: &Mount,
        own: &Own,
        scan: &LidarScan,
        n: &Neighbours,
    ) -> Look {
        let points = self.obstacle_points(mount, own, scan, n);
        let seen = points.iter().any(|p| self.in_band(p));
        if !self.is_front(own.id) {
            return Look {
                seen,
                ..Look::default()
            };
        }
        let half_width = self.setup.clearance.path_half_width_m();
        let ahead = self.setup.formation.polygon().front_forward();
        let on_line = path_blocked(&own.position.xy(), self.v.heading, &points, half_width);
        Look {
            seen,
            blocked: on_line || points.iter().any(|p| self.in_sweep(p)),
            corridor: measure_corridor(&self.v.position.xy(), self.v.heading, &points, ahead),
        }
    }

    /// Whether `p` lies ahead of the front edge within the strip the whole
    /// polygon sweeps at the current scale, plus the wall distance. Listing
    /// B.5 looks along the front leaders' lines only, which bound the swarm
    /// for the thesis rectangle but not for a polygon wider behind its
    /// front edge (a hexagon), nor for something between the front pair.
    fn in_sweep(&self, p: &Vector2<f64>) -> bool {
        let local = self.v.heading.to_local(&(p - self.v.position.xy()));
        let polygon = self.setup.formation.polygon();
        let (lo, hi) = polygon.lateral_range();
        let s = self.setup.scaling.lateral();
        let w = self.setup.clearance.wall_distance_m();
        local.x >= polygon.front_forward() && (lo * s - w..=hi * s + w).contains(&local.y)
    }

    /// The scaler's step of the shrink/restore machine (listing B.1 l.
    /// 336-368), run only while the formation is complete so each shrink is
    /// followed before the next. Others' flags are from their last beacon.
    pub(super) fn scale_step(&mut self, step: u64, n: &Neighbours) {
        self.hold_v = false;
        // Not on the last step's beacons if some were lost on the way: V
        // held then anyway, and a neighbour whose beacon is stale is where
        // nobody knows, so its body would block the path for nothing.
        let whole = self.step_shared(step.saturating_sub(1), n);
        if !self.complete || self.done || !whole {
            return;
        }
        let partner = self
            .holder(LeaderIndex::FRONT_LEFT)
            .and_then(|id| n.get(id));
        let flag = |b: &Beacon, bit| b.flags.contains(bit);
        let summary = ScanSummary {
            front_blocked: self.look.blocked
                || partner.is_some_and(|b| flag(b, BeaconFlags::PATH_BLOCKED)),
            any_detection: self.look.seen || n.alive().any(|b| flag(b, BeaconFlags::OBSTACLE_SEEN)),
            corridor: self.look.corridor,
        };
        let before = self.setup.scaling.lateral();
        let decision = self.setup.scaling.update(&summary);
        self.hold_v = !decision.virtual_may_move();
        if changes_course(before, &decision) {
            tracing::info!(agent = self.id, step, ?decision, "scaling");
        }
        self.judge(step, decision);
    }

    /// Impassable fails at once; Stuck and Misaligned fail once waiting
    /// can no longer help (V holds, so nothing changes). Each failure
    /// carries its numbers in the beacon (`gap_m`, `needed_m`, `offset_m`).
    fn judge(&mut self, step: u64, d: ScalingDecision) {
        match d {
            ScalingDecision::Impassable { gap_m, needed_m } => {
                let why = format!(
                    "chokepoint impassable: the gap is {gap_m:.2} m, the swarm needs {needed_m:.2} m"
                );
                self.way_ahead(gap_m, needed_m, 0.0);
                self.fail(step, Failure::GapTooNarrow, why);
            }
            ScalingDecision::Stuck { .. } | ScalingDecision::Misaligned { .. } => {
                self.stalled += 1;
                if self.stalled > STALL_PATIENCE_STEPS {
                    let why =
                        format!("path still blocked after {STALL_PATIENCE_STEPS} steps: {d:?}");
                    let code = match d {
                        ScalingDecision::Stuck { needed_m, .. } => {
                            self.way_ahead(f64::INFINITY, needed_m, 0.0);
                            Failure::PathBlocked
                        }
                        ScalingDecision::Misaligned { gap_m, offset_m } => {
                            self.way_ahead(gap_m, 0.0, offset_m);
                            Failure::GapOffPath
                        }
                        _ => Failure::Other,
                    };
                    self.fail(step, code, why);
                }
            }
            _ => self.stalled = 0,
        }
    }

    /// The numbers of the way ahead that made the mission fail (the first
    /// failure's only).
    fn way_ahead(&mut self, gap_m: f64, needed_m: f64, offset_m: f64) {
        if self.failure.is_none() {
            self.gap_m = Some(gap_m);
            self.needed_m = needed_m;
            self.offset_m = offset_m;
        }
    }
}

/// Decisions worth a log line: the first shrink, a fit, the restore.
fn changes_course(before: f64, d: &ScalingDecision) -> bool {
    match d {
        ScalingDecision::Shrink { .. } => before == 1.0,
        ScalingDecision::FitGap { .. } => true,
        ScalingDecision::Restored => before < 1.0,
        _ => false,
    }
}
