//! The thesis listings' update rule.

use nalgebra::{UnitQuaternion, Vector3};

use super::Dynamics;

/// A point that moves exactly as commanded: `p(t+dt) = p(t) + dt v_cmd`
/// (SPEC §1, listing A.1 l. 349). External forces have no effect on it.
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
    fn step(&mut self, setpoint: &Vector3<f64>, _external_force: &Vector3<f64>, dt: f64) {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_by_dt_times_command_exactly() {
        let mut k = Kinematic::new(Vector3::new(-4.0, 0.0, 2.2));
        let v = Vector3::new(1.0, -0.5, 0.25);
        k.step(&v, &Vector3::new(0.0, 0.0, -100.0), 0.05);
        assert_eq!(
            k.position(),
            Vector3::new(-4.0 + 0.05, -0.025, 2.2 + 0.0125)
        );
        assert_eq!(k.velocity(), v);
    }
}
