//! The virtual leader V: an exogenous reference moving at `v_V` towards the
//! goal (thesis §5.3, listing B.1 lines 336-374). Every agent that needs V
//! advances it with these functions from the same inputs, so all agree.

use nalgebra::Vector3;

/// V's speed in the thesis (m/s, listing B.1 `L_speed`).
pub const THESIS_VIRTUAL_SPEED_M_S: f64 = 0.5;

/// V has reached its goal within this (listing B.1 `threshold1`).
pub const GOAL_TOLERANCE_M: f64 = 0.2;

/// Listing B.1: `G_distance < threshold1`.
pub fn goal_reached(v_pos: &Vector3<f64>, goal: &Vector3<f64>) -> bool {
    (goal - v_pos).norm() < GOAL_TOLERANCE_M
}

/// How V moves: at `speed` (`v_V`) towards the goal, one control period
/// `dt` at a time. Every agent holds the same one, from the mission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VirtualMotion {
    pub speed: f64,
    pub dt: f64,
}

impl VirtualMotion {
    /// V's velocity this step: `speed · unit(goal − p_V)` when `may_move`
    /// (the formation is complete and the path is clear, listing B.1 line
    /// 346), zero otherwise or once the goal is reached; shortened so one
    /// step of `dt` lands on the goal rather than past it.
    pub fn velocity(
        &self,
        v_pos: &Vector3<f64>,
        goal: &Vector3<f64>,
        may_move: bool,
    ) -> Vector3<f64> {
        let to_goal = goal - v_pos;
        let distance = to_goal.norm();
        if !may_move || goal_reached(v_pos, goal) || !(self.dt > 0.0 && self.speed > 0.0) {
            return Vector3::zeros();
        }
        to_goal / distance * self.speed.min(distance / self.dt)
    }

    /// V's position after one step (kinematic, as every agent computes it).
    pub fn advance(
        &self,
        v_pos: &Vector3<f64>,
        goal: &Vector3<f64>,
        may_move: bool,
    ) -> Vector3<f64> {
        v_pos + self.dt * self.velocity(v_pos, goal, may_move)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.2;

    fn at(speed: f64) -> VirtualMotion {
        VirtualMotion { speed, dt: DT }
    }

    fn goal() -> Vector3<f64> {
        Vector3::new(9.5, 0.0, 2.5)
    }

    #[test]
    fn moves_at_speed_towards_goal_when_free() {
        let p = Vector3::new(-4.1, 0.0, 2.5);
        let next = at(0.5).advance(&p, &goal(), true);
        assert!((next - Vector3::new(-4.0, 0.0, 2.5)).norm() < 1e-12);
    }

    #[test]
    fn holds_unless_it_may_move() {
        // Incomplete or blocked: callers pass `complete && !blocked`.
        let p = Vector3::new(-4.1, 0.0, 2.5);
        assert_eq!(at(0.5).advance(&p, &goal(), false), p);
    }

    #[test]
    fn never_overshoots() {
        // 2 m/s would step 0.4 m; the last step is cut to the 0.25 m left.
        let p = Vector3::new(9.25, 0.0, 2.5);
        let next = at(2.0).advance(&p, &goal(), true);
        assert!((next - goal()).norm() < 1e-12);
        let mut q = Vector3::new(-4.1, 0.0, 2.5);
        for _ in 0..200 {
            q = at(0.5).advance(&q, &goal(), true);
            assert!(q.x <= 9.5 + 1e-12);
        }
        assert!(goal_reached(&q, &goal()));
    }

    #[test]
    fn stops_inside_tolerance() {
        let p = Vector3::new(9.35, 0.0, 2.5);
        assert!(goal_reached(&p, &goal()));
        assert_eq!(at(0.5).velocity(&p, &goal(), true), Vector3::zeros());
    }
}
