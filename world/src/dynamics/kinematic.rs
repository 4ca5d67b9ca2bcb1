//! The thesis listings' update rule.

use nalgebra::{UnitQuaternion, Vector3};

use super::{Dynamics, External};

/// A point that moves exactly as commanded: `p(t+dt) = p(t) + dt v_cmd`
/// (listing A.1 l. 349, docs/algorithms.md §1). External forces and wind
/// have no effect on it.
#[derive(Debug, Clone)]
pub struct Kinematic {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

impl Kinematic {
    pub fn new(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
        }
    }
}

impl Dynamics for Kinematic {
    fn step(&mut self, setpoint: &Vector3<f64>, _external: &External, dt: f64) {
        self.velocity = *setpoint;
        self.position += dt * setpoint;
    }
    fn position(&self) -> Vector3<f64> {
        self.position
    }
    fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }
    fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::identity()
    }
    fn body_rates(&self) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn motor_speeds(&self) -> [f64; 4] {
        [0.0; 4]
    }
    fn thrust(&self) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_by_dt_times_command_exactly() {
        let mut k = Kinematic::new(Vector3::new(-4.0, 0.0, 2.2));
        let v = Vector3::new(1.0, -0.5, 0.25);
        let push = External {
            force: Vector3::new(0.0, 0.0, -100.0),
            wind: Vector3::new(5.0, 0.0, 0.0),
        };
        k.step(&v, &push, 0.05);
        assert_eq!(
            k.position(),
            Vector3::new(-4.0 + 0.05, -0.025, 2.2 + 0.0125)
        );
        assert_eq!(k.velocity(), v);
    }
}
