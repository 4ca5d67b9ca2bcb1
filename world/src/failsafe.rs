//! The flight controller's offboard-loss failsafe (real time). A vehicle
//! flown by velocity setpoints from a companion computer must not fly an old
//! setpoint forever when that computer falls behind: PX4 leaves offboard
//! mode after `COM_OF_LOSS_T` without setpoints and holds. Here, a vehicle
//! whose newest command answers a state older than `[realtime]
//! command_timeout_s`, or than the command's own lease (`lease_steps`: how
//! long its agent found it safe to fly blind), brakes to zero velocity and
//! hovers (the velocity
//! autopilot's integral holds it against a steady wind) until a fresh
//! command comes. It is the vehicle's own controller, not a decision of the
//! world: it reads only the command's own stamp and lease, and the tick.
//!
//! In lock-step every command answers the step it is flown at, so the
//! failsafe never acts there.

use nalgebra::Vector3;

/// How many steps old the command flown at `step` is: the steps since the
/// state it answered (`answered`), or since the start if none came yet.
pub fn command_age(step: u64, answered: Option<u64>) -> u64 {
    step.saturating_sub(answered.unwrap_or(0))
}

/// What the vehicle flies from `step` on, given the newest `command`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// The command, young enough to fly.
    Command(Vector3<f64>),
    /// The command is older than the timeout: brake and hover.
    Hold,
}

impl Setpoint {
    /// The velocity setpoint.
    pub fn velocity(self) -> Vector3<f64> {
        match self {
            Self::Command(v) => v,
            Self::Hold => Vector3::zeros(),
        }
    }
}

/// The setpoint for a command `age` steps old, held past `timeout_steps`.
pub fn setpoint(command: Vector3<f64>, age: u64, timeout_steps: u64) -> Setpoint {
    if age > timeout_steps {
        Setpoint::Hold
    } else {
        Setpoint::Command(command)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fresh_command_is_flown_bit_for_bit() {
        let v = Vector3::new(0.3, -1.0, 0.1);
        assert_eq!(setpoint(v, 0, 10), Setpoint::Command(v));
        assert_eq!(
            setpoint(v, 10, 10).velocity(),
            v,
            "at the bound still flown"
        );
    }

    #[test]
    fn a_stale_command_brakes_to_a_hover() {
        let v = Vector3::new(1.0, 0.0, 0.0);
        assert_eq!(setpoint(v, 11, 10), Setpoint::Hold);
        assert_eq!(setpoint(v, 11, 10).velocity(), Vector3::zeros());
    }

    #[test]
    fn the_age_counts_from_the_answered_state() {
        assert_eq!(command_age(40, Some(40)), 0);
        assert_eq!(command_age(40, Some(31)), 9);
        assert_eq!(command_age(40, None), 40, "nothing came since the start");
        assert_eq!(command_age(3, Some(5)), 0, "never negative");
    }
}
